//! The exact receiver (docs/method.md §7.1): the masked loop of a continuous design integrated
//! as one system, so the no-attack error falls to rounding; the held receiver as an explicit
//! option, with its floor that grows with the step; the settle time "never" when the run ends
//! above its level; and the simulated loops' discrete transfer against the continuous `T(jw)`.

mod common;

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::parse_design;
use chaosmask::pipeline::{simulate, simulation_model, synth};
use chaosmask::sim::sampled::SampledT;
use chaosmask::sim::settings::Receiver;
use chaosmask::sim::visibility::TransferT;
use chaosmask::sim::{SimOptions, Simulation};
use common::reference_with;
use std::path::Path;

/// The reference design with `[simulation]` edited by `from -> to`, simulated.
fn run(from: &str, to: &str) -> Simulation {
    let text = reference_with(from, to);
    let d = parse_design(text.as_bytes(), Path::new("ref.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap()
}

#[test]
fn the_exact_receiver_converges_to_rounding_and_the_held_one_to_a_floor_that_grows_with_dt() {
    let exact = run("dt = 1e-3", "dt = 1e-3");
    assert_eq!(exact.receiver, Receiver::Exact);
    // The figure: below 1e-8 at 60 s (measured 9.9e-13, the rounding of states ~ 10).
    assert!(exact.no_attack.final_error < 1e-8, "{}", exact.no_attack.final_error);
    // It does not depend on the step: a coarser step converges as far.
    let coarse = run("dt = 1e-3", "dt = 4e-3");
    assert!(coarse.no_attack.final_error < 1e-8, "{}", coarse.no_attack.final_error);
    // The held receiver: a floor (measured 5.8e-4 at 1e-3) that grows about linearly with dt.
    let held = run("dt = 1e-3", "dt = 1e-3\nreceiver = \"hold\"");
    let held_coarse = run("dt = 1e-3", "dt = 4e-3\nreceiver = \"hold\"");
    assert_eq!(held.receiver, Receiver::Hold);
    assert!(held.no_attack.final_error > 1e-5, "{}", held.no_attack.final_error);
    let growth = held_coarse.no_attack.final_error / held.no_attack.final_error;
    assert!((2.0..8.0).contains(&growth), "floor grew {growth}x for a 4x step");
    // Both receivers keep the attacks' meaning: the FDI is exactly stealthy against the
    // unprotected estimator at the samples, and the mask exposes it.
    for s in [&exact, &held] {
        let f = &s.fdi[0];
        assert!((f.max_dz_unmasked / f.m - 1.0).abs() < 1e-6, "{} against M = {}", f.max_dz_unmasked, f.m);
        assert!(f.max_dz_masked > f.m, "{}", f.max_dz_masked);
    }
}

#[test]
fn the_settle_time_is_never_when_the_run_ends_above_its_level() {
    // The held receiver at dt = 0.02 s: its floor (about 20x the 5.8e-4 at 1e-3) stays above
    // 1e-3 of the initial error, so the run never settles (it used to report t_end).
    let floor = run("dt = 1e-3", "dt = 2e-2\nreceiver = \"hold\"");
    assert!(floor.no_attack.final_error > 1e-3 * floor.no_attack.initial_error, "{:?}", floor.no_attack);
    assert_eq!(floor.no_attack.settle_time, None);
    let json = serde_json::to_value(&floor.no_attack).unwrap();
    assert!(json["settle_time"].is_null(), "{json}");
    let long = run("t_end = 60.0", "t_end = 60.0");
    let t = long.no_attack.settle_time.expect("settles within 60 s");
    let level = 1e-3 * long.no_attack.initial_error;
    // Checked on the trace: below the level from t on, above it somewhere before.
    let tr = long.traces.no_attack.as_ref().unwrap();
    assert!(tr.t.iter().zip(&tr.error_masked).filter(|(s, _)| **s >= t).all(|(_, e)| *e <= level));
    assert!(tr.t.iter().zip(&tr.error_masked).any(|(s, e)| *s < t && *e > level));
    assert!((5.0..20.0).contains(&t), "{t}");
}

#[test]
fn the_exact_loops_discrete_transfer_is_the_continuous_t_of_jw() {
    let d = common::reference_design();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let model = simulation_model(&d, &r).unwrap();
    let mm = &model.mats;
    let t = TransferT::new(&mm.a_bar, &mm.c_bar, &mm.l_bar, &d.plant.a, &d.plant.c, &mm.l_plain);
    let sampled = SampledT::new(&model, 1e-3);
    for w in [0.05, 1.1066, 7.0, 40.0] {
        let (a, b) = (sampled.at(w), t.at(w));
        let scale = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| b[(i, j)].norm()).fold(0.0, f64::max);
        for i in 0..2 {
            for j in 0..2 {
                let diff = (a[(i, j)] - b[(i, j)]).norm();
                // RK4's local error at the fastest observer pole (|s| = 58, h = 1e-3): (58e-3)^5 / 120.
                assert!(diff <= 1e-6 * scale, "w = {w}: entry ({i}, {j}) {:?} against {:?}", a[(i, j)], b[(i, j)]);
            }
        }
    }
}
