//! The independent check of every returned `(P, N)`: the LMI matrix is rebuilt in f64 from
//! the values by dense products (not from the solver's data) and its eigenvalues are computed
//! by faer's symmetric eigensolver. Nothing is called feasible unless this passes.
//!
//! Pass means `max eig(M) < -tol_M` and `min eig(P) > tol_P`, where the tolerances bound the
//! rounding of the assembly and of a backward-stable eigensolver (a multiple of
//! `dim * u * ||summands||_F`), so a pass holds for the exact matrix built from these `P, N`.
//!
//! Only [`verify`] builds a [`Verified`] certificate (its field is private to this file), and
//! every feasible verdict holds one: "one verifier decides" is enforced by the compiler.

use super::observer_lmi::ObserverLmi;
use crate::numerics::linalg::{NoConvergence, all_finite, frobenius, sym_eigenvalues};
use faer::Mat;
use faer::Side;
use faer::linalg::solvers::Solve;
use serde::Serialize;

/// Safety factor on the rounding allowance. Part of the check's definition, not a tunable: a
/// smaller factor would let rounding decide a verdict.
const ROUNDING_FACTOR: f64 = 16.0;

/// The evidence of one check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// `P` (n x n).
    #[serde(serialize_with = "crate::serialize::mat")]
    pub p: Mat<f64>,
    /// `N` (n x ny); absent for a given gain.
    #[serde(serialize_with = "crate::serialize::opt_mat")]
    pub n: Option<Mat<f64>>,
    /// The `gamma = ell^-2` the LMI was checked at.
    pub gamma: f64,
    /// The Lipschitz constant this certifies, `gamma^-1/2`.
    pub ell: f64,
    /// Largest eigenvalue of the assembled LMI matrix (must be `< -tol_lmi`).
    pub max_eig_lmi: f64,
    /// Smallest eigenvalue of `P` (must be `> tol_p`).
    pub min_eig_p: f64,
    /// Largest eigenvalue of `P` (for the condition number).
    pub max_eig_p: f64,
    /// Rounding allowance for the LMI eigenvalues.
    pub tol_lmi: f64,
    /// Rounding allowance for the eigenvalues of `P`.
    pub tol_p: f64,
    /// Dimension of the LMI matrix.
    pub dim: usize,
    /// Whether both eigenvalue conditions hold.
    pub passed: bool,
}

/// A certificate that passed the independent check; only [`verify`] constructs one.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Verified(Certificate);

impl Verified {
    /// The evidence.
    pub fn certificate(&self) -> &Certificate {
        &self.0
    }

    /// The evidence, giving up the guarantee.
    pub fn into_certificate(self) -> Certificate {
        self.0
    }
}

impl std::ops::Deref for Verified {
    type Target = Certificate;
    fn deref(&self) -> &Certificate {
        &self.0
    }
}

/// The result of one check: a verified certificate, or the evidence of its failure.
#[derive(Clone, Debug, PartialEq)]
pub enum Check {
    /// Both eigenvalue conditions hold.
    Passed(Verified),
    /// At least one fails (or the data are not finite).
    Failed(Certificate),
}

impl Check {
    /// The verified certificate, if the check passed.
    pub fn passed(self) -> Option<Verified> {
        match self {
            Self::Passed(v) => Some(v),
            Self::Failed(_) => None,
        }
    }

    /// The evidence, passed or not.
    pub fn evidence(&self) -> &Certificate {
        match self {
            Self::Passed(v) => v.certificate(),
            Self::Failed(c) => c,
        }
    }

    /// Whether the check passed.
    pub fn is_passed(&self) -> bool {
        matches!(self, Self::Passed(_))
    }
}

