//! The two methods that bracket `min_w s(w)` (docs/method.md §3), and the certified minimum that
//! tries the level sets first.

use super::curve::SingularValueCurve;
use super::{bnb, level_set};
use crate::numerics::linalg::NoConvergence;
use crate::numerics::lipschitz1d::Bracket1d;
use serde::Serialize;

/// The method that computes `delta_jw`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Level sets of the Hamiltonian `[[A, I], [C'C - g^2 I, -A']]` (Byers, Boyd-Balakrishnan).
    Hamiltonian,
    /// Piyavskii-Shubert branch and bound on the 1-Lipschitz function `s(w)`.
    BranchAndBound,
}

impl Method {
    /// The other method (the cross-check).
    pub fn other(self) -> Self {
        match self {
            Self::Hamiltonian => Self::BranchAndBound,
            Self::BranchAndBound => Self::Hamiltonian,
        }
    }
}

/// The certified minimum of `s` by level sets, or by the branch and bound when the level-set
/// test cannot be resolved numerically; with the method that produced it.
pub(super) fn certified_minimum(
    curve: &mut SingularValueCurve,
    tol: f64,
) -> Result<(Bracket1d, Method), NoConvergence> {
    match level_set::minimize_s(curve, tol)? {
        Some(b) => Ok((b, Method::Hamiltonian)),
        None => Ok((bnb::minimize_s(curve, tol)?, Method::BranchAndBound)),
    }
}
