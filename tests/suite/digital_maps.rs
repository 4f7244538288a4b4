//! Natively discrete masks (`[mask] map`, docs/method.md §12): a map written by hand as the
//! Euler step of the digital twin's mask is the Euler twin itself, and the shipped Henon design
//! is infeasible by the closed-form obstruction, with its box and Lipschitz bound against the
//! Henon attractor's known extent.

use crate::common;

use chaosmask::pipeline::digital;
use chaosmask::poly::map::{Integrator, integrator_map};
use chaosmask::progress::Quiet;
use std::path::Path;

/// The parser's route (the map's coefficients as typed, split into degree one and the rest)
/// against the expansion's route (one Euler step of the twin's scaled flow, composed
/// symbolically): the same `A_h` and `phi_h` to rounding, and the design verifies.
#[test]
fn a_map_typed_as_the_euler_step_equals_the_euler_expansion_and_verifies() {
    let d = common::euler_map_twin();
    let p = d.protocol.digital().expect("digital");
    assert_eq!(p.integrator, Integrator::Map);
    let r = digital(&d, &mut Quiet).unwrap();
    let (_, scaled) = common::reference_coordinates();
    let euler =
        integrator_map(scaled.mask.phi_linear.as_ref(), &scaled.mask.phi, 0.001, Integrator::Euler, 1000).unwrap();
    let map = &r.digital.model.map;
    for i in 0..3 {
        for j in 0..3 {
            assert!((map.a[(i, j)] - euler.a[(i, j)]).abs() < 1e-15, "A_h[{i}][{j}]");
        }
    }
    let x = [0.7, -1.3, 0.02];
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    chaosmask::poly::CompiledPolyMap::new(&map.phi).eval_add(&x, &mut a);
    chaosmask::poly::CompiledPolyMap::new(&euler.phi).eval_add(&x, &mut b);
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() < 1e-18, "phi_h[{i}]: {} vs {}", a[i], b[i]);
    }
    assert!(r.digital.feasible, "the Euler map of the twin verifies at 1 ms");
    assert!(r.digital.obstruction.is_none());
    let b = r.map_box.as_ref().expect("a map mask's box");
    assert_eq!(b.orbits, d.attractor.trajectories - 1);
    assert!(r.digital.box_check.inside);
}

/// Henon's attractor at (a, b) = (1.4, 0.3) spans x in [-1.2847, 1.2730] (its extreme is on
/// the left), so y = 0.3 x_prev reaches 0.3854. The nonlinear part 1 - 1.4 x^2 has
/// `|d/dx| = 2.8 |x|`, so over the box (5 % above the measured extent) `ell_h = 2.8 sigma_x`
/// exactly, attained at the box's corner. Its row is its own input, so no `P` and `L` can pass
/// the LMI with `ell_h >= 1`; the LMI's largest `ell` is below `rho = 1`, which the margin
/// (relative to `ell_h`) shows.
#[test]
fn the_henon_design_is_infeasible_by_the_obstruction_with_the_known_box() {
    let d = chaosmask::design::load(Path::new("designs/b747-henon-digital.toml")).unwrap();
    let r = digital(&d, &mut Quiet).unwrap();
    let b = r.map_box.as_ref().expect("a map mask's box");
    assert!((b.measured[0] - 1.2847).abs() < 2e-4, "max |x| = {}", b.measured[0]);
    assert!((b.measured[1] - 0.3 * 1.2847).abs() < 1e-4, "max |y| = {}", b.measured[1]);
    assert!((r.sigma[0] / b.measured[0] - 1.05).abs() < 1e-12);
    // Henon's largest Lyapunov exponent is 0.41922 per iteration (Sprott, Chaos and Time-Series
    // Analysis, table of exponents); the estimate's blocks give its standard error.
    let l = &b.lyapunov;
    assert!(l.chaotic, "{l:?}");
    assert!((l.per_step - 0.41922).abs() < (4.0 * l.std_error).max(2e-3), "{l:?}");
    let ell = &r.digital.lipschitz;
    let exact = 2.8 * r.sigma[0];
    assert!(ell.lower <= exact * (1.0 + 1e-12) && ell.upper >= exact * (1.0 - 1e-12), "[{}, {}]", ell.lower, ell.upper);
    assert!(ell.upper - ell.lower <= 1e-9 * exact);
    let o = r.digital.obstruction.as_ref().expect("the obstruction applies");
    assert!(o.attained && o.rho == 1.0);
    let ell_max = r.digital.margin.margin * ell.upper;
    assert!(ell_max < 1.0 + 1e-9, "the LMI's largest ell {ell_max} is below rho");
    assert!(!r.digital.feasible && r.digital.gain.is_none());
    assert_eq!(r.h_max.verified, None);
}
