//! Evidence gates (issue 23): a verdict is never stronger than its evidence.
//!
//! - The mask's largest Lyapunov exponent is estimated along the box's trajectory and read at
//!   three standard errors: checked against exact values (a linear mask `xi' = -xi + c`, whose
//!   exponent is -1; a Van der Pol limit cycle, whose exponent is 0) and the literature value
//!   for the Lorenz attractor (0.9056, Wolf, Swift, Swinney and Vastano 1985; Sprott 2003).
//! - A box from a horizon too short to have visited the attractor, and a mask that settles, make
//!   a feasible LMI "unverified": `synth` exits 1 and writes no gain, `check` fails.
//! - A solver failure next to a verified margin certificate: the certificate decides (it proves
//!   the LMI at the design's smaller `ell`), and no hint says "margin < 1".

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::attractor::MaskDynamics;
use chaosmask::design::parse_design;
use chaosmask::lmi::{Hint, LmiStatus, SolveRoute};
use chaosmask::progress::Quiet;
use common::{REFERENCE, replace_once};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

/// The reference mask replaced by `xi' = -xi + (1, 1, 1)`: every trajectory settles at
/// `(1, 1, 1)`, and the exact Lyapunov exponents are all -1.
fn settling(transient: &str, horizon: &str) -> String {
    let t = replace_once(
        REFERENCE,
        "Phi = [\n  [0.0, -1.0, -1.0],\n  [1.0,  0.0,  0.0],\n  [0.0,  0.5, -0.5],\n]\nphi = [\"0\", \"0\", \"-0.5*xi2^2\"]",
        "Phi = [\n  [-1.0, 0.0, 0.0],\n  [0.0, -1.0, 0.0],\n  [0.0, 0.0, -1.0],\n]\nphi = [\"1\", \"1\", \"1\"]",
    );
    let t = replace_once(&t, "transient = 100.0", &format!("transient = {transient}"));
    replace_once(&t, "horizon = 2000.0", &format!("horizon = {horizon}"))
}

/// A Van der Pol oscillator (mu = 1) as the mask: a stable limit cycle, exponent exactly 0.
fn van_der_pol() -> String {
    let t = replace_once(
        REFERENCE,
        "states = [\"xi1\", \"xi2\", \"xi3\"]\nPhi = [\n  [0.0, -1.0, -1.0],\n  [1.0,  0.0,  0.0],\n  [0.0,  0.5, -0.5],\n]\nphi = [\"0\", \"0\", \"-0.5*xi2^2\"]\nLambda = [\n  [1.0, 0.0, 0.0],\n  [0.0, 2.0, 1.0],\n]\nxi0 = [0.1, 0.3, 0.0]",
        "states = [\"xi1\", \"xi2\"]\nPhi = [[0.0, 1.0], [-1.0, 1.0]]\nphi = [\"0\", \"-xi1^2*xi2\"]\nLambda = [[1.0, 0.0], [0.0, 1.0]]\nxi0 = [0.1, 0.3]",
    );
    replace_once(&t, "[scaling]\nbeta = 100.0\ncoordinate = 3\nmode = \"mask\"\n", "")
}

fn box_of(text: &str) -> chaosmask::attractor::AttractorBox {
    let d = parse_design(text.as_bytes(), Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"));
    chaosmask::analysis::measure_box(&d).unwrap()
}

fn run(args: &[&str], text: &str) -> (Option<i32>, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("d.toml"), text).unwrap();
    let out = Command::new(BIN).args(args).arg("d.toml").current_dir(dir.path()).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.code(), text, dir)
}

#[test]
fn the_lorenz_exponent_matches_the_literature() {
    let d = chaosmask::design::load(Path::new("designs/lorenz-b747.toml")).unwrap();
    let l = chaosmask::analysis::measure_box(&d).unwrap().lyapunov;
    // Wolf et al. (1985) and Sprott (2003): 0.9056 for sigma = 10, rho = 28, beta = 8/3. The
    // estimate's own error is its standard error over 20 blocks (about 0.004 here); 0.005 more
    // allows for the finite horizon's bias.
    assert!((l.exponent - 0.9056).abs() < 3.0 * l.std_error + 0.005, "{l}");
    assert_eq!(l.dynamics, MaskDynamics::Chaotic);
}

#[test]
fn every_shipped_mask_is_shown_chaotic() {
    for entry in std::fs::read_dir("designs").unwrap() {
        let p = entry.unwrap().path();
        // designs/data/ holds the data files of designs/b747-rossler-files.toml.
        if p.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let d = chaosmask::design::load(&p).unwrap();
        // A map mask's exponent is the map's, per step (tests/digital_maps.rs against Henon's).
        if d.protocol.digital().is_some_and(|p| p.integrator == chaosmask::poly::map::Integrator::Map) {
            let r = chaosmask::pipeline::digital(&d, &mut chaosmask::Quiet).unwrap();
            assert!(r.map_box.is_some_and(|b| b.lyapunov.chaotic), "{}", p.display());
            continue;
        }
        let l = chaosmask::analysis::measure_box(&d).unwrap().lyapunov;
        assert_eq!(l.dynamics, MaskDynamics::Chaotic, "{}: {l}", p.display());
        assert!(l.exponent - 3.0 * l.std_error > 0.0 && l.lyapunov_times >= 20.0, "{}: {l}", p.display());
    }
}

