//! The Markdown design report: every stage's result with its evidence, in tables, with the
//! figures inline and the provenance at the end. It renders results; it computes nothing.

use super::figures::Figure;
use super::inputs::ReportInputs;
use crate::analysis::CoordinateAnalysis;
use crate::lmi::{Route, SolveRoute};
use crate::system::DesignSummary;
use std::fmt::Write as _;

/// The one number format of the report (the tests use it to find library values in the text):
/// 6 significant digits, scientific outside `[1e-3, 1e5)`.
pub fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        return "n/a".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.5e}")
    } else {
        let digits = 5usize.saturating_sub(a.log10().floor() as usize);
        format!("{v:.digits$}")
    }
}

/// A bracket end with enough digits to show a tolerance of 1e-9: 10 significant digits.
pub fn fmt_precise(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return fmt_num(v);
    }
    format!("{v:.9e}")
}

fn complex_fmt(re: f64, im: f64) -> String {
    if im == 0.0 {
        fmt_num(re)
    } else {
        format!("{} {} {}j", fmt_num(re), if im < 0.0 { "-" } else { "+" }, fmt_num(im.abs()))
    }
}

fn vec_fmt(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(", "))
}

fn eig_fmt(v: &[[f64; 2]]) -> String {
    v.iter().map(|[re, im]| complex_fmt(*re, *im)).collect::<Vec<_>>().join(", ")
}

fn table(out: &mut String, header: &[&str], rows: &[Vec<String>]) {
    let header: Vec<String> = header.iter().map(|c| c.replace('|', "\\|")).collect();
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}|", header.iter().map(|_| "---").collect::<Vec<_>>().join("|"));
    for r in rows {
        let cells: Vec<String> = r.iter().map(|c| c.replace('|', "\\|")).collect();
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
    out.push('\n');
}

fn figure(out: &mut String, f: Option<&Figure>) {
    if let Some(f) = f {
        let _ = writeln!(out, "![{}]({})\n\n*{}*\n", f.caption, f.file, f.caption);
    }
}

fn opt_t(v: Option<f64>) -> String {
    v.map_or("never".into(), |t| format!("{} s", fmt_num(t)))
}

fn coord_column(c: &CoordinateAnalysis) -> Vec<String> {
    let u = &c.unobservability;
    vec![
        vec_fmt(&c.attractor.sigma),
        fmt_num(c.lipschitz.upper),
        fmt_num(c.lipschitz.lower),
        format!("[{}, {}]", fmt_precise(u.delta_jw.lower), fmt_precise(u.delta_jw.upper)),
        fmt_num(u.delta_jw.omega),
        format!("{:?}", u.delta_jw.method),
        u.cross_check.as_ref().map_or("-".into(), |x| {
            format!(
                "[{}, {}] ({:?}){}",
                fmt_precise(x.lower),
                fmt_precise(x.upper),
                x.method,
                if u.methods_agree == Some(true) { ", agree" } else { ", DISAGREE" }
            )
        }),
        u.delta_c.as_ref().map_or("-".into(), |e| {
            format!(
                "[{}, {}] at lambda = {}",
                fmt_precise(e.lower),
                fmt_precise(e.upper),
                complex_fmt(e.lambda[0], e.lambda[1])
            )
        }),
        format!("{} (ratio {})", if c.screening.delta_exceeds_ell { "yes" } else { "no" }, fmt_num(c.screening.ratio)),
    ]
}

/// Renders the report.
/// What every section reads.
struct Ctx<'a> {
    i: &'a ReportInputs<'a>,
    summary: &'a DesignSummary,
    figs: &'a [Figure],
}

impl Ctx<'_> {
    fn figure(&self, name: &str) -> Option<&Figure> {
        self.figs.iter().find(|f| f.file == name)
    }
}

