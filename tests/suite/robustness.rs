//! Numerical faults are reported, not hidden, and nothing is called feasible without the
//! independent check: degenerate designs, solver failures, properties over random seeded
//! systems, reproducibility, and the detector's false-alarm calibration under noise.
//!
//! The random-system properties use `CHAOSMASK_PROPTEST_CASES` systems (default 8).

use crate::common;

use chaosmask::Quiet;
use chaosmask::analysis::{AnalysisSettings, analyze};
use chaosmask::design::{Design, LmiForm, LmiSettings, Objective, parse_design};
use chaosmask::lmi::sdp::SdpProblem;
use chaosmask::lmi::settings::{Profile, SolverSettings};
use chaosmask::lmi::solve::classify;
use chaosmask::lmi::{Found, Gamma, LmiStatus, ObserverLmi, SolveRoute, Solved, Synthesis, synthesize, verify};
use chaosmask::numerics::hinf::hinf_norm;
use chaosmask::numerics::linalg::solve;
use chaosmask::pipeline::simulate;
use chaosmask::pipeline::synth;
use chaosmask::scaling::Scaling;
use chaosmask::sim::SimOptions;
use common::{PlantSpec, REFERENCE, Shift, design_text, random_plant, reference_with, replace_once};
use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::process::Command;

/// Random systems per property: `CHAOSMASK_PROPTEST_CASES`, default 8.
fn cases() -> usize {
    common::props::cases(8) as usize
}

/// The reference design's plant matrix, as the file writes it.
const REFERENCE_A: &str = "A = [\n  [-0.5717,  0.0,     1.005,  -0.0006],\n  [ 0.0,     0.0,     1.0,     0.0   ],\n  [-0.1049,  0.0,    -0.6803,  0.0002],\n  [-4.6726, -9.7942, -0.1463, -0.0062],\n]";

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

/// A random design: a stable, observable random plant (nx = 2..5, ny = 2, no input; `A = R -
/// shift I` with `R_ij ~ U(-1, 1)` and `shift ~ U(0.3, 1.5)`) with the paper's Rossler mask, in
/// scaled coordinates with a random beta = 10^U(0, 2.5).
///
/// The generator keeps only Hurwitz draws. The copy it replaced did not check: 4 of the 8 default
/// cases had an unstable `A` (spectral abscissa up to +0.38, and +1.0 at case 17), whose
/// simulated plant state grows without bound. The draws changed with that; no assertion depends
/// on a particular draw (each is a property of every case, and `feasible > 0` holds from the
/// first case on).
fn random_design(rng: &mut ChaCha8Rng) -> String {
    let nx = rng.random_range(2..=5);
    let shift = rng.random_range(0.3..1.5);
    let plant = random_plant(rng, &PlantSpec { shift: Shift::Fixed(shift), ..PlantSpec::new(nx) });
    let beta = 10f64.powf(rng.random_range(0.0..2.5));
    let extra = "[attractor]\ntransient = 50.0\nhorizon = 500.0\n[simulation]\nt_end = 40.0\ndt = 2e-3\n";
    design_text("random", &plant, Some(beta), extra)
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
            // Feasibility (decay rate 0) does not bound the convergence time by itself: with
            // CHAOSMASK_PROPTEST_CASES=64, case 61's gain has its slowest pole at -0.065 s^-1
            // (e^(-0.065 * 40) = 0.07) and misses this 1 % after 40 s (0.039). The default cases'
            // slowest poles are at -0.28 s^-1 or faster.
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
    let text = reference_with(
        REFERENCE_A,
        "A = [\n  [-1.0, 0.0, 0.0, 0.0],\n  [0.0, -2.0, 0.0, 0.0],\n  [0.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, -1.0, 0.0],\n]",
    );
    let text = replace_once(
        &text,
        "C = [\n  [1.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, 1.0, 1.0],\n]",
        "C = [\n  [1.0, 0.0, 0.0, 0.0],\n  [0.0, 1.0, 0.0, 0.0],\n]",
    );
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let u = r.analysis.design_coordinates().unobservability.as_ref().expect("the default settings compute it");
    assert!(u.delta_jw.upper < 1e-6, "delta_jw {:?}", u.delta_jw);
    assert_ne!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    for m in &r.synthesis.margins {
        assert_eq!(m.ell_max_verified, 0.0, "{:?}: a margin without any stabilising gain", m.form);
    }
}

