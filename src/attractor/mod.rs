//! Stage 1: the attractor box `sigma_i = max |xi_i|` over the mask's trajectory after a
//! transient (paper eq. (5)), measured on the dense output so that peaks between steps count.

pub mod lyapunov;
pub mod settings;

pub use lyapunov::{LyapunovEstimate, MaskDynamics, largest_lyapunov};
pub use settings::{AttractorSettings, CONVERGENCE_WARNING, TRAJECTORY_POINTS};

use crate::numerics::ode::{Dopri5Settings, Flow, OdeError, OdeStats, Step, dopri5};
use crate::system::MaskModel;
use serde::Serialize;
use std::time::Instant;

/// Why no box could be measured.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AttractorError {
    /// The trajectory left every reasonable bound: the mask is not bounded from xi0.
    #[error(
        "the mask diverges from xi0: |xi| = {norm:.3e} exceeds the divergence bound {bound:.1e} at t = {t:.3} s; the mask is not bounded from that initial state, so no box, Lipschitz constant or gain can be computed"
    )]
    Diverged {
        /// Time of detection (s).
        t: f64,
        /// State norm at detection.
        norm: f64,
        /// The bound that was exceeded.
        bound: f64,
    },
    /// A coordinate never moved: the box has zero width there.
    #[error(
        "the attractor box has zero width in {state} (it stays at 0 from xi0): the mask is not chaotic from that initial state; choose another xi0"
    )]
    ZeroBox {
        /// Name of the state.
        state: String,
    },
    /// The integrator failed.
    #[error("integration of the mask failed: {0}")]
    Integration(#[from] OdeError),
}

/// A uniformly sampled trajectory for plots.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Trajectory {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// States at the sample times, one vector per time.
    pub xi: Vec<Vec<f64>>,
}

/// The measured box with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AttractorBox {
    /// Half-widths the observer clips to: the measured maxima inflated by `margin`.
    pub sigma: Vec<f64>,
    /// Measured maxima of `|xi_i|` over the horizon.
    pub sigma_measured: Vec<f64>,
    /// Maxima over the first half of the horizon only.
    pub sigma_first_half: Vec<f64>,
    /// Largest relative change `(sigma - sigma_first_half) / sigma` over the coordinates.
    pub convergence: f64,
    /// True when `convergence <= settings.convergence_warning`.
    pub converged: bool,
    /// Relative inflation applied.
    pub margin: f64,
    /// Integrator counters.
    pub steps: OdeStats,
    /// Thinned trajectory over the horizon (for plots; not written to JSON).
    #[serde(skip)]
    pub trajectory: Trajectory,
    /// Human-readable warnings (e.g. horizon too short).
    pub warnings: Vec<String>,
    /// The largest Lyapunov exponent along the same trajectory, and whether the mask is shown
    /// chaotic over the horizon (the box is evidence of the attractor only then).
    pub lyapunov: LyapunovEstimate,
    /// Wall time of the stage (s).
    pub seconds: f64,
}

