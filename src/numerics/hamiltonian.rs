//! Level-set methods on Hamiltonian matrices (Byers; Boyd-Balakrishnan; Bruinsma-Steinbuch):
//! a singular-value curve reaches the level `g` at frequency `w` exactly when `j w` is an
//! eigenvalue of a Hamiltonian matrix built for `g`. One routine serves the distance to
//! unobservability (the minimum of `sigma_min`) and the H-infinity norm (the maximum of
//! `sigma_max`).
//!
//! Each iteration tests the level just past the best value found: no imaginary-axis eigenvalue
//! certifies the extremum; otherwise the curve is probed at the midpoints of the intervals the
//! crossing frequencies bound (at least one lies on the far side of the level), polished with
//! Brent inside the best interval. Convergence is quadratic.

use super::linalg::{NoConvergence, eigenvalues};
use super::lipschitz1d::Bracket1d;
use super::optimize::brent_minimize;
use faer::{Mat, MatRef};

/// Relative size of `|Re lambda|` (to `1 + ||H||_max`) below which an eigenvalue is taken as a
/// candidate on the imaginary axis; candidates are then confirmed on the curve itself.
pub const IMAG_CANDIDATE_TOL: f64 = 1e-6;
/// A candidate crossing is confirmed when the curve is within this fraction of the bracket
/// width of the level at the candidate, or changes side of the level within a small window.
const CONFIRM_FRACTION: f64 = 1e-3;
/// Relative half-width of that window (eigenvalue frequencies are accurate far beyond this).
const CONFIRM_WINDOW: f64 = 1e-7;
/// Most iterations (quadratic convergence needs a handful).
const MAX_ITERATIONS: usize = 60;

/// Frequencies `w >= 0` of the eigenvalues of `h` that lie (numerically) on the imaginary
/// axis, sorted and with near-duplicates merged.
pub fn imaginary_axis_frequencies(h: MatRef<'_, f64>) -> Result<Vec<f64>, NoConvergence> {
    let mut scale = 0.0_f64;
    for j in 0..h.ncols() {
        for i in 0..h.nrows() {
            scale = scale.max(h[(i, j)].abs());
        }
    }
    let tol = IMAG_CANDIDATE_TOL * (1.0 + scale);
    let mut w: Vec<f64> = eigenvalues(h)?.into_iter().filter(|z| z.re.abs() <= tol).map(|z| z.im.abs()).collect();
    w.sort_by(f64::total_cmp);
    w.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (1.0 + b.abs()));
    Ok(w)
}

/// The intervals between consecutive points of `{0} U ws`, whose midpoints are the probes of a
/// level-set iteration. Every interval of `w >= 0` on which the curve is on the far side of the
/// level is a union of such intervals, so at least one midpoint lies inside it.
pub fn level_set_intervals(ws: &[f64]) -> Vec<(f64, f64)> {
    let mut pts = Vec::with_capacity(ws.len() + 1);
    pts.push(0.0);
    pts.extend(ws.iter().copied().filter(|&w| w > 0.0));
    pts.windows(2).map(|p| (p[0], p[1])).collect()
}

/// Which extremum of the curve is sought.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extremum {
    /// The minimum (distance to unobservability).
    Min,
    /// The maximum (H-infinity norm).
    Max,
}

