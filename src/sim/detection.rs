//! The detector `g(z) = z'z > nu` under sensor noise, by Monte Carlo over seeded noise
//! realisations, in parallel over the cores.
//!
//! For each attack window, `nu` is calibrated per loop as the empirical `(1 - target)` quantile
//! of the window maxima of `g` over attack-free calibration runs; the false-alarm rate is then
//! measured on an independent set of attack-free runs. Detection rate and mean delay are
//! measured on attack runs, and the ROC curve (detection against false-alarm rate as nu varies)
//! with its exact area (the Mann-Whitney statistic).

use super::model::SimModel;
use super::run::{RunConfig, RunOutput, run};
use super::settings::DetectorSettings;
use serde::Serialize;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

/// One ROC curve.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Roc {
    /// False-alarm rates (increasing), from 0 to 1.
    pub false_alarm: Vec<f64>,
    /// Detection rates at those thresholds.
    pub detection: Vec<f64>,
    /// Area under the curve.
    pub auc: f64,
}

/// Detection figures of one attack for one loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopDetection {
    /// The calibrated threshold nu.
    pub threshold: f64,
    /// Fraction of attack runs that alarm within the window.
    pub rate: f64,
    /// Mean time from the window start to the first alarm, over the runs that alarm.
    pub delay: Option<f64>,
    /// False-alarm rate measured on the independent attack-free runs.
    pub false_alarm: f64,
    /// 95 % Wilson interval of that false-alarm rate.
    pub false_alarm_ci: [f64; 2],
    /// The ROC curve.
    pub roc: Roc,
}

/// Detection figures of one attack.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AttackDetection {
    /// The detection window (s): alarms count only inside it.
    pub window: [f64; 2],
    /// Detection rate with the mask (= `masked.rate`).
    pub rate: f64,
    /// Mean detection delay with the mask (= `masked.delay`).
    pub delay: Option<f64>,
    /// ROC area with the mask (= `masked.roc.auc`).
    pub auc: f64,
    /// With the mask.
    pub masked: LoopDetection,
    /// Without the mask.
    pub unmasked: LoopDetection,
}

/// Empirical `(1 - alpha)` quantile used as a threshold: the smallest sample value `nu` with at
/// most `floor(alpha R)` samples above it.
pub fn calibrate(samples: &[f64], alpha: f64) -> f64 {
    let mut v = samples.to_vec();
    v.sort_by(f64::total_cmp);
    let r = v.len();
    let allowed = (alpha * r as f64).floor() as usize;
    v[r - 1 - allowed.min(r - 1)]
}

/// Wilson score interval for `k` successes in `n` trials at the normal quantile `z`.
pub fn wilson(k: usize, n: usize, z: f64) -> [f64; 2] {
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * ((p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt()) / d;
    [(c - h).max(0.0), (c + h).min(1.0)]
}

/// The ROC of attack maxima against attack-free maxima (at most about `points` thresholds),
/// and its exact area.
pub fn roc(free: &[f64], attack: &[f64], points: usize) -> Roc {
    let mut thresholds: Vec<f64> = free.iter().chain(attack).copied().collect();
    thresholds.sort_by(f64::total_cmp);
    thresholds.dedup();
    let frac = |v: &[f64], nu: f64| v.iter().filter(|&&x| x > nu).count() as f64 / v.len() as f64;
    let mut far = vec![1.0];
    let mut dr = vec![1.0];
    let step = (thresholds.len() / points).max(1);
    for nu in thresholds.iter().step_by(step).chain(thresholds.last()) {
        far.push(frac(free, *nu));
        dr.push(frac(attack, *nu));
    }
    far.push(0.0);
    dr.push(0.0);
    far.reverse();
    dr.reverse();
    // AUC = P(attack > free) + P(equal) / 2, exactly (Mann-Whitney).
    let mut wins = 0.0;
    for &a in attack {
        for &f in free {
            wins += if a > f {
                1.0
            } else if a == f {
                0.5
            } else {
                0.0
            };
        }
    }
    Roc { false_alarm: far, detection: dr, auc: wins / (attack.len() * free.len()) as f64 }
}

/// Runs `configs` in parallel over `threads` workers, reporting each finished run on `done`.
pub fn run_parallel(m: &SimModel, configs: &[RunConfig], threads: usize, mut done: impl FnMut()) -> Vec<RunOutput> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<RunOutput>>> = Mutex::new(vec![None; configs.len()]);
    let (tx, rx) = mpsc::channel::<()>();
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            let tx = tx.clone();
            let (next, results) = (&next, &results);
            s.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= configs.len() {
                        break;
                    }
                    let out = run(m, &configs[i]);
                    results.lock().expect("no worker panics while holding the lock")[i] = Some(out);
                    let _ = tx.send(());
                }
            });
        }
        drop(tx);
        for () in rx {
            done();
        }
    });
    results.into_inner().expect("workers finished").into_iter().map(|r| r.expect("every run done")).collect()
}

/// Detection figures for one window index `w` and loop `k` from the three sets of runs.
pub fn loop_detection(
    calib: &[RunOutput],
    valid: &[RunOutput],
    attack: &[RunOutput],
    w: usize,
    k: usize,
    alpha: f64,
    settings: &DetectorSettings,
) -> LoopDetection {
    let maxima = |runs: &[RunOutput], w: usize| runs.iter().map(|r| r.windows[w].max_g[k]).collect::<Vec<f64>>();
    let c = maxima(calib, w);
    let v = maxima(valid, w);
    let a: Vec<f64> = attack.iter().map(|r| r.windows[0].max_g[k]).collect();
    let nu = calibrate(&c, alpha);
    let false_alarms = v.iter().filter(|&&x| x > nu).count();
    let detected: Vec<f64> = attack.iter().filter_map(|r| r.windows[0].first_passage(k, nu)).collect();
    LoopDetection {
        threshold: nu,
        rate: detected.len() as f64 / a.len() as f64,
        delay: (!detected.is_empty()).then(|| detected.iter().sum::<f64>() / detected.len() as f64),
        false_alarm: false_alarms as f64 / v.len() as f64,
        false_alarm_ci: wilson(false_alarms, v.len(), settings.confidence_z),
        roc: roc(&v, &a, settings.roc_points),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_threshold_allows_alpha_fraction_above() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        let nu = calibrate(&v, 0.01);
        assert_eq!(v.iter().filter(|&&x| x > nu).count(), 2);
    }

    #[test]
    fn auc_of_separated_and_identical_samples() {
        assert_eq!(roc(&[1.0, 2.0], &[3.0, 4.0], 200).auc, 1.0);
        assert_eq!(roc(&[1.0, 2.0], &[1.0, 2.0], 200).auc, 0.5);
    }
}
