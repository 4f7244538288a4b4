//! The continuous protocol's drivers: stages 1-4 (with the scaling search), synthesis, the
//! simulation, the adversary's study and the report's whole run.

use crate::analysis::{Analysis, AnalysisError, AnalysisSettings, analyze_coordinates, analyze_with_box, measure_box};
use crate::beta_search::{BetaSearchSettings, ScalingSearch, beta_search, diagonal_search};
use crate::design::{Design, ScalingMode, ScalingSpec, SearchCoordinates};
use crate::lmi::{hints, synthesize, unprotected_gain};
use crate::progress::{Progress, Quiet};
use crate::record::{FullRun, OtherMode, SynthReport};
use crate::scaling::{Scaling, scale_mask};
use crate::sim::{LoopGains, SimError, SimModel, SimOptions, Simulation};
use crate::system::{MaskModel, summarize};
use faer::Mat;

/// Stages 1-4 at the design's scaling; for a beta search, at the beta the search chooses.
pub fn analysis(design: &Design, settings: &AnalysisSettings) -> Result<Analysis, AnalysisError> {
    Ok(scaled_analysis(design, settings, &mut Quiet)?.0)
}

/// Stages 1-4, running the scaling search first when the design asks for one.
pub fn scaled_analysis(
    design: &Design,
    settings: &AnalysisSettings,
    progress: &mut dyn Progress,
) -> Result<(Analysis, Option<ScalingSearch>), AnalysisError> {
    progress.begin("attractor box", 0);
    let bx = measure_box(design)?;
    let nxi = design.mask.nxi();
    let (scaling, search) = match &design.scaling {
        ScalingSpec::Search(spec) => {
            let bs = BetaSearchSettings::new(&design.lmi);
            let search = match spec.coordinates {
                SearchCoordinates::One(c) => {
                    progress.begin("beta search", spec.points as u64);
                    let one = vec![1.0; nxi];
                    ScalingSearch::Beta(beta_search(design, &bx, spec, &one, c, &bs, || progress.advance(1))?)
                }
                SearchCoordinates::All { sweeps } => {
                    progress.begin("diagonal scaling search", (sweeps * nxi * spec.points) as u64);
                    ScalingSearch::Diagonal(diagonal_search(design, &bx, spec, sweeps, &bs, || progress.advance(1))?)
                }
            };
            (Some(search.scaling()), Some(search))
        }
        spec => (Scaling::from_spec(spec, nxi), None),
    };
    progress.begin("Lipschitz bound and distance to unobservability", 0);
    let a = analyze_with_box(design, bx, scaling.as_ref(), settings)?;
    Ok((a, search))
}

/// Runs analysis and synthesis (or the given-gain check).
pub fn synth(
    design: &Design,
    settings: &AnalysisSettings,
    progress: &mut dyn Progress,
) -> Result<SynthReport, AnalysisError> {
    let (analysis, search) = scaled_analysis(design, settings, progress)?;
    progress.begin("LMI synthesis and verification", 0);
    let coords = analysis.design_coordinates();
    let synthesis = synthesize(coords, &design.lmi, design.observer_gain.as_ref())?;
    let names = design.extended_state_names();
    let hints =
        hints(&synthesis, &coords.detectability, analysis.scaled.is_some(), &design.mask.phi.active_rows(), &names);
    let range_end = search.as_ref().map_or(Vec::new(), ScalingSearch::range_end);
    let findings = crate::lmi::usability::findings(&synthesis, design.simulation.dt, &range_end, &design.lmi.usability);
    let other_mode = match (&design.observer_gain, &analysis.scaled) {
        (Some(l), Some(scaled)) => {
            let mode = match scaled.scaling.mode {
                ScalingMode::Mask => ScalingMode::Coordinates,
                ScalingMode::Coordinates => ScalingMode::Mask,
            };
            // The other mode's evidence is built anew for its own mask and system.
            let sc = Scaling { mode, ..scaled.scaling.clone() };
            let mask = scale_mask(&MaskModel::from_mask(&design.mask), &sc);
            let other = analyze_coordinates(design, mask, sc, &analysis.attractor, settings)?;
            Some(OtherMode { mode, synthesis: synthesize(&other, &design.lmi, Some(l))? })
        }
        _ => None,
    };
    let (beta_search, diagonal_search) = match search {
        Some(ScalingSearch::Beta(b)) => (Some(b), None),
        Some(ScalingSearch::Diagonal(d)) => (None, Some(d)),
        None => (None, None),
    };
    Ok(SynthReport { analysis, beta_search, diagonal_search, synthesis, other_mode, hints, findings })
}

