//! Stage 7: the verification simulator, the three attacks and the detector's real detection
//! figures (docs/method.md §1, §7).
//!
//! [`simulate`] runs, for a verified (or given) gain: the attack-free loop (estimation error,
//! settle time, and the eavesdropper with and without the mask), the replay attack, the
//! stealthy FDI attack, the FDI visibility of `T(jw)` with the worst-case sinusoid simulated
//! through the nonlinear loop, and, when the design has sensor noise, the Monte Carlo detection
//! study with calibrated thresholds and ROC curves.

pub mod detection;
pub mod engine;
pub mod exact;
pub mod mask_mean;
pub mod model;
pub mod run;
pub mod sampled;
pub mod settings;
pub mod stealth;
pub mod step_check;
pub mod visibility;

use crate::design::{Attack, Design, FdiSignal};
use crate::numerics::linalg::{self, NoConvergence};
use crate::progress::Progress;
use detection::{AttackDetection, loop_detection, run_parallel};
use faer::Mat;
pub use model::{LoopGains, SimModel};
use run::{PhiA, Plan, RunConfig, RunOutput, Traces, WindowStats, run};
use serde::Serialize;
use std::time::Instant;
use visibility::{TransferT, Visibility, visibility};

/// Why a simulation could not be completed.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// There is no gain to simulate.
    #[error("no gain to simulate: the design is {0} (synthesise a feasible gain first)")]
    NoGain(&'static str),
    /// A loop left every bound, with the most likely cause.
    #[error(
        "the {scenario} run diverged: the {which} left the bound |state| < 1e8 at t = {t:.3} s; {cause}; no metrics or files are produced"
    )]
    Diverged {
        /// Scenario.
        scenario: &'static str,
        /// Which loop.
        which: &'static str,
        /// Time (s).
        t: f64,
        /// The cause, as far as the run shows it: the mask leaving the box, or the gain (the
        /// step passed the check before the run).
        cause: String,
    },
    /// The step lies outside RK4's stability region for a decaying mode of the loops: the run
    /// would diverge for the simulator's reason, not the design's (unusable input, exit 2).
    #[error(
        "simulation.dt = {dt} s is outside RK4's stability region for the mode {} of the {}: the largest step that would do is {largest:.4e} s (RK4 multiplies that mode by more than 1 per step beyond it)", crate::text::eigenvalue(limit.eigenvalue), limit.block, largest = limit.largest
    )]
    Step {
        /// The design's step (s).
        dt: f64,
        /// The binding block.
        limit: step_check::StepLimit,
    },
    /// No unprotected gain could be designed.
    #[error("the design has no [eavesdropper] L and none could be designed: {0}")]
    NoPlainGain(String),
    /// A dense decomposition failed.
    #[error("numerical failure: {0}")]
    Numerics(NoConvergence),
}

/// The message carries the cause's text, so the cause is not also exposed as `source` (an error
/// chain would print it twice).
impl From<NoConvergence> for SimError {
    fn from(e: NoConvergence) -> Self {
        Self::Numerics(e)
    }
}

impl SimError {
    /// Whether the design's input is what is wrong (exit 2): the step.
    pub fn is_input(&self) -> bool {
        matches!(self, Self::Step { .. })
    }

    /// The design-file key the error is about, when it is the input's.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::Step { .. } => Some("simulation.dt"),
            _ => None,
        }
    }
}

/// Which scenarios to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Everything the design lists.
    All,
    /// The attack-free run only.
    None,
    /// The attack-free run (it carries the eavesdropper).
    Eavesdrop,
    /// Replay.
    Replay,
    /// FDI (with the visibility analysis).
    Fdi,
}

/// Attack-free figures.
#[derive(Clone, Debug, Serialize)]
pub struct NoAttack {
    /// `||xbar - xhat||` at t = 0.
    pub initial_error: f64,
    /// `||xbar - xhat||` at the end of the run.
    pub final_error: f64,
    /// Time after which the error stays below 1e-3 of its initial value (None: never).
    pub settle_time: Option<f64>,
    /// Time (s) the sensor's mask spent outside the box the observer clips to.
    pub mask_outside_box: f64,
    /// Whether the sensor's mask evaluates `phi` at `sat_sigma(xi)` (the design's choice).
    pub saturated_mask: bool,
}

