//! The LMI layer against closed forms, a second algorithm (the bounded-real lemma), and the
//! reference design's documented behaviour (docs/method.md §2, §5, §6).

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::{LmiForm, LmiSettings, Objective, ScalingMode, load};
use chaosmask::lmi::feasibility::sdp;
use chaosmask::lmi::sdp::{AffineSym, SdpProblem, smat, svec};
use chaosmask::lmi::settings::{Profile, SolverSettings};
use chaosmask::lmi::solve::classify;
use chaosmask::lmi::solve::solve_lmi;
use chaosmask::lmi::{Found, Gamma, LmiStatus, ObserverLmi, Route, lipschitz_margin, synthesize, verify};
use chaosmask::numerics::hinf::hinf_norm;
use chaosmask::numerics::linalg::sym_eigenvalues;
use common::reference_coordinates as reference;
use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn random_sym(rng: &mut ChaCha8Rng, n: usize) -> Mat<f64> {
    let m = Mat::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    Mat::from_fn(n, n, |i, j| m[(i, j)] + m[(j, i)])
}

fn settings(form: LmiForm, objective: Objective) -> LmiSettings {
    LmiSettings { form, objective, ..LmiSettings::default() }
}

#[test]
fn svec_round_trip_and_trace_identity() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (x, y) = (random_sym(&mut rng, 5), random_sym(&mut rng, 5));
    let back = smat(&svec(&x), 5);
    for i in 0..5 {
        for j in 0..5 {
            assert!((back[(i, j)] - x[(i, j)]).abs() < 1e-15);
        }
    }
    let dot: f64 = svec(&x).iter().zip(svec(&y)).map(|(a, b)| a * b).sum();
    let trace: f64 = (0..5).map(|i| (0..5).map(|k| x[(i, k)] * y[(k, i)]).sum::<f64>()).sum();
    assert!((dot - trace).abs() < 1e-12, "{dot} vs {trace}");
}

#[test]
fn closed_form_sdp_sum_of_negative_eigenvalues() {
    // min tr(C X) s.t. 0 <= X <= I has the value sum of the negative eigenvalues of C
    // (X = projector onto the negative eigenspace). n = 5 exercises the triangle ordering
    // beyond n = 3, where upper- and lower-triangle stackings differ.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n = 5;
    let c = random_sym(&mut rng, n);
    let mut prob = SdpProblem::new();
    let x = prob.sym(n);
    let (mut lower, mut upper) = (AffineSym::zeros(n), AffineSym::zeros(n));
    for j in 0..n {
        for i in 0..=j {
            lower.add_var(i, j, x.at(i, j), 1.0);
            upper.add_var(i, j, x.at(i, j), -1.0);
            prob.minimize_var(x.at(i, j), if i == j { c[(i, i)] } else { 2.0 * c[(i, j)] });
        }
        upper.add_const(j, j, 1.0);
    }
    prob.psd(&lower);
    prob.psd(&upper);
    let sol = prob.solve(&SolverSettings::default(), Profile::Accurate);
    let exact: f64 = sym_eigenvalues(c.as_ref()).unwrap().into_iter().filter(|&v| v < 0.0).sum();
    assert_eq!(sol.report.status, "Solved");
    assert!((sol.report.objective - exact).abs() < 1e-6, "{} vs {exact}", sol.report.objective);
}

#[test]
fn closed_form_sdp_largest_eigenvalue() {
    // min t s.t. t I - C >= 0 gives lambda_max(C): the constant part of a 6 x 6 block.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 6;
    let c = random_sym(&mut rng, n);
    let mut prob = SdpProblem::new();
    let t = prob.scalar();
    let mut f = AffineSym::zeros(n);
    for j in 0..n {
        for i in 0..=j {
            f.add_const(i, j, -c[(i, j)]);
        }
        f.add_var(j, j, t, 1.0);
    }
    prob.psd(&f);
    prob.minimize_var(t, 1.0);
    let sol = prob.solve(&SolverSettings::default(), Profile::Accurate);
    let exact = *sym_eigenvalues(c.as_ref()).unwrap().last().unwrap();
    assert!((sol.x[t] - exact).abs() < 1e-7, "{} vs {exact}", sol.x[t]);
}