/// Renders the report.
pub fn render(i: &ReportInputs<'_>, summary: &DesignSummary, figs: &[Figure]) -> String {
    let c = Ctx { i, summary, figs };
    let (d, r) = (i.design, i.synth);
    let mut o = String::new();
    let _ = writeln!(o, "# Design report: {}\n", d.name);
    let verdict = r.synthesis.outcome.status();
    let _ = writeln!(
        o,
        "Contents: the design; attractor box; Lipschitz bound and distance to unobservability;{} observer LMI and its independent verification; verification by simulation; provenance.\n",
        if r.beta_search.is_some() { " beta search;" } else { "" }
    );
    let _ = writeln!(o, "**Verdict ({}):** {}\n", verdict.as_str(), r.synthesis.outcome);
    if !d.description.trim().is_empty() {
        let _ = writeln!(o, "{}\n", d.description.trim());
    }
    let sections: [fn(&mut String, &Ctx<'_>); 7] = [
        design_section,
        attractor_section,
        analysis_section,
        beta_search_section,
        lmi_section,
        simulation_section,
        provenance_section,
    ];
    for section in sections {
        section(&mut o, &c);
    }
    o
}

/// The design: dimensions, spectra, phi, observability.
fn design_section(o: &mut String, c: &Ctx<'_>) {
    let summary = c.summary;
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
        "The mask is integrated with Dormand-Prince 5(4) (rtol {}, atol {}) over a transient of {} s and a horizon of {} s; sigma_i = max |xi_i| over the dense output (peaks between steps included), inflated by the margin.\n",
        fmt_num(d.attractor.rtol),
        fmt_num(d.attractor.atol),
        fmt_num(d.attractor.transient),
        fmt_num(d.attractor.horizon)
    );
    table(
        o,
        &["quantity", "value"],
        &[
            vec!["sigma (used, unscaled)".into(), vec_fmt(&b.sigma)],
            vec!["measured maxima".into(), vec_fmt(&b.sigma_measured)],
            vec!["maxima over the first half".into(), vec_fmt(&b.sigma_first_half)],
            vec![
                "convergence (relative change, second half)".into(),
                format!(
                    "{} % ({})",
                    fmt_num(100.0 * b.convergence),
                    if b.converged { "converged" } else { "NOT converged: lengthen the horizon" }
                ),
            ],
            vec!["margin".into(), fmt_num(b.margin)],
            vec!["accepted / rejected steps".into(), format!("{} / {}", b.steps.accepted, b.steps.rejected)],
        ],
    );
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
        "ell is the certified upper bound of sup ||J_phi|| over the whole box (interval branch and bound on the exact polynomial Jacobian); the LMI always uses it. delta_jw is the paper's Lemma 1 quantity as a certified bracket, cross-checked by the other method; delta_c is Eising's distance over the complex plane. delta_jw > ell is a screening figure only: the LMI decides.\n"
    );
    let labels = [
        "sigma in these coordinates",
        "ell (certified upper, used)",
        "ell (lower, attained)",
        "delta_jw bracket",
        "w* (rad/s)",
        "delta_jw method",
        "cross-check",
        "delta_c (Eising)",
        "screening delta_jw > ell",
    ];
    let un = coord_column(&a.unscaled);
    let sc = a.scaled.as_ref().map(coord_column);
    let mut header = vec!["quantity", "unscaled"];
    let sc_head =
        a.scaled.as_ref().map(|s| format!("scaled, S = {} ({} mode)", vec_fmt(&s.scaling.s), s.scaling.mode.as_str()));
    if let Some(h) = &sc_head {
        header.push(h);
    }
    let rows: Vec<Vec<String>> = labels
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let mut row = vec![l.to_string(), un[k].clone()];
            if let Some(sc) = &sc {
                row.push(sc[k].clone());
            }
            row
        })
        .collect();
    table(o, &header, &rows);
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

/// The beta search, when one ran.
fn beta_search_section(o: &mut String, c: &Ctx<'_>) {
    let (d, r) = (c.i.design, c.i.synth);
    let fig_of = |name: &str| c.figure(name);
    if let Some(bs) = &r.beta_search {
        let _ = writeln!(o, "## Beta search\n");
        let _ = writeln!(
            o,
            "S = diag(1, .., 1/beta, .., 1) on {} ({} mode); margin and ell recomputed at each beta. Chosen beta = {} with margin {} ({} points, {} s).\n",
            d.mask.states[bs.coordinate],
            bs.mode.as_str(),
            fmt_num(bs.beta),
            fmt_num(bs.margin),
            bs.points.len(),
            fmt_num(bs.seconds)
        );
        let rows: Vec<Vec<String>> = bs
            .points
            .iter()
            .map(|p| {
                vec![
                    fmt_num(p.beta),
                    fmt_num(p.ell),
                    format!("{}{}", fmt_num(p.margin), if p.limited_by_eps { " (>=)" } else { "" }),
                    fmt_num(p.margin_estimate),
                    fmt_num(p.delta_upper),
                ]
            })
            .collect();
        table(o, &["beta", "ell", "verified margin", "estimated margin", "delta_jw"], &rows);
        if bs.points.last().is_some_and(|p| p.beta == bs.beta) {
            let _ = writeln!(
                o,
                "> The best margin sits at the upper end of the search: the margin is still growing there.\n"
            );
        }
        figure(o, fig_of("beta_search.svg"));
    }
}

