//! FDI visibility, computed rather than assumed (docs/method.md §7). Linearised, the masked
//! innovation difference is `dz = T(s) phi_a` with
//!   `T(s) = (I + Cbar (sI - Abar)^-1 Lbar)^-1 (I + C (sI - A)^-1 L)`,
//! evaluated through the two closed loops (both Hurwitz) as
//!   `T = [I - Cbar (sI - Abar + Lbar Cbar)^-1 Lbar] [I - C (sI - A + L C)^-1 L]^-1`.
//! An attack at frequency w is exposed only in directions where `T(jw)` has gain above 1; the
//! visibility is `min_w sigma_min(T(jw))` with the frequency and input direction attaining it.

use super::settings::VisibilitySettings;
use crate::numerics::linalg::NoConvergence;
use crate::numerics::optimize::brent_minimize;
use faer::prelude::*;
use faer::{Mat, c64};
use serde::Serialize;

/// The worst-case direction and the curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Visibility {
    /// `min_w sigma_min(T(jw))` (found by a sweep and Brent refinement).
    pub min_sigma: f64,
    /// The frequency attaining it (rad/s).
    pub omega: f64,
    /// The input direction `v` (unit, phase-normalised), as `[re, im]` per output.
    pub direction: Vec<[f64; 2]>,
    /// Linear prediction of the steady-state peak `||dz||` per unit peak `||phi_a||` for the
    /// sinusoid along `v` at `omega`.
    pub predicted_ratio: f64,
    /// Sweep frequencies.
    pub curve_omega: Vec<f64>,
    /// All singular values of `T(jw)` at each sweep frequency (non-increasing).
    pub curve_sigma: Vec<Vec<f64>>,
}

/// Evaluates `T(jw)`.
pub struct TransferT {
    a_cl_bar: Mat<f64>,
    c_bar: Mat<f64>,
    l_bar: Mat<f64>,
    a_cl: Mat<f64>,
    c: Mat<f64>,
    l: Mat<f64>,
}

