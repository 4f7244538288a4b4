//! Detectability (docs/method.md §3.5): the PBH test on designs with an unobservable mask mode,
//! the cap such a mode puts on ell_max, and what `validate`, `synth` and the hints say.
//!
//! Two designs are written from the shipped lorenz-b747.toml:
//! - lorenz-xy: Lambda sees x and y only. The Lorenz z equation's linear part is `-b z`, decoupled
//!   from x and y, so `e_z` is an unobservable eigenvector of `Abar` with eigenvalue `-b`. It lies
//!   where `phi` acts (`phi_z = x y`) and is read by `phi` (`-x z`), so the cap is
//!   `(b - alpha) / 1` in both forms: ell_max <= b - alpha, by the argument of §3.5.
//! - sprott-b-xy: Sprott's case B (`x' = y z, y' = x - y, z' = 1 - x y`) seen through x and y:
//!   `e_z` is unobservable with eigenvalue 0, so the pair is not detectable.

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::lmi::Hint;
use common::replace_once;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

/// b of the shipped Lorenz design, as written in its file.
const B: f64 = 2.6666666666666665;

fn lorenz_xy(extra_lmi: &str) -> String {
    let text = std::fs::read_to_string("designs/lorenz-b747.toml").unwrap();
    let text = replace_once(&text, "[0.0, 1.0, 1.0],\n]", "[0.0, 1.0, 0.0],\n]");
    let text = replace_once(&text, "name = \"lorenz-b747\"", "name = \"lorenz-xy\"");
    replace_once(&text, "objective = \"feasibility\"\n", &format!("objective = \"feasibility\"\n{extra_lmi}"))
}

fn sprott_b_xy() -> String {
    let text = lorenz_xy("decay_rate = 0.1\n");
    let start = text.find("[mask]").unwrap();
    let end = text.find("[attractor]").unwrap();
    let mask = "[mask]\nstates = [\"x\", \"y\", \"z\"]\nPhi = [[0.0, 0.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.0, 0.0]]\n\
                phi = [\"y*z\", \"0\", \"1 - x*y\"]\nLambda = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]\nxi0 = [0.05, 0.05, 0.05]\n\n";
    let text = replace_once(&text, &text[start..end], mask);
    replace_once(&text, "name = \"lorenz-xy\"", "name = \"sprott-b-xy\"")
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn synth(path: &std::path::Path) -> chaosmask::SynthReport {
    let d = chaosmask::design::load(path).unwrap();
    chaosmask::pipeline::synth(&d, &AnalysisSettings::default(), &mut chaosmask::Quiet).unwrap()
}

/// The cap is (b - alpha) exactly, in the design's form; the verified ell_max of both forms lies
/// below it and, on this design, attains it to 1e-5 (measured: the bound of §3.5 is tight here).
#[test]
fn an_unobservable_lorenz_mode_caps_ell_max_at_b_minus_alpha_in_both_forms() {
    let dir = tempfile::tempdir().unwrap();
    for alpha in [0.0, 0.5] {
        let path = write(&dir, "lorenz-xy.toml", &lorenz_xy(&format!("decay_rate = {alpha}\n")));
        let r = synth(&path);
        let det = &r.analysis.design_coordinates().detectability;
        assert_eq!(det.modes.len(), 1, "{det:?}");
        let mode = &det.modes[0];
        assert!((mode.eigenvalue[0] + B).abs() < 1e-12 && mode.eigenvalue[1] == 0.0, "{mode:?}");
        assert!(mode.stable && det.detectable);
        // The direction is e_z (state 3 of xbar = (x, y, z, x1..x4)).
        assert!((mode.direction[2][0] - 1.0).abs() < 1e-12, "{:?}", mode.direction);
        let cap = r.synthesis.mode_cap.as_ref().expect("a cap");
        assert!((cap.ell_max - (B - alpha)).abs() < 1e-12, "alpha {alpha}: cap {}", cap.ell_max);
        assert_eq!(r.synthesis.margins.len(), 2);
        for m in &r.synthesis.margins {
            let ell_max = m.ell_max_verified;
            assert!(ell_max <= cap.ell_max * (1.0 + 1e-12), "{:?}: {ell_max} above the cap", m.form);
            assert!(ell_max >= cap.ell_max * (1.0 - 1e-5), "{:?}: {ell_max} well below the cap", m.form);
        }
        let cap_hint = r.hints.iter().find(|h| matches!(h, Hint::ModeCap { .. })).expect("a cap hint");
        let text = cap_hint.to_string();
        assert!(text.contains("direction z: 1.00000") && text.contains(&chaosmask::text::num(B - alpha)), "{text}");
        assert_eq!(text.contains("lower the decay rate"), alpha > 0.0, "{text}");
    }
}

/// The shipped Lorenz design sees z through Lambda: no unobservable mode, no cap. Only a design
/// kept infeasible on purpose may have one (thomas-b747.toml: two channels for Thomas' three
/// states leave a stable mode at -b), and then it must be detectable.
#[test]
fn the_shipped_designs_have_no_unobservable_mode() {
    let mut designs: Vec<_> = std::fs::read_dir("designs").unwrap().map(|e| e.unwrap().path()).collect();
    designs.sort();
    let mut with_modes = Vec::new();
    for p in designs.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let d = chaosmask::design::load(p).unwrap();
        let s = chaosmask::system::summarize(&d).unwrap();
        if d.check.expect == chaosmask::design::Expectation::Infeasible && !s.detectability.modes.is_empty() {
            assert!(s.detectability.detectable, "{}: {:?}", p.display(), s.detectability);
            with_modes.push(p.file_name().unwrap().to_string_lossy().into_owned());
            continue;
        }
        assert!(s.observable && s.detectability.modes.is_empty(), "{}: {:?}", p.display(), s.detectability);
    }
    assert_eq!(with_modes, ["thomas-b747.toml"]);
}