impl NoAttack {
    /// Which guarantee the observer's convergence rests on, in one sentence.
    pub fn guarantee(&self) -> String {
        if self.saturated_mask {
            format!(
                "certified by construction: the sensor's mask evaluates phi at sat_sigma(xi), so ell is a global Lipschitz constant of what it transmits and the observer's guarantee does not rest on the box estimate (the mask's state was beyond the box, where phi is saturated, for {} s of this run)",
                crate::text::num(self.mask_outside_box)
            )
        } else {
            format!(
                "statistical: the guarantee holds while the mask stays in the estimated box (docs/method.md §10; it left the box for {} s of this run); [mask] saturate = true makes it certified by construction",
                crate::text::num(self.mask_outside_box)
            )
        }
    }
}

/// Eavesdropping figures: RMS of the eavesdropper's plant error over the last third.
#[derive(Clone, Debug, Serialize)]
pub struct Eavesdrop {
    /// With the mask.
    pub rms_masked: f64,
    /// Without the mask.
    pub rms_unmasked: f64,
    /// `rms_masked / rms_unmasked`.
    pub ratio: f64,
}

/// Replay figures (noise-free detector at the design's threshold).
#[derive(Clone, Debug, Serialize)]
pub struct Replay {
    /// Replay window (s).
    pub window: [f64; 2],
    /// Harmful input added to u during the replay.
    pub input: Vec<f64>,
    /// Detector threshold nu.
    pub threshold: f64,
    /// Largest `||z||` in the window with the mask.
    pub max_innovation_masked: f64,
    /// Largest `||z||` in the window without the mask.
    pub max_innovation_unmasked: f64,
    /// Whether `z'z > nu` somewhere in the window, with the mask.
    pub detected_masked: bool,
    /// The same without the mask.
    pub detected_unmasked: bool,
    /// First alarm (s after the replay starts), with the mask.
    pub alarm_time_masked: Option<f64>,
    /// First alarm without the mask.
    pub alarm_time_unmasked: Option<f64>,
    /// The fraction of the replay window's samples at which the detector alarms, with the mask.
    pub alarm_fraction_masked: f64,
    /// The same without the mask.
    pub alarm_fraction_unmasked: f64,
    /// Re-lock: the time (s after the replay starts) from which the masked detector stays
    /// silent to the end of the window, as the observer locks onto the replayed trajectory;
    /// 0 when it never alarmed, `None` when it still alarms at the window's end.
    pub relock_time_masked: Option<f64>,
    /// The same without the mask.
    pub relock_time_unmasked: Option<f64>,
}

/// FDI figures.
#[derive(Clone, Debug, Serialize)]
pub struct Fdi {
    /// Attack window (s).
    pub window: [f64; 2],
    /// The stealth bound M.
    #[serde(rename = "M")]
    pub m: f64,
    /// The default or configured `phi_a`, in words.
    pub signal: String,
    /// Largest `||dz||` with the mask.
    pub max_dz_masked: f64,
    /// Largest `||dz||` without the mask (equals M for a peak-M signal: stealthy).
    pub max_dz_unmasked: f64,
    /// Whether the masked `||dz||` exceeds M (the attack is no longer stealthy).
    pub exposed: bool,
    /// Largest deviation of the unprotected estimate the attacker achieves.
    pub estimate_deviation: f64,
    /// `min_w sigma_min(T(jw))`.
    pub visibility: f64,
    /// The frequency attaining it.
    pub visibility_omega: f64,
    /// The worst-case direction.
    pub visibility_direction: Vec<[f64; 2]>,
    /// Linear prediction of the steady-state peak `||dz||` of the worst-case sinusoid, from the
    /// continuous-time `T(jw)`.
    pub worst_case_predicted: f64,
    /// The same from the sampled-data transfer of the simulated loops (hold at dt, RK4): what
    /// the simulator should measure up to the mask nonlinearity.
    pub worst_case_predicted_sampled: f64,
    /// The same from `T(jw)` with the mask nonlinearity's Jacobian averaged over the measured
    /// window added to `Abar` (its time-invariant part; docs/method.md §7.7): an estimate.
    pub worst_case_predicted_mean_jacobian: f64,
    /// Simulated steady-state peak `||dz||` of the worst-case sinusoid (nonlinear loop).
    pub worst_case_max_dz: f64,
    /// The simulated steady response at the worst-case frequency alone: the peak of the
    /// complex amplitude of `dz` at `omega` over the steady part (a lock-in measurement that
    /// rejects the switch-on transient's slow modes and the mask's other frequencies), the figure
    /// the predictions describe.
    pub worst_case_steady_dz: f64,
    /// Standard error of that amplitude: the spread of the per-block amplitudes (blocks of
    /// `worst_case.block_periods` periods) over the square root of their number; `None` with
    /// fewer than two blocks.
    pub worst_case_steady_dz_se: Option<f64>,
    /// The steady amplitude in the linear regime: the same run at `worst_case.linear_fraction`
    /// of M, its lock-in amplitude divided by that fraction (what the linear predictions
    /// describe; the difference from `worst_case_steady_dz` is the attack's amplitude effect).
    pub worst_case_linear_dz: f64,
    /// Its standard error over blocks.
    pub worst_case_linear_dz_se: Option<f64>,
    /// The visibility analysis.
    #[serde(skip)]
    pub analysis: Visibility,
}

