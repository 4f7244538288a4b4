//! Progress reporting for long-running work. The library reports to a [`Progress`]; the CLI
//! draws a bar from it, and everything else passes [`Quiet`]. This module imports nothing.

/// Receives progress from long-running work (the CLI draws a bar; the library stays silent).
pub trait Progress {
    /// A stage begins, with the number of steps it will report (0 when unknown).
    fn begin(&mut self, _stage: &str, _steps: u64) {}
    /// `n` more steps of the current stage are done.
    fn advance(&mut self, _n: u64) {}
}

/// A progress sink that ignores everything.
pub struct Quiet;
impl Progress for Quiet {}
