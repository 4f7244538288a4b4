//! Settings of the simulator and the detector in one place: the design file's `[simulation]`
//! values and every switch of the time loop, the visibility analysis, the worst-case FDI run and
//! the detection study, each a documented field with its default. This file imports nothing
//! from the crate, so the design loader can fill it without depending on the stage.

/// A state magnitude above this ends a run as diverged (the default of
/// [`SimulationSettings::divergence_bound`]).
pub const DIVERGENCE_BOUND: f64 = 1e8;

/// Points kept in each thinned trace (the default of [`SimulationSettings::trace_points`]).
pub const TRACE_POINTS: usize = 2000;

/// Longest settling time given to the worst-case FDI run before its steady state is measured
/// (s; the default of [`WorstCaseSettings::max_settle`]).
pub const MAX_WORST_CASE_SECONDS: f64 = 600.0;

/// How the simulated receiver sees the transmitted signal (docs/method.md §7.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Receiver {
    /// The continuous design as it is: plant, mask, observer and eavesdropper integrated as one
    /// system, the received signal and the feedback evaluated at every RK4 stage. Only what
    /// arrives from outside (noise, an injection, a replayed recording) is held over a step.
    #[default]
    Exact,
    /// A continuous design run by a sampled receiver: the received signal and the commanded
    /// input held over each step (zero-order hold). The estimation error then settles at a
    /// floor that grows with the step: a sampling effect, not the design's.
    Hold,
}

impl Receiver {
    /// The design file's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::Hold => "hold",
        }
    }
}

/// Settings of the verification simulator.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationSettings {
    /// Simulated time (s; design file, default 60).
    pub t_end: f64,
    /// Fixed RK4 step (s; design file, default 1e-3).
    pub dt: f64,
    /// How the receiver sees the transmitted signal (design file, default exact).
    pub receiver: Receiver,
    /// Standard deviation of white Gaussian sensor noise (0: none; design file, default 0).
    pub noise_std: f64,
    /// Seed of the noise generator (design file, default 1).
    pub seed: u64,
    /// Monte Carlo runs per scenario when noise is on (design file, default 200).
    pub runs: usize,
    /// Target false-alarm probability per detection window when calibrating nu (design file,
    /// default 0.01).
    pub false_alarm: f64,
    /// Detector threshold nu for noise-free runs (design file, default 1e-4).
    pub threshold: f64,
    /// A state magnitude above this ends a run as diverged (default [`DIVERGENCE_BOUND`]).
    pub divergence_bound: f64,
    /// Points kept in each thinned trace (default [`TRACE_POINTS`]).
    pub trace_points: usize,
    /// The settle time is the last time the estimation error exceeds this fraction of its
    /// initial value (default 1e-3).
    pub settle_fraction: f64,
    /// The FDI visibility analysis of `T(jw)`.
    pub visibility: VisibilitySettings,
    /// The worst-case FDI run.
    pub worst_case: WorstCaseSettings,
    /// The detection study.
    pub detector: DetectorSettings,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self {
            t_end: 60.0,
            dt: 1e-3,
            receiver: Receiver::Exact,
            noise_std: 0.0,
            seed: 1,
            runs: 200,
            false_alarm: 0.01,
            threshold: 1e-4,
            divergence_bound: DIVERGENCE_BOUND,
            trace_points: TRACE_POINTS,
            settle_fraction: 1e-3,
            visibility: VisibilitySettings::default(),
            worst_case: WorstCaseSettings::default(),
            detector: DetectorSettings::default(),
        }
    }
}

/// The FDI visibility analysis: `min_w sigma_min(T(jw))` on a log grid, refined by Brent.
#[derive(Clone, Debug, PartialEq)]
pub struct VisibilitySettings {
    /// Grid points on the log scale, besides w = 0 (default 400).
    pub points: usize,
    /// The grid ends at this multiple of the largest observer pole's magnitude (at least 1;
    /// default 10).
    pub w_max_factor: f64,
    /// The grid starts at this fraction of its end (default 1e-5).
    pub w_min_fraction: f64,
    /// Tolerance of the Brent refinement in w (default 1e-10).
    pub brent_tol: f64,
    /// Steps of the Brent refinement (default 100).
    pub brent_steps: u64,
}

impl Default for VisibilitySettings {
    fn default() -> Self {
        Self { points: 400, w_max_factor: 10.0, w_min_fraction: 1e-5, brent_tol: 1e-10, brent_steps: 100 }
    }
}

/// The worst-case FDI run: long enough for every transient to die out, then the peak over the
/// last periods.
#[derive(Clone, Debug, PartialEq)]
pub struct WorstCaseSettings {
    /// Settling time in units of the slowest time constant of the loops (default 14).
    pub time_constants: f64,
    /// The slowest decay rate counted, at least (1/s, default 1e-3).
    pub min_decay: f64,
    /// Settling time at most (s, default [`MAX_WORST_CASE_SECONDS`]).
    pub max_settle: f64,
    /// Periods of the sinusoid measured after settling (default 40).
    pub periods: f64,
    /// Periods per block of the lock-in estimate, whose block-to-block spread gives its
    /// standard error (default 5: 8 blocks).
    pub block_periods: f64,
    /// The linear-regime run: the same sinusoid at this fraction of M, its lock-in amplitude
    /// divided by it, the figure the linear predictions describe (default 1e-2).
    pub linear_fraction: f64,
}

