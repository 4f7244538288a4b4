//! Presentation: the row models of the tables that more than one output shows, and the one
//! number format. A table is built once from the record (typed cells, no formatting) and
//! rendered by the terminal ([`Table::to_text`]) and the Markdown report
//! ([`Table::to_markdown`]); neither renderer decides what the table holds.

use crate::analysis::{Analysis, CoordinateAnalysis};
use crate::lmi::{SolveRoute, Synthesis};
use std::fmt::Write as _;

pub use crate::text::num as fmt_num;

/// The PBH test's findings, one sentence per unobservable mode (one sentence when there is
/// none), and the cap the modes put on the synthesis form's `ell_max` when `cap` is given.
pub fn detectability_lines(
    d: &crate::numerics::pbh::Detectability,
    cap: Option<(&crate::lmi::mode_cap::ModeCap, crate::lmi::LmiForm)>,
    names: &[String],
) -> Vec<String> {
    let tol = format!("PBH test, rank tolerance {}", fmt_num(d.tolerance));
    if d.modes.is_empty() {
        return vec![format!("(Abar, Cbar) has no unobservable mode ({tol})")];
    }
    let mut out: Vec<String> = d
        .modes
        .iter()
        .map(|m| {
            let what = if m.stable { "unobservable, stable" } else { "NOT detectable: unobservable and not decaying" };
            let dim = if m.multiplicity > 1 { format!(", {} directions", m.multiplicity) } else { String::new() };
            format!(
                "{what}: mode {}, direction {}{dim} ({tol})",
                crate::text::eigenvalue(m.eigenvalue),
                crate::text::direction(&m.direction, names)
            )
        })
        .collect();
    if let Some((c, form)) = cap.filter(|(c, _)| c.decay <= 0.0) {
        out.push(format!(
            "the mode {} rules out every ell in the {} form, even ell = 0: it does not decay faster than the certified rate alpha (docs/method.md §3.5)",
            crate::text::eigenvalue(c.eigenvalue),
            form.as_str()
        ));
    } else if let Some((c, form)) = cap {
        out.push(format!(
            "the mode {} caps the {} form's ell_max at {} (= (-Re lambda - alpha) / ||E_in' v|| = {} / {}; docs/method.md §3.5)",
            crate::text::eigenvalue(c.eigenvalue),
            form.as_str(),
            fmt_num(c.ell_max),
            fmt_num(c.decay),
            fmt_num(c.weight.sqrt())
        ));
    }
    out
}

/// A bracket end with enough digits to show a tolerance of 1e-9: 10 significant digits.
pub fn fmt_precise(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return fmt_num(v);
    }
    format!("{v:.9e}")
}

/// `re +- im j` in [`fmt_num`]'s format (just `re` when real).
pub fn fmt_complex(re: f64, im: f64) -> String {
    if im == 0.0 {
        fmt_num(re)
    } else {
        format!("{} {} {}j", fmt_num(re), if im < 0.0 { "-" } else { "+" }, fmt_num(im.abs()))
    }
}

/// The box's evidence in sentences: what was measured, the extreme-value estimate and what it
/// is for, where the margin comes from, and how far the trajectories' own maxima disagree.
pub fn box_lines(b: &crate::attractor::AttractorBox) -> Vec<String> {
    let e = &b.estimate;
    let largest = b.margin.iter().copied().fold(0.0, f64::max);
    let loose = if b.converged { "" } else { " (loose: a longer horizon tightens it)" };
    let used = match b.margin_source {
        crate::attractor::MarginSource::Estimate => {
            format!(
                "the box used is the estimate, up to {} % above the measured maxima{loose}",
                fmt_num(100.0 * largest)
            )
        }
        crate::attractor::MarginSource::Design => format!(
            "the box used is the measured maxima with attractor.margin, {} %; the estimate lies up to {} % above the measured maxima{loose}",
            fmt_num(100.0 * largest),
            fmt_num(100.0 * b.bound_gap)
        ),
    };
    vec![
        format!(
            "measured maxima {} over {} trajectories of {} s",
            fmt_vec(&b.sigma_measured),
            b.trajectories,
            fmt_num(b.trajectory_horizon)
        ),
        format!(
            "estimated upper bound {} at confidence {} per coordinate, from the {} largest of {} block maxima of {} s: {}; an estimate, not a certificate",
            fmt_vec(&e.upper),
            fmt_num(1.0 - e.exceedance),
            e.fits.first().map_or(0, |f| f.m),
            e.block_maxima.first().map_or(0, Vec::len),
            fmt_num(e.block_length),
            tail_kinds(e)
        ),
        format!("{used}; the trajectories' own maxima differ by up to {} %", fmt_num(100.0 * b.disagreement)),
    ]
}

