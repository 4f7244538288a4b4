//! One output folder: written beside the target, swapped in atomically under a lock, marked by a
//! manifest (see the module documentation).

use super::error::{WriteError, WriteErrorKind};
use super::manifest::{MANIFEST, Manifest, entries, is_output_name, owned};
use super::sys::{self, Kind};
use std::ffi::{OsStr, OsString};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

/// The tag in the names of the temporary folders beside a target: `.NAME.chaosmask-tmp-RANDOM`.
pub const TMP_TAG: &str = "chaosmask-tmp-";

/// The tag in the name the two-step swap moves the old folder to: `.NAME.chaosmask-old-RANDOM`.
pub const OLD_TAG: &str = "chaosmask-old-";

/// How the new folder takes the place of an existing one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Swap {
    /// One atomic exchange (`renameat2(RENAME_EXCHANGE)`, Linux); [`Swap::TwoStep`] where the
    /// platform or the file system cannot.
    #[default]
    Exchange,
    /// Two renames (the old folder to `.NAME.chaosmask-old-RANDOM`, the new one into place): a kill
    /// between them leaves the target missing, and the next write (or [`recover_folder`]) puts
    /// the old folder back before it proceeds.
    TwoStep,
}

/// Options of [`write_folder`] and [`check_folder`].
#[derive(Clone, Debug, Default)]
pub struct FolderOptions {
    /// Replace a folder, with everything in it, even when chaosmask cannot prove it wrote it
    /// (never a non-folder, the working directory or a folder holding it or a `keep` path).
    pub force: bool,
    /// Paths that must survive (e.g. the input files): a target that is or holds one is refused.
    pub keep: Vec<PathBuf>,
    /// How an existing folder is replaced.
    pub swap: Swap,
}

/// A target folder: as the caller named it, and resolved (links followed) with its parent.
struct Target {
    shown: PathBuf,
    real: PathBuf,
    parent: PathBuf,
    name: OsString,
}

impl Target {
    fn io(&self, e: std::io::Error) -> WriteError {
        WriteError::io(&self.shown, e)
    }

    /// `.NAME.` followed by `tag`.
    fn sibling_prefix(&self, tag: &str) -> OsString {
        let mut s = OsString::from(".");
        s.push(&self.name);
        s.push(".");
        s.push(tag);
        s
    }
}

/// Resolves `dir`; `None` when it is missing and so is its parent (and `create` is false).
fn resolve(dir: &Path, create: bool) -> Result<Option<Target>, WriteError> {
    let refuse = |what| WriteError::new(dir, WriteErrorKind::NotAFolder { what });
    let real = match std::fs::symlink_metadata(dir) {
        Ok(m) => match std::fs::canonicalize(dir) {
            Ok(r) => r,
            Err(e) if e.kind() == ErrorKind::NotFound && m.file_type().is_symlink() => {
                return Err(refuse("a symbolic link to a missing path"));
            }
            Err(e) => return Err(WriteError::io(dir, e)),
        },
        Err(e) if e.kind() == ErrorKind::NotFound => {
            let Some(name) = dir.file_name() else { return Err(refuse("not a folder name")) };
            let parent = match dir.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            if create {
                std::fs::create_dir_all(parent).map_err(|e| WriteError::io(dir, e))?;
            }
            match std::fs::canonicalize(parent) {
                Ok(p) => p.join(name),
                Err(e) if !create && e.kind() == ErrorKind::NotFound => return Ok(None),
                Err(e) => return Err(WriteError::io(dir, e)),
            }
        }
        Err(e) => return Err(WriteError::io(dir, e)),
    };
    let (Some(parent), Some(name)) = (real.parent(), real.file_name()) else {
        // The root folder holds the working directory, whatever that is.
        let held = std::env::current_dir().unwrap_or_else(|_| real.clone());
        return Err(WriteError::new(dir, WriteErrorKind::HoldsKept { what: "the working directory", held }));
    };
    Ok(Some(Target { shown: dir.to_path_buf(), parent: parent.to_path_buf(), name: name.to_os_string(), real }))
}

