//! The affine route: `phi` affine, so the LMI has no gamma block and does not depend on `ell`.
//! It is solved once: feasible (a checked certificate) tolerates every `ell`, infeasible none.

use super::candidate::{Candidate, CertificateOrigin, RouteRun};
use crate::lmi::feasibility::sdp;
use crate::lmi::observer_lmi::ObserverLmi;
use crate::lmi::settings::LmiSettings;
use crate::numerics::linalg::NoConvergence;

/// The affine LMI's bracket: `[inf, inf]` with its certificate, or `[0, 0]`.
pub fn margin(lmi: &ObserverLmi, settings: &LmiSettings) -> Result<RouteRun, NoConvergence> {
    let solved = sdp(lmi, 0.0, settings)?;
    let certificate = solved.found.into_verified();
    let ell_max = if certificate.is_some() { f64::INFINITY } else { 0.0 };
    let origin = if certificate.is_some() { CertificateOrigin::AffineSolve } else { CertificateOrigin::None };
    let candidate = Candidate {
        gamma_min: 0.0,
        ell_max_estimate: ell_max,
        certificate,
        origin,
        limited_by_eps: false,
        evidence: solved.route,
    };
    Ok(RouteRun { candidate: Some(candidate), solves: 1 })
}
