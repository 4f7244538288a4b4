//! `chaosmask adversary DESIGN [--json]`: the known-structure adversary (docs/method.md §11).

use super::progress::Bar;
use super::{EXIT_OK, Failure, load_design, print_json_results};
use chaosmask::analysis::AnalysisSettings;
use chaosmask::key::KeyStudy;
use chaosmask::pipeline;
use chaosmask::text::Number;
use std::path::PathBuf;

fn opt(v: Option<f64>) -> String {
    v.map_or("none".into(), |t| format!("{t:.3e}"))
}

fn print_text(name: &str, k: &KeyStudy) -> Result<(), Failure> {
    outln!("{name}: known-structure adversary, {} secret parameters: {}", k.parameters.len(), k.parameters.join(", "));
    outln!(
        "  key sensitivity: unmasked means the eavesdropper's plant estimate within {} (RMS) of the receiver's; with the exact key it is {:.3e}",
        Number::of(k.tolerance_fraction),
        k.floor
    );
    for c in &k.curves {
        outln!("    {:<28} tolerance {}", c.label, opt(c.tolerance));
    }
    outln!(
        "  key tolerance {} ({}); sweep of {} curves x {} deltas in {:.2} s",
        opt(k.key_tolerance),
        k.weakest.as_deref().unwrap_or("no curve below the fraction"),
        k.curves.len(),
        k.deltas.len(),
        Number::of(k.sweep_seconds)
    );
    if !k.insensitive.is_empty() {
        outln!("  wrong by up to the prior, these still unmask the data: {}", k.insensitive.join(", "));
    }
    let r = &k.recovery;
    outln!(
        "  recovery from [{:.1}, {:.1}] s intercepted (the first {:.1} s left out), {} from {} starts x {} evaluations ({} used) in {:.2} s: {}; largest parameter error {:.3e}, plant-state error {:.3e} of its RMS; innovation energy {:.4e} (true key {:.4e})",
        Number::of(r.window[0]),
        Number::of(r.window[1]),
        Number::of(r.burn_in),
        r.method.name(),
        r.starts,
        r.budget,
        r.evaluations,
        Number::of(r.seconds),
        match (r.parameters_recovered, r.state_recovered) {
            (true, _) => "parameters recovered",
            (false, true) => "plant state recovered, parameters not",
            (false, false) => "not recovered within the budget",
        },
        r.parameter_error,
        r.plant_error,
        r.best.cost,
        r.true_cost
    );
    Ok(())
}

/// Runs the study for each design.
pub fn run(paths: &[PathBuf], json: bool, quiet: bool) -> Result<u8, Failure> {
    let mut all = Vec::new();
    for p in paths {
        let d = load_design(p)?;
        let mut bar = Bar::new(quiet || json, &d.name);
        let report = pipeline::synth(&d, &AnalysisSettings::for_synthesis(), &mut bar)
            .map_err(|e| Failure::stage(p, "synthesis failed", e))?;
        let threads = chaosmask::parallel::available_threads();
        let k = pipeline::adversary(&d, &report, threads, &mut bar).map_err(|e| {
            let file = chaosmask::text::path(p);
            if e.is_input() {
                Failure::input(anyhow::anyhow!("{file}: {e}"))
            } else {
                Failure::failed(anyhow::anyhow!("{file}: the adversary's study failed: {e}"))
            }
        })?;
        bar.finish();
        if !json {
            print_text(&d.name, &k)?;
        }
        all.push(k);
    }
    if json {
        print_json_results(&all)?;
    }
    Ok(EXIT_OK)
}
