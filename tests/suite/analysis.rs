//! Analysis stages against independently derived values: closed forms, hand computations,
//! brute-force sweeps and a second algorithm.

use crate::common;

use chaosmask::attractor::{AttractorError, attractor_box};
use chaosmask::design::{AttractorSettings, ScalingMode};
use chaosmask::lipschitz::{LipschitzSettings, lipschitz_bound, vertex_sup};
use chaosmask::numerics::linalg::mat_from_rows;
use chaosmask::numerics::ode::{Dopri5Settings, Flow, dopri5};
use chaosmask::poly::{PolyMap, parse};
use chaosmask::scaling::{Scaling, scale_mask};
use chaosmask::system::MaskModel;
use chaosmask::unobservability::{Method, SingularValueCurve, delta_jw, eising_distance};
use common::{PlantSpec, Shift, random_plant};
use faer::Mat;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("xi{i}")).collect()
}

fn polymap(src: &[&str]) -> PolyMap {
    let nm = names(src.len());
    PolyMap::new(src.iter().map(|s| parse(s, &nm).unwrap()).collect())
}

fn rossler() -> MaskModel {
    MaskModel {
        phi_linear: mat_from_rows(&[vec![0.0, -1.0, -1.0], vec![1.0, 0.0, 0.0], vec![0.0, 0.5, -0.5]]),
        phi: polymap(&["0", "0", "-0.5*xi2^2"]),
        lambda: mat_from_rows(&[vec![1.0, 0.0, 0.0], vec![0.0, 2.0, 1.0]]),
        xi0: vec![0.1, 0.3, 0.0],
    }
}

fn settings(transient: f64, horizon: f64) -> AttractorSettings {
    AttractorSettings { transient, horizon, ..AttractorSettings::default() }
}

// ---------------------------------------------------------------- attractor box

#[test]
fn harmonic_oscillator_box_is_exactly_one_including_peaks_between_steps() {
    // xi = (cos t, -sin t): sigma = (1, 1). With h_max = horizon / 100 = 1 s, almost every
    // peak falls strictly inside a step, so this checks the dense-output refinement.
    let mask = MaskModel {
        phi_linear: mat_from_rows(&[vec![0.0, 1.0], vec![-1.0, 0.0]]),
        phi: polymap(&["0", "0"]),
        lambda: mat_from_rows(&[vec![1.0, 0.0]]),
        xi0: vec![1.0, 0.0],
    };
    // One trajectory, so that no start offset moves the orbit (and a tail fit of 4 of its 16
    // block maxima, so that no warning says the fit is not a tail's).
    let s = AttractorSettings { trajectories: 1, tail_points: 4, ..settings(0.3, 100.0) };
    let b = attractor_box(&mask, &s, &names(2)).unwrap();
    for s in &b.sigma_measured {
        assert!((s - 1.0).abs() < 1e-8, "sigma {:?}", b.sigma_measured);
    }
    // The block maxima (blocks of 6.25 s, just under the period 2 pi) are all within
    // 1 - cos(0.017) of 1, so the estimate stays within a few times that spread.
    for u in &b.estimate.upper {
        assert!(*u >= 1.0 - 1e-8 && *u < 1.0 + 1e-3, "upper {:?}", b.estimate.upper);
    }
    assert!(b.converged && b.warnings.is_empty(), "{:?}", b.warnings);
    assert_eq!(b.trajectory.t.len(), chaosmask::attractor::TRAJECTORY_POINTS);
}

#[test]
fn rossler_box_matches_the_erratum_value() {
    // docs/method.md §6, erratum 7: sigma_2 is about 2.40 from a long simulation.
    let b = attractor_box(&rossler(), &settings(100.0, 2000.0), &names(3)).unwrap();
    assert!((b.sigma_measured[1] - 2.40).abs() < 0.02, "sigma_2 = {}", b.sigma_measured[1]);
    // With no margin in the settings the box used is the estimate, at or above the maxima.
    assert_eq!(b.sigma, b.estimate.upper);
    assert!(b.sigma.iter().zip(&b.sigma_measured).all(|(u, m)| u >= m));
}

