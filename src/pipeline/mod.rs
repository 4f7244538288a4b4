//! Driver: the stages wired together as the commands use them. Each function returns the typed
//! results of its stages ([`crate::record`]); nothing here formats or prints. Long-running work
//! reports to a [`Progress`].

mod continuous;
mod digital_run;

pub use continuous::{
    AdversaryError, adversary, analysis, full, plain_gain, scaled_analysis, simulate, simulation_model, synth,
};
pub use digital_run::{
    DigitalFull, DigitalPipelineError, DigitalReport, HeldComparison, LoopSummary, digital, digital_full,
};
