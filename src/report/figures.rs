//! The report's figures, each built from stage results only (nothing is recomputed here).

use super::chart::{Chart, Legend, PALETTE, RefLine, Series, svg, svg_row};
use crate::analysis::Analysis;
use crate::beta_search::{BetaSearch, DiagonalSearch};
use crate::sim::Simulation;
use crate::sim::detection::LoopDetection;
use crate::text::Number;
use plotters::style::{BLACK, RGBColor};

/// A rendered figure: file name, alt text, SVG document.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File name inside the report folder.
    pub file: String,
    /// One-line caption (also the Markdown alt text).
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

pub(super) const W: u32 = 1000;
pub(super) const H: u32 = 460;

pub(super) fn fig(file: &str, caption: &str, svg: Result<String, String>) -> Result<Figure, String> {
    Ok(Figure { file: file.into(), caption: caption.into(), svg: svg.map_err(|e| format!("{file}: {e}"))? })
}

fn col(v: &[Vec<f64>], i: usize) -> Vec<f64> {
    v.iter().map(|x| x[i]).collect()
}

fn rect(sx: f64, sy: f64) -> (Vec<f64>, Vec<f64>) {
    (vec![-sx, sx, sx, -sx, -sx], vec![-sy, -sy, sy, sy, -sy])
}

/// Paper Fig. 2: projections of the attractor with the box.
pub fn attractor(a: &Analysis, names: &[String]) -> Result<Figure, String> {
    let tr = &a.attractor.trajectory;
    let sig = &a.attractor.sigma;
    let n = sig.len();
    let pairs: Vec<(usize, usize)> = if n >= 3 {
        vec![(0, 1), (1, 2)]
    } else if n == 2 {
        vec![(0, 1)]
    } else {
        vec![]
    };
    let charts: Vec<Chart> = pairs
        .iter()
        .map(|&(i, j)| {
            let (bx, by) = rect(sig[i], sig[j]);
            Chart {
                title: format!("{} vs {}: the trajectory stays inside the box", names[j], names[i]),
                x_label: format!("{} (state units)", names[i]),
                y_label: format!("{} (state units)", names[j]),
                series: vec![
                    Series::new("trajectory after the transient", col(&tr.xi, i), col(&tr.xi, j), PALETTE[0]),
                    Series::new("box +-sigma", bx, by, PALETTE[1]).dashed(),
                ],
                // Head room above the box for the legend.
                y_range: Some((-1.1 * sig[j], 1.6 * sig[j])),
                ..Chart::default()
            }
        })
        .collect();
    if charts.is_empty() {
        let c = Chart {
            title: format!("{} over time: it stays inside +-sigma", names[0]),
            x_label: "t (s)".into(),
            y_label: format!("{} (state units)", names[0]),
            series: vec![Series::new(names[0].clone(), tr.t.clone(), col(&tr.xi, 0), PALETTE[0])],
            hlines: vec![
                RefLine { at: sig[0], label: "+sigma".into(), color: PALETTE[1] },
                RefLine { at: -sig[0], label: "-sigma".into(), color: PALETTE[1] },
            ],
            ..Chart::default()
        };
        return fig("attractor.svg", "Mask trajectory and its box (paper Fig. 2)", svg(&c, W, H));
    }
    fig(
        "attractor.svg",
        "Attractor projections with the box the observer clips to (paper Fig. 2)",
        svg_row(&charts, W, H),
    )
}

/// Paper Fig. 3: s(w) unscaled and scaled with delta marked (none when the analysis did not
/// compute the distance).
pub fn distance(a: &Analysis) -> Result<Option<Figure>, String> {
    let Some(u) = &a.unscaled.unobservability else { return Ok(None) };
    let mut series = vec![Series::new("unscaled", u.sweep.omega.clone(), u.sweep.s.clone(), PALETTE[0])];
    let mut hlines = vec![RefLine {
        at: u.delta_jw.upper,
        label: format!("delta_jw unscaled = {:.4}", Number::of(u.delta_jw.upper)),
        color: PALETTE[0],
    }];
    if let Some(s) = &a.scaled
        && let Some(su) = &s.unobservability
    {
        series.push(Series::new(
            format!("scaled ({} mode)", s.scaling.mode.as_str()),
            su.sweep.omega.clone(),
            su.sweep.s.clone(),
            PALETTE[1],
        ));
        hlines.push(RefLine {
            at: su.delta_jw.upper,
            label: format!("delta_jw scaled = {:.4}", Number::of(su.delta_jw.upper)),
            color: PALETTE[1],
        });
    }
    let c = Chart {
        title: "s(w) = sigma_min([jwI - Abar; Cbar]): its minimum is the distance to unobservability".into(),
        x_label: "w (rad/s)".into(),
        y_label: "s(w)".into(),
        series,
        hlines,
        log_x: true,
        log_y: true,
        ..Chart::default()
    };
    fig("distance.svg", "Distance to unobservability, unscaled and scaled (paper Fig. 3)", svg(&c, W, H)).map(Some)
}

