//! The digital protocol's drivers (docs/method.md §12): `synth`'s run (the digital stage at the
//! design's sample period and the largest sample period) and the report's, which adds the
//! margin curve over `h`, the exact digital loop, and the design's continuous twin run by a held
//! receiver at the same `h` (what the digital design buys).

use super::continuous::{plain_gain, scaled_analysis, simulate, synth};
use crate::analysis::{AnalysisError, AnalysisSettings};
use crate::design::{Design, DigitalProtocol, Protocol};
use crate::digital::h_max::{HMax, HPoint, h_max, margin_curve};
use crate::digital::map_box::{MapBox, map_box};
use crate::digital::settings::DigitalSettings;
use crate::digital::{Context, DigitalDesign, DigitalError, digital_design};
use crate::poly::map::Integrator;
use crate::progress::{Progress, Quiet};
use crate::sim::settings::Receiver;
use crate::sim::{Scenario, SimOptions};
use crate::system::MaskModel;
use serde::Serialize;

/// What the digital protocol's `synth` computes: the box (stages 1-4 for a flow, the map's
/// own orbits for a map mask), then the digital stage at the design's sample period and the
/// largest sample period.
#[derive(Clone, Debug, Serialize)]
pub struct DigitalReport {
    /// The design's name.
    pub design: String,
    /// The digital stage at the design's `h`.
    pub digital: DigitalDesign,
    /// The largest sample period with a verified design.
    pub h_max: HMax,
    /// A map mask's measured box (`None` for a flow, whose box is stage 1's).
    pub map_box: Option<MapBox>,
    /// The box the receiver clips to (observer coordinates).
    pub sigma: Vec<f64>,
    /// The mask in the observer's coordinates, which the generated sensor runs (not in JSON).
    #[serde(skip)]
    pub mask: MaskModel,
}

/// Why the digital pipeline stopped.
#[derive(Debug, thiserror::Error)]
pub enum DigitalPipelineError {
    /// Stages 1-4.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The digital stage.
    #[error(transparent)]
    Digital(#[from] DigitalError),
    /// The design is not digital.
    #[error("the design's protocol is continuous ([protocol] kind = \"digital\" asks for the digital one)")]
    NotDigital,
}

impl DigitalPipelineError {
    /// Whether the design's input is what is wrong (exit 2), as [`AnalysisError::is_input`] and
    /// [`DigitalError::is_input`] say.
    pub fn is_input(&self) -> bool {
        match self {
            Self::Analysis(e) => e.is_input(),
            Self::Digital(e) => e.is_input(),
            Self::NotDigital => true,
        }
    }
}

/// The mask and box a digital design runs on, with the stage's settings.
struct Setup<'d> {
    design: &'d Design,
    protocol: &'d DigitalProtocol,
    mask: MaskModel,
    sigma: Vec<f64>,
    map_box: Option<MapBox>,
    settings: DigitalSettings,
    /// Whether the box's mask is shown chaotic (the map's Lyapunov test, or the flow's).
    chaotic: bool,
}

impl<'d> Setup<'d> {
    /// A map mask is iterated for its box; a flow's box and scaling come from stages 1-4.
    fn new(design: &'d Design, progress: &mut dyn Progress) -> Result<Self, DigitalPipelineError> {
        let protocol = design.protocol.digital().ok_or(DigitalPipelineError::NotDigital)?;
        let settings = DigitalSettings::default();
        let (mask, sigma, map_box, chaotic) = if protocol.integrator == Integrator::Map {
            progress.begin("map box", 0);
            let mask = MaskModel::from_mask(&design.mask);
            let b = map_box(&mask, protocol.sample_time, &design.attractor, &settings, &design.mask.states)?;
            let chaotic = b.lyapunov.chaotic;
            (mask, b.sigma.clone(), Some(b), chaotic)
        } else {
            let (analysis, _) = scaled_analysis(design, &AnalysisSettings::for_synthesis(), progress)?;
            let coords = analysis.design_coordinates();
            let chaotic = analysis.attractor.lyapunov.dynamics.is_chaotic();
            (coords.mask.clone(), coords.attractor.sigma.clone(), None, chaotic)
        };
        Ok(Self { design, protocol, mask, sigma, map_box, settings, chaotic })
    }

    fn context(&self) -> Context<'_> {
        let d = self.design;
        Context {
            plant: &d.plant,
            mask: &self.mask,
            sigma: &self.sigma,
            span: (d.attractor.transient, d.attractor.horizon),
            lmi: &d.lmi,
            settings: &self.settings,
            gain: d.observer_gain.as_ref(),
            chaotic: self.chaotic,
        }
    }

    /// The digital stage and `h_max`.
    fn report(self, progress: &mut dyn Progress) -> Result<DigitalReport, DigitalPipelineError> {
        progress.begin("digital protocol: map, Lipschitz bound, discrete LMI", 0);
        let cx = self.context();
        let digital = digital_design(&cx, self.protocol)?;
        progress.begin("digital protocol: the largest sample period", 0);
        let h_max = h_max(&cx, self.protocol, digital.feasible);
        let Self { design, mask, sigma, map_box, .. } = self;
        Ok(DigitalReport { design: design.name.clone(), digital, h_max, map_box, sigma, mask })
    }
}

/// The digital stage and `h_max` for a digital design.
pub fn digital(design: &Design, progress: &mut dyn Progress) -> Result<DigitalReport, DigitalPipelineError> {
    Setup::new(design, progress)?.report(progress)
}

