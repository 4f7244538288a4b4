//! The Riccati route's margin, for an LMI too large for a quick SDP: no SDP is solved.
//!
//! When synthesising: a certificate just above the eps floor first (`gamma >= eps` is built into
//! the SDP's form of the LMI, so this brackets `ell_max` within the LMI's own limit `eps^-1/2`;
//! a lower bound only on the true margin, like any eps-floor result). When the route has nothing
//! at the floor, a bisection on `ln ell` between the design's `ell` (or below it) and the floor,
//! each step decided by the ladder's most permissive equation alone
//! ([`riccati_admits`], one equation instead of the ladder), then a certificate by the whole
//! ladder at the largest `ell` admitted (backing off a little when that one does not verify). The
//! estimate is the smallest `ell` the route does not admit: the route's own limit, not a bound
//! on the LMI's `ell_max`.
//!
//! For a given gain, the bounded-real lemma makes `ell_max` exactly
//! `1 / ||E_in' (sI - At)^-1 E_out||_inf`: its level-set bracket gives the estimate and a
//! certificate just above the norm's upper bound the verified end.

use super::candidate::{Candidate, CertificateOrigin, RouteRun};
use crate::lmi::feasibility::SolveRoute;
use crate::lmi::observer_lmi::ObserverLmi;
use crate::lmi::riccati::{riccati_admits, riccati_certificate, riccati_certificate_near};
use crate::lmi::settings::LmiSettings;

/// The route's bracket, or nothing (then an SDP decides).
pub fn margin(lmi: &ObserverLmi, ell: f64, settings: &LmiSettings) -> RouteRun {
    let found = if lmi.has_gain_variable() {
        at_floor(lmi, settings).or_else(|| below_floor(lmi, ell, settings))
    } else {
        given_gain(lmi, settings)
    };
    RouteRun { candidate: found, solves: 0 }
}

fn at_floor(lmi: &ObserverLmi, settings: &LmiSettings) -> Option<Candidate> {
    let floor = lmi.eps * (1.0 + settings.margin.floor_slack);
    if !riccati_admits(lmi, floor, &settings.riccati) {
        return None;
    }
    let (cert, ev) = riccati_certificate_near(lmi, floor, &settings.riccati)?;
    Some(candidate(cert, ev, lmi.eps, true))
}

/// The bisection below the floor (see the module documentation): halvings of `ell` from the
/// floor down to the largest one admitted (at most `search_halvings` below the design's `ell`),
/// then `bisection_steps` bisections in that octave, then the certificate a little below it.
fn below_floor(lmi: &ObserverLmi, ell: f64, settings: &LmiSettings) -> Option<Candidate> {
    let (q, m) = (&settings.riccati, &settings.margin);
    let admits = |l: f64| riccati_admits(lmi, l.powi(-2), q);
    let floor_ell = (lmi.eps * (1.0 + m.floor_slack)).powf(-0.5);
    let lowest = ell.min(floor_ell) * 0.5f64.powi(q.search_halvings as i32);
    let (mut lo, mut hi) = (0.5 * floor_ell, floor_ell);
    while !admits(lo) {
        if lo <= lowest {
            return None;
        }
        (lo, hi) = (0.5 * lo, lo);
    }
    for _ in 0..q.bisection_steps {
        let mid = (lo * hi).sqrt();
        if admits(mid) { lo = mid } else { hi = mid }
    }
    // Next to the route's limit its equations are too ill-conditioned to verify: back off (an
    // ell below one admitted is admitted too).
    for &back_off in &q.certify_back_off {
        let at = (lo / (1.0 + back_off)).max(lowest);
        if let Some((cert, ev)) = riccati_certificate_near(lmi, at.powi(-2), q) {
            return Some(Candidate {
                gamma_min: hi.powi(-2),
                ell_max_estimate: hi,
                certificate: Some(cert),
                origin: CertificateOrigin::Riccati,
                limited_by_eps: false,
                evidence: SolveRoute::Riccati(ev),
            });
        }
    }
    None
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