/// The unprotected estimator's gain: the design's, or one the LMI stage designs; and whether it
/// was designed.
pub fn plain_gain(design: &Design) -> Result<(Mat<f64>, bool), SimError> {
    match &design.eavesdropper_gain {
        Some(l) => Ok((l.clone(), false)),
        None => match unprotected_gain(&design.plant, &design.lmi)? {
            Ok(l) => Ok((l, true)),
            Err(solved) => Err(SimError::NoPlainGain(solved.to_string())),
        },
    }
}

/// The simulated loops of a synthesis: its gain, the unprotected gain and the mask in the
/// observer's coordinates.
pub fn simulation_model(design: &Design, report: &SynthReport) -> Result<SimModel, SimError> {
    let s = &report.synthesis;
    let gain = s.gain().ok_or(SimError::NoGain(s.outcome.status().as_str()))?;
    let coords = report.analysis.design_coordinates();
    let (plain, plain_designed) = plain_gain(design)?;
    let gains = LoopGains { observer: &gain.l, observer_poles: &gain.poles, plain: &plain, plain_designed };
    let box_bound = (&coords.attractor.sigma[..], coords.lipschitz.upper);
    Ok(SimModel::new(design, &coords.mask, &coords.system, box_bound, gains))
}

/// Runs the simulation scenarios of `design` with the gain of `report`.
pub fn simulate(
    design: &Design,
    report: &SynthReport,
    opts: &SimOptions,
    progress: &mut dyn Progress,
) -> Result<Simulation, SimError> {
    let model = simulation_model(design, report)?;
    crate::sim::simulate(design, &model, opts, progress)
}

/// Runs the known-structure adversary's study (docs/method.md §11) of `design` with the gain of
/// `report`, on `threads` workers.
pub fn adversary(
    design: &Design,
    report: &SynthReport,
    threads: usize,
    progress: &mut dyn Progress,
) -> Result<crate::key::KeyStudy, AdversaryError> {
    let model = simulation_model(design, report)?;
    let mask = &report.analysis.design_coordinates().mask;
    Ok(crate::key::key_study(design, &model, mask, threads, progress)?)
}

/// Why the adversary's study could not run.
#[derive(Debug, thiserror::Error)]
pub enum AdversaryError {
    /// No simulation model (no gain).
    #[error("{0}")]
    Sim(SimError),
    /// The study itself.
    #[error("{0}")]
    Key(crate::key::KeyError),
}

impl AdversaryError {
    /// Whether the design's input is what is wrong (exit 2): a secret the mask does not have,
    /// or a simulation step outside RK4's region.
    pub fn is_input(&self) -> bool {
        match self {
            Self::Sim(e) => e.is_input(),
            Self::Key(e) => matches!(e, crate::key::KeyError::Unknown(_) | crate::key::KeyError::Empty),
        }
    }
}

impl From<SimError> for AdversaryError {
    fn from(e: SimError) -> Self {
        Self::Sim(e)
    }
}

impl From<crate::key::KeyError> for AdversaryError {
    fn from(e: crate::key::KeyError) -> Self {
        Self::Key(e)
    }
}

/// Runs the whole pipeline for the report: synthesis, then the simulation, the decay-rate
/// trade-off and the box's check against a longer run side by side (they are independent).
pub fn full(
    design: &Design,
    settings: &AnalysisSettings,
    sim: &SimOptions,
    progress: &mut dyn Progress,
) -> Result<FullRun, AnalysisError> {
    let synth_report = synth(design, settings, progress)?;
    progress.begin("simulation and decay-rate trade-off", 0);
    let (sim_result, tradeoff, long_run) = std::thread::scope(|s| {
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
        let long_run = s.spawn(|| {
            let a = &design.attractor;
            crate::attractor::long_run_check(
                &MaskModel::from_mask(&design.mask),
                a,
                &synth_report.analysis.attractor,
                a.check_factor,
            )
        });
        let sim_result = simulate(design, &synth_report, sim, &mut Quiet);
        (
            sim_result,
            tradeoff.join().expect("the trade-off worker panicked"),
            long_run.join().expect("the long-run worker panicked"),
        )
    });
    let design_summary = summarize(design)?;
    let key = design.key.enabled.then(|| {
        progress.begin("known-structure adversary", 0);
        adversary(design, &synth_report, crate::parallel::available_threads(), &mut Quiet).map_err(|e| e.to_string())
    });
    Ok(FullRun { synth: synth_report, sim: sim_result, tradeoff: tradeoff?, design_summary, long_run, key })
}
