//! The verdict of a synthesis (or of a given gain's check) and the figures of a gain. A verdict
//! is data: what was proved, with the proof. Its sentence is rendered by the presentation
//! (`summary::verdict_message`), never stored here.

use super::certificate::{Certificate, Verified};
use super::feasibility::SolveRoute;
use super::observer_lmi::ObserverLmi;
use super::sdp::{InfeasibilityCertificate, SolverReport};
use super::solve::{Failure, LmiStatus};
use crate::numerics::hinf::HinfNorm;
use crate::numerics::linalg::{self, NoConvergence, spectral_norm};
use faer::{Mat, c64};
use serde::Serialize;

/// An observer gain with the figures a user judges it by.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Gain {
    /// `Lbar` (n x ny), from `P Lbar = N` by an LU solve.
    #[serde(rename = "L", serialize_with = "crate::serialize::mat")]
    pub l: Mat<f64>,
    /// `||Lbar||_2`.
    pub norm: f64,
    /// Eigenvalues of the closed loop (the observer poles): of `Abar - Lbar Cbar` in continuous
    /// time, of `Abar_d - Lbar Cbar` in discrete time.
    #[serde(serialize_with = "crate::serialize::complex_vec")]
    pub poles: Vec<c64>,
    /// The slowest mode: the largest real part of the poles in continuous time (negative when
    /// stable), their largest modulus in discrete time (below 1 when stable).
    pub slowest_pole: f64,
    /// Whether the closed loop is stable: every pole in the open left half-plane (Hurwitz), or
    /// in discrete time inside the unit circle (Schur).
    pub hurwitz: bool,
    /// Bounded-real check in the form's structure and the LMI's units
    /// ([`ObserverLmi::bounded_real_norm`]); the gain tolerates any `ell < 1 / upper`.
    pub hinf: HinfNorm,
    /// The largest Lipschitz constant this gain is proved to tolerate, `1 / hinf.upper`.
    pub ell_tolerated: f64,
    /// Whether the figures are of a discrete-time closed loop (poles in the z-plane).
    #[serde(skip)]
    pub discrete: bool,
}

/// Figures of a gain `l` for the LMI data `lmi` (which supplies `Abar + alpha I`, `Cbar`,
/// `E_out`, `E_in`), the H-infinity bracket to relative width `hinf_tol`.
pub fn gain_figures(lmi: &ObserverLmi, l: Mat<f64>, hinf_tol: f64) -> Result<Gain, NoConvergence> {
    let a_cl = &lmi.a_tilde - &l * &lmi.c_bar;
    let poles = linalg::eigenvalues(lmi.plain_closed_loop(a_cl.as_ref()).as_ref())?;
    let (slowest_pole, hurwitz) = if lmi.is_discrete() {
        let radius = poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
        (radius, radius < 1.0)
    } else {
        let slowest = poles.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        (slowest, slowest < 0.0)
    };
    let hinf = lmi.bounded_real_norm(a_cl.as_ref(), hinf_tol)?;
    Ok(Gain {
        norm: spectral_norm(l.as_ref())?,
        l,
        poles,
        slowest_pole,
        hurwitz,
        ell_tolerated: if hinf.upper > 0.0 { 1.0 / hinf.upper } else { f64::INFINITY },
        hinf,
        discrete: lmi.is_discrete(),
    })
}

/// The gain `Lbar = P^-1 N` of a synthesis certificate.
pub fn gain_of(cert: &Verified) -> Option<Mat<f64>> {
    cert.n.as_ref().map(|n| linalg::solve(cert.p.as_ref(), n.as_ref()))
}

/// Why infeasibility holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Infeasibility {
    /// The solver's dual is an independently checked Farkas certificate.
    Dual {
        /// The checked dual.
        dual: InfeasibilityCertificate,
        /// The solver's last point, when it returned one (it failed the check).
        last_point: Option<Certificate>,
    },
    /// A given gain whose closed loop is not stable (`Abar - L Cbar` not Hurwitz, or in
    /// discrete time `Abar_d - L Cbar` not Schur): no `P > 0` exists (Lyapunov).
    NotHurwitz {
        /// The largest real part of its poles (>= 0), or in discrete time their largest
        /// modulus (>= 1).
        slowest_pole: f64,
        /// Whether the closed loop is a discrete-time one.
        discrete: bool,
        /// The solver's last point, when it returned one (it failed the check).
        last_point: Option<Certificate>,
        /// The check of the solver's dual, when there is one (not valid).
        dual: Option<InfeasibilityCertificate>,
    },
}

