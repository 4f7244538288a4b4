//! Stage 8: the known-structure adversary (docs/method.md §11). Kerckhoffs' reading of the
//! protocol: the eavesdropper knows the mask's structure and the receiver's observer, and only
//! the mask's parameters are secret. [`key_study`] measures how sensitive the key is (the
//! eavesdropper's plant-state error against a relative error of its parameters) and whether a
//! parameter-recovery attack on an intercepted window finds them.

pub mod observer;
pub mod params;
pub mod recovery;
pub mod settings;

use crate::design::Design;
use crate::progress::Progress;
use crate::sim::SimModel;
use crate::sim::run::{RunConfig, run};
use crate::system::MaskModel;
use observer::{Recording, Scored};
use params::{KeyParams, UnknownParameter};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery::{Setting, Start};
use serde::Serialize;
use settings::KeySettings;
use std::time::Instant;

/// Why the study could not run.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// A secret the design names does not exist (key path `key.secret`).
    #[error("key.secret: {0}")]
    Unknown(UnknownParameter),
    /// Nothing is secret.
    #[error("key.secret selects no parameter")]
    Empty,
    /// The truth run diverged.
    #[error("the recorded run diverged at t = {0:.3} s")]
    Diverged(f64),
}

/// One key-sensitivity curve: the eavesdropper's relative plant-state error against `delta`.
#[derive(Clone, Debug, Serialize)]
pub struct KeyCurve {
    /// What moves: one parameter's name, or "all, random signs k".
    pub label: String,
    /// `RMS ||xhat_e - xhat||` over the run, the eavesdropper's plant estimate against the
    /// receiver's, over `RMS ||xhat||`, at each delta.
    pub relative_error: Vec<f64>,
    /// The largest grid delta up to which every point is below the tolerance fraction (`None`:
    /// already the smallest is above it; the last delta when none is).
    pub tolerance: Option<f64>,
}

/// The recovery attack's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct Recovery {
    /// The intercepted window (s).
    pub window: [f64; 2],
    /// The burn-in at its start left out of the innovation energy (s).
    pub burn_in: f64,
    /// The minimiser.
    pub method: settings::Method,
    /// Seeded starts, uniform in the prior box.
    pub starts: usize,
    /// Evaluations allowed per start.
    pub budget: usize,
    /// Evaluations used over all starts.
    pub evaluations: usize,
    /// The innovation energy at the true parameters (the floor a perfect attacker reaches).
    pub true_cost: f64,
    /// The best start.
    pub best: Start,
    /// Largest relative error of the best start's parameters.
    pub parameter_error: f64,
    /// The eavesdropper's relative error (against the receiver's estimate, over the whole
    /// intercepted run) with the best parameters.
    pub plant_error: f64,
    /// Every parameter within the tolerance of its true value.
    pub parameters_recovered: bool,
    /// The plant state within the tolerance fraction of its RMS.
    pub state_recovered: bool,
    /// The innovation energy along the most sensitive parameter (the others true): relative
    /// errors and costs.
    pub landscape: (String, Vec<f64>, Vec<f64>),
    /// Wall time (s).
    pub seconds: f64,
}

/// Everything the known-structure study measured.
#[derive(Clone, Debug, Serialize)]
pub struct KeyStudy {
    /// The secret parameters (observer coordinates) and their true values.
    pub parameters: Vec<String>,
    /// Their true values.
    pub values: Vec<f64>,
    /// The tolerance fraction of the plant state's RMS.
    pub tolerance_fraction: f64,
    /// The eavesdropper's relative error with the exact parameters (the hold and noise floor).
    pub floor: f64,
    /// The relative errors of the sweep.
    pub deltas: Vec<f64>,
    /// One-at-a-time curves, then the random all-parameter directions.
    pub curves: Vec<KeyCurve>,
    /// The key tolerance: the largest tolerance over the all-parameter directions (over every
    /// curve when there are none): the relative error in every parameter that still unmasks.
    pub key_tolerance: Option<f64>,
    /// Parameters whose one-at-a-time curve stays below the fraction over the whole grid: a
    /// wrong value of them still unmasks the data, so they add nothing to the key.
    pub insensitive: Vec<String>,
    /// The curve attaining it.
    pub weakest: Option<String>,
    /// The recovery attack.
    pub recovery: Recovery,
    /// Seconds of the sweep.
    pub sweep_seconds: f64,
}

/// The log grid of `settings.deltas` points on `delta_range`.
fn grid(s: &KeySettings) -> Vec<f64> {
    let (a, b) = (s.delta_range[0].ln(), s.delta_range[1].ln());
    let n = s.deltas.max(2);
    (0..n).map(|k| (a + (b - a) * k as f64 / (n - 1) as f64).exp()).collect()
}