/// Checks `(P, N)` against `lmi` at `gamma`; `P` is symmetrised first.
pub fn verify(lmi: &ObserverLmi, p: &Mat<f64>, n: Option<&Mat<f64>>, gamma: f64) -> Result<Check, NoConvergence> {
    // Without a gamma block (phi affine, ell = 0) gamma plays no part.
    let gamma = if lmi.r() == 0 { 0.0 } else { gamma };
    let d = lmi.n();
    let p = Mat::from_fn(d, d, |i, j| 0.5 * (p[(i, j)] + p[(j, i)]));
    let finite = all_finite(p.as_ref()) && n.is_none_or(|n| all_finite(n.as_ref())) && gamma.is_finite();
    let m = lmi.assemble(&p, n, gamma);
    let dim = m.nrows();
    let u = f64::EPSILON;
    // Sum of the norms of the summands of M: 2||P At|| + 2||N C|| + ||E_in||^2 + 2 s ||P E_out||
    // + gamma sqrt(r).
    let pa = frobenius((&p * &lmi.a_tilde).as_ref());
    let nc = n.map_or(0.0, |n| frobenius((n * &lmi.c_bar).as_ref()));
    // The delta form's last block row adds 2 sqrt(h) (||P At|| + ||N Ct|| + s ||P||) + ||P||.
    let fp = frobenius(p.as_ref());
    let w = lmi.delta_weight();
    let delta = if lmi.is_discrete() { 2.0 * w * (pa + nc + lmi.out_scale() * fp) + fp } else { 0.0 };
    let scale = 2.0 * pa
        + 2.0 * nc
        + lmi.e_in.len() as f64
        + 2.0 * lmi.out_scale() * fp
        + delta
        + gamma * (lmi.r() as f64).sqrt();
    let tol_lmi = ROUNDING_FACTOR * dim as f64 * u * scale;
    let tol_p = ROUNDING_FACTOR * d as f64 * u * frobenius(p.as_ref());
    if !finite {
        return Ok(Check::Failed(Certificate {
            p,
            n: n.cloned(),
            gamma,
            ell: gamma.powf(-0.5),
            max_eig_lmi: f64::NAN,
            min_eig_p: f64::NAN,
            max_eig_p: f64::NAN,
            tol_lmi,
            tol_p,
            dim,
            passed: false,
        }));
    }
    let ev = sym_eigenvalues(m.as_ref())?;
    let evp = sym_eigenvalues(p.as_ref())?;
    let max_eig_lmi = *ev.last().expect("dim >= 1");
    let min_eig_p = evp[0];
    let max_eig_p = *evp.last().expect("n >= 1");
    let passed = max_eig_lmi < -tol_lmi && min_eig_p > tol_p;
    let cert = Certificate {
        p,
        n: n.cloned(),
        gamma,
        ell: gamma.powf(-0.5),
        max_eig_lmi,
        min_eig_p,
        max_eig_p,
        tol_lmi,
        tol_p,
        dim,
        passed,
    };
    Ok(if passed { Check::Passed(Verified(cert)) } else { Check::Failed(cert) })
}

/// The smallest `gamma` that a given `(P, N)` certifies: with `X` the LMI matrix at `gamma = 0`
/// without its gamma block (rows and columns `n .. n + r`) and `Y` that block's columns in the
/// other rows, `M < 0` holds iff `X < 0` and `gamma > lambda_max(Y' (-X)^-1 Y)` (Schur
/// complement; in continuous time `X` is the upper-left block and `Y = P E_out`). `None` when
/// `X` is not negative definite (no gamma works).
pub fn best_gamma(lmi: &ObserverLmi, p: &Mat<f64>, n: Option<&Mat<f64>>) -> Result<Option<f64>, NoConvergence> {
    let (d, r) = (lmi.n(), lmi.r());
    let m = lmi.assemble(p, n, 0.0);
    let rest: Vec<usize> = (0..m.nrows()).filter(|&i| i < d || i >= d + r).collect();
    let neg_x = Mat::from_fn(rest.len(), rest.len(), |a, b| -0.5 * (m[(rest[a], rest[b])] + m[(rest[b], rest[a])]));
    let y = Mat::from_fn(rest.len(), r, |a, q| m[(rest[a], d + q)]);
    let Ok(llt) = neg_x.llt(Side::Lower) else { return Ok(None) };
    let z = llt.solve(&y);
    let g = y.transpose() * &z;
    let ev = sym_eigenvalues(g.as_ref())?;
    Ok(ev.last().copied().map(|v| v.max(0.0)))
}
