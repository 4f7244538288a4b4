//! Numerical faults are reported, not hidden, and nothing is called feasible without the
//! independent check: degenerate designs, solver failures, properties over random seeded
//! systems, reproducibility, and the detector's false-alarm calibration under noise.
//!
//! The random-system properties use `CHAOSMASK_PROPTEST_CASES` systems (default 8).

use chaosmask::Quiet;
use chaosmask::analysis::{AnalysisSettings, analyze};
use chaosmask::design::{Design, LmiForm, LmiSettings, Objective, parse_design};
use chaosmask::lmi::sdp::SdpProblem;
use chaosmask::lmi::settings::{Profile, SolverSettings};
use chaosmask::lmi::solve::classify;
use chaosmask::lmi::{Found, Gamma, LmiStatus, ObserverLmi, SolveRoute, Solved, Synthesis, synthesize, verify};
use chaosmask::pipeline::simulate;
use chaosmask::pipeline::synth;
use chaosmask::scaling::Scaling;
use chaosmask::sim::SimOptions;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::process::Command;

const REFERENCE: &str = include_str!("../designs/b747-rossler.toml");

fn cases() -> usize {
    std::env::var("CHAOSMASK_PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(8)
}

fn design(text: &str) -> Design {
    parse_design(text.as_bytes(), Path::new("test.toml")).unwrap()
}

/// Every feasible verdict must carry a passing certificate that a fresh check confirms.
fn assert_sound(s: &Synthesis, coords: &chaosmask::analysis::CoordinateAnalysis, what: &str) {
    if s.outcome.status() != LmiStatus::Feasible {
        assert!(s.gain().is_none() || s.given_gain, "{what}: a gain without a feasible verdict");
        return;
    }
    let cert = s.outcome.checked_point().unwrap_or_else(|| panic!("{what}: feasible without a certificate"));
    assert!(cert.passed && cert.max_eig_lmi < 0.0 && cert.min_eig_p > 0.0, "{what}: {cert:?}");
    let lmi = ObserverLmi::new(&coords.system, &coords.mask.phi, s.form, s.decay_rate, s.eps);
    let again = verify(&lmi, &cert.p, cert.n.as_ref(), s.gamma).unwrap();
    assert!(again.is_passed(), "{what}: the certificate does not pass a fresh check");
    let g = s.gain().unwrap();
    assert!(g.hurwitz && g.hinf.lower * s.ell < 1.0, "{what}: bounded-real test contradicts the certificate");
}

/// A random design: a stable random plant (nx = 2..5, ny = 2) with the paper's Rossler mask,
/// in scaled coordinates with a random beta.
fn random_design(rng: &mut ChaCha8Rng) -> String {
    let nx = rng.random_range(2..=5);
    let shift = rng.random_range(0.3..1.5);
    let mat = |rng: &mut ChaCha8Rng, r: usize, c: usize, diag: f64| -> String {
        let rows: Vec<String> = (0..r)
            .map(|i| {
                let cells: Vec<String> = (0..c)
                    .map(|j| format!("{:e}", rng.random_range(-1.0..1.0) - if i == j { diag } else { 0.0 }))
                    .collect();
                format!("[{}]", cells.join(", "))
            })
            .collect();
        format!("[{}]", rows.join(", "))
    };
    let a = mat(rng, nx, nx, shift);
    let c = mat(rng, 2, nx, 0.0);
    let beta = 10f64.powf(rng.random_range(0.0..2.5));
    format!(
        r#"name = "random"
[plant]
A = {a}
C = {c}
[mask]
states = ["xi1", "xi2", "xi3"]
Phi = [[0.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.5, -0.5]]
phi = ["0", "0", "-0.5*xi2^2"]
Lambda = [[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]]
xi0 = [0.1, 0.3, 0.0]
[attractor]
transient = 50.0
horizon = 500.0
[scaling]
beta = {beta}
coordinate = 3
mode = "mask"
[simulation]
t_end = 40.0
dt = 2e-3
"#
    )
}

#[test]
fn random_systems_are_sound_structured_dominates_and_feasible_gains_converge() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut feasible = 0;
    for case in 0..cases() {
        let text = random_design(&mut rng);
        let d = design(&text);
        let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
        let co = r.analysis.design_coordinates();
        assert_sound(&r.synthesis, co, &format!("case {case}"));
        let (st, pa) =
            (r.synthesis.margin_of(LmiForm::Structured).unwrap(), r.synthesis.margin_of(LmiForm::Paper).unwrap());
        assert!(
            st.ell_max_verified >= pa.ell_max_verified * (1.0 - 1e-6),
            "case {case}: structured {} < paper {}",
            st.ell_max_verified,
            pa.ell_max_verified
        );
        if r.synthesis.outcome.status() == LmiStatus::Feasible {
            feasible += 1;
            let s = simulate(
                &d,
                &r,
                &SimOptions { scenario: chaosmask::sim::Scenario::None, ..SimOptions::default() },
                &mut Quiet,
            )
            .unwrap();
            assert!(s.no_attack.final_error < 1e-2 * s.no_attack.initial_error, "case {case}: error {:?}", s.no_attack);
        }
    }
    assert!(feasible > 0, "no random case was feasible: the property was never exercised");
}

