//! The design report of a digital design (docs/method.md §12): which protocol, the sensor's map
//! and its box, the certified Lipschitz bound, the discrete distance to unobservability by both
//! methods, the discrete LMI and the exported gain's own margin, the largest sample period with
//! its figure, and the exact digital loop beside the continuous twin run by a held receiver. It
//! renders [`DigitalFull`]; it computes nothing.

use super::blocks::{figure, provenance, table};
use super::chart::{Chart, Legend, PALETTE, RefLine, Series, svg_row};
use super::figures::{Figure, H, W, fig};
use super::rendered::{Report, ReportError};
use crate::design::Design;
use crate::pipeline::DigitalFull;
use crate::poly::map::Integrator;
use crate::tables::{fmt_num, fmt_precise, fmt_vec};
use crate::text;
use plotters::style::BLACK;
use std::fmt::Write as _;

/// Renders report.md and the figures of a digital design (no gains.json: the receiver's gain
/// ships as C code, `chaosmask export --c`).
pub fn build_digital(design: &Design, full: &DigitalFull) -> Result<Report, ReportError> {
    let mut figures = vec![h_max_figure(full).map_err(ReportError::Figure)?];
    if let Some(f) = loop_figure(full).map_err(ReportError::Figure)? {
        figures.push(f);
    }
    let markdown = render(design, full, &figures);
    Ok(Report { markdown, figures, gains_json: None })
}

fn fig_named<'a>(figs: &'a [Figure], name: &str) -> Option<&'a Figure> {
    figs.iter().find(|f| f.file == name)
}

fn render(design: &Design, full: &DigitalFull, figs: &[Figure]) -> String {
    let r = &full.report;
    let d = &r.digital;
    let mut o = String::new();
    let _ = writeln!(o, "# Design report: {}\n", text::markdown_name(&design.name));
    let _ = writeln!(
        o,
        "Protocol: **digital**, sample period h = {} s. The sensor's mask runs as {} once per packet, the plant is sampled with a zero-order hold, and the receiver is a discrete Lipschitz observer updated per packet (docs/method.md §12).\n",
        fmt_num(d.sample_time),
        match d.integrator {
            Integrator::Map => "the design's own map".to_string(),
            i => format!("one {} step of the mask", i.name()),
        }
    );
    let verdict = if d.feasible {
        "verified: the certificate of the discrete LMI at the certified ell_h passed the independent eigenvalue check, the exported gain's own LMI holds at ell_h, the sensor's orbit stayed in the box and the mask is shown chaotic".to_string()
    } else {
        format!("not verified: {}", text::markdown_inline(&crate::digital::describe::WhyNot(d).to_string()))
    };
    let _ = writeln!(o, "**Verdict:** {verdict}.\n");
    let description = text::markdown_quote(&design.description);
    if !description.is_empty() {
        let _ = writeln!(o, "The design file's description, quoted as literal text:\n\n{description}\n");
    }
    map_section(&mut o, design, full);
    analysis_section(&mut o, full);
    lmi_section(&mut o, full);
    h_max_section(&mut o, full, figs);
    loop_section(&mut o, design, full, figs);
    provenance(&mut o, design);
    o
}

