//! One output file: a new path or a regular file is replaced atomically, a character device or a
//! FIFO is written through, anything else is refused (see the module documentation).

use super::error::{WriteError, WriteErrorKind};
use super::sys::{Kind, sync_dir};
use std::fs::{Metadata, OpenOptions};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

/// How the bytes reach the target.
enum Plan {
    /// A new file at this path (nothing there yet).
    Create(PathBuf),
    /// Replace this regular file (a link's target when the path is a link), keeping its mode.
    Replace(PathBuf, Metadata),
    /// Open this device or FIFO for writing.
    Through(PathBuf),
}

fn refuse(path: &Path, what: &'static str) -> WriteError {
    WriteError::new(path, WriteErrorKind::NotAFile { what })
}

fn plan(path: &Path) -> Result<Plan, WriteError> {
    if path.as_os_str().as_encoded_bytes().ends_with(b"/") {
        return Err(refuse(path, "a folder path (it ends with '/')"));
    }
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(Plan::Create(path.to_path_buf())),
        Err(e) => return Err(WriteError::io(path, e)),
    };
    match Kind::of(meta.file_type()) {
        Kind::Regular => Ok(Plan::Replace(path.to_path_buf(), meta)),
        Kind::CharDevice | Kind::Fifo => Ok(Plan::Through(path.to_path_buf())),
        Kind::Link => {
            let target = match std::fs::metadata(path) {
                Ok(t) => t,
                Err(e) if e.kind() == ErrorKind::NotFound => {
                    return Err(refuse(path, "a symbolic link to a missing file"));
                }
                Err(e) => return Err(WriteError::io(path, e)),
            };
            match Kind::of(target.file_type()) {
                Kind::Regular => {
                    let real = std::fs::canonicalize(path).map_err(|e| WriteError::io(path, e))?;
                    Ok(Plan::Replace(real, target))
                }
                Kind::CharDevice | Kind::Fifo => Ok(Plan::Through(path.to_path_buf())),
                Kind::Folder => Err(refuse(path, "a symbolic link to a folder")),
                k => Err(refuse(path, k.describe())),
            }
        }
        k => Err(refuse(path, k.describe())),
    }
}

/// The refusals [`write_file`] would make for `path` (a folder, a socket, a block device, a link
/// to a missing file), decided without writing or opening anything.
pub fn check_file(path: &Path) -> Result<(), WriteError> {
    plan(path).map(|_| ())
}

/// Writes `bytes` to `path`: a new path or an existing regular file (also through a symbolic
/// link, which is kept) is replaced atomically, a character device or a FIFO is written
/// through, anything else is refused. Creates the missing folders of a new path.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    // A path that appears between the check and the rename is planned again (at most twice).
    for _ in 0..3 {
        match plan(path)? {
            Plan::Through(p) => return write_through(&p, bytes),
            Plan::Replace(p, meta) => return replace(&p, bytes, Some(&meta)),
            Plan::Create(p) => match replace(&p, bytes, None) {
                Err(e) if matches!(&e.kind, WriteErrorKind::Io(io) if io.kind() == ErrorKind::AlreadyExists) => {}
                other => return other,
            },
        }
    }
    Err(WriteError::io(path, std::io::Error::other("the path keeps changing while it is written")))
}

/// A temporary file (random name, `O_EXCL`) beside `path`, renamed over it; `old` is the file it
/// replaces (whose permission bits it keeps), `None` for a new file (which must still not exist).
fn replace(path: &Path, bytes: &[u8], old: Option<&Metadata>) -> Result<(), WriteError> {
    let err = |e| WriteError::io(path, e);
    let Some(name) = path.file_name() else {
        return Err(refuse(path, "not a file name"));
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(err)?;
    let mut prefix = std::ffi::OsString::from(".");
    prefix.push(name);
    prefix.push(".");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        // A new file gets 0666 less the umask, as with `File::create` (not the 0600 of a temporary).
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let _writing = super::writes::hold_writes();
    let mut tmp = builder.tempfile_in(dir).map_err(err)?;
    if let Some(m) = old {
        tmp.as_file().set_permissions(m.permissions()).map_err(err)?;
    }
    tmp.write_all(bytes).map_err(err)?;
    tmp.as_file().sync_all().map_err(err)?;
    match old {
        Some(_) => tmp.persist(path).map_err(|e| err(e.error))?,
        None => tmp.persist_noclobber(path).map_err(|e| err(e.error))?,
    };
    sync_dir(dir);
    Ok(())
}

/// Opens the device or FIFO at `path` for writing (no rename, no temporary file) and writes.
fn write_through(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let err = |e| WriteError::io(path, e);
    let mut options = OpenOptions::new();
    options.write(true);
    #[cfg(unix)]
    {
        // A terminal opened here must not become the process's controlling terminal.
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOCTTY);
    }
    let mut f = options.open(path).map_err(err)?;
    // What was opened is what was planned for (it may have changed since).
    match Kind::of(f.metadata().map_err(err)?.file_type()) {
        Kind::CharDevice | Kind::Fifo => {}
        k => return Err(refuse(path, k.describe())),
    }
    f.write_all(bytes).map_err(err)?;
    f.flush().map_err(err)
}
