//! The `chaosmask` command line: a thin shell over the library (see `cli/`).

mod cli;

fn main() -> std::process::ExitCode {
    // Behave like other Unix tools when stdout is closed early (`chaosmask ... | head`):
    // end quietly instead of panicking on a broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::run()
}
