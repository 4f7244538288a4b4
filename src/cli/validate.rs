//! `chaosmask validate DESIGN...`

use super::{EXIT_OK, Failure, load_any_design, print_json_results};
use chaosmask::system::{DesignSummary, summarize};
use chaosmask::text::Number;
use std::path::PathBuf;

fn fmt_eigs(e: &[[f64; 2]]) -> String {
    e.iter()
        .map(|[re, im]| {
            if *im == 0.0 {
                format!("{re:.4}", re = Number::of(re))
            } else {
                format!("{re:.4}{im:+.4}j", re = Number::of(re), im = Number::of(im))
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn print_text(s: &DesignSummary, names: &[String]) -> Result<(), Failure> {
    outln!("{}: valid", s.name);
    outln!(
        "  plant: nx = {}, nu = {}, ny = {}; mask: nxi = {}; extended n = {}",
        s.nx,
        s.nu,
        s.ny,
        s.nxi,
        s.nx + s.nxi
    );
    outln!("  eig(A)    = {}", fmt_eigs(&s.eig_a));
    outln!("  eig(Phi)  = {}", fmt_eigs(&s.eig_phi));
    if let Some(e) = &s.eig_a_bk {
        outln!("  eig(A-BK) = {}", fmt_eigs(e));
    }
    for (i, p) in s.phi.iter().enumerate() {
        outln!("  phi[{}] = {p}", i + 1);
    }
    outln!(
        "  observability rank of (Abar, Cbar): {} of {}{}",
        s.observability_rank,
        s.nx + s.nxi,
        if s.observable { "" } else { "  (NOT observable)" }
    );
    for line in chaosmask::tables::detectability_lines(&s.detectability, None, names) {
        // A mode that does not decay makes every synthesis infeasible: the one warning here.
        let warn = if line.starts_with("NOT detectable") { "warning: " } else { "" };
        outln!("  {warn}{line}");
    }
    outln!("  sha256: {}", s.sha256);
    for f in &s.data_files {
        outln!("  data file {}: {}, sha256: {}", f.key, chaosmask::text::path(&f.path), f.sha256);
    }
    Ok(())
}

/// Validates every design; the first invalid file stops with exit code 2.
pub fn run(paths: &[PathBuf], json: bool) -> Result<u8, Failure> {
    let mut summaries = Vec::new();
    for p in paths {
        let d = load_any_design(p)?;
        let s = summarize(&d).map_err(Failure::failed)?;
        if !json {
            print_text(&s, &d.extended_state_names())?;
        }
        summaries.push(s);
    }
    if json {
        print_json_results(&summaries)?;
    }
    Ok(EXIT_OK)
}
