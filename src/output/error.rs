//! Why an output was not written.

use super::manifest::Foreign;
use std::path::{Path, PathBuf};

/// Why an output was not written: the path and the reason.
#[derive(Debug, thiserror::Error)]
#[error("{}: not written: {kind}", path.display())]
pub struct WriteError {
    /// The file or folder that was not written.
    pub path: PathBuf,
    /// The reason.
    pub kind: WriteErrorKind,
}

/// The reason an output was not written: a refusal (the target is not ours to replace) or a
/// failed write.
#[derive(Debug, thiserror::Error)]
pub enum WriteErrorKind {
    /// A folder that chaosmask cannot prove it wrote: no manifest, entries its manifest does
    /// not list, or listed entries that are not files of chaosmask's names with the recorded
    /// hashes (named with the reason, at most ten).
    #[error("{}", not_ours(foreign))]
    NotOurs {
        /// The entries that are not provably chaosmask's, each with the reason.
        foreign: Vec<(String, Foreign)>,
    },
    /// Something that is not a folder where a folder goes.
    #[error("it is {what}, not a folder")]
    NotAFolder {
        /// What it is ("a regular file", "a symbolic link to a missing path", ...).
        what: &'static str,
    },
    /// Something other than a regular file, a character device or a FIFO where a file goes.
    #[error(
        "it is {what}; chaosmask writes only to a regular file (replaced), a character device or a FIFO (written through)"
    )]
    NotAFile {
        /// What it is ("a folder", "a socket", ...).
        what: &'static str,
    },
    /// A folder that is or holds the working directory or a path the caller keeps.
    #[error("it is or holds {what} ({}), which replacing it would delete", held.display())]
    HoldsKept {
        /// "the working directory" or "an input".
        what: &'static str,
        /// The kept path.
        held: PathBuf,
    },
    /// Two outputs of one run that would go to the same place.
    #[error("{first} and {second} would both be written here (the second would replace the first)")]
    Collision {
        /// The first input.
        first: String,
        /// The second input.
        second: String,
    },
    /// The write itself failed (permissions, a full disk, a missing folder, ...).
    #[error("{0}")]
    Io(std::io::Error),
}

fn not_ours(foreign: &[(String, Foreign)]) -> String {
    if foreign.iter().all(|(_, f)| *f == Foreign::NoManifest) {
        let mut names: Vec<String> =
            foreign.iter().take(10).map(|(n, _)| format!("'{}'", crate::text::visible(n))).collect();
        if foreign.len() > 10 {
            names.push(format!("and {} more", foreign.len() - 10));
        }
        let why = "it is a folder that is not empty and not a chaosmask output (no manifest that chaosmask wrote)";
        return format!("{why}: {}", names.join(", "));
    }
    let mut names: Vec<String> =
        foreign.iter().take(10).map(|(n, f)| format!("'{}' ({})", crate::text::visible(n), f.describe())).collect();
    if foreign.len() > 10 {
        names.push(format!("and {} more", foreign.len() - 10));
    }
    format!("it holds files chaosmask cannot prove it wrote: {}", names.join(", "))
}

impl WriteError {
    /// An error about `path`.
    pub fn new(path: &Path, kind: WriteErrorKind) -> Self {
        Self { path: path.to_path_buf(), kind }
    }

    /// A failed write of `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::new(path, WriteErrorKind::Io(source))
    }

    /// Whether the target was refused (the user's choice of path; nothing was written) rather
    /// than a write having failed.
    pub fn is_refusal(&self) -> bool {
        !matches!(self.kind, WriteErrorKind::Io(_))
    }
}
