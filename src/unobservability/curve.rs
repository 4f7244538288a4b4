//! The curve `s(w) = sigma_min([j w I - A; C])` of docs/method.md §3, evaluated with a reused
//! buffer: the hot path of the branch and bound, the sweeps and the level-set probes.

use crate::numerics::linalg::{NoConvergence, spectral_norm};
use faer::{Mat, MatRef, c64};

/// From this many states on, `s(w)` uses faer's SVD instead of nalgebra's. Measured on
/// `(n + 2) x n` complex matrices: nalgebra 0.009 / 0.10 / 0.64 / 4.8 / 14.2 ms at n = 10, 35,
/// 70, 140, 203 against faer's 0.014 / 0.10 / 0.39 / 2.3 / 6.1 ms (equal near n = 35).
pub const FAER_SVD_FROM: usize = 48;

/// Evaluates `s(w)` and the full singular values of `[j w I - A; C]` with a reused buffer.
///
/// The SVD is nalgebra's for small matrices (faster there, benches/NOTES.md) and faer's from
/// [`FAER_SVD_FROM`] states; `s(w)` is the hot path of the branch and bound, the sweeps and the
/// level-set probes.
pub struct SingularValueCurve {
    a: Mat<f64>,
    c: Mat<f64>,
    shift: f64,
    m: Buffer,
}

/// The matrix `[j w I - (A - shift I); C]` in the SVD's own type.
enum Buffer {
    Nalgebra(nalgebra::DMatrix<c64>),
    Faer(Mat<c64>),
}

impl Buffer {
    fn set(&mut self, i: usize, j: usize, v: c64) {
        match self {
            Self::Nalgebra(m) => m[(i, j)] = v,
            Self::Faer(m) => m[(i, j)] = v,
        }
    }

    fn singular_values(&self) -> Option<Vec<f64>> {
        match self {
            Self::Nalgebra(m) => Some(m.clone().singular_values().iter().copied().collect()),
            Self::Faer(m) => m.singular_values().ok(),
        }
    }
}

impl SingularValueCurve {
    /// The curve of the pair `(A - shift I, C)` (`shift = 0` for the paper's quantity).
    pub fn new(a: MatRef<'_, f64>, c: MatRef<'_, f64>, shift: f64) -> Self {
        let (n, p) = (a.nrows(), c.nrows());
        let mut m = if n >= FAER_SVD_FROM {
            Buffer::Faer(Mat::zeros(n + p, n))
        } else {
            Buffer::Nalgebra(nalgebra::DMatrix::zeros(n + p, n))
        };
        for j in 0..n {
            for i in 0..n {
                m.set(i, j, c64::new(-a[(i, j)] + if i == j { shift } else { 0.0 }, 0.0));
            }
            for i in 0..p {
                m.set(n + i, j, c64::new(c[(i, j)], 0.0));
            }
        }
        Self { a: a.to_owned(), c: c.to_owned(), shift, m }
    }

    /// All singular values of `[j w I - (A - shift I); C]`, non-increasing.
    pub fn singular_values(&mut self, w: f64) -> Result<Vec<f64>, NoConvergence> {
        self.singular_values_at(c64::new(0.0, w))
    }

    /// All singular values of `[z I - (A - shift I); C]` for a complex `z` (the unit circle's
    /// `z = e^{j theta}` for the digital protocol's distance), non-increasing.
    pub fn singular_values_at(&mut self, z: c64) -> Result<Vec<f64>, NoConvergence> {
        let n = self.a.nrows();
        for i in 0..n {
            self.m.set(i, i, c64::new(z.re + self.shift - self.a[(i, i)], z.im));
        }
        let Some(mut sv) = self.m.singular_values() else { return Err(NoConvergence("complex SVD")) };
        if sv.iter().any(|v| !v.is_finite()) {
            return Err(NoConvergence("complex SVD"));
        }
        sv.sort_by(|a, b| b.total_cmp(a));
        Ok(sv)
    }

    /// `s(w)`, the smallest singular value.
    pub fn s(&mut self, w: f64) -> Result<f64, NoConvergence> {
        Ok(*self.singular_values(w)?.last().expect("n >= 1"))
    }

    /// `||A - shift I||_2 `, which bounds where the minimiser can lie.
    pub fn norm_a(&self) -> Result<f64, NoConvergence> {
        let n = self.a.nrows();
        let shifted = Mat::from_fn(n, n, |i, j| self.a[(i, j)] - if i == j { self.shift } else { 0.0 });
        spectral_norm(shifted.as_ref())
    }

    /// The output matrix `C`.
    pub fn c(&self) -> MatRef<'_, f64> {
        self.c.as_ref()
    }

    /// The shifted state matrix `A - shift I`.
    pub fn a_shifted(&self) -> Mat<f64> {
        let n = self.a.nrows();
        Mat::from_fn(n, n, |i, j| self.a[(i, j)] - if i == j { self.shift } else { 0.0 })
    }
}