#[test]
fn clarabel_data_of_the_observer_lmi_matches_the_independent_assembly() {
    // At random (P, N, gamma), the problem's slack b - A x must equal svec(-M - eps I) and
    // svec(P - eps I) computed by the dense assembly used for verification.
    let (_, scaled) = reference();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for form in [LmiForm::Paper, LmiForm::Structured] {
        let lmi = ObserverLmi::new(&scaled.system, &scaled.mask.phi, form, 0.1, 1e-6);
        let mut prob = SdpProblem::new();
        let vars = lmi.add_to(&mut prob, Gamma::Variable);
        let x: Vec<f64> = (0..prob.nvars()).map(|_| rng.random_range(-2.0..2.0)).collect();
        let p = vars.p.value(&x);
        let n = vars.n.as_ref().unwrap().value(&x);
        let gamma = x[vars.gamma.unwrap()];
        let m = lmi.assemble(&p, Some(&n), gamma);
        let d = m.nrows();
        let expected_m = svec(&Mat::from_fn(d, d, |i, j| -m[(i, j)] - if i == j { 1e-6 } else { 0.0 }));
        let k = p.nrows();
        let expected_p = svec(&Mat::from_fn(k, k, |i, j| p[(i, j)] - if i == j { 1e-6 } else { 0.0 }));
        let slack = prob.slack(&x);
        assert_eq!(slack.len(), expected_m.len() + expected_p.len());
        for (a, b) in slack.iter().zip(expected_m.iter().chain(&expected_p)) {
            assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()), "{form:?}: {a} vs {b}");
        }
    }
}

#[test]
fn unscaled_paper_form_is_infeasible_with_a_checked_certificate() {
    let (unscaled, _) = reference();
    let s = synthesize(unscaled, &settings(LmiForm::Paper, Objective::Feasibility), None).unwrap();
    assert_eq!(s.outcome.status(), LmiStatus::Infeasible, "{}", s.outcome);
    let cert = s.outcome.dual().unwrap();
    assert!(cert.valid && cert.b_dot_z < 0.0 && cert.excluded_radius >= 1e4, "{cert:?}");
    // docs/method.md §6, erratum 6: the unscaled pair tolerates a Lipschitz constant of about 0.75.
    let m = s.margin_of(LmiForm::Paper).unwrap();
    assert!((0.74..0.76).contains(&m.ell_max_verified), "{}", m.ell_max_verified);
    assert!(m.margin < 1.0 && m.ell_max_verified <= m.ell_max_estimate * (1.0 + 1e-9));
}

#[test]
fn scaled_reference_design_is_feasible_and_verified() {
    let (_, scaled) = reference();
    let s = synthesize(scaled, &settings(LmiForm::Paper, Objective::Feasibility), None).unwrap();
    assert_eq!(s.outcome.status(), LmiStatus::Feasible, "{}", s.outcome);
    let c = s.outcome.checked_point().unwrap();
    assert!(c.passed && c.max_eig_lmi < 0.0 && c.min_eig_p > 0.0);
    let g = s.gain().unwrap();
    assert!(g.hurwitz && g.ell_tolerated > s.ell, "bounded-real test must agree: {} vs {}", g.ell_tolerated, s.ell);
    assert!(s.margin().margin > 1.0);
}

#[test]
fn structured_form_is_never_more_conservative() {
    let (unscaled, scaled) = reference();
    for c in [unscaled, scaled] {
        let s = synthesize(c, &settings(LmiForm::Structured, Objective::Feasibility), None).unwrap();
        let (st, pa) = (s.margin_of(LmiForm::Structured).unwrap(), s.margin_of(LmiForm::Paper).unwrap());
        assert!(st.ell_max_verified >= pa.ell_max_verified, "{} < {}", st.ell_max_verified, pa.ell_max_verified);
        // docs/method.md §2: structured is feasible on this design even unscaled.
        assert_eq!(s.outcome.status(), LmiStatus::Feasible, "{}", s.outcome);
    }
}