#[test]
fn identity_scaling_changes_nothing() {
    let d = design(REFERENCE);
    let settings = AnalysisSettings::for_synthesis();
    let plain = analyze(&d, None, &settings).unwrap();
    let with_i = analyze(&d, Some(&Scaling::identity(3)), &settings).unwrap();
    assert!(with_i.scaled.is_none(), "S = I is the unscaled analysis");
    let lmi = LmiSettings { form: LmiForm::Structured, objective: Objective::Feasibility, ..LmiSettings::default() };
    let a = synthesize(&plain.unscaled, &lmi, None).unwrap();
    let b = synthesize(&with_i.unscaled, &lmi, None).unwrap();
    assert_eq!(a.gain().unwrap().l, b.gain().unwrap().l);
    let sc = chaosmask::scaling::scale_mask(&chaosmask::system::MaskModel::from_mask(&d.mask), &Scaling::identity(3));
    assert_eq!(sc, chaosmask::system::MaskModel::from_mask(&d.mask));
}

#[test]
fn the_same_input_gives_byte_identical_json() {
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_chaosmask")).args(args).output().unwrap().stdout;
    for args in [
        &["synth", "--json", "designs/b747-rossler.toml"][..],
        &["analyze", "--json", "designs/b747-rossler.toml"][..],
        &["check", "--format", "json", "designs/b747-rossler.toml", "designs/lorenz-b747.toml"][..],
    ] {
        let (a, b) = (run(args), run(args));
        assert!(!a.is_empty(), "{args:?} printed nothing");
        assert_eq!(a, b, "{args:?} is not reproducible");
    }
}

#[test]
fn unobservable_marginal_mode_is_never_feasible() {
    // The plant's oscillator (eigenvalues +-j) is invisible to C: no gain can stabilise the
    // error, delta_jw is 0, and the verdict must not be feasible.
    let text = REFERENCE
        .replace(
            "A = [\n  [-0.5717,  0.0,     1.005,  -0.0006],\n  [ 0.0,     0.0,     1.0,     0.0   ],\n  [-0.1049,  0.0,    -0.6803,  0.0002],\n  [-4.6726, -9.7942, -0.1463, -0.0062],\n]",
            "A = [\n  [-1.0, 0.0, 0.0, 0.0],\n  [0.0, -2.0, 0.0, 0.0],\n  [0.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, -1.0, 0.0],\n]",
        )
        .replace("C = [\n  [1.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, 1.0, 1.0],\n]", "C = [\n  [1.0, 0.0, 0.0, 0.0],\n  [0.0, 1.0, 0.0, 0.0],\n]");
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let u = &r.analysis.design_coordinates().unobservability;
    assert!(u.delta_jw.upper < 1e-6, "delta_jw {:?}", u.delta_jw);
    assert_ne!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    for m in &r.synthesis.margins {
        assert_eq!(m.ell_max_verified, 0.0, "{:?}: a margin without any stabilising gain", m.form);
    }
}

#[test]
fn badly_scaled_plant_gets_a_precise_verdict() {
    // Entries from 1e-6 to 1e6: whatever the verdict, it is sound and explained.
    let text = REFERENCE.replace(
        "A = [\n  [-0.5717,  0.0,     1.005,  -0.0006],\n  [ 0.0,     0.0,     1.0,     0.0   ],\n  [-0.1049,  0.0,    -0.6803,  0.0002],\n  [-4.6726, -9.7942, -0.1463, -0.0062],\n]",
        "A = [\n  [-1e-6, 1e6, 0.0, 0.0],\n  [-1e-6, -1e3, 0.0, 0.0],\n  [0.0, 0.0, -1e6, 1e-6],\n  [0.0, 1e-3, 0.0, -1.0],\n]",
    );
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    assert_sound(&r.synthesis, r.analysis.design_coordinates(), "badly scaled");
    assert!(!r.synthesis.outcome.to_string().is_empty());
}

