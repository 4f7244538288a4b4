//! The detector `g(z) = z'z > nu` under sensor noise, by Monte Carlo over seeded noise
//! realisations, in parallel over the cores.
//!
//! For each attack window, `nu` is calibrated per loop as the empirical `(1 - target)` quantile
//! of the window maxima of `g` over attack-free calibration runs; the false-alarm rate is then
//! measured on an independent set of attack-free runs. Detection rate and mean delay are
//! measured on attack runs, and the ROC curve (detection against false-alarm rate as nu varies)
//! with its exact area (the Mann-Whitney statistic). The CUSUM detector on the normalised
//! innovation runs beside it, calibrated the same way: its threshold is the `(1 - target)`
//! quantile of its window maxima.

use super::model::SimModel;
use super::run::{CusumWeights, RunConfig, RunOutput, WindowStats, run};
use super::settings::DetectorSettings;
use faer::Mat;
use faer::prelude::*;
use serde::Serialize;

/// Which detector's statistic a figure is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detector {
    /// `g = z'z` against `nu`.
    ChiSquare,
    /// The CUSUM statistic `S` against `tau` ([`CusumWeights`]).
    Cusum,
}

impl Detector {
    /// The window maximum of this detector's statistic for loop `k`.
    fn max(self, w: &WindowStats, k: usize) -> f64 {
        match self {
            Self::ChiSquare => w.max_g[k],
            Self::Cusum => w.cusum_max[k],
        }
    }

    /// The first time in the window this detector's statistic exceeds `level`, for loop `k`.
    fn first_passage(self, w: &WindowStats, k: usize, level: f64) -> Option<f64> {
        match self {
            Self::ChiSquare => w.first_passage(k, level),
            Self::Cusum => w.first_passage_cusum(k, level),
        }
    }
}

/// The CUSUM's normalisation from a pilot run's attack-free innovation moments: `W` is the
/// inverse of each loop's covariance `sum z z' / n`, and the bias is
/// `b = ny + cusum_bias_sd sqrt(2 ny)` (the mean of `z' W z` is `ny` by construction; its
/// standard deviation is `sqrt(2 ny)` when `z` is Gaussian and white). `None` when a covariance
/// is singular or the pilot has no samples.
pub fn cusum_weights(pilot: &RunOutput, ny: usize, settings: &DetectorSettings) -> Option<CusumWeights> {
    let n = pilot.moment_samples as f64;
    let inverse = |acc: &[f64]| -> Option<Vec<f64>> {
        if pilot.moment_samples == 0 || acc.len() != ny * ny {
            return None;
        }
        let cov = Mat::from_fn(ny, ny, |i, j| acc[i * ny + j] / n);
        let inv = cov.partial_piv_lu().solve(Mat::<f64>::identity(ny, ny));
        let w: Vec<f64> = (0..ny * ny).map(|k| inv[(k / ny, k % ny)]).collect();
        w.iter().all(|v| v.is_finite()).then_some(w)
    };
    let bias = ny as f64 + settings.cusum_bias_sd * (2.0 * ny as f64).sqrt();
    Some(CusumWeights {
        inv_cov: [inverse(&pilot.innovation_moments[0])?, inverse(&pilot.innovation_moments[1])?],
        bias,
    })
}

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

/// One FDI signal at the largest size the unprotected chi-square detector does not tell from
/// noise, simulated there on the attack set's seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StealthyFdi {
    /// The calibrated M: the largest size whose unprotected alarm rate stays within the
    /// false-alarm rate's interval.
    #[serde(rename = "M")]
    pub m: f64,
    /// The unprotected alarm rate at the design's M (by superposition).
    pub unprotected_rate_at_design_m: f64,
    /// The unprotected loop at the calibrated M (simulated): rate, delay, ROC.
    pub unprotected: LoopDetection,
    /// The masked loop at the calibrated M (simulated): what the mask adds against a stealthy
    /// attacker.
    pub masked: LoopDetection,
    /// The CUSUM detector on the unprotected loop at the calibrated M.
    pub cusum_unprotected: Option<LoopDetection>,
    /// The CUSUM detector on the masked loop at the calibrated M.
    pub cusum_masked: Option<LoopDetection>,
}

/// The worst-case sinusoid of the visibility analysis (docs/method.md §7.7), sized the same way.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WorstCaseStealth {
    /// Its frequency (rad/s).
    pub omega: f64,
    /// Its direction, `[re, im]` per output.
    pub direction: Vec<[f64; 2]>,
    /// The sized attack and its detection.
    #[serde(flatten)]
    pub sized: StealthyFdi,
}

