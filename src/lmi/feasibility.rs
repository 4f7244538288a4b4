//! The answer of an LMI at one `gamma`, by the routes the planner gives for feasibility: the
//! Riccati route first for a large LMI, the SDP otherwise or when the route finds nothing.
//! Whatever the route, only a certificate that passed the independent check counts.

use super::observer_lmi::ObserverLmi;
use super::plan::{Purpose, Route, plan};
use super::riccati::{RiccatiEvidence, riccati_certificate};
use super::sdp::SolverReport;
use super::settings::LmiSettings;
use super::solve::{Found, solve_lmi};
use crate::numerics::linalg::NoConvergence;
use serde::Serialize;

/// Which route settled an answer, with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveRoute {
    /// Clarabel solved the SDP (its report).
    Sdp(SolverReport),
    /// The Riccati route found the certificate; no SDP was solved.
    Riccati(RiccatiEvidence),
    /// A margin's bisection on the reduced Riccati equation (the paper's form); no SDP was
    /// solved.
    Reduced(ReducedEvidence),
    /// The design form's margin certificate (verified at a larger `ell`), checked again at the
    /// design's `ell`, settled the answer after the feasibility solve found no certificate.
    Margin(MarginEvidence),
}

/// How a margin certificate settled an answer the feasibility solve left open.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MarginEvidence {
    /// The margin's verified `ell_max` (the certificate's own `ell`).
    pub ell_max_verified: f64,
    /// Where the margin's certificate came from (`CertificateOrigin::as_str`).
    pub origin: &'static str,
    /// What the feasibility solve ended with, in its own words.
    pub superseded: String,
}

/// How a margin's bisection on the reduced Riccati equation went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReducedEvidence {
    /// Riccati equations solved (the bisection's and the certificate's).
    pub equations: usize,
    /// Wall time (s).
    pub seconds: f64,
}

impl SolveRoute {
    /// Clarabel's report, when an SDP was solved.
    pub fn solver(&self) -> Option<&SolverReport> {
        match self {
            Self::Sdp(r) => Some(r),
            Self::Riccati(_) | Self::Reduced(_) | Self::Margin(_) => None,
        }
    }

    /// The Riccati route's evidence, when it settled the answer.
    pub fn riccati(&self) -> Option<&RiccatiEvidence> {
        match self {
            Self::Riccati(e) => Some(e),
            Self::Sdp(_) | Self::Reduced(_) | Self::Margin(_) => None,
        }
    }
}

/// An answer at one `gamma` and the route that settled it.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    /// What the independent checks decided.
    pub found: Found,
    /// How.
    pub route: SolveRoute,
}

/// The answer of `lmi` at `gamma` by the feasibility plan.
pub fn solve_feasibility(lmi: &ObserverLmi, gamma: f64, settings: &LmiSettings) -> Result<Solved, NoConvergence> {
    let routes = plan(lmi, Purpose::Feasibility, &settings.plan).routes;
    for route in &routes[..routes.len() - 1] {
        if *route == Route::Riccati
            && let Some((cert, ev)) = riccati_certificate(lmi, gamma, &settings.riccati)
        {
            return Ok(Solved { found: Found::Certificate(cert), route: SolveRoute::Riccati(ev) });
        }
    }
    sdp(lmi, gamma, settings)
}

/// The answer of `lmi` at `gamma` by the SDP alone.
pub fn sdp(lmi: &ObserverLmi, gamma: f64, settings: &LmiSettings) -> Result<Solved, NoConvergence> {
    let (found, sol, _) = solve_lmi(lmi, gamma, &settings.solver, |_, _| {})?;
    Ok(Solved { found, route: SolveRoute::Sdp(sol.report) })
}
