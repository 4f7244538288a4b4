//! Dense linear-algebra helpers on faer matrices, shared by every stage: construction from
//! rows, block assembly, norms, eigenvalues, singular values and solves.

use faer::prelude::*;
use faer::{Mat, MatRef, Side};

/// A decomposition that did not converge (faer reports this for pathological inputs only).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0} did not converge")]
pub struct NoConvergence(pub &'static str);

/// `dst[r.., c..] += scale * src`: one block of a block matrix assembled in place.
pub fn add_block(dst: &mut Mat<f64>, r: usize, c: usize, src: &Mat<f64>, scale: f64) {
    for j in 0..src.ncols() {
        for i in 0..src.nrows() {
            dst[(r + i, c + j)] += scale * src[(i, j)];
        }
    }
}

/// Builds a matrix from rows (all rows must have the same length; `rows` may be empty).
pub fn mat_from_rows(rows: &[Vec<f64>]) -> Mat<f64> {
    let nr = rows.len();
    let nc = rows.first().map_or(0, Vec::len);
    Mat::from_fn(nr, nc, |i, j| rows[i][j])
}

/// The matrix as a vector of rows (for JSON and TOML output).
pub fn mat_to_rows(m: MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}

/// The diagonal matrix with `d` on its diagonal.
pub fn diag(d: &[f64]) -> Mat<f64> {
    Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
}

/// `diag(a, b)` as a block-diagonal matrix.
pub fn block_diag(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let (ra, ca) = (a.nrows(), a.ncols());
    Mat::from_fn(ra + b.nrows(), ca + b.ncols(), |i, j| match (i < ra, j < ca) {
        (true, true) => a[(i, j)],
        (false, false) => b[(i - ra, j - ca)],
        _ => 0.0,
    })
}

/// `[a b]` (same number of rows).
pub fn hcat(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    assert_eq!(a.nrows(), b.nrows());
    let ca = a.ncols();
    Mat::from_fn(a.nrows(), ca + b.ncols(), |i, j| if j < ca { a[(i, j)] } else { b[(i, j - ca)] })
}

/// `[a; b]` (same number of columns).
pub fn vcat(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    assert_eq!(a.ncols(), b.ncols());
    let ra = a.nrows();
    Mat::from_fn(ra + b.nrows(), a.ncols(), |i, j| if i < ra { a[(i, j)] } else { b[(i - ra, j)] })
}

/// Singular values in non-increasing order.
pub fn singular_values(m: MatRef<'_, f64>) -> Result<Vec<f64>, NoConvergence> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Ok(Vec::new());
    }
    m.singular_values().map_err(|_| NoConvergence("SVD"))
}

/// The spectral norm `||m||_2` (largest singular value; 0 for an empty matrix).
pub fn spectral_norm(m: MatRef<'_, f64>) -> Result<f64, NoConvergence> {
    Ok(singular_values(m)?.first().copied().unwrap_or(0.0))
}

/// `m'm x` without forming `m'm` (the power step of the norm bounds).
pub fn gram_apply(m: MatRef<'_, f64>, x: &[f64]) -> Vec<f64> {
    let mx: Vec<f64> = (0..m.nrows()).map(|i| (0..m.ncols()).map(|k| m[(i, k)] * x[k]).sum()).collect();
    (0..m.ncols()).map(|k| (0..m.nrows()).map(|i| m[(i, k)] * mx[i]).sum()).collect()
}

/// A rigorous upper bound on `||m||_2` for a square matrix with non-negative entries, without
/// an SVD: the Collatz-Wielandt bound `lambda_max(G) <= max_i (G x)_i / x_i` on `G = m'm`
/// (non-negative) for the positive vector `x` reached by `iterations` power steps from the
/// ones vector, inflated for the rounding of the non-negative sums. Tight when the power steps
/// have converged; never below the norm.
pub fn nonnegative_norm_upper(m: MatRef<'_, f64>, iterations: usize) -> f64 {
    let n = m.nrows();
    if n == 0 {
        return 0.0;
    }
    let gram = |x: &[f64]| gram_apply(m, x);
    let positive = |y: Vec<f64>| -> Vec<f64> {
        let top = y.iter().copied().fold(0.0, f64::max);
        if !(top > 0.0 && top.is_finite()) {
            return vec![1.0; y.len()];
        }
        y.into_iter().map(|v| (v / top).max(1e-6)).collect()
    };
    let mut x = vec![1.0; m.ncols()];
    for _ in 0..iterations {
        x = positive(gram(&x));
    }
    let gx = gram(&x);
    let ratio = gx.iter().zip(&x).map(|(g, xi)| g / xi).fold(0.0, f64::max);
    let rounding = 1.0 + 8.0 * (n + m.ncols()) as f64 * f64::EPSILON;
    (ratio * rounding).sqrt() * rounding
}

/// Eigenvalues of the symmetric part `(m + m')/2`, in non-decreasing order.
pub fn sym_eigenvalues(m: MatRef<'_, f64>) -> Result<Vec<f64>, NoConvergence> {
    let n = m.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let s = Mat::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    s.self_adjoint_eigenvalues(Side::Lower).map_err(|_| NoConvergence("symmetric eigenvalue"))
}