#[test]
fn a_small_gamma_is_resolved_to_the_eps_floor() {
    // The structured form tolerates any ell this LMI can express on the reference pair: the
    // floor -gamma I <= -eps I caps it at eps^-1/2 = 1000 for eps = 1e-6. A second algorithm,
    // a plain feasibility solve at ell = 990 checked independently, shows that the cap is
    // reached, so the margin SDP must report a bracket at the floor, flagged as a lower bound.
    let (unscaled, scaled) = reference();
    for c in [unscaled, scaled] {
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Structured, 0.0, 1e-6);
        let at_990 = sdp(&lmi, 990.0_f64.powi(-2), &LmiSettings::default()).unwrap();
        assert_eq!(at_990.found.status(), LmiStatus::Feasible, "{at_990}");
        let m = lipschitz_margin(&lmi, c.lipschitz.upper, &LmiSettings::default()).unwrap();
        assert!(m.limited_by_eps, "gamma_min = {:e} is not flagged", m.gamma_min);
        // (The floor binds the SDP, not the check: the solver's point may verify slightly
        // beyond 1000, so only the lower side is asserted.)
        assert!(m.ell_max_verified >= 990.0, "{}", m.ell_max_verified);
        let c = m.certificate.as_ref().unwrap();
        assert!(max_eig_by_hand(&lmi, &c.p, c.n.as_ref().unwrap(), c.gamma) < 0.0);
        assert!(sym_eigenvalues(c.p.as_ref()).unwrap()[0] > 0.0);
        // Settled by the N-eliminated SDP, with its certificate at the floor itself.
        assert!(
            m.route == Route::ProjectedSdp && c.gamma <= 1e-6 * (1.0 + 1e-3),
            "{:?} at gamma {:e}",
            m.certificate_origin,
            c.gamma
        );
    }
}

#[test]
fn min_gain_beats_feasibility() {
    let (_, scaled) = reference();
    let f = synthesize(scaled, &settings(LmiForm::Paper, Objective::Feasibility), None).unwrap();
    let m = synthesize(scaled, &settings(LmiForm::Paper, Objective::MinGain), None).unwrap();
    let (nf, nm) = (f.gain().unwrap().norm, m.gain().unwrap().norm);
    assert_eq!(m.outcome.status(), LmiStatus::Feasible);
    assert!(nm < nf, "min-gain ||L|| = {nm} must be below feasibility's {nf}");
    // ||Lbar|| = ||P^-1 N|| <= ||N|| / lambda_min(P) <= t / (eps + mu) for the checked point.
    // (That the chosen mu lies in (0, mu_max) holds by construction: the search never leaves it.)
    let search = m.mu_search.unwrap();
    assert!(nm <= search.bound * (1.0 + 1e-6), "||L|| = {nm} above the bound {}", search.bound);
}

#[test]
fn decay_rate_is_certified() {
    let (_, scaled) = reference();
    let alpha = 0.2;
    let s = synthesize(
        scaled,
        &LmiSettings { decay_rate: alpha, ..settings(LmiForm::Structured, Objective::MinGain) },
        None,
    )
    .unwrap();
    assert_eq!(s.outcome.status(), LmiStatus::Feasible, "{}", s.outcome);
    let g = s.gain().unwrap();
    // V' <= -2 alpha V implies every pole has real part <= -alpha.
    assert!(g.slowest_pole <= -alpha + 1e-9, "slowest pole {}", g.slowest_pole);
}

