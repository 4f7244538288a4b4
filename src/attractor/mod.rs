//! Stage 1: the attractor box `sigma_i = max |xi_i|` over the mask's trajectories after a
//! transient (paper eq. (5)), measured on the dense output so that peaks between steps count,
//! with an extreme-value estimate of how far a much longer run would reach (docs/method.md §10).

pub mod lyapunov;
mod run;
pub mod settings;

pub use lyapunov::{LyapunovEstimate, MaskDynamics, largest_lyapunov};
pub use settings::{AttractorSettings, GAP_WARNING, TRAJECTORY_POINTS};

use crate::numerics::evt::{TailFit, tail_fit};
use crate::numerics::ode::{OdeError, OdeStats};
use crate::system::MaskModel;
use crate::text::Number;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;

/// Why no box could be measured.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AttractorError {
    /// The trajectory left every reasonable bound: the mask is not bounded from xi0.
    #[error(
        "mask.xi0: the mask diverges from xi0{}: |xi| = {norm:.3e} exceeds the divergence bound {bound:.1e} at t = {t:.3} s; the mask is not bounded from that initial state, so no box, Lipschitz constant or gain can be computed", if *.trajectory == 0 { String::new() } else { format!(" moved by attractor.start_offset (trajectory {} of the box estimate)", trajectory + 1) }
    )]
    Diverged {
        /// The trajectory that diverged (0: the one from `xi0` itself).
        trajectory: usize,
        /// Time of detection (s).
        t: f64,
        /// State norm at detection.
        norm: f64,
        /// The bound that was exceeded.
        bound: f64,
    },
    /// A coordinate never moved: the box has zero width there.
    #[error(
        "mask.xi0: the attractor box has zero width in {state} (it stays at 0 from xi0): the mask is not chaotic from that initial state; choose another xi0"
    )]
    ZeroBox {
        /// Name of the state.
        state: String,
    },
    /// A setting of the stage is out of its range (library callers; the design loader checks
    /// the design file's).
    #[error("attractor setting {0} is out of its range")]
    Setting(&'static str),
    /// The integrator failed.
    #[error("mask.phi: integration of the mask failed: {0} (its field is too stiff there, or not finite)")]
    Integration(OdeError),
}

impl AttractorError {
    /// Whether the design's input is what is wrong (exit 2): the mask diverges from `xi0`, stays
    /// at 0 in a coordinate, or its field cannot be integrated (too stiff, not finite, more
    /// steps than the horizon allows). A setting out of range is a library caller's error.
    pub fn is_input(&self) -> bool {
        !matches!(self, Self::Setting(_))
    }
}

/// The message carries the cause's text, so the cause is not also exposed as `source` (an error
/// chain would print it twice).
impl From<OdeError> for AttractorError {
    fn from(e: OdeError) -> Self {
        Self::Integration(e)
    }
}

/// A uniformly sampled trajectory for plots.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Trajectory {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// States at the sample times, one vector per time.
    pub xi: Vec<Vec<f64>>,
}

/// The extreme-value estimate of the box: per coordinate, from the largest block maxima, the
/// one-sided upper confidence limit (level `1 - exceedance`) of the coordinate's end point on
/// the attractor, or where the data do not bound it, the level that a run `extrapolation` times
/// the horizon exceeds with probability `exceedance` under an exponential tail.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxEstimate {
    /// Estimated upper bounds of `|xi_i|`, never below the measured maxima.
    pub upper: Vec<f64>,
    /// The tail fit of each coordinate's largest block maxima.
    pub fits: Vec<TailFit>,
    /// `block_maxima[i]`: coordinate `i`'s block maxima, trajectory by trajectory (not in JSON).
    #[serde(skip)]
    pub block_maxima: Vec<Vec<f64>>,
    /// Length of one block (s).
    pub block_length: f64,
    /// The run the bound is for, in horizons.
    pub extrapolation: f64,
    /// Probability of exceeding the bound in a coordinate (one minus the confidence).
    pub exceedance: f64,
}

/// Where the margin applied to the measured box comes from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MarginSource {
    /// The extreme-value estimate (no `margin` in the design file).
    Estimate,
    /// The design file's `attractor.margin`.
    Design,
}