/// Thinned traces of every run, for the figures.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SimTraces {
    /// Attack-free run.
    pub no_attack: Option<Traces>,
    /// Replay runs, one per `[[attack]]` of kind "replay", in the design's order.
    pub replay: Vec<Option<Traces>>,
    /// FDI runs, one per `[[attack]]` of kind "fdi", in the design's order.
    pub fdi: Vec<Option<Traces>>,
    /// The worst-case FDI run at each FDI attack's M.
    pub worst_case: Vec<Option<Traces>>,
}

/// Detection study (noise runs).
#[derive(Clone, Debug, Serialize)]
pub struct DetectionStudy {
    /// Runs per set.
    pub runs: usize,
    /// Noise standard deviation.
    pub noise_std: f64,
    /// Target false-alarm probability per window.
    pub target_false_alarm: f64,
    /// Replay figures, one per replay attack, in the design's order.
    pub replay: Vec<AttackDetection>,
    /// FDI figures, one per FDI attack, in the design's order.
    pub fdi: Vec<AttackDetection>,
}

/// Everything the simulator measured.
#[derive(Clone, Debug, Serialize)]
pub struct Simulation {
    /// Simulated time (s).
    pub t_end: f64,
    /// Step (s).
    pub dt: f64,
    /// How the receiver saw the transmitted signal (docs/method.md §7.1).
    pub receiver: settings::Receiver,
    /// The unprotected (and eavesdropper's) gain used.
    #[serde(serialize_with = "crate::serialize::mat")]
    pub plain_gain: Mat<f64>,
    /// Whether that gain was designed by the toolkit (the design gave none).
    pub plain_gain_designed: bool,
    /// Attack-free figures.
    pub no_attack: NoAttack,
    /// Eavesdropping figures.
    pub eavesdrop: Eavesdrop,
    /// Replay figures, one per `[[attack]]` of kind "replay", in the design's order.
    pub replay: Vec<Replay>,
    /// FDI figures, one per `[[attack]]` of kind "fdi", in the design's order.
    pub fdi: Vec<Fdi>,
    /// Monte Carlo detection figures (when the design has noise).
    pub detection: Option<DetectionStudy>,
    /// Traces for plots.
    #[serde(skip)]
    pub traces: SimTraces,
    /// Wall time (s).
    pub seconds: f64,
}

/// Options of a simulation.
#[derive(Clone, Copy, Debug)]
pub struct SimOptions {
    /// Which scenarios.
    pub scenario: Scenario,
    /// Monte Carlo runs per set (default: the design's).
    pub runs: Option<usize>,
    /// Worker threads for the Monte Carlo study.
    pub threads: usize,
}

impl Default for SimOptions {
    fn default() -> Self {
        let threads = crate::parallel::available_threads();
        Self { scenario: Scenario::All, runs: None, threads }
    }
}

fn steps_of(t: f64, dt: f64) -> usize {
    (t / dt).round() as usize
}

