//! SIGINT and SIGTERM: the process stops within a second with exit code 130 or 143
//! (128 + the signal), and leaves every output either as it was before the run or complete.
//!
//! The handler does one async-signal-safe thing: it writes the signal's number to a pipe. (A
//! signal mask cannot route the signals to one thread: OpenBLAS starts its threads before `main`,
//! with the signals unblocked.) One thread reads the pipe, waits for any atomic write under way
//! ([`chaosmask::output::hold_writes`], held from a write's first temporary to its last rename),
//! then ends the process with `_exit`: no temporary is left beside a target, and a report folder
//! is the old one or the new one. A write takes milliseconds; the computation is never waited for.

use std::sync::atomic::{AtomicI32, Ordering};

/// The pipe's write end (-1 until [`install`] has made it).
static PIPE_WRITE: AtomicI32 = AtomicI32::new(-1);

extern "C" fn on_signal(sig: libc::c_int) {
    let fd = PIPE_WRITE.load(Ordering::Relaxed);
    let byte = sig as u8;
    // SAFETY: write(2) is async-signal-safe; a full pipe (a second signal) only drops the byte.
    unsafe {
        libc::write(fd, (&byte as *const u8).cast(), 1);
    }
}

/// Installs the handlers and starts the thread that ends the process on SIGINT or SIGTERM. When
/// any step fails, the signals keep their default action (the process ends at once).
pub fn install() {
    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: pipe2 fills the two-element array.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return;
    }
    let [read_end, write_end] = fds;
    PIPE_WRITE.store(write_end, Ordering::Relaxed);
    if std::thread::Builder::new().name("signals".into()).spawn(move || wait_and_stop(read_end)).is_err() {
        return;
    }
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction with a valid handler and an empty mask.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// Reads one signal number from the pipe, then ends the process once no write is under way.
fn wait_and_stop(read_end: libc::c_int) {
    let mut byte = 0u8;
    loop {
        // SAFETY: read(2) of one byte into a valid buffer.
        let n = unsafe { libc::read(read_end, (&mut byte as *mut u8).cast(), 1) };
        if n == 1 {
            break;
        }
        if n == 0 || std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted {
            return;
        }
    }
    let sig = libc::c_int::from(byte);
    let _no_writes = chaosmask::output::hold_writes();
    let name = if sig == libc::SIGINT { "SIGINT" } else { "SIGTERM" };
    let line = format!("\nerror: stopped by {name}: every output is as before the run or complete\n");
    // SAFETY: write(2) of a valid buffer to fd 2, then _exit(2): no destructors run and no
    // buffer that a working thread holds half-written is flushed.
    unsafe {
        libc::write(2, line.as_ptr().cast(), line.len());
        libc::_exit(128 + sig);
    }
}
