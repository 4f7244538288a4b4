//! `chaosmask report` on digital designs (docs/method.md §12): the report says which protocol,
//! renders h_max with its figure, and shows the exact digital loop beside the continuous twin
//! run by a held receiver; an infeasible map design still gets its report, with the obstruction,
//! and exit 1.

use chaosmask::pipeline::digital_full;
use chaosmask::progress::Quiet;
use chaosmask::tables::fmt_precise;
use std::path::Path;
use std::process::Command;

fn report(design: &str, dir: &Path) -> (i32, String) {
    let out =
        Command::new(env!("CARGO_BIN_EXE_chaosmask")).args(["report", "-q", design, "-o"]).arg(dir).output().unwrap();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap_or_default();
    (out.status.code().unwrap(), md)
}

/// The twin at 10 ms: the loop's error falls by more than 1e8 in 60 s (its spectral radius is
/// 0.996 per sample, 0.996^5400 = 4e-10 over the last tenth's start), while the held
/// continuous design keeps a floor above 1e-4, more than 10^4 times the digital one's.
#[test]
fn the_digital_twins_report_shows_h_max_and_what_the_digital_design_buys() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("twin");
    let (code, md) = report("designs/b747-rossler-digital.toml", &out);
    assert_eq!(code, 0, "{md}");
    assert!(md.contains("Protocol: **digital**, sample period h = 0.01000 s"), "{md}");
    for f in ["h_max.svg", "digital_loop.svg"] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.starts_with("<svg") && md.contains(&format!("]({f})")), "{f}");
    }
    let d = chaosmask::design::load(Path::new("designs/b747-rossler-digital.toml")).unwrap();
    let full = digital_full(&d, &mut Quiet).unwrap();
    let h = full.report.h_max.verified.expect("h_max bracketed");
    assert!(md.contains(&format!("h_max lies in [{}, ", fmt_precise(h))), "{md}");
    let l = full.digital_loop.as_ref().expect("a verified gain");
    assert!(l.floor < 1e-8 * l.initial_error, "{l:?}");
    // Between the samples the propagated estimate's error is exp(A tau) e_k, tau in [h/10, 9h/10]:
    // within exp(+-||A|| h) of the largest error at the samples.
    let i = l.intersample.as_ref().expect("computed with the loop");
    let norm_a = chaosmask::numerics::linalg::spectral_norm(d.plant.a.as_ref()).unwrap();
    let r = &full.report.digital;
    let g = r.gain.as_ref().unwrap();
    let run = chaosmask::digital::sim::simulate(&r.model, &d.plant, &full.report.mask, &g.l, &full.report.sigma, 6000);
    let e_max = run.plant_error.iter().fold(0.0f64, |m, v| m.max(*v));
    let grow = (norm_a * 0.01).exp();
    assert!(i.predicted_max <= grow * e_max && i.predicted_max >= e_max / grow, "{i:?} vs {e_max}");
    assert_eq!(i.points, 10);
    let held = full.held.as_ref().expect("the continuous twin runs");
    assert!(held.feasible && held.run.floor > 1e-4 && held.run.floor > 1e4 * l.floor, "{:?}", held.run);
    assert_eq!(full.curve.len(), 12);
    assert!(full.curve.iter().filter(|p| p.feasible).all(|p| p.h <= h * 1.000001), "{:?}", full.curve);
}

#[test]
fn the_henon_report_names_the_obstruction_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("henon");
    let (code, md) = report("designs/b747-henon-digital.toml", &out);
    assert_eq!(code, 1, "{md}");
    assert!(md.contains("obstruction (closed form)") && md.contains("no P and L pass"), "{md}");
    assert!(md.contains("largest Lyapunov exponent of the map"), "{md}");
    assert!(!out.join("digital_loop.svg").exists(), "no loop without a gain");
}