fn check(model: &SimModel, out: &RunOutput, scenario: &'static str) -> Result<(), SimError> {
    match out.diverged {
        Some((t, which)) => {
            let cause = if out.mask_outside_box > 0.0 {
                format!(
                    "the sensor's mask left the box the observer clips to for {:.3} s before, where the observer's guarantee no longer holds ([mask] saturate = true keeps it inside)",
                    out.mask_outside_box
                )
            } else if let Some(p) =
                model.observer_poles.iter().filter(|z| z.re >= 0.0).max_by(|a, b| a.re.total_cmp(&b.re))
                && which == "masked loop"
            {
                format!(
                    "the gain does not stabilise the observer: Abar - Lbar Cbar has the pole {}",
                    crate::text::eigenvalue([p.re, p.im])
                )
            } else if which == "unprotected loop" {
                "the unprotected estimator's gain L does not stabilise its loop".to_string()
            } else {
                "the step is inside RK4's stability region for every linear block (checked before the run), so the gain does not hold the nonlinear loop at this amplitude".to_string()
            };
            Err(SimError::Diverged { scenario, which, t, cause })
        }
        None => Ok(()),
    }
}

fn phi_a_of(m: f64, direction: &[f64], signal: &FdiSignal) -> (PhiA, String) {
    match signal {
        FdiSignal::Sine { omega } => (
            PhiA::Sine { m, direction: direction.to_vec(), omega: *omega },
            format!("M d sin({omega} (t - start)), d = {direction:.3?}"),
        ),
        FdiSignal::Constant => {
            (PhiA::Constant { m, direction: direction.to_vec() }, format!("M d, d = {direction:.3?}"))
        }
    }
}

/// A detection window `[k0, k1)` in steps.
type Window = (usize, usize);

/// The replay attack the design lists, with its window in steps.
struct ReplayPlan {
    start: f64,
    duration: f64,
    input: Vec<f64>,
    window: Window,
}

/// The FDI attack the design lists, with its window in steps.
struct FdiPlan {
    start: f64,
    m: f64,
    direction: Vec<f64>,
    signal: FdiSignal,
    window: Window,
}

/// Every replay and every FDI attack of `design`, in its order, their windows clipped to
/// `steps + 1`.
fn attack_plans(design: &Design, steps: usize) -> (Vec<ReplayPlan>, Vec<FdiPlan>) {
    let dt = design.simulation.dt;
    let replay = design.attacks.iter().filter_map(|a| match a {
        Attack::Replay { start, duration, input } => Some(ReplayPlan {
            start: *start,
            duration: *duration,
            input: input.clone(),
            window: (steps_of(*start, dt), steps_of(start + duration, dt).min(steps + 1)),
        }),
        _ => None,
    });
    let fdi = design.attacks.iter().filter_map(|a| match a {
        Attack::Fdi { start, duration, m, direction, signal } => Some(FdiPlan {
            start: *start,
            m: *m,
            direction: direction.clone(),
            signal: signal.clone(),
            window: (steps_of(*start, dt), duration.map_or(steps + 1, |d| steps_of(start + d, dt).min(steps + 1))),
        }),
        _ => None,
    });
    (replay.collect(), fdi.collect())
}

