//! The Riccati route's margin, for an LMI too large for a quick SDP: no SDP is solved. When
//! synthesising, a certificate just above the eps floor (`gamma >= eps` is built into the SDP's
//! form of the LMI, so this brackets `ell_max` within the LMI's own limit `eps^-1/2`; a lower
//! bound only on the true margin, like any eps-floor result). For a given gain, the bounded-real
//! lemma makes `ell_max` exactly `1 / ||E_in' (sI - At)^-1 E_out||_inf`: its level-set bracket
//! gives the estimate and a certificate just above the norm's upper bound the verified end.

use super::candidate::{Candidate, CertificateOrigin, RouteRun};
use crate::lmi::feasibility::SolveRoute;
use crate::lmi::observer_lmi::ObserverLmi;
use crate::lmi::riccati::riccati_certificate;
use crate::lmi::settings::LmiSettings;

/// The route's bracket, or nothing (then an SDP decides).
pub fn margin(lmi: &ObserverLmi, settings: &LmiSettings) -> RouteRun {
    let found = if lmi.has_gain_variable() { at_floor(lmi, settings) } else { given_gain(lmi, settings) };
    RouteRun { candidate: found, solves: 0 }
}

fn at_floor(lmi: &ObserverLmi, settings: &LmiSettings) -> Option<Candidate> {
    let floor = lmi.eps * (1.0 + settings.margin.floor_slack);
    let (cert, ev) = riccati_certificate(lmi, floor, &settings.riccati)?;
    Some(candidate(cert, ev, lmi.eps, true))
}

fn given_gain(lmi: &ObserverLmi, settings: &LmiSettings) -> Option<Candidate> {
    let h = lmi.bounded_real_norm(lmi.a_tilde.as_ref(), settings.bounded_real_tol).ok()?;
    if !(h.stable && h.upper.is_finite() && h.lower > 0.0) {
        return None;
    }
    // Like the SDP, stop at the eps floor.
    let floor = lmi.eps * (1.0 + settings.margin.floor_slack);
    for &slack in &settings.margin.given_gain_slacks {
        let gamma = (h.upper * (1.0 + slack)).powi(2).max(floor);
        let Some((cert, ev)) = riccati_certificate(lmi, gamma, &settings.riccati) else { continue };
        let at_floor = gamma == floor;
        let gamma_min = if at_floor { lmi.eps } else { h.lower * h.lower };
        return Some(candidate(cert, ev, gamma_min, at_floor));
    }
    None
}

fn candidate(
    cert: crate::lmi::certificate::Verified,
    ev: crate::lmi::riccati::RiccatiEvidence,
    gamma_min: f64,
    limited_by_eps: bool,
) -> Candidate {
    Candidate {
        gamma_min,
        ell_max_estimate: gamma_min.powf(-0.5),
        certificate: Some(cert),
        origin: CertificateOrigin::Riccati,
        limited_by_eps,
        evidence: SolveRoute::Riccati(ev),
    }
}
