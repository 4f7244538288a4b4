//! One trajectory of the box stage: integrate the mask from a start over its transient and its
//! measured span, and keep the block maxima of every `|xi_i|` (peaks between steps included).

use super::settings::AttractorSettings;
use super::{AttractorError, Trajectory};
use crate::numerics::ode::{Dopri5Settings, Flow, OdeStats, Step, dopri5};
use crate::system::MaskModel;

/// What one trajectory measured.
pub(crate) struct RunMaxima {
    /// `blocks[b][i]`: largest `|xi_i|` over block `b` of the measured span.
    pub blocks: Vec<Vec<f64>>,
    /// Integrator counters.
    pub steps: OdeStats,
    /// The thinned trajectory over the measured span (empty unless asked for).
    pub trajectory: Trajectory,
}

/// Largest `|y_i(theta)|` over one step, from the dense output (exact at the step ends, refined
/// by golden-section search near an interior maximum).
pub(crate) fn step_peak(step: &Step<'_>, i: usize, current: f64) -> f64 {
    const SAMPLES: usize = 8;
    let mut best = (0.0, f64::NEG_INFINITY);
    for k in 0..=SAMPLES {
        let th = k as f64 / SAMPLES as f64;
        let v = step.interpolate(i, th).abs();
        if v > best.1 {
            best = (th, v);
        }
    }
    let interior = best.0 > 0.0 && best.0 < 1.0;
    if !interior || best.1 < current {
        return best.1;
    }
    // Golden section on the bracket around the best sample.
    let h = 1.0 / SAMPLES as f64;
    let (mut a, mut b) = ((best.0 - h).max(0.0), (best.0 + h).min(1.0));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let f = |th: f64| step.interpolate(i, th).abs();
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..40 {
        if f1 > f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
    }
    best.1.max(f1).max(f2)
}

/// Integrates the mask from `start` over `transient + span` and measures the maxima of the
/// `blocks` equal blocks of the span after the transient (a step is counted in the block of its
/// end, its part before the transient left out); keeps `points` thinned samples if `points >= 2`.
pub(crate) fn run(
    mask: &MaskModel,
    settings: &AttractorSettings,
    start: &[f64],
    span: f64,
    blocks: usize,
    points: usize,
) -> Result<RunMaxima, AttractorError> {
    let n = mask.nxi();
    let t0 = settings.transient;
    let t_end = t0 + span;
    let block_len = span / blocks as f64;
    let ode = Dopri5Settings {
        rtol: settings.rtol,
        atol: settings.atol,
        // A step no longer than a block, so that every block's maximum is its own.
        h_max: settings.max_step().min(block_len),
        ..Dopri5Settings::default()
    };
    let mut maxima = vec![vec![0.0_f64; n]; blocks];
    let sample_dt = if points >= 2 { span / (points - 1) as f64 } else { f64::INFINITY };
    let mut next_sample = 0usize;
    let mut traj = Trajectory { t: Vec::with_capacity(points), xi: Vec::with_capacity(points) };
    let mut diverged = None;
    let mut y = start.to_vec();
    let bound = settings.divergence_bound;

    let steps = dopri5(
        |_, x, dx| mask.vector_field(x, dx),
        0.0,
        &mut y,
        t_end,
        &ode,
        |step| {
            let norm = step.y1.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() || norm > bound {
                diverged = Some((step.t1, norm));
                return Flow::Stop;
            }
            if step.t1 <= t0 {
                return Flow::Continue;
            }
            let h = step.t1 - step.t0;
            let th_start = if step.t0 < t0 { (t0 - step.t0) / h } else { 0.0 };
            let b = (((step.t1 - t0) / block_len).ceil() as usize).clamp(1, blocks) - 1;
            for (i, best) in maxima[b].iter_mut().enumerate() {
                let peak = if th_start > 0.0 {
                    // Rare: the step straddling the end of the transient; sample its tail.
                    (0..=16)
                        .map(|k| step.interpolate(i, th_start + (1.0 - th_start) * k as f64 / 16.0).abs())
                        .fold(0.0, f64::max)
                } else {
                    step_peak(step, i, *best)
                };
                *best = best.max(peak);
            }
            while next_sample < points {
                let ts = t0 + next_sample as f64 * sample_dt;
                if ts > step.t1 + 1e-9 * sample_dt {
                    break;
                }
                let th = ((ts - step.t0) / h).clamp(0.0, 1.0);
                traj.t.push(ts);
                traj.xi.push((0..n).map(|i| step.interpolate(i, th)).collect());
                next_sample += 1;
            }
            Flow::Continue
        },
    )?;
    if let Some((t, norm)) = diverged {
        return Err(AttractorError::Diverged { trajectory: 0, t, norm, bound });
    }
    Ok(RunMaxima { blocks: maxima, steps, trajectory: traj })
}