/// The LMI verdict, its certificate, the margins, the gain and the trade-off.
fn lmi_section(o: &mut String, c: &Ctx<'_>) {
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
        "Lipschitz margin of both forms (the largest ell each tolerates, verified lower bound and solver estimate):\n"
    );
    let rows: Vec<Vec<String>> = s
        .margins
        .iter()
        .map(|m| {
            vec![
                m.form.as_str().into(),
                format!("[{}, {}]", fmt_num(m.ell_max_verified), fmt_num(m.ell_max_estimate)),
                fmt_num(m.margin),
                format!(
                    "certificate: {}{}",
                    m.certificate_origin.as_str(),
                    if m.limited_by_eps {
                        "; lower bound only (gamma at the eps floor or below the solver's resolution)"
                    } else {
                        ""
                    }
                ),
                match &m.evidence {
                    SolveRoute::Sdp(solver) => solver.status.clone(),
                    SolveRoute::Riccati(_) => "not needed (Riccati route)".into(),
                },
            ]
        })
        .collect();
    table(o, &["form", "ell_max bracket", "margin ell_max / ell", "note", "Clarabel"], &rows);
    if s.margins.iter().any(|m| m.route == Route::ReducedSdp) {
        let _ = writeln!(
            o,
            "Margin SDPs marked maximal-riccati were reduced to ker Cbar (the paper's form, E_out = I): with N eliminated, P21 = -gamma Abar12' completes a square and P11 drops out, so Clarabel minimises gamma over P22 alone; the certificate's P is lifted from the maximal solution of the Riccati equation X Abar22 + Abar22' X + X^2 + S / gamma - Abar12' Abar12 + kappa I = 0 just above the solver's gamma, N is built in closed form, and the pair is checked like any other.\n"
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
    if let Some(g) = s.gain() {
        let _ = writeln!(
            o,
            "Gain Lbar = P^-1 N (||Lbar||_2 = {}; bounded-real test: tolerates ell < {}; slowest observer pole {}):\n",
            fmt_num(g.norm),
            fmt_num(g.ell_tolerated),
            fmt_num(g.slowest_pole)
        );
        let rows: Vec<Vec<String>> = (0..g.l.nrows())
            .map(|i| {
                let mut row = vec![if i < d.mask.nxi() {
                    d.mask.states[i].clone()
                } else {
                    format!("x{}", i - d.mask.nxi() + 1)
                }];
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
                "the Riccati route's central gain (above a 64 x 64 LMI a min-gain search would take a dozen SDPs of seconds each)"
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
    for h in &r.hints {
        let _ = writeln!(o, "> hint: {h}\n");
    }
}

/// The simulation, the attacks and the detection study.
fn simulation_section(o: &mut String, c: &Ctx<'_>) {
    let i = c.i;
    let fig_of = |name: &str| c.figure(name);
    let _ = writeln!(o, "## Verification by simulation\n");
    match (i.sim, &i.sim_error) {
        (Some(sim), _) => {
            let _ = writeln!(
                o,
                "Fixed-step RK4 at dt = {} s over {} s, received signal and input held over each step. The unprotected loop (plain estimator with gain L{}) runs beside the masked loop.\n",
                fmt_num(sim.dt),
                fmt_num(sim.t_end),
                if sim.plain_gain_designed { " designed by chaosmask, decay rate 0.5" } else { " of the design" }
            );
            let n = &sim.no_attack;
            let e = &sim.eavesdrop;
            let mut rows = vec![
                vec![
                    "no attack: ||xbar - xhat|| initial -> final".into(),
                    format!("{} -> {}", fmt_num(n.initial_error), fmt_num(n.final_error)),
                ],
                vec!["no attack: settle time (below 1e-3 of initial)".into(), opt_t(n.settle_time)],
                vec![
                    "eavesdropper RMS error, last third, with / without mask".into(),
                    format!("{} / {} (ratio {})", fmt_num(e.rms_masked), fmt_num(e.rms_unmasked), fmt_num(e.ratio)),
                ],
            ];
            if let Some(rp) = &sim.replay {
                rows.push(vec![
                    format!(
                        "replay over [{}, {}] s: max ||z|| with / without mask",
                        fmt_num(rp.window[0]),
                        fmt_num(rp.window[1])
                    ),
                    format!("{} / {}", fmt_num(rp.max_innovation_masked), fmt_num(rp.max_innovation_unmasked)),
                ]);
                rows.push(vec![
                    format!("replay: first alarm z'z > {} with / without mask", fmt_num(rp.threshold)),
                    format!("{} / {}", opt_t(rp.alarm_time_masked), opt_t(rp.alarm_time_unmasked)),
                ]);
            }
            if let Some(f) = &sim.fdi {
                rows.push(vec![
                    format!(
                        "FDI from {} s ({}): max ||dz|| with / without mask, M = {}",
                        fmt_num(f.window[0]),
                        f.signal,
                        fmt_num(f.m)
                    ),
                    format!(
                        "{} / {} ({})",
                        fmt_num(f.max_dz_masked),
                        fmt_num(f.max_dz_unmasked),
                        if f.exposed { "exposed" } else { "stealthy" }
                    ),
                ]);
                rows.push(vec![
                    "FDI: largest deviation of the unprotected estimate".into(),
                    fmt_num(f.estimate_deviation),
                ]);
                rows.push(vec![
                    "FDI visibility min_w sigma_min(T(jw)) at w*".into(),
                    format!("{} at {} rad/s", fmt_num(f.visibility), fmt_num(f.visibility_omega)),
                ]);
                rows.push(vec![
                    "worst-case sinusoid: predicted T(jw) / sampled loop / simulated".into(),
                    format!(
                        "{} / {} / {}",
                        fmt_num(f.worst_case_predicted),
                        fmt_num(f.worst_case_predicted_sampled),
                        fmt_num(f.worst_case_max_dz)
                    ),
                ]);
            }
            table(o, &["quantity", "value"], &rows);
            figure(o, fig_of("no_attack.svg"));
            figure(o, fig_of("eavesdrop.svg"));
            figure(o, fig_of("replay.svg"));
            figure(o, fig_of("fdi.svg"));
            if let Some(f) = &sim.fdi {
                let _ = writeln!(
                    o,
                    "An attacker who puts phi_a at w* = {} rad/s along the direction above is as stealthy as without the mask: the masked innovation difference is {} times the attack's size there. The mask exposes an FDI only in the frequencies and directions where sigma(T(jw)) > 1.\n",
                    fmt_num(f.visibility_omega),
                    fmt_num(f.visibility)
                );
            }
            figure(o, fig_of("visibility.svg"));
            if let Some(det) = &sim.detection {
                let _ = writeln!(o, "### Detection under sensor noise\n");
                let _ = writeln!(
                    o,
                    "White Gaussian noise of std {} on the transmitted signal; {} runs per set; nu calibrated per loop for a false-alarm probability of {} per window on attack-free runs, measured on an independent set.\n",
                    fmt_num(det.noise_std),
                    det.runs,
                    fmt_num(det.target_false_alarm)
                );
                let mut rows = Vec::new();
                for (name, ad) in [("replay", &det.replay), ("FDI", &det.fdi)] {
                    if let Some(ad) = ad {
                        for (lname, l) in [("with mask", &ad.masked), ("without", &ad.unmasked)] {
                            rows.push(vec![
                                format!("{name}, {lname}"),
                                format!("[{}, {}] s", fmt_num(ad.window[0]), fmt_num(ad.window[1])),
                                fmt_num(l.threshold),
                                fmt_num(l.rate),
                                opt_t(l.delay),
                                fmt_num(l.roc.auc),
                                format!(
                                    "{} [{}, {}]",
                                    fmt_num(l.false_alarm),
                                    fmt_num(l.false_alarm_ci[0]),
                                    fmt_num(l.false_alarm_ci[1])
                                ),
                            ]);
                        }
                    }
                }
                table(
                    o,
                    &[
                        "attack, loop",
                        "window",
                        "nu",
                        "detection rate",
                        "mean delay",
                        "AUC",
                        "measured false alarm [95 % CI]",
                    ],
                    &rows,
                );
                figure(o, fig_of("roc.svg"));
            }
        }
        (None, Some(e)) => {
            let _ = writeln!(o, "No simulation: {e}\n");
        }
        (None, None) => {
            let _ = writeln!(o, "No simulation was run.\n");
        }
    }
}

/// Provenance: file, hash, versions.
fn provenance_section(o: &mut String, c: &Ctx<'_>) {
    let d = c.i.design;
    let _ = writeln!(o, "## Provenance\n");
    table(
        o,
        &["item", "value"],
        &[
            vec!["design file".into(), format!("`{}`", d.source.path.display())],
            vec!["design SHA-256".into(), format!("`{}`", d.source.sha256)],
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
        ],
    );
}
