//! The stabilising solution of a continuous algebraic Riccati equation
//! `F' X + X F + X S X + R = 0` (`S`, `R` symmetric, `S` possibly indefinite) from the stable
//! invariant subspace of its Hamiltonian `H = [[F, S], [-R, -F']]`, found with the matrix sign
//! function (Newton's iteration with determinant scaling, Byers 1987). The caller verifies what
//! it builds from `X`: this module only promises the residual it reports.

use super::linalg::{all_finite, frobenius};
use faer::linalg::solvers::{DenseSolveCore, SolveLstsq};
use faer::{Mat, MatRef};

/// Most Newton steps of the sign iteration (with determinant scaling a well-separated spectrum
/// converges in about 10 to 20; a failing equation costs this many inversions).
const MAX_STEPS: usize = 40;

/// A stabilising solution and how well it solves the equation.
#[derive(Clone, Debug)]
pub struct RiccatiSolution {
    /// `X` (symmetrised).
    pub x: Mat<f64>,
    /// `||F' X + X F + X S X + R||_F / (2 ||F|| ||X|| + ||S|| ||X||^2 + ||R||)` (Frobenius norms).
    pub relative_residual: f64,
    /// Newton steps of the sign iteration.
    pub steps: usize,
}

/// `sign(h)` by the scaled Newton iteration `Z <- (c Z + (c Z)^-1) / 2`, `c = |det Z|^(-1/m)`;
/// `None` when it does not converge (an eigenvalue of `h` on or near the imaginary axis). It
/// stops when a step changes `Z` by at most `1e-13 m |Z|`, or, past the scaled phase, when the
/// change is at most `1e-8 |Z|` and no longer halves (rounding, amplified by eigenvalues close
/// to the axis, has become the floor).
pub fn matrix_sign(h: MatRef<'_, f64>) -> Option<(Mat<f64>, usize)> {
    let m = h.nrows();
    let mut z = h.to_owned();
    let mut scaling = true;
    let mut last_change = f64::INFINITY;
    for step in 1..=MAX_STEPS {
        let lu = z.partial_piv_lu();
        let u = lu.U();
        let log_det: f64 = (0..m).map(|i| u[(i, i)].abs().ln()).sum();
        if !log_det.is_finite() {
            return None;
        }
        let inv = lu.inverse();
        let c = if scaling { (-log_det / m as f64).exp() } else { 1.0 };
        let next = Mat::from_fn(m, m, |i, j| 0.5 * (c * z[(i, j)] + inv[(i, j)] / c));
        let change = frobenius((&next - &z).as_ref());
        let size = frobenius(next.as_ref());
        z = next;
        if !size.is_finite() {
            return None;
        }
        if change <= 1e-13 * m as f64 * size {
            return Some((z, step));
        }
        if !scaling && change <= 1e-8 * size && change > 0.5 * last_change {
            return Some((z, step));
        }
        // Scaling only helps far from convergence; near it, it would slow the quadratic phase.
        if change <= 1e-2 * size {
            scaling = false;
        }
        last_change = change;
    }
    None
}