/// How each coordinate's bound was found: the end point's limit or the exponential tail's level.
fn tail_kinds(e: &crate::attractor::BoxEstimate) -> String {
    let ends = e.fits.iter().filter(|f| f.end_point_upper.is_some_and(|t| t <= f.exponential_level)).count();
    match (ends, e.fits.len() - ends) {
        (_, 0) => "an end-point limit in every coordinate".into(),
        (0, _) => format!(
            "the level a run {}x longer exceeds with that probability under an exponential tail",
            fmt_num(e.extrapolation)
        ),
        (a, b) => format!(
            "an end-point limit in {a} coordinates, an exponential tail's level for a run {}x longer in {b}",
            fmt_num(e.extrapolation)
        ),
    }
}

/// `[a, b, c]` in [`fmt_num`]'s format.
pub fn fmt_vec(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(", "))
}

/// One cell: a value and how precisely it is shown.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// Text as it is.
    Text(String),
    /// A number ([`fmt_num`]).
    Num(f64),
    /// A vector ([`fmt_vec`]).
    Vector(Vec<f64>),
    /// A certified bracket to 10 digits ([`fmt_precise`]).
    Bracket(f64, f64),
}

impl Cell {
    /// The cell's text.
    pub fn render(&self) -> String {
        match self {
            Self::Text(s) => s.clone(),
            Self::Num(v) => fmt_num(*v),
            Self::Vector(v) => fmt_vec(v),
            Self::Bracket(lo, hi) => format!("[{}, {}]", fmt_precise(*lo), fmt_precise(*hi)),
        }
    }
}

impl From<&str> for Cell {
    fn from(s: &str) -> Self {
        Self::Text(s.to_string())
    }
}

impl From<String> for Cell {
    fn from(s: String) -> Self {
        Self::Text(s)
    }
}

/// A table: a header and rows of cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column titles.
    pub header: Vec<String>,
    /// Rows, as many cells as titles.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// The table as Markdown (pipes in cells escaped).
    pub fn to_markdown(&self) -> String {
        let esc = |c: &str| c.replace('|', "\\|");
        let mut out = String::new();
        let header: Vec<String> = self.header.iter().map(|c| esc(c)).collect();
        let _ = writeln!(out, "| {} |", header.join(" | "));
        let _ = writeln!(out, "|{}|", header.iter().map(|_| "---").collect::<Vec<_>>().join("|"));
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(|c| esc(&c.render())).collect();
            let _ = writeln!(out, "| {} |", cells.join(" | "));
        }
        out.push('\n');
        out
    }

    /// The table as aligned text columns, each line indented by `indent` spaces.
    pub fn to_text(&self, indent: usize) -> String {
        let cells: Vec<Vec<String>> = std::iter::once(self.header.clone())
            .chain(self.rows.iter().map(|r| r.iter().map(Cell::render).collect()))
            .collect();
        let cols = self.header.len();
        let width: Vec<usize> = (0..cols)
            .map(|j| cells.iter().map(|r| r.get(j).map_or(0, |c| c.chars().count())).max().unwrap_or(0))
            .collect();
        let mut out = String::new();
        for r in &cells {
            let line: Vec<String> = r
                .iter()
                .enumerate()
                .map(|(j, c)| format!("{c:<w$}", w = if j + 1 < cols { width[j] } else { 0 }))
                .collect();
            let _ = writeln!(out, "{:indent$}{}", "", line.join("  ").trim_end());
        }
        out
    }
}

/// "1 box", "n boxes".
fn boxes(n: usize) -> String {
    if n == 1 { "1 box".to_string() } else { format!("{n} boxes") }
}

/// How the Lipschitz bracket was obtained, and whether it closed: "exact at a vertex",
/// "constant Jacobian", "branch and bound, N boxes" (with ", Clarke derivatives" for a mask
/// with elementary functions), and "NOT converged: ... wide" when the box budget ran out.
pub fn lipschitz_evidence(l: &crate::lipschitz::LipschitzBound) -> String {
    use crate::lipschitz::LipschitzMethod;
    let how = match (l.method, l.vertex_exact) {
        (LipschitzMethod::Constant, _) => "constant Jacobian".to_string(),
        (LipschitzMethod::BranchAndBound, Some(_)) => "exact at a vertex (affine Jacobian)".to_string(),
        (LipschitzMethod::BranchAndBound, None) => format!("branch and bound, {}", boxes(l.boxes)),
        (LipschitzMethod::BranchAndBoundClarke, _) => {
            format!("branch and bound, Clarke derivatives at kinks, {}", boxes(l.boxes))
        }
    };
    if l.converged {
        how
    } else {
        let width = if l.lower > 0.0 { (l.upper - l.lower) / l.lower } else { f64::INFINITY };
        format!("{how}; NOT converged: bracket {} % wide (the LMI uses the upper end)", fmt_num(100.0 * width))
    }
}