#[test]
fn margin_inflates_the_measured_box() {
    let s = AttractorSettings { margin: Some(0.05), ..settings(100.0, 500.0) };
    let b = attractor_box(&rossler(), &s, &names(3)).unwrap();
    for (inf, raw) in b.sigma.iter().zip(&b.sigma_measured) {
        assert!((inf / raw - 1.05).abs() < 1e-15);
    }
}

#[test]
fn diverging_mask_is_reported() {
    let mask = MaskModel {
        phi_linear: mat_from_rows(&[vec![0.5]]),
        phi: polymap(&["xi1^2"]),
        lambda: mat_from_rows(&[vec![1.0]]),
        xi0: vec![1.0],
    };
    match attractor_box(&mask, &settings(10.0, 100.0), &names(1)) {
        Err(AttractorError::Diverged { t, .. }) => assert!(t < 10.0),
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn zero_width_box_is_reported() {
    let mut m = rossler();
    m.xi0 = vec![0.0, 0.0, 0.0]; // the origin is an equilibrium
    let e = attractor_box(&m, &settings(10.0, 100.0), &names(3)).unwrap_err();
    assert!(matches!(e, AttractorError::ZeroBox { .. }), "{e}");
    assert!(e.to_string().contains("zero width in xi1"));
}

fn lu() -> MaskModel {
    // Lu and Chen 2002: x' = 36 (y - x), y' = -x z + 20 y, z' = x y - 3 z.
    MaskModel {
        phi_linear: mat_from_rows(&[vec![-36.0, 36.0, 0.0], vec![0.0, 20.0, 0.0], vec![0.0, 0.0, -3.0]]),
        phi: polymap(&["0", "-xi1*xi3", "xi1*xi2"]),
        lambda: mat_from_rows(&[vec![1.0, 0.0, 0.0]]),
        xi0: vec![1.0, 1.0, 1.0],
    }
}

fn sprott_b() -> MaskModel {
    // Sprott 1994, case B: x' = y z, y' = x - y, z' = 1 - x y.
    MaskModel {
        phi_linear: mat_from_rows(&[vec![0.0, 0.0, 0.0], vec![1.0, -1.0, 0.0], vec![0.0, 0.0, 0.0]]),
        phi: polymap(&["xi2*xi3", "0", "1 - xi1*xi2"]),
        lambda: mat_from_rows(&[vec![1.0, 0.0, 0.0]]),
        xi0: vec![0.1, 0.1, 0.1],
    }
}

#[test]
fn the_box_estimate_covers_a_100x_longer_run_where_the_measured_box_grows() {
    // On these masks the maxima of a 200 s horizon fall short of a 100x longer run's (the
    // measured box under-reports, which a margin of 0 used to pass on), while the estimate is
    // at or above the longer run's maxima in every coordinate.
    for (name, mask) in [("Lu", lu()), ("Sprott B", sprott_b())] {
        let s = AttractorSettings { margin: None, ..settings(50.0, 200.0) };
        let b = attractor_box(&mask, &s, &names(3)).unwrap();
        let l = chaosmask::attractor::long_run_check(&mask, &s, &b, 100.0).unwrap();
        assert!(
            l.sigma_long.iter().zip(&b.sigma_measured).any(|(long, m)| long > &(m * 1.01)),
            "{name}: the 200 s box {:?} is not below the long run's {:?}",
            b.sigma_measured,
            l.sigma_long
        );
        assert!(
            l.exceeds_estimate.is_empty() && l.exceeds_box.is_empty(),
            "{name}: {:?} against {:?}",
            l.sigma_long,
            b.estimate.upper
        );
        // A design margin of 0 leaves the box below the estimate, and says so.
        let s0 = AttractorSettings { margin: Some(0.0), ..s };
        let b0 = attractor_box(&mask, &s0, &names(3)).unwrap();
        assert!(b0.warnings.iter().any(|w| w.contains("below the extreme-value estimate")), "{:?}", b0.warnings);
    }
}

#[test]
fn the_trajectories_start_at_xi0_and_within_the_offset_of_it() {
    let s = AttractorSettings { trajectories: 5, start_offset: 1e-2, ..AttractorSettings::default() };
    let xi0 = [0.5, -3.0, 0.0];
    let starts = chaosmask::attractor::trajectory_starts(&xi0, &s);
    assert_eq!(starts.len(), 5);
    assert_eq!(starts[0], xi0.to_vec());
    for st in &starts[1..] {
        // Offsets of relative size 1e-2 of max(|xi0|_inf, 1) = 3.
        assert!(st.iter().zip(&xi0).all(|(a, b)| (a - b).abs() <= 0.03) && st != &xi0.to_vec(), "{st:?}");
    }
    assert_ne!(starts[1], starts[2]);
}

// ---------------------------------------------------------------- Lipschitz bound

#[test]
fn rossler_lipschitz_constant_is_sigma_2() {
    // J has the single entry -xi2, so sup ||J|| over the box is exactly sigma_2.
    let sigma = [1.757, 2.395, 2.011];
    let l = lipschitz_bound(&rossler().phi, &sigma, &[], &LipschitzSettings::default()).unwrap();
    assert!(l.lower == 2.395 && l.upper >= 2.395 && l.upper <= 2.395 * (1.0 + 1e-9), "{l:?}");
    assert_eq!(l.variables, vec![1]);
}

#[test]
fn lorenz_branch_and_bound_meets_the_vertex_oracle() {
    // phi = (0, -x1 x3, x1 x2): J = [[0,0,0],[-x3,0,-x1],[x2,x1,0]] is affine, so the exact sup
    // is the largest norm over the 8 vertices; the interval branch and bound must certify an
    // upper bound within its tolerance of it.
    let phi = polymap(&["0", "-xi1*xi3", "xi1*xi2"]);
    let sigma = [19.6, 27.1, 47.8];
    let (exact, _) = vertex_sup(&phi, &sigma).unwrap().unwrap();
    let s = LipschitzSettings { rel_tol: 1e-6, ..Default::default() };
    let l = lipschitz_bound(&phi, &sigma, &[], &s).unwrap();
    assert!(l.converged);
    assert!(l.upper >= exact * (1.0 - 1e-15), "upper {} below the exact {}", l.upper, exact);
    assert!(l.upper <= exact * (1.0 + 1.01e-6), "upper {} vs exact {}", l.upper, exact);
    // Hand check of the oracle at the vertex (s1, s2, s3): J = [[0,0,0],[-s3,0,-s1],[s2,s1,0]]
    // has ||J||_2 >= its largest row norm.
    assert!(exact >= (47.8f64.powi(2) + 19.6f64.powi(2)).sqrt());
}

#[test]
fn cubic_lipschitz_constant_by_branch_and_bound() {
    // phi_1 = -0.25 x1^3 + x2: J = [[-0.75 x1^2, 1], [0, 0]], ||J|| = sqrt(0.5625 x1^4 + 1),
    // maximal at |x1| = sigma_1. Not affine, so only the branch and bound applies.
    let phi = polymap(&["-0.25*xi1^3 + xi2", "0"]);
    let sigma = [1.3, 0.7];
    let exact = (0.5625 * 1.3f64.powi(4) + 1.0).sqrt();
    assert!(vertex_sup(&phi, &sigma).unwrap().is_none());
    let l = lipschitz_bound(&phi, &sigma, &[], &LipschitzSettings::default()).unwrap();
    assert!(l.converged, "{l:?}");
    assert!(l.upper >= exact && l.upper <= exact * (1.0 + 1.01e-6), "{l:?} vs {exact}");
    assert!(l.lower <= exact * (1.0 + 1e-15));
}

/// An interior maximum: phi = xi1^2 / 2 - xi1^4 / 4 has J = xi1 - xi1^3, whose largest magnitude
/// on [-1, 1] is 2 / (3 sqrt 3) at xi1 = 1 / sqrt 3, and 0 at the centre and at both vertices.
/// Only the branch and bound, with its boxes taken largest upper bound first, reaches it: the
/// bracket must contain the closed form and meet the 1e-6 tolerance, after an odd number (>1)
/// of boxes (the root and two children per split).
#[test]
fn an_interior_maximum_is_bracketed_by_the_branch_and_bound() {
    let phi = polymap(&["0.5*xi1^2 - 0.25*xi1^4"]);
    let exact = 2.0 / (3.0 * 3f64.sqrt());
    let l = lipschitz_bound(&phi, &[1.0], &[], &LipschitzSettings::default()).unwrap();
    assert!(l.converged, "{l:?}");
    assert!(l.lower <= exact * (1.0 + 1e-15) && l.upper >= exact, "{l:?} vs {exact}");
    assert!(l.upper <= l.lower * (1.0 + 1e-6) + 1e-12 && l.upper <= exact * (1.0 + 1.01e-6), "{l:?}");
    assert!(l.boxes > 1 && l.boxes % 2 == 1, "{} boxes", l.boxes);
    assert_eq!(l.method, chaosmask::lipschitz::LipschitzMethod::BranchAndBound);
    assert!((l.lower_point[0].abs() - 1.0 / 3f64.sqrt()).abs() < 1e-3, "{:?}", l.lower_point);
    // With a budget of 3 boxes the bracket is returned unconverged, and still contains the sup.
    let s = LipschitzSettings { max_boxes: 3, ..LipschitzSettings::default() };
    let l = lipschitz_bound(&polymap(&["0.5*xi1^2 - 0.25*xi1^4"]), &[1.0], &[], &s).unwrap();
    assert!(!l.converged && l.boxes == 3 && l.upper >= exact && l.lower <= exact, "{l:?}");
}

/// The upper end carries its rounding allowance (docs/method.md §9): a spectral norm is inflated
/// by 1e-12 relative and rounded up. By hand, for each of the two bounds of `box_upper`:
/// - phi = (xi1, xi2^2 / 2) on xi2 in [-1, 1]: J = diag(1, xi2), ||J|| <= 1 is attained at the
///   centre. The entrywise-magnitude bound || |J| || = 1 beats the midpoint-plus-radius bound 2.
/// - phi = (xi1 + xi2 + xi1^2 / 20, -xi1 + xi2): J = [[1 + xi1 / 10, 1], [-1, 1]], whose midpoint has norm
///   sqrt 2 and radius 0.1 in one entry: the bound sqrt 2 + 0.1 beats || |J| || (about 2.05).
///   The exact sup is at most that bound; the bracket's upper end is the bound itself, since the
///   branch and bound splits until the lower end meets it or the budget runs out.
#[test]
fn the_upper_end_is_the_norm_bound_with_its_rounding_allowance() {
    let l = lipschitz_bound(&polymap(&["xi1", "0.5*xi2^2"]), &[1.0, 1.0], &[], &LipschitzSettings::default()).unwrap();
    assert_eq!(l.lower, 1.0);
    assert!(l.upper > 1.0 && l.upper <= 1.0 + 3e-12, "{}", l.upper);
    // phi = xi1^2 / 2: J = xi1 on [-1, 1], midpoint 0 and radius 1, so both bounds are the
    // radius's norm with its allowance; the sup 1 is attained at the vertices.
    let l = lipschitz_bound(&polymap(&["0.5*xi1^2"]), &[1.0], &[], &LipschitzSettings::default()).unwrap();
    assert_eq!(l.lower, 1.0);
    assert!(l.upper > 1.0 && l.upper <= 1.0 + 3e-12, "{}", l.upper);
    let phi = polymap(&["xi1 + xi2 + 0.05*xi1^2", "-xi1 + xi2"]);
    let s = LipschitzSettings { max_boxes: 1, ..LipschitzSettings::default() };
    let l = lipschitz_bound(&phi, &[1.0, 1.0], &[], &s).unwrap();
    let bound = 2f64.sqrt() + 0.1;
    assert!(l.upper >= bound && l.upper <= bound * (1.0 + 3e-12), "{} vs {bound}", l.upper);
}

/// A vertex maximum that only one vertex attains, with signs that differ by coordinate:
/// phi_1 = -xi1^2 xi2 + xi1 - xi2^2 / 2 has J row [1 - 2 xi1 xi2, -xi1^2 - xi2], whose norm on
/// [-1, 1]^2 is largest, sqrt(3^2 + 2^2) = sqrt 13, at (-1, 1) alone (both entries are largest
/// in magnitude there). The vertex enumeration must find it exactly.
#[test]
fn the_lower_end_is_the_exact_vertex_maximum() {
    let phi = polymap(&["-xi1^2*xi2 + xi1 - 0.5*xi2^2", "0"]);
    let l = lipschitz_bound(&phi, &[1.0, 1.0], &[], &LipschitzSettings::default()).unwrap();
    assert_eq!(l.lower_point, vec![-1.0, 1.0]);
    assert!((l.lower - 13f64.sqrt()).abs() <= 1e-14 * 13f64.sqrt(), "{l:?}");
    assert!(l.upper >= l.lower && l.converged);
    // An affine Jacobian goes to the vertex oracle: J row [xi2 - 2 xi1 + 1, xi1] on
    // [-2, 2] x [-3, 3] is largest at (-2, 3): sqrt(8^2 + 2^2) = sqrt 68.
    let phi = polymap(&["xi1*xi2 - xi1^2 + xi1", "0"]);
    let (v, x) = vertex_sup(&phi, &[2.0, 3.0]).unwrap().unwrap();
    assert_eq!(x, vec![-2.0, 3.0]);
    assert!((v - 68f64.sqrt()).abs() <= 1e-14 * v, "{v}");
    let l = lipschitz_bound(&phi, &[2.0, 3.0], &[], &LipschitzSettings::default()).unwrap();
    assert_eq!(l.vertex_exact, Some(v));
    assert_eq!(l.lower, v);
}

/// A constant Jacobian is reported as such, with its norm.
#[test]
fn a_constant_jacobian_is_its_own_bound() {
    // J = [[1, 1], [-1, 1]]: ||J|| = sqrt 2 (sqrt 2 times a rotation).
    let l = lipschitz_bound(&polymap(&["xi1 + xi2", "-xi1 + xi2"]), &[5.0, 7.0], &[], &LipschitzSettings::default())
        .unwrap();
    assert_eq!(l.method, chaosmask::lipschitz::LipschitzMethod::Constant);
    assert!(
        (l.lower - 2f64.sqrt()).abs() < 1e-15 && l.upper >= 2f64.sqrt() && l.upper <= 2f64.sqrt() * (1.0 + 3e-12),
        "{l:?}"
    );
}

// ---------------------------------------------------------------- scaling

#[test]
fn scaled_and_unscaled_masks_follow_the_same_physical_trajectory() {
    let base = rossler();
    let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Coordinates);
    let scaled = scale_mask(&base, &sc);
    let run = |m: &MaskModel| {
        let mut y = m.xi0.clone();
        let s = Dopri5Settings { rtol: 1e-12, atol: 1e-12, ..Default::default() };
        dopri5(|_, x, dx| m.vector_field(x, dx), 0.0, &mut y, 30.0, &s, |_| Flow::Continue).unwrap();
        y
    };
    let (y, yp) = (run(&base), run(&scaled));
    for i in 0..3 {
        let back = yp[i] / sc.s[i];
        assert!((back - y[i]).abs() < 1e-8 * (1.0 + y[i].abs()), "xi{} {back} vs {}", i + 1, y[i]);
    }
}

#[test]
fn scaled_rossler_matrix_refutes_the_printed_entry() {
    // Erratum 1: Phi' = S Phi S^-1 has (3,2) = 0.5 / beta, not the printed 0.5 beta; (1,3) = -beta.
    let beta = 100.0;
    let m = scale_mask(&rossler(), &Scaling::beta(3, 2, beta, ScalingMode::Mask));
    assert_eq!(m.phi_linear[(2, 1)], 0.5 / beta);
    assert_ne!(m.phi_linear[(2, 1)], 0.5 * beta);
    assert_eq!(m.phi_linear[(0, 2)], -beta);
    // phi'_3(xi') = (1/beta) * (-0.5 xi2'^2): the printed -(0.5/beta) xi2'^2.
    let t = &m.phi.components()[2].terms()[0];
    assert!((t.coef + 0.5 / beta).abs() < 1e-18 && t.powers == vec![0, 2, 0]);
    // "mask" keeps Lambda; "coordinates" divides column 3 by 1/beta.
    assert_eq!(m.lambda[(1, 2)], 1.0);
    let c = scale_mask(&rossler(), &Scaling::beta(3, 2, beta, ScalingMode::Coordinates));
    assert_eq!(c.lambda[(1, 2)], beta);
}

#[test]
fn scaled_lipschitz_bound_is_recomputed_from_the_transformed_polynomial() {
    let beta = 100.0;
    let sc = Scaling::beta(3, 2, beta, ScalingMode::Mask);
    let m = scale_mask(&rossler(), &sc);
    let sigma: Vec<f64> = [1.757, 2.395, 2.011].iter().zip(&sc.s).map(|(a, b)| a * b).collect();
    let l = lipschitz_bound(&m.phi, &sigma, &[], &LipschitzSettings::default()).unwrap();
    // J'(xi') = S J S^-1 has the single entry -xi2' / beta: sup = sigma_2 / beta.
    assert!((l.upper / (2.395 / beta) - 1.0).abs() < 1e-9, "{}", l.upper);
}

// ---------------------------------------------------------------- distance to unobservability

fn scalar_pair(a: f64, c: &[Vec<f64>]) -> (Mat<f64>, Mat<f64>) {
    let n = c[0].len();
    (Mat::from_fn(n, n, |i, j| if i == j { -a } else { 0.0 }), mat_from_rows(c))
}

#[test]
fn closed_form_for_a_multiple_of_the_identity() {
    // A = -a I: [jwI - A; C]^H [..] = (w^2 + a^2) I + C'C, so
    // delta_jw = sqrt(a^2 + lambda_min(C'C)) at w = 0 and delta_c = sqrt(lambda_min(C'C)).
    let (a, c) = scalar_pair(0.7, &[vec![1.0, 0.5], vec![0.0, 0.3]]);
    // C'C = [[1, 0.5], [0.5, 0.34]]: lambda_min = (1.34 - sqrt(1.34^2 - 4 * 0.09)) / 2.
    let lmin = (1.34 - (1.34f64.powi(2) - 0.36).sqrt()) / 2.0;
    let exact = (0.49 + lmin).sqrt();
    for method in [Method::Hamiltonian, Method::BranchAndBound] {
        let d = delta_jw(a.as_ref(), c.as_ref(), 1e-8, method).unwrap();
        assert!(d.lower <= exact + 1e-14 && exact <= d.upper + 1e-14, "{method:?}: {d:?} vs {exact}");
        assert!(d.upper - d.lower <= 1e-8 * (1.0 + 1e-6) && d.omega.abs() < 1e-3, "{method:?}: {d:?}");
    }
    let e = eising_distance(a.as_ref(), c.as_ref(), 1e-6, exact).unwrap();
    assert!(e.lower <= lmin.sqrt() + 1e-12 && lmin.sqrt() <= e.upper + 1e-12, "{e:?} vs {}", lmin.sqrt());
    assert!((e.lambda[0] + 0.7).abs() < 1e-3);
}

#[test]
fn unobservable_by_construction_gives_zero() {
    // An oscillator (eigenvalues +-j) that C does not see: delta_jw = delta_c = 0 (at w = 1).
    let a = mat_from_rows(&[vec![-1.0, 0.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.0, -1.0, 0.0]]);
    let c = mat_from_rows(&[vec![1.0, 0.0, 0.0]]);
    for method in [Method::Hamiltonian, Method::BranchAndBound] {
        let d = delta_jw(a.as_ref(), c.as_ref(), 1e-8, method).unwrap();
        assert!(d.lower == 0.0 && d.upper < 1e-8, "{method:?}: {d:?}");
        assert!((d.omega - 1.0).abs() < 1e-4, "{d:?}");
    }
}

/// A random observable pair: `n` states, `p` outputs, every entry `U(-1, 1)`, `A` neither
/// shifted nor required to be stable (the distance to unobservability is defined for any pair,
/// and the copy this replaced drew unstable ones too).
///
/// The pairs come from the shared generator, which draws row by row (the copy it replaced let
/// `Mat::from_fn` draw column by column), so they differ from before. No assertion below
/// depends on a particular pair: each compares a certified bracket with a brute-force minimum
/// computed from the same pair, or two algorithms with each other, and holds for every pair.
fn random_pair(rng: &mut ChaCha8Rng, n: usize, p: usize) -> (Mat<f64>, Mat<f64>) {
    let plant = random_plant(rng, &PlantSpec { ny: p, shift: Shift::Fixed(0.0), stable: false, ..PlantSpec::new(n) });
    (plant.a_mat(), plant.c_mat())
}

#[test]
fn brackets_contain_the_brute_force_minimum_on_random_pairs() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..12 {
        let (n, p) = (2 + case % 5, 1 + case % 2);
        let (a, c) = random_pair(&mut rng, n, p);
        let mut curve = SingularValueCurve::new(a.as_ref(), c.as_ref(), 0.0);
        let w_max = curve.norm_a().unwrap() + curve.s(0.0).unwrap();
        let k = 20_000;
        let h = w_max / k as f64;
        let brute = (0..=k).map(|i| curve.s(i as f64 * h).unwrap()).fold(f64::INFINITY, f64::min);
        let tol = 1e-7;
        let mut brackets = Vec::new();
        for method in [Method::Hamiltonian, Method::BranchAndBound] {
            let d = delta_jw(a.as_ref(), c.as_ref(), tol, method).unwrap();
            // The certified lower bound is below every attained value, and the bracket is
            // within tol of the true minimum, which the grid brackets as [brute - h/2, brute].
            assert!(d.lower <= brute + 1e-12, "case {case} {method:?}: lower {} > brute {brute}", d.lower);
            assert!(d.upper <= brute + tol + 1e-12, "case {case} {method:?}: upper {} vs brute {brute}", d.upper);
            assert!(d.upper >= brute - h / 2.0 - 1e-12);
            assert!(d.converged && d.upper - d.lower <= tol * (1.0 + 1e-9));
            brackets.push(d);
        }
        assert!(brackets[0].lower <= brackets[1].upper + 1e-12 && brackets[1].lower <= brackets[0].upper + 1e-12);
        // Eising's distance is never larger than the paper's quantity, and is below a
        // brute-force grid over the complex plane.
        let e = eising_distance(a.as_ref(), c.as_ref(), 1e-5, brackets[0].upper).unwrap();
        assert!(
            e.upper <= brackets[0].upper + 1e-12,
            "case {case}: delta_c {} > delta_jw {}",
            e.upper,
            brackets[0].upper
        );
        let r = w_max;
        let mut grid_min = f64::INFINITY;
        for i in 0..=60 {
            let x = -r + 2.0 * r * i as f64 / 60.0;
            let mut cx = SingularValueCurve::new(a.as_ref(), c.as_ref(), x);
            for j in 0..=60 {
                grid_min = grid_min.min(cx.s(r * j as f64 / 60.0).unwrap());
            }
        }
        assert!(e.lower <= grid_min + 1e-12, "case {case}: delta_c lower {} > grid {grid_min}", e.lower);
    }
}

