//! One SDP solve of an observer LMI and its classification. What was found is decided by the
//! independent check, never by the solver alone: a certificate needs a passing check, an
//! infeasibility claim needs the solver's dual to check as a Farkas certificate, and anything
//! else is "unverified" (solver satisfied, check failed) or a failure.

use super::certificate::{Certificate, Check, Verified, verify};
use super::observer_lmi::{Gamma, LmiVars, ObserverLmi};
use super::sdp::{InfeasibilityCertificate, SdpProblem, SdpSolution};
use super::settings::{Profile, SolverSettings};
use crate::numerics::linalg::NoConvergence;
use serde::Serialize;

/// The classification of an answer, as JSON and reports name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LmiStatus {
    /// A certificate passed the independent eigenvalue check.
    Feasible,
    /// Infeasibility is proved (a checked dual certificate, or a closed loop that is not
    /// Hurwitz for a given gain).
    Infeasible,
    /// The solver reported a solution but the verification failed.
    Unverified,
    /// The solver stopped without a solution or certificate (iteration limit, numerical error).
    Failed,
}

impl LmiStatus {
    /// The lowercase name used in JSON and reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Feasible => "feasible",
            Self::Infeasible => "infeasible",
            Self::Unverified => "unverified",
            Self::Failed => "failed",
        }
    }
}

/// What a solve found, as the independent checks decide it.
#[derive(Clone, Debug, PartialEq)]
pub enum Found {
    /// The returned point passed the independent eigenvalue check.
    Certificate(Verified),
    /// The solver's dual is an independently checked infeasibility certificate.
    Infeasible {
        /// The checked dual.
        dual: InfeasibilityCertificate,
        /// The solver's last point, when it returned one (it failed the check).
        last_point: Option<Certificate>,
    },
    /// The solver reports a solution but the check fails.
    Unverified(Certificate),
    /// Neither a certificate nor a checked infeasibility.
    Failed(Failure),
}

/// Why a solve gave neither a certificate nor a checked infeasibility.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureKind {
    /// Clarabel stopped with no usable point and did not claim infeasibility.
    NoPoint,
    /// Clarabel claims infeasibility but its dual does not check.
    InvalidInfeasibilityClaim,
    /// Clarabel stopped early and its last point does not pass the check.
    LastPointFails,
}

/// A failed solve with what evidence it left.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// What went wrong.
    pub kind: FailureKind,
    /// The last point's check, when there was a point.
    pub last_point: Option<Certificate>,
    /// The check of the solver's dual (not valid).
    pub dual: Option<InfeasibilityCertificate>,
}

impl Found {
    /// The classification.
    pub fn status(&self) -> LmiStatus {
        match self {
            Self::Certificate(_) => LmiStatus::Feasible,
            Self::Infeasible { .. } => LmiStatus::Infeasible,
            Self::Unverified(_) => LmiStatus::Unverified,
            Self::Failed(_) => LmiStatus::Failed,
        }
    }

    /// The verified certificate, when one was found.
    pub fn verified(&self) -> Option<&Verified> {
        match self {
            Self::Certificate(v) => Some(v),
            _ => None,
        }
    }

    /// The verified certificate, when one was found.
    pub fn into_verified(self) -> Option<Verified> {
        match self {
            Self::Certificate(v) => Some(v),
            _ => None,
        }
    }
}

/// Solves `lmi` at `gamma` after `extra` has added objective terms and constraints, then
/// classifies the result. `extra` receives the problem and the LMI variables.
///
/// The problem is solved with the fast profile first; when that answer is neither a certificate
/// nor a checked infeasibility, it is solved again with the accurate profile.
pub fn solve_lmi<F>(
    lmi: &ObserverLmi,
    gamma: f64,
    settings: &SolverSettings,
    extra: F,
) -> Result<(Found, SdpSolution, LmiVars), NoConvergence>
where
    F: Fn(&mut SdpProblem, &LmiVars),
{
    let fast = solve_lmi_with(lmi, gamma, settings, Profile::Fast, &extra)?;
    if matches!(fast.0, Found::Certificate(_) | Found::Infeasible { .. }) {
        return Ok(fast);
    }
    solve_lmi_with(lmi, gamma, settings, Profile::Accurate, extra)
}

/// [`solve_lmi`] in one accuracy profile.
pub fn solve_lmi_with<F>(
    lmi: &ObserverLmi,
    gamma: f64,
    settings: &SolverSettings,
    profile: Profile,
    extra: F,
) -> Result<(Found, SdpSolution, LmiVars), NoConvergence>
where
    F: FnOnce(&mut SdpProblem, &LmiVars),
{
    let mut prob = SdpProblem::new();
    let vars = lmi.add_to(&mut prob, Gamma::Fixed(gamma));
    extra(&mut prob, &vars);
    let sol = prob.solve(settings, profile);
    let found = classify(lmi, &prob, &sol, &vars, gamma)?;
    Ok((found, sol, vars))
}

/// Classifies a solver answer for the LMI at `gamma` (see the module documentation).
pub fn classify(
    lmi: &ObserverLmi,
    prob: &SdpProblem,
    sol: &SdpSolution,
    vars: &LmiVars,
    gamma: f64,
) -> Result<Found, NoConvergence> {
    // An infeasibility claim, or a stop without a solution: the dual iterate may be a
    // certificate of infeasibility, which is checked independently.
    if sol.claims_infeasible() || !sol.has_point() {
        let dual = prob.check_infeasibility(&sol.z);
        if dual.valid {
            return Ok(Found::Infeasible { dual, last_point: None });
        }
        let kind = if sol.claims_infeasible() { FailureKind::InvalidInfeasibilityClaim } else { FailureKind::NoPoint };
        return Ok(Found::Failed(Failure { kind, last_point: None, dual: Some(dual) }));
    }
    let p = vars.p.value(&sol.x);
    let n = vars.n.as_ref().map(|nv| nv.value(&sol.x));
    let point = match verify(lmi, &p, n.as_ref(), gamma)? {
        Check::Passed(v) => return Ok(Found::Certificate(v)),
        Check::Failed(point) => point,
    };
    if sol.converged_status() {
        return Ok(Found::Unverified(point));
    }
    let dual = prob.check_infeasibility(&sol.z);
    if dual.valid {
        return Ok(Found::Infeasible { dual, last_point: Some(point) });
    }
    Ok(Found::Failed(Failure { kind: FailureKind::LastPointFails, last_point: Some(point), dual: Some(dual) }))
}
