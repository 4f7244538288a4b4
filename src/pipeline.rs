//! The stages wired together as the commands use them. Each function returns the typed results
//! of its stages; nothing here formats or prints.

use crate::analysis::{Analysis, AnalysisError, AnalysisSettings, analyze};
use crate::design::Design;
use crate::scaling::Scaling;

/// Stages 1-4 at the design's scaling (a fixed `S` or `beta`; unscaled otherwise).
pub fn analysis(design: &Design, settings: &AnalysisSettings) -> Result<Analysis, AnalysisError> {
    let scaling = Scaling::from_spec(&design.scaling, design.mask.nxi());
    analyze(design, scaling.as_ref(), settings)
}
