//! `delta_jw` by level sets of the Hamiltonian `H(g) = [[A, I], [C'C - g^2 I, -A']]`:
//! `g` is a singular value of `[j w I - A; C]` exactly when `j w` is an eigenvalue of `H(g)`.
//! So `H(g)` has no imaginary-axis eigenvalue iff `g < delta_jw`, which certifies a lower bound
//! (Byers' test). The upper bound comes down by evaluating `s` at the midpoints of the
//! intervals those eigenvalues bound (Boyd-Balakrishnan), polished with Brent inside the best
//! interval; convergence is quadratic.

use super::SingularValueCurve;
use super::bnb::natural_frequencies;
use crate::numerics::hamiltonian::{imaginary_axis_frequencies, level_set_intervals};
use crate::numerics::linalg::NoConvergence;
use crate::numerics::lipschitz1d::Bracket1d;
use crate::numerics::optimize::brent_minimize;
use faer::Mat;

/// Most level-set iterations before giving up (quadratic convergence needs a handful).
const MAX_ITERATIONS: usize = 60;
/// A candidate crossing is confirmed when `s` is within this fraction of the bracket width of
/// the level at the candidate, or changes side of the level within a window around it.
const CONFIRM_FRACTION: f64 = 1e-3;
/// Relative half-width of that window (eigenvalue frequencies are accurate far beyond this).
const CONFIRM_WINDOW: f64 = 1e-7;

/// Whether `s` really crosses the level `g` at (or within a tiny window of) `w`. Only crossings
/// of `s = sigma_min` bound the set `{s < g}`, so only those are kept; spurious near-axis
/// eigenvalues (a real pair near a tangency, badly scaled `H`) are dropped here.
fn confirms(curve: &mut SingularValueCurve, w: f64, g: f64, tol: f64) -> Result<bool, NoConvergence> {
    let d = curve.s(w)? - g;
    if d.abs() <= CONFIRM_FRACTION * tol {
        return Ok(true);
    }
    let eps = CONFIRM_WINDOW * (1.0 + w);
    let left = curve.s((w - eps).max(0.0))? - g;
    let right = curve.s(w + eps)? - g;
    Ok(left * d <= 0.0 || right * d <= 0.0)
}

fn hamiltonian(a: &Mat<f64>, ctc: &Mat<f64>, g: f64) -> Mat<f64> {
    let n = a.nrows();
    Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => f64::from(u8::from(i == j - n)),
        (false, true) => ctc[(i - n, j)] - if i - n == j { g * g } else { 0.0 },
        (false, false) => -a[(j - n, i - n)],
    })
}

/// Minimises `s` over `w >= 0` to a certified bracket of width `tol`; `None` when the
/// imaginary-axis test cannot be resolved numerically (the caller falls back to the branch
/// and bound).
pub(super) fn minimize_s(curve: &mut SingularValueCurve, tol: f64) -> Result<Option<Bracket1d>, NoConvergence> {
    let a = curve.a_shifted();
    let c = curve.c().to_owned();
    let ctc = c.transpose() * &c;
    let w_max = curve.norm_a()? + curve.s(0.0)?;
    let (mut wu, mut gu) = (0.0, f64::INFINITY);
    for w in natural_frequencies(curve, w_max)? {
        let v = curve.s(w)?;
        if v < gu {
            (wu, gu) = (w, v);
        }
    }
    let mut solves = 0;
    for _ in 0..MAX_ITERATIONS {
        let g = gu - tol;
        if g <= 0.0 {
            return Ok(Some(Bracket1d { lower: 0.0, upper: gu, argmin: wu, evaluations: solves, converged: true }));
        }
        let h = hamiltonian(&a, &ctc, g);
        solves += 1;
        let mut ws = imaginary_axis_frequencies(h.as_ref())?;
        // Keep only crossings of sigma_min confirmed on the curve itself.
        let mut confirmed = Vec::with_capacity(ws.len());
        for &w in &ws {
            if confirms(curve, w, g, tol)? {
                confirmed.push(w);
            }
        }
        ws = confirmed;
        if ws.is_empty() {
            return Ok(Some(Bracket1d { lower: g, upper: gu, argmin: wu, evaluations: solves, converged: true }));
        }
        let intervals = level_set_intervals(&ws);
        let mut best = (f64::INFINITY, 0.0, (0.0, 0.0));
        for &(lo, hi) in &intervals {
            let w = 0.5 * (lo + hi);
            let v = curve.s(w)?;
            if v < best.0 {
                best = (v, w, (lo, hi));
            }
        }
        if best.0 >= gu {
            return Ok(None);
        }
        (gu, wu) = (best.0, best.1);
        // Polish inside the interval that holds the best probe.
        let (lo, hi) = best.2;
        if let Ok((w, v)) = brent_minimize(|w| curve.s(w).map_err(|e| e.to_string()), lo, hi, 1e-12, 200)
            && v < gu
        {
            (gu, wu) = (v, w);
        }
    }
    Ok(None)
}
