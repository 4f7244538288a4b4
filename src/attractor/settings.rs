//! Settings of the attractor-box stage: the design file's `[attractor]` values and the stage's
//! own switches, each a documented field with its default. This file imports nothing from the
//! crate, so the design loader can fill it without depending on the stage.

/// Relative change of sigma between the first half of the horizon and the whole above which
/// the horizon is reported as too short (the default of
/// [`AttractorSettings::convergence_warning`]).
pub const CONVERGENCE_WARNING: f64 = 1e-2;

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
    /// Relative inflation of the measured box (0.05 = 5 %; design file, default 0).
    pub margin: f64,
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
    /// First-half-versus-whole relative change above which the box is reported as not converged
    /// (default [`CONVERGENCE_WARNING`]).
    pub convergence_warning: f64,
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
            margin: 0.0,
            rtol: 1e-9,
            atol: 1e-9,
            divergence_bound: 1e6,
            max_step_fraction: 1e-2,
            max_step_floor: 1e-6,
            convergence_warning: CONVERGENCE_WARNING,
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
}

impl AttractorSettings {
    /// Checks every field against its range; the error names the field.
    pub fn validate(&self) -> Result<(), &'static str> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let checks: [(bool, &'static str); 14] = [
            (self.transient.is_finite() && self.transient >= 0.0, "transient"),
            (pos(self.horizon), "horizon"),
            (self.margin.is_finite() && self.margin >= 0.0, "margin"),
            (pos(self.rtol) && pos(self.atol), "rtol"),
            (pos(self.divergence_bound), "divergence_bound"),
            (pos(self.max_step_fraction) && self.max_step_fraction <= 1.0, "max_step_fraction"),
            (pos(self.max_step_floor), "max_step_floor"),
            (pos(self.convergence_warning), "convergence_warning"),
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
