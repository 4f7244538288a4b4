//! The Markdown design report: every stage's result with its evidence, in tables, with the
//! figures inline and the provenance at the end. It renders results; it computes nothing.

use super::blocks::{eig_fmt, figure, table};
use super::figures::Figure;
use super::inputs::{Ctx, ReportInputs};
use super::{lmi_section, sim_section};
use crate::beta_search::BetaSearch;
use crate::design::SearchObjective;
use crate::tables::{analysis_table, fmt_num, fmt_vec};
use crate::text;
use crate::text::Number;
use std::fmt::Write as _;

/// Renders the report.
pub fn render(i: &ReportInputs<'_>, figs: &[Figure]) -> String {
    let c = Ctx { i, figs };
    let (d, r) = (i.design, i.synth);
    let mut o = String::new();
    let _ = writeln!(o, "# Design report: {}\n", text::markdown_name(&d.name));
    let verdict = r.status();
    let _ = writeln!(
        o,
        "Contents: the design; attractor box; Lipschitz bound and distance to unobservability;{} observer LMI and its independent verification; verification by simulation; provenance.\n",
        if r.beta_search.is_some() || r.diagonal_search.is_some() { " scaling search;" } else { "" }
    );
    match r.evidence_gap() {
        None => {
            let _ = writeln!(o, "**Verdict ({}):** {}\n", verdict.as_str(), r.synthesis.outcome);
        }
        Some(gap) => {
            let _ = writeln!(
                o,
                "**Verdict ({}):** {gap}; the LMI for the measured box: {}\n",
                verdict.as_str(),
                r.synthesis.outcome
            );
        }
    }
    let description = text::markdown_quote(&d.description);
    if !description.is_empty() {
        let _ = writeln!(o, "The design file's description, quoted as literal text:\n\n{description}\n");
    }
    let sections: [fn(&mut String, &Ctx<'_>); 8] = [
        design_section,
        attractor_section,
        analysis_section,
        beta_search_section,
        lmi_section::lmi_section,
        sim_section::simulation_section,
        super::key_section::key_section,
        provenance_section,
    ];
    for section in sections {
        section(&mut o, &c);
    }
    o
}

/// The design: dimensions, spectra, phi, observability.
fn design_section(o: &mut String, c: &Ctx<'_>) {
    let summary = c.i.summary;
    let _ = writeln!(o, "## The design\n");
    table(
        o,
        &["quantity", "value"],
        &[
            vec![
                "plant states nx / inputs nu / outputs ny".into(),
                format!("{} / {} / {}", summary.nx, summary.nu, summary.ny),
            ],
            vec!["mask states nxi / extended n".into(), format!("{} / {}", summary.nxi, summary.nx + summary.nxi)],
            vec!["eig(A)".into(), eig_fmt(&summary.eig_a)],
            vec!["eig(Phi)".into(), eig_fmt(&summary.eig_phi)],
            vec!["eig(A - B K)".into(), summary.eig_a_bk.as_ref().map_or("-".into(), |e| eig_fmt(e))],
            vec!["phi (as parsed)".into(), summary.phi.iter().map(|p| format!("`{p}`")).collect::<Vec<_>>().join(", ")],
            vec![
                "observability rank of (Abar, Cbar)".into(),
                format!("{} of {}", summary.observability_rank, summary.nx + summary.nxi),
            ],
        ],
    );
}

/// The attractor box and its evidence.
fn attractor_section(o: &mut String, c: &Ctx<'_>) {
    let (d, a) = (c.i.design, &c.i.synth.analysis);
    let fig_of = |name: &str| c.figure(name);
    let b = &a.attractor;
    let _ = writeln!(o, "## Attractor box\n");
    let _ = writeln!(
        o,
        "The mask is integrated with Dormand-Prince 5(4) (rtol {}, atol {}) from {} starts (xi0 and xi0 moved by a relative {}), each over a transient of {} s and then {} s of the horizon of {} s; the measured box is max |xi_i| over the dense output (peaks between steps included), and the box used is its extreme-value estimate unless the design file gives a margin (docs/method.md §10).\n",
        fmt_num(d.attractor.rtol),
        fmt_num(d.attractor.atol),
        b.trajectories,
        fmt_num(d.attractor.start_offset),
        fmt_num(d.attractor.transient),
        fmt_num(b.trajectory_horizon),
        fmt_num(d.attractor.horizon)
    );
    table(
        o,
        &["quantity", "value"],
        &[
            vec!["sigma (used, unscaled)".into(), fmt_vec(&b.sigma)],
            vec!["accepted / rejected steps".into(), format!("{} / {}", b.steps.accepted, b.steps.rejected)],
            vec![
                "largest Lyapunov exponent (1/s), standard error over blocks".into(),
                format!(
                    "{} +- {} ({} blocks)",
                    fmt_num(b.lyapunov.exponent),
                    fmt_num(b.lyapunov.std_error),
                    b.lyapunov.blocks.len()
                ),
            ],
            vec![
                "e-foldings over the horizon / box crossings".into(),
                format!("{} / {}", fmt_num(b.lyapunov.lyapunov_times), fmt_num(b.lyapunov.crossings)),
            ],
            vec!["mask dynamics".into(), format!("**{}**", b.lyapunov.dynamics.as_str())],
        ],
    );
    for line in crate::tables::box_lines(b) {
        let _ = writeln!(o, "- {line}");
    }
    match &c.i.long_run {
        Ok(l) => {
            let verdict = match (l.exceeds_estimate.is_empty(), l.exceeds_box.is_empty()) {
                (true, true) => "within the estimated upper bound and the box used in every coordinate".to_string(),
                (true, false) => format!(
                    "within the estimated upper bound, but beyond the box used in {} coordinate(s): attractor.margin is too small",
                    l.exceeds_box.len()
                ),
                (false, _) => format!(
                    "**beyond the estimated upper bound in {} coordinate(s)**: the estimate failed here; {}",
                    l.exceeds_estimate.len(),
                    if d.mask.saturate {
                        "lengthen the horizon (the saturated mask keeps the observer's guarantee)"
                    } else {
                        "lengthen the horizon or saturate the mask ([mask] saturate = true)"
                    }
                ),
            };
            let _ = writeln!(
                o,
                "- check: a run {}x longer (same starts, {} s each) reached {}, {verdict}",
                fmt_num(l.factor),
                fmt_num(l.factor * b.trajectory_horizon),
                fmt_vec(&l.sigma_long)
            );
        }
        Err(e) => {
            let _ = writeln!(o, "- check: the longer run of the mask failed: {}", crate::text::markdown_inline(e));
        }
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "{}\n", b.lyapunov);
    for w in &b.warnings {
        let _ = writeln!(o, "> warning: {w}\n");
    }
    figure(o, fig_of("attractor.svg"));
}

/// The Lipschitz bound and the distance to unobservability, unscaled and scaled.
fn analysis_section(o: &mut String, c: &Ctx<'_>) {
    let a = &c.i.synth.analysis;
    let fig_of = |name: &str| c.figure(name);
    let _ = writeln!(o, "## Lipschitz bound and distance to unobservability\n");
    let _ = writeln!(
        o,
        "ell is the certified upper bound of sup ||J_phi|| over the whole box (interval branch and bound on the exact polynomial Jacobian, with interval forward-mode gradients and Clarke's generalised derivative at kinks for elementary functions; the row \"ell bracket from\" says which, and whether the bracket closed); the LMI always uses it. delta_jw is the paper's Lemma 1 quantity as a certified bracket, cross-checked by the other method; delta_c is Eising's distance over the complex plane. delta_jw > ell is a screening figure only: the LMI decides.\n"
    );
    o.push_str(&analysis_table(a).to_markdown());
    let synthesis = &c.i.synth.synthesis;
    let cap = synthesis.mode_cap.as_ref().map(|m| (m, synthesis.form));
    let names = c.i.design.extended_state_names();
    for line in crate::tables::detectability_lines(&a.design_coordinates().detectability, cap, &names) {
        let _ = writeln!(o, "- Detectability: {line}.");
    }
    o.push('\n');
    if let (Some(s), Some(other)) = (&a.scaled, &a.scaled_other_mode) {
        let mode = match s.scaling.mode {
            crate::design::ScalingMode::Mask => "coordinates",
            crate::design::ScalingMode::Coordinates => "mask",
        };
        let _ = writeln!(
            o,
            "With the same S in \"{mode}\" mode: delta_jw in [{}, {}] at w* = {}.\n",
            fmt_num(other.delta_jw.lower),
            fmt_num(other.delta_jw.upper),
            fmt_num(other.delta_jw.omega)
        );
    }
    figure(o, fig_of("distance.svg"));
}

/// The points of a one-coordinate search as table rows (a `||L||` column for the gain objective).
fn beta_rows(bs: &BetaSearch) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let gain = matches!(bs.objective, SearchObjective::Gain { .. });
    let rows = bs
        .points
        .iter()
        .map(|p| {
            let mut row = vec![
                fmt_num(p.beta),
                fmt_num(p.ell),
                format!(
                    "{}{}{}",
                    fmt_num(p.margin),
                    if p.limited_by_eps { " (>=, eps floor)" } else { "" },
                    if p.resolved || p.limited_by_eps { "" } else { " (loose)" }
                ),
                fmt_num(p.margin_estimate),
                fmt_num(p.delta_upper),
            ];
            if gain {
                row.push(p.gain_norm.map_or("-".into(), fmt_num));
            }
            row
        })
        .collect();
    let mut head = vec!["beta", "ell", "verified margin", "estimated margin", "delta_jw"];
    if gain {
        head.push("exported ||L||");
    }
    (head, rows)
}

