//! The Riccati route (src/lmi/riccati.rs) against a second algorithm: Clarabel's SDP on the same
//! LMI, and the Hamiltonian level-set H-infinity norm (the bounded-real lemma), on the reference
//! design and on a 64-state plant where it replaces the SDP.

use crate::common;

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::{LmiForm, LmiSettings, load, parse_design};
use chaosmask::lmi::feasibility::sdp;
use chaosmask::lmi::riccati::riccati_certificate;
use chaosmask::lmi::tradeoff::decay_tradeoff;
use chaosmask::lmi::{LmiStatus, ObserverLmi, Route, synthesize};
use chaosmask::numerics::hinf::hinf_norm;
use chaosmask::numerics::linalg::{solve, sym_eigenvalues};
use chaosmask::pipeline::synth;
use common::{Input, PlantSpec, Shift, design_text, random_plant, reference_coordinates as reference};
use faer::Mat;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// `||E_in' (sI - Acl)^-1 E_out||_inf` of the LMI's data for a closed loop `acl`.
fn hinf_of(lmi: &ObserverLmi, acl: &Mat<f64>) -> (f64, f64) {
    let n = lmi.n();
    let e_out = Mat::from_fn(n, lmi.r(), |i, q| f64::from(u8::from(lmi.e_out[q] == i)));
    let e_in = Mat::from_fn(lmi.e_in.len(), n, |q, i| f64::from(u8::from(lmi.e_in[q] == i)));
    let h = hinf_norm(acl.as_ref(), e_out.as_ref(), e_in.as_ref(), 1e-10).unwrap();
    (h.lower, h.upper)
}

/// Largest eigenvalue of the LMI matrix `[[P At + At' P - N C - C' N' + E_in E_in', P E_out],
/// [E_out' P, -gamma I]]` and smallest of `P`, assembled here from the formula (a route
/// independent of the crate's `assemble` and `verify`).
fn eigs_by_hand(lmi: &ObserverLmi, p: &Mat<f64>, n: Option<&Mat<f64>>, gamma: f64) -> (f64, f64) {
    let d = lmi.n();
    let e_out = Mat::from_fn(d, lmi.r(), |i, q| f64::from(u8::from(lmi.e_out[q] == i)));
    let e_in = Mat::from_fn(d, lmi.e_in.len(), |i, q| f64::from(u8::from(lmi.e_in[q] == i)));
    let mut x = p * &lmi.a_tilde + lmi.a_tilde.transpose() * p + &e_in * e_in.transpose();
    if let Some(n) = n {
        x = &x - n * &lmi.c_bar - lmi.c_bar.transpose() * n.transpose();
    }
    let pe = p * &e_out;
    let r = lmi.r();
    let m = Mat::from_fn(d + r, d + r, |i, j| match (i < d, j < d) {
        (true, true) => 0.5 * (x[(i, j)] + x[(j, i)]),
        (true, false) => pe[(i, j - d)],
        (false, true) => pe[(j, i - d)],
        (false, false) => -gamma * f64::from(u8::from(i == j)),
    });
    let ev = sym_eigenvalues(m.as_ref()).unwrap();
    let evp = sym_eigenvalues(p.as_ref()).unwrap();
    (*ev.last().unwrap(), evp[0])
}

#[test]
fn riccati_gain_passes_the_bounded_real_test_where_the_sdp_is_feasible() {
    let (unscaled, scaled) = reference();
    for (c, form) in [(scaled, LmiForm::Paper), (scaled, LmiForm::Structured), (unscaled, LmiForm::Structured)] {
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, form, 0.0, 1e-6);
        let ell = c.lipschitz.upper;
        let s = LmiSettings::default();
        let by_sdp = sdp(&lmi, ell.powi(-2), &s).unwrap();
        assert_eq!(by_sdp.found.status(), LmiStatus::Feasible, "{form:?}: {by_sdp}");
        let (cert, ev) = riccati_certificate(&lmi, ell.powi(-2), &s.riccati).expect("the Riccati route finds it too");
        // A backward-stable solve of this 14- or 20-dimensional Hamiltonian leaves a relative
        // residual near 1e-16 times its conditioning; 1e-10 allows a conditioning of 1e6.
        assert!(ev.relative_residual < 1e-10, "{ev:?}");
        let n = cert.n.as_ref().unwrap();
        let (max_eig, min_eig_p) = eigs_by_hand(&lmi, &cert.p, Some(n), ell.powi(-2));
        assert!(max_eig < 0.0 && min_eig_p > 0.0, "{form:?}: {max_eig:e}, {min_eig_p:e}");
        // L = P^-1 N must then make ||.||_inf < 1 / ell (bounded-real lemma, level sets).
        let l = solve(cert.p.as_ref(), n.as_ref());
        let acl = &lmi.a_tilde - &l * &lmi.c_bar;
        let (_, upper) = hinf_of(&lmi, &acl);
        assert!(upper < 1.0 / ell, "{form:?}: ||.||_inf <= {upper} but 1 / ell = {}", 1.0 / ell);
    }
}

#[test]
fn riccati_route_never_certifies_what_the_sdp_proves_infeasible() {
    // The unscaled paper form is infeasible with a checked infeasibility certificate.
    let (unscaled, _) = reference();
    let lmi = ObserverLmi::new(&unscaled.system, &unscaled.mask.phi, LmiForm::Paper, 0.0, 1e-6);
    let gamma = unscaled.lipschitz.upper.powi(-2);
    let s = LmiSettings::default();
    let by_sdp = sdp(&lmi, gamma, &s).unwrap();
    assert_eq!(by_sdp.found.status(), LmiStatus::Infeasible, "{by_sdp}");
    assert!(riccati_certificate(&lmi, gamma, &s.riccati).is_none());
}