/// The measured box with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AttractorBox {
    /// Half-widths the observer clips to: the measured maxima inflated by the margin used.
    pub sigma: Vec<f64>,
    /// Measured maxima of `|xi_i|` over every trajectory.
    pub sigma_measured: Vec<f64>,
    /// `trajectory_maxima[k][i]`: the maximum of `|xi_i|` over trajectory `k` alone.
    pub trajectory_maxima: Vec<Vec<f64>>,
    /// The extreme-value estimate of the box over a much longer run.
    pub estimate: BoxEstimate,
    /// Largest relative gap `upper_i / measured_i - 1` of the estimate over the measured box.
    pub bound_gap: f64,
    /// Largest relative spread `(max_k - min_k) / max_k` of the trajectories' own maxima.
    pub disagreement: f64,
    /// True when `bound_gap <= settings.gap_warning` (the estimate pins the box down).
    pub converged: bool,
    /// The relative inflation applied to each coordinate, `sigma_i / measured_i - 1`.
    pub margin: Vec<f64>,
    /// Where the margin comes from.
    pub margin_source: MarginSource,
    /// Integrator counters, summed over the trajectories.
    pub steps: OdeStats,
    /// Number of trajectories.
    pub trajectories: usize,
    /// Measured time of each trajectory (s).
    pub trajectory_horizon: f64,
    /// Thinned first trajectory, the one from `xi0` (for plots; not written to JSON).
    #[serde(skip)]
    pub trajectory: Trajectory,
    /// Human-readable warnings (e.g. horizon too short).
    pub warnings: Vec<String>,
    /// The largest Lyapunov exponent along the trajectory from `xi0` over the whole horizon,
    /// and whether the mask is shown chaotic (the box is evidence of the attractor only then).
    pub lyapunov: LyapunovEstimate,
    /// Wall time of the stage (s).
    pub seconds: f64,
}

/// The starts of the box's trajectories: `xi0` itself, then `xi0` moved by seeded offsets of
/// relative size `start_offset` (uniform in each coordinate, scale `max(|xi0|_inf, 1)`).
pub fn trajectory_starts(xi0: &[f64], settings: &AttractorSettings) -> Vec<Vec<f64>> {
    let scale = settings.start_offset * xi0.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    (0..settings.trajectories.max(1))
        .map(|k| {
            let offset = |rng: &mut ChaCha8Rng| if k == 0 { 0.0 } else { scale * rng.random_range(-1.0..=1.0) };
            xi0.iter().map(|v| v + offset(&mut rng)).collect()
        })
        .collect()
}

