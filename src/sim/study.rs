//! The Monte Carlo detection study under sensor noise (docs/method.md §7.8): calibration and
//! validation sets, every attack's set, and each FDI again at the size the unprotected detector
//! does not tell from noise.

use super::detection::{
    self, AttackDetection, Detector, FreeSets, LoopDetection, StealthyFdi, WorstCaseStealth, loop_detection,
    run_parallel,
};
use super::error::SimError;
use super::model::SimModel;
use super::plans::{FdiPlan, ReplayPlan, Window, check, fdi_terms, phi_a_of, seed};
use super::run::{CusumWeights, PhiA, Plan, RunConfig, RunOutput};
use super::settings::DetectorSettings;
use super::stealth;
use super::worst_case::WorstCase;
use crate::design::Design;
use crate::progress::Progress;
use serde::Serialize;

/// Detection study (noise runs).
#[derive(Clone, Debug, Serialize)]
pub struct DetectionStudy {
    /// Runs per set.
    pub runs: usize,
    /// Noise standard deviation.
    pub noise_std: f64,
    /// Target false-alarm probability per window.
    pub target_false_alarm: f64,
    /// The CUSUM detector's normalisation and bias, measured on a pilot run (`None` when a
    /// covariance was singular).
    pub cusum: Option<CusumSummary>,
    /// Replay figures, one per replay attack, in the design's order.
    pub replay: Vec<AttackDetection>,
    /// FDI figures, one per FDI attack, in the design's order.
    pub fdi: Vec<AttackDetection>,
}

/// What the CUSUM detector was tuned with.
#[derive(Clone, Debug, Serialize)]
pub struct CusumSummary {
    /// The bias `b`.
    pub bias: f64,
    /// The pilot run's attack-free innovation covariance per loop (masked, unprotected),
    /// row-major.
    pub covariance: [Vec<f64>; 2],
    /// Samples the pilot measured.
    pub pilot_samples: usize,
}

/// Seed set of the pilot run that measures the innovation covariance.
const PILOT_SET: u64 = 62;

/// Attack `k`'s seed set (the first replay and the first FDI keep the sets 2 and 3 they had when
/// a design could list only one of each).
fn set_of(k: usize, is_fdi: bool) -> u64 {
    match (k, is_fdi) {
        (0, false) => 2,
        (0, true) => 3,
        (k, false) => 2 + 2 * k as u64,
        (k, true) => 3 + 2 * k as u64,
    }
}

/// `runs` copies of `template`, run `i` with the noise `std` seeded by `seed(base, set, i)`.
fn seeded(template: RunConfig, runs: usize, (std, base, set): (f64, u64, u64)) -> impl Iterator<Item = RunConfig> {
    (0..runs).map(move |i| RunConfig { noise: Some((std, seed(base, set, i))), ..template.clone() })
}

/// Runs `configs` on `threads` workers, advancing `progress` per run; `Err` names a diverged run.
fn run_checked(
    model: &SimModel,
    configs: &[RunConfig],
    threads: usize,
    progress: &mut dyn Progress,
) -> Result<Vec<RunOutput>, SimError> {
    let outs = run_parallel(model, configs, threads, || progress.advance(1));
    for o in &outs {
        check(model, o, "Monte Carlo")?;
    }
    Ok(outs)
}

/// Both detectors' figures of loop `k` for window index `idx`.
struct Figures<'a> {
    free: FreeSets<'a>,
    alpha: f64,
    settings: &'a DetectorSettings,
    cusum: bool,
}

impl Figures<'_> {
    fn chi(&self, attack: &[RunOutput], idx: usize, k: usize) -> LoopDetection {
        loop_detection(self.free, attack, (idx, k), Detector::ChiSquare, self.alpha, self.settings)
    }

    fn cusum(&self, attack: &[RunOutput], idx: usize, k: usize) -> Option<LoopDetection> {
        self.cusum.then(|| loop_detection(self.free, attack, (idx, k), Detector::Cusum, self.alpha, self.settings))
    }
}