#[test]
fn badly_scaled_plant_gets_a_precise_verdict() {
    // Entries from 1e-6 to 1e6, but a benign plant. A is block triangular in the order
    // (x1, x2), x4, x3 (x2 drives x4, x4 drives x3, nothing feeds back); the (x1, x2) block has
    // trace -1000.000001 and determinant 1e-3 + 1 = 1.001, so the eigenvalues are about
    // -1.001e-3, -1000, -1 (x4) and -1e6 (x3): Hurwitz, time constants nine decades apart.
    // C (the reference's) sees x1 + x4 and x3 + x4; both (x1, x2) modes have a large x1
    // component (x4 follows x2 only through 1e-3), the x4 mode shows in x1 + x4 and the x3 mode
    // in x3 + x4, so (A, C) is observable. The mask is the reference's, scaled by beta = 100
    // in "mask" mode, so ell = sigma_2 / beta = 0.024 does not depend on the plant. The right
    // verdict is "feasible" (in the design's paper form) because a witness exists: the
    // synthesised gain, whose error system a second algorithm (the level-set H-infinity norm)
    // finds stable with ||H||_inf < 1 / ell; by the bounded-real lemma that alone makes the
    // paper's LMI feasible. The bad scaling must not cost the verdict its checked certificate,
    // nor the margin its bracket.
    let text = reference_with(
        REFERENCE_A,
        "A = [\n  [-1e-6, 1e6, 0.0, 0.0],\n  [-1e-6, -1e3, 0.0, 0.0],\n  [0.0, 0.0, -1e6, 1e-6],\n  [0.0, 1e-3, 0.0, -1.0],\n]",
    );
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let (s, co) = (&r.synthesis, r.analysis.design_coordinates());
    assert_sound(s, co, "badly scaled");
    assert_eq!((s.form, s.outcome.status()), (LmiForm::Paper, LmiStatus::Feasible), "{}", s.outcome);
    let message = s.outcome.to_string();
    assert!(message.starts_with("feasible: max eig(LMI) = ") && message.contains("min eig(P) = "), "{message}");
    // ell = sigma_2 / beta for the box used, whose measured sigma_2 is 2.40 +- 0.02
    // (docs/method.md §6, erratum 7).
    let b = &r.analysis.attractor;
    assert!((b.sigma_measured[1] - 2.40).abs() < 0.02, "sigma_2 = {}", b.sigma_measured[1]);
    assert!((s.ell - b.sigma[1] / 100.0).abs() < 1e-12, "ell = {}", s.ell);
    // The paper form's margin, bracketed by the bounded-real lemma (level-set H-infinity norms,
    // a second algorithm): for a fixed gain L the LMI holds exactly for ell < 1 / ||H_L||_inf,
    // so the supremum over gains is at least 1 / ||H_L|| of the synthesised gain (the verified
    // end lies below the supremum by the certificate's back-off, at most a factor (1 + 2e-3)^-1/2
    // on ell; 1e-2 is ample), and no certificate claims more than 1 / ||H|| of its own gain.
    let lmi = ObserverLmi::new(&co.system, &co.mask.phi, LmiForm::Paper, s.decay_rate, s.eps);
    let hinf_with = |l: &Mat<f64>| {
        let n = lmi.n();
        let e_out = Mat::from_fn(n, lmi.r(), |i, q| f64::from(u8::from(lmi.e_out[q] == i)));
        let e_in = Mat::from_fn(lmi.e_in.len(), n, |q, i| f64::from(u8::from(lmi.e_in[q] == i)));
        let acl = &lmi.a_tilde - l * &lmi.c_bar;
        hinf_norm(acl.as_ref(), e_out.as_ref(), e_in.as_ref(), 1e-9).unwrap()
    };
    let h_synth = hinf_with(&s.gain().unwrap().l);
    let m = s.margin_of(LmiForm::Paper).unwrap();
    let cert = m.certificate.as_ref().expect("a verified margin");
    let h_cert = hinf_with(&solve(cert.p.as_ref(), cert.n.as_ref().unwrap().as_ref()));
    assert!(h_synth.stable && h_cert.stable, "{h_synth:?} {h_cert:?}");
    let (lo, hi) = (1.0 / h_synth.upper, 1.0 / h_cert.lower);
    assert!(
        lo * (1.0 - 1e-2) <= m.ell_max_verified && m.ell_max_verified <= hi * (1.0 + 1e-9),
        "margin ell {} outside the bounded-real bracket [{lo}, {hi}]",
        m.ell_max_verified
    );
    // The witness: the synthesised gain tolerates more than ell, so the margin exceeds 1.
    assert!(lo > s.ell, "the synthesised gain tolerates only {lo} against ell = {}", s.ell);
    assert!(m.margin >= lo / s.ell * (1.0 - 1e-2) && m.margin > 1.0, "margin {} vs {}", m.margin, lo / s.ell);
}

