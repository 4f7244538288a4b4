//! The Riccati route (src/lmi/riccati.rs) against a second algorithm: Clarabel's SDP on the same
//! LMI, and the Hamiltonian level-set H-infinity norm (the bounded-real lemma), on the reference
//! design and on a 64-state plant where it replaces the SDP.

use chaosmask::analysis::{AnalysisSettings, CoordinateAnalysis, analyze};
use chaosmask::design::{LmiForm, LmiSettings, ScalingMode, load, parse_design};
use chaosmask::lmi::tradeoff::decay_tradeoff;
use chaosmask::lmi::{
    LmiStatus, ObserverLmi, RICCATI_ABOVE_DIM, gain_figures, riccati_certificate, solve_lmi, synthesize,
};
use chaosmask::numerics::hinf::hinf_norm;
use chaosmask::numerics::linalg::solve;
use chaosmask::pipeline::{Quiet, synth};
use chaosmask::scaling::Scaling;
use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn reference() -> (CoordinateAnalysis, CoordinateAnalysis) {
    let d = load(Path::new("designs/b747-rossler.toml")).unwrap();
    let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
    let a = analyze(&d, Some(&sc), &AnalysisSettings::default()).unwrap();
    (a.unscaled.clone(), a.scaled.clone().unwrap())
}

/// `||E_in' (sI - Acl)^-1 E_out||_inf` of the LMI's data for a closed loop `acl`.
fn hinf_of(lmi: &ObserverLmi, acl: &Mat<f64>) -> (f64, f64) {
    let n = lmi.n();
    let e_out = Mat::from_fn(n, lmi.r(), |i, q| f64::from(u8::from(lmi.e_out[q] == i)));
    let e_in = Mat::from_fn(lmi.e_in.len(), n, |q, i| f64::from(u8::from(lmi.e_in[q] == i)));
    let h = hinf_norm(acl.as_ref(), e_out.as_ref(), e_in.as_ref(), 1e-10).unwrap();
    (h.lower, h.upper)
}

#[test]
fn riccati_gain_passes_the_bounded_real_test_where_the_sdp_is_feasible() {
    let (unscaled, scaled) = reference();
    for (c, form) in [(&scaled, LmiForm::Paper), (&scaled, LmiForm::Structured), (&unscaled, LmiForm::Structured)] {
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, form, 0.0, 1e-6);
        let ell = c.lipschitz.upper;
        let (sdp, _, _) = solve_lmi(&lmi, ell.powi(-2), |_, _| {}).unwrap();
        assert_eq!(sdp.status, LmiStatus::Feasible, "{form:?}: {}", sdp.message);
        let (cert, ev) = riccati_certificate(&lmi, ell.powi(-2)).unwrap().expect("the Riccati route finds it too");
        assert!(cert.passed && cert.max_eig_lmi < 0.0 && cert.min_eig_p > 0.0);
        assert!(ev.rho > 0.0 && ev.relative_residual < 1e-10, "{ev:?}");
        // N = (rho / 2) Cbar' by construction; L = P^-1 N must then make ||.||_inf < 1 / ell.
        let n = cert.n.as_ref().unwrap();
        let l = solve(cert.p.as_ref(), n.as_ref());
        let acl = &lmi.a_tilde - &l * &lmi.c_bar;
        let (_, upper) = hinf_of(&lmi, &acl);
        assert!(upper < 1.0 / ell, "{form:?}: ||.||_inf <= {upper} but 1 / ell = {}", 1.0 / ell);
        let g = gain_figures(&lmi, l).unwrap();
        assert!(g.hurwitz && g.ell_tolerated > ell);
    }
}

#[test]
fn riccati_route_never_certifies_what_the_sdp_proves_infeasible() {
    // The unscaled paper form is infeasible with a checked infeasibility certificate.
    let (unscaled, _) = reference();
    let lmi = ObserverLmi::new(&unscaled.system, &unscaled.mask.phi, LmiForm::Paper, 0.0, 1e-6);
    let gamma = unscaled.lipschitz.upper.powi(-2);
    let (sdp, _, _) = solve_lmi(&lmi, gamma, |_, _| {}).unwrap();
    assert_eq!(sdp.status, LmiStatus::Infeasible, "{}", sdp.message);
    assert!(riccati_certificate(&lmi, gamma).unwrap().is_none());
}

#[test]
fn given_gain_is_certified_up_to_its_hinf_norm() {
    // For a fixed gain the LMI in P holds iff gamma > ||E_in'(sI - Acl)^-1 E_out||_inf^2
    // (bounded-real lemma): the route must certify just above the level-set method's upper
    // bound and can never certify below its lower bound.
    let (_, scaled) = reference();
    let d = load(Path::new("designs/b747-rossler-paper-gain.toml")).unwrap();
    let l = d.observer_gain.unwrap();
    for form in [LmiForm::Paper, LmiForm::Structured] {
        let lmi = ObserverLmi::new(&scaled.system, &scaled.mask.phi, form, 0.0, 1e-6).for_gain(&l);
        let (lower, upper) = hinf_of(&lmi, &lmi.a_tilde);
        let above = (upper * 1.01).powi(2);
        let (cert, ev) = riccati_certificate(&lmi, above).unwrap().expect("certified just above the norm");
        assert!(cert.passed && ev.rho == 0.0);
        assert!(riccati_certificate(&lmi, (lower * 0.999).powi(2)).unwrap().is_none());
    }
}

