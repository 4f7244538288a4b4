//! Stage 8: the design report (Markdown with inline SVG figures, and gains.json) a reviewer can
//! check. [`build`] renders results already computed; [`write()`] puts the files in place only
//! after every one of them has been rendered, as one folder swapped in atomically (see
//! [`crate::output`]).

mod blocks;
pub mod chart;
mod digital;
pub mod figures;
mod inputs;
mod key_section;
mod lmi_section;
mod markdown;
mod rendered;
mod sim_section;

pub use digital::build_digital;
pub use inputs::ReportInputs;
pub use rendered::{Report, ReportError};

pub use crate::tables::{fmt_num, fmt_precise};

use crate::export::{GainFormat, gain_file, render};
use crate::output::{FolderOptions, WriteError, write_folder};
use std::path::{Path, PathBuf};

/// Renders report.md, the figures and gains.json in memory.
pub fn build(i: &ReportInputs<'_>) -> Result<Report, ReportError> {
    let names = &i.design.mask.states;
    let a = &i.synth.analysis;
    let mut figs = vec![figures::attractor(a, names).map_err(ReportError::Figure)?];
    figs.extend(figures::distance(a).map_err(ReportError::Figure)?);
    if let Some(b) = &i.synth.beta_search {
        figs.push(figures::beta_search(b).map_err(ReportError::Figure)?);
    }
    if let Some(d) = &i.synth.diagonal_search {
        figs.push(figures::diagonal_search(d).map_err(ReportError::Figure)?);
    }
    if let Some(sim) = i.sim {
        figs.push(figures::no_attack(sim, names).map_err(ReportError::Figure)?);
        figs.push(figures::eavesdrop(sim).map_err(ReportError::Figure)?);
        figs.extend(figures::replay(sim).map_err(ReportError::Figure)?);
        figs.extend(figures::fdi(sim).map_err(ReportError::Figure)?);
        for f in [figures::visibility(sim), figures::roc(sim), figures::roc_stealthy(sim)] {
            if let Some(f) = f.map_err(ReportError::Figure)? {
                figs.push(f);
            }
        }
    }
    if let Some(Ok(k)) = &i.key {
        figs.extend(key_section::key_figures(k).map_err(ReportError::Figure)?);
    }
    let markdown = markdown::render(i, &figs);
    let gains_json = gain_file(i.design, i.synth).ok().map(|g| render(&g, i.design, i.synth, GainFormat::Json));
    Ok(Report { markdown, figures: figs, gains_json })
}

/// Writes the report into the folder `dir` with [`write_folder`]: the new folder (with its
/// manifest) replaces `dir` atomically, and only when `dir` is new, empty or an earlier chaosmask
/// report (or `opts.force`); returns the files written (the manifest not included).
pub fn write(report: &Report, dir: &Path, opts: &FolderOptions) -> Result<Vec<PathBuf>, WriteError> {
    let mut files: Vec<(&str, &[u8])> = report.figures.iter().map(|f| (f.file.as_str(), f.svg.as_bytes())).collect();
    if let Some(g) = &report.gains_json {
        files.push(("gains.json", g.as_bytes()));
    }
    files.push(("report.md", report.markdown.as_bytes()));
    write_folder(dir, &files, opts)
}
