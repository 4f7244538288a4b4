//! The simulator: the integrator against the matrix exponential, the paper's qualitative
//! results (Figs. 4-7) on the reference design, the linear prediction of the FDI response
//! against the nonlinear simulation, and the failure modes.

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::{Design, parse_design};
use chaosmask::numerics::linalg::mat_from_rows;
use chaosmask::numerics::ode::{Rk4Work, rk4_step};
use chaosmask::pipeline::synth;
use chaosmask::pipeline::{simulate, simulation_model};
use chaosmask::sim::model::SimModel;
use chaosmask::sim::run::{PhiA, Plan, RunConfig, run};
use chaosmask::sim::sampled::{SampledT, rk4_maps};
use chaosmask::sim::settings::DIVERGENCE_BOUND;
use chaosmask::sim::visibility::phasor_peak;
use chaosmask::sim::{SimError, SimOptions, Simulation};
use chaosmask::{Quiet, SynthReport};
use common::{REFERENCE, reference_with, replace_once};
use faer::{Mat, c64};
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

const PAPER_GAIN: &str = include_str!("../../designs/b747-rossler-paper-gain.toml");

fn design(text: &str) -> Design {
    parse_design(text.as_bytes(), Path::new("test.toml")).unwrap()
}

fn synthesised(text: &str) -> (Design, SynthReport) {
    let d = design(text);
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    (d, r)
}

fn reference() -> &'static (Design, SynthReport, Simulation) {
    static CELL: OnceLock<(Design, SynthReport, Simulation)> = OnceLock::new();
    CELL.get_or_init(|| {
        let (d, r) = synthesised(REFERENCE);
        let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
        (d, r, s)
    })
}

