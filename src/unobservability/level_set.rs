//! `delta_jw` by level sets of `H(g) = [[A, I], [C'C - g^2 I, -A']]`: `g` is a singular value
//! of `[j w I - A; C]` exactly when `j w` is an eigenvalue of `H(g)`, so `H(g)` has no
//! imaginary-axis eigenvalue iff `g < delta_jw` (Byers' test), which certifies the lower bound.

use super::bnb::natural_frequencies;
use super::curve::SingularValueCurve;
use crate::numerics::hamiltonian::{Extremum, level_set_extremum};
use crate::numerics::linalg::NoConvergence;
use crate::numerics::lipschitz1d::Bracket1d;
use faer::Mat;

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
/// imaginary-axis test cannot be resolved numerically.
pub(super) fn minimize_s(curve: &mut SingularValueCurve, tol: f64) -> Result<Option<Bracket1d>, NoConvergence> {
    let a = curve.a_shifted();
    let c = curve.c().to_owned();
    let ctc = c.transpose() * &c;
    let w_max = curve.norm_a()? + curve.s(0.0)?;
    let seeds = natural_frequencies(curve, w_max)?;
    level_set_extremum(|w| curve.s(w), |g| hamiltonian(&a, &ctc, g), &seeds, tol, Extremum::Min)
}
