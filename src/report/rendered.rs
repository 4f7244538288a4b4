//! The rendered report and why rendering can fail.

use super::figures::Figure;

/// The rendered report.
#[derive(Clone, Debug)]
pub struct Report {
    /// report.md.
    pub markdown: String,
    /// The figures.
    pub figures: Vec<Figure>,
    /// gains.json (only for a feasible design).
    pub gains_json: Option<String>,
}

/// Why a report could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure failed to render.
    #[error("figure not rendered: {0}")]
    Figure(String),
    /// The summary failed.
    #[error("numerical failure: {0}")]
    Numerics(crate::numerics::linalg::NoConvergence),
}

/// The message carries the cause's text, so the cause is not also exposed as `source` (an error
/// chain would print it twice).
impl From<crate::numerics::linalg::NoConvergence> for ReportError {
    fn from(e: crate::numerics::linalg::NoConvergence) -> Self {
        Self::Numerics(e)
    }
}
