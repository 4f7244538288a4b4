//! What a margin route returns: one bracket candidate with its certificate and evidence. The
//! route files depend only on this type (and the stage's lower modules); the driver
//! (`margin/mod.rs`) turns the accepted candidate into a [`super::Margin`].

use crate::lmi::certificate::Verified;
use crate::lmi::feasibility::SolveRoute;
use crate::lmi::sdp::SdpSolution;
use serde::Serialize;

/// Where the certificate behind a margin's verified end came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CertificateOrigin {
    /// No certificate: nothing verified.
    None,
    /// The margin SDP's own `(P, N)`, at the smallest gamma it certifies.
    SolverPoint,
    /// A feasibility solve at a slightly larger gamma (the full form's ladder).
    FeasibilitySolve,
    /// The bisection on `ln gamma` by feasibility solves (when the margin SDP gave no estimate).
    BisectionSolve,
    /// The LMI itself, solved once: `phi` affine, no gamma block.
    AffineSolve,
    /// The `N`-eliminated SDP's `P` with `N` built in closed form.
    ClosedFormN,
    /// At the eps floor: that `P` with its output coupling `P E_out` scaled down, `N` in
    /// closed form.
    ScaledCoupling,
    /// At the eps floor: a feasibility solve of the full form just above the floor.
    FloorSolve,
    /// The Riccati route (no SDP).
    Riccati,
    /// The synthesis certificate's `P`, checked on the exported gain's own LMI (the gain margin).
    SynthesisP,
    /// The reduced SDP's estimate, the certificate's `P` lifted from the maximal solution of
    /// the reduced Riccati equation just above it, `N` in closed form.
    MaximalRiccati,
}

impl CertificateOrigin {
    /// The kebab-case name used in JSON and reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::SolverPoint => "solver-point",
            Self::FeasibilitySolve => "feasibility-solve",
            Self::BisectionSolve => "bisection-solve",
            Self::AffineSolve => "affine-solve",
            Self::ClosedFormN => "closed-form-n",
            Self::ScaledCoupling => "scaled-coupling",
            Self::FloorSolve => "floor-solve",
            Self::Riccati => "riccati",
            Self::MaximalRiccati => "maximal-riccati",
            Self::SynthesisP => "synthesis-p",
        }
    }
}

/// One route's bracket of `ell_max`.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The route's `gamma_min` (NaN when it gave none).
    pub gamma_min: f64,
    /// Its estimate of `ell_max` (NaN when none; the driver raises it to the verified end).
    pub ell_max_estimate: f64,
    /// The certificate behind the verified end.
    pub certificate: Option<Verified>,
    /// Where it came from.
    pub origin: CertificateOrigin,
    /// The bracket is a lower bound only (the eps floor, or a small gamma left unresolved).
    pub limited_by_eps: bool,
    /// The solver's report, or the Riccati route's evidence.
    pub evidence: SolveRoute,
}

impl Candidate {
    /// The verified end (0 without a certificate).
    pub fn verified(&self) -> f64 {
        self.certificate.as_ref().map_or(0.0, |c| c.ell)
    }
}

/// What running one route gave: a candidate or nothing, and the SDPs it solved.
#[derive(Clone, Debug, Default)]
pub struct RouteRun {
    /// The candidate (none: the route does not apply or found no certificate).
    pub candidate: Option<Candidate>,
    /// SDPs solved.
    pub solves: usize,
}

impl RouteRun {
    /// Nothing, after `solves` SDPs.
    pub fn nothing(solves: usize) -> Self {
        Self { candidate: None, solves }
    }
}

/// The evidence of a margin SDP's solve.
pub fn sdp_evidence(sol: &SdpSolution) -> SolveRoute {
    SolveRoute::Sdp(sol.report.clone())
}
