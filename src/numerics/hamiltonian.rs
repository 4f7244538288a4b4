//! The imaginary-axis eigenvalue test behind the Byers / Boyd-Balakrishnan level-set methods:
//! a level `gamma` is attained by a singular-value curve at frequency `w` exactly when `j w` is
//! an eigenvalue of a Hamiltonian matrix built for that level. Used by the distance to
//! unobservability (a minimum of `sigma_min`) and the H-infinity norm (a maximum of `sigma_max`).

use super::linalg::{NoConvergence, eigenvalues};
use faer::MatRef;

/// Relative size of `|Re lambda|` (to `1 + ||H||_max`) below which an eigenvalue is taken as a
/// candidate on the imaginary axis; candidates are then confirmed on the singular values.
pub const IMAG_CANDIDATE_TOL: f64 = 1e-6;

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
    let mut w: Vec<f64> = eigenvalues(h)?
        .into_iter()
        .filter(|z| z.re.abs() <= tol)
        .map(|z| z.im.abs())
        .collect();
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