/// A seeded 64-state plant (stable, two dense outputs) with the bench's Rossler mask.
fn plant_64() -> String {
    let nx = 64;
    let mut rng = ChaCha8Rng::seed_from_u64(64);
    let row = |rng: &mut ChaCha8Rng, i: Option<usize>| {
        let v: Vec<String> = (0..nx)
            .map(|j| {
                let x = rng.random_range(-1.0..1.0) / 8.0 - if Some(j) == i { 2.0 } else { 0.0 };
                format!("{x:e}")
            })
            .collect();
        format!("[{}]", v.join(", "))
    };
    let a: Vec<String> = (0..nx).map(|i| row(&mut rng, Some(i))).collect();
    let c: Vec<String> = (0..2).map(|_| row(&mut rng, None)).collect();
    let b: Vec<String> = (0..nx).map(|i| format!("[{}]", if i == 0 { 1.0 } else { 0.0 })).collect();
    format!(
        r#"name = "plant-64"
[plant]
A = [{}]
B = [{}]
C = [{}]
[mask]
states = ["xi1", "xi2", "xi3"]
Phi = [[0.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.5, -0.5]]
phi = ["0", "0", "-0.5*xi2^2"]
Lambda = [[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]]
xi0 = [0.1, 0.3, 0.0]
[scaling]
beta = 100.0
coordinate = 3
mode = "mask"
"#,
        a.join(", "),
        b.join(", "),
        c.join(", ")
    )
}

#[test]
fn a_64_state_design_is_synthesised_by_the_riccati_route_and_checked_independently() {
    let d = parse_design(plant_64().as_bytes(), Path::new("plant-64.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let s = &r.synthesis;
    let coords = r.analysis.design_coordinates();
    let lmi = ObserverLmi::new(&coords.system, &coords.mask.phi, s.form, 0.0, s.eps);
    assert!(lmi.dim() > RICCATI_ABOVE_DIM);
    assert_eq!(s.outcome.status, LmiStatus::Feasible, "{}", s.outcome.message);
    assert!(s.outcome.riccati.is_some() && s.outcome.solver.iterations == 0, "no SDP was needed");
    // The level-set H-infinity norm of the gain's error system, a second algorithm.
    let g = s.outcome.gain.as_ref().unwrap();
    let (lower, upper) = hinf_of(&lmi, &(&lmi.a_tilde - &g.l * &lmi.c_bar));
    assert!(upper < 1.0 / s.ell, "||.||_inf <= {upper}, 1 / ell = {}", 1.0 / s.ell);
    // The margin: the eps floor certified by the route; its certificate's gain must tolerate
    // what it claims by the bounded-real test too.
    let m = s.margin();
    assert!(m.riccati.is_some() && m.limited_by_eps && m.solves == 0);
    assert!(m.ell_max_verified >= 999.0 && m.ell_max_verified <= m.ell_max_estimate, "{m:?}");
    let cert = m.certificate.as_ref().unwrap();
    let lm = solve(cert.p.as_ref(), cert.n.as_ref().unwrap().as_ref());
    let (_, upper_m) = hinf_of(&lmi, &(&lmi.a_tilde - &lm * &lmi.c_bar));
    assert!(upper_m < 1.0 / cert.ell, "{upper_m} vs {}", 1.0 / cert.ell);
    // The synthesised gain, given back as the design's gain, is certified with rho = 0.
    let given = synthesize(coords, &LmiSettings::default(), Some(&g.l)).unwrap();
    assert_eq!(given.outcome.status, LmiStatus::Feasible, "{}", given.outcome.message);
    assert_eq!(given.outcome.riccati.as_ref().map(|e| e.rho), Some(0.0));
    // Its margin is the bounded-real value 1 / ||.||_inf, certified within the route's slack.
    let gm = given.margin();
    assert!(gm.riccati.is_some() && gm.solves == 0 && !gm.limited_by_eps);
    assert!(gm.ell_max_verified <= 1.0 / lower && gm.ell_max_verified >= 1.0 / (upper * 1.1), "{gm:?}");
    assert!((gm.ell_max_estimate * lower - 1.0).abs() < 1e-12);
}

#[test]
fn the_decay_rate_tradeoff_of_a_64_state_design_uses_the_route_and_each_row_is_checked() {
    let d = parse_design(plant_64().as_bytes(), Path::new("plant-64.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let coords = r.analysis.design_coordinates();
    let alphas = [0.0, 0.2];
    let rows = decay_tradeoff(coords, &LmiSettings::default(), &alphas).unwrap();
    for (row, alpha) in rows.iter().zip(alphas) {
        assert!(row.by_riccati && row.status == LmiStatus::Feasible, "{row:?}");
        // The certified decay rate: every observer pole left of -alpha.
        assert!(row.slowest_pole.unwrap() < -alpha, "{row:?}");
        assert!(row.margin > 1.0);
    }
}

#[test]
fn synth_and_check_on_a_64_state_design_file_name_the_route() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plant-64.toml");
    std::fs::write(&path, plant_64()).unwrap();
    let bin = env!("CARGO_BIN_EXE_chaosmask");
    let out = std::process::Command::new(bin).args(["synth", "--json"]).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let v = if v.is_array() { v[0].clone() } else { v };
    assert_eq!(v["lmi"]["status"], "feasible");
    assert_eq!(v["lmi"]["solver"]["status"], "not needed (Riccati route)");
    assert!(v["lmi"]["riccati"]["rho"].as_f64().unwrap() > 0.0, "{}", v["lmi"]);
    assert_eq!(v["lmi"]["margins"][0]["method"], "riccati");
    assert!(v["lmi"]["max_eig_lmi"].as_f64().unwrap() < 0.0);
    let out = std::process::Command::new(bin).args(["check", "-q"]).arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
}