#[test]
fn given_gain_margin_matches_the_bounded_real_lemma() {
    // For a fixed gain, min gamma of the LMI in P is ||E_in'(sI - Acl)^-1 E_out||_inf^2: the SDP
    // and the Hamiltonian level-set method must agree.
    let (_, scaled) = reference();
    let d = load(Path::new("designs/b747-rossler-paper-gain.toml")).unwrap();
    let l = d.observer_gain.unwrap();
    for form in [LmiForm::Paper, LmiForm::Structured] {
        let base = ObserverLmi::new(&scaled.system, &scaled.mask.phi, form, 0.0, 1e-9);
        let lmi = base.for_gain(&l);
        let m = lipschitz_margin(&lmi, scaled.lipschitz.upper, &LmiSettings::default()).unwrap();
        let n = lmi.n();
        let e_out = Mat::from_fn(n, lmi.r(), |i, q| f64::from(u8::from(lmi.e_out[q] == i)));
        let e_in = Mat::from_fn(lmi.e_in.len(), n, |q, i| f64::from(u8::from(lmi.e_in[q] == i)));
        let h = hinf_norm(lmi.a_tilde.as_ref(), e_out.as_ref(), e_in.as_ref(), 1e-10).unwrap();
        let exact = 1.0 / h.upper;
        assert!(
            (m.ell_max_verified / exact - 1.0).abs() < 1e-3,
            "{form:?}: SDP {} vs bounded-real {exact}",
            m.ell_max_verified
        );
        assert!(m.ell_max_verified <= 1.0 / h.lower * (1.0 + 1e-9), "a verified ell cannot exceed 1/||H||");
    }
}

#[test]
fn feasible_is_never_reported_without_the_check() {
    let (_, scaled) = reference();
    let lmi = ObserverLmi::new(&scaled.system, &scaled.mask.phi, LmiForm::Paper, 0.0, 1e-6);
    let gamma = scaled.lipschitz.upper.powi(-2);
    let (good, mut sol, vars) = solve_lmi(&lmi, gamma, &SolverSettings::default(), |_, _| {}).unwrap();
    assert_eq!(good.status(), LmiStatus::Feasible);
    // Doctor the solver's answer: negate P. The solver status still says "Solved".
    let mut prob = SdpProblem::new();
    let _ = lmi.add_to(&mut prob, Gamma::Fixed(gamma));
    for j in 0..lmi.n() {
        for i in 0..=j {
            let k = vars.p.at(i, j);
            sol.x[k] = -sol.x[k];
        }
    }
    let bad = classify(&lmi, &prob, &sol, &vars, gamma).unwrap();
    assert!(matches!(bad, Found::Unverified(_)), "{bad:?}");
    // And the check itself rejects P = -I outright.
    let n = lmi.n();
    let neg = Mat::from_fn(n, n, |i, j| if i == j { -1.0 } else { 0.0 });
    assert!(!verify(&lmi, &neg, None, gamma).unwrap().is_passed());
}

#[test]
fn paper_gain_verdict_in_both_scaling_modes() {
    // docs/method.md §4: the printed gain fits "mask" mode; in "coordinates" mode it does not
    // make Abar - L Cbar Hurwitz.
    let d = load(Path::new("designs/b747-rossler-paper-gain.toml")).unwrap();
    let r = chaosmask::pipeline::synth(&d, &AnalysisSettings::default(), &mut chaosmask::Quiet).unwrap();
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    let other = r.other_mode.unwrap();
    assert_eq!(other.mode, ScalingMode::Coordinates);
    assert_eq!(other.synthesis.outcome.status(), LmiStatus::Infeasible);
    assert!(!other.synthesis.gain().unwrap().hurwitz);
}

/// The largest eigenvalue of `M(P, N, gamma)` (paper's block layout), assembled here.
fn max_eig_by_hand(lmi: &ObserverLmi, p: &Mat<f64>, n: &Mat<f64>, gamma: f64) -> f64 {
    let d = lmi.n();
    let r = lmi.r();
    let a = &lmi.a_tilde;
    let c = &lmi.c_bar;
    let mut x = p * a + a.transpose() * p - n * c - c.transpose() * n.transpose();
    for &k in &lmi.e_in {
        x[(k, k)] += 1.0;
    }
    let m = Mat::from_fn(d + r, d + r, |i, j| match (i < d, j < d) {
        (true, true) => 0.5 * (x[(i, j)] + x[(j, i)]),
        (true, false) => p[(i, lmi.e_out[j - d])],
        (false, true) => p[(lmi.e_out[i - d], j)],
        (false, false) => -gamma * f64::from(u8::from(i == j)),
    });
    *sym_eigenvalues(m.as_ref()).unwrap().last().unwrap()
}

