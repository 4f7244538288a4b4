//! `chaosmask simulate DESIGN [--scenario ..] [--runs N] [--json]`

use super::progress::Bar;
use super::{EXIT_OK, Failure, load_design, print_json_results};
use chaosmask::analysis::AnalysisSettings;
use chaosmask::pipeline;
use chaosmask::sim::{Scenario, SimOptions, Simulation};
use chaosmask::text::Number;
use std::path::PathBuf;

/// Options of `simulate`.
pub struct Options {
    pub scenario: Scenario,
    pub runs: Option<usize>,
    pub json: bool,
    pub quiet: bool,
}

fn opt(v: Option<f64>) -> String {
    v.map_or("never".into(), |t| format!("{t:.3} s", t = Number::of(t)))
}

fn print_text(name: &str, s: &Simulation) -> Result<(), Failure> {
    outln!(
        "{name}: simulation over {} s at dt = {} s, {} receiver{}",
        Number::of(s.t_end),
        Number::of(s.dt),
        s.receiver.as_str(),
        if s.plain_gain_designed { " (unprotected gain designed by chaosmask)" } else { "" }
    );
    let n = &s.no_attack;
    outln!(
        "  no attack: ||xbar - xhat|| from {:.4} to {:.3e}; below 1e-3 of its start after {}",
        Number::of(n.initial_error),
        n.final_error,
        opt(n.settle_time)
    );
    outln!("  guarantee: {}", n.guarantee());
    let e = &s.eavesdrop;
    outln!(
        "  eavesdropping: RMS error over the last third {:.4e} with the mask, {:.4e} without (ratio {:.3e})",
        e.rms_masked,
        e.rms_unmasked,
        e.ratio
    );
    for r in &s.replay {
        outln!(
            "  replay over [{}, {}] s: max ||z|| {:.4e} with the mask, {:.4e} without; alarm (z'z > {:e}): {} with, {} without; in alarm {:.1} % of the window with, {:.1} % without; silent again (re-lock) from {} with, {} without",
            Number::of(r.window[0]),
            Number::of(r.window[1]),
            r.max_innovation_masked,
            r.max_innovation_unmasked,
            r.threshold,
            opt(r.alarm_time_masked),
            opt(r.alarm_time_unmasked),
            Number::of(100.0 * r.alarm_fraction_masked),
            Number::of(100.0 * r.alarm_fraction_unmasked),
            r.relock_time_masked.map_or("never".into(), |t| format!("{t:.3} s")),
            r.relock_time_unmasked.map_or("never".into(), |t| format!("{t:.3} s"))
        );
    }
    for f in &s.fdi {
        outln!(
            "  FDI from {} s, M = {}: max ||dz|| {:.4} with the mask ({}), {:.4} without; attacker moves the unprotected estimate by up to {:.4}",
            Number::of(f.window[0]),
            Number::of(f.m),
            Number::of(f.max_dz_masked),
            if f.exposed { "exceeds M: exposed" } else { "stays below M: stealthy" },
            Number::of(f.max_dz_unmasked),
            Number::of(f.estimate_deviation)
        );
        let pm = |se: Option<f64>| se.map_or(String::new(), |se| format!(" +- {se:.1e}"));
        outln!(
            "  FDI visibility: min sigma_min(T(jw)) = {:.4e} at w = {:.4} rad/s; worst-case sinusoid: predicted {:.4e} (T(jw)), {:.4e} (sampled loop), {:.4e} (with the mask's mean Jacobian); simulated steady amplitude at w (lock-in) {:.4e}{} in the linear regime, {:.4e}{} at M; peak {:.4e} over all frequencies, against M = {}",
            f.visibility,
            Number::of(f.visibility_omega),
            f.worst_case_predicted,
            f.worst_case_predicted_sampled,
            f.worst_case_predicted_mean_jacobian,
            f.worst_case_linear_dz,
            pm(f.worst_case_linear_dz_se),
            f.worst_case_steady_dz,
            pm(f.worst_case_steady_dz_se),
            f.worst_case_max_dz,
            Number::of(f.m)
        );
    }
    if let Some(d) = &s.detection {
        outln!(
            "  detection under noise (std {}, {} runs per set, target false-alarm {}):",
            Number::of(d.noise_std),
            d.runs,
            Number::of(d.target_false_alarm)
        );
        for (name, a) in [("replay", &d.replay), ("fdi", &d.fdi)] {
            for a in a {
                let loops = [
                    ("masked", "chi2", Some(&a.masked)),
                    ("masked", "CUSUM", a.cusum_masked.as_ref()),
                    ("unmasked", "chi2", Some(&a.unmasked)),
                    ("unmasked", "CUSUM", a.cusum_unmasked.as_ref()),
                ];
                for (loop_name, det, l) in loops {
                    let Some(l) = l else { continue };
                    outln!(
                        "    {name:<6} {loop_name:<8} {det:<5} window [{:.1}, {:.1}] s: rate {:.3}, delay {}, AUC {:.3}, measured false alarm {:.3} [{:.3}, {:.3}], threshold {:.4e}",
                        Number::of(a.window[0]),
                        Number::of(a.window[1]),
                        Number::of(l.rate),
                        opt(l.delay),
                        Number::of(l.roc.auc),
                        Number::of(l.false_alarm),
                        Number::of(l.false_alarm_ci[0]),
                        Number::of(l.false_alarm_ci[1]),
                        l.threshold
                    );
                }
                if let Some(st) = &a.stealth {
                    let z = &st.design;
                    outln!(
                        "    fdi at the stealthy M = {:.4e} (the largest M whose unprotected chi2 alarm rate stays within [{:.3}, {:.3}]; at the design's M = {} it is {:.3}): {}",
                        z.m,
                        Number::of(st.false_alarm_ci[0]),
                        Number::of(st.false_alarm_ci[1]),
                        Number::of(st.design_m),
                        Number::of(z.unprotected_rate_at_design_m),
                        sized_rates(z)
                    );
                    if let Some(b) = &st.against_both {
                        outln!(
                            "    fdi sized against both unprotected detectors (chi2 and CUSUM) at M = {:.4e}: {}",
                            b.m,
                            sized_rates(b)
                        );
                    }
                    if let Some(w) = &st.worst_case {
                        outln!(
                            "    fdi worst-case sinusoid (w = {:.4} rad/s) at its stealthy M = {:.4e}: {}",
                            Number::of(w.omega),
                            w.sized.m,
                            sized_rates(&w.sized)
                        );
                    }
                }
            }
        }
    }
    Ok(())
}

