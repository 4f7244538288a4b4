//! The generated C code for both ends of the digital protocol (docs/method.md §12), compiled
//! with the system C compiler (C99, pedantic, warnings as errors) and driven by the inputs the
//! Rust simulator used: its `ybar` and `xhat` agree with the simulator's to 1e-12 relative over
//! 10^4 steps.

use crate::common;

use chaosmask::digital::sim::simulate;
use chaosmask::firmware::{FirmwareError, Provenance, generate, sensor};
use std::fmt::Write as _;
use std::process::Command;

const HARNESS: &str = r#"#include <stdio.h>
#include <stdlib.h>
#include "chaosmask_sensor.h"
#include "chaosmask_receiver.h"

int main(void)
{
    cm_sensor s;
    cm_receiver r;
    long k, steps;
    int i;
    double y[CM_SENSOR_NY], u[CM_RECEIVER_NU + 1], ybar[CM_SENSOR_NY], xhat[CM_RECEIVER_NX], inn[CM_RECEIVER_NY];
    if (scanf("%ld", &steps) != 1) return 2;
    cm_sensor_init(&s);
    cm_receiver_init(&r);
    for (k = 0; k < steps; k++) {
        for (i = 0; i < CM_SENSOR_NY; i++) if (scanf("%lf", &y[i]) != 1) return 2;
        for (i = 0; i < CM_RECEIVER_NU; i++) if (scanf("%lf", &u[i]) != 1) return 2;
        cm_sensor_transmit(&s, y, ybar);
        (void)cm_receiver_step(&r, ybar, u, xhat, inn);
        for (i = 0; i < CM_SENSOR_NY; i++) printf("%.17g ", ybar[i]);
        for (i = 0; i < CM_RECEIVER_NX; i++) printf("%.17g ", xhat[i]);
        printf("\n");
    }
    return 0;
}
"#;

#[test]
fn the_generated_sensor_and_receiver_match_the_simulator() {
    let (d, r) = common::reference_digital(0.01);
    let (_, scaled) = common::reference_coordinates();
    c_matches_simulator(&d, &r, &scaled.mask, &scaled.attractor.sigma, 0.1);
}

/// A map mask's sensor is the map itself (no integrator stages in the C code).
#[test]
fn a_map_masks_generated_code_matches_the_simulator() {
    let d = common::euler_map_twin();
    let r = chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap();
    let files = sensor(&Provenance { name: &d.name, sha256: &d.source.sha256 }, &r.digital, &r.mask);
    assert!(!files[1].text.contains("k2[") && files[1].text.contains("s->xi[i] = k1[i]"), "one map step");
    c_matches_simulator(&d, &r.digital, &r.mask, &r.sigma, 0.1);
}

/// A mask with elementary functions (Chua's diode, `abs`) as the Euler step of the digital
/// protocol: the C code calls `fabs` from `<math.h>`, evaluates the terms in the simulator's
/// order and matches it.
#[test]
fn an_elementary_masks_generated_code_matches_the_simulator() {
    let text = std::fs::read_to_string("designs/chua-dcmotor.toml").unwrap();
    let text = format!("{text}\n[protocol]\nkind = \"digital\"\nsample_time = 0.0005\nintegrator = \"euler\"\n");
    let d = chaosmask::design::parse_design(text.as_bytes(), std::path::Path::new("chua-digital.toml")).unwrap();
    let r = chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap();
    assert!(r.digital.feasible, "verified at 0.5 ms");
    let files = sensor(&Provenance { name: &d.name, sha256: &d.source.sha256 }, &r.digital, &r.mask);
    assert!(files[1].text.contains("#include <math.h>") && files[1].text.contains("fabs("), "{}", files[1].text);
    // The min-gain receiver is slow (||L|| = 0.03): over the 5 s compared, the plant estimate
    // moves by about 7e-4 from its zero start.
    c_matches_simulator(&d, &r.digital, &r.mask, &r.sigma, 1e-4);
}