#[test]
fn given_gain_is_certified_up_to_its_hinf_norm() {
    // For a fixed gain the LMI in P holds iff gamma > ||E_in'(sI - Acl)^-1 E_out||_inf^2
    // (bounded-real lemma): the route must certify just above the level-set method's upper
    // bound and can never certify below its lower bound.
    let (_, scaled) = reference();
    let d = load(Path::new("designs/b747-rossler-paper-gain.toml")).unwrap();
    let l = d.observer_gain.unwrap();
    let s = LmiSettings::default();
    for form in [LmiForm::Paper, LmiForm::Structured] {
        let lmi = ObserverLmi::new(&scaled.system, &scaled.mask.phi, form, 0.0, 1e-6).for_gain(&l);
        let (lower, upper) = hinf_of(&lmi, &lmi.a_tilde);
        let above = (upper * 1.01).powi(2);
        let (cert, _) = riccati_certificate(&lmi, above, &s.riccati).expect("certified just above the norm");
        let (max_eig, min_eig_p) = eigs_by_hand(&lmi, &cert.p, None, above);
        assert!(max_eig < 0.0 && min_eig_p > 0.0, "{form:?}: {max_eig:e}, {min_eig_p:e}");
        assert!(riccati_certificate(&lmi, (lower * 0.999).powi(2), &s.riccati).is_none());
    }
}

/// A seeded 64-state plant (seed 64): `A = R / 8 - 2 I` (Hurwitz: the circular law puts
/// `R / 8`'s spectrum within about `sqrt(64 / 3) / 8 = 0.58` of the origin), `B = e1`, two dense
/// outputs `C = C0 / 8`, the Rossler mask with beta = 100 ("mask" mode).
fn plant_64() -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(64);
    let spec = PlantSpec { a_div: 8.0, shift: Shift::Fixed(2.0), b: Input::First, c_div: 8.0, ..PlantSpec::new(64) };
    design_text("plant-64", &random_plant(&mut rng, &spec), Some(100.0), "")
}

#[test]
fn a_64_state_design_is_synthesised_by_the_riccati_route_and_checked_independently() {
    let d = parse_design(plant_64().as_bytes(), Path::new("plant-64.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::for_synthesis(), &mut Quiet).unwrap();
    let s = &r.synthesis;
    let coords = r.analysis.design_coordinates();
    let lmi = ObserverLmi::new(&coords.system, &coords.mask.phi, s.form, 0.0, s.eps);
    assert!(lmi.dim() > LmiSettings::default().plan.riccati_above_dim);
    assert_eq!(s.outcome.status(), LmiStatus::Feasible, "{}", s.outcome);
    assert!(s.outcome.route.riccati().is_some(), "the route, not the SDP, settled it");
    let cert = s.outcome.checked_point().unwrap();
    let (max_eig, min_eig_p) = eigs_by_hand(&lmi, &cert.p, cert.n.as_ref(), s.gamma);
    assert!(max_eig < 0.0 && min_eig_p > 0.0, "{max_eig:e}, {min_eig_p:e}");
    // The level-set H-infinity norm of the gain's error system, a second algorithm.
    let g = s.gain().unwrap();
    let (lower, upper) = hinf_of(&lmi, &(&lmi.a_tilde - &g.l * &lmi.c_bar));
    assert!(upper < 1.0 / s.ell, "||.||_inf <= {upper}, 1 / ell = {}", 1.0 / s.ell);
    // The margin: the eps floor certified by the route; its certificate's gain must tolerate
    // what it claims by the bounded-real test too.
    let m = s.margin();
    assert!(m.route == Route::Riccati, "the route certified the floor");
    let cert = m.certificate.as_ref().unwrap();
    let (max_eig, min_eig_p) = eigs_by_hand(&lmi, &cert.p, cert.n.as_ref(), cert.gamma);
    assert!(max_eig < 0.0 && min_eig_p > 0.0, "{max_eig:e}, {min_eig_p:e}");
    let lm = solve(cert.p.as_ref(), cert.n.as_ref().unwrap().as_ref());
    let (_, upper_m) = hinf_of(&lmi, &(&lmi.a_tilde - &lm * &lmi.c_bar));
    assert!(upper_m < 1.0 / cert.ell, "{upper_m} vs {}", 1.0 / cert.ell);
    // The synthesised gain, given back as the design's gain, is certified by the route too.
    let given = synthesize(coords, &LmiSettings::default(), Some(&g.l)).unwrap();
    assert_eq!(given.outcome.status(), LmiStatus::Feasible, "{}", given.outcome);
    assert!(given.outcome.route.riccati().is_some());
    // No certificate can claim more than the bounded-real value 1 / ||.||_inf of that gain.
    let gm = given.margin();
    assert!(gm.route == Route::Riccati && gm.ell_max_verified <= 1.0 / lower, "{gm:?} vs 1 / {lower}");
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
    // No SDP was solved, so there is no solver report (not a placeholder one).
    assert!(v["lmi"]["solver"].is_null(), "{}", v["lmi"]["solver"]);
    assert!(v["lmi"]["riccati"]["rho"].as_f64().unwrap() > 0.0, "{}", v["lmi"]);
    assert_eq!(v["lmi"]["margins"][0]["method"], "riccati");
    assert!(v["lmi"]["max_eig_lmi"].as_f64().unwrap() < 0.0);
    let out = std::process::Command::new(bin).args(["check", "-q"]).arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
}