/// One FDI set's seeds and window, for sizing a signal against the unprotected detector.
struct FdiSet<'a> {
    model: &'a SimModel,
    quiet: &'a RunConfig,
    window: Window,
    set: u64,
    noise_std: f64,
    base_seed: u64,
    runs: usize,
    threads: usize,
    /// The attack runs' recorded attack-free unprotected innovations.
    free: Vec<&'a [f32]>,
    /// The unprotected chi-square threshold and the false-alarm interval's upper end.
    nu_bound: (f64, f64),
    /// The unprotected CUSUM's weights, threshold and false-alarm interval's upper end.
    cusum: Option<(&'a CusumWeights, f64, f64)>,
}

impl FdiSet<'_> {
    /// The largest size of `shape_at(m)` the unprotected chi-square detector (and, with
    /// `with_cusum`, its CUSUM too) does not tell from noise (docs/method.md §7.8), from
    /// `design_m` up, and both loops' detection there (simulated on the set's seeds).
    fn sized(
        &self,
        (shape_at, design_m): (&dyn Fn(f64) -> PhiA, f64),
        with_cusum: bool,
        (fig, idx): (&Figures<'_>, usize),
        progress: &mut dyn Progress,
    ) -> Result<StealthyFdi, SimError> {
        let (model, w, ny) = (self.model, self.window, self.model.ny());
        let dt = self.quiet.dt;
        let phi0 = fdi_terms(&shape_at(design_m), w, dt, ny);
        let settings = fig.settings;
        let det = stealth::Unprotected { chi: self.nu_bound, cusum: self.cusum.filter(|_| with_cusum) };
        let m = design_m * stealth::largest_stealthy_scale(&self.free, &phi0, ny, det, settings);
        progress.begin("Monte Carlo detection study: FDI at the stealthy size", self.runs as u64);
        let phi_a = shape_at(m);
        // The masked loop is simulated; the unprotected one is linear and its statistics follow
        // from the recorded attack-free innovations by superposition, as the sizing used them.
        let template = RunConfig {
            plan: Plan::Fdi { start: w.0, end: w.1, phi_a },
            windows: vec![w],
            masked_only: true,
            ..self.quiet.clone()
        };
        let configs: Vec<RunConfig> = seeded(template, self.runs, (self.noise_std, self.base_seed, self.set)).collect();
        let mut at = run_checked(model, &configs, self.threads, progress)?;
        let scale = m / design_m;
        for (o, z) in at.iter_mut().zip(&self.free) {
            stealth::fill_unprotected(&mut o.windows[0], (z, &phi0), ny, scale, dt, self.cusum.map(|c| c.0));
        }
        Ok(StealthyFdi {
            m,
            unprotected_rate_at_design_m: stealth::unprotected_rate(&self.free, &phi0, ny, 1.0, self.nu_bound.0),
            unprotected: fig.chi(&at, idx, 1),
            masked: fig.chi(&at, idx, 0),
            cusum_unprotected: fig.cusum(&at, idx, 1),
            cusum_masked: fig.cusum(&at, idx, 0),
        })
    }
}