/// A minimum far out on the axis with a small `s(0)`: a real mode at -0.1 seen through 0.1 and a
/// lightly damped pair at -0.01 +- 5j seen through 0.01 only. `s(0)` is about 0.1 and `||A||` about
/// 5, so the minimiser (near w = 5) lies beyond `||A|| * s(0)` but inside the proven range
/// `[0, ||A|| + s(0)]`. Reference, by a second algorithm: `s` is 1-Lipschitz (Weyl), so a uniform
/// grid of spacing h over [0, 6] brackets its minimum in `[min_grid - h/2, min_grid]`. Both
/// methods' brackets must meet it, at w near 5; Eising's distance over the complex plane is at
/// most delta_jw and is attained near the pair, at lambda near -0.01 + 5j.
#[test]
fn a_minimum_beyond_norm_times_s0_is_found_by_both_methods_and_by_eising() {
    let a = Mat::from_fn(3, 3, |i, j| match (i, j) {
        (0, 0) => -0.1,
        (1, 1) | (2, 2) => -0.01,
        (1, 2) => 5.0,
        (2, 1) => -5.0,
        _ => 0.0,
    });
    let c = Mat::from_fn(1, 3, |_, j| [0.1, 0.01, 0.0][j]);
    let mut curve = SingularValueCurve::new(a.as_ref(), c.as_ref(), 0.0);
    let h = 1e-4;
    let (mut best, mut w_best) = (f64::INFINITY, 0.0);
    for k in 0..=60_000 {
        let w = k as f64 * h;
        let v = curve.s(w).unwrap();
        if v < best {
            (best, w_best) = (v, w);
        }
    }
    assert!((w_best - 5.0).abs() < 0.05, "grid minimum at w = {w_best}");
    assert!(curve.s(0.0).unwrap() > 10.0 * best, "s(0) = {} vs min {best}", curve.s(0.0).unwrap());
    let tol = 1e-7;
    for method in [Method::BranchAndBound, Method::Hamiltonian] {
        let b = delta_jw(a.as_ref(), c.as_ref(), tol, method).unwrap();
        assert!(b.upper <= best + tol && b.lower >= best - 0.5 * h - tol, "{method:?}: {b:?} vs grid {best}");
        assert!(b.upper - b.lower <= 2.0 * tol && (b.omega - 5.0).abs() < 0.05, "{method:?}: {b:?}");
        // The level-set test resolves here: no silent fallback to the branch and bound.
        assert_eq!(b.method, method);
    }
    let e = eising_distance(a.as_ref(), c.as_ref(), 1e-6, best).unwrap();
    assert!(e.upper <= best * (1.0 + 1e-6) && e.lower <= e.upper, "{e:?}");
    assert!((e.lambda[1].abs() - 5.0).abs() < 0.05 && (e.lambda[0] + 0.01).abs() < 0.05, "{e:?}");
}

