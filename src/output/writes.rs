//! The process-wide lock of the atomic writes (see the module documentation of `output`).

use std::sync::{Mutex, MutexGuard};

/// The lock every atomic write holds (see the module documentation).
static WRITES: Mutex<()> = Mutex::new(());

/// Waits until no atomic write is under way in this process and keeps any from starting while
/// the guard lives: taken before the process is ended from outside the writing thread, it
/// guarantees that every output is either as before or complete.
pub fn hold_writes() -> MutexGuard<'static, ()> {
    WRITES.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}
