//! Why a simulation could not be completed: the simulator's typed errors.

use super::step_check::StepLimit;
use crate::numerics::linalg::NoConvergence;

/// Why a simulation could not be completed.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// There is no gain to simulate.
    #[error("no gain to simulate: the design is {0} (synthesise a feasible gain first)")]
    NoGain(&'static str),
    /// A loop left every bound, with the most likely cause.
    #[error(
        "the {scenario} run diverged: the {which} left the bound |state| < 1e8 at t = {t:.3} s; {cause}; no metrics or files are produced"
    )]
    Diverged {
        /// Scenario.
        scenario: &'static str,
        /// Which loop.
        which: &'static str,
        /// Time (s).
        t: f64,
        /// The cause, as far as the run shows it: the mask leaving the box, or the gain (the
        /// step passed the check before the run).
        cause: String,
    },
    /// The step lies outside RK4's stability region for a decaying mode of the loops: the run
    /// would diverge for the simulator's reason, not the design's (unusable input, exit 2).
    #[error(
        "simulation.dt = {dt} s is outside RK4's stability region for the mode {} of the {}: the largest step that would do is {largest:.4e} s (RK4 multiplies that mode by more than 1 per step beyond it)", crate::text::eigenvalue(limit.eigenvalue), limit.block, largest = limit.largest
    )]
    Step {
        /// The design's step (s).
        dt: f64,
        /// The binding block.
        limit: StepLimit,
    },
    /// No unprotected gain could be designed.
    #[error("the design has no [eavesdropper] L and none could be designed: {0}")]
    NoPlainGain(String),
    /// A dense decomposition failed.
    #[error("numerical failure: {0}")]
    Numerics(NoConvergence),
}

/// The message carries the cause's text, so the cause is not also exposed as `source` (an error
/// chain would print it twice).
impl From<NoConvergence> for SimError {
    fn from(e: NoConvergence) -> Self {
        Self::Numerics(e)
    }
}

impl SimError {
    /// Whether the design's input is what is wrong (exit 2): the step.
    pub fn is_input(&self) -> bool {
        matches!(self, Self::Step { .. })
    }

    /// The design-file key the error is about, when it is the input's.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::Step { .. } => Some("simulation.dt"),
            _ => None,
        }
    }
}
