//! What the report renders: the records of the run, computed before the report starts.

use crate::design::Design;
use crate::lmi::tradeoff::TradeoffRow;
use crate::record::SynthReport;
use crate::sim::Simulation;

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
}
