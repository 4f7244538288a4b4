//! The known-structure adversary (docs/method.md §11) on the reference design: the
//! eavesdropper's observer with the exact key reproduces the receiver's estimate (a second
//! implementation of the same observer, driven by the recording); its error grows linearly
//! with a small key error; a one-parameter key whose innovation landscape is unimodal is
//! recovered; and a tiny budget reports failure.

use crate::common;

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::parse_design;
use chaosmask::key::KeyStudy;
use chaosmask::pipeline::{adversary, synth};
use std::path::Path;

/// The reference design with `key` as its `[key]` section, studied.
fn study(key: &str) -> KeyStudy {
    let text = common::reference_with_key(&format!("[key]\n{key}\n"));
    let d = parse_design(text.as_bytes(), Path::new("ref-key.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    adversary(&d, &r, 2, &mut Quiet).unwrap()
}

#[test]
fn a_one_parameter_key_with_a_unimodal_landscape_is_recovered_and_a_tiny_budget_is_not() {
    let k = study("secret = [\"Lambda(2,2)\"]\ndirections = 0\n[key.recovery]\nstarts = 4\nevaluations = 60");
    assert_eq!(k.parameters, ["Lambda(2,2)"]);
    assert_eq!(k.values, [2.0]);
    // With the exact key the eavesdropper's observer is the receiver's: it reproduces the
    // receiver's estimate to the recording's interpolation (measured 4e-6 of its RMS).
    assert!(k.floor < 1e-4, "{}", k.floor);
    // A small key error moves the estimate in proportion (first order): doubling delta doubles
    // the error, where the error is well above the floor and below saturation.
    let c = &k.curves[0];
    let pairs: Vec<(f64, f64)> = k.deltas.iter().copied().zip(c.relative_error.iter().copied()).collect();
    let (d1, e1) = pairs.iter().copied().find(|&(_, e)| e > 100.0 * k.floor).expect("above the floor");
    let (d2, e2) = pairs.iter().copied().find(|&(d, _)| d > 1.9 * d1).unwrap();
    let slope = (e2 / e1).ln() / (d2 / d1).ln();
    assert!((slope - 1.0).abs() < 0.1, "error ~ delta^{slope} between {d1} and {d2}");
    // The landscape along the parameter is unimodal on its grid with its minimum at the truth
    // (below -10 % the eavesdropper's observer is unstable: an infinite cost).
    let (name, axis, cost) = &k.recovery.landscape;
    assert_eq!(name, "Lambda(2,2)");
    let kmin = (0..cost.len()).min_by(|&a, &b| cost[a].total_cmp(&cost[b])).unwrap();
    assert!(axis[kmin].abs() <= 1.01 * (axis[1] - axis[0]), "minimum at {}", axis[kmin]);
    assert!(cost[..=kmin].windows(2).all(|w| w[0] >= w[1]), "{cost:?}");
    assert!(cost[kmin..].windows(2).all(|w| w[0] <= w[1]), "{cost:?}");
    let r = &k.recovery;
    assert!(r.parameters_recovered && r.parameter_error < 1e-2, "{r:?}");
    assert!(r.state_recovered, "{}", r.plant_error);
    assert!(r.evaluations <= r.starts * r.budget);
    // One evaluation per start: the starts themselves, nowhere near the truth.
    let tiny = study("secret = [\"Lambda(2,2)\"]\ndirections = 0\n[key.recovery]\nstarts = 2\nevaluations = 1");
    let r = &tiny.recovery;
    assert_eq!(r.evaluations, 2);
    assert!(!r.parameters_recovered && r.parameter_error > 1e-2, "{r:?}");
}

/// The gate and the report read the same study: `max_key_tolerance` below the measured
/// tolerance fails, `recovery_fails` fails when the attack succeeds, and the report has the
/// section with both figures.
#[test]
fn check_gates_on_the_study_and_the_report_renders_it() {
    let key = "[key]\nsecret = [\"Lambda(2,2)\"]\ndirections = 0\n[key.recovery]\nstarts = 4\nevaluations = 60\n";
    let gate = "[check]\nmax_key_tolerance = 1e-3\nrecovery_fails = true\n";
    let text = common::replace_once(&common::reference_with_key(key), "[check]\n", gate);
    let d = parse_design(text.as_bytes(), Path::new("gate.toml")).unwrap();
    let c = chaosmask::check::check_design(&d);
    let msg = c.failures.join("; ");
    assert!(msg.contains("above max_key_tolerance = 0.001") && msg.contains("recovery_fails"), "{msg}");
    let full = chaosmask::pipeline::full(&d, &AnalysisSettings::default(), &Default::default(), &mut Quiet).unwrap();
    let inputs = chaosmask::report::ReportInputs::from_full(&d, &full);
    let rep = chaosmask::report::build(&inputs).unwrap();
    assert!(rep.markdown.contains("## Known-structure adversary"), "no section");
    assert!(rep.markdown.contains("; recovery: recovered in "), "no verdict");
    for f in ["key_sensitivity.svg", "key_landscape.svg"] {
        assert!(rep.figures.iter().any(|g| g.file == f), "{f}");
    }
}

/// The gradient method (L-BFGS on central differences) on the same one-parameter key: it
/// recovers the parameter as the simplex does, and a one-evaluation budget stops it at its
/// start (the gradient's first difference would be the second evaluation).
#[test]
fn the_gradient_method_recovers_the_one_parameter_key_within_its_budget() {
    let k = study(
        "secret = [\"Lambda(2,2)\"]\ndirections = 0\n[key.recovery]\nstarts = 4\nevaluations = 60\nmethod = \"lbfgs\"",
    );
    let r = &k.recovery;
    assert!(r.parameters_recovered && r.parameter_error < 1e-2, "{r:?}");
    assert!(r.state_recovered, "{}", r.plant_error);
    assert!(r.evaluations <= r.starts * r.budget, "{} evaluations over {} x {}", r.evaluations, r.starts, r.budget);
    let tiny = study(
        "secret = [\"Lambda(2,2)\"]\ndirections = 0\n[key.recovery]\nstarts = 2\nevaluations = 1\nmethod = \"lbfgs\"",
    );
    let r = &tiny.recovery;
    assert_eq!(r.evaluations, 2);
    assert!(!r.parameters_recovered && r.parameter_error > 1e-2, "{r:?}");
}