/// The beta search: margin and delta against beta.
pub fn beta_search(b: &BetaSearch) -> Result<Figure, String> {
    let beta: Vec<f64> = b.points.iter().map(|p| p.beta).collect();
    let margin = Chart {
        title: "Lipschitz margin against beta: above 1 the LMI is feasible".into(),
        x_label: "beta".into(),
        y_label: "ell_max / ell".into(),
        series: vec![Series::new(
            "verified margin",
            beta.clone(),
            b.points.iter().map(|p| p.margin).collect(),
            PALETTE[0],
        )],
        hlines: vec![RefLine { at: 1.0, label: "margin = 1".into(), color: BLACK }],
        vlines: vec![RefLine {
            at: b.beta,
            label: format!("chosen beta = {:.4}", Number::of(b.beta)),
            color: PALETTE[1],
        }],
        log_x: true,
        log_y: true,
        ..Chart::default()
    };
    let delta = Chart {
        title: "delta_jw against beta (screening figure only)".into(),
        x_label: "beta".into(),
        y_label: "delta_jw, ell".into(),
        series: vec![
            Series::new("delta_jw", beta.clone(), b.points.iter().map(|p| p.delta_upper).collect(), PALETTE[2]),
            Series::new("ell", beta, b.points.iter().map(|p| p.ell).collect(), PALETTE[3]).dashed(),
        ],
        log_x: true,
        log_y: true,
        ..Chart::default()
    };
    let with_gain: Vec<&crate::beta_search::BetaPoint> = b.points.iter().filter(|p| p.gain_norm.is_some()).collect();
    if with_gain.is_empty() {
        return fig(
            "beta_search.svg",
            "The beta search: margin and delta_jw against beta",
            svg_row(&[margin, delta], W, H),
        );
    }
    let gain = Chart {
        title: "||L|| of the exported gain where the margin reaches the target".into(),
        x_label: "beta".into(),
        y_label: "||L||".into(),
        series: vec![Series::new(
            "||L||",
            with_gain.iter().map(|p| p.beta).collect(),
            with_gain.iter().filter_map(|p| p.gain_norm).collect(),
            PALETTE[4],
        )],
        vlines: vec![RefLine {
            at: b.beta,
            label: format!("chosen beta = {:.4}", Number::of(b.beta)),
            color: PALETTE[1],
        }],
        log_x: true,
        log_y: true,
        ..Chart::default()
    };
    fig(
        "beta_search.svg",
        "The beta search: margin, delta_jw and the exported gain's norm against beta",
        svg_row(&[margin, delta, gain], W, H),
    )
}

/// The full-diagonal search: the objective after each step.
pub fn diagonal_search(d: &DiagonalSearch) -> Result<Figure, String> {
    let step: Vec<f64> = (1..=d.lines.len()).map(|k| k as f64).collect();
    let mut margin = d.start_margin;
    let current: Vec<f64> = d
        .lines
        .iter()
        .map(|l| {
            if l.accepted {
                margin = l.search.margin;
            }
            margin
        })
        .collect();
    let chart = Chart {
        title: "Verified margin after each step of the coordinate search".into(),
        x_label: "step (one coordinate searched, the others held)".into(),
        y_label: "ell_max / ell".into(),
        series: vec![
            Series::new("margin at the current S", step.clone(), current, PALETTE[0]),
            Series::new(
                "margin the step chose",
                step.clone(),
                d.lines.iter().map(|l| l.search.margin).collect(),
                PALETTE[1],
            )
            .dashed(),
        ],
        hlines: vec![RefLine { at: 1.0, label: "margin = 1".into(), color: BLACK }],
        log_y: true,
        ..Chart::default()
    };
    let mut gain = d.start_gain_norm;
    let norms: Vec<(f64, f64)> = d
        .lines
        .iter()
        .zip(&step)
        .filter_map(|(l, &k)| {
            if l.accepted {
                gain = l.search.gain_norm;
            }
            gain.map(|g| (k, g))
        })
        .collect();
    if norms.is_empty() {
        return fig(
            "diagonal_search.svg",
            "The full-diagonal scaling search: margin after each step",
            svg_row(&[chart], W, H),
        );
    }
    let norm_chart = Chart {
        title: "||L|| of the exported gain at the current S (once the target margin is met)".into(),
        x_label: "step".into(),
        y_label: "||L||".into(),
        series: vec![Series::new(
            "||L||",
            norms.iter().map(|p| p.0).collect(),
            norms.iter().map(|p| p.1).collect(),
            PALETTE[4],
        )],
        log_y: true,
        ..Chart::default()
    };
    fig(
        "diagonal_search.svg",
        "The full-diagonal scaling search: margin and exported gain after each step",
        svg_row(&[chart, norm_chart], W, H),
    )
}

