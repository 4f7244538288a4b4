//! A progress bar on stderr, shown only when stderr is a terminal and not silenced.

use chaosmask::progress::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// The CLI's [`Progress`]: an indicatif bar, or nothing.
pub struct Bar {
    bar: Option<ProgressBar>,
    name: String,
}

impl Bar {
    /// A bar for `name`; hidden when `quiet` or when stderr is not a terminal.
    pub fn new(quiet: bool, name: &str) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{spinner} {prefix} {msg} [{bar:30}] {pos}/{len} {elapsed}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.set_prefix(name.to_string());
            b.enable_steady_tick(std::time::Duration::from_millis(120));
            b
        });
        Self { bar, name: name.to_string() }
    }

    /// A bar counting `len` items (e.g. the designs of `check`); hidden like [`Bar::new`].
    pub fn counter(quiet: bool, label: &str, len: u64) -> Self {
        let mut b = Self::new(quiet, label);
        chaosmask::progress::Progress::begin(&mut b, "designs", len);
        b
    }

    /// One more item done, named `what` (callable from several threads).
    pub fn done_one(&self, what: &str) {
        if let Some(b) = &self.bar {
            b.set_message(format!("{}: {what} done", self.name));
            b.inc(1);
        }
    }

    /// Shows a stage of the command itself (outside the library's stages).
    pub fn begin_stage(&mut self, stage: &str) {
        chaosmask::progress::Progress::begin(self, stage, 0);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Progress for Bar {
    fn begin(&mut self, stage: &str, steps: u64) {
        if let Some(b) = &self.bar {
            b.set_message(format!("{}: {stage}", self.name));
            b.set_length(steps);
            b.set_position(0);
        }
    }

    fn advance(&mut self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }
}