/// An FDI sized against the unprotected detector: the design's signal, and the worst-case
/// sinusoid of the visibility analysis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stealth {
    /// The design's M.
    pub design_m: f64,
    /// The interval the unprotected alarm rate must stay in (its upper end is the bound).
    pub false_alarm_ci: [f64; 2],
    /// The design's signal and direction at its stealthy size.
    #[serde(flatten)]
    pub design: StealthyFdi,
    /// The same signal sized against both unprotected detectors, chi-square and CUSUM (the
    /// attacker who knows both; `None` without the CUSUM).
    pub against_both: Option<StealthyFdi>,
    /// The worst-case sinusoid at its stealthy size (`None` without the visibility analysis).
    pub worst_case: Option<WorstCaseStealth>,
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
    /// The CUSUM detector with the mask (`None` when its normalisation could not be measured).
    pub cusum_masked: Option<LoopDetection>,
    /// The CUSUM detector without the mask.
    pub cusum_unmasked: Option<LoopDetection>,
    /// An FDI sized against the unprotected detector (docs/method.md §7.8); `None` for a replay.
    pub stealth: Option<Stealth>,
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
    crate::parallel::map_ordered(configs, threads, |c| run(m, c), |_| done())
}

/// The calibration and validation sets of attack-free runs.
pub type FreeSets<'a> = (&'a [RunOutput], &'a [RunOutput]);

