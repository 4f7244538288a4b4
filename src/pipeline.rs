//! The stages wired together as the commands use them. Each function returns the typed results
//! of its stages; nothing here formats or prints. Long-running work reports to a [`Progress`].

use crate::analysis::{Analysis, AnalysisError, AnalysisSettings, analyze_with_box, measure_box};
use crate::beta_search::{BetaSearch, beta_search};
use crate::design::{Design, ScalingMode, ScalingSpec};
use crate::lmi::{Synthesis, synthesize};
use crate::scaling::{Scaling, scale_mask};
use crate::system::{ExtendedSystem, MaskModel};
use serde::Serialize;

/// Receives progress from long-running work (the CLI draws a bar; the library stays silent).
pub trait Progress {
    /// A stage begins, with the number of steps it will report (0 when unknown).
    fn begin(&mut self, _stage: &str, _steps: u64) {}
    /// `n` more steps of the current stage are done.
    fn advance(&mut self, _n: u64) {}
}

/// A progress sink that ignores everything.
pub struct Quiet;
impl Progress for Quiet {}

/// Stages 1-4 at the design's scaling; for a beta search, at the beta the search chooses.
pub fn analysis(design: &Design, settings: &AnalysisSettings) -> Result<Analysis, AnalysisError> {
    Ok(scaled_analysis(design, settings, &mut Quiet)?.0)
}

/// Stages 1-4, running the beta search first when the design asks for one.
pub fn scaled_analysis(
    design: &Design,
    settings: &AnalysisSettings,
    progress: &mut dyn Progress,
) -> Result<(Analysis, Option<BetaSearch>), AnalysisError> {
    progress.begin("attractor box", 0);
    let bx = measure_box(design)?;
    let nxi = design.mask.nxi();
    let (scaling, search) = match &design.scaling {
        ScalingSpec::Search { coordinate, beta_min, beta_max, points, mode } => {
            progress.begin("beta search", *points as u64);
            let s =
                beta_search(design, &bx, *coordinate, *beta_min, *beta_max, *points, *mode, &design.lmi, |_, _| {
                    progress.advance(1)
                })?;
            (Some(Scaling::beta(nxi, *coordinate, s.beta, *mode)), Some(s))
        }
        spec => (Scaling::from_spec(spec, nxi), None),
    };
    progress.begin("Lipschitz bound and distance to unobservability", 0);
    let a = analyze_with_box(design, bx, scaling.as_ref(), settings)?;
    Ok((a, search))
}

/// What `synth` produces.
#[derive(Clone, Debug, Serialize)]
pub struct SynthReport {
    /// Stages 1-4.
    pub analysis: Analysis,
    /// The beta search, when the design asked for one.
    pub beta_search: Option<BetaSearch>,
    /// The synthesis (or given-gain check) in the design's coordinates.
    pub synthesis: Synthesis,
    /// A given gain checked with the same S in the other scaling mode (design-notes.md §4).
    pub other_mode: Option<OtherMode>,
}

/// A given gain checked in the scaling mode the design does not use.
#[derive(Clone, Debug, Serialize)]
pub struct OtherMode {
    /// That mode.
    pub mode: ScalingMode,
    /// The check.
    pub synthesis: Synthesis,
}

/// Runs analysis and synthesis (or the given-gain check).
pub fn synth(
    design: &Design,
    settings: &AnalysisSettings,
    progress: &mut dyn Progress,
) -> Result<SynthReport, AnalysisError> {
    let (analysis, beta_search) = scaled_analysis(design, settings, progress)?;
    progress.begin("LMI synthesis and verification", 0);
    let coords = analysis.design_coordinates();
    let synthesis = synthesize(coords, &design.lmi, design.observer_gain.as_ref())?;
    let other_mode = match (&design.observer_gain, &analysis.scaled) {
        (Some(l), Some(scaled)) => {
            let mode = match scaled.scaling.mode {
                ScalingMode::Mask => ScalingMode::Coordinates,
                ScalingMode::Coordinates => ScalingMode::Mask,
            };
            let sc = Scaling { mode, ..scaled.scaling.clone() };
            let mut other = scaled.clone();
            other.mask = scale_mask(&MaskModel::from_mask(&design.mask), &sc);
            other.system = ExtendedSystem::new(&design.plant, &other.mask);
            other.scaling = sc;
            Some(OtherMode { mode, synthesis: synthesize(&other, &design.lmi, Some(l))? })
        }
        _ => None,
    };
    Ok(SynthReport { analysis, beta_search, synthesis, other_mode })
}

/// Everything the report shows: synthesis, simulation (or why there is none), trade-off.
pub struct FullRun {
    /// Analysis and synthesis.
    pub synth: SynthReport,
    /// The simulation, or the reason it could not run.
    pub sim: Result<crate::sim::Simulation, crate::sim::SimError>,
    /// The decay-rate trade-off (empty for a given gain).
    pub tradeoff: Vec<crate::lmi::tradeoff::TradeoffRow>,
}

/// Runs the whole pipeline for the report: synthesis, then the simulation and the decay-rate
/// trade-off side by side (they are independent).
pub fn full(
    design: &Design,
    settings: &AnalysisSettings,
    sim: &crate::sim::SimOptions,
    progress: &mut dyn Progress,
) -> Result<FullRun, AnalysisError> {
    let synth_report = synth(design, settings, progress)?;
    progress.begin("simulation and decay-rate trade-off", 0);
    let (sim_result, tradeoff) = std::thread::scope(|s| {
        let tradeoff = s.spawn(|| {
            if synth_report.synthesis.given_gain {
                Ok(Vec::new())
            } else {
                crate::lmi::tradeoff::decay_tradeoff(
                    synth_report.analysis.design_coordinates(),
                    &design.lmi,
                    &crate::lmi::tradeoff::DEFAULT_ALPHAS,
                )
            }
        });
        let sim_result = crate::sim::simulate(design, &synth_report, sim, &mut Quiet);
        (sim_result, tradeoff.join().expect("the trade-off worker panicked"))
    });
    Ok(FullRun { synth: synth_report, sim: sim_result, tradeoff: tradeoff? })
}
