//! The `chaosmask` command line: a thin shell over the library (see `cli/`).
//!
//! SIGPIPE keeps Rust's default (ignored): a closed stdout is a write error, which the CLI
//! reports with exit code 3 after it has written its output files, instead of a silent death
//! halfway through a command.

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
