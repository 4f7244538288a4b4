//! The synthesis record: what the drivers produce and the presentation renders (analysis, beta
//! search, synthesis, the given gain in the other scaling mode, and for the report the
//! simulation and the decay-rate trade-off). It holds stage results and calls no stage.

use crate::analysis::Analysis;
use crate::attractor::{AttractorError, LongRunCheck, LyapunovEstimate};
use crate::beta_search::{BetaSearch, DiagonalSearch};
use crate::design::ScalingMode;
use crate::lmi::tradeoff::TradeoffRow;
use crate::lmi::{Hint, LmiStatus, Synthesis};
use crate::sim::{SimError, Simulation};
use crate::system::DesignSummary;
use serde::Serialize;

/// What `synth` produces.
#[derive(Clone, Debug, Serialize)]
pub struct SynthReport {
    /// Stages 1-4.
    pub analysis: Analysis,
    /// The one-coordinate scaling search, when the design asked for one.
    pub beta_search: Option<BetaSearch>,
    /// The full-diagonal scaling search, when the design asked for one.
    pub diagonal_search: Option<DiagonalSearch>,
    /// The synthesis (or given-gain check) in the design's coordinates.
    pub synthesis: Synthesis,
    /// A given gain checked with the same S in the other scaling mode (docs/method.md §4).
    pub other_mode: Option<OtherMode>,
    /// What to change when the design is not feasible.
    pub hints: Vec<Hint>,
    /// What makes a verified design hard to deploy (lmi/usability.rs).
    pub findings: Vec<crate::lmi::usability::Finding>,
}

impl SynthReport {
    /// The design's verdict: the LMI's, except that a feasible LMI is "unverified" when the
    /// box it rests on is not evidence of a chaotic attractor ([`SynthReport::evidence_gap`]):
    /// the box then bounds `phi` on a piece of a trajectory, or the mask is predictable.
    pub fn status(&self) -> LmiStatus {
        match self.synthesis.outcome.status() {
            LmiStatus::Feasible if self.evidence_gap().is_some() => LmiStatus::Unverified,
            s => s,
        }
    }

    /// The mask's dynamics estimate when it does not show a chaotic attractor over the horizon
    /// (a horizon too short, a mask that settles, a regular orbit); `None` when it does.
    pub fn evidence_gap(&self) -> Option<&LyapunovEstimate> {
        let l = &self.analysis.attractor.lyapunov;
        (!l.dynamics.is_chaotic()).then_some(l)
    }
}

/// A given gain checked in the scaling mode the design does not use.
#[derive(Clone, Debug, Serialize)]
pub struct OtherMode {
    /// That mode.
    pub mode: ScalingMode,
    /// The check.
    pub synthesis: Synthesis,
}

/// Everything the report shows: synthesis, simulation (or why there is none), trade-off.
pub struct FullRun {
    /// Analysis and synthesis.
    pub synth: SynthReport,
    /// The simulation, or the reason it could not run.
    pub sim: Result<Simulation, SimError>,
    /// The decay-rate trade-off (empty for a given gain).
    pub tradeoff: Vec<TradeoffRow>,
    /// The design's summary (dimensions, spectra, observability).
    pub design_summary: DesignSummary,
    /// The box estimate against a much longer run of the mask, or why that run failed.
    pub long_run: Result<LongRunCheck, AttractorError>,
    /// The known-structure adversary's study (when the design has `[key]`), or why it failed.
    pub key: Option<Result<crate::key::KeyStudy, String>>,
}