impl Default for WorstCaseSettings {
    fn default() -> Self {
        Self {
            time_constants: 14.0,
            min_decay: 1e-3,
            max_settle: MAX_WORST_CASE_SECONDS,
            periods: 40.0,
            block_periods: 5.0,
            linear_fraction: 1e-2,
        }
    }
}

/// The Monte Carlo detection study.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectorSettings {
    /// The normal quantile of the false-alarm rate's Wilson interval (default 1.96: 95 %).
    pub confidence_z: f64,
    /// At most about this many thresholds on each ROC curve (default 200).
    pub roc_points: usize,
    /// The stealthy FDI size (docs/method.md §7.8): doublings of the upper end at most, from the
    /// design's M (default 60).
    pub stealth_doublings: usize,
    /// Its bisection steps (default 32: the bracket shrinks by 2^-32, far below the back-off).
    pub stealth_bisections: usize,
    /// The size found is backed off by this fraction from the crossing, so that the recorded
    /// innovations (f32) and the simulation (f64) agree on every run's alarm: at the crossing a
    /// run's window maximum changes by about twice this fraction, far above f32's 6e-8
    /// (default 1e-5).
    pub stealth_back_off: f64,
    /// The CUSUM's bias in standard deviations of the normalised distance above its mean:
    /// `b = ny + cusum_bias_sd sqrt(2 ny)` (default 0.5; docs/method.md §7.8).
    pub cusum_bias_sd: f64,
}

impl Default for DetectorSettings {
    fn default() -> Self {
        Self {
            confidence_z: 1.96,
            roc_points: 200,
            stealth_doublings: 60,
            stealth_bisections: 32,
            stealth_back_off: 1e-5,
            cusum_bias_sd: 0.5,
        }
    }
}

/// A setting out of its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct SettingsError {
    /// The field, as a dotted path.
    pub field: &'static str,
    /// Why it is refused.
    pub reason: &'static str,
}

impl SimulationSettings {
    /// Checks every field against its range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let checks: [(bool, &'static str, &'static str); 20] = [
            (pos(self.t_end), "t_end", "must be > 0"),
            (pos(self.dt) && self.dt <= self.t_end, "dt", "must be in (0, t_end]"),
            (self.noise_std.is_finite() && self.noise_std >= 0.0, "noise_std", "must be >= 0"),
            (self.runs >= 1, "runs", "must be at least 1"),
            (pos(self.false_alarm) && self.false_alarm < 1.0, "false_alarm", "must be in (0, 1)"),
            (pos(self.threshold), "threshold", "must be > 0"),
            (pos(self.divergence_bound), "divergence_bound", "must be > 0"),
            (self.trace_points >= 2, "trace_points", "must be at least 2"),
            (pos(self.settle_fraction) && self.settle_fraction < 1.0, "settle_fraction", "must be in (0, 1)"),
            (self.visibility.points >= 2, "visibility.points", "must be at least 2"),
            (self.visibility.w_max_factor >= 1.0, "visibility.w_max_factor", "must be at least 1"),
            (
                pos(self.visibility.w_min_fraction) && self.visibility.w_min_fraction < 1.0,
                "visibility.w_min_fraction",
                "must be in (0, 1)",
            ),
            (pos(self.worst_case.time_constants) && pos(self.worst_case.min_decay), "worst_case", "must be > 0"),
            (pos(self.worst_case.max_settle) && pos(self.worst_case.periods), "worst_case", "must be > 0"),
            (
                pos(self.worst_case.block_periods) && self.worst_case.block_periods <= self.worst_case.periods,
                "worst_case.block_periods",
                "must be in (0, periods]",
            ),
            (
                pos(self.worst_case.linear_fraction) && self.worst_case.linear_fraction <= 1.0,
                "worst_case.linear_fraction",
                "must be in (0, 1]",
            ),
            (pos(self.detector.confidence_z), "detector.confidence_z", "must be > 0"),
            (self.detector.roc_points >= 2, "detector.roc_points", "must be at least 2"),
            (
                (0.0..1e-3).contains(&self.detector.stealth_back_off),
                "detector.stealth_back_off",
                "must be in [0, 1e-3)",
            ),
            (
                self.detector.cusum_bias_sd.is_finite() && self.detector.cusum_bias_sd > 0.0,
                "detector.cusum_bias_sd",
                "must be > 0",
            ),
        ];
        match checks.into_iter().find(|(ok, _, _)| !ok) {
            Some((_, field, reason)) => Err(SettingsError { field, reason }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_validate_and_a_bad_field_is_named() {
        assert_eq!(SimulationSettings::default().validate(), Ok(()));
        let s = SimulationSettings { dt: 2.0, t_end: 1.0, ..SimulationSettings::default() };
        assert_eq!(s.validate().unwrap_err().field, "dt");
        let mut s = SimulationSettings::default();
        s.detector.roc_points = 1;
        assert_eq!(s.validate().unwrap_err().field, "detector.roc_points");
    }
}
