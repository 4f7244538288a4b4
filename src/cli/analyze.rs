//! `chaosmask analyze DESIGN...`: stages 1-4, unscaled and scaled.

use super::progress::Bar;
use super::{EXIT_OK, Failure, fmt_vec, load_design, print_json};
use chaosmask::analysis::{Analysis, AnalysisSettings};
use chaosmask::pipeline;
use chaosmask::tables::{analysis_table, detectability_lines};
use chaosmask::text::Number;
use chaosmask::unobservability::Method;
use std::path::PathBuf;

/// Options of `analyze`.
pub struct Options {
    pub json: bool,
    pub method: Method,
    pub tol: f64,
    pub quiet: bool,
}

fn print_text(name: &str, a: &Analysis, names: &[String]) -> Result<(), Failure> {
    let b = &a.attractor;
    outln!("{name}: analysis");
    outln!(
        "  attractor box: sigma = {}  ({} steps, {:.3} s)",
        fmt_vec(&b.sigma, 6),
        b.steps.accepted,
        Number::of(b.seconds)
    );
    for line in chaosmask::tables::box_lines(b) {
        outln!("    {line}");
    }
    outln!("  mask dynamics: {}", b.lyapunov);
    for w in &b.warnings {
        outln!("  warning: {w}");
    }
    out!("{}", analysis_table(a).to_text(2));
    for line in detectability_lines(&a.design_coordinates().detectability, None, names) {
        outln!("  {line}");
    }
    if let (Some(s), Some(o)) = (&a.scaled, &a.scaled_other_mode) {
        let other = match s.scaling.mode {
            chaosmask::design::ScalingMode::Mask => "coordinates",
            chaosmask::design::ScalingMode::Coordinates => "mask",
        };
        outln!(
            "  same S in \"{other}\" mode: delta_jw in [{:.9}, {:.9}] at w* = {:.6}",
            Number::of(o.delta_jw.lower),
            Number::of(o.delta_jw.upper),
            Number::of(o.delta_jw.omega)
        );
    }
    for c in std::iter::once(&a.unscaled).chain(a.scaled.as_ref()) {
        for w in c.unobservability.iter().flat_map(|u| &u.warnings) {
            outln!("  warning: {w}");
        }
    }
    outln!("  note: delta_jw > ell is a screening figure only; feasibility is decided by the LMI (chaosmask synth)");
    Ok(())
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
        let (a, _) = a.map_err(|e| Failure::stage(p, "analysis failed", e))?;
        if !opts.json {
            print_text(&d.name, &a, &d.extended_state_names())?;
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
