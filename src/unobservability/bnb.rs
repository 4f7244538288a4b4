//! `delta_jw` by Piyavskii-Shubert branch and bound: `s(w)` is 1-Lipschitz in `w` (Weyl), even,
//! and its minimiser lies in `[0, ||A||_2 + s(0)]` because `s(w) >= |w| - ||A||_2`.

use super::curve::SingularValueCurve;
use crate::numerics::linalg::{NoConvergence, eigenvalues};
use crate::numerics::lipschitz1d::{Bracket1d, minimize};
use crate::numerics::optimize::brent_minimize;

/// Evaluation budget of the branch and bound (the bracket stays certified if it runs out).
pub const MAX_EVALUATIONS: usize = 2_000_000;

/// Seeds: `w = 0` and the imaginary parts of the eigenvalues of `A` (where the resolvent
/// peaks), within `[0, w_max]`.
pub(super) fn natural_frequencies(curve: &SingularValueCurve, w_max: f64) -> Result<Vec<f64>, NoConvergence> {
    let mut ws = vec![0.0];
    ws.extend(eigenvalues(curve.a_shifted().as_ref())?.iter().map(|z| z.im.abs()).filter(|&w| w <= w_max));
    ws.sort_by(f64::total_cmp);
    ws.dedup();
    Ok(ws)
}

/// Minimises `s` over `w >= 0` to a certified bracket of width `tol`.
pub(super) fn minimize_s(curve: &mut SingularValueCurve, tol: f64) -> Result<Bracket1d, NoConvergence> {
    let s0 = curve.s(0.0)?;
    let w_max = curve.norm_a()? + s0;
    let mut seeds = natural_frequencies(curve, w_max)?;
    // Polish the best seed locally so that the upper bound is sharp from the start.
    let (mut best_w, mut best_s) = (0.0, s0);
    for &w in &seeds {
        let v = curve.s(w)?;
        if v < best_s {
            (best_w, best_s) = (w, v);
        }
    }
    let half = 0.25 * (1.0 + best_w);
    if let Ok((w, v)) = brent_minimize(
        |w| curve.s(w).map_err(|e| e.to_string()),
        (best_w - half).max(0.0),
        (best_w + half).min(w_max),
        1e-12,
        200,
    ) && v < best_s
    {
        seeds.push(w);
    }
    minimize(|w| curve.s(w).map(|v| (v, v)), 0.0, w_max, 1.0, tol, 64, &seeds, MAX_EVALUATIONS)
}
