//! `chaosmask synth DESIGN [-o FILE] [--format json|toml|c] [--json]`

use super::progress::Bar;
use super::{EXIT_FAILED, EXIT_OK, Failure, fmt_vec, print_json_results};
use chaosmask::SynthReport;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::export::{GainFormat, gain_file, render};
use chaosmask::lmi::LmiStatus;
use chaosmask::pipeline;
use chaosmask::summary::{SynthSummary, synth_summary};
use chaosmask::tables::{detectability_lines, margins_table};
use chaosmask::text::Number;
use std::path::PathBuf;

/// Options of `synth`.
pub struct Options {
    pub output: Option<PathBuf>,
    pub format: Option<GainFormat>,
    pub json: bool,
    pub quiet: bool,
}

fn print_text(s: &SynthSummary, report: &SynthReport, names: &[String]) -> Result<(), Failure> {
    let l = &s.lmi;
    outln!("{}: {}", s.design, s.status.as_str());
    if report.evidence_gap().is_some() {
        outln!("  mask: {}", s.mask.message);
        outln!("  LMI for the measured box: {}", l.message);
    } else {
        outln!("  {}", l.message);
    }
    outln!(
        "  form {} / objective {}{}; ell = {:.6e}, eps = {:e}, decay rate = {}",
        l.form.as_str(),
        l.objective.as_str(),
        if l.given_gain { " (given gain checked)" } else { "" },
        l.ell,
        l.eps,
        Number::of(l.decay_rate)
    );
    outln!(
        "  scaling S = {} ({} mode{})",
        fmt_vec(&s.scaling.s, 6),
        s.scaling.mode.as_str(),
        s.scaling.beta.map_or(String::new(), |b| format!(", beta = {b}"))
    );
    let coords = report.analysis.design_coordinates();
    let cap = report.synthesis.mode_cap.as_ref().map(|c| (c, report.synthesis.form));
    if !coords.detectability.modes.is_empty() {
        for line in detectability_lines(&coords.detectability, cap, names) {
            outln!("  {line}");
        }
    }
    outln!("  Lipschitz margins (verified lower end, solver estimate):");
    out!("{}", margins_table(&report.synthesis).to_text(4));
    if let Some(g) = &s.gain {
        outln!(
            "  ||L||_2 = {:.6}; slowest observer pole {:.6}; tolerates ell < {:.6} (bounded-real test)",
            Number::of(g.norm),
            Number::of(g.slowest_pole),
            Number::of(g.ell_tolerated)
        );
        if let Some(m) = &l.gain_margin {
            outln!(
                "  this gain's margin {:.6}: its own LMI holds for ell up to {:.6} (verified, {} certificate); the LMI's headroom over all gains is {:.6}",
                Number::of(m.margin),
                Number::of(m.ell_max),
                m.certificate.as_str(),
                Number::of(l.margin)
            );
        }
        outln!("  L =");
        for row in &g.l {
            outln!("    {}", fmt_vec(row, 6));
        }
        let poles: Vec<String> = s
            .observer_poles
            .iter()
            .map(|[re, im]| {
                if *im == 0.0 {
                    format!("{re:.4}", re = Number::of(re))
                } else {
                    format!("{re:.4}{im:+.4}j", re = Number::of(re), im = Number::of(im))
                }
            })
            .collect();
        outln!("  observer poles: {}", poles.join(", "));
    }
    if let Some(o) = &s.other_mode {
        outln!(
            "  same gain in \"{}\" mode: {} (Hurwitz: {}, margin {:.4}) - {}",
            o.mode.as_str(),
            o.status.as_str(),
            o.hurwitz.map_or("-".into(), |h| h.to_string()),
            Number::of(o.margin),
            o.message
        );
    }
    if let Some(b) = &s.beta_search {
        outln!(
            "  beta search: chose beta = {:.6} (margin {:.4}{}) from {} points in {:.2} s: {}",
            Number::of(b.beta),
            Number::of(b.margin),
            b.gain_norm.map_or(String::new(), |g| format!(", ||L|| {g:.4}")),
            b.points.len(),
            Number::of(b.seconds),
            b.choice_note()
        );
    }
    if let Some(d) = &s.diagonal_search {
        outln!("  diagonal scaling search: {}", d.note());
    }
    for w in &report.analysis.attractor.warnings {
        outln!("  warning: {w}");
    }
    for w in &report.findings {
        outln!("  warning: {w}");
    }
    for h in &report.hints {
        outln!("  hint: {h}");
    }
    Ok(())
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
    // A path chaosmask will not write (a folder, a socket, a link to nothing) is refused before
    // any work.
    if let Some(out) = &opts.output {
        chaosmask::output::check_file(out).map_err(Failure::write)?;
    }
    let mut code = EXIT_OK;
    let mut summaries = Vec::new();
    let mut digital = Vec::new();
    for p in paths {
        let d = super::load_any_design(p)?;
        if d.protocol.digital().is_some() {
            if opts.output.is_some() {
                return Err(Failure::input(anyhow::anyhow!(
                    "{}: -o writes a continuous gain file; the digital protocol's code is written by `chaosmask export --c DIR`",
                    chaosmask::text::path(p)
                )));
            }
            let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
            let r = pipeline::digital(&d, &mut bar).map_err(|e| Failure::stage(p, "synthesis failed", e))?;
            bar.finish();
            if !r.digital.feasible {
                code = EXIT_FAILED;
            }
            if !opts.json {
                print_digital(&r)?;
            }
            digital.push(r);
            continue;
        }
        let mut bar = Bar::new(opts.quiet || opts.json, &d.name);
        let report = pipeline::synth(&d, &AnalysisSettings::for_synthesis(), &mut bar)
            .map_err(|e| Failure::stage(p, "synthesis failed", e))?;
        bar.finish();
        let s = synth_summary(&d, &report);
        let feasible = s.status == LmiStatus::Feasible;
        // The gain file is written before anything is printed about it, so a closed stdout
        // cannot stop it halfway.
        let wrote = match (&opts.output, format) {
            (Some(out), Some(fmt)) if feasible => {
                let file = gain_file(&d, &report).map_err(Failure::failed)?;
                let text = render(&file, &d, &report, fmt);
                chaosmask::output::write_file(out, text.as_bytes()).map_err(Failure::write)?;
                Some(out)
            }
            _ => None,
        };
        if !opts.json {
            print_text(&s, &report, &d.extended_state_names())?;
            if let Some(out) = wrote {
                outln!("  wrote {}", chaosmask::text::path(out));
            }
        }
        if !feasible {
            code = EXIT_FAILED;
            if let Some(out) = &opts.output {
                errln!("{}: not written: {} is {}", chaosmask::text::path(out), d.name, s.status.as_str());
            }
        }
        summaries.push(s);
    }
    if opts.json {
        match (summaries.is_empty(), digital.is_empty()) {
            (false, true) => print_json_results(&summaries)?,
            (true, false) => print_json_results(&digital)?,
            _ => {
                return Err(Failure::input(anyhow::anyhow!(
                    "--json: continuous and digital designs in one run have different records; run them separately"
                )));
            }
        }
    }
    Ok(code)
}

