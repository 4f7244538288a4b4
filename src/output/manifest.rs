//! The manifest that marks a folder as chaosmask's: the files chaosmask wrote into it, each with
//! the SHA-256 of the bytes it wrote. Ownership is proved, not claimed: a folder is chaosmask's
//! to replace only when every entry is listed, every listed name is one chaosmask writes, and
//! every listed file is a regular file that still has the recorded hash ([`Manifest::foreign`]).

use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// The manifest's file name inside a report folder.
pub const MANIFEST: &str = ".chaosmask-report";

/// The largest manifest read; a bigger file is not a chaosmask manifest.
pub const MANIFEST_MAX_BYTES: u64 = 65_536;

/// The value of [`Manifest::written_by`].
const WRITTEN_BY: &str = "chaosmask";

/// The stems of the report's figures (`attractor.svg`; an attack's `replay.svg`, `replay-2.svg`).
const FIGURE_STEMS: &[&str] = &[
    "attractor",
    "distance",
    "beta_search",
    "diagonal_search",
    "no_attack",
    "eavesdrop",
    "replay",
    "fdi",
    "visibility",
    "roc",
    "roc_stealthy",
    "key_sensitivity",
    "key_landscape",
    "h_max",
    "digital_loop",
];

/// The other files of chaosmask's output folders: the report's text and gain file, and the C
/// export's sources.
const FILE_NAMES: &[&str] = &[
    "report.md",
    "gains.json",
    "chaosmask_sensor.c",
    "chaosmask_sensor.h",
    "chaosmask_receiver.c",
    "chaosmask_receiver.h",
];

/// Whether chaosmask ever writes a file called `name` into an output folder: the report's
/// `report.md`, `gains.json` and figures, and the C export's four files. [`super::write_folder`]
/// writes no other name, so a manifest that lists one was not written by chaosmask.
pub fn is_output_name(name: &str) -> bool {
    if FILE_NAMES.contains(&name) {
        return true;
    }
    let Some(stem) = name.strip_suffix(".svg") else { return false };
    let base = match stem.rsplit_once('-') {
        Some((base, k)) if !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()) && !k.starts_with('0') => base,
        _ => stem,
    };
    FIGURE_STEMS.contains(&base)
}

/// One file chaosmask wrote: its plain name and the hex SHA-256 of the bytes written.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// The file's name inside the folder.
    pub name: String,
    /// Hex SHA-256 of the bytes chaosmask wrote.
    pub sha256: String,
}

/// The manifest's content (JSON): who wrote the folder, with which version, and its files.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always "chaosmask".
    pub written_by: String,
    /// The chaosmask version that wrote the folder.
    pub version: String,
    /// The files chaosmask wrote into the folder (the manifest itself not included).
    pub files: Vec<Entry>,
}

/// Why an entry of a folder is not provably chaosmask's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Foreign {
    /// The folder has no chaosmask manifest (or one that does not parse).
    NoManifest,
    /// The manifest does not list it.
    Unlisted,
    /// The manifest lists it, but chaosmask never writes a file of that name.
    NotAnOutputName,
    /// The manifest lists it, but it is not a regular file (a folder, a link, ...).
    NotAFile,
    /// The manifest lists it, but its content is not what chaosmask wrote.
    Altered,
}

impl Foreign {
    /// The reason, for a message.
    pub fn describe(self) -> &'static str {
        match self {
            Self::NoManifest => "the folder has no chaosmask manifest",
            Self::Unlisted => "not listed in the manifest",
            Self::NotAnOutputName => "listed in the manifest, but chaosmask writes no file of that name",
            Self::NotAFile => "listed in the manifest, but not a regular file",
            Self::Altered => "listed in the manifest, but changed since chaosmask wrote it",
        }
    }
}

/// The files of a folder proved chaosmask's, or the entries that are not, each with the reason.
pub type Ownership = Result<Vec<String>, Vec<(String, Foreign)>>;

/// Hex SHA-256 of `bytes`.
pub(super) fn sha256_hex(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

impl Manifest {
    /// The manifest of a folder this chaosmask version writes with `files` (names and bytes).
    pub fn new(files: &[(&str, &[u8])]) -> Self {
        let files = files.iter().map(|(n, b)| Entry { name: n.to_string(), sha256: sha256_hex(b) }).collect();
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

    /// The listed files present in `dir`, each proved chaosmask's; or the entries of `dir` that
    /// are not (every unlisted entry, and every listed one whose name chaosmask never writes,
    /// that is not a regular file or whose content changed), with the reason.
    pub fn prove(&self, dir: &Path) -> std::io::Result<Ownership> {
        let mut foreign = Vec::new();
        let mut present = Vec::new();
        for name in entries(dir)? {
            if name == MANIFEST {
                continue;
            }
            match self.files.iter().find(|e| e.name == name) {
                None => foreign.push((name, Foreign::Unlisted)),
                Some(e) => match verify(dir, e)? {
                    None => present.push(name),
                    Some(why) => foreign.push((name, why)),
                },
            }
        }
        Ok(if foreign.is_empty() { Ok(present) } else { Err(foreign) })
    }
}

/// Why the listed file `e` in `dir` is not chaosmask's, or `None` when it is.
fn verify(dir: &Path, e: &Entry) -> std::io::Result<Option<Foreign>> {
    if !is_output_name(&e.name) {
        return Ok(Some(Foreign::NotAnOutputName));
    }
    let path = dir.join(&e.name);
    if !std::fs::symlink_metadata(&path)?.file_type().is_file() {
        return Ok(Some(Foreign::NotAFile));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(&path)?.read_to_end(&mut bytes)?;
    Ok((sha256_hex(&bytes) != e.sha256).then_some(Foreign::Altered))
}

/// The entries of `dir` that are provably chaosmask's (see [`Manifest::prove`]), or the ones
/// that are not; a folder without a manifest proves nothing unless it is empty.
pub(super) fn owned(dir: &Path) -> std::io::Result<Ownership> {
    match Manifest::read(dir) {
        Some(m) => m.prove(dir),
        None => {
            let all = entries(dir)?;
            Ok(if all.is_empty() { Ok(all) } else { Err(all.into_iter().map(|n| (n, Foreign::NoManifest)).collect()) })
        }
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
