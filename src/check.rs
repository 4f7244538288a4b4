//! Driver: the CI gate. Analysis and synthesis of each design (and the simulation when the design's
//! `[check]` asks for it) against the design's requirements, designs in parallel; the CLI renders
//! the results as text or JSON, [`crate::junit`] as JUnit XML.

use crate::analysis::AnalysisSettings;
use crate::design::{Design, Expectation, load};
use crate::lmi::LmiStatus;
use crate::lmi::usability::Finding;
use crate::pipeline::{simulate, synth};
use crate::progress::Quiet;
use crate::sim::SimOptions;
use crate::text::Number;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The outcome of one design.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Every requirement holds.
    Pass,
    /// A requirement fails.
    Fail,
    /// The design file is unusable (or the computation could not run).
    Invalid,
}

/// Which margin `check` gates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MarginKind {
    /// The exported gain's own margin (docs/method.md §2.8).
    Gain,
    /// The LMI's headroom in the design's form, when there is no gain.
    LmiHeadroom,
}

impl MarginKind {
    /// How the failure and detail lines name it.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Gain => "the exported gain's margin",
            Self::LmiHeadroom => "the LMI's headroom (no gain)",
        }
    }
}

/// One design's check.
#[derive(Clone, Debug, Serialize)]
pub struct CheckResult {
    /// The file checked.
    pub path: PathBuf,
    /// Design name (the file name when it could not be read).
    pub design: String,
    /// The verdict.
    pub verdict: Verdict,
    /// The LMI status, when synthesis ran.
    pub lmi_status: Option<LmiStatus>,
    /// The verified margin `min_margin` gates: the exported gain's own margin when there is a
    /// gain (docs/method.md §2.8), else the LMI's headroom in the design's form.
    pub margin: Option<f64>,
    /// Which margin `margin` is: "gain" or "lmi-headroom".
    pub margin_kind: Option<MarginKind>,
    /// The LMI's headroom in the design's form (the best over all gains), for comparison.
    pub lmi_headroom: Option<f64>,
    /// Whether that margin is a lower bound only: set by the LMI's strictness floor `eps` (or
    /// the solver's resolution), so its value moves with rounding; only whether it clears
    /// `min_margin` is a verdict.
    pub margin_lower_bound: bool,
    /// `||Lbar||_2`.
    pub gain_norm: Option<f64>,
    /// What was expected.
    pub expect: Option<Expectation>,
    /// One line per requirement checked, failed or not.
    pub details: Vec<String>,
    /// Why it failed (empty on pass).
    pub failures: Vec<String>,
    /// Wall time (s).
    pub seconds: f64,
}

fn invalid(path: &Path, message: String, seconds: f64) -> CheckResult {
    CheckResult {
        path: path.to_path_buf(),
        design: path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned()),
        verdict: Verdict::Invalid,
        lmi_status: None,
        margin: None,
        margin_kind: None,
        lmi_headroom: None,
        margin_lower_bound: false,
        gain_norm: None,
        expect: None,
        details: Vec::new(),
        failures: vec![message],
        seconds,
    }
}

/// The result of a design whose stages could not run: invalid when its input is what is wrong
/// (exit 2, as every other command says of the same file), failed otherwise (exit 1, as they
/// say too).
fn not_run(design: &Design, error: &str, input: bool, started: Instant) -> CheckResult {
    let (path, seconds) = (&design.source.path, started.elapsed().as_secs_f64());
    let name = design.name.clone();
    if input {
        return CheckResult { design: name, ..invalid(path, format!("{}: {error}", crate::text::path(path)), seconds) };
    }
    CheckResult { design: name, verdict: Verdict::Fail, ..invalid(path, format!("analysis failed: {error}"), seconds) }
}