/// The sensor's map and the box.
fn map_section(o: &mut String, design: &Design, full: &DigitalFull) {
    let (r, d) = (&full.report, &full.report.digital);
    let _ = writeln!(o, "## The sensor's map and its box\n");
    let mut rows = vec![
        vec![
            "plant nx / nu / ny; mask nxi".into(),
            format!("{} / {} / {}; {}", design.plant.nx(), design.plant.nu(), design.plant.ny(), design.mask.nxi()),
        ],
        vec![
            if d.integrator == Integrator::Map { "map (as written)" } else { "phi (as written)" }.into(),
            design
                .mask
                .phi_source
                .iter()
                .map(|p| format!("`{}`", text::markdown_inline(p)))
                .collect::<Vec<_>>()
                .join(", "),
        ],
        vec![
            "phi_h: degree / terms / elementary terms".into(),
            format!("{} / {} / {}", d.map_degree, d.map_terms, d.map_elementary_terms),
        ],
        vec!["box sigma (observer coordinates)".into(), fmt_vec(&r.sigma)],
    ];
    if let Some(b) = &r.map_box {
        rows.push(vec![
            "map box".into(),
            format!(
                "{} orbits x {} steps after {}, measured {}, inflated by {} %",
                b.orbits,
                b.measured_steps,
                b.transient_steps,
                fmt_vec(&b.measured),
                fmt_num(100.0 * b.margin)
            ),
        ]);
        rows.push(vec![
            "largest Lyapunov exponent of the map".into(),
            format!(
                "{} +- {} per step ({})",
                fmt_num(b.lyapunov.per_step),
                fmt_num(b.lyapunov.std_error),
                if b.lyapunov.chaotic { "chaotic" } else { "not shown chaotic" }
            ),
        ]);
    }
    let bc = &d.box_check;
    rows.push(vec![
        "the orbit from xi0 against the box".into(),
        format!(
            "{} steps, largest |xi_i| / sigma_i = {} ({})",
            bc.steps,
            fmt_num(bc.worst_ratio),
            if bc.inside { "inside" } else { "OUTSIDE" }
        ),
    ]);
    table(o, &["item", "value"], &rows);
    let _ = writeln!(
        o,
        "\nThe box is an estimate, not a certificate: {}.\n",
        if r.map_box.is_some() {
            "the maxima of the map's orbits inflated by the margin, checked against the orbit from xi0 the box never saw"
        } else {
            "the continuous mask's attractor box of stage 1 in the design's coordinates (docs/method.md §10), checked along the sensor's own orbit"
        }
    );
}

/// The Lipschitz bound and the distance to unobservability.
fn analysis_section(o: &mut String, full: &DigitalFull) {
    let d = &full.report.digital;
    let _ = writeln!(o, "## Lipschitz bound and discrete distance to unobservability\n");
    let u = &d.unobservability;
    let mut rows = vec![
        vec![
            "ell_h of phi_h over the box (certified)".into(),
            format!("[{}, {}]", fmt_precise(d.lipschitz.lower), fmt_precise(d.lipschitz.upper)),
        ],
        vec![
            "min over |z| = 1 of sigma_min([zI - Abar_d; Cbar]), branch and bound".into(),
            format!("[{}, {}] at theta = {} rad", fmt_precise(u.lower), fmt_precise(u.upper), fmt_num(u.argmin)),
        ],
    ];
    rows.push(vec![
        "the same, level sets (Cayley-transformed pencil)".into(),
        match (&d.unobservability_level_set, d.unobservability_agree) {
            (Some(b), Some(agree)) => format!(
                "[{}, {}]; {}",
                fmt_precise(b.lower),
                fmt_precise(b.upper),
                if agree { "agrees" } else { "DISAGREES" }
            ),
            _ => "not resolved numerically".into(),
        },
    ]);
    table(o, &["quantity", "value"], &rows);
    o.push('\n');
}

/// The discrete LMI, the obstruction and the exported gain.
fn lmi_section(o: &mut String, full: &DigitalFull) {
    let d = &full.report.digital;
    let _ = writeln!(o, "## Discrete observer LMI and the exported gain\n");
    let m = &d.margin;
    let mut rows = vec![vec![
        format!("the LMI's margin ({} form, delta operator)", m.form.as_str()),
        format!("{}{}", fmt_num(m.margin), if m.limited_by_eps { " (a lower bound)" } else { "" }),
    ]];
    if let Some(ob) = &d.obstruction {
        rows.push(vec![
            "obstruction (closed form)".into(),
            format!(
                "ell_h = {} >= rho = {} with phi_h's rows among its inputs: no P and L pass{}",
                fmt_num(ob.ell_h),
                fmt_num(ob.rho),
                if ob.attained { "; the attained lower end is past rho too" } else { "" }
            ),
        ]);
    }
    if let Some(g) = &d.gain {
        rows.push(vec![
            format!("{} gain", if g.given { "given" } else { "exported" }),
            format!(
                "||L||_2 = {}; spectral radius of Abar_d - L Cbar = {}",
                fmt_num(g.norm),
                fmt_num(g.spectral_radius)
            ),
        ]);
        rows.push(vec![
            "its discrete bounded-real norm (certified)".into(),
            format!(
                "[{}, {}] at theta = {} rad",
                fmt_precise(g.bounded_real.lower),
                fmt_precise(g.bounded_real.upper),
                fmt_num(g.bounded_real.omega)
            ),
        ]);
        rows.push(vec!["its own margin 1 / (ell_h ||T||_inf)".into(), fmt_num(g.gain_margin)]);
    }
    table(o, &["quantity", "value"], &rows);
    let _ = writeln!(
        o,
        "\nThe LMI's margin is the best over all gains; the exported gain's own margin is what the receiver runs with, and it is the one `check`'s `min_margin` gates.\n"
    );
}