/// Compiles both modules of `r` with a harness and compares their `ybar` and `xhat` with the
/// simulator's over 10^4 steps; `xhat` must move by more than `min_motion` for the comparison
/// to mean something.
fn c_matches_simulator(
    d: &chaosmask::design::Design,
    r: &chaosmask::digital::DigitalDesign,
    mask: &chaosmask::system::MaskModel,
    sigma: &[f64],
    min_motion: f64,
) {
    let g = r.gain.as_ref().expect("verified");
    let steps = 10_000;
    let run = simulate(&r.model, &d.plant, mask, &g.l, sigma, steps);
    let prov = Provenance { name: &d.name, sha256: &d.source.sha256 };
    let files = generate(&prov, r, mask, sigma).expect("a verified design's code");
    for f in &files {
        assert!(f.text.contains(&d.source.sha256), "{} names the design's hash", f.name);
    }
    let dir = compile_werror(&files);
    let (ny, nu, nx) = (d.plant.ny(), d.plant.nu(), d.plant.nx());
    let mut input = format!("{steps}\n");
    for k in 0..steps {
        for v in run.y[k * ny..(k + 1) * ny].iter().chain(&run.u[k * nu..(k + 1) * nu]) {
            let _ = write!(input, "{v:e} ");
        }
        input.push('\n');
    }
    let input_path = dir.path().join("input.txt");
    std::fs::write(&input_path, input).unwrap();
    let out =
        Command::new(dir.path().join("harness")).stdin(std::fs::File::open(&input_path).unwrap()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<Vec<f64>> =
        text.lines().map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), steps);
    // Relative to each signal's largest magnitude over the run (an estimate passing through
    // zero has no relative error of its own there).
    let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (sy, sx) = (scale(&run.ybar), scale(&run.xhat));
    assert!(sy > 0.1 && sx > min_motion, "the signals move: {sy}, {sx}");
    let mut worst = (0.0f64, 0.0f64);
    for (k, row) in rows.iter().enumerate() {
        let (c_ybar, c_xhat) = row.split_at(ny);
        for (c, r) in c_ybar.iter().zip(&run.ybar[k * ny..(k + 1) * ny]) {
            worst.0 = worst.0.max((c - r).abs() / sy);
        }
        for (c, r) in c_xhat.iter().zip(&run.xhat[k * nx..(k + 1) * nx]) {
            worst.1 = worst.1.max((c - r).abs() / sx);
        }
    }
    assert!(worst.0 <= 1e-12 && worst.1 <= 1e-12, "ybar {:e}, xhat {:e} relative", worst.0, worst.1);
    eprintln!("C against Rust over {steps} steps: ybar {:e}, xhat {:e}", worst.0, worst.1);
}

/// Writes `files` and the harness to a new folder and compiles them as C99 with `-pedantic
/// -Wall -Wextra -Werror` (and `-Wunused-but-set-variable`, which found the unused clip of a
/// zero `phi_h`); panics with the compiler's message unless it compiles.
fn compile_werror(files: &[chaosmask::firmware::CFile]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for f in files {
        std::fs::write(dir.path().join(&f.name), &f.text).unwrap();
    }
    std::fs::write(dir.path().join("main.c"), HARNESS).unwrap();
    let cc = Command::new("cc")
        .args(["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wunused-but-set-variable", "-O2"])
        .args(["-o", "harness", "main.c", "chaosmask_sensor.c", "chaosmask_receiver.c", "-lm"])
        .current_dir(dir.path())
        .output()
        .expect("a C compiler (cc)");
    assert!(cc.status.success(), "{}", String::from_utf8_lossy(&cc.stderr));
    dir
}

/// The digital protocol's C export of `text` (a design file): the code of a verified design,
/// or the refusal of an unverified one.
fn export_of(text: &str, name: &str) -> Result<Vec<chaosmask::firmware::CFile>, FirmwareError> {
    let d = chaosmask::design::parse_design(text.as_bytes(), std::path::Path::new(name)).unwrap();
    let r = chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap();
    generate(&Provenance { name: &d.name, sha256: &d.source.sha256 }, &r.digital, &r.mask, &r.sigma)
}

