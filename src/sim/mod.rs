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
pub mod error;
pub mod exact;
pub mod mask_mean;
pub mod model;
mod plans;
pub mod run;
pub mod sampled;
pub mod settings;
pub mod stealth;
pub mod step_check;
mod study;
pub mod visibility;
mod worst_case;

use crate::design::Design;
use crate::progress::Progress;
pub use error::SimError;
use faer::Mat;
pub use model::{LoopGains, SimModel};
use plans::{FdiPlan, ReplayPlan, attack_plans, check, phi_a_of, steps_of};
use run::{PhiA, Plan, RunConfig, RunOutput, Traces, WindowStats, run};
use serde::Serialize;
use std::time::Instant;
pub use study::DetectionStudy;
use visibility::Visibility;
use worst_case::{WorstCase, standard_error};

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
    let base = RunConfig { trace: true, ..RunConfig::new(steps, s.dt, s.threshold) };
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
    let mut worst = None;
    if want(Scenario::Fdi) && !fdi_plan.is_empty() {
        progress.begin("simulation: FDI visibility", 0);
        let wc = worst.insert(WorstCase::new(design, model, base.dt)?);
        for plan in &fdi_plan {
            progress.begin("simulation: FDI", 0);
            fdi.push(fdi_run(model, &base, plan, wc, &mut traces)?);
        }
    }
    let detection = if s.noise_std > 0.0 && sel == Scenario::All {
        Some(study::detection_study(
            model,
            design,
            (opts.runs, opts.threads),
            (&base, worst.as_ref()),
            (&replay_plan, &fdi_plan),
            progress,
        )?)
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
