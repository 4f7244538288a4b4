//! Stage 8: the design report (Markdown with inline SVG figures, and gains.json) a reviewer can
//! check. [`build`] renders results already computed; [`write()`] puts the files in place only
//! after every one of them has been rendered, each by an atomic rename.

mod blocks;
pub mod chart;
pub mod figures;
mod inputs;
mod lmi_section;
mod markdown;
mod sim_section;

pub use inputs::ReportInputs;

pub use crate::tables::{fmt_num, fmt_precise};

use crate::export::{GainFormat, gain_file, render};
use crate::output::{WriteError, write_atomic};
use figures::Figure;
use std::path::{Path, PathBuf};

/// The rendered report.
#[derive(Clone, Debug)]
pub struct Report {
    /// report.md.
    pub markdown: String,
    /// The figures.
    pub figures: Vec<Figure>,
    /// gains.json (only for a feasible design).
    pub gains_json: Option<String>,
}

/// Why a report could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure failed to render.
    #[error("figure not rendered: {0}")]
    Figure(String),
    /// The summary failed.
    #[error("numerical failure: {0}")]
    Numerics(#[from] crate::numerics::linalg::NoConvergence),
}

/// Renders report.md, the figures and gains.json in memory.
pub fn build(i: &ReportInputs<'_>) -> Result<Report, ReportError> {
    let names = &i.design.mask.states;
    let a = &i.synth.analysis;
    let mut figs = vec![figures::attractor(a, names).map_err(ReportError::Figure)?];
    figs.extend(figures::distance(a).map_err(ReportError::Figure)?);
    if let Some(b) = &i.synth.beta_search {
        figs.push(figures::beta_search(b).map_err(ReportError::Figure)?);
    }
    if let Some(sim) = i.sim {
        figs.push(figures::no_attack(sim, names).map_err(ReportError::Figure)?);
        figs.push(figures::eavesdrop(sim).map_err(ReportError::Figure)?);
        figs.extend(figures::replay(sim).map_err(ReportError::Figure)?);
        figs.extend(figures::fdi(sim).map_err(ReportError::Figure)?);
        for f in [figures::visibility(sim), figures::roc(sim)] {
            if let Some(f) = f.map_err(ReportError::Figure)? {
                figs.push(f);
            }
        }
    }
    let markdown = markdown::render(i, &figs);
    let gains_json = gain_file(i.design, i.synth).ok().map(|g| render(&g, i.design, i.synth, GainFormat::Json));
    Ok(Report { markdown, figures: figs, gains_json })
}

/// Writes the report into `dir`; returns the files written. Everything goes to a sibling
/// temporary folder first, which then replaces `dir` in two renames: a failure leaves the old
/// report (or nothing) in place, never a mix of old and new files or a partial one.
pub fn write(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, WriteError> {
    let err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| WriteError { path: path.clone(), source }
    };
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "report".into());
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(err(&parent))?;
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    let result = (|| {
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(err(&tmp))?;
        }
        std::fs::create_dir(&tmp).map_err(err(&tmp))?;
        let mut names = Vec::new();
        for f in &report.figures {
            write_atomic(&tmp.join(&f.file), f.svg.as_bytes())?;
            names.push(f.file.clone());
        }
        if let Some(g) = &report.gains_json {
            write_atomic(&tmp.join("gains.json"), g.as_bytes())?;
            names.push("gains.json".into());
        }
        write_atomic(&tmp.join("report.md"), report.markdown.as_bytes())?;
        names.push("report.md".into());
        if dir.exists() {
            std::fs::rename(dir, &old).map_err(err(dir))?;
        }
        if let Err(source) = std::fs::rename(&tmp, dir) {
            // Put the old report back.
            let _ = std::fs::rename(&old, dir);
            return Err(WriteError { path: dir.to_path_buf(), source });
        }
        let _ = std::fs::remove_dir_all(&old);
        Ok(names.into_iter().map(|n| dir.join(n)).collect())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}