/// Eigenvalues of a general real matrix, sorted by real part, then imaginary part.
pub fn eigenvalues(m: MatRef<'_, f64>) -> Result<Vec<c64>, NoConvergence> {
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    let mut ev = m.eigenvalues().map_err(|_| NoConvergence("eigenvalue"))?;
    ev.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    Ok(ev)
}

/// Solves `a x = b` by LU with partial pivoting (no explicit inverse).
pub fn solve(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    a.partial_piv_lu().solve(b)
}

/// Numerical rank: singular values above `max(m, n) * eps * sigma_max`.
pub fn rank(m: MatRef<'_, f64>) -> Result<usize, NoConvergence> {
    let s = singular_values(m)?;
    let Some(&smax) = s.first() else { return Ok(0) };
    let tol = (m.nrows().max(m.ncols()) as f64) * f64::EPSILON * smax;
    Ok(s.iter().filter(|&&v| v > tol).count())
}

/// Relative tolerance of [`observable_dimension`]: a direction counts when what is left of it
/// after orthogonalisation exceeds this times the norm of the matrix that produced it.
pub const OBSERVABILITY_TOL: f64 = 1e-10;

/// The dimension of the observable subspace of `(A, C)`, the rank of `[C; C A; ..; C A^(n-1)]`
/// in exact arithmetic, computed without forming that matrix (whose blocks grow like
/// `||A||^k` and overflowed at n = 200): an orthonormal basis of the Krylov space of `A'` on the
/// rows of `C`, built by Gram-Schmidt with reorthogonalisation, keeping a direction when what
/// is left of it exceeds [`OBSERVABILITY_TOL`] times `||C||_F` (rows of `C`) or `||A||_F`
/// (images `A' q` of unit basis vectors).
pub fn observable_dimension(a: MatRef<'_, f64>, c: MatRef<'_, f64>) -> usize {
    let n = a.nrows();
    let (tol_c, tol_a) = (OBSERVABILITY_TOL * frobenius(c), OBSERVABILITY_TOL * frobenius(a));
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut queue: std::collections::VecDeque<(Vec<f64>, f64)> =
        (0..c.nrows()).map(|i| ((0..n).map(|j| c[(i, j)]).collect(), tol_c)).collect();
    while let Some((mut v, tol)) = queue.pop_front() {
        if basis.len() == n {
            break;
        }
        for _ in 0..2 {
            for q in &basis {
                let d: f64 = q.iter().zip(&v).map(|(x, y)| x * y).sum();
                v.iter_mut().zip(q).for_each(|(y, x)| *y -= d * x);
            }
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !norm.is_finite() || norm <= tol {
            continue;
        }
        v.iter_mut().for_each(|x| *x /= norm);
        // The next direction: A' v, i.e. (v' A)'.
        let next: Vec<f64> = (0..n).map(|j| (0..n).map(|i| v[i] * a[(i, j)]).sum()).collect();
        basis.push(v);
        queue.push_back((next, tol_a));
    }
    basis.len()
}

/// Largest absolute entry (0 for an empty matrix).
pub fn max_abs(m: MatRef<'_, f64>) -> f64 {
    let mut v = 0.0_f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v = v.max(m[(i, j)].abs());
        }
    }
    v
}

/// True when every entry is finite.
pub fn all_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()))
}

/// Frobenius norm.
pub fn frobenius(m: MatRef<'_, f64>) -> f64 {
    m.norm_l2()
}

/// `C = U diag(s) V1'` for a full-row-rank `C` (ny x n, ny <= n), with `V = [V1 W]` orthogonal:
/// the first `ny` columns of `V` span the row space of `C`, the rest its kernel.
#[derive(Clone, Debug)]
pub struct RowSpaceSplit {
    /// `U` (ny x ny, orthogonal).
    pub u: Mat<f64>,
    /// The singular values of `C` (all positive).
    pub s: Vec<f64>,
    /// `V` (n x n, orthogonal).
    pub v: Mat<f64>,
}

impl RowSpaceSplit {
    /// The orthonormal kernel basis `W` (n x (n - ny)).
    pub fn kernel(&self) -> MatRef<'_, f64> {
        let ny = self.s.len();
        self.v.as_ref().subcols(ny, self.v.ncols() - ny)
    }
}

