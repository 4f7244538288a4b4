//! The report's LMI section: the verdict and its certificate, the margins of both forms, the
//! gain, the min-gain search, the other scaling mode, the decay-rate trade-off and the hints.

use super::blocks::{eig_fmt, table};
use super::inputs::Ctx;
use crate::lmi::{Route, SolveRoute};
use crate::tables::fmt_num;
use crate::tables::margins_table;
use std::fmt::Write as _;

/// The LMI verdict, its certificate, the margins, the gain and the trade-off.
pub(super) fn lmi_section(o: &mut String, c: &Ctx<'_>) {
    let (i, d, r) = (c.i, c.i.design, c.i.synth);
    let s = &r.synthesis;
    let out = &s.outcome;
    let _ = writeln!(o, "## Observer LMI and independent verification\n");
    let _ = writeln!(
        o,
        "Form **{}**, objective **{}**{}; strictness eps = {}; certified decay rate alpha = {}; ell = {}.\n",
        s.form.as_str(),
        s.objective.as_str(),
        if s.given_gain { " (the design's given gain is checked, not synthesised)" } else { "" },
        fmt_num(s.eps),
        fmt_num(s.decay_rate),
        fmt_num(s.ell)
    );
    let cert = out.checked_point();
    table(
        o,
        &["quantity", "value"],
        &[
            vec!["status".into(), format!("**{}**", out.status().as_str())],
            match &out.route {
                SolveRoute::Sdp(solver) => vec![
                    "Clarabel status / iterations / time".into(),
                    format!("{} / {} / {} s", solver.status, solver.iterations, fmt_num(solver.solve_time)),
                ],
                SolveRoute::Riccati(r) => vec![
                    "Riccati route: rho / kappa / equations / time".into(),
                    format!("{} / {} / {} / {} s", fmt_num(r.rho), fmt_num(r.kappa), r.equations, fmt_num(r.seconds)),
                ],
                SolveRoute::Reduced(r) => vec![
                    "reduced Riccati route: equations / time".into(),
                    format!("{} / {} s", r.equations, fmt_num(r.seconds)),
                ],
                SolveRoute::Margin(e) => vec![
                    "margin certificate: verified ell_max / origin / the feasibility solve's end".into(),
                    format!("{} / {} / {}", fmt_num(e.ell_max_verified), e.origin, e.superseded),
                ],
            },
            vec![
                "max eig(LMI), allowed below".into(),
                cert.map_or("-".into(), |c| format!("{} < {}", fmt_num(c.max_eig_lmi), fmt_num(-c.tol_lmi))),
            ],
            vec![
                "min eig(P), allowed above".into(),
                cert.map_or("-".into(), |c| format!("{} > {}", fmt_num(c.min_eig_p), fmt_num(c.tol_p))),
            ],
            vec!["cond(P)".into(), cert.map_or("-".into(), |c| fmt_num(c.max_eig_p / c.min_eig_p))],
            vec![
                "infeasibility certificate".into(),
                out.dual().map_or("-".into(), |c| {
                    format!(
                        "b'z = {}, ||A'z|| = {}, excludes ||(P, N)||_1 < {} ({})",
                        fmt_num(c.b_dot_z),
                        fmt_num(c.residual),
                        fmt_num(c.excluded_radius),
                        if c.valid { "valid" } else { "not valid" }
                    )
                }),
            ],
        ],
    );
    let _ = writeln!(
        o,
        "The LMI's headroom in both forms (the largest ell each tolerates with the best gain, verified lower bound and solver estimate):\n"
    );
    o.push_str(&margins_table(s).to_markdown());
    if s.margins.iter().any(|m| m.route == Route::ReducedRiccati) {
        let _ = writeln!(
            o,
            "Margins marked maximal-riccati were reduced to ker Cbar (the paper's form, E_out = I): with N eliminated, P21 = -gamma Abar12' completes a square and P11 drops out, so the LMI holds at gamma iff the maximal solution of the Riccati equation X Abar22 + Abar22' X + X^2 + S / gamma - Abar12' Abar12 = 0 is positive definite; a bisection on gamma finds the limit without an SDP, the certificate's P is lifted from that maximal solution (with a strictness kappa) just above it, N is built in closed form, and the pair is checked like any other.\n"
        );
    }
    if s.margins.iter().any(|m| m.route == Route::ProjectedSdp) {
        let _ = writeln!(
            o,
            "Margin SDPs marked closed-form-n or scaled-coupling had N eliminated (projection lemma on ker Cbar): Clarabel minimises gamma over P alone, and the certificate's N is built from P in closed form (at the eps floor from P with its output coupling P E_out scaled down), then checked like any other; these certificates satisfy the strict LMI, not necessarily the SDP's eps margins.\n"
        );
    }
    if let Some(note) = &s.skipped {
        let _ = writeln!(o, "> {note}\n");
    }
    if let Some(m) = &s.gain_margin {
        let _ = writeln!(
            o,
            "**The exported gain's own margin: {}** (its fixed-gain LMI holds for ell up to {}, verified by a {} certificate, against the mask's ell = {}; docs/method.md §2.8). This is the figure `check`'s `min_margin` gates; the headroom above is the best over all gains.\n",
            fmt_num(m.margin),
            fmt_num(m.ell_max_verified),
            m.certificate_origin.as_str(),
            fmt_num(s.ell)
        );
    }
    if let Some(g) = s.gain() {
        let _ = writeln!(
            o,
            "Gain Lbar = P^-1 N (||Lbar||_2 = {}; bounded-real test: tolerates ell < {}; slowest observer pole {}):\n",
            fmt_num(g.norm),
            fmt_num(g.ell_tolerated),
            fmt_num(g.slowest_pole)
        );
        let names = d.extended_state_names();
        let rows: Vec<Vec<String>> = (0..g.l.nrows())
            .map(|i| {
                let mut row = vec![names[i].clone()];
                row.extend((0..g.l.ncols()).map(|j| fmt_num(g.l[(i, j)])));
                row
            })
            .collect();
        let heads: Vec<String> =
            std::iter::once("state".to_string()).chain((1..=g.l.ncols()).map(|j| format!("y{j}"))).collect();
        let heads: Vec<&str> = heads.iter().map(String::as_str).collect();
        table(o, &heads, &rows);
        let poles: Vec<[f64; 2]> = g.poles.iter().map(|z| [z.re, z.im]).collect();
        let _ = writeln!(o, "Observer poles eig(Abar - Lbar Cbar): {}\n", eig_fmt(&poles));
    }
    if let Some(m) = &s.mu_search {
        let _ = writeln!(
            o,
            "Min-gain mu search: mu_max = {}, chosen mu = {}, bound t/mu = {} ({} SDPs).\n",
            fmt_num(m.mu_max),
            fmt_num(m.mu),
            fmt_num(m.bound),
            m.solves
        );
    }
    if let Some(why) = &s.min_gain_skipped {
        let _ = writeln!(o, "Min-gain objective not applied, so the gain is the feasibility gain: {why}.\n");
    }
    if let Some(om) = &r.other_mode {
        let g = om.synthesis.gain();
        let _ = writeln!(
            o,
            "The same gain with the same S in \"{}\" mode: **{}**. {} (Hurwitz: {}, margin {}).\n",
            om.mode.as_str(),
            om.synthesis.outcome.status().as_str(),
            om.synthesis.outcome,
            g.map_or("-".into(), |g| g.hurwitz.to_string()),
            fmt_num(om.synthesis.margin().margin)
        );
    }
    if !i.tradeoff.is_empty() {
        let _ = writeln!(
            o,
            "Decay-rate trade-off ({} form, {} at each certified alpha):\n",
            s.form.as_str(),
            if i.tradeoff.iter().any(|t| t.by_riccati) {
                "the Riccati route's central gain (where the planner takes the Riccati route first, a min-gain search would take a dozen SDPs of seconds each)"
            } else {
                "min-gain objective"
            }
        );
        let rows: Vec<Vec<String>> = i
            .tradeoff
            .iter()
            .map(|t| {
                vec![
                    fmt_num(t.alpha),
                    t.status.as_str().into(),
                    fmt_num(t.margin),
                    t.gain_norm.map_or("-".into(), fmt_num),
                    t.slowest_pole.map_or("-".into(), fmt_num),
                ]
            })
            .collect();
        table(o, &["alpha", "status", "margin", "||Lbar||_2", "slowest pole"], &rows);
    }
    for w in &r.findings {
        let _ = writeln!(o, "> warning: {w}\n");
    }
    for h in &r.hints {
        let _ = writeln!(o, "> hint: {h}\n");
    }
}
