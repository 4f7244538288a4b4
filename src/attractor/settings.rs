//! Settings of the attractor-box stage: the design file's `[attractor]` values and the stage's
//! own switches, each a documented field with its default. This file imports nothing from the
//! crate, so the design loader can fill it without depending on the stage.

/// Relative distance of the estimated upper bound above the measured maxima beyond which the
/// estimate is reported as loose (the default of [`AttractorSettings::gap_warning`]).
pub const GAP_WARNING: f64 = 0.25;

/// Number of points of the thinned trajectory returned for plots (the default of
/// [`AttractorSettings::trajectory_points`]).
pub const TRAJECTORY_POINTS: usize = 4000;

/// Settings of the attractor-box stage.
#[derive(Clone, Debug, PartialEq)]
pub struct AttractorSettings {
    /// Time discarded before measuring the box (s; design file, default 100).
    pub transient: f64,
    /// Time over which the box is measured (s; design file, default 2000).
    pub horizon: f64,
    /// Relative inflation of the measured box (0.05 = 5 %; design file). `None` (the default)
    /// takes each coordinate's from the extreme-value estimate: the box is the estimated upper
    /// bound wherever that lies above the measured maximum.
    pub margin: Option<f64>,
    /// Independent trajectories the horizon is shared among (default 16), run in parallel: each
    /// starts from `xi0` moved by a seeded relative offset of `start_offset`, runs its own
    /// transient and then `horizon / trajectories` s. The first starts from `xi0` itself.
    pub trajectories: usize,
    /// Relative size of the start offsets, per coordinate of `max(|xi0|_inf, 1)` (default 1e-3).
    pub start_offset: f64,
    /// Seed of the start offsets (default 1).
    pub seed: u64,
    /// Worker threads for the trajectories (default: the cores available; the result does not
    /// depend on it).
    pub threads: usize,
    /// Blocks each trajectory's measured part is cut into; the block maxima feed the
    /// extreme-value fit (default 16).
    pub blocks_per_trajectory: usize,
    /// Where the end points are not bounded by the data, the estimate is the level a run this
    /// many times the horizon exceeds with probability `exceedance` (default 100).
    pub extrapolation: f64,
    /// The report checks the estimate against a run this many times the horizon (default 100).
    pub check_factor: f64,
    /// One minus the confidence of the estimated upper bound, per coordinate (default 1e-3).
    pub exceedance: f64,
    /// Largest block maxima the tail fit uses (default 40).
    pub tail_points: usize,
    /// Relative tolerance of the integrator (design file, default 1e-9).
    pub rtol: f64,
    /// Absolute tolerance of the integrator (design file, default 1e-9).
    pub atol: f64,
    /// A state norm above this means the mask diverges (design file, default 1e6).
    pub divergence_bound: f64,
    /// The integrator's step is at most this fraction of the horizon (default 1e-2) ...
    pub max_step_fraction: f64,
    /// ... but never capped below this (s, default 1e-6).
    pub max_step_floor: f64,
    /// Relative distance of the estimated upper bound above the measured maxima beyond which the
    /// estimate is reported as loose, not converged (default [`GAP_WARNING`]).
    pub gap_warning: f64,
    /// Points of the thinned trajectory kept for plots (default [`TRAJECTORY_POINTS`]).
    pub trajectory_points: usize,
    /// Blocks the horizon is cut into for the Lyapunov exponent's standard error (default 20).
    pub lyapunov_blocks: usize,
    /// Relative and absolute tolerance of the state-and-tangent integration (default 1e-6: the
    /// exponent needs two or three digits, not the box's nine).
    pub lyapunov_rtol: f64,
    /// Standard errors on each side of the exponent that a verdict must clear (default 3).
    pub lyapunov_confidence: f64,
    /// E-foldings of separation over the horizon, `lambda T`, that the exponent's confidence
    /// bound must reach for "chaotic" (or fall below, negated, for "settles"; default 20).
    pub min_lyapunov_times: f64,
    /// Box crossings (path length over the box diameter) below which an undecided exponent is
    /// read as a horizon too short rather than a regular orbit (default 20).
    pub min_crossings: f64,
}

