//! The full SDP's margin (`N` a variable, the paper's formulation): Clarabel minimises `gamma`;
//! the verified end is the solver's own point at the smallest `gamma` it certifies (Schur
//! complement), else at the solver's `gamma`, else a feasibility solve a little above it (the
//! ladder), and when the SDP gives no estimate at all, a bisection on `ln gamma`. Always the
//! last route: its bracket is final, with or without a certificate.

use super::candidate::{Candidate, CertificateOrigin, RouteRun, sdp_evidence};
use super::minimize::rescaled_min;
use crate::lmi::certificate::{Verified, best_gamma, verify};
use crate::lmi::feasibility::sdp;
use crate::lmi::observer_lmi::{Gamma, ObserverLmi};
use crate::lmi::settings::LmiSettings;
use crate::numerics::linalg::NoConvergence;

/// The full SDP's bracket.
pub fn margin(lmi: &ObserverLmi, resolve: bool, settings: &LmiSettings) -> Result<RouteRun, NoConvergence> {
    let m = &settings.margin;
    let min = rescaled_min(settings, resolve, 0.0, |prob| {
        let vars = lmi.add_to(prob, Gamma::Variable);
        let gamma = vars.gamma.expect("gamma is a variable");
        (vars, gamma)
    });
    let mut solves = min.solves;
    let mut origin = CertificateOrigin::SolverPoint;
    let usable = min.sol.has_estimate();
    let gamma_min = if usable { min.gamma_min() } else { f64::NAN };
    let mut best: Option<Verified> = None;
    if usable && gamma_min > 0.0 {
        // The solver's own point first, at the smallest gamma it certifies (Schur complement),
        // then at the solver's gamma; only then new solves at slightly larger gammas.
        let p = min.vars.p.value(&min.sol.x);
        let n = min.vars.n.as_ref().map(|v| v.value(&min.sol.x));
        if let Some(g) = best_gamma(lmi, &p, n.as_ref())? {
            best = verify(lmi, &p, n.as_ref(), g * (1.0 + m.best_gamma_slack) + f64::MIN_POSITIVE)?.passed();
        }
        if best.is_none() {
            best = verify(lmi, &p, n.as_ref(), gamma_min)?.passed();
        }
        if best.is_none() {
            for d in &m.ladder {
                let solved = sdp(lmi, gamma_min * (1.0 + d), settings)?;
                solves += 1;
                if let Some(cert) = solved.found.into_verified() {
                    best = Some(cert);
                    origin = CertificateOrigin::FeasibilitySolve;
                    break;
                }
            }
        }
    }
    if best.is_none() {
        let (cert, n) = bisect_verified(lmi, settings)?;
        best = cert;
        solves += n;
        origin = CertificateOrigin::BisectionSolve;
    }
    if best.is_none() {
        origin = CertificateOrigin::None;
    }
    let candidate = Candidate {
        gamma_min,
        ell_max_estimate: if gamma_min > 0.0 { gamma_min.powf(-0.5) } else { f64::NAN },
        certificate: best,
        origin,
        limited_by_eps: min.unresolved || gamma_min <= lmi.eps * m.near_floor,
        evidence: sdp_evidence(&min.sol),
    };
    Ok(RouteRun { candidate: Some(candidate), solves })
}

/// Fallback when the margin SDP gives no usable `gamma`: bisection on `ln gamma` with
/// feasibility solves, keeping the smallest verified `gamma`.
fn bisect_verified(lmi: &ObserverLmi, settings: &LmiSettings) -> Result<(Option<Verified>, usize), NoConvergence> {
    let m = &settings.margin;
    let [mut lo, mut hi] = m.bisection_range;
    let mut solves = 1;
    let Some(first) = sdp(lmi, hi.exp(), settings)?.found.into_verified() else { return Ok((None, solves)) };
    let mut best = Some(first);
    for _ in 0..m.bisection_steps {
        let mid = 0.5 * (lo + hi);
        let solved = sdp(lmi, mid.exp(), settings)?;
        solves += 1;
        match solved.found.into_verified() {
            Some(cert) => {
                hi = mid;
                best = Some(cert);
            }
            None => lo = mid,
        }
        if hi - lo < m.bisection_tol {
            break;
        }
    }
    Ok((best, solves))
}