/// Detection figures of `detector` for one window index `w` and loop `k` from the three sets
/// of runs (the attack runs hold that window as their window 0).
pub fn loop_detection(
    (calib, valid): FreeSets<'_>,
    attack: &[RunOutput],
    (w, k): (usize, usize),
    detector: Detector,
    alpha: f64,
    settings: &DetectorSettings,
) -> LoopDetection {
    let maxima =
        |runs: &[RunOutput], w: usize| runs.iter().map(|r| detector.max(&r.windows[w], k)).collect::<Vec<f64>>();
    let c = maxima(calib, w);
    let v = maxima(valid, w);
    let a = maxima(attack, 0);
    let nu = calibrate(&c, alpha);
    let false_alarms = v.iter().filter(|&&x| x > nu).count();
    let detected: Vec<f64> = attack.iter().filter_map(|r| detector.first_passage(&r.windows[0], k, nu)).collect();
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
    use crate::sim::run::WindowStats;

    /// A run whose window `w` holds the maximum `g` (loop 0) and whose window 0 holds `records`.
    fn run_with(w: usize, max_g: f64, records: Vec<(f64, f64)>) -> RunOutput {
        let mut windows = vec![WindowStats::default(); w + 1];
        windows[0].max_g = [records.iter().map(|r| r.1).fold(0.0, f64::max), 0.0];
        windows[0].records = [records, Vec::new()];
        windows[w].max_g = [max_g, -1.0];
        RunOutput { windows, ..RunOutput::default() }
    }

    /// By hand: calibration maxima 1..10 at alpha = 0.2 put the threshold in [8, 9) (two above);
    /// of the validation maxima 0.5, 9.5, 20, 30, 3 three lie above it (false alarm 0.6); of three
    /// attacks the first passes it at 2.0 s, the second at 1.0 s, the third never (rate 2/3, mean
    /// delay 1.5 s). Calibration and validation read window 1, the attacks window 0.
    #[test]
    fn one_loops_detection_figures_by_hand() {
        let calib: Vec<RunOutput> = (1..=10).map(|v| run_with(1, f64::from(v), Vec::new())).collect();
        let valid: Vec<RunOutput> = [0.5, 9.5, 20.0, 30.0, 3.0].iter().map(|&v| run_with(1, v, Vec::new())).collect();
        let attack = vec![
            run_with(1, 0.0, vec![(0.5, 5.0), (2.0, 12.0)]),
            run_with(1, 0.0, vec![(1.0, 30.0)]),
            run_with(1, 0.0, vec![(0.3, 2.0)]),
        ];
        let d =
            loop_detection((&calib, &valid), &attack, (1, 0), Detector::ChiSquare, 0.2, &DetectorSettings::default());
        assert!((8.0..9.0).contains(&d.threshold), "{}", d.threshold);
        assert!((d.false_alarm - 0.6).abs() < 1e-15, "{}", d.false_alarm);
        assert!((d.rate - 2.0 / 3.0).abs() < 1e-15, "{}", d.rate);
        assert_eq!(d.delay, Some(1.5));
        let lo_hi = wilson(3, 5, DetectorSettings::default().confidence_z);
        assert_eq!(d.false_alarm_ci, lo_hi);
        // No attack passes a threshold above every record: no delay, rate 0.
        let quiet = vec![run_with(1, 0.0, vec![(0.3, 2.0)])];
        let d =
            loop_detection((&calib, &valid), &quiet, (1, 0), Detector::ChiSquare, 0.2, &DetectorSettings::default());
        assert_eq!((d.rate, d.delay), (0.0, None));
    }

    #[test]
    fn quantile_threshold_allows_alpha_fraction_above() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        let nu = calibrate(&v, 0.01);
        assert_eq!(v.iter().filter(|&&x| x > nu).count(), 2);
    }

    #[test]
    fn quantile_threshold_at_the_ends_of_alpha() {
        let v = [3.0, 1.0, 4.0, 1.5, 9.0, 2.6];
        // alpha = 0: nothing above, the maximum; alpha = 1: all but one above, the minimum.
        assert_eq!(calibrate(&v, 0.0), 9.0);
        assert_eq!(calibrate(&v, 1.0), 1.0);
        // alpha = 0.34: floor(2.04) = 2 allowed above, the third largest (3.0).
        assert_eq!(calibrate(&v, 0.34), 3.0);
        assert_eq!(calibrate(&v, 0.33), 4.0, "floor(1.98) = 1 allowed above");
    }

    #[test]
    fn wilson_interval_matches_the_closed_form_by_hand() {
        // 5 of 100 at z = 1.96: p = 0.05, z^2 = 3.8416, d = 1.038416,
        // centre (0.05 + 0.019208) / d = 0.0666476, half-width
        // 1.96 sqrt(0.000475 + 0.00009604) / d = 0.0451042: [0.0215434, 0.1117518]
        // (the tabulated Wilson interval for 5 / 100 is 2.15 % to 11.18 %).
        let [lo, hi] = wilson(5, 100, 1.96);
        assert!((lo - 0.0215434).abs() < 1e-6 && (hi - 0.1117518).abs() < 1e-6, "[{lo}, {hi}]");
        // 0 of 20: the lower end is 0 and the upper z^2 / (n + z^2) = 3.8416 / 23.8416.
        let [lo, hi] = wilson(0, 20, 1.96);
        assert_eq!(lo, 0.0);
        assert!((hi - 3.8416 / 23.8416).abs() < 1e-12, "{hi}");
        // n of n mirrors it.
        let [lo, hi] = wilson(20, 20, 1.96);
        assert!((lo - 20.0 / 23.8416).abs() < 1e-12 && hi == 1.0, "[{lo}, {hi}]");
    }

    #[test]
    fn roc_of_overlapping_samples_by_hand() {
        // free = {1, 2, 3}, attack = {2, 4}: pairs (a > f) 1 + 0.5 (the tie 2 = 2) + 0 for a = 2,
        // 3 for a = 4: AUC = 4.5 / 6.
        let r = roc(&[1.0, 2.0, 3.0], &[2.0, 4.0], 200);
        assert!((r.auc - 0.75).abs() < 1e-15, "{}", r.auc);
        // The curve runs from (0, 0) to (1, 1), monotone in both rates; at nu = 2 (above it:
        // free {3}, attack {4}) it passes through (1/3, 1/2).
        assert_eq!((r.false_alarm[0], r.detection[0]), (0.0, 0.0));
        assert_eq!((*r.false_alarm.last().unwrap(), *r.detection.last().unwrap()), (1.0, 1.0));
        assert!(r.false_alarm.windows(2).all(|w| w[0] <= w[1]) && r.detection.windows(2).all(|w| w[0] <= w[1]));
        assert!(r.false_alarm.iter().zip(&r.detection).any(|(&f, &d)| (f - 1.0 / 3.0).abs() < 1e-15 && d == 0.5));
    }

    #[test]
    fn auc_of_separated_and_identical_samples() {
        assert_eq!(roc(&[1.0, 2.0], &[3.0, 4.0], 200).auc, 1.0);
        assert_eq!(roc(&[1.0, 2.0], &[1.0, 2.0], 200).auc, 0.5);
    }
}
