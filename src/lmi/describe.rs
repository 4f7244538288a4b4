//! The one sentence of an LMI answer that every output quotes (terminal, JSON `message`, the
//! report's verdict line, the CI gate's details): `Display` of [`Outcome`] and [`Solved`]. The
//! verdict types hold data only; this file words them.

use super::feasibility::{SolveRoute, Solved};
use super::sdp::InfeasibilityCertificate;
use super::solve::{Failure, FailureKind, Found};
use super::verdict::{Infeasibility, Outcome, Unverified, Verdict};
use std::fmt;

/// The status Clarabel reported, or what decided without it.
fn solver_status(route: &SolveRoute) -> &str {
    match route {
        SolveRoute::Sdp(r) => &r.status,
        SolveRoute::Riccati(_) => "not needed (Riccati route)",
        SolveRoute::Reduced(_) => "not needed (reduced Riccati route)",
        SolveRoute::Margin(_) => "superseded by the margin certificate",
    }
}

fn feasible(f: &mut fmt::Formatter<'_>, max_eig: f64, min_eig_p: f64, route: &SolveRoute) -> fmt::Result {
    match route {
        SolveRoute::Sdp(r) => write!(
            f,
            "feasible: max eig(LMI) = {max_eig:.3e} < 0 and min eig(P) = {min_eig_p:.3e} > 0 (Clarabel: {})",
            r.status
        ),
        SolveRoute::Riccati(e) => write!(
            f,
            "feasible: max eig(LMI) = {max_eig:.3e} < 0 and min eig(P) = {min_eig_p:.3e} > 0 (Riccati route, rho = {:.3e}, kappa = {:.0e}; no SDP needed)",
            e.rho, e.kappa
        ),
        SolveRoute::Reduced(_) => write!(
            f,
            "feasible: max eig(LMI) = {max_eig:.3e} < 0 and min eig(P) = {min_eig_p:.3e} > 0 (reduced Riccati route; no SDP needed)"
        ),
        SolveRoute::Margin(e) => write!(
            f,
            "feasible: max eig(LMI) = {max_eig:.3e} < 0 and min eig(P) = {min_eig_p:.3e} > 0 at ell_max = {:.6e} (the margin's certificate, {}), which proves the LMI at the design's smaller ell (gamma enters only as -gamma I); the feasibility solve found none ({})",
            e.ell_max_verified, e.origin, e.superseded
        ),
    }
}

fn infeasible_dual(f: &mut fmt::Formatter<'_>, dual: &InfeasibilityCertificate, status: &str) -> fmt::Result {
    write!(
        f,
        "infeasible: Clarabel's dual (status {status}) is an infeasibility certificate that checks independently: no (P, N) with ||(P, N)||_1 < {:.1e} satisfies the LMI (b'z = {:.3e}, ||A'z|| = {:.1e})",
        dual.excluded_radius, dual.b_dot_z, dual.residual
    )
}

fn failure(f: &mut fmt::Formatter<'_>, fail: &Failure, status: &str) -> fmt::Result {
    match fail.kind {
        FailureKind::NoPoint if status.starts_with("not run") => {
            write!(f, "no certificate: the Riccati routes found none, and the SDP was {status}")
        }
        FailureKind::NoPoint => write!(f, "Clarabel stopped with status {status} and no usable point"),
        FailureKind::InvalidInfeasibilityClaim => {
            let (b, r) = fail.dual.as_ref().map_or((f64::NAN, f64::NAN), |d| (d.b_dot_z, d.residual));
            write!(
                f,
                "Clarabel reports {status} and its dual is not a valid infeasibility certificate (b'z = {b:.3e}, ||A'z|| = {r:.1e})"
            )
        }
        FailureKind::LastPointFails => write!(
            f,
            "failed: Clarabel stopped with {status} and its last point does not pass the check (max eig(LMI) = {:.3e})",
            fail.last_point.as_ref().map_or(f64::NAN, |c| c.max_eig_lmi)
        ),
    }
}

fn check_failed(f: &mut fmt::Formatter<'_>, c: &super::certificate::Certificate, status: &str) -> fmt::Result {
    write!(
        f,
        "unverified: Clarabel reports {status} but the independent check fails (max eig(LMI) = {:.3e}, allowed < {:.1e}; min eig(P) = {:.3e})",
        c.max_eig_lmi, -c.tol_lmi, c.min_eig_p
    )
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let status = solver_status(&self.route);
        match &self.verdict {
            Verdict::Feasible { certificate: c, .. } => feasible(f, c.max_eig_lmi, c.min_eig_p, &self.route),
            Verdict::Infeasible(Infeasibility::Dual { dual, .. }) => infeasible_dual(f, dual, status),
            Verdict::Infeasible(Infeasibility::NotHurwitz { slowest_pole, discrete: false, .. }) => write!(
                f,
                "infeasible: Abar - L Cbar is not Hurwitz (an observer pole has real part {slowest_pole:.4e} >= 0), so no P > 0 can satisfy the LMI"
            ),
            Verdict::Infeasible(Infeasibility::NotHurwitz { slowest_pole, discrete: true, .. }) => write!(
                f,
                "infeasible: Abar_d - L Cbar is not Schur stable (its spectral radius is {slowest_pole:.4e} >= 1), so no P > 0 can satisfy the LMI"
            ),
            Verdict::Unverified(Unverified::CheckFailed(c)) => check_failed(f, c, status),
            Verdict::Unverified(Unverified::NotHurwitz { gain, .. }) if gain.discrete => write!(
                f,
                "unverified: the certificate passed but Abar_d - L Cbar is not Schur stable (spectral radius {:.3e})",
                gain.slowest_pole
            ),
            Verdict::Unverified(Unverified::NotHurwitz { gain, .. }) => write!(
                f,
                "unverified: the certificate passed but Abar - L Cbar is not Hurwitz (slowest pole {:.3e})",
                gain.slowest_pole
            ),
            Verdict::Unverified(Unverified::BoundedReal { gain, ell, .. }) => write!(
                f,
                "unverified: the certificate passed but the bounded-real test contradicts it (||H||_inf >= {:.6e} >= 1/ell = {:.6e})",
                gain.hinf.lower,
                1.0 / ell
            ),
            Verdict::Unverified(Unverified::GainMargin { ell, ell_max, .. }) => write!(
                f,
                "unverified: the synthesis certificate passed, but the exported gain's own LMI certifies only ell < {:.6e}, below the mask's ell = {:.6e}",
                ell_max, ell
            ),
            Verdict::Failed(fail) => failure(f, fail, status),
        }
    }
}

impl fmt::Display for Solved {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let status = solver_status(&self.route);
        match &self.found {
            Found::Certificate(c) => feasible(f, c.max_eig_lmi, c.min_eig_p, &self.route),
            Found::Infeasible { dual, .. } => infeasible_dual(f, dual, status),
            Found::Unverified(c) => check_failed(f, c, status),
            Found::Failed(fail) => failure(f, fail, status),
        }
    }
}

impl fmt::Display for super::synthesis::SkippedForm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (dim, max) = (self.dim, self.max_dim);
        write!(
            f,
            "the {} form's margin is not computed: its LMI is {dim} x {dim} (more than {max}), which the dense SDP path would take minutes for; the design's own form is solved",
            self.form.as_str()
        )
    }
}
