//! Every design under designs/ has the outcome its description states, and the `check` gate
//! exits 0 on them, 1 on an impossible requirement and 2 on a broken file.

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::{Design, LmiForm, load, parse_design};
use chaosmask::lipschitz::{LipschitzSettings, lipschitz_bound};
use chaosmask::lmi::LmiStatus;
use chaosmask::pipeline::simulate;
use chaosmask::pipeline::synth;
use chaosmask::scaling::{Scaling, scale_mask};
use chaosmask::sim::SimOptions;
use chaosmask::system::MaskModel;
use chaosmask::{Quiet, SynthReport};
use common::reference_with;
use std::path::Path;
use std::process::Command;

fn run(name: &str) -> (Design, SynthReport) {
    let d = load(&Path::new("designs").join(name)).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    (d, r)
}

#[test]
fn reference_design_is_feasible_with_beta_100() {
    let (_, r) = run("b747-rossler.toml");
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible);
    assert_eq!(r.analysis.design_coordinates().scaling.beta, Some(100.0));
    assert!(r.synthesis.margin().margin > 1.0);
}

#[test]
fn unscaled_design_is_infeasible_on_purpose() {
    let (_, r) = run("b747-rossler-unscaled.toml");
    let s = &r.synthesis;
    assert_eq!(s.outcome.status(), LmiStatus::Infeasible, "{}", s.outcome);
    assert!(s.outcome.dual().unwrap().valid);
    // The description's figure: the pair tolerates ell up to about 0.75 (margin x ell).
    let ell_max = s.margin().margin * s.ell;
    assert!((0.73..0.77).contains(&ell_max), "{ell_max}");
}

#[test]
fn beta_search_turns_an_infeasible_design_feasible() {
    let (_, r) = run("b747-rossler-beta-search.toml");
    let b = r.beta_search.as_ref().unwrap();
    let first = &b.points[0];
    assert_eq!(first.beta, 1.0);
    assert!(first.margin < 1.0, "unscaled margin {}", first.margin);
    assert!(b.margin > 1.0 && r.synthesis.outcome.status() == LmiStatus::Feasible);
    // The margin grows with beta: the search ends at its upper bound.
    assert!((b.beta / 1000.0 - 1.0).abs() < 0.05, "chosen beta {}", b.beta);
    let ms: Vec<f64> = b.points.iter().filter(|p| p.beta <= 500.0).map(|p| p.margin).collect();
    assert!(ms.windows(2).all(|w| w[1] > w[0]), "{ms:?}");
}

#[test]
fn lorenz_is_infeasible_and_no_diagonal_scaling_helps() {
    let (d, r) = run("lorenz-b747.toml");
    assert_ne!(r.synthesis.outcome.status(), LmiStatus::Feasible);
    for m in &r.synthesis.margins {
        assert!(m.margin < 1.0, "{:?} margin {}", m.form, m.margin);
    }
    // ell >= sigma_x in any diagonally scaled coordinates: J'_23 = -(s_y/s_z) x, J'_32 = (s_z/s_y) x.
    let sigma = r.analysis.attractor.sigma.clone();
    for s in [[1.0, 1.0, 1.0], [1.0, 0.1, 0.01], [0.01, 1.0, 10.0], [3.0, 0.5, 0.5]] {
        let sc = Scaling { s: s.to_vec(), ..Scaling::identity(3) };
        let m = scale_mask(&MaskModel::from_mask(&d.mask), &sc);
        let sig: Vec<f64> = sigma.iter().zip(&s).map(|(a, b)| a * b).collect();
        let ell = lipschitz_bound(&m.phi, &sig, &[], &LipschitzSettings::default()).unwrap().upper;
        assert!(ell >= sigma[0] * (1.0 - 1e-9), "S = {s:?}: ell {ell} < sigma_x {}", sigma[0]);
    }
}

#[test]
fn sprott_f_needs_the_structured_form() {
    let (d, r) = run("sprott-f-dcmotor.toml");
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    assert!(r.synthesis.margin_of(LmiForm::Paper).unwrap().margin < 1.0);
    assert!(r.synthesis.margin_of(LmiForm::Structured).unwrap().margin > 1.0);
    assert!(r.beta_search.as_ref().unwrap().points[0].margin > 1.0, "structured is feasible unscaled");
    assert!(r.synthesis.gain().unwrap().norm < 50.0);
    let s = simulate(&d, &r, &SimOptions::default(), &mut Quiet).unwrap();
    assert!(s.no_attack.final_error < 1e-2 * s.no_attack.initial_error, "{:?}", s.no_attack);
}

#[test]
fn noisy_design_detects_the_replay_only_with_the_mask() {
    let (d, r) = run("b747-rossler-noisy.toml");
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible);
    let s = simulate(&d, &r, &SimOptions { runs: Some(30), ..SimOptions::default() }, &mut Quiet).unwrap();
    let replay = s.detection.unwrap().replay.into_iter().next().unwrap();
    assert!(
        replay.masked.rate >= 0.9 && replay.unmasked.rate <= 0.2,
        "{} vs {}",
        replay.masked.rate,
        replay.unmasked.rate
    );
}

