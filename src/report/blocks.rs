//! The report's Markdown building blocks: tables of text cells, figures with captions, times
//! and spectra in the one number format.

use super::figures::Figure;
use crate::tables::{Cell, Table, fmt_complex, fmt_num};
use crate::text;
use std::fmt::Write as _;

pub(super) fn eig_fmt(v: &[[f64; 2]]) -> String {
    v.iter().map(|[re, im]| fmt_complex(*re, *im)).collect::<Vec<_>>().join(", ")
}

/// A table of text cells, appended as Markdown.
pub(super) fn table(out: &mut String, header: &[&str], rows: &[Vec<String>]) {
    let t = Table {
        header: header.iter().map(|h| h.to_string()).collect(),
        rows: rows.iter().map(|r| r.iter().map(|c| Cell::Text(c.clone())).collect()).collect(),
    };
    out.push_str(&t.to_markdown());
}

pub(super) fn figure(out: &mut String, f: Option<&Figure>) {
    if let Some(f) = f {
        let _ = writeln!(out, "![{}]({})\n\n*{}*\n", f.caption, f.file, f.caption);
    }
}

pub(super) fn opt_t(v: Option<f64>) -> String {
    v.map_or("never".into(), |t| format!("{} s", fmt_num(t)))
}

/// The provenance table: the design file, its hash, each data file with its hash, the versions.
pub(super) fn provenance(o: &mut String, d: &crate::design::Design) {
    let _ = writeln!(o, "## Provenance\n");
    let mut rows = vec![
        vec!["design file".into(), text::markdown_inline(&d.source.path.to_string_lossy())],
        vec!["design SHA-256".into(), format!("`{}`", d.source.sha256)],
    ];
    for f in &d.source.data_files {
        rows.push(vec![
            format!("data file {}", text::markdown_inline(&f.key)),
            format!("{}, SHA-256 `{}`", text::markdown_inline(&f.path.to_string_lossy()), f.sha256),
        ]);
    }
    rows.extend([
        vec!["chaosmask".into(), env!("CARGO_PKG_VERSION").into()],
        vec![
            "faer / clarabel / nalgebra / argmin / plotters".into(),
            format!(
                "{} / {} / {} / {} / {}",
                env!("CHAOSMASK_DEP_FAER"),
                env!("CHAOSMASK_DEP_CLARABEL"),
                env!("CHAOSMASK_DEP_NALGEBRA"),
                env!("CHAOSMASK_DEP_ARGMIN"),
                env!("CHAOSMASK_DEP_PLOTTERS")
            ),
        ],
        vec!["compiler".into(), env!("CHAOSMASK_RUSTC").into()],
    ]);
    table(o, &["item", "value"], &rows);
}
