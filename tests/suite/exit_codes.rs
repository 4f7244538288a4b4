//! The same file gets the same exit code from every command, and every "not verified" names its
//! reason (issue 42): a numerical failure the input causes (an overflow of `phi` over its box, a
//! mask that stays at 0, a map whose box has no width) is exit 2 naming the key, from `analyze`,
//! `synth`, `check` (JUnit too), `simulate`, `report` and `adversary` alike; a design that does
//! not verify is exit 1 with the reason in text, JSON and JUnit.

use crate::common;

use common::{DIGITAL_TWIN, REFERENCE, replace_once};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

fn run(args: &[&str], design: &Path) -> Output {
    Command::new(BIN).args(args).arg(design).current_dir(design.parent().unwrap()).output().unwrap()
}

fn text(out: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Every command in `commands` exits `code` on `design` and says `key` and `what`.
#[track_caller]
fn every_command(design: &Path, commands: &[&str], code: i32, key: &str, what: &str) {
    for c in commands {
        let out = if *c == "export" { run(&[c, "-q", "--c", "fw-out"], design) } else { run(&[c, "-q"], design) };
        let t = text(&out);
        assert_eq!(out.status.code(), Some(code), "{c} on {}: {t}", design.display());
        assert!(t.contains(key) && t.contains(what), "{c}: the key {key:?} and {what:?} in {t}");
        assert!(!t.contains("panicked"), "{t}");
    }
    let junit = run(&["check", "--format", "junit"], design);
    assert_eq!(junit.status.code(), Some(code));
    let xml = String::from_utf8(junit.stdout).unwrap();
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let tag = if code == 2 { "error" } else { "failure" };
    let node = doc.descendants().find(|n| n.has_tag_name(tag)).unwrap_or_else(|| panic!("a <{tag}> in {xml}"));
    let message = node.attribute("message").unwrap();
    assert!(message.contains(key) && message.contains(what), "JUnit {tag}: {message}");
}

const CONTINUOUS: &[&str] = &["analyze", "synth", "check", "simulate", "report", "adversary"];
const DIGITAL: &[&str] = &["synth", "check", "report", "export"];

/// The Hopfield design with `+ 1e-30*exp(exp(exp(v1)))` in phi_1: finite along the trajectory,
/// but not at the box's corner. Before: `analyze` and `synth` exited 1 with "SVD did not
/// converge" and no key, `check` called it invalid (exit 2).
#[test]
fn an_overflow_of_phi_over_its_box_is_exit_2_naming_the_component_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("designs/hopfield-tanh-dcmotor.toml").unwrap();
    let text =
        replace_once(&text, "\"2*tanh(v1) - 1.2*tanh(v2)\"", "\"2*tanh(v1) - 1.2*tanh(v2) + 1e-30*exp(exp(exp(v1)))\"");
    let p = write(dir.path(), "overflow.toml", &text);
    every_command(&p, CONTINUOUS, 2, "mask.phi[1]", "overflows a double over the box");
    assert!(!dir.path().join("reports").exists(), "no report for an unusable design");
}

/// A mask that starts at its equilibrium never moves: the attractor box has zero width. Before:
/// exit 1 from `synth`, exit 2 from `check`.
#[test]
fn a_zero_width_box_is_exit_2_naming_xi0_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "still.toml", &replace_once(REFERENCE, "xi0 = [0.1, 0.3, 0.0]", "xi0 = [0.0, 0.0, 0.0]"));
    every_command(&p, CONTINUOUS, 2, "mask.xi0", "zero width");
}

/// The Henon design with its map replaced.
fn henon_with(map: &str) -> String {
    let henon = std::fs::read_to_string("designs/b747-henon-digital.toml").unwrap();
    let t = replace_once(&henon, "map = [\"1 - 1.4*x^2 + y\", \"0.3*x\"]", &format!("map = {map}"));
    replace_once(&t, "[check]\nexpect = \"infeasible\"\n", "")
}

