//! The exact receiver (docs/method.md §7.1): the masked loop of a continuous design integrated
//! as one system, so the no-attack error falls to rounding; the held receiver as an explicit
//! option, with its floor that grows with the step; the settle time "never" when the run ends
//! above its level; the simulated loops' discrete transfer against the continuous `T(jw)`; and
//! the step check before a run.

use crate::common;

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::parse_design;
use chaosmask::pipeline::{simulate, simulation_model, synth};
use chaosmask::sim::sampled::SampledT;
use chaosmask::sim::settings::Receiver;
use chaosmask::sim::visibility::TransferT;
use chaosmask::sim::{SimError, SimOptions, Simulation};
use common::reference_with;
use faer::c64;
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

/// `|R(z)|` of RK4, written out here (a second implementation for the check).
fn rk4_abs(re: f64, im: f64) -> f64 {
    let z = c64::new(re, im);
    let r = c64::new(1.0, 0.0) + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
    r.norm()
}

#[test]
fn a_step_outside_rk4s_region_is_refused_before_the_run_with_the_largest_step_that_would_do() {
    let text = reference_with("dt = 1e-3", "dt = 5e-2");
    let d = parse_design(text.as_bytes(), Path::new("big-step.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let limit = match simulate(&d, &r, &SimOptions::default(), &mut Quiet) {
        Err(SimError::Step { dt, limit }) => {
            assert_eq!(dt, 5e-2);
            limit
        }
        other => panic!("expected a step refusal, got {:?}", other.map(|s| s.no_attack)),
    };
    assert!(limit.block.contains("observer"), "{limit:?}");
    // Brute force over the observer poles: the first h (grid 1e-7 s) where RK4 amplifies.
    let poles = &r.synthesis.gain().unwrap().poles;
    let first_growth = |p: c64| (1..2_000_000).map(|k| k as f64 * 1e-7).find(|h| rk4_abs(h * p.re, h * p.im) > 1.0);
    let brute = poles.iter().filter(|p| p.re < 0.0).filter_map(|&p| first_growth(p)).fold(f64::INFINITY, f64::min);
    assert!((limit.largest - brute).abs() <= 2e-7, "{} against {brute}", limit.largest);
    // Just inside the limit the step is accepted.
    let inside = reference_with("dt = 1e-3", &format!("dt = {:e}", 0.98 * limit.largest));
    let d = parse_design(inside.as_bytes(), Path::new("inside.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let opts = SimOptions { scenario: chaosmask::sim::Scenario::None, ..SimOptions::default() };
    assert!(!matches!(simulate(&d, &r, &opts, &mut Quiet), Err(SimError::Step { .. })));
    // The CLI refuses with exit 2, naming the file and the key, for simulate and report alike.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("big-step.toml");
    std::fs::write(&file, &text).unwrap();
    for args in [vec!["simulate"], vec!["report", "-o"]] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_chaosmask"));
        cmd.args(&args);
        if args[0] == "report" {
            cmd.arg(dir.path().join("out"));
        }
        let out = cmd.arg(&file).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("big-step.toml") && err.contains("simulation.dt") && err.contains("largest step"),
            "{err}"
        );
    }
    assert!(!dir.path().join("out").exists(), "no report folder is written");
    // check, asked to simulate, calls the design invalid (exit 2), naming the key.
    let gated = dir.path().join("gated.toml");
    std::fs::write(&gated, common::replace_once(&text, "[check]\n", "[check]\nsimulate = true\n")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_chaosmask")).arg("check").arg(&gated).output().unwrap();
    let all = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{all}");
    assert!(all.contains("simulation.dt"), "{all}");
}

#[test]
fn the_replay_figures_beyond_the_jump_agree_with_the_trace() {
    // Traces at every sample (60 000 steps).
    let mut d = common::reference_design();
    d.simulation.trace_points = 100_000;
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let opts = SimOptions { scenario: chaosmask::sim::Scenario::Replay, ..SimOptions::default() };
    let s = simulate(&d, &r, &opts, &mut Quiet).unwrap();
    let rp = &s.replay[0];
    let tr = s.traces.replay[0].as_ref().unwrap();
    let (t0, t1) = (rp.window[0], rp.window[1]);
    // Recomputed from the trace: the share of the window's samples with z'z above the
    // threshold, and the last of them.
    let inside: Vec<(f64, f64)> =
        tr.t.iter()
            .zip(&tr.innovation_masked)
            .filter(|(t, _)| **t >= t0 && **t < t1)
            .map(|(t, z)| (*t - t0, *z))
            .collect();
    let above: Vec<f64> = inside.iter().filter(|(_, z)| z * z > rp.threshold).map(|(t, _)| *t).collect();
    let share = above.len() as f64 / inside.len() as f64;
    assert!((share - rp.alarm_fraction_masked).abs() < 1e-9, "{share} against {}", rp.alarm_fraction_masked);
    let last = above.last().copied().expect("the mask exposes the replay");
    let relock = rp.relock_time_masked.expect("re-locks within the window");
    let stride = tr.t[1] - tr.t[0];
    assert!((stride - 1e-3).abs() < 1e-12, "a trace point per step");
    assert!((relock - (last + 1e-3)).abs() < 1e-9, "{relock} against {last} + dt");
    // The alarms all lie before the re-lock, and the replay stays silent without the mask.
    assert!(rp.alarm_fraction_masked * (t1 - t0) <= relock + 1e-9);
    assert!(rp.alarm_fraction_masked > 0.1 && relock > 1.0 && relock < t1 - t0, "{rp:?}");
    assert_eq!((rp.alarm_fraction_unmasked, rp.relock_time_unmasked), (0.0, Some(0.0)));
}

/// An error whose message carries its cause prints it once (the issue's "more than 50000000
/// steps ...: more than 50000000 steps ..."): a diverging run through the CLI, whose error is
/// wrapped with the file's context, names the divergence and its cause a single time.
#[test]
fn a_failure_message_names_its_cause_once() {
    let paper = include_str!("../../designs/b747-rossler-paper-gain.toml");
    let text = common::replace_once(paper, "mode = \"mask\"", "mode = \"coordinates\"");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("diverges.toml");
    std::fs::write(&file, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_chaosmask")).arg("simulate").arg(&file).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("diverged").count(), 1, "{err}");
    assert_eq!(err.matches("does not stabilise").count(), 1, "{err}");
}
