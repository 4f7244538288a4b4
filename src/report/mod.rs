//! Stage 8: the design report (Markdown with inline SVG figures, and gains.json) a reviewer can
//! check. [`build`] renders results already computed; [`write`] puts the files in place only
//! after every one of them has been rendered, each by an atomic rename.

pub mod chart;
pub mod figures;
mod markdown;

pub use markdown::{fmt_num, fmt_precise};

use crate::design::Design;
use crate::export::{GainFormat, gain_file, render};
use crate::lmi::tradeoff::TradeoffRow;
use crate::output::{WriteError, write_atomic};
use crate::pipeline::SynthReport;
use crate::sim::Simulation;
use crate::system::summarize;
use figures::Figure;
use std::path::{Path, PathBuf};

/// What the report renders.
pub struct ReportInputs<'a> {
    /// The design.
    pub design: &'a Design,
    /// Analysis and synthesis.
    pub synth: &'a SynthReport,
    /// The simulation, when it ran.
    pub sim: Option<&'a Simulation>,
    /// Why there is no simulation, when there is none.
    pub sim_error: Option<String>,
    /// The decay-rate trade-off table.
    pub tradeoff: &'a [TradeoffRow],
    /// Hints for an infeasible design.
    pub advice: Vec<String>,
}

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
    let mut figs = vec![
        figures::attractor(a, names).map_err(ReportError::Figure)?,
        figures::distance(a).map_err(ReportError::Figure)?,
    ];
    if let Some(b) = &i.synth.beta_search {
        figs.push(figures::beta_search(b).map_err(ReportError::Figure)?);
    }
    if let Some(sim) = i.sim {
        figs.push(figures::no_attack(sim, names).map_err(ReportError::Figure)?);
        figs.push(figures::eavesdrop(sim).map_err(ReportError::Figure)?);
        for f in [figures::replay(sim), figures::fdi(sim), figures::visibility(sim), figures::roc(sim)] {
            if let Some(f) = f.map_err(ReportError::Figure)? {
                figs.push(f);
            }
        }
    }
    let summary = summarize(i.design)?;
    let markdown = markdown::render(i, &summary, &figs);
    let gains_json = gain_file(i.design, i.synth).ok().map(|g| render(&g, i.design, i.synth, GainFormat::Json));
    Ok(Report { markdown, figures: figs, gains_json })
}

/// Writes the report into `dir`; returns the files written.
pub fn write(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, WriteError> {
    let mut written = Vec::new();
    for f in &report.figures {
        let p = dir.join(&f.file);
        write_atomic(&p, f.svg.as_bytes())?;
        written.push(p);
    }
    let gains = dir.join("gains.json");
    match &report.gains_json {
        Some(g) => {
            write_atomic(&gains, g.as_bytes())?;
            written.push(gains);
        }
        // A stale gain file from an earlier feasible run must not survive beside this report.
        None => {
            if gains.exists() {
                std::fs::remove_file(&gains).map_err(|source| WriteError { path: gains.clone(), source })?;
            }
        }
    }
    let md = dir.join("report.md");
    write_atomic(&md, report.markdown.as_bytes())?;
    written.push(md);
    Ok(written)
}
