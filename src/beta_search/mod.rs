//! Driver: the scaling search (docs/method.md §4.1). One coordinate: `S = diag(1, .., 1/beta,
//! .., 1)` chosen on a log scale, the margin `ell_max(beta) / ell(beta)` and `ell` recomputed
//! for every beta (scaling changes `Abar`, `Cbar` and `ell`). A coarse log grid (its points in
//! parallel), then argmin's Brent on `log beta` around the best grid point. `delta_jw(beta)` is
//! reported beside it as the screening indicator. The full diagonal ([`diagonal`]) repeats that
//! search coordinate by coordinate with the others held.
//!
//! Two objectives ([`SearchObjective`]): the largest verified margin, or the smallest exported
//! gain `||L||` among the points whose verified margin reaches a target.
//!
//! The choice is made stable against rounding (docs/method.md §4, "A choice that rounding does not move"): only points whose margin
//! bracket is resolved (verified end within `resolved_ratio` of the estimate) are eligible, and
//! among them the smallest grid beta whose margin is within `choice_tol` of the best; the
//! refinement's best point is chosen only when no grid point comes that close.

mod choice;
pub mod diagonal;
mod line;
mod point;

pub use diagonal::{DiagonalLine, DiagonalSearch, diagonal_search};
pub use line::{beta_point, beta_search, scaling_point};
pub use point::{BetaPoint, BetaSearch, BetaSearchSettings};

use crate::scaling::Scaling;
use serde::Serialize;

/// The scaling search a design asked for, as it ran.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScalingSearch {
    /// One coordinate.
    Beta(BetaSearch),
    /// The full diagonal.
    Diagonal(DiagonalSearch),
}

impl ScalingSearch {
    /// The scaling the search chose.
    pub fn scaling(&self) -> Scaling {
        match self {
            Self::Beta(b) => b.scaling(),
            Self::Diagonal(d) => d.scaling(),
        }
    }

    /// The (0-based coordinate, beta) pairs the search chose at the end of its range.
    pub fn range_end(&self) -> Vec<(usize, f64)> {
        match self {
            Self::Beta(b) if b.at_range_end => vec![(b.coordinate, b.beta)],
            Self::Beta(_) => Vec::new(),
            Self::Diagonal(d) => d.at_range_end.iter().map(|&c| (c, 1.0 / d.s[c])).collect(),
        }
    }
}