/// The refusals of an existing target (see [`FolderOptions`]).
fn check(t: &Target, opts: &FolderOptions) -> Result<(), WriteError> {
    let meta = match std::fs::symlink_metadata(&t.real) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(t.io(e)),
    };
    let kind = Kind::of(meta.file_type());
    if kind != Kind::Folder {
        return Err(WriteError::new(&t.shown, WriteErrorKind::NotAFolder { what: kind.describe() }));
    }
    let cwd = std::env::current_dir().ok().map(|p| ("the working directory", p));
    for (what, p) in cwd.into_iter().chain(opts.keep.iter().map(|p| ("an input", p.clone()))) {
        let held = std::fs::canonicalize(&p).unwrap_or(p);
        if held.starts_with(&t.real) {
            return Err(WriteError::new(&t.shown, WriteErrorKind::HoldsKept { what, held }));
        }
    }
    if let Err(foreign) = owned(&t.real).map_err(|e| t.io(e))?
        && !opts.force
    {
        return Err(WriteError::new(&t.shown, WriteErrorKind::NotOurs { foreign }));
    }
    Ok(())
}

/// The refusals [`write_folder`] would make for `dir` with `opts`, decided without writing.
pub fn check_folder(dir: &Path, opts: &FolderOptions) -> Result<(), WriteError> {
    match resolve(dir, false)? {
        Some(t) => check(&t, opts),
        None => Ok(()),
    }
}

/// Repairs what an interrupted write left beside `dir` (under the lock): when `dir` is missing,
/// puts back the old folder a two-step swap moved away; removes the temporary and old folders
/// whose every file is provably chaosmask's, and a killed write's temporary (no manifest yet)
/// that holds only regular files of chaosmask's names. Anything else is left alone.
pub fn recover_folder(dir: &Path) -> Result<(), WriteError> {
    let Some(t) = resolve(dir, false)? else { return Ok(()) };
    let _lock = sys::lock(&t.parent).map_err(|e| t.io(e))?;
    let _writing = super::writes::hold_writes();
    recover(&t)
}

fn recover(t: &Target) -> Result<(), WriteError> {
    let (tmp, old) = (t.sibling_prefix(TMP_TAG), t.sibling_prefix(OLD_TAG));
    let ours = |n: &OsStr, prefix: &OsStr| {
        n.as_encoded_bytes()
            .strip_prefix(prefix.as_encoded_bytes())
            .is_some_and(|rest| !rest.is_empty() && rest.iter().all(u8::is_ascii_alphanumeric))
    };
    let mut present = std::fs::symlink_metadata(&t.real).is_ok();
    let mut names: Vec<OsString> = Vec::new();
    for e in std::fs::read_dir(&t.parent).map_err(|e| t.io(e))? {
        names.push(e.map_err(|e| t.io(e))?.file_name());
    }
    names.sort();
    for n in names {
        let (is_tmp, is_old) = (ours(&n, &tmp), ours(&n, &old));
        let path = t.parent.join(&n);
        if !(is_tmp || is_old) || !std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir()) {
            continue;
        }
        if is_old && !present {
            std::fs::rename(&path, &t.real).map_err(|e| t.io(e))?;
            present = true;
        } else {
            let _ = remove_owned(&path, is_tmp);
        }
    }
    Ok(())
}

/// Removes the folder `dir` when every entry in it is provably chaosmask's: the files its
/// manifest lists with their hashes, or (`unfinished`, a killed write's temporary, whose
/// manifest is written last) only regular files of chaosmask's names. Removes each file by
/// name and then the empty folder, so nothing else is ever deleted; `Ok(false)` when `dir` is
/// left as it was.
fn remove_owned(dir: &Path, unfinished: bool) -> std::io::Result<bool> {
    let files = match owned(dir)? {
        Ok(files) => files,
        Err(_) if unfinished && Manifest::read(dir).is_none() => {
            let names = entries(dir)?;
            let plain = |n: &String| {
                is_output_name(n) && std::fs::symlink_metadata(dir.join(n)).is_ok_and(|m| m.file_type().is_file())
            };
            if !names.iter().all(plain) {
                return Ok(false);
            }
            names
        }
        Err(_) => return Ok(false),
    };
    for f in files {
        std::fs::remove_file(dir.join(f))?;
    }
    match std::fs::remove_file(dir.join(MANIFEST)) {
        Err(e) if e.kind() != ErrorKind::NotFound => return Err(e),
        _ => {}
    }
    std::fs::remove_dir(dir)?;
    Ok(true)
}