/// Runs the simulation scenarios of `design` on the loops of `model` (the observer's gain, the
/// unprotected gain and the mask in the observer's coordinates).
pub fn simulate(
    design: &Design,
    model: &SimModel,
    opts: &SimOptions,
    progress: &mut dyn Progress,
) -> Result<Simulation, SimError> {
    let started = Instant::now();
    let s = &design.simulation;
    if let Some(limit) = step_check::step_limit(model, model.ell)?.filter(|l| s.dt > l.largest) {
        return Err(SimError::Step { dt: s.dt, limit });
    }
    let steps = steps_of(s.t_end, s.dt);
    let sel = opts.scenario;
    let want = |which: Scenario| sel == Scenario::All || sel == which;
    let (replay_plan, fdi_plan) = attack_plans(design, steps);
    let base = RunConfig {
        steps,
        dt: s.dt,
        plan: Plan::None,
        windows: Vec::new(),
        noise: None,
        threshold: s.threshold,
        trace: true,
        steady_from: None,
        eavesdropper: false,
        record_plain: false,
    };
    let mut traces = SimTraces::default();

    progress.begin("simulation: attack-free run", 0);
    let (no_attack, eavesdrop) = attack_free(model, &base, &mut traces)?;
    let mut replay = Vec::new();
    if want(Scenario::Replay) {
        for plan in &replay_plan {
            progress.begin("simulation: replay", 0);
            replay.push(replay_run(model, &base, plan, s.threshold, &mut traces)?);
        }
    }
    let mut fdi = Vec::new();
    if want(Scenario::Fdi) && !fdi_plan.is_empty() {
        progress.begin("simulation: FDI visibility", 0);
        let worst = WorstCase::new(design, model, base.dt)?;
        for plan in &fdi_plan {
            progress.begin("simulation: FDI", 0);
            fdi.push(fdi_run(model, &base, plan, &worst, &mut traces)?);
        }
    }
    let detection = if s.noise_std > 0.0 && sel == Scenario::All {
        Some(detection_study(model, design, opts, &base, (&replay_plan, &fdi_plan), progress)?)
    } else {
        None
    };
    Ok(Simulation {
        t_end: s.t_end,
        dt: s.dt,
        receiver: s.receiver,
        plain_gain: model.mats.l_plain.clone(),
        plain_gain_designed: model.plain_gain_designed,
        no_attack,
        eavesdrop,
        replay,
        fdi,
        detection,
        traces,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The attack-free run, which carries the eavesdropper.
fn attack_free(model: &SimModel, base: &RunConfig, traces: &mut SimTraces) -> Result<(NoAttack, Eavesdrop), SimError> {
    let none = run(model, &RunConfig { eavesdropper: true, ..base.clone() });
    check(model, &none, "attack-free")?;
    let no_attack = NoAttack {
        initial_error: none.error_initial,
        final_error: none.error_final,
        settle_time: none.settle_time,
        mask_outside_box: none.mask_outside_box,
        saturated_mask: model.saturate,
    };
    let eavesdrop = Eavesdrop {
        rms_masked: none.eavesdrop_rms[0],
        rms_unmasked: none.eavesdrop_rms[1],
        ratio: none.eavesdrop_rms[0] / none.eavesdrop_rms[1],
    };
    traces.no_attack = none.traces;
    Ok((no_attack, eavesdrop))
}

/// The replay run and its noise-free detector figures.
fn replay_run(
    model: &SimModel,
    base: &RunConfig,
    plan: &ReplayPlan,
    threshold: f64,
    traces: &mut SimTraces,
) -> Result<Replay, SimError> {
    let w = plan.window;
    let run_plan = Plan::Replay { start: w.0, len: w.1 - w.0, input: plan.input.clone() };
    let r = run(model, &RunConfig { plan: run_plan, windows: vec![w], ..base.clone() });
    check(model, &r, "replay")?;
    let ws = &r.windows[0];
    traces.replay.push(r.traces.clone());
    Ok(Replay {
        window: [plan.start, plan.start + plan.duration],
        input: plan.input.clone(),
        threshold,
        max_innovation_masked: ws.max_g[0].sqrt(),
        max_innovation_unmasked: ws.max_g[1].sqrt(),
        detected_masked: ws.first_alarm[0].is_some(),
        detected_unmasked: ws.first_alarm[1].is_some(),
        alarm_time_masked: ws.first_alarm[0],
        alarm_time_unmasked: ws.first_alarm[1],
        alarm_fraction_masked: ws.alarm_fraction(0),
        alarm_fraction_unmasked: ws.alarm_fraction(1),
        relock_time_masked: relock(ws, 0, base.dt),
        relock_time_unmasked: relock(ws, 1, base.dt),
    })
}

/// The re-lock time of loop `k` in a window: silent from the sample after its last alarm to the
/// window's end (0 without alarms); `None` when the last sample alarms.
fn relock(ws: &WindowStats, k: usize, dt: f64) -> Option<f64> {
    let end = (ws.samples.max(1) - 1) as f64 * dt;
    match ws.last_alarm[k] {
        None => Some(0.0),
        Some(t) if t >= end - 0.5 * dt => None,
        Some(t) => Some(t + dt),
    }
}

/// The FDI visibility of `T(jw)` and what the worst-case sinusoid's run needs, for every FDI
/// attack (they differ only in M).
struct WorstCase {
    vis: Visibility,
    /// Worst-case direction at `vis.omega` and its phasor peak.
    dir: Vec<faer::c64>,
    peak: f64,
    /// Peak gain of the sampled-data transfer along `dir`, relative to `peak`.
    sampled_ratio: f64,
    /// Settling time before the steady-state peak is measured, and the span of the run (s).
    settle: f64,
    span: f64,
}

impl WorstCase {
    fn new(design: &Design, model: &SimModel, dt: f64) -> Result<Self, SimError> {
        let mm = &model.mats;
        let t = TransferT::new(&mm.a_bar, &mm.c_bar, &mm.l_bar, &design.plant.a, &design.plant.c, &mm.l_plain);
        let ss = &model.settings;
        let w_max = ss.visibility.w_max_factor * model.observer_poles.iter().map(|z| z.norm()).fold(1.0, f64::max);
        let vis = visibility(&t, w_max, &ss.visibility)?;
        let (dir, _) = t.worst_direction(vis.omega)?;
        let peak = visibility::phasor_peak(&dir, vis.omega);
        let td = sampled::SampledT::new(model, dt).at(vis.omega);
        let tdv = visibility::mul_vec(&td, &dir);
        let sampled_ratio = visibility::phasor_peak(&tdv, vis.omega) / peak;
        // Long enough for every transient to die out, then the peak over the last periods.
        let plant = &design.plant;
        let decay = [
            &model.observer_poles,
            &linalg::eigenvalues((&plant.a - &plant.b * &plant.k).as_ref())?,
            &linalg::eigenvalues((&plant.a - &mm.l_plain * &plant.c).as_ref())?,
        ]
        .iter()
        .flat_map(|p| p.iter().map(|z| -z.re))
        .fold(f64::INFINITY, f64::min)
        .max(ss.worst_case.min_decay);
        let period = if vis.omega > 0.0 { 2.0 * std::f64::consts::PI / vis.omega } else { 1.0 };
        let settle = (ss.worst_case.time_constants / decay).min(ss.worst_case.max_settle);
        let span = settle + ss.worst_case.periods * period;
        Ok(Self { vis, dir, peak, sampled_ratio, settle, span })
    }

    /// `peak(T_mean v) / peak(v)` for `T` with `Abar + G jbar E` in place of `Abar`: the
    /// prediction with the mask's mean Jacobian `jbar` over the measured window.
    fn mean_jacobian_ratio(&self, model: &SimModel, jbar: &Mat<f64>) -> Result<f64, SimError> {
        let mm = &model.mats;
        let mut a_mean = mm.a_bar.clone();
        linalg::add_block(&mut a_mean, 0, 0, jbar, 1.0);
        let t = TransferT::new(&a_mean, &mm.c_bar, &mm.l_bar, &mm.a, &mm.c, &mm.l_plain);
        let tv = t.apply(self.vis.omega, &self.dir);
        Ok(visibility::phasor_peak(&tv, self.vis.omega) / self.peak)
    }
}

/// One FDI attack's run and the worst-case sinusoid at its M through the nonlinear loop.
fn fdi_run(
    model: &SimModel,
    base: &RunConfig,
    plan: &FdiPlan,
    worst: &WorstCase,
    traces: &mut SimTraces,
) -> Result<Fdi, SimError> {
    let (w, m, dt) = (plan.window, plan.m, base.dt);
    let (phi_a, signal_text) = phi_a_of(m, &plan.direction, &plan.signal);
    let r =
        run(model, &RunConfig { plan: Plan::Fdi { start: w.0, end: w.1, phi_a }, windows: vec![w], ..base.clone() });
    check(model, &r, "FDI")?;
    traces.fdi.push(r.traces.clone());
    let vis = &worst.vis;
    let sinusoid = |scale: f64| {
        let phasor = PhiA::Phasor {
            vr: worst.dir.iter().map(|z| z.re).collect(),
            vi: worst.dir.iter().map(|z| z.im).collect(),
            omega: vis.omega,
            scale: scale * m / worst.peak,
        };
        let wsteps = w.0 + steps_of(worst.span, dt);
        let wcfg = RunConfig {
            steps: wsteps,
            plan: Plan::Fdi { start: w.0, end: wsteps + 1, phi_a: phasor },
            windows: vec![(w.0, wsteps + 1)],
            steady_from: Some(w.0 + steps_of(worst.settle, dt)),
            trace: base.trace && scale == 1.0,
            ..base.clone()
        };
        let wr = run(model, &wcfg);
        check(model, &wr, "worst-case FDI").map(|()| wr)
    };
    let wr = sinusoid(1.0)?;
    traces.worst_case.push(wr.traces.clone());
    let eps = model.settings.worst_case.linear_fraction;
    let lin = sinusoid(eps)?;
    // The lock-in amplitude over the steady part and its standard error over blocks, divided by
    // the run's fraction of M.
    let lock_in = |r: &RunOutput, frac: f64| {
        let amp = r.steady_phasor.as_ref().map_or(f64::NAN, |c| visibility::phasor_peak(c, vis.omega)) / frac;
        let blocks: Vec<f64> =
            r.steady_phasor_blocks.iter().map(|c| visibility::phasor_peak(c, vis.omega) / frac).collect();
        (amp, standard_error(&blocks))
    };
    let (steady, steady_se) = lock_in(&wr, 1.0);
    let (linear, linear_se) = lock_in(&lin, eps);
    let t0 = w.0 as f64 * dt;
    let jbar = mask_mean::mean_mask_jacobian(model, t0 + worst.settle, t0 + worst.span, dt);
    Ok(Fdi {
        window: [plan.start, w.1 as f64 * dt],
        m,
        signal: signal_text,
        max_dz_masked: r.dz_max[0],
        max_dz_unmasked: r.dz_max[1],
        exposed: r.dz_max[0] > m,
        estimate_deviation: r.estimate_deviation,
        visibility: vis.min_sigma,
        visibility_omega: vis.omega,
        visibility_direction: vis.direction.clone(),
        worst_case_predicted: m * vis.predicted_ratio,
        worst_case_predicted_sampled: m * worst.sampled_ratio,
        worst_case_predicted_mean_jacobian: m * worst.mean_jacobian_ratio(model, &jbar)?,
        worst_case_max_dz: wr.dz_max_steady[0],
        worst_case_steady_dz: steady,
        worst_case_steady_dz_se: steady_se,
        worst_case_linear_dz: linear,
        worst_case_linear_dz_se: linear_se,
        analysis: vis.clone(),
    })
}

/// The standard error of the mean of `v` (sample standard deviation over `sqrt(n)`); `None`
/// for fewer than two values.
fn standard_error(v: &[f64]) -> Option<f64> {
    let n = v.len() as f64;
    (v.len() >= 2).then(|| {
        let mean = v.iter().sum::<f64>() / n;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
    })
}

/// The FDI term `phi_a` of `plan` at its design size at every sample of its window (`ny` each).
fn fdi_terms(plan: &FdiPlan, w: Window, dt: f64, ny: usize) -> Vec<f64> {
    let shape = phi_a_of(plan.m, &plan.direction, &plan.signal).0;
    let mut out = vec![0.0; (w.1 - w.0) * ny];
    for (k, chunk) in out.chunks_exact_mut(ny).enumerate() {
        shape.eval(k as f64 * dt, chunk);
    }
    out
}

/// Seed of run `i` of set `set` (0: calibration, 1: validation, 2: replay, 3: FDI).
fn seed(base: u64, set: u64, i: usize) -> u64 {
    // SplitMix64 of a combined key: independent streams per set and run.
    let mut z = base ^ (set << 56) ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn detection_study(
    model: &SimModel,
    design: &Design,
    opts: &SimOptions,
    base: &RunConfig,
    (replays, fdis): (&[ReplayPlan], &[FdiPlan]),
    progress: &mut dyn Progress,
) -> Result<DetectionStudy, SimError> {
    let s = &design.simulation;
    let runs = opts.runs.unwrap_or(s.runs);
    // One detection window per attack: the replays' first, then the FDIs'.
    let windows: Vec<Window> = replays.iter().map(|p| p.window).chain(fdis.iter().map(|p| p.window)).collect();
    let quiet = RunConfig { trace: false, ..base.clone() };
    let free = |set: u64| -> Vec<RunConfig> {
        (0..runs)
            .map(|i| RunConfig {
                windows: windows.clone(),
                noise: Some((s.noise_std, seed(s.seed, set, i))),
                ..quiet.clone()
            })
            .collect()
    };
    let mut configs = free(0);
    configs.extend(free(1));
    // Attack k's runs use the seed set 2 + k (the first replay and the first FDI keep the sets
    // 2 and 3 they had when a design could list only one of each).
    let set_of = |k: usize, is_fdi: bool| -> u64 {
        match (k, is_fdi) {
            (0, false) => 2,
            (0, true) => 3,
            (k, false) => 2 + 2 * k as u64,
            (k, true) => 3 + 2 * k as u64,
        }
    };
    for (k, p) in replays.iter().enumerate() {
        let w = p.window;
        configs.extend((0..runs).map(|i| RunConfig {
            plan: Plan::Replay { start: w.0, len: w.1 - w.0, input: p.input.clone() },
            windows: vec![w],
            noise: Some((s.noise_std, seed(s.seed, set_of(k, false), i))),
            ..quiet.clone()
        }));
    }
    for (k, p) in fdis.iter().enumerate() {
        let w = p.window;
        let phi_a = phi_a_of(p.m, &p.direction, &p.signal).0;
        configs.extend((0..runs).map(|i| RunConfig {
            plan: Plan::Fdi { start: w.0, end: w.1, phi_a: phi_a.clone() },
            windows: vec![w],
            noise: Some((s.noise_std, seed(s.seed, set_of(k, true), i))),
            record_plain: true,
            ..quiet.clone()
        }));
    }
    progress.begin("Monte Carlo detection study", configs.len() as u64);
    let outs = run_parallel(model, &configs, opts.threads, || progress.advance(1));
    for o in &outs {
        check(model, o, "Monte Carlo")?;
    }
    let (calib, rest) = outs.split_at(runs);
    let (valid, mut rest) = rest.split_at(runs);
    let alpha = s.false_alarm;
    let figures = |idx: usize, w: Window, attack: &[RunOutput]| {
        let masked = loop_detection(calib, valid, attack, idx, 0, alpha, &s.detector);
        AttackDetection {
            window: [w.0 as f64 * s.dt, w.1 as f64 * s.dt],
            rate: masked.rate,
            delay: masked.delay,
            auc: masked.roc.auc,
            unmasked: loop_detection(calib, valid, attack, idx, 1, alpha, &s.detector),
            masked,
            stealth: None,
        }
    };
    let mut detections = Vec::with_capacity(windows.len());
    for (idx, &w) in windows.iter().enumerate() {
        let (attack, tail) = rest.split_at(runs);
        rest = tail;
        let mut d = figures(idx, w, attack);
        if let Some(k) = idx.checked_sub(replays.len()) {
            let p = &fdis[k];
            // The largest size whose unprotected alarm rate stays within the false-alarm
            // interval, from the attack runs' recorded attack-free innovations (§7.8).
            let ny = model.ny();
            let phi0 = fdi_terms(p, w, s.dt, ny);
            let free: Vec<&[f32]> = attack.iter().map(|r| &r.plain_free[..]).collect();
            let (nu, bound) = (d.unmasked.threshold, d.unmasked.false_alarm_ci[1]);
            let m_star = p.m * stealth::largest_stealthy_scale(&free, &phi0, ny, (nu, bound), &s.detector);
            progress.begin("Monte Carlo detection study: FDI at the stealthy size", runs as u64);
            let phi_a = phi_a_of(m_star, &p.direction, &p.signal).0;
            let configs: Vec<RunConfig> = (0..runs)
                .map(|i| RunConfig {
                    plan: Plan::Fdi { start: w.0, end: w.1, phi_a: phi_a.clone() },
                    windows: vec![w],
                    noise: Some((s.noise_std, seed(s.seed, set_of(k, true), i))),
                    ..quiet.clone()
                })
                .collect();
            let at_star = run_parallel(model, &configs, opts.threads, || progress.advance(1));
            for o in &at_star {
                check(model, o, "Monte Carlo")?;
            }
            let by = |loop_k: usize| loop_detection(calib, valid, &at_star, idx, loop_k, alpha, &s.detector);
            d.stealth = Some(detection::Stealth {
                design_m: p.m,
                m: m_star,
                unprotected_rate_at_design_m: stealth::unprotected_rate(&free, &phi0, ny, 1.0, nu),
                false_alarm_ci: d.unmasked.false_alarm_ci,
                unprotected: by(1),
                masked: by(0),
            });
        }
        detections.push(d);
    }
    let fdi = detections.split_off(replays.len());
    Ok(DetectionStudy { runs, noise_std: s.noise_std, target_false_alarm: alpha, replay: detections, fdi })
}