/// The extremum over `w >= 0` of `curve(w)` to a certified bracket of width `tol`, where
/// `hamiltonian(g)` has `j w` as an eigenvalue exactly when the curve family reaches the level
/// `g` at `w`, and the curve's extremum is only approached from the far side when the level is
/// passed. `seeds` are starting frequencies. For `Min` the bracket is `[certified, attained]`,
/// for `Max` it is `[attained, certified]`; `argmin` holds the attaining frequency. `None` when
/// the imaginary-axis test cannot be resolved numerically (callers fall back to a branch and
/// bound).
pub fn level_set_extremum<F, H>(
    mut curve: F,
    hamiltonian: H,
    seeds: &[f64],
    tol: f64,
    which: Extremum,
) -> Result<Option<Bracket1d>, NoConvergence>
where
    F: FnMut(f64) -> Result<f64, NoConvergence>,
    H: Fn(f64) -> Mat<f64>,
{
    // Work with g(w) = sign * curve(w), always minimised.
    let sign = match which {
        Extremum::Min => 1.0,
        Extremum::Max => -1.0,
    };
    let mut g = |w: f64| curve(w).map(|v| sign * v);
    let (mut wb, mut best) = (0.0, f64::INFINITY);
    for &w in seeds {
        let v = g(w)?;
        if v < best {
            (wb, best) = (w, v);
        }
    }
    let bracket = |best: f64, level: f64, wb: f64, solves: usize| {
        let (attained, certified) = (sign * best, sign * level);
        let (lower, upper) = if sign > 0.0 { (certified.max(0.0), attained) } else { (attained, certified) };
        Bracket1d { lower, upper, argmin: wb, evaluations: solves, converged: true }
    };
    let mut solves = 0;
    for _ in 0..MAX_ITERATIONS {
        let level = best - tol;
        if sign > 0.0 && level <= 0.0 {
            return Ok(Some(bracket(best, 0.0, wb, solves)));
        }
        solves += 1;
        let candidates = imaginary_axis_frequencies(hamiltonian(sign * level).as_ref())?;
        let mut ws = Vec::with_capacity(candidates.len());
        for w in candidates {
            let d = g(w)? - level;
            let confirmed = d.abs() <= CONFIRM_FRACTION * tol || {
                let eps = CONFIRM_WINDOW * (1.0 + w);
                (g((w - eps).max(0.0))? - level) * d <= 0.0 || (g(w + eps)? - level) * d <= 0.0
            };
            if confirmed {
                ws.push(w);
            }
        }
        if ws.is_empty() {
            return Ok(Some(bracket(best, level, wb, solves)));
        }
        let mut probe = (f64::INFINITY, 0.0, (0.0, 0.0));
        for (lo, hi) in level_set_intervals(&ws) {
            let w = 0.5 * (lo + hi);
            let v = g(w)?;
            if v < probe.0 {
                probe = (v, w, (lo, hi));
            }
        }
        if probe.0 >= best {
            return Ok(None);
        }
        (best, wb) = (probe.0, probe.1);
        let (lo, hi) = probe.2;
        if let Ok((w, v)) = brent_minimize(|w| g(w).map_err(|e| e.to_string()), lo, hi, 1e-12, 200)
            && v < best
        {
            (best, wb) = (v, w);
        }
    }
    Ok(None)
}

/// A level set on the unit circle, `theta = 2 atan(w)` for `w >= 0` (`theta in [0, pi)`):
/// [`level_set_extremum`] of `curve(theta)` where `pencil(g) = (L, M)` has `e^{j theta}` as a
/// generalized eigenvalue exactly when the curve family reaches `g` at `theta`. The Cayley map
/// `z = (1 + s) / (1 - s)` takes the circle to the imaginary axis and the pencil to the matrix
/// `(L + M)^-1 (L - M)`; `theta = pi`, the map's point at infinity, is seeded within 1e-8 rad.
/// `seeds` are angles; the bracket's `argmin` is an angle.
pub fn circle_level_set_extremum<F, P>(
    mut curve: F,
    pencil: P,
    seeds: &[f64],
    tol: f64,
    which: Extremum,
) -> Result<Option<Bracket1d>, NoConvergence>
where
    F: FnMut(f64) -> Result<f64, NoConvergence>,
    P: Fn(f64) -> (Mat<f64>, Mat<f64>),
{
    const NEAR_PI: f64 = 1e8;
    let mut w_seeds: Vec<f64> = seeds.iter().map(|t| (0.5 * t.abs()).tan().clamp(0.0, NEAR_PI)).collect();
    w_seeds.extend([0.0, NEAR_PI]);
    let cayley = |g: f64| {
        let (l, m) = pencil(g);
        let plus = &l + &m;
        let minus = &l - &m;
        super::linalg::solve(plus.as_ref(), minus.as_ref())
    };
    let found = level_set_extremum(|w| curve(2.0 * w.atan()), cayley, &w_seeds, tol, which)?;
    Ok(found.map(|b| Bracket1d { argmin: 2.0 * b.argmin.atan(), ..b }))
}
