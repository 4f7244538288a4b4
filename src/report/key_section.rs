//! The report's "Known-structure adversary" section and its two figures (docs/method.md §11).

use super::blocks::{figure, table};
use super::chart::{Chart, Legend, PALETTE, RefLine, Series, svg};
use super::figures::{Figure, H, W, fig};
use super::inputs::Ctx;
use crate::key::KeyStudy;
use crate::tables::fmt_num;
use std::fmt::Write as _;

/// The key-sensitivity curves (log-log) and the innovation-energy landscape.
pub fn key_figures(k: &KeyStudy) -> Result<Vec<Figure>, String> {
    let np = k.parameters.len();
    let series: Vec<Series> = k
        .curves
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let s =
                Series::new(c.label.clone(), k.deltas.clone(), c.relative_error.clone(), PALETTE[i % PALETTE.len()]);
            if i < np { s } else { s.dashed() }
        })
        .collect();
    let chart = Chart {
        title: "Key sensitivity: below the line the eavesdropper has unmasked the data".into(),
        x_label: "relative error of the eavesdropper's parameters, delta".into(),
        y_label: "RMS ||xhat_e - xhat|| / RMS ||xhat||".into(),
        series,
        hlines: vec![RefLine { at: k.tolerance_fraction, label: "unmasked below".into(), color: PALETTE[5] }],
        log_x: true,
        log_y: true,
        legend: Legend::LowerRight,
        ..Chart::default()
    };
    let sens = fig(
        "key_sensitivity.svg",
        "Key sensitivity: the eavesdropper's error against its key error",
        svg(&chart, W, H),
    )?;
    let (name, axis, cost) = &k.recovery.landscape;
    let finite: (Vec<f64>, Vec<f64>) =
        axis.iter().zip(cost).filter(|(_, c)| c.is_finite()).map(|(a, c)| (*a, *c)).unzip();
    let chart = Chart {
        title: format!(
            "Innovation energy along {name} (the other parameters true): a single minimum at 0 is what recovery needs"
        ),
        x_label: format!("relative error of {name}"),
        y_label: "mean ||ybar - Cbar z||^2".into(),
        series: vec![Series::new("innovation energy", finite.0, finite.1, PALETTE[0])],
        hlines: vec![RefLine { at: k.recovery.true_cost, label: "at the true key".into(), color: PALETTE[5] }],
        log_y: true,
        ..Chart::default()
    };
    let land = fig("key_landscape.svg", "The recovery attack's innovation-energy landscape", svg(&chart, W, H))?;
    Ok(vec![sens, land])
}

fn opt(v: Option<f64>) -> String {
    v.map_or("none".into(), fmt_num)
}

/// The section, when the design has `[key]`.
pub(super) fn key_section(o: &mut String, c: &Ctx<'_>) {
    let Some(k) = &c.i.key else { return };
    let _ = writeln!(o, "## Known-structure adversary\n");
    let k = match k {
        Ok(k) => *k,
        Err(e) => {
            let _ = writeln!(o, "The study could not run: {}.\n", crate::text::markdown_inline(&e.to_string()));
            return;
        }
    };
    let s = &c.i.design.key;
    let r = &k.recovery;
    let verdict = match (r.parameters_recovered, r.state_recovered) {
        (true, _) => format!(
            "recovered in {} s of data and {} s of compute",
            fmt_num(r.window[1] - r.window[0]),
            fmt_num(r.seconds)
        ),
        (false, true) => format!("the plant estimate recovered (to {}) but not the parameters", fmt_num(r.plant_error)),
        (false, false) => "not recovered within the budget".into(),
    };
    let _ = writeln!(
        o,
        "The eavesdropper knows the plant, the protocol, the mask's structure and the receiver's observer; only the mask's parameters are secret (docs/method.md §11). It intercepts `ybar` and `u`. Verdict: key tolerance {} (the relative error in every parameter at which its plant estimate is still within {} of the receiver's); recovery: {}.\n",
        opt(k.key_tolerance),
        fmt_num(k.tolerance_fraction),
        verdict
    );
    let mut rows = vec![
        vec!["secret parameters (observer coordinates)".into(), k.parameters.join(", ")],
        vec!["prior range, relative".into(), format!("+- {}", fmt_num(s.prior))],
        vec!["eavesdropper with the exact key (floor)".into(), fmt_num(k.floor)],
    ];
    for cv in &k.curves {
        rows.push(vec![format!("tolerance, {}", cv.label), opt(cv.tolerance)]);
    }
    if !k.insensitive.is_empty() {
        rows.push(vec!["wrong by the whole prior, still unmask".into(), k.insensitive.join(", ")]);
    }
    rows.extend([
        vec![
            "sweep: curves x deltas, seed, time".into(),
            format!("{} x {}, seed {}, {} s", k.curves.len(), k.deltas.len(), s.seed, fmt_num(k.sweep_seconds)),
        ],
        vec![
            "recovery: intercepted window, burn-in".into(),
            format!(
                "[{}, {}] s, the first {} s left out",
                fmt_num(r.window[0]),
                fmt_num(r.window[1]),
                fmt_num(r.burn_in)
            ),
        ],
        vec![
            "recovery: method, starts x budget (used), seed, time".into(),
            format!(
                "{}, {} x {} ({}), seed {}, {} s",
                r.method.name(),
                r.starts,
                r.budget,
                r.evaluations,
                s.seed,
                fmt_num(r.seconds)
            ),
        ],
        vec![
            "recovery: best innovation energy / at the true key".into(),
            format!("{} / {}", fmt_num(r.best.cost), fmt_num(r.true_cost)),
        ],
        vec![
            "recovery: largest parameter error; plant estimate's error".into(),
            format!("{}; {}", fmt_num(r.parameter_error), fmt_num(r.plant_error)),
        ],
    ]);
    table(o, &["quantity", "value"], &rows);
    if !r.parameters_recovered {
        let why = if r.best.cost < r.true_cost {
            "The best innovation energy found is below the true key's: over this window and burn-in the energy does not single out the key. Either the data do not identify it, and a larger budget would not help this attack, or the true key's observer has not yet forgotten its zero start; a longer burn-in (`recovery.forget`, `recovery.burn_in`) tells the two apart (docs/method.md §11)."
        } else {
            "The true key's innovation energy is below the best found: the energy identifies the key over this window, and the search did not reach it within the budget; a larger budget or a better search might."
        };
        let _ = writeln!(o, "{why}\n");
    }
    figure(o, c.figure("key_sensitivity.svg"));
    figure(o, c.figure("key_landscape.svg"));
}