/// Integrates the mask from [`trajectory_starts`] (in parallel over `settings.threads`), each over the
/// transient and `horizon / trajectories`, measures the box and fits the extreme-value
/// estimate; the largest Lyapunov exponent is computed beside it along the trajectory from
/// `xi0`. `names` are the state names used in messages.
pub fn attractor_box(
    mask: &MaskModel,
    settings: &AttractorSettings,
    names: &[String],
) -> Result<AttractorBox, AttractorError> {
    let started = Instant::now();
    settings.validate().map_err(AttractorError::Setting)?;
    let starts = trajectory_starts(&mask.xi0, settings);
    let span = settings.trajectory_horizon();
    let blocks = settings.blocks_per_trajectory;
    let (runs, lyapunov) = std::thread::scope(|scope| {
        let lyapunov = scope.spawn(|| largest_lyapunov(mask, settings));
        let runs = run_all(mask, settings, &starts, span, blocks, settings.trajectory_points);
        (runs, lyapunov.join().expect("the Lyapunov worker does not panic"))
    });
    let runs = runs?;
    let n = mask.nxi();
    let trajectory_maxima: Vec<Vec<f64>> =
        runs.iter().map(|r| (0..n).map(|i| r.blocks.iter().map(|b| b[i]).fold(0.0, f64::max)).collect()).collect();
    let sigma: Vec<f64> = (0..n).map(|i| trajectory_maxima.iter().map(|m| m[i]).fold(0.0, f64::max)).collect();
    // The sensor's mask starts at xi0 itself: a coordinate that stays at 0 from there (an
    // equilibrium) has no box, whatever the offset starts do.
    if let Some(i) = trajectory_maxima[0].iter().position(|&s| s == 0.0) {
        return Err(AttractorError::ZeroBox { state: names.get(i).cloned().unwrap_or_else(|| format!("xi{}", i + 1)) });
    }
    let estimate = estimate(&runs, &sigma, settings, span / blocks as f64);
    let bound_gap = estimate.upper.iter().zip(&sigma).map(|(u, s)| u / s - 1.0).fold(0.0, f64::max);
    let disagreement = (0..n)
        .map(|i| {
            let (lo, hi) =
                trajectory_maxima.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), m| (lo.min(m[i]), hi.max(m[i])));
            (hi - lo) / hi
        })
        .fold(0.0, f64::max);
    let converged = bound_gap <= settings.gap_warning;
    let (inflated, margin_source): (Vec<f64>, _) = match settings.margin {
        Some(m) => (sigma.iter().map(|s| s * (1.0 + m)).collect(), MarginSource::Design),
        None => (estimate.upper.clone(), MarginSource::Estimate),
    };
    let mut warnings = Vec::new();
    let maxima = starts.len() * blocks;
    if 4 * settings.tail_points > maxima {
        warnings.push(format!(
            "the tail fit uses the {} largest of only {maxima} block maxima, more than a quarter: it is hardly a tail fit; use more attractor.trajectories or the default",
            settings.tail_points.min(maxima)
        ));
    }
    if !converged {
        warnings.push(format!(
            "the box's estimated upper bound lies up to {:.2} % above the measured maxima (threshold {:.0} %): the data leave the box's end points loose{}; a longer attractor.horizon tightens the estimate",
            Number::of(100.0 * bound_gap),
            Number::of(100.0 * settings.gap_warning),
            if settings.margin.is_none() { " and the box used is correspondingly conservative" } else { "" }
        ));
    }
    if margin_source == MarginSource::Design {
        if let Some(i) = (0..n).find(|&i| inflated[i] < estimate.upper[i]) {
            warnings.push(format!(
                "attractor.margin = {} leaves the box below the extreme-value estimate in {} ({:.6} < {:.6}); the Lipschitz bound then rests on a box that a longer run is expected to exceed; remove the key to use the estimate",
                Number::of(settings.margin.unwrap_or(0.0)),
                names.get(i).map_or("a coordinate", |s| s.as_str()),
                Number::of(inflated[i]),
                Number::of(estimate.upper[i])
            ));
        }
    }
    let margin = inflated.iter().zip(&sigma).map(|(a, s)| a / s - 1.0).collect();
    let mut steps = OdeStats::default();
    for r in &runs {
        steps.accepted += r.steps.accepted;
        steps.rejected += r.steps.rejected;
        steps.evaluations += r.steps.evaluations;
        steps.t_final = steps.t_final.max(r.steps.t_final);
    }
    let trajectory = runs.into_iter().next().map(|r| r.trajectory).unwrap_or(Trajectory { t: vec![], xi: vec![] });
    Ok(AttractorBox {
        sigma: inflated,
        sigma_measured: sigma,
        trajectory_maxima,
        estimate,
        bound_gap,
        disagreement,
        converged,
        margin,
        margin_source,
        steps,
        trajectories: starts.len(),
        trajectory_horizon: span,
        trajectory,
        warnings,
        lyapunov: lyapunov?,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Every start run over `span` s after its transient (in parallel over `settings.threads`, in
/// the starts' order), the first keeping `points` thinned samples; a divergence names its
/// trajectory.
fn run_all(
    mask: &MaskModel,
    settings: &AttractorSettings,
    starts: &[Vec<f64>],
    span: f64,
    blocks: usize,
    points: usize,
) -> Result<Vec<run::RunMaxima>, AttractorError> {
    let indexed: Vec<(usize, &Vec<f64>)> = starts.iter().enumerate().collect();
    let one = |&(k, start): &(usize, &Vec<f64>)| {
        run::run(mask, settings, start, span, blocks, if k == 0 { points } else { 0 }).map_err(|e| match e {
            AttractorError::Diverged { t, norm, bound, .. } => {
                AttractorError::Diverged { trajectory: k, t, norm, bound }
            }
            e => e,
        })
    };
    crate::parallel::map_ordered(&indexed, settings.threads, one, |_| ()).into_iter().collect()
}

/// The extreme-value estimate from every trajectory's block maxima (docs/method.md §10).
fn estimate(runs: &[run::RunMaxima], sigma: &[f64], settings: &AttractorSettings, block_length: f64) -> BoxEstimate {
    let block_maxima: Vec<Vec<f64>> =
        (0..sigma.len()).map(|i| runs.iter().flat_map(|r| r.blocks.iter().map(move |b| b[i])).collect()).collect();
    let fits: Vec<TailFit> = block_maxima
        .iter()
        .map(|x| tail_fit(x, settings.tail_points, settings.extrapolation, settings.exceedance))
        .collect();
    let upper = fits.iter().zip(sigma).map(|(f, &s)| f.upper.max(s)).collect();
    BoxEstimate {
        upper,
        fits,
        block_maxima,
        block_length,
        extrapolation: settings.extrapolation,
        exceedance: settings.exceedance,
    }
}

/// The box estimate against a run `factor` times the horizon from the same starts: the check
/// the report shows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LongRunCheck {
    /// The longer run's length, in horizons.
    pub factor: f64,
    /// The maxima of `|xi_i|` over the longer run.
    pub sigma_long: Vec<f64>,
    /// Coordinates where the longer run exceeds the box's estimated upper bound.
    pub exceeds_estimate: Vec<usize>,
    /// Coordinates where the longer run exceeds the box used (the box's `sigma`).
    pub exceeds_box: Vec<usize>,
    /// Wall time of the longer run (s).
    pub seconds: f64,
}

/// Runs the mask `factor` times the horizon, shared among the same starts as the box (each runs
/// its transient and `factor * horizon / trajectories`, in parallel over `settings.threads`),
/// and compares its maxima with the box `b` and its estimate.
pub fn long_run_check(
    mask: &MaskModel,
    settings: &AttractorSettings,
    b: &AttractorBox,
    factor: f64,
) -> Result<LongRunCheck, AttractorError> {
    let started = Instant::now();
    let starts = trajectory_starts(&mask.xi0, settings);
    let span = factor * settings.trajectory_horizon();
    let runs = run_all(mask, settings, &starts, span, 1, 0)?;
    let mut sigma_long = vec![0.0_f64; mask.nxi()];
    for r in runs {
        for (s, v) in sigma_long.iter_mut().zip(&r.blocks[0]) {
            *s = s.max(*v);
        }
    }
    let over = |limit: &[f64]| (0..sigma_long.len()).filter(|&i| sigma_long[i] > limit[i]).collect();
    Ok(LongRunCheck {
        factor,
        exceeds_estimate: over(&b.estimate.upper),
        exceeds_box: over(&b.sigma),
        sigma_long,
        seconds: started.elapsed().as_secs_f64(),
    })
}

impl AttractorBox {
    /// The box in scaled coordinates `xi' = S xi`: `sigma' = S sigma` (every figure scaled,
    /// the evidence kept).
    pub fn scaled(&self, s: &[f64]) -> Self {
        let sc = |v: &[f64]| v.iter().zip(s).map(|(a, b)| a * b).collect::<Vec<_>>();
        Self {
            sigma: sc(&self.sigma),
            sigma_measured: sc(&self.sigma_measured),
            trajectory_maxima: self.trajectory_maxima.iter().map(|m| sc(m)).collect(),
            estimate: BoxEstimate {
                upper: sc(&self.estimate.upper),
                fits: self.estimate.fits.iter().zip(s).map(|(f, &k)| f.scaled(k.abs())).collect(),
                block_maxima: self
                    .estimate
                    .block_maxima
                    .iter()
                    .zip(s)
                    .map(|(m, k)| m.iter().map(|v| v * k.abs()).collect())
                    .collect(),
                ..self.estimate.clone()
            },
            trajectory: Trajectory {
                t: self.trajectory.t.clone(),
                xi: self.trajectory.xi.iter().map(|x| sc(x)).collect(),
            },
            ..self.clone()
        }
    }
}