/// `h_max` and its figure.
fn h_max_section(o: &mut String, full: &DigitalFull, figs: &[Figure]) {
    let hm = &full.report.h_max;
    let _ = writeln!(o, "## The largest sample period\n");
    let s = match (hm.verified, hm.fails) {
        (Some(a), Some(b)) => {
            format!(
                "h_max lies in [{}, {}] s ({} digital designs evaluated)",
                fmt_precise(a),
                fmt_precise(b),
                hm.evaluations
            )
        }
        (Some(a), None) => format!("every period up to the search's upper end {} s verifies", fmt_num(a)),
        (None, _) => "no sample period in the search's range verifies".into(),
    };
    let _ = writeln!(
        o,
        "{s}: every point is a full digital design with its own box check, certified Lipschitz bound and verified certificate.\n"
    );
    figure(o, fig_named(figs, "h_max.svg"));
}

/// The digital loop and the continuous twin with a held receiver.
fn loop_section(o: &mut String, design: &Design, full: &DigitalFull, figs: &[Figure]) {
    let _ = writeln!(o, "## Simulation: what the digital design buys\n");
    let mut rows = Vec::new();
    match &full.digital_loop {
        Some(l) => {
            rows.push(vec!["digital design, exact at the samples".into(), fmt_num(l.initial_error), fmt_num(l.floor)])
        }
        None => {
            let _ = writeln!(o, "No verified gain, so the digital loop is not simulated.\n");
        }
    }
    match &full.held {
        Ok(hc) => rows.push(vec![
            format!(
                "continuous design{} run by a held receiver at h",
                if hc.feasible { "" } else { " (NOT verified)" }
            ),
            fmt_num(hc.run.initial_error),
            fmt_num(hc.run.floor),
        ]),
        Err(e) => {
            let _ = writeln!(o, "The continuous twin is not compared: {}.\n", text::markdown_inline(e));
        }
    }
    if !rows.is_empty() {
        let _ = writeln!(
            o,
            "Attack-free, noise-free, {} s: the extended estimation error ||z - zhat|| (observer coordinates) at the start and its largest value over the last tenth of the run.\n",
            fmt_num(design.simulation.t_end)
        );
        table(o, &["loop", "initial error", "floor (last tenth)"], &rows);
        o.push('\n');
    }
    if let Some(i) = full.digital_loop.as_ref().and_then(|l| l.intersample.as_ref()) {
        let _ = writeln!(
            o,
            "Between the samples (the plant exactly, by its zero-order hold at {} points per period): the plant estimate held until the next packet is off by at most {} over the run ({} over the last tenth); propagated over the period with the plant's exponential and the held input, by {} ({}).\n",
            i.points - 1,
            fmt_num(i.held_max),
            fmt_num(i.held_floor),
            fmt_num(i.predicted_max),
            fmt_num(i.predicted_floor)
        );
    }
    figure(o, fig_named(figs, "digital_loop.svg"));
    attack_section(o, full);
}

