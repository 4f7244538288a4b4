//! One solve of an observer LMI and its classification. The status is decided by the
//! independent check, never by the solver alone: "feasible" needs a passing certificate,
//! "infeasible" needs the solver's infeasibility certificate, and anything else is
//! "unverified" (solver satisfied, check failed) or "failed".

use super::certificate::{Certificate, verify};
use super::observer_lmi::{Gamma, LmiVars, ObserverLmi};
use super::riccati::RiccatiEvidence;
use super::sdp::{InfeasibilityCertificate, SdpProblem, SdpSolution, SolverReport};
use crate::numerics::hinf::HinfNorm;
use crate::numerics::linalg::{self, NoConvergence, spectral_norm};
use clarabel::solver::SolverStatus;
use faer::{Mat, c64};
use serde::Serialize;

/// Clarabel's gap tolerances for a problem with no objective: the returned point moves only in
/// its last digits (the reference design's paper-form gain: ||L|| = 109.856 either way), and
/// the paper's LMI takes 7 iterations instead of 8 (5.1 -> 4.5 ms).
pub const FEASIBILITY_GAP_TOL: f64 = 1e-3;

/// The outcome of an LMI.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LmiStatus {
    /// The returned `(P, N)` passed the independent eigenvalue check.
    Feasible,
    /// The solver returned an infeasibility certificate.
    Infeasible,
    /// The solver reported a solution but the check failed.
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

/// An observer gain with the figures a user judges it by.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Gain {
    /// `Lbar` (n x ny), from `P Lbar = N` by an LU solve.
    #[serde(rename = "L", serialize_with = "crate::serialize::mat")]
    pub l: Mat<f64>,
    /// `||Lbar||_2`.
    pub norm: f64,
    /// Eigenvalues of `Abar - Lbar Cbar` (the observer poles).
    #[serde(serialize_with = "crate::serialize::complex_vec")]
    pub poles: Vec<c64>,
    /// Largest real part of the poles (the slowest mode; negative when stable).
    pub slowest_pole: f64,
    /// Whether every pole has negative real part.
    pub hurwitz: bool,
    /// Bounded-real check: `||E_in' (sI - (Abar + alpha I - Lbar Cbar))^-1 E_out||_inf` in the
    /// form's structure; the gain tolerates any `ell < 1 / upper`.
    pub hinf: HinfNorm,
    /// The largest Lipschitz constant this gain is proved to tolerate, `1 / hinf.upper`.
    pub ell_tolerated: f64,
}

/// Figures of a gain `l` for the LMI data `lmi` (which supplies `Abar + alpha I`, `Cbar`,
/// `E_out`, `E_in`).
pub fn gain_figures(lmi: &ObserverLmi, l: Mat<f64>) -> Result<Gain, NoConvergence> {
    let n = lmi.n();
    let a_cl = &lmi.a_tilde - &l * &lmi.c_bar;
    let alpha = lmi.decay_rate;
    let plain = Mat::from_fn(n, n, |i, j| a_cl[(i, j)] - if i == j { alpha } else { 0.0 });
    let poles = linalg::eigenvalues(plain.as_ref())?;
    let slowest_pole = poles.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    let hinf = lmi.bounded_real_norm(a_cl.as_ref(), 1e-9)?;
    Ok(Gain {
        norm: spectral_norm(l.as_ref())?,
        l,
        poles,
        slowest_pole,
        hurwitz: slowest_pole < 0.0,
        ell_tolerated: if hinf.upper > 0.0 { 1.0 / hinf.upper } else { f64::INFINITY },
        hinf,
    })
}

/// One solve with its classification and evidence.
#[derive(Clone, Debug, Serialize)]
pub struct SolveOutcome {
    /// The verdict.
    pub status: LmiStatus,
    /// What Clarabel reported.
    pub solver: SolverReport,
    /// The independent check of the returned point (when the solver returned one).
    pub certificate: Option<Certificate>,
    /// The independent check of the solver's infeasibility certificate.
    pub infeasibility: Option<InfeasibilityCertificate>,
    /// The gain, when the certificate passed.
    pub gain: Option<Gain>,
    /// One sentence on what happened.
    pub message: String,
    /// How the Riccati route found the certificate, when it did (no SDP was solved then).
    pub riccati: Option<RiccatiEvidence>,
}

/// Solves `lmi` at `gamma` after `extra` has added objective terms and constraints, then
/// classifies the result. `extra` receives the problem and the LMI variables.
///
/// The problem is solved with [`SdpProblem::fast_settings`] first; when that answer is neither
/// verified feasible nor certified infeasible, it is solved again with the accurate defaults.
pub fn solve_lmi<F>(
    lmi: &ObserverLmi,
    gamma: f64,
    extra: F,
) -> Result<(SolveOutcome, SdpSolution, LmiVars), NoConvergence>
where
    F: Fn(&mut SdpProblem, &LmiVars),
{
    let fast = solve_lmi_with(lmi, gamma, SdpProblem::fast_settings(), &extra)?;
    if matches!(fast.0.status, LmiStatus::Feasible | LmiStatus::Infeasible) {
        return Ok(fast);
    }
    solve_lmi_with(lmi, gamma, SdpProblem::default_settings(), extra)
}

