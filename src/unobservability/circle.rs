//! The digital protocol's distance to unobservability, `min over |z| = 1 of sigma_min([z I -
//! A; C])` (docs/method.md §12), by two independent methods.
//!
//! - Branch and bound: `z = e^{j theta}` moves at unit speed, so the curve is 1-Lipschitz in
//!   `theta` (Weyl), and for a real pair it is even in `theta`: the Piyavskii-Shubert search
//!   of the continuous distance runs over `[0, pi]`, seeded at the eigenvalues' angles.
//! - Level sets: `g` is a singular value of `[z I - A; C]` at a `z` on the circle exactly when
//!   `z` is an eigenvalue of the pencil `L - z M`, `L = [[A, I], [0, I]]`, `M = [[I, 0], [g^2 I -
//!   C'C, A']]` (from `(zI - A) u = w / g`, `(z^-1 I - A') w = (g^2 I - C'C) u`, with `z^-1 =
//!   conj z` on the circle), run by [`circle_level_set_extremum`] (a Cayley map to the
//!   imaginary axis and the level-set iteration of the continuous distance).

use super::bnb::MAX_EVALUATIONS;
use super::curve::SingularValueCurve;
use crate::numerics::hamiltonian::{Extremum, circle_level_set_extremum};
use crate::numerics::linalg::{NoConvergence, eigenvalues};
use crate::numerics::lipschitz1d::{Bracket1d, minimize};
use faer::{Mat, MatRef, c64};
use std::f64::consts::PI;

/// `sigma_min([z I - A; C])` at `z = e^{j theta}`.
fn at_angle(curve: &mut SingularValueCurve, theta: f64) -> Result<f64, NoConvergence> {
    Ok(*curve.singular_values_at(c64::new(theta.cos(), theta.sin()))?.last().expect("n >= 1"))
}

/// The eigenvalues' angles in `[0, pi]`, where the curve dips.
fn eigen_angles(a: MatRef<'_, f64>) -> Result<Vec<f64>, NoConvergence> {
    Ok(eigenvalues(a)?.iter().map(|z| z.im.atan2(z.re).abs()).collect())
}

/// The distance by the branch and bound over `theta in [0, pi]` to a certified bracket of width
/// `tol`; `argmin` is the angle (rad).
pub fn circle_distance(a: MatRef<'_, f64>, c: MatRef<'_, f64>, tol: f64) -> Result<Bracket1d, NoConvergence> {
    let mut curve = SingularValueCurve::new(a, c, 0.0);
    let seeds = eigen_angles(a)?;
    minimize(
        |t: f64| {
            let s = at_angle(&mut curve, t)?;
            Ok::<_, NoConvergence>((s, s))
        },
        0.0,
        PI,
        1.0,
        tol,
        64,
        &seeds,
        MAX_EVALUATIONS,
    )
}

/// The pencil `(L, M)` for the level `g`: `e^{j theta}` is an eigenvalue exactly where `g` is a
/// singular value.
fn pencil(a: &Mat<f64>, ctc: &Mat<f64>, g: f64) -> (Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let id = |i: usize, j: usize| f64::from(u8::from(i == j));
    let l = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => id(i, j - n),
        (false, true) => 0.0,
        (false, false) => id(i - n, j - n),
    });
    let m = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => id(i, j),
        (true, false) => 0.0,
        (false, true) => g * g * id(i - n, j) - ctc[(i - n, j)],
        (false, false) => a[(j - n, i - n)],
    });
    (l, m)
}

/// The distance by level sets to a certified bracket of width `tol` (`argmin` is the angle in
/// rad); `None` when the unit-circle test cannot be resolved numerically.
pub fn circle_distance_level_set(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    tol: f64,
) -> Result<Option<Bracket1d>, NoConvergence> {
    let mut curve = SingularValueCurve::new(a, c, 0.0);
    let (a, c) = (a.to_owned(), c.to_owned());
    let ctc = c.transpose() * &c;
    let seeds = eigen_angles(a.as_ref())?;
    circle_level_set_extremum(|t| at_angle(&mut curve, t), |g| pencil(&a, &ctc, g), &seeds, tol, Extremum::Min)
}
