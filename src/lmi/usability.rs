//! Feasible but unusable: the figures of a verified design that make its gain hard to deploy
//! (a huge `||L||`, an ill-conditioned `P`, an observer pole too fast for the simulation step)
//! and a beta search that stopped at the end of its range. Each is a finding with its figure and
//! its limit (docs/method.md §2.9); `check` can gate them.

use super::settings::UsabilitySettings;
use super::synthesis::Synthesis;
use serde::Serialize;
use std::fmt;

/// One finding.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "finding", rename_all = "kebab-case")]
pub enum Finding {
    /// `||Lbar||_2` above the limit.
    LargeGain {
        /// `||Lbar||_2`.
        norm: f64,
        /// The limit.
        limit: f64,
    },
    /// `cond(P)` above the limit.
    IllConditionedP {
        /// `max eig(P) / min eig(P)`.
        cond: f64,
        /// The limit.
        limit: f64,
    },
    /// The fastest observer pole against the simulation step.
    FastPole {
        /// The pole `[re, im]`.
        pole: [f64; 2],
        /// The simulation step (s).
        dt: f64,
        /// `|pole| dt`.
        product: f64,
        /// The limit.
        limit: f64,
    },
    /// The scaling search chose the end of its range for a coordinate: a larger range may do
    /// better.
    BetaAtRangeEnd {
        /// The 0-based mask coordinate.
        coordinate: usize,
        /// The chosen beta.
        beta: f64,
    },
}

/// `cond(P) = max eig(P) / min eig(P)` of a feasible synthesis's certificate.
pub fn cond_p(s: &Synthesis) -> Option<f64> {
    s.outcome.feasible().map(|(cert, _)| cert.max_eig_p / cert.min_eig_p)
}

/// The fastest observer pole `[re, im]` of the synthesis's gain and `|pole| dt`.
pub fn pole_step(s: &Synthesis, dt: f64) -> Option<([f64; 2], f64)> {
    let g = s.gain()?;
    let p = g.poles.iter().max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
    Some(([p.re, p.im], p.norm() * dt))
}

/// The findings for a synthesis `s` simulated at step `dt`; `range_end` lists the (0-based
/// coordinate, beta) a scaling search chose at the end of its range.
pub fn findings(s: &Synthesis, dt: f64, range_end: &[(usize, f64)], settings: &UsabilitySettings) -> Vec<Finding> {
    let mut out = Vec::new();
    if let Some(g) = s.gain().filter(|g| g.norm > settings.max_gain_norm) {
        out.push(Finding::LargeGain { norm: g.norm, limit: settings.max_gain_norm });
    }
    if let Some((pole, product)) = pole_step(s, dt).filter(|(_, x)| *x > settings.max_pole_step) {
        out.push(Finding::FastPole { pole, dt, product, limit: settings.max_pole_step });
    }
    if let Some(cond) = cond_p(s).filter(|&c| c > settings.max_cond_p) {
        out.push(Finding::IllConditionedP { cond, limit: settings.max_cond_p });
    }
    for &(coordinate, beta) in range_end {
        out.push(Finding::BetaAtRangeEnd { coordinate, beta });
    }
    out
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let num = crate::text::num;
        match self {
            Self::LargeGain { norm, limit } => write!(
                f,
                "||L|| = {} exceeds {}: the gain amplifies sensor quantisation and noise by that much; try the min-gain objective or a smaller decay rate",
                num(*norm),
                num(*limit)
            ),
            Self::IllConditionedP { cond, limit } => write!(
                f,
                "cond(P) = {} exceeds {}: the certificate's eigenvalues lie that far apart, near what f64 can check; rescale the mask's coordinates",
                num(*cond),
                num(*limit)
            ),
            Self::FastPole { pole, dt, product, limit } => write!(
                f,
                "the fastest observer pole {} times the simulation step {} s is {} > {}: RK4 resolves it poorly (beyond 2.785 it is unstable on the real axis); lower simulation.dt or the gain",
                crate::text::eigenvalue(*pole),
                num(*dt),
                num(*product),
                num(*limit)
            ),
            Self::BetaAtRangeEnd { coordinate, beta } => write!(
                f,
                "the scaling search chose beta = {} for mask state {} at the end of its range: a wider [scaling] search range may do better",
                num(*beta),
                coordinate + 1
            ),
        }
    }
}