/// [`solve_lmi`] with explicit Clarabel settings.
pub fn solve_lmi_with<F>(
    lmi: &ObserverLmi,
    gamma: f64,
    settings: clarabel::solver::DefaultSettings<f64>,
    extra: F,
) -> Result<(SolveOutcome, SdpSolution, LmiVars), NoConvergence>
where
    F: FnOnce(&mut SdpProblem, &LmiVars),
{
    let mut prob = SdpProblem::new();
    let vars = lmi.add_to(&mut prob, Gamma::Fixed(gamma));
    extra(&mut prob, &vars);
    let mut settings = settings;
    if prob.is_feasibility() {
        // With no objective the duality gap measures only the dual's convergence, not the
        // point's: any point that passes the check will do.
        settings.tol_gap_abs = settings.tol_gap_abs.max(FEASIBILITY_GAP_TOL);
        settings.tol_gap_rel = settings.tol_gap_rel.max(FEASIBILITY_GAP_TOL);
    }
    let sol = prob.solve(settings);
    let outcome = classify(lmi, &prob, &sol, &vars, gamma)?;
    Ok((outcome, sol, vars))
}

fn has_point(status: SolverStatus) -> bool {
    matches!(
        status,
        SolverStatus::Solved
            | SolverStatus::AlmostSolved
            | SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::InsufficientProgress
            | SolverStatus::NumericalError
    )
}

/// Classifies a solver answer for the LMI at `gamma` (see the module documentation).
pub fn classify(
    lmi: &ObserverLmi,
    prob: &SdpProblem,
    sol: &SdpSolution,
    vars: &LmiVars,
    gamma: f64,
) -> Result<SolveOutcome, NoConvergence> {
    let solver_ok = matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved);
    let claims_infeasible = matches!(sol.status, SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible);
    // An infeasibility claim, or a stop without a solution: the dual iterate may be a
    // certificate of infeasibility, which is checked independently.
    let infeasibility = || {
        let cert = prob.check_infeasibility(&sol.z);
        let message = if cert.valid {
            format!(
                "infeasible: Clarabel's dual (status {}) is an infeasibility certificate that checks independently: no (P, N) with ||(P, N)||_1 < {:.1e} satisfies the LMI (b'z = {:.3e}, ||A'z|| = {:.1e})",
                sol.report.status, cert.excluded_radius, cert.b_dot_z, cert.residual
            )
        } else {
            format!(
                "Clarabel reports {} and its dual is not a valid infeasibility certificate (b'z = {:.3e}, ||A'z|| = {:.1e})",
                sol.report.status, cert.b_dot_z, cert.residual
            )
        };
        (cert, message)
    };
    let no_point = !has_point(sol.status) || sol.x.iter().any(|v| !v.is_finite());
    if claims_infeasible || no_point {
        let (cert, message) = infeasibility();
        let status = if cert.valid { LmiStatus::Infeasible } else { LmiStatus::Failed };
        let message = if cert.valid || claims_infeasible {
            message
        } else {
            format!("Clarabel stopped with status {} and no usable point", sol.report.status)
        };
        return Ok(SolveOutcome {
            status,
            solver: sol.report.clone(),
            certificate: None,
            infeasibility: Some(cert),
            gain: None,
            message,
            riccati: None,
        });
    }
    let p = vars.p.value(&sol.x);
    let n = vars.n.as_ref().map(|nv| nv.value(&sol.x));
    let cert = verify(lmi, &p, n.as_ref(), gamma)?;
    if cert.passed {
        let gain = match &n {
            Some(n) => Some(gain_figures(lmi, linalg::solve(cert.p.as_ref(), n.as_ref()))?),
            None => None,
        };
        let message = format!(
            "feasible: max eig(LMI) = {:.3e} < 0 and min eig(P) = {:.3e} > 0 (Clarabel: {})",
            cert.max_eig_lmi, cert.min_eig_p, sol.report.status
        );
        return Ok(SolveOutcome {
            status: LmiStatus::Feasible,
            solver: sol.report.clone(),
            certificate: Some(cert),
            infeasibility: None,
            gain,
            message,
            riccati: None,
        });
    }
    if solver_ok {
        let message = format!(
            "unverified: Clarabel reports {} but the independent check fails (max eig(LMI) = {:.3e}, allowed < {:.1e}; min eig(P) = {:.3e})",
            sol.report.status, cert.max_eig_lmi, -cert.tol_lmi, cert.min_eig_p
        );
        return Ok(SolveOutcome {
            status: LmiStatus::Unverified,
            solver: sol.report.clone(),
            certificate: Some(cert),
            infeasibility: None,
            gain: None,
            message,
            riccati: None,
        });
    }
    let (icert, imessage) = infeasibility();
    if icert.valid {
        return Ok(SolveOutcome {
            status: LmiStatus::Infeasible,
            solver: sol.report.clone(),
            certificate: Some(cert),
            infeasibility: Some(icert),
            gain: None,
            message: imessage,
            riccati: None,
        });
    }
    let message = format!(
        "failed: Clarabel stopped with {} and its last point does not pass the check (max eig(LMI) = {:.3e})",
        sol.report.status, cert.max_eig_lmi
    );
    Ok(SolveOutcome {
        status: LmiStatus::Failed,
        solver: sol.report.clone(),
        certificate: Some(cert),
        infeasibility: Some(icert),
        gain: None,
        message,
        riccati: None,
    })
}