/// Why a verdict is "unverified".
#[derive(Clone, Debug, PartialEq)]
pub enum Unverified {
    /// The solver reports a solution but the independent check fails.
    CheckFailed(Certificate),
    /// The certificate passed but `Abar - L Cbar` is not Hurwitz (a contradiction).
    NotHurwitz {
        /// The certificate that passed.
        certificate: Certificate,
        /// The gain it gives.
        gain: Gain,
    },
    /// The certificate passed at `ell` but the bounded-real test contradicts it.
    BoundedReal {
        /// The certificate that passed.
        certificate: Certificate,
        /// The gain it gives.
        gain: Gain,
        /// The Lipschitz bound the certificate is for.
        ell: f64,
    },
    /// The synthesis certificate passed, but the exported gain's own LMI certifies less than
    /// the design's `ell` (docs/method.md §2.8).
    GainMargin {
        /// The certificate that passed.
        certificate: Certificate,
        /// The gain it gives.
        gain: Gain,
        /// The design's ell.
        ell: f64,
        /// The largest ell the gain's own LMI certifies.
        ell_max: f64,
    },
}

/// The verdict of a synthesis or a given gain's check.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// A certificate passed the independent check, and this is its gain.
    Feasible {
        /// The verified certificate.
        certificate: Verified,
        /// The gain (the synthesised `P^-1 N`, or the given gain).
        gain: Gain,
    },
    /// Infeasibility is proved.
    Infeasible(Infeasibility),
    /// Neither proved: the solver's claim did not verify.
    Unverified(Unverified),
    /// The solver stopped without a solution or certificate.
    Failed(Failure),
}

/// A verdict and the route that settled it.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The verdict.
    pub verdict: Verdict,
    /// How it was reached.
    pub route: SolveRoute,
}

impl Outcome {
    /// The classification.
    pub fn status(&self) -> LmiStatus {
        match &self.verdict {
            Verdict::Feasible { .. } => LmiStatus::Feasible,
            Verdict::Infeasible(_) => LmiStatus::Infeasible,
            Verdict::Unverified(_) => LmiStatus::Unverified,
            Verdict::Failed(_) => LmiStatus::Failed,
        }
    }

    /// The verified certificate and gain of a feasible verdict.
    pub fn feasible(&self) -> Option<(&Verified, &Gain)> {
        match &self.verdict {
            Verdict::Feasible { certificate, gain } => Some((certificate, gain)),
            _ => None,
        }
    }

    /// The gain the verdict is about, verified or not (feasible, or unverified by a
    /// contradiction after its certificate passed).
    pub fn gain(&self) -> Option<&Gain> {
        match &self.verdict {
            Verdict::Feasible { gain, .. } => Some(gain),
            Verdict::Unverified(
                Unverified::NotHurwitz { gain, .. }
                | Unverified::BoundedReal { gain, .. }
                | Unverified::GainMargin { gain, .. },
            ) => Some(gain),
            _ => None,
        }
    }

    /// The independent check of the point the verdict rests on, passed or not, when there is one.
    pub fn checked_point(&self) -> Option<&Certificate> {
        match &self.verdict {
            Verdict::Feasible { certificate, .. } => Some(certificate.certificate()),
            Verdict::Infeasible(
                Infeasibility::Dual { last_point, .. } | Infeasibility::NotHurwitz { last_point, .. },
            ) => last_point.as_ref(),
            Verdict::Unverified(
                Unverified::CheckFailed(c)
                | Unverified::NotHurwitz { certificate: c, .. }
                | Unverified::BoundedReal { certificate: c, .. }
                | Unverified::GainMargin { certificate: c, .. },
            ) => Some(c),
            Verdict::Failed(f) => f.last_point.as_ref(),
        }
    }

    /// The check of the solver's dual, valid (infeasible) or not (failed), when there is one.
    pub fn dual(&self) -> Option<&InfeasibilityCertificate> {
        match &self.verdict {
            Verdict::Infeasible(Infeasibility::Dual { dual, .. }) => Some(dual),
            Verdict::Infeasible(Infeasibility::NotHurwitz { dual, .. }) => dual.as_ref(),
            Verdict::Failed(f) => f.dual.as_ref(),
            _ => None,
        }
    }

    /// Clarabel's report, when an SDP settled the verdict.
    pub fn solver(&self) -> Option<&SolverReport> {
        self.route.solver()
    }
}