/// The largest grid delta up to which every relative error is below `frac`.
fn tolerance(deltas: &[f64], err: &[f64], frac: f64) -> Option<f64> {
    let first_above = err.iter().position(|e| e.is_nan() || *e >= frac).unwrap_or(err.len());
    first_above.checked_sub(1).map(|k| deltas[k])
}

/// The known-structure study of `design` on the loops of `model`, whose mask in the observer's
/// coordinates is `mask`, with `threads` workers.
pub fn key_study(
    design: &Design,
    model: &SimModel,
    mask: &MaskModel,
    threads: usize,
    progress: &mut dyn Progress,
) -> Result<KeyStudy, KeyError> {
    let s = &design.key;
    let key = KeyParams::select(mask, &design.mask.states, &s.secret).map_err(KeyError::Unknown)?;
    if key.is_empty() {
        return Err(KeyError::Empty);
    }
    let sim = &design.simulation;
    progress.begin("known-structure adversary: the intercepted run", 0);
    let steps = (sim.t_end / sim.dt).round() as usize;
    let cfg = RunConfig {
        noise: (sim.noise_std > 0.0).then_some((sim.noise_std, sim.seed)),
        record_transmitted: true,
        ..RunConfig::new(steps, sim.dt, sim.threshold)
    };
    let out = run(model, &cfg);
    if let Some((t, _)) = out.diverged {
        return Err(KeyError::Diverged(t));
    }
    let [ybar, u, xhat] = out.transmitted;
    let rec = Recording { dt: sim.dt, ybar, u, xhat, dims: (model.ny(), model.nu(), model.nx()) };
    let drive = observer::Drive::new(&rec, &design.plant, &model.mats.l_bar, mask.phi_linear.nrows());
    let setting =
        Setting { mask, key: &key, plant: &design.plant, l_bar: &model.mats.l_bar, sigma: &model.sigma, drive: &drive };
    let n = rec.len();
    // Scored over the whole run against what the receiver knows: the eavesdropper starts from
    // zero as the receiver does, and a regulated plant's state has decayed long before the end
    // (docs/method.md §11).
    let full = (0, 0, n);
    let scale = observer::Eavesdropper::estimate_rms(&rec, (0, n));
    let rel = |sc: Scored| sc.plant_error / scale;

    // The sweep: one parameter at a time, then random sign patterns of every parameter.
    let started = Instant::now();
    let deltas = grid(s);
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut dirs: Vec<(String, Vec<f64>)> = (0..key.len())
        .map(|i| (key.names[i].clone(), (0..key.len()).map(|j| f64::from(u8::from(i == j))).collect()))
        .collect();
    dirs.extend((0..s.directions).map(|k| {
        let signs = (0..key.len()).map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 }).collect();
        (format!("all, random signs {}", k + 1), signs)
    }));
    let jobs: Vec<(usize, f64)> = (0..dirs.len()).flat_map(|d| deltas.iter().map(move |&e| (d, e))).collect();
    progress.begin("known-structure adversary: key sensitivity", jobs.len() as u64);
    let errs = crate::parallel::map_ordered(
        &jobs,
        threads,
        |&(d, e)| {
            let r: Vec<f64> = dirs[d].1.iter().map(|v| v * e).collect();
            rel(setting.score(&r, &rec, full))
        },
        |_| progress.advance(1),
    );
    let floor = rel(setting.score(&vec![0.0; key.len()], &rec, full));
    let curves: Vec<KeyCurve> = dirs
        .iter()
        .enumerate()
        .map(|(d, (label, _))| {
            let e = errs[d * deltas.len()..(d + 1) * deltas.len()].to_vec();
            KeyCurve {
                label: label.clone(),
                tolerance: tolerance(&deltas, &e, s.tolerance_fraction),
                relative_error: e,
            }
        })
        .collect();
    // The key tolerance is over the all-parameter directions when there are any (an attacker
    // is off in every parameter at once); one-at-a-time curves at the top of the grid name the
    // parameters that need not be known at all.
    let all_at_once = &curves[key.len().min(curves.len())..];
    let pool = if all_at_once.is_empty() { &curves[..] } else { all_at_once };
    let weakest = pool
        .iter()
        .filter(|c| c.tolerance.is_some())
        .max_by(|a, b| a.tolerance.unwrap_or(0.0).total_cmp(&b.tolerance.unwrap_or(0.0)));
    let top = deltas.last().copied().unwrap_or(0.0);
    let insensitive =
        curves[..key.len()].iter().filter(|c| c.tolerance == Some(top)).map(|c| c.label.clone()).collect();
    let (key_tolerance, weakest) = (weakest.and_then(|c| c.tolerance), weakest.map(|c| c.label.clone()));
    let sweep_seconds = started.elapsed().as_secs_f64();

    // The burn-in: the design's fraction of the window, but at least the time the observer's
    // slowest pole takes to forget the zero start by `forget` (the attacker knows the gain).
    let decay = model.observer_poles.iter().map(|z| -z.re).fold(f64::INFINITY, f64::min);
    let settle = if decay > 0.0 && decay.is_finite() { -s.recovery.forget.ln() / decay } else { 0.0 };
    let recovery = recover(&setting, &rec, s, (&curves, scale, settle), threads, progress);
    Ok(KeyStudy {
        parameters: key.names.clone(),
        values: key.values.clone(),
        tolerance_fraction: s.tolerance_fraction,
        floor,
        deltas,
        curves,
        key_tolerance,
        insensitive,
        weakest,
        recovery,
        sweep_seconds,
    })
}