/// The column of one coordinate system in [`analysis_table`] ("-" where the analysis did not
/// compute the distance to unobservability).
fn coordinate_column(c: &CoordinateAnalysis) -> Vec<Cell> {
    let mut col = vec![
        Cell::Vector(c.attractor.sigma.clone()),
        Cell::Num(c.lipschitz.upper),
        Cell::Num(c.lipschitz.lower),
        Cell::Text(lipschitz_evidence(&c.lipschitz)),
    ];
    let Some(u) = &c.unobservability else {
        col.extend(std::iter::repeat_n(Cell::from("-"), 6));
        return col;
    };
    col.extend([
        Cell::Bracket(u.delta_jw.lower, u.delta_jw.upper),
        Cell::Num(u.delta_jw.omega),
        Cell::Text(format!("{:?}", u.delta_jw.method)),
        match (&u.cross_check, u.methods_agree) {
            (Some(x), agree) => Cell::Text(format!(
                "[{}, {}] ({:?}){}",
                fmt_precise(x.lower),
                fmt_precise(x.upper),
                x.method,
                if agree == Some(true) { ", agree" } else { ", DISAGREE" }
            )),
            (None, _) => "-".into(),
        },
        u.delta_c.as_ref().map_or_else(
            || "-".into(),
            |e| {
                Cell::Text(format!(
                    "[{}, {}] at lambda = {}",
                    fmt_precise(e.lower),
                    fmt_precise(e.upper),
                    fmt_complex(e.lambda[0], e.lambda[1])
                ))
            },
        ),
        c.screening.as_ref().map_or_else(
            || "-".into(),
            |sc| {
                Cell::Text(format!("{} (ratio {})", if sc.delta_exceeds_ell { "yes" } else { "no" }, fmt_num(sc.ratio)))
            },
        ),
    ]);
    col
}

/// Stages 2-4 side by side, unscaled and in the design's scaled coordinates: the Lipschitz
/// bracket, the distance to unobservability with its cross-check, Eising's distance and the
/// screening indicator.
pub fn analysis_table(a: &Analysis) -> Table {
    let labels = [
        "sigma in these coordinates",
        "ell (certified upper, used by the LMI)",
        "ell (lower, attained)",
        "ell bracket from",
        "delta_jw bracket (certified)",
        "w* (rad/s)",
        "delta_jw method",
        "cross-check",
        "delta_c (Eising, complex plane)",
        "screening delta_jw > ell",
    ];
    let un = coordinate_column(&a.unscaled);
    let sc = a.scaled.as_ref().map(coordinate_column);
    let mut header = vec!["quantity".to_string(), "unscaled".to_string()];
    if let Some(s) = &a.scaled {
        header.push(format!("scaled, S = {} ({} mode)", fmt_vec(&s.scaling.s), s.scaling.mode.as_str()));
    }
    let rows = labels
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let mut row = vec![Cell::from(*l), un[k].clone()];
            if let Some(sc) = &sc {
                row.push(sc[k].clone());
            }
            row
        })
        .collect();
    Table { header, rows }
}

/// The Lipschitz margins of both forms: the bracket of the largest `ell` each tolerates
/// (verified lower end, solver estimate), the margin `ell_max / ell`, the certificate's origin
/// and the solver's status.
pub fn margins_table(s: &Synthesis) -> Table {
    let rows = s
        .margins
        .iter()
        .map(|m| {
            vec![
                m.form.as_str().into(),
                Cell::Text(format!("[{}, {}]", fmt_num(m.ell_max_verified), fmt_num(m.ell_max_estimate))),
                Cell::Num(m.margin),
                Cell::Text(format!(
                    "certificate: {}{}",
                    m.certificate_origin.as_str(),
                    if m.limited_by_eps { "; lower bound only (eps floor or solver resolution)" } else { "" }
                )),
                match &m.evidence {
                    SolveRoute::Sdp(solver) => Cell::Text(solver.status.clone()),
                    SolveRoute::Riccati(_) => "not needed (Riccati route)".into(),
                    SolveRoute::Reduced(_) => "not needed (reduced Riccati route)".into(),
                    SolveRoute::Margin(_) => "not needed (margin certificate)".into(),
                },
            ]
        })
        .collect();
    let header = ["form", "ell_max bracket", "margin ell_max / ell", "note", "solver"];
    Table { header: header.iter().map(|h| h.to_string()).collect(), rows }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_six_significant_digits_and_tables_align() {
        assert_eq!(fmt_num(2.3949293), "2.39493");
        assert_eq!(fmt_num(0.0239493), "0.02395");
        assert_eq!(fmt_num(41754.8955), "41754.9");
        assert_eq!(fmt_num(1e-9), "1.00000e-9");
        assert_eq!(fmt_precise(0.3924614), "3.924614000e-1");
        let t = Table { header: vec!["a".into(), "bb".into()], rows: vec![vec!["x|y".into(), Cell::Num(1.5)]] };
        assert_eq!(t.to_markdown(), "| a | bb |\n|---|---|\n| x\\|y | 1.50000 |\n\n");
        assert_eq!(t.to_text(2), "  a    bb\n  x|y  1.50000\n");
    }
}