/// The solution of `F' X + X F + X S X + R = 0` from the stable invariant subspace of the
/// Hamiltonian (the stabilising one, `F + S X` Hurwitz, when that subspace has the graph form
/// `[I; X]`); `None` when the sign iteration does not converge (eigenvalues on or near the
/// imaginary axis) or `X` is not finite. The residual is reported, not enforced: callers check
/// what they build from `X`.
pub fn care_stabilizing(f: MatRef<'_, f64>, s: MatRef<'_, f64>, r: MatRef<'_, f64>) -> Option<RiccatiSolution> {
    let n = f.nrows();
    let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => f[(i, j)],
        (true, false) => s[(i, j - n)],
        (false, true) => -r[(i - n, j)],
        (false, false) => -f[(j - n, i - n)],
    });
    let (w, steps) = matrix_sign(h.as_ref())?;
    // (W + I) [I; X] = 0: [W12; W22 + I] X = -[W11 + I; W21].
    let lhs = Mat::from_fn(2 * n, n, |i, j| w[(i, n + j)] + if i == n + j { 1.0 } else { 0.0 });
    let rhs = Mat::from_fn(2 * n, n, |i, j| -(w[(i, j)] + if i == j { 1.0 } else { 0.0 }));
    let x = lhs.qr().solve_lstsq(&rhs);
    let x = Mat::from_fn(n, n, |i, j| 0.5 * (x[(i, j)] + x[(j, i)]));
    if !all_finite(x.as_ref()) {
        return None;
    }
    let fx = f.transpose() * &x;
    let res = &fx + fx.transpose() + &x * s * &x + r;
    let nx = frobenius(x.as_ref());
    let scale = 2.0 * frobenius(f) * nx + frobenius(s) * nx * nx + frobenius(r);
    let relative_residual = frobenius(res.as_ref()) / scale.max(f64::MIN_POSITIVE);
    Some(RiccatiSolution { x, relative_residual, steps })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::{eigenvalues, mat_from_rows, max_abs};

    #[test]
    fn scalar_equation_matches_the_quadratic_formula() {
        // 2 f x + s x^2 + r = 0 with f = 1, s = -1, r = 3: x = 1 + 2 = 3 (f + s x = -2 < 0).
        let m = |v: f64| mat_from_rows(&[vec![v]]);
        let sol = care_stabilizing(m(1.0).as_ref(), m(-1.0).as_ref(), m(3.0).as_ref()).unwrap();
        assert!((sol.x[(0, 0)] - 3.0).abs() < 1e-12, "{}", sol.x[(0, 0)]);
    }

    #[test]
    fn lqr_equation_of_a_double_integrator_matches_its_closed_form() {
        // F = A = [[0, 1], [0, 0]], S = -B B', R = I with B = e2: the LQR Riccati equation A' X + X A - X B B' X + I = 0 of the double integrator has
        // X = [[sqrt 3, 1], [1, sqrt 3]].
        let a = mat_from_rows(&[vec![0.0, 1.0], vec![0.0, 0.0]]);
        let s = mat_from_rows(&[vec![0.0, 0.0], vec![0.0, -1.0]]);
        let r = mat_from_rows(&[vec![1.0, 0.0], vec![0.0, 1.0]]);
        let sol = care_stabilizing(a.as_ref(), s.as_ref(), r.as_ref()).unwrap();
        let r3 = 3f64.sqrt();
        for (i, j, v) in [(0, 0, r3), (0, 1, 1.0), (1, 0, 1.0), (1, 1, r3)] {
            assert!((sol.x[(i, j)] - v).abs() < 1e-12, "X[{i},{j}] = {}", sol.x[(i, j)]);
        }
        assert!(sol.relative_residual < 1e-14);
        let cl = &a + &s * &sol.x;
        assert!(eigenvalues(cl.as_ref()).unwrap().iter().all(|z| z.re < 0.0));
    }

    #[test]
    fn imaginary_axis_eigenvalues_are_refused() {
        // F = 0, S = 0, R = 0: H = 0 has every eigenvalue on the axis.
        let z = Mat::<f64>::zeros(2, 2);
        assert!(care_stabilizing(z.as_ref(), z.as_ref(), z.as_ref()).is_none());
        // A pure oscillator: H has eigenvalues +-i.
        let h = mat_from_rows(&[vec![0.0, 1.0], vec![-1.0, 0.0]]);
        assert!(matrix_sign(h.as_ref()).is_none());
    }

    #[test]
    fn sign_is_refused_on_the_axis_after_the_step_cap_and_exact_off_it() {
        // Eigenvalues +-i and 2: the scaled Newton map keeps +-i on the imaginary axis without
        // reaching 0 (so no LU breaks down), and the iteration runs into its step cap.
        let on_axis = mat_from_rows(&[vec![0.0, 1.0, 0.0], vec![-1.0, 0.0, 0.0], vec![0.0, 0.0, 2.0]]);
        assert!(matrix_sign(on_axis.as_ref()).is_none());
        // [[a, 1], [-1, a]] has eigenvalues a +- i and sign(h) = sign(a) I.
        let h = |a: f64| mat_from_rows(&[vec![a, 1.0], vec![-1.0, a]]);
        for a in [0.5, -0.5, 1e-9] {
            let (w, _) = matrix_sign(h(a).as_ref()).unwrap();
            let want = Mat::from_fn(2, 2, |i, j| if i == j { a.signum() } else { 0.0 });
            assert!(max_abs((&w - &want).as_ref()) < 1e-13, "{a}");
        }
    }

    #[test]
    fn sign_near_the_axis_stops_at_the_rounding_floor() {
        // h = [[1, 1], [-(1 - e), -1]] has h^2 = e I, so sign(h) = h / sqrt e, with eigenvalues
        // +-sqrt e next to the axis. At e = 1e-8 the steps stall near 5e-9 of |Z|, above the
        // 1e-13 m test; the answer is still right to the rounding of 1 - e (1e-16 / e = 1e-8,
        // halved by the square root), and 1e-7 leaves a factor 20.
        let e = 1e-8;
        let h = mat_from_rows(&[vec![1.0, 1.0], vec![-(1.0 - e), -1.0]]);
        let (w, steps) = matrix_sign(h.as_ref()).expect("converged to the rounding floor");
        let want = Mat::from_fn(2, 2, |i, j| h[(i, j)] / e.sqrt());
        assert!(max_abs((&w - &want).as_ref()) <= 1e-7 * max_abs(want.as_ref()), "{w:?} after {steps} steps");
    }

    #[test]
    fn sign_of_a_diagonalisable_matrix_is_exact() {
        // h = V diag(-2, 3) V^-1 with V = [[1, 1], [0, 1]]: sign(h) = V diag(-1, 1) V^-1
        // = [[-1, 2], [0, 1]].
        let h = mat_from_rows(&[vec![-2.0, 5.0], vec![0.0, 3.0]]);
        let (w, _) = matrix_sign(h.as_ref()).unwrap();
        let want = mat_from_rows(&[vec![-1.0, 2.0], vec![0.0, 1.0]]);
        assert!(max_abs((&w - &want).as_ref()) < 1e-13);
    }
}