/// An error trajectory at the samples with its summary.
#[derive(Clone, Debug, Serialize)]
pub struct LoopSummary {
    /// Sample period (s).
    pub h: f64,
    /// `||z - zhat||` at the first sample.
    pub initial_error: f64,
    /// The largest `||z - zhat||` over the last tenth of the run: the floor it settles at.
    pub floor: f64,
    /// The plant between the samples against the estimate (the digital loop only).
    pub intersample: Option<crate::digital::sim::Intersample>,
    /// Sample times (s; not in JSON).
    #[serde(skip)]
    pub t: Vec<f64>,
    /// `||z - zhat||` at every sample (not in JSON).
    #[serde(skip)]
    pub error: Vec<f64>,
}

impl LoopSummary {
    fn new(t: Vec<f64>, error: Vec<f64>, h: f64) -> Self {
        let tail = &error[error.len() - error.len().div_ceil(10)..];
        Self {
            h,
            initial_error: error[0],
            floor: tail.iter().fold(0.0, |m: f64, v| m.max(*v)),
            intersample: None,
            t,
            error,
        }
    }
}

/// The design's continuous twin (the same file with the continuous protocol) run by a held
/// receiver at the digital design's sample period: the received signal and the input held
/// over each period, the mask a flow.
#[derive(Clone, Debug, Serialize)]
pub struct HeldComparison {
    /// Whether the continuous design verified.
    pub feasible: bool,
    /// Its error at the samples (the simulator's trace, observer coordinates).
    pub run: LoopSummary,
}

/// Everything the digital report renders.
#[derive(Clone, Debug, Serialize)]
pub struct DigitalFull {
    /// `synth`'s results.
    #[serde(flatten)]
    pub report: DigitalReport,
    /// The margin and the gain's norm against `h`.
    pub curve: Vec<HPoint>,
    /// The exact digital loop with no attack over the design's `simulation.t_end` (`None`
    /// without a verified gain).
    pub digital_loop: Option<LoopSummary>,
    /// The continuous twin with a held receiver, or why it could not run.
    pub held: Result<HeldComparison, String>,
    /// The eavesdropper, replays and injections in discrete time, or why they could not run
    /// (`None` without a verified gain).
    pub attacks: Option<Result<crate::digital::attacks::DigitalAttacks, String>>,
}

/// The report's run of a digital design.
pub fn digital_full(design: &Design, progress: &mut dyn Progress) -> Result<DigitalFull, DigitalPipelineError> {
    let setup = Setup::new(design, progress)?;
    progress.begin("digital protocol: the margin against h", 0);
    let curve = margin_curve(&setup.context(), setup.protocol);
    let h = setup.protocol.sample_time;
    let is_map = setup.protocol.integrator == Integrator::Map;
    let (points, stealth_fraction) = (setup.settings.intersample_points, setup.settings.fdi_stealth_fraction);
    let report = setup.report(progress)?;
    progress.begin("digital protocol: simulation", 0);
    let steps = ((design.simulation.t_end / h).round() as usize).max(2);
    let digital_loop = match report.digital.gain.as_ref() {
        Some(g) => {
            let model = &report.digital.model;
            let run = crate::digital::sim::simulate(model, &design.plant, &report.mask, &g.l, &report.sigma, steps);
            let intersample = crate::digital::sim::intersample(&run, &design.plant, points)
                .map_err(|e| DigitalPipelineError::Digital(DigitalError::Model { model: e.into() }))?;
            let mut l = LoopSummary::new((0..steps).map(|k| k as f64 * h).collect(), run.error, h);
            l.intersample = Some(intersample);
            Some(l)
        }
        None => None,
    };
    let attacks = report.digital.gain.as_ref().map(|g| {
        let (plain, _) = plain_gain(design).map_err(|e| e.to_string())?;
        let inputs = crate::digital::attacks::AttackInputs {
            model: &report.digital.model,
            plant: &design.plant,
            mask: &report.mask,
            l: &g.l,
            sigma: &report.sigma,
            plain_gain: &plain,
            t_end: design.simulation.t_end,
            threshold: design.simulation.threshold,
            stealth_fraction,
        };
        crate::digital::attacks::digital_attacks(&inputs, &design.attacks).map_err(|e| e.to_string())
    });
    let held = if is_map {
        Err("a map mask has no continuous design to compare with".to_string())
    } else {
        held_comparison(design, h)
    };
    Ok(DigitalFull { report, curve, digital_loop, held, attacks })
}

/// The continuous twin at `h` with a held receiver, attack-free.
fn held_comparison(design: &Design, h: f64) -> Result<HeldComparison, String> {
    let mut c = design.clone();
    c.protocol = Protocol::Continuous;
    c.simulation.receiver = Receiver::Hold;
    c.simulation.dt = h;
    let report = synth(&c, &AnalysisSettings::for_synthesis(), &mut Quiet).map_err(|e| e.to_string())?;
    let opts = SimOptions { scenario: Scenario::None, ..SimOptions::default() };
    let sim = simulate(&c, &report, &opts, &mut Quiet).map_err(|e| e.to_string())?;
    let tr = sim.traces.no_attack.ok_or("the simulator kept no attack-free trace")?;
    Ok(HeldComparison { feasible: report.synthesis.gain().is_some(), run: LoopSummary::new(tr.t, tr.error_masked, h) })
}