#[test]
fn a_settling_mask_has_exponent_minus_one_and_is_refused() {
    let text = settling("100.0", "2000.0");
    let l = box_of(&text).lyapunov;
    // J = -I everywhere: every block's rate is exactly -1 (up to the integrator's 1e-6).
    assert!((l.exponent + 1.0).abs() < 1e-6 && l.std_error < 1e-6, "{l}");
    assert_eq!(l.dynamics, MaskDynamics::Settles);
    let (code, out, dir) = run(&["synth", "-o", "gain.json"], &text);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.starts_with("b747-rossler: unverified\n  mask: not chaotic: the mask settles"), "{out}");
    assert!(out.contains("gives no protection"), "{out}");
    assert!(!dir.path().join("gain.json").exists(), "no gain file for an unverified design");
    let (code, out, _) = run(&["check"], &text);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.starts_with("FAIL") && out.contains("not verified: the LMI holds for the measured box, but not chaotic")
    );
    let (code, out, _) = run(&["synth", "--json"], &text);
    assert_eq!(code, Some(1));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!((v["status"].as_str(), v["lmi"]["status"].as_str()), (Some("unverified"), Some("feasible")));
    assert_eq!(v["mask"]["dynamics"], "settles");
}

#[test]
fn a_limit_cycle_is_read_as_regular() {
    let l = box_of(&van_der_pol()).lyapunov;
    // The exponent of a limit cycle is 0; over 2000 s the estimate stays within 2e-3 of it.
    assert!(l.exponent.abs() < 2e-3, "{l}");
    assert!(l.crossings > 100.0, "{l}");
    assert_eq!(l.dynamics, MaskDynamics::Regular);
    assert!(l.to_string().contains("periodic or quasi-periodic orbit"));
}

#[test]
fn a_horizon_too_short_to_visit_the_attractor_is_refused() {
    // The case: a horizon of 1e-6 s gave "feasible" and PASS.
    let text = replace_once(
        &replace_once(REFERENCE, "horizon = 2000.0", "horizon = 1e-6"),
        "transient = 100.0",
        "transient = 0.0",
    );
    let l = box_of(&text).lyapunov;
    assert_eq!(l.dynamics, MaskDynamics::HorizonTooShort, "{l}");
    let (code, out, _) = run(&["synth"], &text);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("attractor.horizon = 1e-6 s is too short to have visited the attractor"), "{out}");
    let (code, out, _) = run(&["check"], &text);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.starts_with("FAIL"));
    // 100 s (about 9 e-foldings at the Rossler mask's 0.094 /s) is still not enough; the
    // default 2000 s is (every_shipped_mask_is_shown_chaotic).
    let text = replace_once(REFERENCE, "horizon = 2000.0", "horizon = 100.0");
    assert!(!box_of(&text).lyapunov.dynamics.is_chaotic());
}

#[test]
fn a_verified_margin_certificate_decides_when_the_solver_fails() {
    // xi' = -xi with the Rossler phi: after 25 s the box is about 1e-11 wide, ell about 4e-14,
    // gamma about 5e26, where Clarabel stops with InsufficientProgress. The paper form's margin
    // certificate at ell_max = 1 proves the LMI at that ell (gamma enters only as -gamma I).
    let text = replace_once(
        REFERENCE,
        "Phi = [\n  [0.0, -1.0, -1.0],\n  [1.0,  0.0,  0.0],\n  [0.0,  0.5, -0.5],\n]",
        "Phi = [\n  [-1.0, 0.0, 0.0],\n  [0.0, -1.0, 0.0],\n  [0.0, 0.0, -1.0],\n]",
    );
    let text = replace_once(
        &replace_once(&text, "transient = 100.0", "transient = 25.0"),
        "horizon = 2000.0",
        "horizon = 100.0",
    );
    let d = parse_design(text.as_bytes(), Path::new("t.toml")).unwrap();
    let r = chaosmask::pipeline::synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let s = &r.synthesis;
    assert_eq!(s.outcome.status(), LmiStatus::Feasible, "{}", s.outcome);
    let SolveRoute::Margin(e) = &s.outcome.route else { panic!("not settled by the margin: {}", s.outcome) };
    assert!(e.ell_max_verified >= s.ell && e.superseded.contains("InsufficientProgress"), "{e:?}");
    assert!(!r.hints.iter().any(|h| matches!(h, Hint::MarginBelowOne { .. })), "{:?}", r.hints);
    // The gain is the certificate's: Abar - L Cbar is Hurwitz (nalgebra's Schur form, not the
    // library's eigensolver).
    let g = s.gain().unwrap();
    let sys = &r.analysis.design_coordinates().system;
    let n = sys.n();
    let acl = nalgebra::DMatrix::from_fn(n, n, |i, j| {
        sys.a_bar[(i, j)] - (0..sys.ny()).map(|k| g.l[(i, k)] * sys.c_bar[(k, j)]).sum::<f64>()
    });
    let abscissa = acl.complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    assert!(abscissa < 0.0, "{abscissa}");
    // The mask itself settles, so the design's own verdict stays "unverified".
    assert_eq!(r.status(), LmiStatus::Unverified);
}
