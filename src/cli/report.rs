//! `chaosmask report DESIGN... [-o DIR] [--force] [--json]`

use super::progress::Bar;
use super::{EXIT_FAILED, EXIT_OK, Failure, load_any_design};
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::Design;
use chaosmask::output::{FolderOptions, WriteError, WriteErrorKind, check_folder};
use chaosmask::pipeline;
use chaosmask::report::{ReportInputs, build, write};
use chaosmask::sim::SimOptions;
use std::path::{Path, PathBuf};

/// Options of `report`.
pub struct Options {
    pub output: Option<PathBuf>,
    pub quiet: bool,
    pub json: bool,
    pub force: bool,
}

/// Loads every design and decides every folder before any work: two designs whose folders
/// coincide, and a folder chaosmask will not replace, are refused (exit 2).
/// Each design's data files join the inputs `folder` keeps, so that no report replaces a folder
/// holding one.
fn plan(paths: &[PathBuf], opts: &Options, folder: &mut FolderOptions) -> Result<Vec<(Design, PathBuf)>, Failure> {
    let mut planned: Vec<(Design, PathBuf)> = Vec::new();
    for (i, p) in paths.iter().enumerate() {
        let d = load_any_design(p)?;
        folder.keep.extend(d.source.data_file_paths());
        let dir = opts.output.clone().unwrap_or_else(|| Path::new("reports").join(d.file_stem()));
        if let Some(j) = planned.iter().position(|(_, other)| *other == dir) {
            let (first, second) = (chaosmask::text::path(&paths[j]), chaosmask::text::path(&paths[i]));
            return Err(Failure::write(WriteError::new(&dir, WriteErrorKind::Collision { first, second })));
        }
        check_folder(&dir, folder).map_err(Failure::write)?;
        planned.push((d, dir));
    }
    Ok(planned)
}

/// Writes the report of each design into its folder. Exit 1 (after every report is written) when
/// a design is not feasible or its simulation did not complete, as for `synth` and `simulate`.
pub fn run(paths: &[PathBuf], opts: &Options) -> Result<u8, Failure> {
    if opts.output.is_some() && paths.len() > 1 {
        return Err(Failure::input(anyhow::anyhow!("-o DIR takes a single design")));
    }
    let mut folder = FolderOptions { force: opts.force, keep: paths.to_vec(), ..FolderOptions::default() };
    let mut listing = Vec::new();
    let mut failed = false;
    for ((d, dir), p) in plan(paths, opts, &mut folder)?.into_iter().zip(paths) {
        let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
        if d.protocol.digital().is_some() {
            let (files, why_not) = digital_report(&d, p, &dir, &folder, &mut bar)?;
            bar.finish();
            failed |= why_not.is_some();
            let verdict = if why_not.is_none() { "feasible" } else { "not verified" };
            if opts.json {
                listing
                    .push(serde_json::json!({ "design": d.name, "status": verdict, "directory": dir, "files": files }));
            } else {
                outln!(
                    "{}: {verdict} (digital protocol); report written to {}/report.md ({} files)",
                    d.name,
                    chaosmask::text::path(&dir),
                    files.len()
                );
                if let Some(why) = why_not {
                    outln!("  not verified: {why}");
                }
            }
            continue;
        }
        let full = pipeline::full(&d, &AnalysisSettings::default(), &SimOptions::default(), &mut bar)
            .map_err(|e| Failure::stage(p, "analysis failed; no report written", e))?;
        if let Err(e) = &full.sim
            && e.is_input()
        {
            let file = chaosmask::text::path(p);
            // The message starts with the key path.
            return Err(Failure::input(anyhow::anyhow!("{file}: {e}; no report written")));
        }
        bar.begin_stage("rendering the report");
        let inputs = ReportInputs::from_full(&d, &full);
        let report = build(&inputs).map_err(|e| {
            Failure::failed(anyhow::Error::new(e).context(format!("{}: no report written", chaosmask::text::path(p))))
        })?;
        let files = write(&report, &dir, &folder).map_err(Failure::write)?;
        bar.finish();
        let status = full.synth.synthesis.outcome.status();
        failed |= status != chaosmask::lmi::LmiStatus::Feasible || full.sim.is_err();
        let verdict = status.as_str();
        if opts.json {
            listing.push(serde_json::json!({ "design": d.name, "status": verdict, "directory": dir, "files": files }));
        } else {
            outln!(
                "{}: {verdict}; report written to {}/report.md ({} files)",
                d.name,
                chaosmask::text::path(&dir),
                files.len()
            );
            if let Err(e) = &full.sim {
                outln!("  no simulation: {e}");
            }
        }
    }
    if opts.json {
        super::print_json(&listing)?;
    }
    Ok(if failed { EXIT_FAILED } else { EXIT_OK })
}

/// The report of a digital design: its run, then the files; returns them and, when the design
/// is not verified, why.
fn digital_report(
    d: &Design,
    p: &Path,
    dir: &Path,
    folder: &FolderOptions,
    bar: &mut Bar,
) -> Result<(Vec<PathBuf>, Option<String>), Failure> {
    let file = chaosmask::text::path(p);
    let full =
        pipeline::digital_full(d, bar).map_err(|e| Failure::stage(p, "analysis failed; no report written", e))?;
    bar.begin_stage("rendering the report");
    let report = chaosmask::report::build_digital(d, &full)
        .map_err(|e| Failure::failed(anyhow::Error::new(e).context(format!("{file}: no report written"))))?;
    let files = write(&report, dir, folder).map_err(Failure::write)?;
    let d = &full.report.digital;
    Ok((files, (!d.feasible).then(|| chaosmask::digital::describe::WhyNot(d).to_string())))
}
