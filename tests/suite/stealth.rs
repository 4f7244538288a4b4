//! Detector-relative stealth (docs/method.md §7.8) on the noisy shipped design: the FDI sized so
//! that the unprotected detector's alarm rate stays within the false-alarm interval, checked by
//! running the whole Monte Carlo study again with the design's M set to that size and just
//! above it; the worst-case sinusoid and the attacker who knows both detectors sized the same
//! way; and the CUSUM detector, its statistic in the loop against a second computation from
//! the recorded innovations.

use crate::common;

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::parse_design;
use chaosmask::pipeline::{simulate, simulation_model, synth};
use chaosmask::sim::detection::{AttackDetection, cusum_weights};
use chaosmask::sim::run::{PhiA, Plan, RunConfig, run};
use chaosmask::sim::stealth::cusum_window_max;
use chaosmask::sim::{Scenario, SimOptions};
use std::path::Path;

const NOISY: &str = include_str!("../../designs/b747-rossler-noisy.toml");

/// The FDI detection figures of the noisy design with its FDI's M set to `m`.
fn fdi_at(m: f64) -> AttackDetection {
    let text = common::replace_once(NOISY, "M = 0.5\n", &format!("M = {m:e}\n"));
    let d = parse_design(text.as_bytes(), Path::new("noisy.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    // 50 runs per set (the design has 100): every property below holds for any seeds.
    let opts = SimOptions { scenario: Scenario::All, runs: Some(50), ..SimOptions::default() };
    let s = simulate(&d, &r, &opts, &mut Quiet).unwrap();
    s.detection.expect("the design has noise").fdi.remove(0)
}

#[test]
fn the_stealthy_size_keeps_the_unprotected_detector_within_its_false_alarm_interval() {
    let at_design = fdi_at(0.5);
    let st = at_design.stealth.clone().expect("an FDI under noise is sized against the detector");
    let upper = st.false_alarm_ci[1];
    // At the design's M the unprotected detector sees the attack (the issue: rate 1.000).
    assert!(st.design.unprotected_rate_at_design_m > upper, "{st:?}");
    assert_eq!(st.design.unprotected_rate_at_design_m, at_design.unmasked.rate, "superposition = simulation at M");
    assert!(st.design.m > 0.0 && st.design.m < 0.5, "{}", st.design.m);
    // At the stealthy M, simulated: inside the interval; the mask's detection is reported.
    assert!(st.design.unprotected.rate <= upper, "{} > {upper}", st.design.unprotected.rate);
    assert!((0.0..=1.0).contains(&st.design.masked.rate));
    // Second route: the design itself at M*, and 0.2 % above it, through the whole study.
    let at_star = fdi_at(st.design.m);
    assert!(at_star.unmasked.rate <= upper, "{}", at_star.unmasked.rate);
    assert_eq!(at_star.masked.rate, st.design.masked.rate, "the same seeds give the same masked rate");
    let above = fdi_at(st.design.m * 1.002);
    assert!(above.unmasked.rate > upper, "M is not the largest: {} at 1.002 M*", above.unmasked.rate);
    // Both detectors ran and were calibrated (the same quantile rule, unit-tested in
    // detection.rs) on the same attack-free runs.
    assert!(at_design.cusum_masked.is_some() && at_design.cusum_unmasked.is_some());
    // The worst-case sinusoid, sized the same way: inside the interval without the mask; the
    // mask's detection there is reported, whatever it is.
    let w = st.worst_case.as_ref().expect("the visibility analysis ran");
    assert!(w.sized.m > 0.0 && w.sized.unprotected.rate <= upper, "{:?}", w.sized);
    assert!((0.0..=1.0).contains(&w.sized.masked.rate));
    // Against both unprotected detectors: each stays inside its own interval.
    let b = st.against_both.as_ref().expect("the CUSUM ran");
    let cu = at_design.cusum_unmasked.as_ref().unwrap();
    assert!(b.unprotected.rate <= upper, "{}", b.unprotected.rate);
    let b_cusum = b.cusum_unprotected.as_ref().unwrap();
    assert!(b_cusum.rate <= cu.false_alarm_ci[1], "{} > {}", b_cusum.rate, cu.false_alarm_ci[1]);
    // The chi-square-only size is caught by the unprotected CUSUM more often than that.
    let chi_only = st.design.cusum_unprotected.as_ref().unwrap();
    assert!(chi_only.rate > cu.false_alarm_ci[1], "{}", chi_only.rate);
}

/// The CUSUM statistic the time loop keeps for the unprotected loop equals the one computed
/// again from the run's recorded attack-free innovations plus the injection's term (exact
/// superposition, docs/method.md §7.8), up to the recording's f32 rounding; its normalisation
/// inverts the pilot's covariance and its bias is `ny + 0.5 sqrt(2 ny)` = 3 for two outputs.
#[test]
fn the_cusum_in_the_loop_matches_a_second_computation_from_the_recorded_innovations() {
    let d = parse_design(NOISY.as_bytes(), Path::new("noisy.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let model = simulation_model(&d, &r).unwrap();
    let (dt, std) = (d.simulation.dt, d.simulation.noise_std);
    let base = RunConfig { noise: Some((std, 7)), record_moments: true, ..RunConfig::new(40_000, dt, 1.0) };
    let pilot = run(&model, &base);
    let w = cusum_weights(&pilot, 2, &d.simulation.detector).expect("a regular covariance");
    assert_eq!(w.bias, 3.0);
    for (k, acc) in pilot.innovation_moments.iter().enumerate() {
        let n = pilot.moment_samples as f64;
        for i in 0..2 {
            for j in 0..2 {
                let ws: f64 = (0..2).map(|l| w.inv_cov[k][i * 2 + l] * acc[l * 2 + j] / n).sum();
                assert!((ws - f64::from(u8::from(i == j))).abs() < 1e-9, "W Sigma = I at ({i}, {j}): {ws}");
            }
        }
    }
    let (start, end) = (20_000, 40_001);
    let phi_a = PhiA::Sine { m: 0.03, direction: vec![0.6, 0.8], omega: 0.5 };
    let cfg = RunConfig {
        plan: Plan::Fdi { start, end, phi_a: phi_a.clone() },
        windows: vec![(start, end)],
        noise: Some((std, 8)),
        record_plain: true,
        record_moments: false,
        cusum: Some(w.clone()),
        ..base
    };
    let out = run(&model, &cfg);
    let phi: Vec<f64> = (0..end - start)
        .flat_map(|k| {
            let mut v = [0.0; 2];
            phi_a.eval(k as f64 * dt, &mut v);
            v
        })
        .collect();
    let again = cusum_window_max(&out.plain_free, &phi, 2, 1.0, &w);
    let in_loop = out.windows[0].cusum_max[1];
    assert!(in_loop > 0.0 && (again / in_loop - 1.0).abs() < 1e-4, "{again} against {in_loop}");
}
