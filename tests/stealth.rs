//! Detector-relative stealth (docs/method.md §7.8) on the noisy shipped design: the FDI sized so
//! that the unprotected detector's alarm rate stays within the false-alarm interval, checked by
//! running the whole Monte Carlo study again with the design's M set to that size and just
//! above it.

mod common;

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::parse_design;
use chaosmask::pipeline::{simulate, synth};
use chaosmask::sim::detection::AttackDetection;
use chaosmask::sim::{Scenario, SimOptions};
use std::path::Path;

const NOISY: &str = include_str!("../designs/b747-rossler-noisy.toml");

/// The FDI detection figures of the noisy design with its FDI's M set to `m`.
fn fdi_at(m: f64) -> AttackDetection {
    let text = common::replace_once(NOISY, "M = 0.5\n", &format!("M = {m:e}\n"));
    let d = parse_design(text.as_bytes(), Path::new("noisy.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let opts = SimOptions { scenario: Scenario::All, ..SimOptions::default() };
    let s = simulate(&d, &r, &opts, &mut Quiet).unwrap();
    s.detection.expect("the design has noise").fdi.remove(0)
}

#[test]
fn the_stealthy_size_keeps_the_unprotected_detector_within_its_false_alarm_interval() {
    let at_design = fdi_at(0.5);
    let st = at_design.stealth.clone().expect("an FDI under noise is sized against the detector");
    let upper = st.false_alarm_ci[1];
    // At the design's M the unprotected detector sees the attack (the issue: rate 1.000).
    assert!(st.unprotected_rate_at_design_m > upper, "{st:?}");
    assert_eq!(st.unprotected_rate_at_design_m, at_design.unmasked.rate, "superposition = simulation at M");
    assert!(st.m > 0.0 && st.m < 0.5, "{}", st.m);
    // At the stealthy M, simulated: inside the interval; the mask's detection is reported.
    assert!(st.unprotected.rate <= upper, "{} > {upper}", st.unprotected.rate);
    assert!((0.0..=1.0).contains(&st.masked.rate));
    // Second route: the design itself at M*, and 0.2 % above it, through the whole study.
    let at_star = fdi_at(st.m);
    assert!(at_star.unmasked.rate <= upper, "{}", at_star.unmasked.rate);
    assert_eq!(at_star.masked.rate, st.masked.rate, "the same seeds give the same masked rate");
    let above = fdi_at(st.m * 1.002);
    assert!(above.unmasked.rate > upper, "M is not the largest: {} at 1.002 M*", above.unmasked.rate);
}
