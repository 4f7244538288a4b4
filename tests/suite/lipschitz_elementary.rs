//! The certified Lipschitz bound of masks with elementary functions (docs/method.md §13),
//! one function at a time, against closed forms derived by hand for each case.

use chaosmask::lipschitz::{LipschitzBound, LipschitzMethod, LipschitzSettings, lipschitz_bound};
use chaosmask::poly::{PolyMap, parse_elementary};

/// The bound of `phi` (one expression per state x1, x2, x3) over `prod [-sigma_i, sigma_i]`.
fn bound(phi: [&str; 3], sigma: [f64; 3]) -> LipschitzBound {
    let names: Vec<String> = ["x1", "x2", "x3"].iter().map(|s| s.to_string()).collect();
    let (polys, terms): (Vec<_>, Vec<_>) = phi.iter().map(|e| parse_elementary(e, &names).unwrap()).unzip();
    lipschitz_bound(&PolyMap::with_elementary(polys, terms), &sigma, &[], &LipschitzSettings::default()).unwrap()
}

/// Both ends of the bracket within the branch and bound's stopping rule (relative 1e-6) of
/// `exact`, the upper end never below it. `exact` is itself computed in floating point (a sine,
/// an SVD): the ends may pass it by 1e-12 relative, far more than either computation's rounding.
fn brackets(b: &LipschitzBound, exact: f64) {
    assert!(b.converged, "{b:?}");
    assert!(b.upper >= exact * (1.0 - 1e-12), "upper {} below the exact {exact}", b.upper);
    assert!(b.upper <= exact * (1.0 + 2e-6), "upper {} too far above {exact}", b.upper);
    assert!(b.lower <= exact * (1.0 + 1e-12) && b.lower >= exact * (1.0 - 2e-6), "lower {} vs {exact}", b.lower);
    assert_eq!(b.method, LipschitzMethod::BranchAndBoundClarke);
}

const ALPHA: f64 = 15.6;
const M0: f64 = -8.0 / 7.0;
const M1: f64 = -5.0 / 7.0;

#[test]
fn chua_diode_kink_alone_is_alpha_times_the_slope_jump() {
    // phi1 = -alpha (m0 - m1)/2 (|x + 1| - |x - 1|): slope -alpha (m0 - m1) inside (-1, 1), 0
    // outside; the box [-2.3, 2.3] holds both kinks, so ell = alpha |m0 - m1| = 15.6 * 3/7.
    let b = bound(["-15.6*(-8/7 + 5/7)/2*(abs(x1 + 1) - abs(x1 - 1))", "0", "0"], [2.3, 0.4, 3.6]);
    brackets(&b, ALPHA * (M0 - M1).abs());
}

#[test]
fn chua_whole_diode_is_alpha_times_the_largest_slope() {
    // phi1 = -alpha h(x1), h(x) = m1 x + (m0 - m1)/2 (|x + 1| - |x - 1|): slopes m0 inside,
    // m1 outside, so ell = alpha max(|m0|, |m1|) = 15.6 * 8/7.
    let b = bound(["-15.6*(-5/7*x1 + (-8/7 + 5/7)/2*(abs(x1 + 1) - abs(x1 - 1)))", "0", "0"], [2.3, 0.4, 3.6]);
    brackets(&b, ALPHA * M0.abs().max(M1.abs()));
    // On a box inside the outer segments' reach only, [-0.5, 0.5]: the inner slope m0 alone.
    let inner = bound(["-15.6*(-5/7*x1 + (-8/7 + 5/7)/2*(abs(x1 + 1) - abs(x1 - 1)))", "0", "0"], [0.5, 1.0, 1.0]);
    brackets(&inner, ALPHA * M0.abs());
}

#[test]
fn tanh_has_slope_one_at_zero() {
    // d tanh = 1 - tanh^2 <= 1, attained at 0, which every symmetric box holds.
    brackets(&bound(["tanh(x1)", "0", "0"], [3.0, 1.0, 1.0]), 1.0);
    // 2.5 tanh(x2 - 1) on x2 in [-0.5, 0.5]: the slope 2.5 (1 - tanh^2(x2 - 1)) is largest where
    // |x2 - 1| is smallest, at x2 = 0.5.
    let t = 0.5f64.tanh();
    brackets(&bound(["0", "2.5*tanh(x2 - 1)", "0"], [1.0, 0.5, 1.0]), 2.5 * (1.0 - t * t));
}