#[test]
fn the_scaled_box_scales_its_estimate_and_evidence() {
    let b = attractor_box(&rossler(), &settings(100.0, 500.0), &names(3)).unwrap();
    let s = [1.0, 2.0, 0.01];
    let c = b.scaled(&s);
    for (i, &k) in s.iter().enumerate() {
        assert_eq!(c.sigma[i], b.sigma[i] * k);
        assert_eq!(c.estimate.upper[i], b.estimate.upper[i] * k);
        assert_eq!(c.estimate.fits[i].upper, b.estimate.fits[i].upper * k);
        assert_eq!(c.estimate.fits[i].largest, b.sigma_measured[i] * k);
        assert_eq!(c.estimate.block_maxima[i][7], b.estimate.block_maxima[i][7] * k);
        assert_eq!(c.trajectory_maxima[3][i], b.trajectory_maxima[3][i] * k);
    }
    // Relative figures do not move.
    assert_eq!((c.bound_gap, c.disagreement, &c.margin), (b.bound_gap, b.disagreement, &b.margin));
}

#[test]
fn a_tail_fit_over_most_of_the_maxima_is_flagged_and_bad_settings_are_refused() {
    let s = AttractorSettings { trajectories: 1, ..settings(100.0, 500.0) };
    let b = attractor_box(&rossler(), &s, &names(3)).unwrap();
    assert!(b.warnings.iter().any(|w| w.contains("the 16 largest of only 16 block maxima")), "{:?}", b.warnings);
    let bad = AttractorSettings { blocks_per_trajectory: 0, ..settings(100.0, 500.0) };
    let e = attractor_box(&rossler(), &bad, &names(3)).unwrap_err();
    assert_eq!(e, AttractorError::Setting("blocks_per_trajectory"));
}