/// The digital protocol's `synth` as text.
fn print_digital(r: &pipeline::DigitalReport) -> Result<(), Failure> {
    let d = &r.digital;
    let map = match d.integrator {
        chaosmask::poly::map::Integrator::Map => "the mask's own map".to_string(),
        i => format!("one {} step", i.name()),
    };
    outln!(
        "{}: {} (digital protocol, h = {} s, sensor map = {map})",
        r.design,
        if d.feasible { "feasible, verified" } else { "not verified" },
        Number::of(d.sample_time),
    );
    if !d.feasible {
        outln!("  not verified: {}", chaosmask::digital::describe::WhyNot(d));
    }
    if let Some(b) = &r.map_box {
        outln!(
            "  map box: {} orbits x {} steps after {} (not the one from xi0), measured maxima {:?}, inflated by {:.0} %",
            b.orbits,
            b.measured_steps,
            b.transient_steps,
            b.measured.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>(),
            Number::of(100.0 * b.margin)
        );
        let l = &b.lyapunov;
        outln!(
            "  largest Lyapunov exponent of the map: {:.4} +- {:.4} per step ({})",
            Number::of(l.per_step),
            Number::of(l.std_error),
            if l.chaotic { "chaotic" } else { "NOT shown chaotic: the box may not be an attractor's" }
        );
    }
    outln!(
        "  sensor orbit over {} steps: largest |xi_i| / sigma_i = {:.4} ({})",
        d.box_check.steps,
        Number::of(d.box_check.worst_ratio),
        if d.box_check.inside { "inside the box" } else { "OUTSIDE the box: no bound holds along it" }
    );
    outln!(
        "  phi_h: degree {}, {} terms{}; certified ell_h in [{:.6e}, {:.6e}]",
        d.map_degree,
        d.map_terms,
        match d.map_elementary_terms {
            0 => String::new(),
            k => format!(" and {k} elementary-function terms"),
        },
        d.lipschitz.lower,
        d.lipschitz.upper
    );
    let u = &d.unobservability;
    outln!(
        "  discrete distance to unobservability in [{:.7}, {:.7}] (at theta = {:.6} rad); screening: {}",
        Number::of(u.lower),
        Number::of(u.upper),
        Number::of(u.argmin),
        if u.lower > d.lipschitz.upper { "above ell_h" } else { "not above ell_h" }
    );
    match (&d.unobservability_level_set, d.unobservability_agree) {
        (Some(b), Some(true)) => {
            outln!("    level-set method: [{:.7}, {:.7}], agrees", Number::of(b.lower), Number::of(b.upper))
        }
        (Some(b), _) => {
            outln!(
                "    level-set method: [{:.7}, {:.7}], DISAGREES: the pair may be ill-conditioned",
                Number::of(b.lower),
                Number::of(b.upper)
            )
        }
        (None, _) => {
            outln!("    level-set method: unit-circle test not resolved numerically (the bracket above stands alone)")
        }
    }
    outln!(
        "  discrete LMI ({} form, spectral radius at most {}): margin {:.4} verified (estimate {:.4}){}",
        d.margin.form.as_str(),
        Number::of(d.spectral_radius_bound),
        Number::of(d.margin.margin),
        Number::of(d.margin.margin_estimate),
        if d.margin.limited_by_eps { ", a lower bound" } else { "" }
    );
    if let Some(g) = &d.gain {
        outln!(
            "  {} gain: ||L||_2 = {:.6}; spectral radius of Abar_d - L Cbar = {:.6}",
            if g.given {
                "given"
            } else if g.min_gain {
                "exported (min-gain)"
            } else {
                "exported"
            },
            Number::of(g.norm),
            Number::of(g.spectral_radius)
        );
        outln!(
            "  its own margin {:.4} (ell up to that multiple of ell_h): discrete bounded-real norm in [{:.6}, {:.6}] at theta = {:.6} rad",
            Number::of(g.gain_margin),
            Number::of(g.bounded_real.lower),
            Number::of(g.bounded_real.upper),
            Number::of(g.bounded_real.omega)
        );
    }
    if let Some(o) = &d.obstruction {
        outln!(
            "  no gain can pass this LMI: ell_h = {:.6} >= rho = {} and phi_h's rows are among its inputs (docs/method.md §12){}",
            Number::of(o.ell_h),
            Number::of(o.rho),
            if o.attained { "; the attained lower end is above rho too" } else { "" }
        );
    }
    match (r.h_max.verified, r.h_max.fails) {
        (Some(a), Some(b)) => {
            outln!(
                "  largest sample period h_max in [{a:.6}, {b:.6}] s ({} designs)",
                r.h_max.evaluations,
                a = Number::of(a),
                b = Number::of(b)
            )
        }
        (Some(a), None) => outln!("  largest sample period h_max >= {a} s (the search's upper end)", a = Number::of(a)),
        (None, _) => outln!("  no sample period in the search's range verifies"),
    }
    Ok(())
}