/// The chaotic cubic Chua system (alpha = 10, beta = 100/7, diode x^3/16 - x/6; largest Lyapunov
/// exponent about 0.32 /s here) beside a mass-spring-damper plant.
const CUBIC_CHUA: &str = "name = \"cubic-chua\"\n[plant]\nA = [[0.0, 1.0], [-4.0, -0.8]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\nx0 = [0.1, 0.0]\n[mask]\nstates = [\"x\", \"y\", \"z\"]\nPhi = [[1.6666666666666667, 10.0, 0.0], [1.0, -1.0, 1.0], [0.0, -14.285714285714286, 0.0]]\nphi = [\"-0.625*x^3\", \"0\", \"0\"]\nLambda = [[1.0, 0.0, 0.0]]\nxi0 = [0.7, 0.0, 0.0]\n[lmi]\nform = \"structured\"\n[protocol]\nkind = \"digital\"\nsample_time = 0.005\nintegrator = \"heun\"\n";

/// Every verified design's code compiles with warnings as errors, whatever the mask (quadratic,
/// cubic, piecewise linear) and on random plants nobody tuned (seeds 4201 to 4205); an
/// unverified design gets no code and a reason, and no generated text ever holds a non-finite
/// literal (issue 42: a map with a zero nonlinearity gave `LMI margin infe0` and C that failed
/// `-Werror` with `variable 'sat' set but not used`).
#[test]
fn every_verified_designs_code_compiles_with_werror_and_an_unverified_one_gets_none() {
    let mut texts: Vec<(String, String)> = vec![
        ("twin".into(), std::fs::read_to_string("designs/b747-rossler-digital.toml").unwrap()),
        ("cubic".into(), CUBIC_CHUA.into()),
        (
            "pwl".into(),
            format!(
                "{}\n[protocol]\nkind = \"digital\"\nsample_time = 0.0005\nintegrator = \"euler\"\n",
                std::fs::read_to_string("designs/chua-dcmotor.toml").unwrap()
            ),
        ),
    ];
    for seed in 4201..4206u64 {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        let plant = common::random_plant(&mut rng, &common::PlantSpec::new(4));
        let extra = "[lmi]\nform = \"structured\"\n[protocol]\nkind = \"digital\"\nsample_time = 0.01\n";
        texts.push((format!("plant {seed}"), common::design_text(&format!("p{seed}"), &plant, Some(100.0), extra)));
    }
    let mut verified = 0;
    for (what, text) in &texts {
        match export_of(text, "x.toml") {
            Ok(files) => {
                verified += 1;
                for f in &files {
                    assert!(f.text.lines().all(|l| !l.contains("infe0") && !l.contains("NaN")), "{what}: {}", f.name);
                }
                compile_werror(&files);
            }
            Err(FirmwareError::NotVerified(why)) => assert!(!why.is_empty(), "{what}: a refusal names its reason"),
            Err(e) => panic!("{what}: {e}"),
        }
    }
    assert!(
        verified >= 3,
        "the twin, the cubic and the piecewise-linear designs verify: {verified} of {}",
        texts.len()
    );
    // The break-it map: phi_h = 0, box from orbits that settle. Not verified, so no code, and the
    // reason says the mask is not chaotic.
    let henon = std::fs::read_to_string("designs/b747-henon-digital.toml").unwrap();
    let flat = common::replace_once(&henon, "map = [\"1 - 1.4*x^2 + y\", \"0.3*x\"]", "map = [\"0.5*x\", \"0.5*y\"]");
    match export_of(&flat, "flat.toml") {
        Err(FirmwareError::NotVerified(why)) => assert!(why.contains("not shown chaotic"), "{why}"),
        other => panic!("the zero nonlinearity must be refused: {:?}", other.map(|f| f.len())),
    }
}
