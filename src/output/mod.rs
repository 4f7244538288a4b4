//! Writing output files and folders without destroying what is not ours.
//!
//! - **A file** ([`write_file`]): a new path or an existing regular file is replaced atomically
//!   (a temporary file with a random name, created with `O_EXCL` beside the target, then renamed
//!   over it), so a failure never leaves a partial file; an existing file keeps its permission
//!   bits. A character device or a FIFO (`/dev/null`, `/dev/stdout`, a named pipe) is written
//!   through: opened for writing, never renamed over. A symbolic link is followed: to a regular
//!   file, that file is replaced atomically in its own folder and the link is kept; to a device
//!   or a FIFO (`/proc/self/fd/1`), it is written through. A folder, a socket, a block device and
//!   a link to a missing file are refused.
//! - **A folder** ([`write_folder`]): the files go to a temporary sibling folder, which then
//!   takes the target's place in one atomic exchange (`renameat2(RENAME_EXCHANGE)` on Linux), or
//!   where that is unavailable in two renames whose leftovers the next write repairs
//!   ([`recover_folder`]). The folder gets a manifest ([`MANIFEST`]) listing what chaosmask
//!   wrote with each file's SHA-256; an existing target is replaced only when it is empty or
//!   chaosmask's provably: nothing but files its manifest lists, each of a name chaosmask writes
//!   ([`is_output_name`]), a regular file, and with the recorded hash (or with
//!   [`FolderOptions::force`]); never when it is not a folder, is the working directory or holds
//!   it, or holds a path the caller keeps. The folder that is replaced is removed file by listed
//!   file, never recursively (but with `force`).
//!   Writes to one folder are serialised by an advisory lock (`flock`) on its parent folder.
//!
//! Refusals are decided before anything is written and are checkable up front ([`check_file`],
//! [`check_folder`]); [`WriteError::is_refusal`] tells them from failed writes.
//!
//! Every atomic write holds one process-wide lock from its first temporary to its last rename
//! ([`hold_writes`]): a caller that must stop the process (the CLI on SIGINT or SIGTERM) takes it
//! first, so the process never ends with a temporary beside a target or between the two renames
//! of a swap. (A write through to a device or FIFO does not take it: it may block on a reader.)

mod error;
mod file;
mod folder;
mod manifest;
mod sys;
mod writes;

pub use error::{WriteError, WriteErrorKind};
pub use file::{check_file, write_file};
pub use folder::{FolderOptions, OLD_TAG, Swap, TMP_TAG, check_folder, recover_folder, write_folder};
pub use manifest::{Entry, Foreign, MANIFEST, MANIFEST_MAX_BYTES, Manifest, is_output_name};
pub use writes::hold_writes;