fn check(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask")).arg("check").args(args).output().unwrap();
    (out.status.code().unwrap(), String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn check_passes_every_shipped_design() {
    let mut files: Vec<String> = std::fs::read_dir("designs")
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".toml"))
        .collect();
    files.sort();
    let args: Vec<&str> = files.iter().map(String::as_str).collect();
    let (code, out) = check(&args);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains(&format!("{} designs: {} passed, 0 failed, 0 invalid", files.len(), files.len())), "{out}");
}

#[test]
fn check_exits_1_on_an_impossible_margin_and_2_on_a_broken_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = reference_with("min_margin = 1.0", "min_margin = 1e6");
    let strict = dir.path().join("strict.toml");
    std::fs::write(&strict, &text).unwrap();
    let (code, out) = check(&[strict.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("FAIL") && out.contains("below min_margin"), "{out}");

    let broken = dir.path().join("broken.toml");
    std::fs::write(&broken, "name = \"x\"\n[plant\n").unwrap();
    let (code, out) = check(&[strict.to_str().unwrap(), broken.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}");
    assert!(out.contains("INVALID") && out.contains("malformed TOML"), "{out}");
}

#[test]
fn junit_output_is_well_formed() {
    let dir = tempfile::tempdir().unwrap();
    let text = reference_with("min_margin = 1.0", "min_margin = 1e6");
    let strict = dir.path().join("strict & <odd>.toml");
    std::fs::write(&strict, &text).unwrap();
    let (code, xml) = check(&["--format", "junit", "designs/b747-rossler.toml", strict.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
    assert!(xml.contains("tests=\"2\" failures=\"1\" errors=\"0\""), "{xml}");
    assert!(xml.contains("strict &amp; &lt;odd&gt;.toml") && !xml.contains("<odd>"));
    // Balanced testcase elements and a failure element for the strict design only.
    assert_eq!(xml.matches("<testcase ").count(), 2);
    assert_eq!(xml.matches("</testcase>").count(), 2);
    assert_eq!(xml.matches("<failure ").count(), 1);
}

#[test]
fn a_design_kept_infeasible_fails_check_once_it_becomes_feasible() {
    // expect = "infeasible" on the feasible reference: check must fail it.
    let text = reference_with("min_margin = 1.0", "expect = \"infeasible\"");
    let d = parse_design(text.as_bytes(), Path::new("flip.toml")).unwrap();
    let r = chaosmask::check::check_design(&d);
    assert_eq!(r.verdict, chaosmask::check::Verdict::Fail);
    assert!(r.failures[0].contains("expected infeasible"));
}

#[test]
fn quiet_is_accepted_by_every_command_and_changes_no_output() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_chaosmask")).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        out.stdout
    };
    let d = "designs/b747-rossler.toml";
    for cmd in [
        &["validate", d][..],
        &["analyze", "--json", d][..],
        &["synth", "--json", d][..],
        &["check", "--format", "json", d][..],
        &["simulate", "--json", "--scenario", "none", d][..],
    ] {
        let loud = run(cmd);
        let mut quiet = cmd.to_vec();
        quiet.insert(1, "-q");
        assert_eq!(run(&quiet), loud, "{cmd:?}: -q changed stdout");
        let mut long = cmd.to_vec();
        long.push("--quiet");
        assert_eq!(run(&long), loud, "{cmd:?}: --quiet changed stdout");
    }
}

#[test]
fn check_json_is_format_json_and_excludes_another_format() {
    let (a_code, a) = check(&["--json", "designs/b747-rossler.toml"]);
    let (b_code, b) = check(&["--format", "json", "designs/b747-rossler.toml"]);
    assert_eq!((a_code, b_code), (0, 0));
    assert_eq!(a, b);
    assert!(serde_json::from_str::<serde_json::Value>(&a).unwrap()[0]["verdict"] == "pass", "{a}");
    let (code, _) = check(&["--json", "--format", "junit", "designs/b747-rossler.toml"]);
    assert_eq!(code, 2, "--json with --format is a usage error");
}

#[test]
fn no_shipped_designs_box_estimate_is_exceeded_by_a_100x_longer_run() {
    // Issue 16's criterion: the box estimate of every shipped design (the box used, since none
    // sets attractor.margin) holds against a run 100 times as long from the same starts. Masks
    // with the same attractor settings are run once.
    let mut seen: Vec<(String, String)> = Vec::new();
    for entry in std::fs::read_dir("designs").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let d = load(&path).unwrap();
        // A map mask's box is iterated, not integrated (tests/digital_maps.rs checks it).
        if d.protocol.digital().is_some_and(|p| p.integrator == chaosmask::poly::map::Integrator::Map) {
            continue;
        }
        let key = (format!("{:?}", d.mask), format!("{:?}", d.attractor));
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        assert_eq!(d.attractor.margin, None, "{}: the shipped designs use the estimate", d.name);
        let mask = MaskModel::from_mask(&d.mask);
        let b = chaosmask::attractor::attractor_box(&mask, &d.attractor, &d.mask.states).unwrap();
        let l = chaosmask::attractor::long_run_check(&mask, &d.attractor, &b, 100.0).unwrap();
        assert!(l.exceeds_estimate.is_empty(), "{}: {:?} exceeds {:?}", d.name, l.sigma_long, b.estimate.upper);
        assert_eq!(b.sigma, b.estimate.upper, "{}", d.name);
    }
    assert!(seen.len() >= 3, "the Rossler, Lorenz and Sprott masks");
}
