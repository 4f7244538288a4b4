//! What the report renders: the records of the run, computed before the report starts.

use super::figures::Figure;
use crate::design::Design;
use crate::lmi::tradeoff::TradeoffRow;
use crate::record::SynthReport;
use crate::sim::Simulation;
use crate::system::DesignSummary;

/// What the report renders.
pub struct ReportInputs<'a> {
    /// The design.
    pub design: &'a Design,
    /// Analysis and synthesis.
    pub synth: &'a SynthReport,
    /// The simulation, when it ran.
    pub sim: Option<&'a Simulation>,
    /// Why there is no simulation, when there is none.
    pub sim_error: Option<String>,
    /// The decay-rate trade-off table.
    pub tradeoff: &'a [TradeoffRow],
    /// The design's summary (dimensions, spectra, observability).
    pub summary: &'a DesignSummary,
    /// The box estimate against a much longer run, or why that run failed.
    pub long_run: Result<&'a crate::attractor::LongRunCheck, String>,
    /// The known-structure adversary's study, when the design has `[key]`, or why it failed.
    pub key: Option<Result<&'a crate::key::KeyStudy, String>>,
}

impl<'a> ReportInputs<'a> {
    /// The inputs of a whole pipeline run (`pipeline::full`) of `design`.
    pub fn from_full(design: &'a Design, full: &'a crate::record::FullRun) -> Self {
        Self {
            design,
            synth: &full.synth,
            sim: full.sim.as_ref().ok(),
            sim_error: full.sim.as_ref().err().map(ToString::to_string),
            tradeoff: &full.tradeoff,
            summary: &full.design_summary,
            long_run: full.long_run.as_ref().map_err(ToString::to_string),
            key: full.key.as_ref().map(|k| k.as_ref().map_err(Clone::clone)),
        }
    }
}

/// What every section of the Markdown reads: the inputs and the rendered figures.
pub(super) struct Ctx<'a> {
    /// The inputs.
    pub i: &'a ReportInputs<'a>,
    /// The figures.
    pub figs: &'a [Figure],
}

impl Ctx<'_> {
    /// The figure written to `name`, if there is one.
    pub fn figure(&self, name: &str) -> Option<&Figure> {
        self.figs.iter().find(|f| f.file == name)
    }
}