/// The split of `c` by its full SVD, or `None` when `c` is empty, has more rows than columns or
/// is rank-deficient (a singular value at most `n * eps * sigma_max`).
pub fn row_space_split(c: MatRef<'_, f64>) -> Result<Option<RowSpaceSplit>, NoConvergence> {
    let (ny, n) = (c.nrows(), c.ncols());
    if ny == 0 || ny > n {
        return Ok(None);
    }
    let svd = c.svd().map_err(|_| NoConvergence("SVD"))?;
    let sv = svd.S().column_vector();
    let s: Vec<f64> = (0..ny).map(|i| sv[i]).collect();
    let smax = s.iter().copied().fold(0.0, f64::max);
    if !s.iter().all(|&v| v > n as f64 * f64::EPSILON * smax) {
        return Ok(None);
    }
    Ok(Some(RowSpaceSplit { u: svd.U().to_owned(), s, v: svd.V().to_owned() }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_collatz_wielandt_bound_is_above_the_norm_and_tight_when_converged() {
        // [[1, 2], [0, 3]]: m'm = [[1, 2], [2, 13]], lambda_max = 7 + sqrt(40), by hand.
        let m = mat_from_rows(&[vec![1.0, 2.0], vec![0.0, 3.0]]);
        let exact = (7.0 + 40f64.sqrt()).sqrt();
        let b = nonnegative_norm_upper(m.as_ref(), 30);
        assert!(b >= exact && b <= exact * (1.0 + 1e-12), "{b} vs {exact}");
        // Zero iterations: the ones vector still gives a valid (looser) bound, max row of
        // m'm [3, 15] over [1, 1]: sqrt(15).
        let b0 = nonnegative_norm_upper(m.as_ref(), 0);
        assert!(b0 >= 15f64.sqrt() && b0 <= 15f64.sqrt() * (1.0 + 1e-12), "{b0}");
        // A zero column does not break it.
        let z = mat_from_rows(&[vec![0.0, 2.0], vec![0.0, 0.0]]);
        let bz = nonnegative_norm_upper(z.as_ref(), 5);
        assert!((2.0..=2.0 * (1.0 + 1e-12)).contains(&bz), "{bz}");
    }

    #[test]
    fn observability_of_chain() {
        // Double integrator with position output is observable; velocity output is not.
        let a = mat_from_rows(&[vec![0.0, 1.0], vec![0.0, 0.0]]);
        let c_pos = mat_from_rows(&[vec![1.0, 0.0]]);
        let c_vel = mat_from_rows(&[vec![0.0, 1.0]]);
        assert_eq!(observable_dimension(a.as_ref(), c_pos.as_ref()), 2);
        assert_eq!(observable_dimension(a.as_ref(), c_vel.as_ref()), 1);
    }

    #[test]
    fn observability_of_a_long_stiff_chain_does_not_overflow() {
        // x_i' = 28 x_(i+1): seen from x_1 every state shows up (C A^k = 28^k e_(k+1)', which
        // reaches 28^199 = 1e288 and made the observability matrix's SVD fail); seen from
        // x_200 only x_200 does (e_200' A = 0). With x_100 also cut from x_101, x_1 sees 100.
        let n = 200;
        let mut a = Mat::<f64>::zeros(n, n);
        for i in 0..n - 1 {
            a[(i, i + 1)] = 28.0;
        }
        let e = |k: usize| Mat::<f64>::from_fn(1, n, |_, j| if j == k { 1.0 } else { 0.0 });
        assert_eq!(observable_dimension(a.as_ref(), e(0).as_ref()), n);
        assert_eq!(observable_dimension(a.as_ref(), e(n - 1).as_ref()), 1);
        a[(99, 100)] = 0.0;
        assert_eq!(observable_dimension(a.as_ref(), e(0).as_ref()), 100);
    }

    #[test]
    fn row_space_split_factors_the_matrix() {
        // C = [[1, 0, 0, 0, 1], [0, 2, 1, 0, 0]]: singular values sqrt5 and sqrt2, kernel of
        // dimension 3; C = U S V1', V orthogonal, C W = 0; a rank-deficient C gives None.
        let c = mat_from_rows(&[vec![1.0, 0.0, 0.0, 0.0, 1.0], vec![0.0, 2.0, 1.0, 0.0, 0.0]]);
        let split = row_space_split(c.as_ref()).unwrap().unwrap();
        assert!((split.s[0] - 5.0_f64.sqrt()).abs() < 1e-14 && (split.s[1] - 2.0_f64.sqrt()).abs() < 1e-14);
        let v1 = split.v.as_ref().subcols(0, 2);
        let us = Mat::from_fn(2, 2, |i, j| split.u[(i, j)] * split.s[j]);
        assert!(max_abs((&c - &us * v1.transpose()).as_ref()) < 1e-14);
        assert!(max_abs((split.v.transpose() * &split.v - Mat::<f64>::identity(5, 5)).as_ref()) < 1e-14);
        assert_eq!(split.kernel().ncols(), 3);
        assert!(max_abs((&c * split.kernel()).as_ref()) < 1e-15);
        let deficient = mat_from_rows(&[vec![1.0, 1.0, 0.0], vec![2.0, 2.0, 0.0]]);
        assert!(row_space_split(deficient.as_ref()).unwrap().is_none());
    }

    #[test]
    fn eigenvalues_of_rotation() {
        let a = mat_from_rows(&[vec![-1.0, 2.0], vec![-2.0, -1.0]]);
        let ev = eigenvalues(a.as_ref()).unwrap();
        assert!((ev[0].re + 1.0).abs() < 1e-14 && (ev[0].im + 2.0).abs() < 1e-14);
        assert!((ev[1].re + 1.0).abs() < 1e-14 && (ev[1].im - 2.0).abs() < 1e-14);
    }
}
