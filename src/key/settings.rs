//! Settings of the known-structure adversary (docs/method.md §11): which mask parameters are the
//! key, the key-sensitivity sweep and the parameter-recovery attack, each a documented field
//! with its default. This file imports nothing from the crate.

/// Which mask parameters are secret.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Secret {
    /// Every non-zero entry of `Phi` and `Lambda` and every coefficient of `phi`, in the
    /// observer's (scaled) coordinates, so that the scaling's `beta` is part of the key.
    All,
    /// The named parameters and groups (`"Phi"`, `"Lambda"`, `"phi"`, or one parameter such as
    /// `"Phi(1,3)"` or `"phi(3):xi2^2"`).
    Named(Vec<String>),
}

/// The key-sensitivity sweep and the recovery attack.
#[derive(Clone, Debug, PartialEq)]
pub struct KeySettings {
    /// Whether the design asks for the study (`[key]` present).
    pub enabled: bool,
    /// The secret parameters (design file `secret`, default all).
    pub secret: Secret,
    /// Half-width of each parameter's prior range, relative to its true value (default 0.5).
    pub prior: f64,
    /// The eavesdropper has unmasked the data when its plant-state RMS error is below this
    /// fraction of the plant state's RMS (default 0.1).
    pub tolerance_fraction: f64,
    /// Relative errors on the sweep's log grid (default 20).
    pub deltas: usize,
    /// Smallest and largest relative error of the grid (default 1e-6 and 0.5).
    pub delta_range: [f64; 2],
    /// Random all-parameter directions besides the one-at-a-time ones (default 8).
    pub directions: usize,
    /// Seed of the random directions and of the recovery's starts (default 1).
    pub seed: u64,
    /// The recovery attack.
    pub recovery: RecoverySettings,
}

impl Default for KeySettings {
    fn default() -> Self {
        Self {
            enabled: false,
            secret: Secret::All,
            prior: 0.5,
            tolerance_fraction: 0.1,
            deltas: 20,
            delta_range: [1e-6, 0.5],
            directions: 8,
            seed: 1,
            recovery: RecoverySettings::default(),
        }
    }
}

/// The recovery attack's minimiser (both argmin's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Derivative-free simplex search.
    NelderMead,
    /// Limited-memory BFGS with a More-Thuente line search on central-difference gradients.
    Lbfgs,
}

impl Method {
    /// Its name in the design file and in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::NelderMead => "nelder-mead",
            Self::Lbfgs => "lbfgs",
        }
    }
}

/// The parameter-recovery attack: a minimiser of the innovation energy from seeded starts.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoverySettings {
    /// Intercepted seconds of `ybar` and `u`, the end of the simulated run (default 20).
    pub window: f64,
    /// Multi-starts, drawn uniformly in the prior box (default 32).
    pub starts: usize,
    /// Cost evaluations allowed per start (default 2000).
    pub evaluations: usize,
    /// Leading fraction of the window left out of the innovation energy while the attacker's
    /// observer forgets its zero initial state (default 0.25); at least the time the slowest
    /// observer pole takes to decay by `forget` (the attacker knows the gain), at most 0.9.
    pub burn_in: f64,
    /// Factor by which the slowest observer pole must have forgotten the zero start before the
    /// energy is scored (default 1e-3; smaller is a longer burn-in).
    pub forget: f64,
    /// Parameters count as recovered when every relative error is below this (default 1e-2).
    pub parameter_tolerance: f64,
    /// Points of the innovation-energy landscape along the most sensitive parameter (default 41).
    pub landscape_points: usize,
    /// The minimiser (design file `method`, default Nelder-Mead).
    pub method: Method,
    /// L-BFGS: central-difference step as a fraction of the prior half-width (default 1e-4).
    pub gradient_step: f64,
    /// L-BFGS: correction pairs kept (default 7).
    pub lbfgs_memory: usize,
}

impl Default for RecoverySettings {
    fn default() -> Self {
        Self {
            window: 20.0,
            starts: 32,
            evaluations: 2000,
            burn_in: 0.25,
            forget: 1e-3,
            parameter_tolerance: 1e-2,
            landscape_points: 41,
            method: Method::NelderMead,
            gradient_step: 1e-4,
            lbfgs_memory: 7,
        }
    }
}