/// Sprott B seen through x and y: `e_z` at eigenvalue 0 is unobservable, so nothing can be
/// feasible. `validate` warns (exit 0), `synth` says so (exit 1), and the only hints are the
/// margin and the detectability: no scaling, other form or decay rate is suggested.
#[test]
fn a_mode_that_does_not_decay_is_diagnosed_and_no_hint_suggests_scaling() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(&dir, "sprott-b-xy.toml", &sprott_b_xy());
    let r = synth(&path);
    let det = &r.analysis.design_coordinates().detectability;
    assert!(!det.detectable, "{det:?}");
    let bad: Vec<_> = det.undetectable_modes().collect();
    assert_eq!(bad.len(), 1, "{det:?}");
    assert!(bad[0].eigenvalue[0].abs() < 1e-12 && (bad[0].direction[2][0] - 1.0).abs() < 1e-12, "{:?}", bad[0]);
    assert!(r.synthesis.outcome.feasible().is_none());
    assert_eq!(r.synthesis.mode_cap.as_ref().map(|c| c.ell_max), Some(0.0));
    assert!(r.hints.iter().any(|h| matches!(h, Hint::NotDetectable { .. })), "{:?}", r.hints);
    assert!(
        r.hints.iter().all(|h| matches!(h, Hint::NotDetectable { .. } | Hint::MarginBelowOne { .. })),
        "a hint that cannot help: {:?}",
        r.hints
    );

    let out = Command::new(BIN).args(["validate"]).arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(
        text.contains("warning: NOT detectable: unobservable and not decaying: mode lambda = 0, direction z: 1.00000"),
        "{text}"
    );

    let out = Command::new(BIN).args(["synth", "-q"]).arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("NOT detectable") && text.contains("rules out every ell"), "{text}");
    assert!(!text.contains("try a coordinate scaling"), "{text}");

    let out = Command::new(BIN).args(["synth", "-q", "--json"]).arg(&path).output().unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let json = if json.is_array() { json[0].clone() } else { json };
    assert_eq!(json["detectability"]["detectable"], false, "{}", json["detectability"]);
    assert_eq!(json["hints"][1]["hint"], "not-detectable", "{}", json["hints"]);
}