#[test]
fn margin_with_n_eliminated_matches_a_closed_form() {
    // x1' = -x1 + 0.5 x2 + phi, x2' = 2 x1 - 3 x2, y = x2, E_out = I, E_in = e1. By the
    // projection lemma on ker C = span{e1}, some N exists iff 2 (P A)_11 + 1 + (P^2)_11 / gamma
    // < 0, i.e. 2 b.v + 1 + |v|^2 / gamma < 0 for v = (p11, p12) and b = (a11, a21) = (-1, 2).
    // Its minimum over v (at v = -gamma b, where p11 = gamma > 0) is 1 - gamma |b|^2, so the
    // margin is ell_max = |b| = sqrt 5, a supremum no certificate reaches.
    let lmi = ObserverLmi {
        form: LmiForm::Paper,
        time: chaosmask::lmi::observer_lmi::Time::Continuous,
        a_tilde: Mat::from_fn(2, 2, |i, j| [[-1.0, 0.5], [2.0, -3.0]][i][j]),
        c_bar: Mat::from_fn(1, 2, |_, j| [0.0, 1.0][j]),
        e_out: vec![0, 1],
        e_in: vec![0],
        decay_rate: 0.0,
        eps: 1e-9,
    };
    let exact = 5.0_f64.sqrt();
    let m = lipschitz_margin(&lmi, 1.0, &LmiSettings::default()).unwrap();
    assert!(m.route == Route::ReducedRiccati, "the reduced Riccati route settles it: {:?}", m.certificate_origin);
    assert!(m.ell_max_verified < exact, "{} reaches the supremum {exact}", m.ell_max_verified);
    // The route's bisection ends 20 halvings into an octave: its upper end is within
    // ln 2 / 2^20 = 6.6e-7 relative of the supremum; 1e-5 leaves a factor 15.
    assert!((m.ell_max_estimate / exact - 1.0).abs() < 1e-5, "estimate {} vs {exact}", m.ell_max_estimate);
    // The certificate is built at gamma (1 + rho) from rho = 1e-6 and accepted within 2 rho of
    // the route's gamma (a factor (1 + 2e-6)^-1/2 on ell) once its Riccati equation is
    // solved: with the estimate's 6.6e-7, 1e-5 still leaves a factor 5.
    assert!((m.ell_max_verified / exact - 1.0).abs() < 1e-5, "verified {} vs {exact}", m.ell_max_verified);
    let c = m.certificate.as_ref().unwrap();
    assert!(max_eig_by_hand(&lmi, &c.p, c.n.as_ref().unwrap(), c.gamma) < 0.0);
    assert!(sym_eigenvalues(c.p.as_ref()).unwrap()[0] > 0.0);
}

