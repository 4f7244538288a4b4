//! The observer LMI's certificate from a Riccati equation instead of an SDP, for LMIs too large
//! for the interior-point path (above [`RICCATI_ABOVE_DIM`]). With `N = (rho / 2) Cbar'`,
//! `P = Q^-1` and the stabilising solution `Q > 0` of
//!
//! ```text
//!   At Q + Q At' + Q (E_in E_in' + kappa I - rho Cbar' Cbar) Q + E_out E_out' / gamma + delta I = 0,
//! ```
//!
//! the Schur complement of the LMI matrix is `-kappa I - delta P^2`, so `(P, N)` is a certificate and
//! `L = (rho / 2) Q Cbar'` is the central H-infinity observer gain. By Finsler's lemma the LMI
//! is feasible iff the Riccati *inequality* holds for some `rho` and `P`, and a larger `rho`
//! never hurts it, so `rho` is raised by decades and `kappa` (the strictness) is tried at a few
//! sizes; the equation at these fixed values is a sufficient test, not an equivalent one. Nothing here is reported
//! feasible unless [`super::certificate::verify`] passes, and a failure proves nothing: the SDP
//! decides then. One equation costs 10 to 40 inversions of a `2n x 2n` matrix, against an
//! interior-point SDP whose KKT system has `n^2` rows (benches/NOTES.md has the measurements).

use super::certificate::{Verified, verify};
use super::observer_lmi::ObserverLmi;
use super::settings::RiccatiSettings;
use crate::numerics::linalg::{NoConvergence, frobenius};
use crate::numerics::riccati::care_stabilizing;
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, Side};
use serde::Serialize;
use std::time::Instant;

