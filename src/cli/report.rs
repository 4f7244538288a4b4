//! `chaosmask report DESIGN [-o DIR]`

use super::progress::Bar;
use super::{EXIT_OK, Failure, load_design};
use chaosmask::analysis::AnalysisSettings;
use chaosmask::pipeline;
use chaosmask::report::{ReportInputs, build, write};
use chaosmask::sim::SimOptions;
use std::path::{Path, PathBuf};

/// Options of `report`.
pub struct Options {
    pub output: Option<PathBuf>,
    pub quiet: bool,
    pub json: bool,
}

/// Writes the report of each design into its folder.
pub fn run(paths: &[PathBuf], opts: &Options) -> Result<u8, Failure> {
    if opts.output.is_some() && paths.len() > 1 {
        return Err(Failure::input(anyhow::anyhow!("-o DIR takes a single design")));
    }
    let mut listing = Vec::new();
    for p in paths {
        let d = load_design(p)?;
        let dir = opts.output.clone().unwrap_or_else(|| Path::new("reports").join(d.file_stem()));
        let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
        let full = pipeline::full(&d, &AnalysisSettings::default(), &SimOptions::default(), &mut bar).map_err(|e| {
            Failure::failed(
                anyhow::Error::new(e)
                    .context(format!("{}: analysis failed; no report written", chaosmask::text::path(p))),
            )
        })?;
        bar.begin_stage("rendering the report");
        let inputs = ReportInputs {
            design: &d,
            synth: &full.synth,
            sim: full.sim.as_ref().ok(),
            sim_error: full.sim.as_ref().err().map(ToString::to_string),
            tradeoff: &full.tradeoff,
            summary: &full.design_summary,
        };
        let report = build(&inputs).map_err(|e| {
            Failure::failed(anyhow::Error::new(e).context(format!("{}: no report written", chaosmask::text::path(p))))
        })?;
        let files =
            write(&report, &dir).map_err(|e| Failure::failed(anyhow::Error::new(e).context("report incomplete")))?;
        bar.finish();
        let verdict = full.synth.synthesis.outcome.status().as_str();
        if opts.json {
            listing.push(serde_json::json!({ "design": d.name, "status": verdict, "directory": dir, "files": files }));
        } else {
            println!(
                "{}: {verdict}; report written to {}/report.md ({} files)",
                d.name,
                chaosmask::text::path(&dir),
                files.len()
            );
            if let Err(e) = &full.sim {
                println!("  no simulation: {e}");
            }
        }
    }
    if opts.json {
        super::print_json(&listing)?;
    }
    Ok(EXIT_OK)
}