/// Checks one loaded design against its `[check]` requirements.
pub fn check_design(design: &Design) -> CheckResult {
    let started = Instant::now();
    let path = &design.source.path;
    if design.protocol.digital().is_some() {
        return check_digital(design, started);
    }
    let report = match synth(design, &AnalysisSettings::for_synthesis(), &mut Quiet) {
        Ok(r) => r,
        Err(e) => return not_run(design, &e.to_string(), e.is_input(), started),
    };
    let spec = &design.check;
    let out = &report.synthesis.outcome;
    let headroom = report.synthesis.margin();
    let (gated, kind) = match &report.synthesis.gain_margin {
        Some(m) => (m, MarginKind::Gain),
        None => (headroom, MarginKind::LmiHeadroom),
    };
    let margin = gated.margin;
    let lower_bound = gated.limited_by_eps;
    let what = kind.describe();
    let at_least = if lower_bound { " (a lower bound: set by the LMI's strictness floor eps)" } else { "" };
    let gain_norm = report.synthesis.gain().map(|g| g.norm);
    let mut details = vec![format!(
        "LMI ({} form, {}): {}",
        report.synthesis.form.as_str(),
        report.synthesis.objective.as_str(),
        out
    )];
    let mut failures = Vec::new();
    // A simulation the design's own input makes impossible (the step) makes the design invalid.
    let mut invalid = false;
    match spec.expect {
        Expectation::Infeasible => {
            details.push("expect = \"infeasible\": no verified gain may be found".into());
            if out.status() == LmiStatus::Feasible {
                failures.push(format!(
                    "expected infeasible, but a verified gain was found (margin {margin:.4})",
                    margin = Number::of(margin)
                ));
            }
        }
        Expectation::Feasible => {
            if spec.require_verified {
                details.push(
                    "require_verified: the independent eigenvalue check must pass, on a box measured over a chaotic attractor"
                        .into(),
                );
                if out.status() != LmiStatus::Feasible {
                    failures.push(format!("not verified: {out}"));
                } else if let Some(gap) = report.evidence_gap() {
                    failures.push(format!("not verified: the LMI holds for the measured box, but {gap}"));
                }
            }
            if let Some(min) = spec.min_margin {
                details.push(format!(
                    "min_margin = {min}: {what} {margin:.6}{at_least}, verified (the LMI's headroom is {:.6})",
                    Number::of(headroom.margin),
                    margin = Number::of(margin),
                    min = Number::of(min)
                ));
                if margin.is_nan() || margin < min {
                    failures.push(format!(
                        "{what} {margin:.6} is below min_margin = {min}",
                        margin = Number::of(margin),
                        min = Number::of(min)
                    ));
                }
            }
            if let Some(max) = spec.max_gain_norm {
                match gain_norm {
                    Some(n) => {
                        details.push(format!(
                            "max_gain_norm = {max}: ||L|| = {n:.6}",
                            n = Number::of(n),
                            max = Number::of(max)
                        ));
                        if n > max {
                            failures.push(format!(
                                "||L|| = {n:.6} exceeds max_gain_norm = {max}",
                                n = Number::of(n),
                                max = Number::of(max)
                            ));
                        }
                    }
                    None => failures.push(format!(
                        "max_gain_norm = {max} cannot be checked: there is no gain",
                        max = Number::of(max)
                    )),
                }
            }
            let s = &report.synthesis;
            if let Some(max) = spec.max_cond_p {
                match crate::lmi::usability::cond_p(s) {
                    Some(c) => {
                        details.push(format!("max_cond_p = {max}: cond(P) = {c:.4e}", max = Number::of(max)));
                        if c > max {
                            failures
                                .push(format!("cond(P) = {c:.4e} exceeds max_cond_p = {max}", max = Number::of(max)));
                        }
                    }
                    None => failures.push(format!(
                        "max_cond_p = {max} cannot be checked: there is no certificate",
                        max = Number::of(max)
                    )),
                }
            }
            if let Some(max) = spec.max_pole_step {
                match crate::lmi::usability::pole_step(s, design.simulation.dt) {
                    Some((_, x)) => {
                        details.push(format!(
                            "max_pole_step = {max}: |fastest pole| dt = {x:.4}",
                            x = Number::of(x),
                            max = Number::of(max)
                        ));
                        if x > max {
                            failures.push(format!(
                                "the fastest observer pole times simulation.dt is {x:.4}, above max_pole_step = {max}",
                                x = Number::of(x),
                                max = Number::of(max)
                            ));
                        }
                    }
                    None => failures.push(format!(
                        "max_pole_step = {max} cannot be checked: there is no gain",
                        max = Number::of(max)
                    )),
                }
            }
            if spec.beta_inside_range {
                for f in &report.findings {
                    if let Finding::BetaAtRangeEnd { coordinate, beta } = f {
                        failures.push(format!(
                            "beta_inside_range: the scaling search chose beta = {beta} for mask state {} at the end of its range",
                            coordinate + 1, beta = Number::of(beta)
                        ));
                    }
                }
            }
            if spec.max_key_tolerance.is_some() || spec.recovery_fails {
                match crate::pipeline::adversary(design, &report, 1, &mut Quiet) {
                    Ok(k) => {
                        details.push(format!(
                            "adversary: key tolerance {}, recovery {}",
                            k.key_tolerance.map_or("none".into(), |t| format!("{t:.3e}")),
                            if k.recovery.parameters_recovered { "succeeded" } else { "failed" }
                        ));
                        if let Some(max) = spec.max_key_tolerance
                            && k.key_tolerance.is_none_or(|t| t > max)
                        {
                            failures.push(format!(
                                "the key tolerance is {}, above max_key_tolerance = {max}",
                                k.key_tolerance
                                    .map_or("not reached on the grid (every key unmasks)".into(), |t| format!(
                                        "{t:.3e}"
                                    )),
                                max = Number::of(max)
                            ));
                        }
                        if spec.recovery_fails && k.recovery.parameters_recovered {
                            failures.push(format!(
                                "recovery_fails: the recovery attack found every parameter within {} ({} evaluations)",
                                Number::of(design.key.recovery.parameter_tolerance),
                                k.recovery.evaluations
                            ));
                        }
                    }
                    Err(e) => failures.push(format!("adversary: {e}")),
                }
            }
            if spec.simulate {
                match simulate(design, &report, &SimOptions { threads: 1, ..SimOptions::default() }, &mut Quiet) {
                    Ok(s) => {
                        let decay = spec.simulated_decay;
                        let ok = s.no_attack.final_error < decay * s.no_attack.initial_error;
                        details.push(format!(
                            "simulate: error {:.3e} -> {:.3e}",
                            s.no_attack.initial_error, s.no_attack.final_error
                        ));
                        if !ok {
                            failures.push(format!(
                                "simulated estimation error does not fall below {decay} of its start ({:.3e} -> {:.3e})",
                                s.no_attack.initial_error, s.no_attack.final_error, decay = Number::of(decay)
                            ));
                        }
                    }
                    Err(e) => {
                        invalid |= e.is_input();
                        failures.push(format!("simulation: {e}"));
                    }
                }
            }
        }
    }
    CheckResult {
        path: path.clone(),
        design: design.name.clone(),
        verdict: match (invalid, failures.is_empty()) {
            (true, _) => Verdict::Invalid,
            (false, true) => Verdict::Pass,
            (false, false) => Verdict::Fail,
        },
        lmi_status: Some(out.status()),
        margin: Some(margin),
        margin_kind: Some(kind),
        lmi_headroom: Some(headroom.margin),
        margin_lower_bound: lower_bound,
        gain_norm,
        expect: Some(spec.expect),
        details,
        failures,
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// The digital protocol's gate: the design verifies at its sample period, and `min_margin`,
/// `max_gain_norm` and `min_h_max` when given; the continuous-only requirements are refused
/// rather than skipped.
fn check_digital(design: &Design, started: Instant) -> CheckResult {
    let path = &design.source.path;
    let spec = &design.check;
    let r = match crate::pipeline::digital(design, &mut Quiet) {
        Ok(r) => r,
        Err(e) => return not_run(design, &e.to_string(), e.is_input(), started),
    };
    let d = &r.digital;
    let mut details = vec![format!(
        "digital protocol, h = {} s: {}; discrete LMI margin {:.4}; the exported gain's margin {}",
        Number::of(d.sample_time),
        if d.feasible { "verified" } else { "not verified" },
        Number::of(d.margin.margin),
        d.gain.as_ref().map_or("n/a".into(), |g| format!("{:.4}", g.gain_margin))
    )];
    let mut failures = Vec::new();
    match (spec.expect, d.feasible) {
        (Expectation::Feasible, false) => failures.push(format!(
            "not verified at h = {} s: {}",
            Number::of(d.sample_time),
            crate::digital::describe::WhyNot(d)
        )),
        (Expectation::Infeasible, true) => failures.push("expected infeasible, but a verified design exists".into()),
        _ => {}
    }
    // As in continuous time, min_margin gates the exported gain's own margin (its discrete
    // bounded-real norm), not the LMI's headroom.
    if let Some(min) = spec.min_margin
        && let Some(g) = d.gain.as_ref().filter(|_| d.feasible)
        && g.gain_margin < min
    {
        failures.push(format!(
            "the exported gain's margin {:.4} is below min_margin = {min}",
            Number::of(g.gain_margin),
            min = Number::of(min)
        ));
    }
    let norm = d.gain.as_ref().map(|g| g.norm);
    if let (Some(max), Some(n)) = (spec.max_gain_norm, norm)
        && n > max
    {
        failures.push(format!(
            "||L||_2 = {n:.4} is above max_gain_norm = {max}",
            n = Number::of(n),
            max = Number::of(max)
        ));
    }
    if let Some(min) = spec.min_h_max {
        let h = r.h_max.verified;
        details.push(format!("h_max {}", h.map_or("none in the range".into(), |h| format!(">= {h:.6} s"))));
        if h.is_none_or(|h| h < min) {
            failures.push(format!(
                "the largest verified sample period is below min_h_max = {min} s",
                min = Number::of(min)
            ));
        }
    }
    let unsupported: Vec<&str> = [
        (spec.max_cond_p.is_some(), "max_cond_p"),
        (spec.max_pole_step.is_some(), "max_pole_step"),
        (spec.simulate, "simulate"),
        (spec.max_key_tolerance.is_some(), "max_key_tolerance"),
        (spec.recovery_fails, "recovery_fails"),
    ]
    .into_iter()
    .filter_map(|(set, k)| set.then_some(k))
    .collect();
    if !unsupported.is_empty() {
        failures.push(format!("not gated for the digital protocol yet: {}", unsupported.join(", ")));
    }
    CheckResult {
        path: path.clone(),
        design: design.name.clone(),
        verdict: if failures.is_empty() { Verdict::Pass } else { Verdict::Fail },
        lmi_status: Some(if d.feasible { LmiStatus::Feasible } else { LmiStatus::Unverified }),
        margin: Some(d.gain.as_ref().map_or(d.margin.margin, |g| g.gain_margin)),
        margin_kind: Some(if d.gain.is_some() { MarginKind::Gain } else { MarginKind::LmiHeadroom }),
        lmi_headroom: Some(d.margin.margin),
        margin_lower_bound: d.margin.limited_by_eps,
        gain_norm: norm,
        expect: Some(spec.expect),
        details,
        failures,
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// Loads and checks every file, `threads` at a time; results keep the order of `paths`.
/// `on_done` is called (on the calling thread) as each design's result is ready.
pub fn check_all(paths: &[PathBuf], threads: usize, on_done: &(dyn Fn(&CheckResult) + Sync)) -> Vec<CheckResult> {
    let one = |path: &PathBuf| {
        let started = Instant::now();
        match load(path) {
            Ok(d) => check_design(&d),
            Err(e) => invalid(path, e.to_string(), started.elapsed().as_secs_f64()),
        }
    };
    crate::parallel::map_ordered(paths, threads, one, on_done)
}

/// The exit code of a set of results: 2 if any design is invalid, 1 if any fails, else 0.
pub fn exit_code(results: &[CheckResult]) -> u8 {
    if results.iter().any(|r| r.verdict == Verdict::Invalid) {
        2
    } else if results.iter().any(|r| r.verdict == Verdict::Fail) {
        1
    } else {
        0
    }
}