/// Disposes of the folder a swap moved out of the target's place: with `force` everything in
/// it, else only what [`remove_owned`] proves chaosmask's (checked again: the folder was checked
/// before the swap, and whatever appeared since stays, in the moved-out folder).
fn dispose(dir: &Path, force: bool) {
    if force {
        let _ = std::fs::remove_dir_all(dir);
    } else {
        let _ = remove_owned(dir, false);
    }
}

/// Writes `files` (plain names and their bytes) and the manifest as the folder `dir`, replacing
/// what `dir` held only as [`FolderOptions`] allows; returns the paths of `files` under `dir`.
/// Either the whole new folder is in place or the old one (or nothing) is, never a mix.
pub fn write_folder(dir: &Path, files: &[(&str, &[u8])], opts: &FolderOptions) -> Result<Vec<PathBuf>, WriteError> {
    for (i, (n, _)) in files.iter().enumerate() {
        let plain = Path::new(n).file_name() == Some(OsStr::new(n));
        if !plain || !is_output_name(n) || files[..i].iter().any(|(m, _)| m == n) {
            let e = std::io::Error::new(
                ErrorKind::InvalidInput,
                format!("'{n}' is not a distinct file name of chaosmask's outputs"),
            );
            return Err(WriteError::io(dir, e));
        }
    }
    let t = resolve(dir, true)?.expect("the parent was created");
    let _lock = sys::lock(&t.parent).map_err(|e| t.io(e))?;
    let _writing = super::writes::hold_writes();
    recover(&t)?;
    check(&t, opts)?;
    let tmp = tempfile::Builder::new().prefix(&t.sibling_prefix(TMP_TAG)).tempdir_in(&t.parent).map_err(|e| t.io(e))?;
    // A replaced folder's permission bits carry over (a new one gets 0777 less the umask).
    let existing = std::fs::symlink_metadata(&t.real).ok();
    if let Some(m) = &existing {
        std::fs::set_permissions(tmp.path(), m.permissions()).map_err(|e| t.io(e))?;
    }
    // The files first, the manifest last: a temporary with a manifest is complete.
    for (n, bytes) in files {
        write_new(&tmp.path().join(n), bytes).map_err(|e| t.io(e))?;
    }
    write_new(&tmp.path().join(MANIFEST), &Manifest::new(files).to_bytes()).map_err(|e| t.io(e))?;
    sys::sync_dir(tmp.path());
    if existing.is_none() {
        sys::rename_noreplace(tmp.path(), &t.real).map_err(|e| t.io(e))?;
        let _ = tmp.keep();
    } else if opts.swap == Swap::TwoStep {
        two_step(tmp, &t, opts.force)?;
    } else {
        match sys::exchange(tmp.path(), &t.real) {
            // The temporary's name now holds the old folder.
            Ok(()) => dispose(&tmp.keep(), opts.force),
            Err(e) if sys::unsupported(&e) => two_step(tmp, &t, opts.force)?,
            Err(e) => return Err(t.io(e)),
        }
    }
    sys::sync_dir(&t.parent);
    Ok(files.iter().map(|(n, _)| dir.join(n)).collect())
}

/// The old folder to a reserved `.NAME.chaosmask-old-RANDOM` (an empty folder a rename may
/// replace), the new one into place, the old one disposed of; a failed second rename puts it
/// back.
fn two_step(tmp: tempfile::TempDir, t: &Target, force: bool) -> Result<(), WriteError> {
    let reserved = tempfile::Builder::new().prefix(&t.sibling_prefix(OLD_TAG)).tempdir_in(&t.parent);
    let old = reserved.map_err(|e| t.io(e))?.keep();
    if let Err(e) = std::fs::rename(&t.real, &old) {
        let _ = std::fs::remove_dir(&old);
        return Err(t.io(e));
    }
    if let Err(e) = std::fs::rename(tmp.path(), &t.real) {
        let _ = std::fs::rename(&old, &t.real);
        return Err(t.io(e));
    }
    let _ = tmp.keep();
    dispose(&old, force);
    Ok(())
}

/// Creates `path` (which must not exist), writes `bytes` and flushes them to disk.
fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}