/// The eavesdropper, replays and injections in discrete time.
fn attack_section(o: &mut String, full: &DigitalFull) {
    let _ = writeln!(
        o,
        "## Attacks in discrete time
"
    );
    let a = match &full.attacks {
        None => {
            let _ = writeln!(o, "No verified gain, so no attack is simulated.\n");
            return;
        }
        Some(Err(e)) => {
            let _ = writeln!(o, "The attacks could not run: {}.\n", text::markdown_inline(e));
            return;
        }
        Some(Ok(a)) => a,
    };
    let e = &a.eavesdrop;
    let _ = writeln!(
        o,
        "Noise-free, one run each, the chi-square detector r'r > {} on the receiver's innovation (docs/method.md §12). The eavesdropper is the unprotected estimator run as a sampled receiver (spectral radius {}): over the last tenth of the run its plant-estimate error is {} on the masked packets and {} on the plain outputs, against a state of size {}.\n",
        fmt_num(a.threshold),
        fmt_num(e.spectral_radius),
        fmt_num(e.masked_floor),
        fmt_num(e.unmasked_floor),
        fmt_num(e.state_scale)
    );
    let mut rows = Vec::new();
    for r in &a.replay {
        rows.push(vec![
            format!("replay at {} s for {} s", fmt_num(r.start), fmt_num(r.duration)),
            r.detected_at.map_or("not detected".into(), |t| format!("detected at {} s", fmt_num(t))),
            fmt_num(r.max_statistic),
            format!("attack-free max r'r over the window {}", fmt_num(r.attack_free_max)),
        ]);
    }
    for f in &a.fdi {
        rows.push(vec![
            format!("FDI at {} s, M = {} (design {})", fmt_num(f.start), fmt_num(f.m_used), fmt_num(f.m_design)),
            f.detected_at.map_or("not detected".into(), |t| format!("detected at {} s", fmt_num(t))),
            fmt_num(f.max_statistic),
            format!(
                "unprotected r'r at most M^2 = {}; plant deviation {}",
                fmt_num(f.m_used * f.m_used),
                fmt_num(f.plant_deviation)
            ),
        ]);
    }
    if !rows.is_empty() {
        table(o, &["scenario", "protected receiver", "largest r'r", "beside it"], &rows);
        o.push('\n');
    }
    let _ = writeln!(
        o,
        "Not simulated in discrete time yet: sensor noise and the Monte Carlo detection study (CUSUM, ROC).\n"
    );
}

/// The margin and `||L||` against `h`, with the design's `h` and `h_max`.
fn h_max_figure(full: &DigitalFull) -> Result<Figure, String> {
    let c = &full.curve;
    let hs: Vec<f64> = c.iter().map(|p| p.h).collect();
    let mut vlines = vec![RefLine { at: full.report.digital.sample_time, label: "design h".into(), color: BLACK }];
    if let Some(h) = full.report.h_max.verified {
        vlines.push(RefLine { at: h, label: "h_max".into(), color: PALETTE[1] });
    }
    let margin = Chart {
        title: "The LMI's margin falls with h; below 1 nothing verifies".into(),
        x_label: "sample period h (s)".into(),
        y_label: "margin".into(),
        series: vec![Series::new("verified margin", hs.clone(), c.iter().map(|p| p.margin).collect(), PALETTE[0])],
        hlines: vec![RefLine { at: 1.0, label: "margin 1".into(), color: PALETTE[5] }],
        vlines: vlines.clone(),
        log_x: true,
        log_y: true,
        legend: Legend::LowerLeft,
        ..Chart::default()
    };
    let gain = Chart {
        title: "The gain's norm against h".into(),
        x_label: "sample period h (s)".into(),
        y_label: "||L||_2".into(),
        series: vec![Series::new("||L||_2", hs, c.iter().map(|p| p.gain_norm).collect(), PALETTE[2])],
        vlines,
        log_x: true,
        log_y: true,
        legend: Legend::UpperLeft,
        ..Chart::default()
    };
    fig("h_max.svg", "The margin and the gain's norm against the sample period", svg_row(&[margin, gain], W, H))
}

/// The error of the digital loop and of the held continuous twin.
fn loop_figure(full: &DigitalFull) -> Result<Option<Figure>, String> {
    let mut series = Vec::new();
    if let Some(l) = &full.digital_loop {
        series.push(Series::new("digital design (exact)", l.t.clone(), l.error.clone(), PALETTE[0]));
    }
    if let Ok(hc) = &full.held {
        series.push(Series::new(
            "continuous design, held receiver",
            hc.run.t.clone(),
            hc.run.error.clone(),
            PALETTE[1],
        ));
    }
    if series.is_empty() {
        return Ok(None);
    }
    let chart = Chart {
        title: "The digital design's error falls to rounding; the held continuous design's settles at a floor".into(),
        x_label: "t (s)".into(),
        y_label: "||z - zhat||".into(),
        series,
        log_y: true,
        legend: Legend::UpperRight,
        ..Chart::default()
    };
    fig("digital_loop.svg", "Attack-free estimation error at the samples", svg_row(&[chart], W, H)).map(Some)
}