#[test]
fn almost_marginal_linear_mask_is_handled() {
    // A lightly damped oscillator as the "mask", phi = 0: ell = 0, the gamma block vanishes,
    // the margin is unbounded and the design is feasible with a verified certificate.
    let text = REFERENCE
        .replace(
            "Phi = [\n  [0.0, -1.0, -1.0],\n  [1.0,  0.0,  0.0],\n  [0.0,  0.5, -0.5],\n]",
            "Phi = [\n  [-1e-9, -1.0, 0.0],\n  [1.0, -1e-9, 0.0],\n  [0.0, 0.0, -0.5],\n]",
        )
        .replace("phi = [\"0\", \"0\", \"-0.5*xi2^2\"]", "phi = [\"0\", \"0\", \"0\"]")
        .replace("xi0 = [0.1, 0.3, 0.0]", "xi0 = [0.1, 0.3, 0.2]");
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    assert_eq!(r.analysis.design_coordinates().lipschitz.upper, 0.0);
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    assert!(r.synthesis.margin().margin.is_infinite());
}

#[test]
fn diverging_mask_is_refused_with_exit_code_1() {
    let text = REFERENCE.replace("phi = [\"0\", \"0\", \"-0.5*xi2^2\"]", "phi = [\"xi1^2\", \"0\", \"-0.5*xi2^2\"]");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("diverging.toml");
    std::fs::write(&p, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask"))
        .arg("synth")
        .arg(&p)
        .arg("-o")
        .arg(dir.path().join("g.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("diverges"), "{err}");
    assert!(!dir.path().join("g.json").exists(), "nothing may be written");
}

#[test]
fn iteration_limit_is_never_feasible_without_the_check() {
    let d = design(REFERENCE);
    let a = chaosmask::pipeline::analysis(&d, &AnalysisSettings::for_synthesis()).unwrap();
    let co = a.design_coordinates();
    let lmi = ObserverLmi::new(&co.system, &co.mask.phi, LmiForm::Paper, 0.0, 1e-6);
    let gamma = co.lipschitz.upper.powi(-2);
    for iters in [1, 2, 3, 5] {
        let mut prob = SdpProblem::new();
        let vars = lmi.add_to(&mut prob, Gamma::Fixed(gamma));
        let st = SolverSettings { max_iter: iters, ..SolverSettings::default() };
        let sol = prob.solve(&st, Profile::Accurate);
        assert_eq!(sol.report.status, "MaxIterations");
        let found = classify(&lmi, &prob, &sol, &vars, gamma).unwrap();
        match &found {
            Found::Certificate(c) => assert!(c.max_eig_lmi < -c.tol_lmi && c.min_eig_p > c.tol_p),
            Found::Failed(_) | Found::Unverified(_) => {}
            Found::Infeasible { .. } => panic!("a feasible problem cannot have a valid infeasibility certificate"),
        }
        let solved = Solved { found, route: SolveRoute::Sdp(sol.report.clone()) };
        let message = solved.to_string();
        assert!(message.contains("MaxIterations") || solved.found.status() == LmiStatus::Feasible, "{message}");
    }
}

#[test]
fn false_alarm_rate_matches_the_calibrated_target() {
    // A short run with noise: nu is calibrated on one set of attack-free runs, the false-alarm
    // rate measured on an independent set must match the 5 % target within the Monte Carlo
    // spread (the calibrated probability itself varies like Beta(k + 1, R - k), and the
    // measurement adds binomial noise: a combined 99 % band).
    let runs = 200;
    let text = REFERENCE
        .replace(
            "t_end = 60.0",
            &format!("t_end = 24.0\nnoise_std = 0.05\nruns = {runs}\nseed = 99\nfalse_alarm = 0.05"),
        )
        .replace("start = 40.0\nduration = 10.0", "start = 16.0\nduration = 6.0")
        .replace("start = 30.0\nM = 0.5", "start = 12.0\nM = 0.5");
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
    let det = s.detection.unwrap();
    let target = 0.05_f64;
    let sd = (2.0 * target * (1.0 - target) / runs as f64).sqrt();
    for (name, a) in [("replay", det.replay.unwrap()), ("fdi", det.fdi.unwrap())] {
        for (loop_name, l) in [("masked", &a.masked), ("unmasked", &a.unmasked)] {
            assert!(
                (l.false_alarm - target).abs() <= 2.58 * sd + 1.0 / runs as f64,
                "{name} {loop_name}: measured {} vs target {target}",
                l.false_alarm
            );
            assert!(l.false_alarm_ci[0] <= l.false_alarm && l.false_alarm <= l.false_alarm_ci[1]);
        }
    }
}
