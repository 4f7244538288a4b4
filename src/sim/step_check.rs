//! The step check before a run (docs/method.md §7.1): the fixed RK4 step `dt` must lie inside
//! RK4's stability region for every decaying mode of the simulated loops' linear blocks, or the
//! run diverges for a reason that is the simulator's, not the design's. RK4 applied to
//! `y' = lambda y` multiplies by `R(h lambda)`, `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`; a step is
//! stable for `lambda` when `|R(s lambda)| <= 1` for every `s` in `(0, h]`.
//!
//! The blocks are the observer `Abar - Lbar Cbar`, the controlled plant `A - B K`, the
//! unprotected estimator `A - L C` and the mask's linear part `Phi`: the exact receiver's whole
//! linear part is block triangular in the error coordinates with these blocks. The mask's
//! nonlinearity changes at a rate of at most `ell` (its certified Lipschitz bound over the box),
//! and `dt ell` must stay below RK4's real-axis limit too. The check is necessary, not
//! sufficient: the nonlinear loop can still leave RK4's region where the linear blocks do not.

use super::model::SimModel;
use crate::numerics::linalg::{NoConvergence, eigenvalues};
use faer::c64;
use serde::Serialize;

/// Where RK4's stability region crosses the negative real axis: `R(-x) = 1` at x = 2.7853.
pub const REAL_AXIS_LIMIT: f64 = 2.785_293_563_405_282;

/// How far along a ray the march goes: RK4's stability region lies within |z| < 2.83.
const RAY_RADIUS: f64 = 3.0;
/// Samples along a ray before the crossing is bisected.
const RAY_SAMPLES: usize = 3000;
/// Bisection steps on the crossing (its bracket of 1e-3 shrinks to below f64's resolution).
const RAY_BISECTIONS: usize = 60;

/// `|R(z)|` of RK4.
fn amplification(z: c64) -> f64 {
    let z2 = z * z;
    let r = c64::new(1.0, 0.0) + z + z2 * 0.5 + z2 * z * (1.0 / 6.0) + z2 * z2 * (1.0 / 24.0);
    r.norm()
}

/// The largest step `h` with `|R(s lambda)| <= 1` for every `s <= h`, for a decaying mode
/// (`Re lambda < 0`); `None` for a mode that does not decay (no step makes RK4 contract it).
pub fn largest_stable_step(lambda: c64) -> Option<f64> {
    if lambda.re >= 0.0 {
        return None;
    }
    let r = lambda.norm();
    // March along the ray z = s lambda, |z| in (0, RAY_RADIUS], to the first growth, then bisect.
    let at = |x: f64| amplification(lambda * (x / r));
    let mut lo = 0.0;
    for k in 1..=RAY_SAMPLES {
        let x = RAY_RADIUS * k as f64 / RAY_SAMPLES as f64;
        if at(x) > 1.0 {
            let mut hi = x;
            for _ in 0..RAY_BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if at(mid) > 1.0 { hi = mid } else { lo = mid }
            }
            return Some(lo / r);
        }
        lo = x;
    }
    Some(RAY_RADIUS / r)
}

/// The binding mode of the step check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepLimit {
    /// Which block.
    pub block: &'static str,
    /// The mode `[re, im]` (for the nonlinearity: `[-ell, 0]`).
    pub eigenvalue: [f64; 2],
    /// The largest step that the block allows (s).
    pub largest: f64,
}

/// The smallest of the blocks' largest stable steps, and the block that sets it; `ell` is the
/// certified Lipschitz bound of the mask's nonlinearity over the box.
pub fn step_limit(model: &SimModel, ell: f64) -> Result<Option<StepLimit>, NoConvergence> {
    let mm = &model.mats;
    let blocks = [
        ("observer Abar - Lbar Cbar", &mm.a_bar - &mm.l_bar * &mm.c_bar),
        ("controlled plant A - B K", &mm.a - &mm.b * &mm.k),
        ("unprotected estimator A - L C", &mm.a - &mm.l_plain * &mm.c),
    ];
    let mut best: Option<StepLimit> = None;
    let mut consider = |block: &'static str, z: c64, h: f64| {
        if best.as_ref().is_none_or(|b| h < b.largest) {
            best = Some(StepLimit { block, eigenvalue: [z.re, z.im], largest: h });
        }
    };
    for (block, m) in &blocks {
        for z in eigenvalues(m.as_ref())? {
            if let Some(h) = largest_stable_step(z) {
                consider(block, z, h);
            }
        }
    }
    let nxi = model.nxi();
    let phi = faer::Mat::from_fn(nxi, nxi, |i, j| model.phi_linear.at(i, j));
    for z in eigenvalues(phi.as_ref())? {
        if let Some(h) = largest_stable_step(z) {
            consider("mask's linear part Phi", z, h);
        }
    }
    if ell > 0.0 {
        consider("mask's nonlinearity (rate bound ell over the box)", c64::new(-ell, 0.0), REAL_AXIS_LIMIT / ell);
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stability_limits_are_rk4s_known_ones() {
        // Real axis: R(-x) = 1 at x = 2.785293563405282 (the real root of 1 - x + x^2/2 - x^3/6 + x^4/24 = 1).
        let x = REAL_AXIS_LIMIT;
        assert!((1.0 - x + x * x / 2.0 - x.powi(3) / 6.0 + x.powi(4) / 24.0 - 1.0).abs() < 1e-12);
        assert!((largest_stable_step(c64::new(-1.0, 0.0)).unwrap() - x).abs() < 1e-9);
        // Scaling: lambda = -100 gives 100 times less.
        assert!((largest_stable_step(c64::new(-100.0, 0.0)).unwrap() - x / 100.0).abs() < 1e-11);
        // Near the imaginary axis the limit tends to 2 sqrt(2) (|R(iy)|^2 = 1 - y^6/72 + y^8/576).
        let h = largest_stable_step(c64::new(-1e-9, 1.0)).unwrap();
        assert!((h - 8f64.sqrt()).abs() < 1e-6, "{h}");
        // A growing or neutral mode has no limit.
        assert_eq!(largest_stable_step(c64::new(0.5, 2.0)), None);
        assert_eq!(largest_stable_step(c64::new(0.0, 2.0)), None);
        // At the limit the amplification is 1, just beyond it more.
        let z = c64::new(-3.0, 4.0);
        let h = largest_stable_step(z).unwrap();
        assert!(amplification(z * h) <= 1.0 && amplification(z * (h * 1.001)) > 1.0);
    }
}
