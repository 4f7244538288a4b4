//! The manifest that marks a folder as a chaosmask report and lists the files chaosmask wrote.

use std::io::Read;
use std::path::Path;

/// The manifest's file name inside a report folder.
pub const MANIFEST: &str = ".chaosmask-report";

/// The largest manifest read; a bigger file is not a chaosmask manifest.
pub const MANIFEST_MAX_BYTES: u64 = 65_536;

/// The value of [`Manifest::written_by`].
const WRITTEN_BY: &str = "chaosmask";

/// The manifest's content (JSON): who wrote the folder, with which version, and its files.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Always "chaosmask".
    pub written_by: String,
    /// The chaosmask version that wrote the folder.
    pub version: String,
    /// The files chaosmask wrote into the folder (plain names, the manifest itself not included).
    pub files: Vec<String>,
}

impl Manifest {
    /// The manifest of a folder this chaosmask version writes with `files`.
    pub fn new(files: Vec<String>) -> Self {
        Self { written_by: WRITTEN_BY.into(), version: env!("CARGO_PKG_VERSION").into(), files }
    }

    /// The manifest of `dir`, or `None` unless `dir` holds a regular file [`MANIFEST`] (not a
    /// link) of at most [`MANIFEST_MAX_BYTES`] that parses and says chaosmask wrote it.
    pub fn read(dir: &Path) -> Option<Self> {
        let path = dir.join(MANIFEST);
        if !std::fs::symlink_metadata(&path).ok()?.file_type().is_file() {
            return None;
        }
        let mut text = String::new();
        std::fs::File::open(&path).ok()?.take(MANIFEST_MAX_BYTES + 1).read_to_string(&mut text).ok()?;
        if text.len() as u64 > MANIFEST_MAX_BYTES {
            return None;
        }
        let m: Self = serde_json::from_str(&text).ok()?;
        (m.written_by == WRITTEN_BY).then_some(m)
    }

    /// The manifest as the JSON text written to [`MANIFEST`].
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut s = serde_json::to_string_pretty(self).expect("a manifest is plain data");
        s.push('\n');
        s.into_bytes()
    }

    /// The entries of `dir` that are neither this manifest's files nor the manifest itself.
    pub fn unlisted(&self, dir: &Path) -> std::io::Result<Vec<String>> {
        Ok(entries(dir)?.into_iter().filter(|n| n != MANIFEST && !self.files.contains(n)).collect())
    }
}

/// The names in `dir` (lossy UTF-8, sorted).
pub(super) fn entries(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut names = Vec::new();
    for e in std::fs::read_dir(dir)? {
        names.push(e?.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    Ok(names)
}
