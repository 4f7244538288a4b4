//! Stage 5: observer synthesis by the LMI of docs/method.md §2 with Clarabel, and the
//! independent verification of every answer.
//!
//! [`synthesize`] solves the design's form with the design's objective at the design's `ell`
//! (or checks a given gain), and computes the Lipschitz margin of both forms. Which routes are
//! tried (the Riccati route for a large LMI, the eliminated SDPs, the full SDP) is decided in one
//! place, the planner ([`plan`]); every answer is decided by one verifier
//! ([`certificate::verify`]), the only builder of a [`Verified`] certificate, which every
//! feasible [`Verdict`] holds. Every tolerance and size switch is a field of [`LmiSettings`].
//!
//! Files, lowest first (each imports only files above it in this list): `settings`, `sdp`,
//! `observer_lmi`, `certificate`, `solve`, `riccati`, `plan`, `feasibility`, `verdict`,
//! `describe`, `margin/` (its driver over the route files), `gain_margin`, `min_gain`, `synthesis`, `advice`,
//! `tradeoff`, `unprotected`.

pub mod advice;
pub mod certificate;
pub mod describe;
pub mod feasibility;
pub mod gain_margin;
pub mod margin;
pub mod min_gain;
pub mod mode_cap;
pub mod observer_lmi;
pub mod plan;
pub mod riccati;
pub mod sdp;
pub mod settings;
pub mod solve;
pub mod synthesis;
pub mod tradeoff;
pub mod unprotected;
pub mod usability;
pub mod verdict;

pub use advice::{Hint, hints};
pub use certificate::{Certificate, Verified, verify};
pub use feasibility::{SolveRoute, Solved, solve_feasibility};
pub use margin::{CertificateOrigin, Margin, lipschitz_margin};
pub use min_gain::{MinGainSkip, MuSearch};
pub use observer_lmi::{Gamma, ObserverLmi};
pub use plan::{Plan, Purpose, Route, plan};
pub use riccati::RiccatiEvidence;
pub use settings::{LmiForm, LmiSettings, Objective};
pub use solve::{Found, LmiStatus};
pub use synthesis::{Synthesis, SynthesisProblem, design_gain, synthesize, synthesize_problem, verifies};
pub use unprotected::unprotected_gain;
pub use verdict::{Gain, Infeasibility, Outcome, Unverified, Verdict, gain_figures};