#[test]
fn margin_at_a_singular_supremum_matches_a_closed_form() {
    // As above with a11 = +1 (the kernel's own dynamics unstable): 2 (p11 + 2 p12) + 1
    // + (p11^2 + p12^2) / gamma < 0. At p12 = -2 gamma it is 2 p11 + p11^2 / gamma + 1 - 4 gamma,
    // increasing in p11 > 0, so gamma > 1/4 and ell_max = 2, approached only as p11 -> 0 (and
    // p22 > p12^2 / p11 grows without bound): the supremum sits where P turns singular.
    let lmi = ObserverLmi {
        form: LmiForm::Paper,
        time: chaosmask::lmi::observer_lmi::Time::Continuous,
        a_tilde: Mat::from_fn(2, 2, |i, j| [[1.0, 0.5], [2.0, -3.0]][i][j]),
        c_bar: Mat::from_fn(1, 2, |_, j| [0.0, 1.0][j]),
        e_out: vec![0, 1],
        e_in: vec![0],
        decay_rate: 0.0,
        eps: 1e-9,
    };
    let exact = 2.0;
    let m = lipschitz_margin(&lmi, 1.0, &LmiSettings::default()).unwrap();
    assert!(m.route == Route::ReducedRiccati, "{:?}", m.certificate_origin);
    assert!(m.ell_max_verified < exact, "{} reaches the supremum {exact}", m.ell_max_verified);
    // The estimate: the bisection's upper end, within 6.6e-7 relative of the supremum.
    assert!((m.ell_max_estimate / exact - 1.0).abs() < 1e-5, "estimate {} vs {exact}", m.ell_max_estimate);
    // Near this supremum P22 = p11 is nearly singular, so the smallest back-offs of gamma may
    // give no certificate; from rho = 1e-3 one within 2 rho of the route's gamma is
    // (1 + 2e-3)^-1/2 > 1 - 1e-3 of its estimate, itself within 1e-5 of the supremum.
    assert!(m.ell_max_verified > (1.0 - 1e-3 - 1e-5) * exact, "verified {} vs {exact}", m.ell_max_verified);
    let c = m.certificate.as_ref().unwrap();
    assert!(max_eig_by_hand(&lmi, &c.p, c.n.as_ref().unwrap(), c.gamma) < 0.0);
    assert!(sym_eigenvalues(c.p.as_ref()).unwrap()[0] > 0.0);
}

#[test]
fn margin_certificates_pass_the_bounded_real_test() {
    // A certificate (P, N) at gamma makes L = P^-1 N tolerate ell = gamma^-1/2: by the
    // bounded-real lemma ||E_in' (sI - (A - L C))^-1 E_out||_inf < 1 / ell, which the
    // Hamiltonian level-set method checks without the LMI.
    let (unscaled, scaled) = reference();
    for (c, form) in [(scaled, LmiForm::Paper), (scaled, LmiForm::Structured), (unscaled, LmiForm::Paper)] {
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, form, 0.0, 1e-6);
        let m = lipschitz_margin(&lmi, c.lipschitz.upper, &LmiSettings::default()).unwrap();
        let cert = m.certificate.as_ref().expect("a verified end");
        let l = chaosmask::numerics::linalg::solve(cert.p.as_ref(), cert.n.as_ref().unwrap().as_ref());
        let a_cl = &lmi.a_tilde - &l * &lmi.c_bar;
        let n = lmi.n();
        let e_out = Mat::from_fn(n, lmi.r(), |i, q| f64::from(u8::from(lmi.e_out[q] == i)));
        let e_in = Mat::from_fn(lmi.e_in.len(), n, |q, i| f64::from(u8::from(lmi.e_in[q] == i)));
        let h = hinf_norm(a_cl.as_ref(), e_out.as_ref(), e_in.as_ref(), 1e-9).unwrap();
        assert!(h.stable, "{form:?}: the margin's gain is not stabilising");
        assert!(
            h.lower * m.ell_max_verified < 1.0 + 1e-9,
            "{form:?}: ||H|| >= {} but the certificate claims ell {}",
            h.lower,
            m.ell_max_verified
        );
    }
}

