//! The platform calls behind the guarantees: an advisory lock on a folder, the atomic exchange of
//! two paths, a rename that never replaces, and what kind of file a path is.

use std::fs::{File, FileType};
use std::io;
use std::path::Path;

/// What a path is, as far as writing to it is concerned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    Regular,
    Folder,
    Link,
    CharDevice,
    Fifo,
    Other(&'static str),
}

impl Kind {
    /// The kind of a file type (from `symlink_metadata`, or `metadata` to follow links).
    pub(super) fn of(t: FileType) -> Self {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if t.is_char_device() {
                return Self::CharDevice;
            }
            if t.is_fifo() {
                return Self::Fifo;
            }
            if t.is_socket() {
                return Self::Other("a socket");
            }
            if t.is_block_device() {
                return Self::Other("a block device");
            }
        }
        if t.is_symlink() {
            Self::Link
        } else if t.is_dir() {
            Self::Folder
        } else if t.is_file() {
            Self::Regular
        } else {
            Self::Other("a special file")
        }
    }

    /// "a regular file", "a folder", ...
    pub(super) fn describe(self) -> &'static str {
        match self {
            Self::Regular => "a regular file",
            Self::Folder => "a folder",
            Self::Link => "a symbolic link",
            Self::CharDevice => "a character device",
            Self::Fifo => "a FIFO",
            Self::Other(what) => what,
        }
    }
}

/// An exclusive advisory lock on a folder, held until dropped (closing the descriptor releases
/// it, also when the process dies). Without `flock` (not Unix) it locks nothing.
pub(super) struct Lock(#[allow(dead_code)] File);

/// Takes the exclusive lock on `dir`, waiting for other holders.
pub(super) fn lock(dir: &Path) -> io::Result<Lock> {
    let f = File::open(dir)?;
    #[cfg(unix)]
    {
        use std::os::fd::AsRawFd;
        loop {
            // SAFETY: a valid descriptor owned by `f` for the duration of the call.
            if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX) } == 0 {
                break;
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }
    Ok(Lock(f))
}

/// Whether a rename error means the call or flag is not available here (so a fallback applies).
pub(super) fn unsupported(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::Unsupported
        || matches!(e.raw_os_error(), Some(c) if c == libc::EINVAL || c == libc::ENOSYS || c == libc::EOPNOTSUPP)
}

/// Atomically exchanges `a` and `b` (both must exist); an `unsupported` error where the platform
/// or the file system cannot.
pub(super) fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        renameat2(a, b, libc::RENAME_EXCHANGE)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Err(io::ErrorKind::Unsupported.into())
    }
}

/// Renames `a` to `b`, failing with `AlreadyExists` if `b` exists; where the platform cannot
/// (not Linux, or the file system refuses the flag) a plain rename, which replaces an empty
/// folder at `b`.
pub(super) fn rename_noreplace(a: &Path, b: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    match renameat2(a, b, libc::RENAME_NOREPLACE) {
        Err(e) if unsupported(&e) => {}
        other => return other,
    }
    std::fs::rename(a, b)
}

#[cfg(target_os = "linux")]
fn renameat2(a: &Path, b: &Path, flags: libc::c_uint) -> io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let nul =
        |p: &Path| CString::new(p.as_os_str().as_bytes()).map_err(|_| io::Error::from(io::ErrorKind::InvalidInput));
    let (a, b) = (nul(a)?, nul(b)?);
    // SAFETY: two NUL-terminated paths that outlive the call; the raw system call avoids
    // depending on the C library's wrapper (glibc >= 2.28).
    let r =
        unsafe { libc::syscall(libc::SYS_renameat2, libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), flags) };
    if r == 0 { Ok(()) } else { Err(io::Error::last_os_error()) }
}

/// Flushes a folder's entries to disk (best effort: some file systems refuse it).
pub(super) fn sync_dir(dir: &Path) {
    if let Ok(f) = File::open(dir) {
        let _ = f.sync_all();
    }
}
