//! The size gates that keep every command inside the documented limits finite: no SDP with a
//! PSD block above `SolverSettings::max_psd_dim` is handed to Clarabel (whose KKT system holds a
//! dense block of `d (d + 1) / 2` squared entries per cone: 51 GB at the 400 x 400 block of the
//! paper form at n = 200), the min-gain objective says when it could not be applied, and the
//! distance to unobservability skips its cross-check and Eising's distance above their size
//! limits and says so. Times and memory at the limits are measured by benches/limits.rs.

use crate::common;

use chaosmask::lmi::Hint;
use chaosmask::lmi::sdp::{AffineSym, SdpProblem};
use chaosmask::lmi::settings::{Profile, SolverSettings};
use chaosmask::unobservability::{UnobservabilitySettings, distance_to_unobservability};
use common::{PlantSpec, design_text, random_plant};
use faer::Mat;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// `min t` subject to `t I - I >= 0` in a `d x d` block: the answer is t = 1.
fn identity_bound(d: usize) -> (SdpProblem, usize) {
    let mut p = SdpProblem::new();
    let t = p.scalar();
    let mut f = AffineSym::zeros(d);
    for i in 0..d {
        f.add_var(i, i, t, 1.0);
        f.add_const(i, i, -1.0);
    }
    p.psd(&f);
    p.minimize_var(t, 1.0);
    (p, t)
}

/// At the limit the SDP is solved (t = 1 to the solver's tolerance); one above, it is not run:
/// no point, no iterations, and a status that names the block and the setting.
#[test]
fn an_sdp_above_the_size_limit_is_not_run() {
    let s = SolverSettings::default();
    let (p, t) = identity_bound(s.max_psd_dim);
    let sol = p.solve(&s, Profile::Fast);
    assert!(sol.converged(), "{:?}", sol.report);
    assert!((sol.x[t] - 1.0).abs() < 1e-5, "t = {}", sol.x[t]);
    let d = s.max_psd_dim + 1;
    let (p, _) = identity_bound(d);
    let sol = p.solve(&s, Profile::Fast);
    assert!(!sol.converged() && !sol.has_point() && !sol.claims_infeasible());
    assert_eq!(sol.report.iterations, 0);
    let expected = format!("not run: a {d} x {d} PSD block is above the SDP size limit {}", s.max_psd_dim);
    assert!(sol.report.status.starts_with(&expected), "{}", sol.report.status);
}

/// A 64-state plant with the min-gain objective: its structured LMI (65 x 65: 64 states and one phi row) is above the SDP
/// limit, so the gain is the Riccati route's feasibility gain, verified, and the hint says the
/// objective was not applied. Before: the min-gain search ran Clarabel on 67 x 67 blocks for
/// more than 10 minutes (and at n = 200 Clarabel aborted asking for 51 GB).
#[test]
fn min_gain_above_the_sdp_limit_gives_the_verified_feasibility_gain_and_says_so() {
    let mut rng = ChaCha8Rng::seed_from_u64(64);
    let plant = random_plant(&mut rng, &PlantSpec::scaling_study(61));
    let text = design_text("big", &plant, Some(100.0), "[lmi]\nform = \"structured\"\nobjective = \"min-gain\"\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.toml");
    std::fs::write(&path, text).unwrap();
    let d = chaosmask::design::load(&path).unwrap();
    let settings = chaosmask::analysis::AnalysisSettings::default();
    let report = chaosmask::pipeline::synth(&d, &settings, &mut chaosmask::Quiet).unwrap();
    let s = &report.synthesis;
    assert!(s.outcome.feasible().is_some(), "{}", s.outcome);
    assert!(s.mu_search.is_none());
    let max_psd_dim = d.lmi.solver.max_psd_dim;
    let why = chaosmask::lmi::min_gain::MinGainSkip::AboveSizeLimit { dim: 65, max_psd_dim };
    assert_eq!(s.min_gain_skipped.as_ref(), Some(&why));
    assert!(report.hints.contains(&Hint::MinGainNotApplied { why }), "{:?}", report.hints);
    let text = report.hints.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n");
    assert!(
        text.contains("min-gain not applied")
            && text.contains(&format!("65 x 65, above the SDP size limit max_psd_dim = {max_psd_dim}")),
        "{text}"
    );
    // The JSON says it too (`synth --json` is this summary).
    let json = serde_json::to_value(chaosmask::summary::synth_summary(&d, &report)).unwrap();
    assert_eq!(json["lmi"]["min_gain_not_applied"]["reason"], "above-size-limit", "{}", json["lmi"]);
    assert_eq!(json["lmi"]["min_gain_not_applied"]["dim"], 65);
    assert_eq!(json["hints"][0]["hint"], "min-gain-not-applied", "{}", json["hints"]);
}

/// A random `n`-state pair `(A, C)` with two outputs.
fn pair(n: usize, seed: u64) -> (Mat<f64>, Mat<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let plant = random_plant(&mut rng, &PlantSpec::scaling_study(n));
    (plant.a_mat(), plant.c_mat())
}

/// Above `eising_max_n` Eising's distance is not computed, above `cross_check_max_n` the
/// cross-check is not run, and each says so in the warnings; below, both run (and agree).
#[test]
fn the_distance_skips_its_optional_parts_above_their_size_limits_and_says_so() {
    let s = UnobservabilitySettings { sweep_points: 0, ..UnobservabilitySettings::default() };
    let (a, c) = pair(s.eising_max_n + 1, 1);
    let u = distance_to_unobservability(a.as_ref(), c.as_ref(), &s).unwrap();
    assert!(u.delta_c.is_none());
    assert!(u.warnings.iter().any(|w| w.contains("Eising's distance delta_c not computed")), "{:?}", u.warnings);
    assert_eq!(u.methods_agree, Some(true), "the cross-check still runs at this size");
    let small = UnobservabilitySettings { cross_check_max_n: 10, eising_max_n: 10, ..s };
    let (a, c) = pair(11, 2);
    let u = distance_to_unobservability(a.as_ref(), c.as_ref(), &small).unwrap();
    assert!(u.cross_check.is_none() && u.methods_agree.is_none() && u.delta_c.is_none());
    assert!(u.warnings.iter().any(|w| w.contains("no cross-check")), "{:?}", u.warnings);
    let (a, c) = pair(10, 2);
    let u = distance_to_unobservability(a.as_ref(), c.as_ref(), &small).unwrap();
    assert!(u.cross_check.is_some() && u.delta_c.is_some() && u.warnings.is_empty(), "{:?}", u.warnings);
    // Eising's distance is the minimum over the complex plane, so at most the imaginary axis's.
    let dc = u.delta_c.unwrap();
    assert!(dc.lower <= u.delta_jw.upper + 1e-12);
}