/// The break-it maps (issue 42). `map = ["0", "0"]`: its orbits sit at 0, a zero-width box, refused
/// as a flow's is (before: "feasible, verified", "Lyapunov exponent NaN +- NaN", and `check`
/// PASS). `map = ["0.5*x", "0.5*y"]`: a contraction, not chaotic, so not verified (before:
/// "feasible, verified" with gain margin 0, `check` PASS, and C with `LMI margin infe0` that
/// failed `-Werror`).
#[test]
fn a_map_mask_meets_the_chaos_and_box_gates_of_a_flow() {
    let dir = tempfile::tempdir().unwrap();
    let zero = write(dir.path(), "zero.toml", &henon_with("[\"0\", \"0\"]"));
    every_command(&zero, DIGITAL, 2, "mask.map", "zero width");
    let flat = write(dir.path(), "flat.toml", &henon_with("[\"0.5*x\", \"0.5*y\"]"));
    every_command(&flat, DIGITAL, 1, "not verified", "not shown chaotic");
    let json = run(&["synth", "--json"], &flat);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["digital"]["feasible"], false);
    let reasons: Vec<&str> =
        v["digital"]["not_verified"].as_array().unwrap().iter().map(|r| r["reason"].as_str().unwrap()).collect();
    assert!(reasons.contains(&"not-chaotic"), "{reasons:?}");
    assert!(!String::from_utf8_lossy(&run(&["export", "--c", "fw"], &flat).stdout).contains("wrote"));
    assert!(!dir.path().join("fw").exists(), "no C for an unverified design");
}

/// The digital twin with a given gain of zeros. Before: `synth` said "not verified" and never
/// mentioned the gain, and the JSON had `digital.gain: null` only. Now the reason names the
/// given gain and what is wrong with it, in text, JSON and JUnit.
#[test]
fn a_given_gain_that_fails_is_named_as_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let zeros = format!("[observer]\nL = [{}]\n\n[eavesdropper]", ["[0.0, 0.0]"; 7].join(", "));
    let p = write(dir.path(), "zero-gain.toml", &replace_once(DIGITAL_TWIN, "[eavesdropper]", &zeros));
    every_command(&p, &["synth", "check"], 1, "the given gain ([observer] L)", "not Schur stable");
    let json = run(&["synth", "--json"], &p);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let r = &v["digital"]["not_verified"][0];
    assert_eq!(
        (r["reason"].as_str(), r["given_gain"].as_bool(), r["status"].as_str()),
        (Some("lmi"), Some(true), Some("infeasible"))
    );
}

/// `feasible` implies a gain margin of at least 1 in both protocols (the digital one's own
/// margin is now its fixed-gain LMI's, as the continuous one's), and `h_max` is never below the
/// design's own verified period, also when that period lies below the search's range.
#[test]
fn a_verified_digital_design_has_gain_margin_at_least_one_and_h_max_at_least_h() {
    for h in [0.01, 5e-5] {
        let text = replace_once(DIGITAL_TWIN, "sample_time = 0.01\n", &format!("sample_time = {h}\n"));
        let d = chaosmask::design::parse_design(text.as_bytes(), Path::new("twin.toml")).unwrap();
        let r = chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap();
        assert!(r.digital.feasible, "h = {h}: {}", chaosmask::digital::describe::WhyNot(&r.digital));
        assert!(r.digital.gain.as_ref().unwrap().gain_margin >= 1.0);
        let m = r.digital.synthesis.gain_margin.as_ref().unwrap();
        assert!(m.margin >= 1.0 && m.certificate.is_some(), "h = {h}: {}", m.margin);
        assert!(r.h_max.verified.is_some_and(|v| v >= h), "h = {h}: {:?}", r.h_max);
    }
}

/// Numbers print in a bounded form (issue 42): `sample_time = 1e-300` printed about 300 zeros in
/// `synth` and `check`. Now no line of either holds a run of more than 20 digits, and the period
/// reads `1e-300`.
#[test]
fn a_tiny_sample_time_prints_in_scientific_form() {
    let dir = tempfile::tempdir().unwrap();
    let p =
        write(dir.path(), "tiny.toml", &replace_once(DIGITAL_TWIN, "sample_time = 0.01\n", "sample_time = 1e-300\n"));
    for args in [&["synth", "-q"][..], &["check"][..], &["check", "--format", "junit"][..]] {
        let out = run(args, &p);
        let t = text(&out);
        let longest = t.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0);
        assert!(longest <= 20, "{args:?}: a {longest}-digit run in {t}");
        assert!(t.contains("h = 1e-300 s"), "{args:?}: {t}");
    }
}