/// Both loops' rates at a stealthy size, the masked delay, and the CUSUM's rates when it ran.
fn sized_rates(z: &chaosmask::sim::detection::StealthyFdi) -> String {
    let cusum = match (&z.cusum_unprotected, &z.cusum_masked) {
        (Some(u), Some(m)) => {
            format!("; CUSUM: unmasked rate {:.3}, masked rate {:.3}", Number::of(u.rate), Number::of(m.rate))
        }
        _ => String::new(),
    };
    format!(
        "unmasked rate {:.3}, masked rate {:.3}, delay {}{cusum}",
        Number::of(z.unprotected.rate),
        Number::of(z.masked.rate),
        opt(z.masked.delay)
    )
}

/// A simulation error as the CLI reports it: a refused input (the step) exits 2 naming the
/// file and the key, anything else exits 1.
pub fn sim_failure(p: &std::path::Path, e: chaosmask::sim::SimError) -> Failure {
    let file = chaosmask::text::path(p);
    match e.key() {
        // The message starts with the key path.
        Some(_) => Failure::input(anyhow::anyhow!("{file}: {e}; nothing was simulated")),
        None => Failure::failed(anyhow::Error::new(e).context(format!("{file}: simulation not completed"))),
    }
}

/// Runs the simulation of each design.
pub fn run(paths: &[PathBuf], opts: &Options) -> Result<u8, Failure> {
    let mut all = Vec::new();
    for p in paths {
        let d = load_design(p)?;
        let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
        let report = pipeline::synth(&d, &AnalysisSettings::for_synthesis(), &mut bar)
            .map_err(|e| Failure::stage(p, "synthesis failed", e))?;
        let so = SimOptions { scenario: opts.scenario, runs: opts.runs, ..SimOptions::default() };
        let s = pipeline::simulate(&d, &report, &so, &mut bar).map_err(|e| sim_failure(p, e))?;
        bar.finish();
        if !opts.json {
            print_text(&d.name, &s)?;
        }
        all.push(s);
    }
    if opts.json {
        print_json_results(&all)?;
    }
    Ok(EXIT_OK)
}