fn to_c(m: &Mat<f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

/// `I - C (jwI - Acl)^-1 L` for a closed loop `Acl`.
fn sensitivity(a_cl: &Mat<f64>, c: &Mat<f64>, l: &Mat<f64>, w: f64) -> Mat<c64> {
    let n = a_cl.nrows();
    let m = Mat::from_fn(n, n, |i, j| c64::new(-a_cl[(i, j)], if i == j { w } else { 0.0 }));
    let x = m.partial_piv_lu().solve(&to_c(l));
    let cx = &to_c(c) * &x;
    let p = c.nrows();
    Mat::from_fn(p, p, |i, j| if i == j { c64::new(1.0, 0.0) } else { c64::new(0.0, 0.0) } - cx[(i, j)])
}

impl TransferT {
    /// From `Abar`, `Cbar`, `Lbar` of the masked loop and `A`, `C`, `L` of the unprotected one.
    pub fn new(a_bar: &Mat<f64>, c_bar: &Mat<f64>, l_bar: &Mat<f64>, a: &Mat<f64>, c: &Mat<f64>, l: &Mat<f64>) -> Self {
        Self {
            a_cl_bar: a_bar - l_bar * c_bar,
            c_bar: c_bar.clone(),
            l_bar: l_bar.clone(),
            a_cl: a - l * c,
            c: c.clone(),
            l: l.clone(),
        }
    }

    /// `T(jw)`.
    pub fn at(&self, w: f64) -> Mat<c64> {
        let left = sensitivity(&self.a_cl_bar, &self.c_bar, &self.l_bar, w);
        let right = sensitivity(&self.a_cl, &self.c, &self.l, w);
        // T = left * right^-1  <=>  T right = left  <=>  right^T T^T = left^T.
        let rt = right.transpose().to_owned();
        let lt = left.transpose().to_owned();
        rt.partial_piv_lu().solve(&lt).transpose().to_owned()
    }

    /// `T(jw) v`.
    pub fn apply(&self, w: f64, v: &[c64]) -> Vec<c64> {
        mul_vec(&self.at(w), v)
    }

    /// Singular values of `T(jw)`, non-increasing.
    pub fn singular_values(&self, w: f64) -> Result<Vec<f64>, NoConvergence> {
        self.at(w).singular_values().map_err(|_| NoConvergence("complex SVD"))
    }

    /// `sigma_min(T(jw))`.
    pub fn sigma_min(&self, w: f64) -> Result<f64, NoConvergence> {
        Ok(*self.singular_values(w)?.last().expect("ny >= 1"))
    }

    /// The minimising right singular vector (phase-normalised) and `T v`.
    pub fn worst_direction(&self, w: f64) -> Result<(Vec<c64>, Vec<c64>), NoConvergence> {
        let t = self.at(w);
        let svd = t.svd().map_err(|_| NoConvergence("complex SVD"))?;
        let v = svd.V();
        let k = v.ncols() - 1;
        let mut dir: Vec<c64> = (0..v.nrows()).map(|i| v[(i, k)]).collect();
        let big = (0..dir.len()).max_by(|&a, &b| dir[a].norm().total_cmp(&dir[b].norm())).expect("ny >= 1");
        let phase = dir[big].conj() / dir[big].norm();
        dir.iter_mut().for_each(|z| *z *= phase);
        let tv = mul_vec(&t, &dir);
        Ok((dir, tv))
    }
}

/// `t v` for a complex matrix and vector.
pub fn mul_vec(t: &Mat<c64>, v: &[c64]) -> Vec<c64> {
    (0..t.nrows()).map(|i| (0..t.ncols()).map(|j| t[(i, j)] * v[j]).sum()).collect()
}

/// Peak over t of `||Re(v e^{jwt})||` = largest singular value of `[Re v, -Im v]` (for w > 0),
/// or `||Re v||` at w = 0.
pub fn phasor_peak(v: &[c64], w: f64) -> f64 {
    if w == 0.0 {
        return v.iter().map(|z| z.re * z.re).sum::<f64>().sqrt();
    }
    let m = Mat::from_fn(v.len(), 2, |i, j| if j == 0 { v[i].re } else { -v[i].im });
    m.singular_values().map_or(f64::NAN, |s| s[0])
}

/// Computes the visibility on `[0, w_max]` (the grid and its refinement as `s` says).
pub fn visibility(t: &TransferT, w_max: f64, s: &VisibilitySettings) -> Result<Visibility, NoConvergence> {
    let points = s.points;
    let mut omega = vec![0.0];
    let lo = (w_max * s.w_min_fraction).ln();
    let hi = w_max.ln();
    omega.extend((0..points).map(|k| (lo + (hi - lo) * k as f64 / (points - 1) as f64).exp()));
    let curve_sigma: Vec<Vec<f64>> = omega.iter().map(|&w| t.singular_values(w)).collect::<Result<_, _>>()?;
    let mins: Vec<f64> = curve_sigma.iter().map(|s| *s.last().expect("ny >= 1")).collect();
    let k = (0..mins.len()).min_by(|&a, &b| mins[a].total_cmp(&mins[b])).expect("points > 0");
    let (mut w_best, mut s_best) = (omega[k], mins[k]);
    let (a, b) = (omega[k.saturating_sub(1)], omega[(k + 1).min(omega.len() - 1)]);
    if let Ok((w, v)) = brent_minimize(|w| t.sigma_min(w).map_err(|e| e.to_string()), a, b, s.brent_tol, s.brent_steps)
        && v < s_best
    {
        (w_best, s_best) = (w, v);
    }
    let (dir, tv) = t.worst_direction(w_best)?;
    let predicted_ratio = phasor_peak(&tv, w_best) / phasor_peak(&dir, w_best);
    Ok(Visibility {
        min_sigma: s_best,
        omega: w_best,
        direction: dir.iter().map(|z| [z.re, z.im]).collect(),
        predicted_ratio,
        curve_omega: omega,
        curve_sigma,
    })
}