#[test]
fn a_margin_set_by_the_strictness_floor_is_flagged_and_one_set_by_the_design_is_not() {
    // Independent evidence first: the margin computed at three eps values. sprott-f-dcmotor's
    // structured form at beta = 31.6 (coordinates mode) grows as eps^-1/2 (floor-set: the LMI
    // tolerates any ell with a gain that grows without bound), lorenz-b747's structured form does
    // not move (design-set: the Lorenz family's unobservable stable mode caps it).
    let case = |file: &str, beta: Option<(usize, f64, ScalingMode)>| {
        let d = load(Path::new(file)).unwrap();
        let sc = beta.map(|(k, b, m)| chaosmask::scaling::Scaling::beta(d.mask.states.len(), k, b, m));
        let a = chaosmask::analysis::analyze(&d, sc.as_ref(), &AnalysisSettings::for_synthesis()).unwrap();
        let c = a.scaled.clone().unwrap_or(a.unscaled.clone());
        (c, d.lmi.decay_rate)
    };
    let no_probe = |eps: f64| {
        let mut s = LmiSettings::default();
        s.plan.floor_probe_max_dim = 0;
        s.eps = eps;
        s
    };
    for (file, beta, floor_set) in [
        ("designs/sprott-f-dcmotor.toml", Some((2, 31.6228, ScalingMode::Coordinates)), true),
        ("designs/lorenz-b747.toml", None, false),
    ] {
        let (c, decay) = case(file, beta);
        let ell = c.lipschitz.upper;
        let at = |eps: f64| {
            let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Structured, decay, eps);
            lipschitz_margin(&lmi, ell, &no_probe(eps)).unwrap()
        };
        let (m6, m8) = (at(1e-6), at(1e-8));
        let growth = m8.ell_max_verified / m6.ell_max_verified;
        assert!(!m6.limited_by_eps, "{file}: without the probe the 1e-6 bracket is not flagged");
        if floor_set {
            assert!(growth > 3.0, "{file}: {} -> {}", m6.ell_max_verified, m8.ell_max_verified);
        } else {
            assert!((growth - 1.0).abs() < 1e-2, "{file}: {} -> {}", m6.ell_max_verified, m8.ell_max_verified);
        }
        // The probe (default settings) reaches the same reading.
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Structured, decay, 1e-6);
        let m = lipschitz_margin(&lmi, ell, &LmiSettings::default()).unwrap();
        assert_eq!(
            m.limited_by_eps, floor_set,
            "{file}: probe reached {:?} from {}",
            m.floor_probe, m.ell_max_verified
        );
        assert!(m.floor_probe.is_some(), "{file}: the probe ran");
        // The figure itself is the unprobed one: the probe only flags it.
        assert_eq!(m.ell_max_verified, m6.ell_max_verified, "{file}");
    }
}