/// exp(M) by scaling and squaring of a 30-term Taylor series (an independent oracle).
fn expm(m: &Mat<f64>) -> Mat<f64> {
    let n = m.nrows();
    let norm: f64 = (0..n).map(|i| (0..n).map(|j| m[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max);
    let k = (norm.log2().ceil().max(0.0) as i32) + 4;
    let a = m * 0.5f64.powi(k);
    let mut term = Mat::<f64>::identity(n, n);
    let mut sum = term.clone();
    for j in 1..30 {
        term = &term * &a * (1.0 / j as f64);
        sum = &sum + &term;
    }
    for _ in 0..k {
        sum = &sum * &sum;
    }
    sum
}

#[test]
fn rk4_matches_the_matrix_exponential_to_fourth_order() {
    let a = mat_from_rows(&[vec![-0.5, 2.0, 0.0], vec![-2.0, -0.5, 1.0], vec![0.0, 0.0, -1.5]]);
    let x0 = [1.0, -0.5, 2.0];
    let t_end = 5.0;
    let exact = &expm(&(&a * t_end)) * &Mat::from_fn(3, 1, |i, _| x0[i]);
    let err = |h: f64| {
        let mut y = x0;
        let mut w = Rk4Work::new(3);
        let steps = (t_end / h).round() as usize;
        for k in 0..steps {
            rk4_step(
                |_, x, dx| (0..3).for_each(|i| dx[i] = (0..3).map(|j| a[(i, j)] * x[j]).sum()),
                k as f64 * h,
                h,
                &mut y,
                &mut w,
            );
        }
        (0..3).map(|i| (y[i] - exact[(i, 0)]).powi(2)).sum::<f64>().sqrt()
    };
    let (e1, e2) = (err(0.1), err(0.05));
    let order = (e1 / e2).log2();
    assert!((order - 4.0).abs() < 0.15, "observed order {order} (errors {e1:.3e}, {e2:.3e})");
    assert!(e2 < 1e-5);
    // The exact RK4 step map of the sampled-data model is the degree-4 Taylor polynomial,
    // within O(h^5) of the exponential.
    let h = 0.01;
    let (phi, _) = rk4_maps(&a, &Mat::zeros(3, 0), h);
    let e = expm(&(&a * h));
    let diff = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .map(|(i, j)| (phi[(i, j)] - e[(i, j)]).abs())
        .fold(0.0, f64::max);
    assert!(diff < 1e-10 && diff > 0.0, "{diff}");
}

#[test]
fn extended_observer_converges() {
    let (_, _, s) = reference();
    let n = &s.no_attack;
    assert!(n.final_error < 1e-3 * n.initial_error, "{n:?}");
    assert!(n.settle_time.unwrap() < 30.0, "{n:?}");
}

#[test]
fn residual_error_of_the_held_receiver_halves_with_dt() {
    // With receiver = "hold" the received signal is held over each step; the observer then
    // tracks a signal delayed by about dt/2, so the steady residual is O(dt): halving dt halves
    // it. (The exact receiver has no such floor: tests/exact_loop.rs.)
    let run = |dt: &str| {
        let text = reference_with("dt = 1e-3", &format!("dt = {dt}\nreceiver = \"hold\""));
        let (d, r) = synthesised(&text);
        let opts = SimOptions { scenario: chaosmask::sim::Scenario::None, ..SimOptions::default() };
        simulate(&d, &r, &opts, &mut Quiet).unwrap()
    };
    let (s, sf) = (run("1e-3"), run("5e-4"));
    let ratio = s.no_attack.final_error / sf.no_attack.final_error;
    assert!((ratio - 2.0).abs() < 0.2, "ratio {ratio}");
}

#[test]
fn eavesdropper_converges_only_without_the_mask() {
    let (_, _, s) = reference();
    assert!(s.eavesdrop.rms_unmasked < 1e-6, "{:?}", s.eavesdrop);
    assert!(s.eavesdrop.rms_masked > 0.1, "{:?}", s.eavesdrop);
}

#[test]
fn replay_is_invisible_without_the_mask_and_detected_with_it() {
    let (_, _, s) = reference();
    let r = s.replay.first().unwrap();
    assert!(r.max_innovation_unmasked < 1e-4 && !r.detected_unmasked, "{r:?}");
    assert!(r.max_innovation_masked > 0.1 && r.detected_masked, "{r:?}");
    assert!(r.alarm_time_masked.unwrap() < 1.0);
}

#[test]
fn fdi_is_stealthy_without_the_mask_and_exposed_with_the_synthesised_gain() {
    let (_, _, s) = reference();
    let f = s.fdi.first().unwrap();
    // Without the mask dz = phi_a exactly at the samples: its peak is M.
    assert!((f.max_dz_unmasked - f.m).abs() < 1e-6 * f.m, "{}", f.max_dz_unmasked);
    assert!(f.exposed && f.max_dz_masked > f.m, "{}", f.max_dz_masked);
    // ... but not in every direction: the visibility is far below 1 (docs/method.md §7).
    assert!(f.visibility < 0.01 && f.worst_case_max_dz < 0.01 * f.m, "{} {}", f.visibility, f.worst_case_max_dz);
}

#[test]
fn the_paper_gain_leaves_the_papers_own_fdi_below_m() {
    // docs/method.md §7: with the printed gain even the sinusoidal attack stays below M.
    let (d, r) = synthesised(PAPER_GAIN);
    let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
    let f = s.fdi.into_iter().next().unwrap();
    assert!(!f.exposed && f.max_dz_masked < f.m, "{}", f.max_dz_masked);
    assert!(s.no_attack.final_error < 1e-3 * s.no_attack.initial_error);
}

/// Simulated steady-state peak ||dz|| of `phi_a = peak-M phasor along v at w`, and the
/// sampled-data prediction.
fn fdi_response(model: &SimModel, v: &[c64], w: f64, m: f64) -> (f64, f64) {
    let peak = phasor_peak(v, w);
    // The steady part: the last whole periods within 40 s (the lock-in needs whole periods).
    let (steps, start) = (240_000, 30_000);
    let period = std::f64::consts::TAU / w;
    let steady = steps - ((40.0 / period).floor() * period / 1e-3).round() as usize;
    let cfg = RunConfig {
        plan: Plan::Fdi {
            start,
            end: steps + 1,
            phi_a: PhiA::Phasor {
                vr: v.iter().map(|z| z.re).collect(),
                vi: v.iter().map(|z| z.im).collect(),
                omega: w,
                scale: m / peak,
            },
        },
        steady_from: Some(steady),
        ..RunConfig::new(steps, 1e-3, 1e-4)
    };
    let out = run(model, &cfg);
    let t = SampledT::new(model, 1e-3).at(w);
    let tv: Vec<c64> = (0..2).map(|i| (0..2).map(|j| t[(i, j)] * v[j]).sum()).collect();
    // The lock-in amplitude at w is the complex response itself: (M / peak) T v, phase included.
    let lockin = out.steady_phasor.expect("a phasor FDI measures its steady amplitude");
    let want: Vec<c64> = tv.iter().map(|z| z * (m / peak)).collect();
    let size = phasor_peak(&want, w);
    for (a, b) in lockin.iter().zip(&want) {
        assert!((a - b).norm() < 0.02 * size, "w = {w}: lock-in {a:?} against (M / peak) T v = {b:?}");
    }
    (out.dz_max_steady[0], m * phasor_peak(&tv, w) / peak)
}

#[test]
fn linear_prediction_agrees_with_the_nonlinear_simulation() {
    let (d, r, s) = reference();
    let model = simulation_model(d, r).unwrap();
    let m = 0.5;
    for (w, dir) in [(0.5, [0.6, 0.8]), (3.0, [1.0, 0.0])] {
        let v: Vec<c64> = dir.iter().map(|&x| c64::new(x, 0.0)).collect();
        let (sim, pred) = fdi_response(&model, &v, w, m);
        assert!((sim / pred - 1.0).abs() < 0.02, "w = {w}: simulated {sim} vs predicted {pred}");
    }
    // In the worst-case direction T(jw) nearly cancels: what is left is the neglected mask
    // nonlinearity, far below M either way.
    let f = s.fdi.first().unwrap();
    assert!((f.worst_case_max_dz - f.worst_case_predicted_sampled).abs() < 0.01 * f.m);
}

/// The worst-case sinusoid (docs/method.md §7.7). T(jw) leaves out the mask's time-varying
/// Jacobian in the observer, and where T nearly cancels that is the whole answer: the simulated
/// steady amplitude is 3.5x the T(jw) prediction. With the Jacobian's mean over the measured
/// window added to Abar (a frequency-domain computation) the prediction matches the lock-in of
/// the linear-regime run (a time-domain one) within the 10 % (measured 0.8 %; the
/// lock-in's own standard error over its 8 blocks, 9 %, is reported beside it). The linear
/// regime is linear: the design's M / 100 gives the same amplitude per unit M to 1e-3; at M
/// itself the attack's amplitude effect lowers it by about 14 %, reported as a separate figure.
#[test]
fn the_worst_case_prediction_with_the_masks_mean_jacobian_matches_the_linear_regime() {
    let (_, _, s) = reference();
    let f = s.fdi.first().unwrap();
    let se = f.worst_case_linear_dz_se.expect("8 blocks of 5 periods");
    assert!(se > 0.0 && se < 0.2 * f.worst_case_linear_dz, "{se} against {}", f.worst_case_linear_dz);
    assert!(
        f.worst_case_linear_dz > 2.0 * f.worst_case_predicted,
        "{} vs {}",
        f.worst_case_linear_dz,
        f.worst_case_predicted
    );
    let gap = f.worst_case_predicted_mean_jacobian / f.worst_case_linear_dz - 1.0;
    assert!(
        gap.abs() < 0.1,
        "mean-Jacobian prediction {} vs linear regime {}",
        f.worst_case_predicted_mean_jacobian,
        f.worst_case_linear_dz
    );
    let amplitude_effect = f.worst_case_steady_dz / f.worst_case_linear_dz - 1.0;
    assert!((-0.3..-0.05).contains(&amplitude_effect), "{amplitude_effect}");
    let (d, r) = synthesised(&reference_with("\nM = 0.5", "\nM = 0.005"));
    let small =
        simulate(&d, &r, &SimOptions { scenario: chaosmask::sim::Scenario::Fdi, ..SimOptions::default() }, &mut Quiet)
            .unwrap();
    let g = small.fdi.first().unwrap();
    let per_m = |x: &chaosmask::sim::Fdi| x.worst_case_linear_dz / x.m;
    assert!((per_m(g) / per_m(f) - 1.0).abs() < 1e-3, "{} vs {} per unit M", per_m(g), per_m(f));
    assert!((g.worst_case_steady_dz / g.worst_case_linear_dz - 1.0).abs() < 1e-3, "M = 0.005 is linear");
    assert!(
        (g.worst_case_predicted_mean_jacobian / g.m / (f.worst_case_predicted_mean_jacobian / f.m) - 1.0).abs() < 1e-12
    );
}

#[test]
fn a_gain_that_does_not_stabilise_is_reported_as_diverging() {
    // docs/method.md §4: in "coordinates" mode the printed gain is not stabilising.
    let text = replace_once(PAPER_GAIN, "mode = \"mask\"", "mode = \"coordinates\"");
    let (d, r) = synthesised(&text);
    match simulate(&d, &r, &SimOptions::default(), &mut Quiet) {
        Err(SimError::Diverged { scenario, t, .. }) => {
            assert_eq!(scenario, "attack-free");
            // The error grows at the rate of the closed loop's unstable pole sigma, computed here
            // from Abar - L Cbar: from an initial error of order 1 (the estimates start at zero,
            // x0 = (0.05, 0.05, 0, 1), xi0 = (0.1, 0.3, 0): norm 1.06), a state reaches the
            // divergence bound B after about ln(B) / sigma; the unknown share of the unstable
            // mode in the initial error and in the state is allowed three decades either way.
            let co = r.analysis.design_coordinates();
            let l = &r.synthesis.gain().unwrap().l;
            let acl = &co.system.a_bar - l * &co.system.c_bar;
            let sigma = acl.eigenvalues().unwrap().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
            assert!(sigma > 0.0, "Abar - L Cbar is Hurwitz (abscissa {sigma})");
            let b = DIVERGENCE_BOUND;
            let (earliest, latest) = ((b / 1e3).ln() / sigma, (b * 1e3).ln() / sigma);
            assert!((earliest..=latest).contains(&t), "diverged at {t} s, growth rate {sigma}: [{earliest}, {latest}]");
        }
        other => panic!("expected divergence, got {:?}", other.map(|s| s.no_attack)),
    }
    // The CLI says so and exits 1 without printing numbers.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad-gain.toml");
    std::fs::write(&path, &text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask")).args(["simulate", "--json"]).arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("diverged") && !err.contains("NaN"), "{err}");
}

#[test]
fn simulate_json_has_the_documented_keys() {
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask"))
        .args(["simulate", "--json", "designs/b747-rossler.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "/no_attack/final_error",
        "/no_attack/settle_time",
        "/eavesdrop/rms_masked",
        "/eavesdrop/rms_unmasked",
        "/replay/0/max_innovation_masked",
        "/replay/0/max_innovation_unmasked",
        "/replay/0/detected_masked",
        "/replay/0/detected_unmasked",
        "/fdi/0/max_dz_masked",
        "/fdi/0/max_dz_unmasked",
        "/fdi/0/M",
        "/fdi/0/visibility",
        "/fdi/0/visibility_omega",
        "/fdi/0/worst_case_max_dz",
    ] {
        assert!(v.pointer(key).is_some_and(|x| !x.is_null()), "missing {key}");
    }
}

#[test]
fn detection_study_under_noise() {
    // Noise far below M: the FDI of size M is detected with or without the mask; the replay
    // only with it (without it, at about the false-alarm rate).
    let text = reference_with("dt = 1e-3", "dt = 1e-3\nnoise_std = 0.01\nruns = 20\nseed = 5");
    let (d, r) = synthesised(&text);
    let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
    let det = s.detection.unwrap();
    let replay = det.replay.into_iter().next().unwrap();
    assert_eq!(replay.masked.rate, 1.0);
    assert!(replay.unmasked.rate <= 0.2, "{}", replay.unmasked.rate);
    assert!(replay.masked.roc.auc > 0.99);
    // Without the mask the replay is invisible, so its window maxima and the attack-free ones
    // come from one distribution: the ROC area is the Mann-Whitney statistic of two samples of
    // 20, mean 1/2 and standard deviation sqrt((20 + 20 + 1) / (12 * 20 * 20)) = 0.092 under
    // that hypothesis; a 99 % band is 2.576 of them.
    let sd = (41.0_f64 / 4800.0).sqrt();
    assert!((replay.unmasked.roc.auc - 0.5).abs() < 2.576 * sd, "unmasked replay AUC {}", replay.unmasked.roc.auc);
    let fdi = det.fdi.into_iter().next().unwrap();
    assert_eq!(fdi.unmasked.rate, 1.0);
    assert_eq!(fdi.masked.rate, 1.0);
}

/// The reference design with a second FDI (M = 2 from 20 s) and a second replay (5 s from
/// 10 s) after its own attacks.
fn with_second_attacks(text: &str) -> String {
    replace_once(
        text,
        "[[attack]]\nkind = \"fdi\"\nstart = 30.0\nM = 0.5\n",
        "[[attack]]\nkind = \"fdi\"\nstart = 30.0\nM = 0.5\n\n[[attack]]\nkind = \"fdi\"\nstart = 20.0\nM = 2.0\n\n[[attack]]\nkind = \"replay\"\nstart = 10.0\nduration = 5.0\n",
    )
}

#[test]
fn every_attack_entry_is_simulated() {
    // Before: only the first attack of each kind ran. Each attack runs on its own loop, so the
    // first of each kind gives exactly the figures of the design that lists only it.
    let (_, _, one) = reference();
    let (d, r) = synthesised(&with_second_attacks(REFERENCE));
    let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
    assert_eq!((s.replay.len(), s.fdi.len()), (2, 2));
    assert_eq!(s.replay[0].max_innovation_masked, one.replay[0].max_innovation_masked);
    assert_eq!(s.fdi[0].max_dz_masked, one.fdi[0].max_dz_masked);
    assert_eq!(s.replay[1].window, [10.0, 15.0]);
    let (f1, f2) = (&s.fdi[0], &s.fdi[1]);
    assert_eq!((f2.window[0], f2.m), (20.0, 2.0));
    // The default phi_a is built to keep the unprotected innovation difference at exactly M.
    assert!((f2.max_dz_unmasked - 2.0).abs() < 1e-9, "{}", f2.max_dz_unmasked);
    // T(jw) is linear: the predicted worst case scales with M.
    assert!((f2.worst_case_predicted / f1.worst_case_predicted - 4.0).abs() < 1e-12);
    // The report shows both of each kind, with a figure each.
    let full = chaosmask::pipeline::full(&d, &AnalysisSettings::default(), &SimOptions::default(), &mut Quiet).unwrap();
    let inputs = chaosmask::report::ReportInputs::from_full(&d, &full);
    let rep = chaosmask::report::build(&inputs).unwrap();
    let files: Vec<&str> = rep.figures.iter().map(|f| f.file.as_str()).collect();
    for f in ["replay.svg", "replay-2.svg", "fdi.svg", "fdi-2.svg"] {
        assert!(files.contains(&f) && rep.markdown.contains(&format!("({f})")), "{f} in {files:?}");
    }
    assert!(
        rep.markdown.contains("| FDI 2 from 20.0000 s")
            && rep.markdown.contains("| replay 2 over [10.0000, 15.0000] s")
    );
}

#[test]
fn every_attack_entry_is_in_the_detection_study() {
    let noisy = reference_with("dt = 1e-3", "dt = 1e-3\nnoise_std = 0.01\nruns = 10\nseed = 5");
    let opts = SimOptions { threads: 2, ..SimOptions::default() };
    let (d1, r1) = synthesised(&noisy);
    let one = simulate(&d1, &r1, &opts, &mut Quiet).unwrap().detection.unwrap();
    let (d2, r2) = synthesised(&with_second_attacks(&noisy));
    let two = simulate(&d2, &r2, &opts, &mut Quiet).unwrap().detection.unwrap();
    assert_eq!((two.replay.len(), two.fdi.len()), (2, 2));
    // The first attack of each kind keeps its seeds and its calibration window, so its figures
    // are those of the design that lists only it.
    assert_eq!(two.replay[0].masked.rate, one.replay[0].masked.rate);
    assert_eq!(two.fdi[0].masked.roc.auc, one.fdi[0].masked.roc.auc);
    assert_eq!(two.fdi[0].unmasked.threshold, one.fdi[0].unmasked.threshold);
    // To the end of the run: step 60001 of 1e-3 s.
    assert!(two.fdi[1].window[0] == 20.0 && (two.fdi[1].window[1] - 60.001).abs() < 1e-9);
    // An FDI of size 2 against noise of std 0.01 is always seen with and without the mask.
    assert_eq!((two.fdi[1].masked.rate, two.fdi[1].unmasked.rate), (1.0, 1.0));
}

#[test]
fn a_saturated_mask_changes_nothing_on_the_box_and_makes_ell_global() {
    // On the estimated box, which the attractor stays in, the saturated sensor transmits
    // exactly what the free mask does: the runs agree to rounding.
    let none = SimOptions { scenario: chaosmask::sim::Scenario::None, ..SimOptions::default() };
    let (_, _, base) = reference();
    let (d, r) = synthesised(&reference_with("[mask]\n", "[mask]\nsaturate = true\n"));
    assert!(d.mask.saturate);
    let s = simulate(&d, &r, &none, &mut Quiet).unwrap();
    let (n, b) = (&s.no_attack, &base.no_attack);
    assert_eq!((n.mask_outside_box, b.mask_outside_box), (0.0, 0.0));
    assert!((n.final_error - b.final_error).abs() <= 1e-12 * b.final_error.max(1e-300), "{n:?} {b:?}");
    assert!(n.guarantee().starts_with("certified") && b.guarantee().starts_with("statistical"));
    // Off the box the free phi is not ell-Lipschitz, the saturated one is: for pairs drawn far
    // outside the box, ||phi(sat a) - phi(sat b)|| <= ell ||a - b|| always (clipping is
    // 1-Lipschitz per coordinate and the box is convex), while ||phi(a) - phi(b)|| exceeds it.
    let co = r.analysis.design_coordinates();
    let (sigma, ell, phi) = (&co.attractor.sigma, co.lipschitz.upper, &co.mask.phi);
    let sat = |v: &[f64]| v.iter().zip(sigma).map(|(x, s)| x.clamp(-s, *s)).collect::<Vec<f64>>();
    let dist = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
    let eval = |x: &[f64]| phi.components().iter().map(|c| c.eval(x)).collect::<Vec<f64>>();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
    let (mut free_over, mut worst_saturated) = (0, 0.0_f64);
    for _ in 0..2000 {
        let draw = |rng: &mut rand_chacha::ChaCha8Rng| {
            sigma.iter().map(|s| rand::Rng::random_range(rng, -10.0 * s..10.0 * s)).collect::<Vec<f64>>()
        };
        let (a, b) = (draw(&mut rng), draw(&mut rng));
        let step = dist(&a, &b);
        free_over += usize::from(dist(&eval(&a), &eval(&b)) > ell * step);
        worst_saturated = worst_saturated.max(dist(&eval(&sat(&a)), &eval(&sat(&b))) / step);
    }
    assert!(free_over > 100, "the free phi exceeds ell off the box in {free_over} of 2000 pairs");
    assert!(worst_saturated <= ell * (1.0 + 1e-12), "{worst_saturated} > ell = {ell}");
}