#[test]
fn almost_marginal_linear_mask_is_handled() {
    // A lightly damped oscillator as the "mask", phi = 0: ell = 0, the gamma block vanishes,
    // the margin is unbounded and the design is feasible with a verified certificate.
    let text = reference_with(
        "Phi = [\n  [0.0, -1.0, -1.0],\n  [1.0,  0.0,  0.0],\n  [0.0,  0.5, -0.5],\n]",
        "Phi = [\n  [-1e-9, -1.0, 0.0],\n  [1.0, -1e-9, 0.0],\n  [0.0, 0.0, -0.5],\n]",
    );
    let text = replace_once(&text, "phi = [\"0\", \"0\", \"-0.5*xi2^2\"]", "phi = [\"0\", \"0\", \"0\"]");
    let text = replace_once(&text, "xi0 = [0.1, 0.3, 0.0]", "xi0 = [0.1, 0.3, 0.2]");
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    assert_eq!(r.analysis.design_coordinates().lipschitz.upper, 0.0);
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    assert!(r.synthesis.margin().margin.is_infinite());
}

/// A mask that diverges from xi0 is unusable input: exit 2 from `synth` and `check` alike (before,
/// `synth` said 1 and `check` 2), naming `mask.xi0`, and nothing is written.
#[test]
fn diverging_mask_is_refused_with_exit_code_2_by_every_command() {
    let text = reference_with("phi = [\"0\", \"0\", \"-0.5*xi2^2\"]", "phi = [\"xi1^2\", \"0\", \"-0.5*xi2^2\"]");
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
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("diverges") && err.contains("mask.xi0"), "{err}");
    assert!(!dir.path().join("g.json").exists(), "nothing may be written");
    let check = Command::new(env!("CARGO_BIN_EXE_chaosmask")).arg("check").arg(&p).output().unwrap();
    assert_eq!(check.status.code(), Some(2), "{}", String::from_utf8_lossy(&check.stdout));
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
    let text = reference_with(
        "t_end = 60.0",
        &format!("t_end = 24.0\nnoise_std = 0.05\nruns = {runs}\nseed = 99\nfalse_alarm = 0.05"),
    );
    let text = replace_once(&text, "start = 40.0\nduration = 10.0", "start = 16.0\nduration = 6.0");
    let text = replace_once(&text, "start = 30.0\nM = 0.5", "start = 12.0\nM = 0.5");
    let d = design(&text);
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
    let det = s.detection.unwrap();
    let target = 0.05_f64;
    let sd = (2.0 * target * (1.0 - target) / runs as f64).sqrt();
    for (name, a) in [("replay", det.replay.into_iter().next().unwrap()), ("fdi", det.fdi.into_iter().next().unwrap())]
    {
        for (loop_name, l) in [("masked", &a.masked), ("unmasked", &a.unmasked)] {
            assert!(
                (l.false_alarm - target).abs() <= 2.58 * sd + 1.0 / runs as f64,
                "{name} {loop_name}: measured {} vs target {target}",
                l.false_alarm
            );
            // The reported interval is the 95 % Wilson score interval of k alarms in `runs`
            // validation runs, worked out here: centre (p + z^2 / 2R) / (1 + z^2 / R),
            // half-width z sqrt(p (1 - p) / R + z^2 / 4R^2) / (1 + z^2 / R). The code may round
            // the 97.5 % normal quantile 1.959964 to 1.96: that moves each end by about
            // 3.6e-5 * (half-width / z) < 2e-6 here; 1e-5 allows it and still tells a 95 %
            // interval from a 90 % or 99 % one (ends 0.005 apart).
            let (k, n, z) = ((l.false_alarm * runs as f64).round(), runs as f64, 1.959_963_984_540_054_f64);
            assert_eq!(k / n, l.false_alarm, "{name} {loop_name}: not a count over {runs} runs");
            let p = k / n;
            let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
            let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
            let want = [(centre - half).max(0.0), (centre + half).min(1.0)];
            for (got, want) in l.false_alarm_ci.iter().zip(want) {
                assert!((got - want).abs() < 1e-5, "{name} {loop_name}: CI {:?} vs Wilson {want:?}", l.false_alarm_ci);
            }
        }
    }
}