/// The recovery attack on the last `window` seconds of `rec`.
fn recover(
    setting: &Setting<'_>,
    rec: &Recording,
    s: &KeySettings,
    (curves, scale, settle): (&[KeyCurve], f64, f64),
    threads: usize,
    progress: &mut dyn Progress,
) -> Recovery {
    let started = Instant::now();
    let r = &s.recovery;
    let n = rec.len();
    let w = ((r.window / rec.dt).round() as usize).clamp(2, n);
    let from = n - w;
    let burn = (r.burn_in * r.window).max(settle).min(0.9 * r.window);
    let samples = (from, from + ((burn / rec.dt) as usize).min(w - 1), n);
    let np = setting.key.len();
    let starts = recovery::starts(np, s);
    progress.begin("known-structure adversary: parameter recovery", starts.len() as u64);
    let results = crate::parallel::map_ordered(
        &starts,
        threads,
        |x0| recovery::run_start(setting, rec, samples, x0.clone(), s),
        |_| progress.advance(1),
    );
    let best = results.iter().min_by(|a, b| a.cost.total_cmp(&b.cost)).cloned().expect("at least one start");
    let scored = setting.score(&best.relative_error, rec, (0, 0, n));
    let true_cost = setting.score(&vec![0.0; np], rec, samples).innovation_energy;
    let parameter_error = best.relative_error.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let plant_error = scored.plant_error / scale;
    // The landscape along the parameter whose one-at-a-time curve crosses the tolerance first.
    let sensitive = (0..np)
        .min_by(|&a, &b| curves[a].tolerance.unwrap_or(0.0).total_cmp(&curves[b].tolerance.unwrap_or(0.0)))
        .unwrap_or(0);
    let pts = r.landscape_points.max(3);
    let axis: Vec<f64> = (0..pts).map(|k| -s.prior + 2.0 * s.prior * k as f64 / (pts - 1) as f64).collect();
    let costs = crate::parallel::map_ordered(
        &axis,
        threads,
        |&v| {
            let mut rel = vec![0.0; np];
            rel[sensitive] = v;
            setting.score(&rel, rec, samples).innovation_energy
        },
        |_| {},
    );
    Recovery {
        window: [from as f64 * rec.dt, n as f64 * rec.dt],
        burn_in: (samples.1 - from) as f64 * rec.dt,
        method: r.method,
        starts: starts.len(),
        budget: r.evaluations,
        evaluations: results.iter().map(|s| s.evaluations).sum(),
        true_cost,
        parameter_error,
        plant_error,
        parameters_recovered: parameter_error < r.parameter_tolerance,
        state_recovered: plant_error < s.tolerance_fraction,
        landscape: (setting.key.names[sensitive].clone(), axis, costs),
        best,
        seconds: started.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_log_spaced_between_its_ends() {
        let s = KeySettings { deltas: 5, delta_range: [1e-4, 1.0], ..KeySettings::default() };
        let g = grid(&s);
        let want = [1e-4, 1e-3, 1e-2, 1e-1, 1.0];
        assert!(g.iter().zip(want).all(|(a, b)| (a / b - 1.0).abs() < 1e-12), "{g:?}");
    }

    #[test]
    fn the_tolerance_is_the_last_delta_before_the_first_crossing() {
        let d = [1.0, 2.0, 3.0, 4.0];
        // Below 0.1 up to 2, above at 3 (and below again at 4, which does not count).
        assert_eq!(tolerance(&d, &[0.01, 0.05, 0.2, 0.05], 0.1), Some(2.0));
        // Above from the start: no tolerance; never above: the whole grid.
        assert_eq!(tolerance(&d, &[0.5, 0.5, 0.5, 0.5], 0.1), None);
        assert_eq!(tolerance(&d, &[0.0; 4], 0.1), Some(4.0));
        // A diverged eavesdropper (NaN or infinite error) has not unmasked anything.
        assert_eq!(tolerance(&d, &[0.01, f64::NAN, 0.0, 0.0], 0.1), Some(1.0));
        assert_eq!(tolerance(&d, &[0.01, 0.02, f64::INFINITY, 0.0], 0.1), Some(2.0));
    }
}