/// Runs the study for the attacks of `design` (the replays' windows first, then the FDIs'),
/// with both detectors; each FDI is also sized against the unprotected detector, along its own
/// direction and along the worst-case sinusoid of `worst`.
pub(super) fn detection_study(
    model: &SimModel,
    design: &Design,
    (runs, threads): (Option<usize>, usize),
    (base, worst): (&RunConfig, Option<&WorstCase>),
    (replays, fdis): (&[ReplayPlan], &[FdiPlan]),
    progress: &mut dyn Progress,
) -> Result<DetectionStudy, SimError> {
    let s = &design.simulation;
    let runs = runs.unwrap_or(s.runs);
    // One detection window per attack: the replays' first, then the FDIs'.
    let windows: Vec<Window> = replays.iter().map(|p| p.window).chain(fdis.iter().map(|p| p.window)).collect();
    // The pilot: one attack-free run whose innovation covariance normalises the CUSUM.
    progress.begin("Monte Carlo detection study: pilot run", 0);
    let pilot_cfg = RunConfig {
        trace: false,
        noise: Some((s.noise_std, seed(s.seed, PILOT_SET, 0))),
        record_moments: true,
        ..base.clone()
    };
    let pilot = super::run::run(model, &pilot_cfg);
    check(model, &pilot, "Monte Carlo pilot")?;
    let weights: Option<CusumWeights> = detection::cusum_weights(&pilot, model.ny(), &s.detector);
    let quiet = RunConfig { trace: false, cusum: weights.clone(), ..base.clone() };
    let noise = |set: u64| (s.noise_std, s.seed, set);
    let free = RunConfig { windows: windows.clone(), ..quiet.clone() };
    let mut configs: Vec<RunConfig> =
        seeded(free.clone(), runs, noise(0)).chain(seeded(free, runs, noise(1))).collect();
    for (k, p) in replays.iter().enumerate() {
        let w = p.window;
        let plan = Plan::Replay { start: w.0, len: w.1 - w.0, input: p.input.clone() };
        configs.extend(seeded(RunConfig { plan, windows: vec![w], ..quiet.clone() }, runs, noise(set_of(k, false))));
    }
    for (k, p) in fdis.iter().enumerate() {
        let w = p.window;
        let plan = Plan::Fdi { start: w.0, end: w.1, phi_a: phi_a_of(p.m, &p.direction, &p.signal).0 };
        let template = RunConfig { plan, windows: vec![w], record_plain: true, ..quiet.clone() };
        configs.extend(seeded(template, runs, noise(set_of(k, true))));
    }
    progress.begin("Monte Carlo detection study", configs.len() as u64);
    let outs = run_checked(model, &configs, threads, progress)?;
    let (calib, rest) = outs.split_at(runs);
    let (valid, mut rest) = rest.split_at(runs);
    let alpha = s.false_alarm;
    let fig = Figures { free: (calib, valid), alpha, settings: &s.detector, cusum: weights.is_some() };
    let mut detections = Vec::with_capacity(windows.len());
    for (idx, &w) in windows.iter().enumerate() {
        let (attack, tail) = rest.split_at(runs);
        rest = tail;
        let masked = fig.chi(attack, idx, 0);
        let mut d = AttackDetection {
            window: [w.0 as f64 * s.dt, w.1 as f64 * s.dt],
            rate: masked.rate,
            delay: masked.delay,
            auc: masked.roc.auc,
            unmasked: fig.chi(attack, idx, 1),
            masked,
            cusum_masked: fig.cusum(attack, idx, 0),
            cusum_unmasked: fig.cusum(attack, idx, 1),
            stealth: None,
        };
        if let Some(k) = idx.checked_sub(replays.len()) {
            let p = &fdis[k];
            let set = FdiSet {
                model,
                quiet: &quiet,
                window: w,
                set: set_of(k, true),
                noise_std: s.noise_std,
                base_seed: s.seed,
                runs,
                threads,
                free: attack.iter().map(|r| &r.plain_free[..]).collect(),
                nu_bound: (d.unmasked.threshold, d.unmasked.false_alarm_ci[1]),
                cusum: weights
                    .as_ref()
                    .zip(d.cusum_unmasked.as_ref())
                    .map(|(c, l)| (c, l.threshold, l.false_alarm_ci[1])),
            };
            let along = |m: f64| phi_a_of(m, &p.direction, &p.signal).0;
            let design_sized = set.sized((&along, p.m), false, (&fig, idx), progress)?;
            let both = match set.cusum {
                Some(_) => Some(set.sized((&along, p.m), true, (&fig, idx), progress)?),
                None => None,
            };
            let worst_sized = match worst {
                Some(wc) => {
                    let sinusoid = |m: f64| PhiA::Phasor {
                        vr: wc.dir.iter().map(|z| z.re).collect(),
                        vi: wc.dir.iter().map(|z| z.im).collect(),
                        omega: wc.vis.omega,
                        scale: m / wc.peak,
                    };
                    Some(WorstCaseStealth {
                        omega: wc.vis.omega,
                        direction: wc.vis.direction.clone(),
                        sized: set.sized((&sinusoid, p.m), false, (&fig, idx), progress)?,
                    })
                }
                None => None,
            };
            d.stealth = Some(detection::Stealth {
                design_m: p.m,
                false_alarm_ci: d.unmasked.false_alarm_ci,
                design: design_sized,
                against_both: both,
                worst_case: worst_sized,
            });
        }
        detections.push(d);
    }
    let fdi = detections.split_off(replays.len());
    let cusum = weights.map(|w| CusumSummary {
        bias: w.bias,
        covariance: pilot.innovation_moments.map(|m| m.iter().map(|v| v / pilot.moment_samples as f64).collect()),
        pilot_samples: pilot.moment_samples,
    });
    Ok(DetectionStudy { runs, noise_std: s.noise_std, target_false_alarm: alpha, cusum, replay: detections, fdi })
}