/// Largest `|y_i(theta)|` over one step, from the dense output (exact at the step ends, refined
/// by golden-section search near an interior maximum).
fn step_peak(step: &Step<'_>, i: usize, current: f64) -> f64 {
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

/// Integrates the mask from `xi0` over `transient + horizon`, discards the transient and
/// measures the box, with the largest Lyapunov exponent along the same trajectory (integrated
/// beside it, on another thread). `names` are the state names used in messages.
pub fn attractor_box(
    mask: &MaskModel,
    settings: &AttractorSettings,
    names: &[String],
) -> Result<AttractorBox, AttractorError> {
    let started = Instant::now();
    let (measured, lyapunov) = std::thread::scope(|scope| {
        let lyapunov = scope.spawn(|| largest_lyapunov(mask, settings));
        let measured = measure(mask, settings);
        (measured, lyapunov.join().expect("the Lyapunov worker does not panic"))
    });
    let Measured { sigma, sigma_half, steps, trajectory } = measured?;
    if let Some(i) = sigma.iter().position(|&s| s == 0.0) {
        return Err(AttractorError::ZeroBox { state: names.get(i).cloned().unwrap_or_else(|| format!("xi{}", i + 1)) });
    }
    let convergence = sigma.iter().zip(&sigma_half).map(|(s, h)| (s - h) / s).fold(0.0, f64::max);
    let converged = convergence <= settings.convergence_warning;
    let mut warnings = Vec::new();
    if !converged {
        warnings.push(format!(
            "attractor.horizon may be too short: sigma grew by {:.2} % in the second half of the horizon (threshold {:.0} %); lengthen the horizon or add a margin",
            100.0 * convergence,
            100.0 * settings.convergence_warning
        ));
    }
    let inflated = sigma.iter().map(|s| s * (1.0 + settings.margin)).collect();
    Ok(AttractorBox {
        sigma: inflated,
        sigma_measured: sigma,
        sigma_first_half: sigma_half,
        convergence,
        converged,
        margin: settings.margin,
        steps,
        trajectory,
        warnings,
        lyapunov: lyapunov?,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The box's raw measurements over the horizon.
struct Measured {
    sigma: Vec<f64>,
    sigma_half: Vec<f64>,
    steps: OdeStats,
    trajectory: Trajectory,
}

/// Integrates the mask and measures the maxima (full horizon and first half) and the thinned
/// trajectory.
fn measure(mask: &MaskModel, settings: &AttractorSettings) -> Result<Measured, AttractorError> {
    let n = mask.nxi();
    let t0 = settings.transient;
    let t_end = settings.transient + settings.horizon;
    let t_half = t0 + 0.5 * settings.horizon;
    let ode = Dopri5Settings {
        rtol: settings.rtol,
        atol: settings.atol,
        h_max: settings.max_step(),
        ..Dopri5Settings::default()
    };
    let mut sigma = vec![0.0_f64; n];
    let mut sigma_half = vec![0.0_f64; n];
    let points = settings.trajectory_points;
    let sample_dt = settings.horizon / (points - 1) as f64;
    let mut next_sample = 0usize;
    let mut traj = Trajectory { t: Vec::with_capacity(points), xi: Vec::with_capacity(points) };
    let mut diverged = None;
    let mut y = mask.xi0.clone();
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
            // Only the part of the step after the transient counts.
            let h = step.t1 - step.t0;
            let th_start = if step.t0 < t0 { (t0 - step.t0) / h } else { 0.0 };
            for i in 0..n {
                let peak = if th_start > 0.0 {
                    // Rare: the step straddling the end of the transient; sample its tail.
                    (0..=16)
                        .map(|k| step.interpolate(i, th_start + (1.0 - th_start) * k as f64 / 16.0).abs())
                        .fold(0.0, f64::max)
                } else {
                    step_peak(step, i, sigma[i])
                };
                sigma[i] = sigma[i].max(peak);
                if step.t1 <= t_half {
                    sigma_half[i] = sigma_half[i].max(peak);
                } else if step.t0 < t_half {
                    let th_h = (t_half - step.t0) / h;
                    let v = (0..=8).map(|k| step.interpolate(i, th_h * k as f64 / 8.0).abs()).fold(0.0, f64::max);
                    sigma_half[i] = sigma_half[i].max(v);
                }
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
        return Err(AttractorError::Diverged { t, norm, bound });
    }
    Ok(Measured { sigma, sigma_half, steps, trajectory: traj })
}

impl AttractorBox {
    /// The box in scaled coordinates `xi' = S xi`: `sigma' = S sigma` (every figure scaled,
    /// the evidence kept).
    pub fn scaled(&self, s: &[f64]) -> Self {
        let sc = |v: &[f64]| v.iter().zip(s).map(|(a, b)| a * b).collect::<Vec<_>>();
        Self {
            sigma: sc(&self.sigma),
            sigma_measured: sc(&self.sigma_measured),
            sigma_first_half: sc(&self.sigma_first_half),
            trajectory: Trajectory {
                t: self.trajectory.t.clone(),
                xi: self.trajectory.xi.iter().map(|x| sc(x)).collect(),
            },
            ..self.clone()
        }
    }
}
