//! `chaosmask synth DESIGN [-o FILE] [--format json|toml|c] [--json]`

use super::progress::Bar;
use super::{EXIT_FAILED, EXIT_OK, Failure, fmt_vec, load_design, print_json_results};
use chaosmask::SynthReport;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::export::{GainFormat, gain_file, render};
use chaosmask::lmi::LmiStatus;
use chaosmask::pipeline;
use chaosmask::summary::{SynthSummary, synth_summary};
use chaosmask::tables::margins_table;
use std::path::PathBuf;

/// Options of `synth`.
pub struct Options {
    pub output: Option<PathBuf>,
    pub format: Option<GainFormat>,
    pub json: bool,
    pub quiet: bool,
}

fn print_text(s: &SynthSummary, report: &SynthReport) {
    let l = &s.lmi;
    println!("{}: {}", s.design, s.status.as_str());
    if report.evidence_gap().is_some() {
        println!("  mask: {}", s.mask.message);
        println!("  LMI for the measured box: {}", l.message);
    } else {
        println!("  {}", l.message);
    }
    println!(
        "  form {} / objective {}{}; ell = {:.6e}, eps = {:e}, decay rate = {}",
        l.form.as_str(),
        l.objective.as_str(),
        if l.given_gain { " (given gain checked)" } else { "" },
        l.ell,
        l.eps,
        l.decay_rate
    );
    println!(
        "  scaling S = {} ({} mode{})",
        fmt_vec(&s.scaling.s, 6),
        s.scaling.mode.as_str(),
        s.scaling.beta.map_or(String::new(), |b| format!(", beta = {b}"))
    );
    println!("  Lipschitz margins (verified lower end, solver estimate):");
    print!("{}", margins_table(&report.synthesis).to_text(4));
    if let Some(g) = &s.gain {
        println!(
            "  ||L||_2 = {:.6}; slowest observer pole {:.6}; tolerates ell < {:.6} (bounded-real test)",
            g.norm, g.slowest_pole, g.ell_tolerated
        );
        println!("  L =");
        for row in &g.l {
            println!("    {}", fmt_vec(row, 6));
        }
        let poles: Vec<String> = s
            .observer_poles
            .iter()
            .map(|[re, im]| if *im == 0.0 { format!("{re:.4}") } else { format!("{re:.4}{im:+.4}j") })
            .collect();
        println!("  observer poles: {}", poles.join(", "));
    }
    if let Some(o) = &s.other_mode {
        println!(
            "  same gain in \"{}\" mode: {} (Hurwitz: {}, margin {:.4}) - {}",
            o.mode.as_str(),
            o.status.as_str(),
            o.hurwitz.map_or("-".into(), |h| h.to_string()),
            o.margin,
            o.message
        );
    }
    if let Some(b) = &s.beta_search {
        println!(
            "  beta search: chose beta = {:.6} (margin {:.4}) from {} points in {:.2} s",
            b.beta,
            b.margin,
            b.points.len(),
            b.seconds
        );
    }
    for h in &report.hints {
        println!("  hint: {h}");
    }
}

/// Runs `synth` on each design; exits 1 if any is not feasible.
pub fn run(paths: &[PathBuf], opts: &Options) -> Result<u8, Failure> {
    if opts.output.is_some() && paths.len() > 1 {
        return Err(Failure::input(anyhow::anyhow!("-o FILE takes a single design")));
    }
    let format = match (&opts.output, opts.format) {
        (_, Some(f)) => Some(f),
        (Some(p), None) => Some(GainFormat::from_extension(p).ok_or_else(|| {
            Failure::input(anyhow::anyhow!(
                "{}: cannot tell the format from the extension; use .json, .toml or .h, or --format",
                chaosmask::text::path(p)
            ))
        })?),
        (None, None) => None,
    };
    let mut code = EXIT_OK;
    let mut summaries = Vec::new();
    for p in paths {
        let d = load_design(p)?;
        let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
        let report = pipeline::synth(&d, &AnalysisSettings::for_synthesis(), &mut bar).map_err(|e| {
            Failure::failed(anyhow::Error::new(e).context(format!("{}: synthesis failed", chaosmask::text::path(p))))
        })?;
        bar.finish();
        let s = synth_summary(&d, &report);
        if !opts.json {
            print_text(&s, &report);
        }
        if s.status != LmiStatus::Feasible {
            code = EXIT_FAILED;
            if let Some(out) = &opts.output {
                eprintln!("{}: not written: {} is {}", chaosmask::text::path(out), d.name, s.status.as_str());
            }
        } else if let (Some(out), Some(fmt)) = (&opts.output, format) {
            let file = gain_file(&d, &report).map_err(Failure::failed)?;
            let text = render(&file, &d, &report, fmt);
            chaosmask::output::write_atomic(out, text.as_bytes()).map_err(Failure::failed)?;
            if !opts.json {
                println!("  wrote {}", chaosmask::text::path(out));
            }
        }
        summaries.push(s);
    }
    if opts.json {
        print_json_results(&summaries)?;
    }
    Ok(code)
}
