//! `chaosmask analyze DESIGN...`: stages 1-4, unscaled and scaled.

use super::progress::Bar;
use super::{EXIT_OK, Failure, fmt_vec, load_design, print_json};
use chaosmask::analysis::{Analysis, AnalysisSettings, CoordinateAnalysis};
use chaosmask::pipeline;
use chaosmask::unobservability::Method;
use std::path::PathBuf;

/// Options of `analyze`.
pub struct Options {
    pub json: bool,
    pub method: Method,
    pub tol: f64,
    pub quiet: bool,
}

fn column(c: &CoordinateAnalysis) -> [String; 10] {
    let u = &c.unobservability;
    [
        format!("{:.6}", c.lipschitz.upper),
        format!("{:.6}", c.lipschitz.lower),
        format!("{:.9}", u.delta_jw.lower),
        format!("{:.9}", u.delta_jw.upper),
        format!("{:.6}", u.delta_jw.omega),
        u.delta_c.as_ref().map_or("-".into(), |e| format!("[{:.6}, {:.6}]", e.lower, e.upper)),
        match (&u.cross_check, u.methods_agree) {
            (Some(x), Some(agree)) => format!(
                "{} ({:?} [{:.9}, {:.9}])",
                if agree { "agree" } else { "DISAGREE" },
                x.method,
                x.lower,
                x.upper
            ),
            _ => "-".into(),
        },
        format!("{} (ratio {:.3})", if c.screening.delta_exceeds_ell { "yes" } else { "no" }, c.screening.ratio),
        format!("{:?}", u.delta_jw.method),
        fmt_vec(&c.attractor.sigma, 6),
    ]
}

fn print_text(name: &str, a: &Analysis) {
    let b = &a.attractor;
    println!("{name}: analysis");
    println!(
        "  attractor box: sigma = {}  ({} steps, {:.3} s; first-half vs whole change {:.3} %{})",
        fmt_vec(&b.sigma, 6),
        b.steps.accepted,
        b.seconds,
        100.0 * b.convergence,
        if b.converged { "" } else { ", NOT converged" }
    );
    for w in &b.warnings {
        println!("  warning: {w}");
    }
    let labels = [
        "ell, certified upper (used by the LMI)",
        "ell, lower (attained)",
        "delta_jw lower (certified)",
        "delta_jw upper (attained)",
        "w* (rad/s)",
        "delta_c (Eising, complex plane)",
        "cross-check",
        "screening: delta_jw > ell",
        "delta_jw method",
        "sigma in these coordinates",
    ];
    let un = column(&a.unscaled);
    let sc = a.scaled.as_ref().map(column);
    match &a.scaled {
        Some(s) => println!(
            "  {:<40} {:<36} scaled: S = {} ({} mode)",
            "",
            "unscaled",
            fmt_vec(&s.scaling.s, 6),
            s.scaling.mode.as_str()
        ),
        None => println!("  {:<40} unscaled (the design has no scaling)", ""),
    }
    for (i, l) in labels.iter().enumerate() {
        match &sc {
            Some(sc) => println!("  {:<40} {:<36} {}", l, un[i], sc[i]),
            None => println!("  {:<40} {}", l, un[i]),
        }
    }
    if let (Some(s), Some(o)) = (&a.scaled, &a.scaled_other_mode) {
        let other = match s.scaling.mode {
            chaosmask::design::ScalingMode::Mask => "coordinates",
            chaosmask::design::ScalingMode::Coordinates => "mask",
        };
        println!(
            "  same S in \"{other}\" mode: delta_jw in [{:.9}, {:.9}] at w* = {:.6}",
            o.delta_jw.lower, o.delta_jw.upper, o.delta_jw.omega
        );
    }
    for c in std::iter::once(&a.unscaled).chain(a.scaled.as_ref()) {
        for w in &c.unobservability.warnings {
            println!("  warning: {w}");
        }
    }
    println!("  note: delta_jw > ell is a screening figure only; feasibility is decided by the LMI (chaosmask synth)");
}

/// Runs the analysis of each design.
pub fn run(paths: &[PathBuf], opts: &Options) -> Result<u8, Failure> {
    let mut settings = AnalysisSettings::default();
    settings.unobservability.method = opts.method;
    settings.unobservability.tol = opts.tol;
    let mut all = Vec::new();
    for p in paths {
        let d = load_design(p)?;
        let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
        let a = pipeline::scaled_analysis(&d, &settings, &mut bar);
        bar.finish();
        let (a, _) =
            a.map_err(|e| Failure::failed(anyhow::Error::new(e).context(format!("{}: analysis failed", p.display()))))?;
        if !opts.json {
            print_text(&d.name, &a);
        }
        all.push(serde_json::json!({ "design": d.name, "analysis": a }));
    }
    if opts.json {
        if all.len() == 1 {
            print_json(&all[0]["analysis"])?;
        } else {
            print_json(&all)?;
        }
    }
    Ok(EXIT_OK)
}
