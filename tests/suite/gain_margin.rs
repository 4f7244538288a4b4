//! The exported gain's own margin (docs/method.md §2.8): a feasible verdict implies it is at least
//! 1 (in both protocols), it lies below the gain's bounded-real limit, and `check`'s `min_margin`
//! gates it, not the LMI's headroom.

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use common::replace_once;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

/// Every shipped design with a verified gain: the gain margin is at least 1 and, by the strict
/// bounded-real lemma (§2.6), its verified ell_max is below 1 / ||H||_inf, whose attained lower
/// end the H-infinity bracket computes independently (by the level-set method, not an LMI).
#[test]
fn a_feasible_verdict_implies_a_gain_margin_of_at_least_one_on_every_shipped_design() {
    let mut paths: Vec<_> = std::fs::read_dir("designs").unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    let mut feasible = 0;
    for p in paths.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let d = chaosmask::design::load(p).unwrap();
        // Both protocols go through the one synthesis (the digital one on the discrete LMI,
        // whose ell and bounded-real norm are in the delta form's units, ell_h / h).
        let s = if d.protocol.digital().is_some() {
            chaosmask::pipeline::digital(&d, &mut chaosmask::Quiet).unwrap().digital.synthesis
        } else {
            chaosmask::pipeline::synth(&d, &AnalysisSettings::for_synthesis(), &mut chaosmask::Quiet).unwrap().synthesis
        };
        let s = &s;
        let Some((_, gain)) = s.outcome.feasible() else {
            assert!(s.gain_margin.is_none() || s.given_gain, "{}", p.display());
            continue;
        };
        feasible += 1;
        let m = s.gain_margin.as_ref().expect("a feasible verdict has a gain margin");
        assert!(m.margin >= 1.0 && m.ell_max_verified >= s.ell, "{}: gain margin {}", p.display(), m.margin);
        assert!(m.certificate.is_some(), "{}", p.display());
        let limit = 1.0 / gain.hinf.lower;
        assert!(
            m.ell_max_verified <= limit * (1.0 + 1e-9),
            "{}: {} above 1/||H|| = {limit}",
            p.display(),
            m.ell_max_verified
        );
        // And it is close to that limit (the SDP's eps margins cost a few digits only).
        assert!(m.ell_max_verified >= limit * (1.0 - 1e-3), "{}: {} vs {limit}", p.display(), m.ell_max_verified);
    }
    // b747-rossler-files.toml is the reference design's numbers read from data files;
    // chua-dcmotor.toml and hopfield-tanh-dcmotor.toml have masks with elementary functions;
    // b747-rossler-digital.toml is the digital protocol's.
    assert_eq!(feasible, 9, "the nine shipped feasible designs");
}

/// The reference design's headroom is 7.16 and its exported gain's margin 3.15: min_margin = 5
/// fails, naming the gain's margin, and min_margin = 3 passes. Before, check gated the headroom.
#[test]
fn check_gates_the_exported_gains_margin_not_the_lmis_headroom() {
    let dir = tempfile::tempdir().unwrap();
    for (min, code) in [("5.0", 1), ("3.0", 0)] {
        let text = replace_once(common::REFERENCE, "min_margin = 1.0", &format!("min_margin = {min}"));
        let path = dir.path().join(format!("ref-{min}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = Command::new(BIN).args(["check", "--json", "-q"]).arg(&path).output().unwrap();
        assert_eq!(out.status.code(), Some(code), "{}", String::from_utf8_lossy(&out.stdout));
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let r = if json.is_array() { json[0].clone() } else { json["results"][0].clone() };
        assert_eq!(r["margin_kind"], "gain", "{r}");
        let (margin, headroom) = (r["margin"].as_f64().unwrap(), r["lmi_headroom"].as_f64().unwrap());
        assert!(margin > 3.0 && margin < 5.0 && headroom > 5.0, "{r}");
        if code == 1 {
            let failures = r["failures"].to_string();
            assert!(
                failures.contains("the exported gain's margin") && failures.contains("below min_margin = 5"),
                "{failures}"
            );
        }
    }
}

/// The gain file and the C header say which margin is which.
#[test]
fn the_gain_file_and_the_c_header_name_both_margins() {
    let dir = tempfile::tempdir().unwrap();
    let h = dir.path().join("gain.h");
    let json = dir.path().join("gain.json");
    for out in [&h, &json] {
        let st = Command::new(BIN).args(["synth", "-q", "designs/b747-rossler.toml", "-o"]).arg(out).status().unwrap();
        assert!(st.success());
    }
    let header = std::fs::read_to_string(&h).unwrap();
    assert!(
        header.contains("this gain's margin = ") && header.contains("the LMI's headroom over all gains = "),
        "{header}"
    );
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (margin, headroom) = (file["margin"].as_f64().unwrap(), file["lmi_headroom"].as_f64().unwrap());
    assert!(margin >= 1.0 && margin < headroom, "{file}");
    assert!((file["ell_max"].as_f64().unwrap() / file["ell"].as_f64().unwrap() - margin).abs() < 1e-12 * margin);
}