impl Default for AttractorSettings {
    fn default() -> Self {
        Self {
            transient: 100.0,
            horizon: 2000.0,
            margin: None,
            trajectories: 16,
            start_offset: 1e-3,
            seed: 1,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            blocks_per_trajectory: 16,
            extrapolation: 100.0,
            check_factor: 100.0,
            exceedance: 1e-3,
            tail_points: 40,
            rtol: 1e-9,
            atol: 1e-9,
            divergence_bound: 1e6,
            max_step_fraction: 1e-2,
            max_step_floor: 1e-6,
            gap_warning: GAP_WARNING,
            trajectory_points: TRAJECTORY_POINTS,
            lyapunov_blocks: 20,
            lyapunov_rtol: 1e-6,
            lyapunov_confidence: 3.0,
            min_lyapunov_times: 20.0,
            min_crossings: 20.0,
        }
    }
}

impl AttractorSettings {
    /// The integrator's largest step (s): `max(max_step_fraction * horizon, max_step_floor)`.
    pub fn max_step(&self) -> f64 {
        (self.horizon * self.max_step_fraction).max(self.max_step_floor)
    }

    /// The measured time of one trajectory (s): `horizon / trajectories`.
    pub fn trajectory_horizon(&self) -> f64 {
        self.horizon / self.trajectories.max(1) as f64
    }

    /// The time the box stage integrates in all (s): every trajectory's transient and the
    /// horizon, `trajectories * transient + horizon`.
    pub fn total_span(&self) -> f64 {
        self.trajectories.max(1) as f64 * self.transient + self.horizon
    }
}

impl AttractorSettings {
    /// Checks every field against its range; the error names the field.
    pub fn validate(&self) -> Result<(), &'static str> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let checks: [(bool, &'static str); 21] = [
            (self.transient.is_finite() && self.transient >= 0.0, "transient"),
            (pos(self.horizon), "horizon"),
            (self.margin.is_none_or(|m| m.is_finite() && m >= 0.0), "margin"),
            (self.trajectories >= 1, "trajectories"),
            (self.start_offset.is_finite() && self.start_offset >= 0.0, "start_offset"),
            (
                self.blocks_per_trajectory >= 1 && self.trajectories * self.blocks_per_trajectory >= 2,
                "blocks_per_trajectory",
            ),
            (pos(self.extrapolation) && self.extrapolation >= 1.0, "extrapolation"),
            (pos(self.check_factor), "check_factor"),
            ((1e-3..0.5).contains(&self.exceedance), "exceedance"),
            (self.tail_points >= 3, "tail_points"),
            (pos(self.rtol) && pos(self.atol), "rtol"),
            (pos(self.divergence_bound), "divergence_bound"),
            (pos(self.max_step_fraction) && self.max_step_fraction <= 1.0, "max_step_fraction"),
            (pos(self.max_step_floor), "max_step_floor"),
            (pos(self.gap_warning), "gap_warning"),
            (self.trajectory_points >= 2, "trajectory_points"),
            (self.lyapunov_blocks >= 2, "lyapunov_blocks"),
            (pos(self.lyapunov_rtol), "lyapunov_rtol"),
            (self.lyapunov_confidence.is_finite() && self.lyapunov_confidence >= 0.0, "lyapunov_confidence"),
            (pos(self.min_lyapunov_times), "min_lyapunov_times"),
            (self.min_crossings.is_finite() && self.min_crossings >= 0.0, "min_crossings"),
        ];
        checks.into_iter().find(|(ok, _)| !ok).map_or(Ok(()), |(_, f)| Err(f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_validate_and_a_bad_field_is_named() {
        assert_eq!(AttractorSettings::default().validate(), Ok(()));
        let s = AttractorSettings { trajectory_points: 1, ..AttractorSettings::default() };
        assert_eq!(s.validate(), Err("trajectory_points"));
    }
}