#[test]
fn the_rounding_allowances_are_the_documented_ones_and_non_finite_input_fails() {
    // docs/method.md §8.2, computed here from its formula with this file's own Frobenius norm:
    //   tol_M = 16 dim u (2 ||P At||_F + 2 ||N Cbar||_F + c + 2 ||P||_F + gamma sqrt(r)),
    //   tol_P = 16 n u ||P||_F, with c = |E_in| (the number of coordinates E_in selects).
    let fro = |m: &Mat<f64>| {
        (0..m.nrows())
            .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let (_, scaled) = reference();
    for form in [LmiForm::Paper, LmiForm::Structured] {
        let lmi = ObserverLmi::new(&scaled.system, &scaled.mask.phi, form, 0.0, 1e-6);
        let gamma = scaled.lipschitz.upper.powi(-2);
        let found = sdp(&lmi, gamma, &LmiSettings::default()).unwrap();
        let cert = found.found.into_verified().expect("the scaled reference design is feasible in both forms");
        let (p, n) = (cert.p.clone(), cert.n.clone().unwrap());
        let (d, r) = (lmi.n(), lmi.r());
        let u = f64::EPSILON;
        let scale = 2.0 * fro(&(&p * &lmi.a_tilde))
            + 2.0 * fro(&(&n * &lmi.c_bar))
            + lmi.e_in.len() as f64
            + 2.0 * fro(&p)
            + gamma * (r as f64).sqrt();
        let tol_m = 16.0 * (d + r) as f64 * u * scale;
        let tol_p = 16.0 * d as f64 * u * fro(&p);
        assert_eq!(cert.dim, d + r);
        assert!((cert.tol_lmi - tol_m).abs() <= 1e-12 * tol_m, "{form:?}: tol_M {} vs {tol_m}", cert.tol_lmi);
        assert!((cert.tol_p - tol_p).abs() <= 1e-12 * tol_p, "{form:?}: tol_P {} vs {tol_p}", cert.tol_p);
        // The verdict is the documented comparison, and the eigenvalue is the hand-built one.
        assert!(cert.max_eig_lmi < -cert.tol_lmi && cert.min_eig_p > cert.tol_p);
        let by_hand = max_eig_by_hand(&lmi, &p, &n, gamma);
        assert!((by_hand - cert.max_eig_lmi).abs() <= cert.tol_lmi, "{by_hand} vs {}", cert.max_eig_lmi);
        assert!(verify(&lmi, &p, Some(&n), gamma).unwrap().is_passed());
        // Non-finite input fails, whichever part holds it.
        let mut bad_n = n.clone();
        bad_n[(0, 0)] = f64::NAN;
        let mut bad_p = p.clone();
        bad_p[(0, 0)] = f64::INFINITY;
        for (what, check) in [
            ("gamma NaN", verify(&lmi, &p, Some(&n), f64::NAN)),
            ("gamma inf", verify(&lmi, &p, Some(&n), f64::INFINITY)),
            ("N NaN", verify(&lmi, &p, Some(&bad_n), gamma)),
            ("P inf", verify(&lmi, &bad_p, Some(&n), gamma)),
        ] {
            let check = check.unwrap();
            assert!(!check.is_passed() && check.passed().is_none(), "{form:?}: {what} passed");
        }
        // A point that misses the strict LMI fails: P scaled to -P is not positive.
        let neg = Mat::from_fn(d, d, |i, j| -p[(i, j)]);
        assert!(!verify(&lmi, &neg, Some(&n), gamma).unwrap().is_passed(), "{form:?}: -P passed");
    }
}

#[test]
fn best_gamma_is_the_smallest_gamma_the_check_accepts() {
    // A second algorithm: bisection on gamma with the independent check itself. best_gamma's
    // Schur-complement value must sit at the boundary the check finds (to the check's rounding
    // allowance), and a (P, N) whose upper-left block is not negative definite gives None.
    use chaosmask::lmi::certificate::best_gamma;
    let (_, scaled) = reference();
    for form in [LmiForm::Paper, LmiForm::Structured] {
        let lmi = ObserverLmi::new(&scaled.system, &scaled.mask.phi, form, 0.0, 1e-6);
        let gamma = scaled.lipschitz.upper.powi(-2);
        let cert = sdp(&lmi, gamma, &LmiSettings::default()).unwrap().found.into_verified().unwrap();
        let (p, n) = (cert.p.clone(), cert.n.clone().unwrap());
        let g = best_gamma(&lmi, &p, Some(&n)).unwrap().expect("X < 0 at a verified point");
        assert!(g > 0.0 && g <= gamma, "{form:?}: best gamma {g} above the certified {gamma}");
        let passes = |x: f64| verify(&lmi, &p, Some(&n), x).unwrap().is_passed();
        let (mut lo, mut hi) = (0.0, gamma);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if passes(mid) { hi = mid } else { lo = mid }
        }
        assert!((hi - g).abs() <= 1e-6 * g, "{form:?}: bisection {hi} vs best_gamma {g}");
        assert!(passes(g * (1.0 + 1e-6)) && !passes(g * (1.0 - 1e-3)), "{form:?}");
        let neg = Mat::from_fn(p.nrows(), p.ncols(), |i, j| -p[(i, j)]);
        assert_eq!(best_gamma(&lmi, &neg, Some(&n)).unwrap(), None, "{form:?}: -P");
        // A failed check still reports the ell of its gamma, also for non-finite input.
        let mut bad = p.clone();
        bad[(0, 0)] = f64::NAN;
        let c = verify(&lmi, &bad, Some(&n), 4.0).unwrap();
        assert_eq!(c.evidence().ell, 0.5, "{form:?}");
    }
}
