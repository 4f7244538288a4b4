//! Feasible but unusable (issue 16, item 5): the findings on `||L||`, `cond(P)`, the fastest
//! observer pole against the simulation step and a beta at the end of its search range, each
//! against a figure computed here by a second route, and the `[check]` gates on them.

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::{Design, parse_design};
use chaosmask::lmi::settings::UsabilitySettings;
use chaosmask::lmi::usability::{Finding, findings};
use chaosmask::pipeline::synth;
use chaosmask::progress::Quiet;
use common::{REFERENCE, reference_with};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

fn design(text: &str) -> Design {
    parse_design(text.as_bytes(), Path::new("d.toml")).unwrap()
}

/// `check` on `text`: the exit code and the output.
fn check(text: &str) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("d.toml"), text).unwrap();
    let out = Command::new(BIN).args(["check", "d.toml"]).current_dir(dir.path()).output().unwrap();
    (out.status.code(), format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
}

#[test]
fn the_findings_match_figures_computed_independently() {
    let d = design(REFERENCE);
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let s = &r.synthesis;
    // The shipped limits find nothing on the reference design.
    assert!(r.findings.is_empty(), "{:?}", r.findings);
    // ||L|| by nalgebra's SVD, cond(P) by nalgebra's symmetric eigensolver, the fastest pole by
    // nalgebra's Schur form of Abar - L Cbar: each a second algorithm.
    let g = s.gain().unwrap();
    let l = nalgebra::DMatrix::from_fn(g.l.nrows(), g.l.ncols(), |i, j| g.l[(i, j)]);
    let norm = l.singular_values().max();
    let (cert, _) = s.outcome.feasible().unwrap();
    let p = nalgebra::DMatrix::from_fn(cert.p.nrows(), cert.p.ncols(), |i, j| cert.p[(i, j)]);
    let eig = p.symmetric_eigenvalues();
    let cond = eig.max() / eig.min();
    let sys = &r.analysis.design_coordinates().system;
    let acl = &sys.a_bar - &g.l * &sys.c_bar;
    let a = nalgebra::DMatrix::from_fn(acl.nrows(), acl.ncols(), |i, j| acl[(i, j)]);
    let fastest = a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    let tight = UsabilitySettings { max_gain_norm: 0.5 * norm, max_cond_p: 0.5 * cond, max_pole_step: 1e-3 };
    let f = findings(s, 1e-3, &[(2, 100.0)], &tight);
    assert_eq!(f.len(), 4, "{f:?}");
    for x in &f {
        match x {
            Finding::LargeGain { norm: n, .. } => assert!((n / norm - 1.0).abs() < 1e-9, "{n} vs {norm}"),
            Finding::IllConditionedP { cond: c, .. } => assert!((c / cond - 1.0).abs() < 1e-6, "{c} vs {cond}"),
            Finding::FastPole { product, .. } => assert!((product / (fastest * 1e-3) - 1.0).abs() < 1e-9),
            Finding::BetaAtRangeEnd { coordinate, beta } => assert_eq!((*coordinate, *beta), (2, 100.0)),
        }
        assert!(!x.to_string().is_empty());
    }
}

#[test]
fn a_step_too_coarse_for_the_fastest_pole_is_a_warning_and_a_gate() {
    // The reference gain's fastest poles are -1.46 +- 57.9j (|lambda| about 57.9); at dt = 0.05
    // the product is about 2.9, beyond RK4's real-axis limit 2.785 and the warning's 1.
    let coarse = reference_with("dt = 1e-3", "dt = 0.05");
    let r = synth(&design(&coarse), &AnalysisSettings::default(), &mut Quiet).unwrap();
    let fast = r.findings.iter().find_map(|f| match f {
        Finding::FastPole { product, .. } => Some(*product),
        _ => None,
    });
    assert!(fast.is_some_and(|p| (2.85..2.95).contains(&p)), "{:?}", r.findings);
    let (code, out) =
        check(&reference_with("[check]\n", "[check]\nmax_pole_step = 1.0\n").replace("dt = 1e-3", "dt = 0.05"));
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("above max_pole_step = 1"), "{out}");
    let (code, out) = check(&reference_with("[check]\n", "[check]\nmax_pole_step = 1.0\n"));
    assert_eq!(code, Some(0), "{out}");
}

#[test]
fn cond_p_and_the_beta_range_are_gated() {
    let (code, out) = check(&reference_with("[check]\n", "[check]\nmax_cond_p = 1.5\n"));
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("exceeds max_cond_p = 1.5"), "{out}");
    let (code, out) = check(&reference_with("[check]\n", "[check]\nmax_cond_p = 1e12\n"));
    assert_eq!(code, Some(0), "{out}");
    // The beta-search design's margin grows with beta, so its search stops at the range end.
    let beta = std::fs::read_to_string("designs/b747-rossler-beta-search.toml").unwrap();
    let r = synth(&design(&beta), &AnalysisSettings::default(), &mut Quiet).unwrap();
    assert!(r.findings.iter().any(|f| matches!(f, Finding::BetaAtRangeEnd { .. })), "{:?}", r.findings);
    let (code, out) = check(&beta.replacen("[check]\n", "[check]\nbeta_inside_range = true\n", 1));
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("at the end of its range"), "{out}");
}

#[test]
fn synth_says_when_a_design_margin_leaves_the_box_below_its_estimate() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("d.toml"), reference_with("[attractor]\n", "[attractor]\nmargin = 0.0\n")).unwrap();
    let out = Command::new(BIN).args(["synth", "d.toml"]).current_dir(dir.path()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("warning: attractor.margin = 0 leaves the box below the extreme-value estimate"), "{text}");
    let out = Command::new(BIN).args(["synth", "d.toml", "--json"]).current_dir(dir.path()).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["box_warnings"][0].as_str().unwrap().contains("below the extreme-value estimate"), "{v}");
    // Without the key the box used is the estimate, and there is nothing to warn about.
    let out = Command::new(BIN).args(["synth", "--json", "designs/b747-rossler.toml"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["box_warnings"], serde_json::json!([]));
}
