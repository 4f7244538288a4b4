//! The Monte Carlo detection study under sensor noise (docs/method.md §7.8): calibration and
//! validation sets, every attack's set, and each FDI again at the size the unprotected detector
//! does not tell from noise.

use super::detection::{self, AttackDetection, loop_detection, run_parallel};
use super::error::SimError;
use super::model::SimModel;
use super::plans::{FdiPlan, ReplayPlan, Window, check, fdi_terms, phi_a_of, seed};
use super::run::{Plan, RunConfig, RunOutput};
use super::stealth;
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
    /// Replay figures, one per replay attack, in the design's order.
    pub replay: Vec<AttackDetection>,
    /// FDI figures, one per FDI attack, in the design's order.
    pub fdi: Vec<AttackDetection>,
}

/// Runs the study for the attacks of `design` (the replays' windows first, then the FDIs').
pub(super) fn detection_study(
    model: &SimModel,
    design: &Design,
    (runs, threads): (Option<usize>, usize),
    base: &RunConfig,
    (replays, fdis): (&[ReplayPlan], &[FdiPlan]),
    progress: &mut dyn Progress,
) -> Result<DetectionStudy, SimError> {
    let s = &design.simulation;
    let runs = runs.unwrap_or(s.runs);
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
    let outs = run_parallel(model, &configs, threads, || progress.advance(1));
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
            let at_star = run_parallel(model, &configs, threads, || progress.advance(1));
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