/// What the search optimised, in words.
fn objective_words(o: SearchObjective) -> String {
    match o {
        SearchObjective::Margin => "the largest verified margin".into(),
        SearchObjective::Gain { target_margin } => format!(
            "the smallest exported ||L|| among the points whose verified margin is at least {}",
            fmt_num(target_margin)
        ),
    }
}

/// The scaling search, when one ran.
fn beta_search_section(o: &mut String, c: &Ctx<'_>) {
    let (d, r) = (c.i.design, c.i.synth);
    let fig_of = |name: &str| c.figure(name);
    if let Some(bs) = &r.beta_search {
        let _ = writeln!(o, "## Beta search\n");
        let _ = writeln!(
            o,
            "S = diag(1, .., 1/beta, .., 1) on {} ({} mode), searched for {}; margin and ell recomputed at each beta. Chosen beta = {} with margin {}{} ({} points, {} s).\n",
            d.mask.states[bs.coordinate],
            bs.mode.as_str(),
            objective_words(bs.objective),
            fmt_num(bs.beta),
            fmt_num(bs.margin),
            bs.gain_norm.map_or(String::new(), |g| format!(" and ||L|| = {}", fmt_num(g))),
            bs.points.len(),
            fmt_num(bs.seconds)
        );
        let (head, rows) = beta_rows(bs);
        table(o, &head, &rows);
        let _ = writeln!(o, "How beta was chosen: {}.\n", text::markdown_inline(&bs.choice_note()));
        figure(o, fig_of("beta_search.svg"));
    }
    if let Some(ds) = &r.diagonal_search {
        let _ = writeln!(o, "## Diagonal scaling search\n");
        let _ = writeln!(
            o,
            "S = diag(1/beta_1, .., 1/beta_n) ({} mode), searched for {} by cyclic coordinate search from S = I: each step searches one coordinate's beta with the others held, and moves it only when the objective improves by more than {:.0} %. {}.\n",
            ds.mode.as_str(),
            objective_words(ds.objective),
            Number::of(100.0 * ds.lines.first().map_or(0.0, |l| l.search.choice_tol)),
            text::markdown_inline(&ds.note())
        );
        let rows: Vec<Vec<String>> = ds
            .lines
            .iter()
            .map(|l| {
                let b = &l.search;
                vec![
                    l.sweep.to_string(),
                    text::markdown_name(&d.mask.states[b.coordinate]),
                    fmt_num(b.beta),
                    fmt_num(b.margin),
                    b.gain_norm.map_or("-".into(), fmt_num),
                    if l.accepted { "moved".into() } else { "kept".into() },
                ]
            })
            .collect();
        table(o, &["pass", "coordinate", "beta chosen", "verified margin", "exported ||L||", "step"], &rows);
        figure(o, fig_of("diagonal_search.svg"));
    }
}

/// Provenance: file, hash, versions.
fn provenance_section(o: &mut String, c: &Ctx<'_>) {
    super::blocks::provenance(o, c.i.design);
}