#[test]
fn sin_on_a_box_narrower_than_pi_is_the_cos_bound() {
    // sin(x1 + 1) on x1 in [-0.5, 0.5]: slope cos(x1 + 1) over [0.5, 1.5], largest cos(0.5).
    brackets(&bound(["sin(x1 + 1)", "0", "0"], [0.5, 1.0, 1.0]), 0.5f64.cos());
    // sin(2 x3) on [-3, 3]: slope 2 cos(2 x3), 2 at 0.
    brackets(&bound(["0", "0", "sin(2*x3)"], [1.0, 1.0, 3.0]), 2.0);
}

#[test]
fn cos_and_exp_are_largest_at_the_box_edge() {
    // d cos(x1) = -sin(x1): |sin| on [-1, 1] is largest at the ends, sin(1).
    brackets(&bound(["cos(x1)", "0", "0"], [1.0, 1.0, 1.0]), 1f64.sin());
    // d exp(x2/2) = exp(x2/2)/2, largest at x2 = 2: e/2.
    brackets(&bound(["0", "exp(x2/2)", "0"], [1.0, 2.0, 1.0]), std::f64::consts::E / 2.0);
}

#[test]
fn clip_has_the_slope_of_its_argument_inside_its_bounds() {
    // 3 clip(x1, -1, 1) on [-2, 2]: slope 3 inside (-1, 1), 0 outside.
    brackets(&bound(["3*clip(x1, -1, 1)", "0", "0"], [2.0, 1.0, 1.0]), 3.0);
    // On [-0.5, 0.5] the clip never acts: the same slope 3.
    brackets(&bound(["3*clip(x1, -1, 1)", "0", "0"], [0.5, 1.0, 1.0]), 3.0);
}

#[test]
fn a_product_with_abs_takes_its_norm_at_a_corner() {
    // phi1 = |x1| x2: gradient (sign(x1) x2, |x1|), norm sqrt(x2^2 + x1^2), largest at the
    // corner (1, 2): sqrt(5).
    brackets(&bound(["abs(x1)*x2", "0", "0"], [1.0, 2.0, 1.0]), 5f64.sqrt());
}

#[test]
fn a_network_of_tanh_units_has_the_norm_of_its_weights() {
    // phi = W tanh(x): Jacobian W diag(1 - tanh^2), at 0 exactly W, and no larger anywhere
    // (||W D|| <= ||W|| ||D||, ||D|| <= 1). ||W||_2 from nalgebra's SVD, a second route.
    let w = [[2.0, -1.2, 0.0], [1.9995, 1.71, 1.15], [-4.75, 0.0, 1.1]];
    let phi: Vec<String> =
        w.iter().map(|r| format!("{}*tanh(x1) + {}*tanh(x2) + {}*tanh(x3)", r[0], r[1], r[2])).collect();
    let b = bound([&phi[0], &phi[1], &phi[2]], [1.0, 2.0, 3.0]);
    let norm: f64 = nalgebra::Matrix3::from_fn(|i, j| w[i][j]).singular_values().max();
    // The lower end is attained at 0 exactly; the upper end needs the bound along J's top
    // singular direction (the maximum is flat along the top singular vector's small
    // components, where the entrywise radius alone overestimates at first order).
    brackets(&b, norm);
}

#[test]
fn min_and_max_give_a_sound_bracket_where_the_hull_is_loose() {
    // phi1 = max(x1, 2 x2): gradient (1, 0) or (0, 2), so ell = 2. Boxes on the tie line see
    // the hull [0, 1] x [0, 2] of both, whose norm bound is sqrt(5): the bracket is sound,
    // [2, <= sqrt(5)], and says it did not converge (docs/method.md §13).
    let settings = LipschitzSettings { max_boxes: 2_000, ..LipschitzSettings::default() };
    let names: Vec<String> = ["x1", "x2", "x3"].iter().map(|s| s.to_string()).collect();
    let (polys, terms): (Vec<_>, Vec<_>) =
        ["max(x1, 2*x2)", "0", "min(x3, 0)"].iter().map(|e| parse_elementary(e, &names).unwrap()).unzip();
    let b = lipschitz_bound(&PolyMap::with_elementary(polys, terms), &[1.0, 1.0, 1.0], &[], &settings).unwrap();
    assert!((b.lower - 2.0).abs() < 1e-12, "{b:?}");
    assert!(b.upper >= 2.0 && b.upper <= 5f64.sqrt() * (1.0 + 1e-9) + 1.0, "{b:?}");
    assert!(!b.converged);
}