/// How a Riccati-route certificate was found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RiccatiEvidence {
    /// `rho` of the gain `N = (rho / 2) Cbar'` (0 for a given gain).
    pub rho: f64,
    /// Strictness `kappa` (the Schur complement is at most `-kappa I`).
    pub kappa: f64,
    /// `delta` of the equation.
    pub delta: f64,
    /// Relative residual of the Riccati equation.
    pub relative_residual: f64,
    /// Riccati equations solved, failures included.
    pub equations: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Tries the Riccati route for `lmi` at `gamma`: the first `(rho, kappa)` (smallest `rho`
/// first; `kappa` from `settings.kappas` in turn, relative to `E_in E_in'`'s unit entries) whose
/// certificate passes the independent check, or `None` (a candidate whose check cannot be
/// computed counts as failing).
pub fn riccati_certificate(
    lmi: &ObserverLmi,
    gamma: f64,
    settings: &RiccatiSettings,
) -> Option<(Verified, RiccatiEvidence)> {
    let started = Instant::now();
    // The smallest rho first (the smallest gain), each with the strictness values in turn.
    first_verified(lmi, gamma, &rhos(lmi, settings), &settings.kappas, settings.delta, 0, started)
}

/// The first `(rho, kappa)` of `rhos` x `kappas` (rho-major) whose certificate passes the
/// independent check, with the evidence counting `equations_before` earlier equations.
fn first_verified(
    lmi: &ObserverLmi,
    gamma: f64,
    rhos: &[f64],
    kappas: &[f64],
    delta_rel: f64,
    equations_before: usize,
    started: Instant,
) -> Option<(Verified, RiccatiEvidence)> {
    let mut equations = equations_before;
    for &rho in rhos {
        for &kappa in kappas {
            equations += 1;
            if let Ok(Some((cert, delta, relative_residual))) = at(lmi, gamma, rho, kappa, delta_rel) {
                let seconds = started.elapsed().as_secs_f64();
                return Some((cert, RiccatiEvidence { rho, kappa, delta, relative_residual, equations, seconds }));
            }
        }
    }
    None
}

/// The ladder's `rho` values, smallest first.
fn rhos(lmi: &ObserverLmi, settings: &RiccatiSettings) -> Vec<f64> {
    if lmi.has_gain_variable() {
        let c2 = frobenius(lmi.c_bar.as_ref()).powi(2).max(f64::MIN_POSITIVE);
        (0..settings.rho_decades).map(|k| 10f64.powi(k) / c2).collect()
    } else {
        vec![0.0]
    }
}

/// Whether the equation at `(rho, kappa)` has a positive definite stabilising solution.
fn admits_at(lmi: &ObserverLmi, gamma: f64, rho: f64, kappa: f64, delta_rel: f64) -> bool {
    let (s, r) = equation(lmi, gamma, rho, kappa, delta_rel).0;
    care_stabilizing(lmi.a_tilde.transpose(), s.as_ref(), r.as_ref()).is_some_and(|sol| sol.x.llt(Side::Lower).is_ok())
}

/// A certificate near the route's limit, for the margin, where the caller knows the most
/// permissive equation admits `gamma` ([`riccati_admits`]): the smallest `rho` of the ladder that
/// the most permissive `kappa` admits (a larger `rho` only helps, so an exponential search from
/// the smallest `rho`, then a bisection), then the certificates at that `rho` and the next
/// `certify_span - 1` decades, each of `certify_kappas` in turn (next to the limit only the
/// strictest `kappa` has verified in the cases measured). A few equations where
/// [`riccati_certificate`] would solve the whole ladder.
pub fn riccati_certificate_near(
    lmi: &ObserverLmi,
    gamma: f64,
    settings: &RiccatiSettings,
) -> Option<(Verified, RiccatiEvidence)> {
    let started = Instant::now();
    let rhos = rhos(lmi, settings);
    let kappa_min = settings.kappas.iter().copied().fold(f64::INFINITY, f64::min);
    let mut equations = 0;
    let mut admits = |i: usize| {
        equations += 1;
        admits_at(lmi, gamma, rhos[i], kappa_min, settings.delta)
    };
    // Exponential search from the smallest rho (the limit usually needs one of the first), then
    // a bisection: lo is not admitted (or -1), hi is (the last index is, by the caller).
    let last = rhos.len() - 1;
    let (mut lo, mut hi) = (-1_i64, last as i64);
    let mut step = 1;
    while lo + step < hi {
        let i = lo + step;
        if admits(i as usize) {
            hi = i;
            break;
        }
        lo = i;
        step *= 2;
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if admits(mid as usize) { hi = mid } else { lo = mid }
    }
    let start = hi as usize;
    let end = (start + settings.certify_span.max(1)).min(rhos.len());
    first_verified(lmi, gamma, &rhos[start..end], &settings.certify_kappas, settings.delta, equations, started)
}

/// Whether the most permissive equation of the ladder (the largest `rho`, the smallest `kappa`)
/// has a positive definite stabilising solution. A larger `rho` and a smaller `kappa` only
/// lower the Riccati inequality's quadratic term, so when this one has none, no equation of the
/// ladder is expected to; one equation instead of all of them decides that the route has
/// nothing at `gamma` (a heuristic shortcut, never a proof: only a verified certificate counts).
pub fn riccati_admits(lmi: &ObserverLmi, gamma: f64, settings: &RiccatiSettings) -> bool {
    let rho = *rhos(lmi, settings).last().expect("at least one rho");
    let kappa = settings.kappas.iter().copied().fold(f64::INFINITY, f64::min);
    admits_at(lmi, gamma, rho, kappa, settings.delta)
}

/// The quadratic and constant terms `(S, R)` of the equation at `(rho, kappa)`, and `delta`.
fn equation(lmi: &ObserverLmi, gamma: f64, rho: f64, kappa: f64, delta_rel: f64) -> ((Mat<f64>, Mat<f64>), f64) {
    let n = lmi.n();
    let c = &lmi.c_bar;
    let mut s = -rho * (c.transpose() * c);
    for &k in &lmi.e_in {
        s[(k, k)] += 1.0;
    }
    let mut r = Mat::<f64>::zeros(n, n);
    if lmi.r() > 0 {
        for &k in &lmi.e_out {
            r[(k, k)] += 1.0 / gamma;
        }
    }
    let delta = delta_rel * (1.0 + frobenius(r.as_ref()) / (n as f64).sqrt());
    for k in 0..n {
        s[(k, k)] += kappa;
        r[(k, k)] += delta;
    }
    ((s, r), delta)
}

/// One equation, and the check of the `(P, N)` it gives: the passing certificate, `delta` and
/// the residual.
/// `delta_rel` is `delta` relative to `1 + ||E_out E_out' / gamma||_F / sqrt(n)` (it keeps `Q`
/// definite).
fn at(
    lmi: &ObserverLmi,
    gamma: f64,
    rho: f64,
    kappa: f64,
    delta_rel: f64,
) -> Result<Option<(Verified, f64, f64)>, NoConvergence> {
    let (n, c) = (lmi.n(), &lmi.c_bar);
    let ((s, r), delta) = equation(lmi, gamma, rho, kappa, delta_rel);
    // At Q + Q At' = F' Q + Q F with F = At'.
    let Some(sol) = care_stabilizing(lmi.a_tilde.transpose(), s.as_ref(), r.as_ref()) else { return Ok(None) };
    let Ok(llt) = sol.x.llt(Side::Lower) else { return Ok(None) };
    let p = llt.inverse();
    let n_mat = lmi.has_gain_variable().then(|| Mat::from_fn(n, lmi.ny(), |i, j| 0.5 * rho * c[(j, i)]));
    let check = verify(lmi, &p, n_mat.as_ref(), gamma)?;
    Ok(check.passed().map(|cert| (cert, delta, sol.relative_residual)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::settings::LmiForm;

    /// `x' = -a x` with the nonlinearity on its only state: the LMI `-2 a P + 1 + P^2 / gamma < 0`
    /// has a solution `P > 0` iff its discriminant `4 a^2 - 4 / gamma` is positive, i.e. iff
    /// `gamma > 1 / a^2` (the H-infinity norm of `1 / (s + a)` is `1 / a`).
    fn scalar(a: f64) -> ObserverLmi {
        ObserverLmi {
            form: LmiForm::Structured,
            time: crate::lmi::observer_lmi::Time::Continuous,
            a_tilde: Mat::from_fn(1, 1, |_, _| -a),
            c_bar: Mat::zeros(0, 1),
            e_out: vec![0],
            e_in: vec![0],
            decay_rate: 0.0,
            eps: 1e-6,
        }
    }

    #[test]
    fn scalar_lmi_is_certified_just_above_its_discriminant_bound_and_never_below() {
        let a = 2.0;
        let lmi = scalar(a);
        // 0.1 % above the bound: the feasible P form an interval of width 0.03 around 0.25.
        let g = 1.001 / (a * a);
        let s = RiccatiSettings::default();
        let (cert, _) = riccati_certificate(&lmi, g, &s).expect("feasible above 1/a^2");
        let p = cert.p[(0, 0)];
        assert!(p * p / g - 2.0 * a * p + 1.0 < 0.0 && p > 0.0, "P = {p}");
        assert!(riccati_certificate(&lmi, 0.999 / (a * a), &s).is_none());
    }
}
