//! The matrix exponential (scaling and squaring with the degree-13 Pade approximant, Higham
//! 2005) and the zero-order-hold discretisation of a linear plant by Van Loan's block
//! exponential: `expm([[A, B], [0, 0]] h) = [[Ad, Bd], [0, I]]`.

use faer::prelude::*;
use faer::{Mat, MatRef};

/// The exponential overflowed or was not finite.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the matrix exponential is not finite (1-norm of the argument {norm:e})")]
pub struct ExpmOverflow {
    /// 1-norm of the argument.
    pub norm: f64,
}

/// Coefficients of the degree-13 Pade approximant of `exp` (Higham 2005, table 2.3).
const PADE13: [f64; 14] = [
    64_764_752_532_480_000.0,
    32_382_376_266_240_000.0,
    7_771_770_303_897_600.0,
    1_187_353_796_428_800.0,
    129_060_195_264_000.0,
    10_559_470_521_600.0,
    670_442_572_800.0,
    33_522_128_640.0,
    1_323_241_920.0,
    40_840_800.0,
    960_960.0,
    16_380.0,
    182.0,
    1.0,
];

/// Largest 1-norm for which the degree-13 approximant is accurate to double precision without
/// scaling (Higham 2005, table 2.3).
const THETA13: f64 = 5.371_920_351_148_152;

/// The 1-norm (largest absolute column sum).
fn norm1(a: MatRef<'_, f64>) -> f64 {
    (0..a.ncols()).map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// `sum_k c_k X_k` over matrices of one size.
fn combo(terms: &[(f64, &Mat<f64>)]) -> Mat<f64> {
    let (r, c) = (terms[0].1.nrows(), terms[0].1.ncols());
    Mat::from_fn(r, c, |i, j| terms.iter().map(|(k, m)| k * m[(i, j)]).sum())
}

/// `exp(a)`, to double precision for any finite `a` whose exponential is representable.
pub fn expm(a: MatRef<'_, f64>) -> Result<Mat<f64>, ExpmOverflow> {
    let n = a.nrows();
    let norm = norm1(a);
    if !norm.is_finite() {
        return Err(ExpmOverflow { norm });
    }
    let s = if norm > THETA13 { (norm / THETA13).log2().ceil() as i32 } else { 0 };
    let scale = 0.5f64.powi(s);
    let a = Mat::from_fn(n, n, |i, j| a[(i, j)] * scale);
    let id = Mat::<f64>::identity(n, n);
    let b = &PADE13;
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * combo(&[(b[13], &a6), (b[11], &a4), (b[9], &a2)]);
    let u = &a * (u_inner + combo(&[(b[7], &a6), (b[5], &a4), (b[3], &a2), (b[1], &id)]));
    let v_inner = &a6 * combo(&[(b[12], &a6), (b[10], &a4), (b[8], &a2)]);
    let v = v_inner + combo(&[(b[6], &a6), (b[4], &a4), (b[2], &a2), (b[0], &id)]);
    let mut r = (&v - &u).partial_piv_lu().solve(&v + &u);
    for _ in 0..s {
        r = &r * &r;
    }
    if (0..n).all(|j| (0..n).all(|i| r[(i, j)].is_finite())) { Ok(r) } else { Err(ExpmOverflow { norm }) }
}

/// The zero-order-hold discretisation at period `h` of `x' = A x + B u`: `(Ad, Bd)` with
/// `Ad = exp(A h)` and `Bd = int_0^h exp(A s) ds B`, from one block exponential.
pub fn zoh(a: MatRef<'_, f64>, b: MatRef<'_, f64>, h: f64) -> Result<(Mat<f64>, Mat<f64>), ExpmOverflow> {
    let (n, m) = (a.nrows(), b.ncols());
    let big = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)] * h,
        (true, false) => b[(i, j - n)] * h,
        _ => 0.0,
    });
    let e = expm(big.as_ref())?;
    Ok((e.submatrix(0, 0, n, n).to_owned(), e.submatrix(0, n, n, m).to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::mat_from_rows;

    fn close(a: &Mat<f64>, b: &Mat<f64>, tol: f64) -> bool {
        (0..a.nrows()).all(|i| (0..a.ncols()).all(|j| (a[(i, j)] - b[(i, j)]).abs() <= tol * (1.0 + b[(i, j)].abs())))
    }

    #[test]
    fn closed_forms_diagonal_rotation_and_nilpotent() {
        // A diagonal argument, one entry large enough to need scaling and squaring.
        let d = mat_from_rows(&[vec![-40.0, 0.0], vec![0.0, 3.5]]);
        let want = mat_from_rows(&[vec![(-40.0f64).exp(), 0.0], vec![0.0, 3.5f64.exp()]]);
        assert!(close(&expm(d.as_ref()).unwrap(), &want, 1e-13));
        // exp([[0, w], [-w, 0]]) is the rotation by w, here w = 20 (norm 20: scaled).
        let w = 20.0f64;
        let r = mat_from_rows(&[vec![0.0, w], vec![-w, 0.0]]);
        let want = mat_from_rows(&[vec![w.cos(), w.sin()], vec![-w.sin(), w.cos()]]);
        assert!(close(&expm(r.as_ref()).unwrap(), &want, 1e-12));
        // A nilpotent argument: the series stops, exp(N) = I + N + N^2 / 2.
        let nil = mat_from_rows(&[vec![0.0, 2.0, 3.0], vec![0.0, 0.0, 4.0], vec![0.0, 0.0, 0.0]]);
        let want = mat_from_rows(&[vec![1.0, 2.0, 3.0 + 4.0], vec![0.0, 1.0, 4.0], vec![0.0, 0.0, 1.0]]);
        assert!(close(&expm(nil.as_ref()).unwrap(), &want, 1e-14));
    }

    #[test]
    fn zoh_of_a_scalar_plant_and_of_an_integrator() {
        // x' = a x + b u: Ad = e^{ah}, Bd = (e^{ah} - 1) / a b.
        let (a, b, h) = (-1.7f64, 0.3f64, 0.05f64);
        let (ad, bd) = zoh(mat_from_rows(&[vec![a]]).as_ref(), mat_from_rows(&[vec![b]]).as_ref(), h).unwrap();
        assert!((ad[(0, 0)] - (a * h).exp()).abs() < 1e-15);
        assert!((bd[(0, 0)] - ((a * h).exp() - 1.0) / a * b).abs() < 1e-15);
        // The double integrator: Ad = [[1, h], [0, 1]], Bd = [h^2 / 2; h].
        let a2 = mat_from_rows(&[vec![0.0, 1.0], vec![0.0, 0.0]]);
        let b2 = mat_from_rows(&[vec![0.0], vec![1.0]]);
        let (ad, bd) = zoh(a2.as_ref(), b2.as_ref(), 0.1).unwrap();
        assert!(close(&ad, &mat_from_rows(&[vec![1.0, 0.1], vec![0.0, 1.0]]), 1e-15));
        assert!(close(&bd, &mat_from_rows(&[vec![0.005], vec![0.1]]), 1e-15));
    }

    #[test]
    fn an_exponential_beyond_the_doubles_is_an_error() {
        let big = mat_from_rows(&[vec![800.0]]);
        assert!(expm(big.as_ref()).is_err());
        let nan = mat_from_rows(&[vec![f64::NAN]]);
        assert!(expm(nan.as_ref()).is_err());
    }
}