/// Paper Fig. 4: the mask states and their estimates, and the estimation error.
pub fn no_attack(s: &Simulation, names: &[String]) -> Result<Figure, String> {
    let tr = s.traces.no_attack.as_ref().ok_or("no attack-free trace")?;
    let mut series = Vec::new();
    for i in 0..names.len().min(3) {
        series.push(Series::new(names[i].clone(), tr.t.clone(), col(&tr.xi, i), PALETTE[i]));
        series
            .push(Series::new(format!("{} estimate", names[i]), tr.t.clone(), col(&tr.xi_hat, i), PALETTE[i]).dashed());
    }
    let top = tr.xi.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    let states = Chart {
        title: "Mask states (solid) and their estimates (dashed) merge".into(),
        x_label: "t (s)".into(),
        y_label: "scaled mask states".into(),
        series,
        // The range of the true states; the estimates' first transient is clipped.
        y_range: Some((-1.3 * top, 2.2 * top)),
        ..Chart::default()
    };
    let err = Chart {
        title: match s.receiver {
            crate::sim::settings::Receiver::Exact => "Estimation error decays to rounding (exact receiver)".into(),
            crate::sim::settings::Receiver::Hold => {
                "Estimation error decays to the floor of the held receiver (a sampling effect)".into()
            }
        },
        x_label: "t (s)".into(),
        y_label: "error norm".into(),
        series: vec![
            Series::new("||xbar - xhat||", tr.t.clone(), tr.error_masked.clone(), PALETTE[0]),
            Series::new("||x - xhat|| (plant)", tr.t.clone(), tr.error_plant.clone(), PALETTE[1]),
        ],
        log_y: true,
        ..Chart::default()
    };
    fig("no_attack.svg", "No attack: de-masking estimation (paper Fig. 4)", svg_row(&[states, err], W, H))
}

/// Paper Fig. 5: the eavesdropper's error with and without the mask.
pub fn eavesdrop(s: &Simulation) -> Result<Figure, String> {
    let tr = s.traces.no_attack.as_ref().ok_or("no attack-free trace")?;
    let c = Chart {
        title: "Eavesdropper's error: it converges without the mask, not with it".into(),
        x_label: "t (s)".into(),
        y_label: "||x - x_a||".into(),
        series: vec![
            Series::new("with the mask", tr.t.clone(), tr.eavesdrop_masked.clone(), PALETTE[1]),
            Series::new("without the mask", tr.t.clone(), tr.eavesdrop_unmasked.clone(), PALETTE[0]),
        ],
        log_y: true,
        ..Chart::default()
    };
    fig("eavesdrop.svg", "Eavesdropping error with and without the mask (paper Fig. 5)", svg(&c, W, H))
}

/// The figure file of attack `k` (0-based) of a kind: `stem.svg` for the first, then
/// `stem-2.svg`, `stem-3.svg`, ...
pub fn attack_file(stem: &str, k: usize) -> String {
    if k == 0 { format!("{stem}.svg") } else { format!("{stem}-{}.svg", k + 1) }
}

