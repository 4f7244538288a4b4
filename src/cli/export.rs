//! `chaosmask export DESIGN --c DIR [--force] [--json]`: the C code of both ends of a digital
//! design, written only when the design verifies.

use super::progress::Bar;
use super::{EXIT_FAILED, EXIT_OK, Failure, load_any_design, print_json};
use chaosmask::firmware::{Provenance, generate};
use chaosmask::output::{FolderOptions, write_folder};
use chaosmask::pipeline;
use std::path::{Path, PathBuf};

/// Runs the export of one design into `dir`.
pub fn run(path: &Path, dir: &Path, force: bool, json: bool, quiet: bool) -> Result<u8, Failure> {
    let d = load_any_design(path)?;
    if d.protocol.digital().is_none() {
        return Err(Failure::input(anyhow::anyhow!(
            "{}: protocol.kind: the C export is the digital protocol's ([protocol] kind = \"digital\"); a continuous design's gain is exported by `chaosmask synth -o FILE.h`",
            chaosmask::text::path(path)
        )));
    }
    let mut bar = Bar::new(quiet || json, &d.name);
    let r = pipeline::digital(&d, &mut bar).map_err(|e| Failure::stage(path, "synthesis failed", e))?;
    bar.finish();
    let prov = Provenance { name: &d.name, sha256: &d.source.sha256 };
    let files = match generate(&prov, &r.digital, &r.mask, &r.sigma) {
        Ok(files) => files,
        Err(e) => {
            errln!("{}: {e}", d.name);
            return Ok(EXIT_FAILED);
        }
    };
    let bytes: Vec<(&str, &[u8])> = files.iter().map(|f| (f.name.as_str(), f.text.as_bytes())).collect();
    let mut keep = vec![path.to_path_buf()];
    keep.extend(d.source.data_file_paths());
    let folder = FolderOptions { force, keep, ..FolderOptions::default() };
    let written: Vec<PathBuf> = write_folder(dir, &bytes, &folder).map_err(Failure::write)?;
    if json {
        print_json(&written)?;
    } else {
        outln!("{}: verified; wrote {} files to {}", d.name, written.len(), chaosmask::text::path(dir));
    }
    Ok(EXIT_OK)
}