/// Paper Fig. 6: the innovation under each replay attack.
pub fn replay(s: &Simulation) -> Result<Vec<Figure>, String> {
    let mut out = Vec::new();
    for (k, (r, tr)) in s.replay.iter().zip(&s.traces.replay).enumerate() {
        let Some(tr) = tr else { continue };
        let c = Chart {
            title: "Innovation under replay: it jumps with the mask, stays ~0 without".into(),
            x_label: "t (s)".into(),
            y_label: "||z||".into(),
            series: vec![
                Series::new("with the mask", tr.t.clone(), tr.innovation_masked.clone(), PALETTE[1]),
                Series::new("without the mask", tr.t.clone(), tr.innovation_unmasked.clone(), PALETTE[0]),
            ],
            hlines: vec![RefLine {
                at: r.threshold.sqrt(),
                label: format!("detector sqrt(nu) = {:.3e}", r.threshold.sqrt()),
                color: BLACK,
            }],
            vlines: vec![
                RefLine { at: r.window[0], label: "replay starts".into(), color: PALETTE[5] },
                RefLine { at: r.window[1], label: "replay ends".into(), color: PALETTE[4] },
            ],
            log_y: true,
            legend: Legend::LowerRight,
            ..Chart::default()
        };
        let caption = format!(
            "Innovation under the replay attack over [{}, {}] s (paper Fig. 6)",
            Number::of(r.window[0]),
            Number::of(r.window[1])
        );
        out.push(fig(&attack_file("replay", k), &caption, svg(&c, W, H))?);
    }
    Ok(out)
}

/// Paper Fig. 7: the innovation difference under each FDI attack against its M.
pub fn fdi(s: &Simulation) -> Result<Vec<Figure>, String> {
    let mut out = Vec::new();
    for (k, (f, tr)) in s.fdi.iter().zip(&s.traces.fdi).enumerate() {
        let Some(tr) = tr else { continue };
        let mut series = vec![
            Series::new("with the mask", tr.t.clone(), tr.dz_masked.clone(), PALETTE[1]),
            Series::new("without the mask", tr.t.clone(), tr.dz_unmasked.clone(), PALETTE[0]),
        ];
        if let Some(Some(w)) = s.traces.worst_case.get(k) {
            let end = w.t.iter().position(|&t| t > s.t_end).unwrap_or(w.t.len());
            series.push(
                Series::new(
                    "worst-case direction, with the mask",
                    w.t[..end].to_vec(),
                    w.dz_masked[..end].to_vec(),
                    PALETTE[2],
                )
                .dashed(),
            );
        }
        let c = Chart {
            title: "Innovation difference under FDI: above M the attack is exposed".into(),
            x_label: "t (s)".into(),
            y_label: "||dz||".into(),
            series,
            hlines: vec![RefLine { at: f.m, label: format!("M = {}", Number::of(f.m)), color: BLACK }],
            log_y: true,
            legend: Legend::LowerRight,
            y_range: Some((1e-6, 10.0 * f.max_dz_masked.max(f.m))),
            ..Chart::default()
        };
        let caption = format!(
            "Innovation difference under the stealthy FDI attack from {} s, M = {} (paper Fig. 7)",
            Number::of(f.window[0]),
            Number::of(f.m)
        );
        out.push(fig(&attack_file("fdi", k), &caption, svg(&c, W, H))?);
    }
    Ok(out)
}

/// The FDI visibility: singular values of T(jw) with 1 marked.
pub fn visibility(s: &Simulation) -> Result<Option<Figure>, String> {
    // The visibility is the loop's, the same for every FDI attack.
    let Some(f) = s.fdi.first() else { return Ok(None) };
    let v = &f.analysis;
    let k = v.curve_sigma.first().map_or(0, Vec::len);
    let series = (0..k)
        .map(|i| {
            let name = if i == 0 {
                "sigma_max".to_string()
            } else if i + 1 == k {
                "sigma_min".to_string()
            } else {
                format!("sigma_{}", i + 1)
            };
            Series::new(
                name,
                v.curve_omega[1..].to_vec(),
                v.curve_sigma[1..].iter().map(|s| s[i]).collect(),
                PALETTE[i % PALETTE.len()],
            )
        })
        .collect();
    let c = Chart {
        title: "Singular values of T(jw): below 1 an FDI at that frequency and direction stays stealthy".into(),
        x_label: "w (rad/s)".into(),
        y_label: "singular values of T(jw)".into(),
        series,
        hlines: vec![RefLine { at: 1.0, label: "gain 1".into(), color: BLACK }],
        vlines: vec![RefLine {
            at: f.visibility_omega.max(v.curve_omega.get(1).copied().unwrap_or(1e-6)),
            label: format!("w* = {:.4}", Number::of(f.visibility_omega)),
            color: PALETTE[3],
        }],
        log_x: true,
        log_y: true,
        ..Chart::default()
    };
    fig("visibility.svg", "FDI visibility: singular values of T(jw)", svg(&c, W, H)).map(Some)
}

/// One ROC curve's series: solid with the mask, dashed without.
fn roc_series(name: String, l: &LoopDetection, color: RGBColor, masked: bool) -> Series {
    let s = Series::new(
        format!("{name} (AUC {:.3})", Number::of(l.roc.auc)),
        l.roc.false_alarm.clone(),
        l.roc.detection.clone(),
        color,
    );
    if masked { s } else { s.dashed() }
}

/// The ROC chart of `series` plus the chance diagonal.
fn roc_chart(title: &str, mut series: Vec<Series>) -> Chart {
    series.push(Series::new("chance", vec![0.0, 1.0], vec![0.0, 1.0], PALETTE[5]).dashed());
    Chart {
        title: title.into(),
        x_label: "false-alarm rate".into(),
        y_label: "detection rate".into(),
        series,
        y_range: Some((0.0, 1.02)),
        legend: Legend::LowerRight,
        ..Chart::default()
    }
}

/// Both detectors' curves of one attack, with the mask and without: chi-square in `colors.0`,
/// CUSUM in `colors.1`.
fn add_both(
    series: &mut Vec<Series>,
    name: &str,
    loops: [(&LoopDetection, Option<&LoopDetection>); 2],
    colors: (RGBColor, RGBColor),
) {
    for ((chi, cusum), masked) in loops.into_iter().zip([true, false]) {
        let which = if masked { "with the mask" } else { "without" };
        series.push(roc_series(format!("{name}, {which}, chi-square"), chi, colors.0, masked));
        if let Some(c) = cusum {
            series.push(roc_series(format!("{name}, {which}, CUSUM"), c, colors.1, masked));
        }
    }
}

/// ROC curves of the detection study at the design's attack sizes, both detectors.
pub fn roc(s: &Simulation) -> Result<Option<Figure>, String> {
    let Some(d) = s.detection.as_ref() else { return Ok(None) };
    let mut series = Vec::new();
    let label = |kind: &str, k: usize, n: usize| {
        if n > 1 { format!("{kind} {}", k + 1) } else { kind.to_string() }
    };
    let attacks = d.replay.iter().enumerate().map(|(k, a)| (label("replay", k, d.replay.len()), a, 2 * k + 1));
    let attacks = attacks.chain(d.fdi.iter().enumerate().map(|(k, a)| (label("FDI", k, d.fdi.len()), a, 2 * k + 2)));
    for (name, a, c) in attacks {
        let loops = [(&a.masked, a.cusum_masked.as_ref()), (&a.unmasked, a.cusum_unmasked.as_ref())];
        add_both(&mut series, &name, loops, (PALETTE[c % 5], PALETTE[(c + 1) % 5]));
    }
    let c = roc_chart(
        "ROC of chi-square (z'z > nu) and CUSUM (S > tau): the further above the diagonal, the better",
        series,
    );
    fig("roc.svg", "ROC curves of both detectors under sensor noise, at the design's attack sizes", svg(&c, W, H))
        .map(Some)
}

/// ROC curves at the stealthy FDI sizes (the design's direction and the worst-case sinusoid).
pub fn roc_stealthy(s: &Simulation) -> Result<Option<Figure>, String> {
    let Some(d) = s.detection.as_ref() else { return Ok(None) };
    let mut series = Vec::new();
    for (k, st) in d.fdi.iter().filter_map(|a| a.stealth.as_ref()).enumerate() {
        let sized = std::iter::once(("design's direction", &st.design, 0))
            .chain(st.against_both.as_ref().map(|b| ("against both detectors", b, 4)))
            .chain(st.worst_case.as_ref().map(|w| ("worst-case sinusoid", &w.sized, 2)));
        for (which, z, c) in sized {
            let name = format!(
                "{}{which}, M = {:.3}",
                if d.fdi.len() > 1 { format!("FDI {}, ", k + 1) } else { String::new() },
                Number::of(z.m)
            );
            let loops = [(&z.masked, z.cusum_masked.as_ref()), (&z.unprotected, z.cusum_unprotected.as_ref())];
            add_both(&mut series, &name, loops, (PALETTE[(c + 2 * k) % 5], PALETTE[(c + 1 + 2 * k) % 5]));
        }
    }
    if series.is_empty() {
        return Ok(None);
    }
    let c =
        roc_chart("ROC at the stealthy FDI sizes: the unprotected chi-square curve stays near the diagonal", series);
    fig(
        "roc_stealthy.svg",
        "ROC curves at the FDI sizes the unprotected detector does not tell from noise",
        svg(&c, W, H),
    )
    .map(Some)
}
