//! Scaling study: what a user waits for, `chaosmask synth` as a process, on 5 seeded random
//! plants per size (nx = 4, 8, 16, 32, 64 and the extended-dimension limit n = 200, nx = 197),
//! with the Rossler prototype-4 mask (beta = 100, "mask" mode), ny = 2, the structured form;
//! and, on the first plant of each size, the stages that dominate. `cargo bench --bench
//! scaling`; `cargo run --release --example benchmarks` reports the median and the worst plant
//! per size, the peak memory of each, and fits the exponents.
//!
//! The plants are lightly damped on purpose: `A = R / sqrt(nx) - (0.65 + U(0, 0.6)) I` with
//! `R_ij ~ U(-1, 1)` (the circular law puts `R / sqrt(nx)`'s spectrum within a radius of about
//! `1 / sqrt 3 = 0.577`, so the slowest mode's real part is between about -0.07 and -1.2), one
//! random input, `C` dense. Slow plant modes are what push the structured LMI's margin below its
//! eps floor, the case that once sent large designs to a minutes-long SDP.

#[path = "../tests/suite/common/mod.rs"]
mod common;

use chaosmask::Quiet;
use chaosmask::analysis::{AnalysisSettings, analyze_with_box, measure_box};
use chaosmask::design::{LmiForm, ScalingMode, load};
use chaosmask::lmi::feasibility::sdp;
use chaosmask::lmi::riccati::riccati_certificate;
use chaosmask::lmi::{LmiSettings, ObserverLmi, lipschitz_margin};
use chaosmask::pipeline::synth;
use chaosmask::scaling::Scaling;
use chaosmask::unobservability::{Method, delta_jw};
use common::{PlantSpec, Shift, design_text, random_plant};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Plant sizes of the study (197 + 3 = 200, the documented extended-dimension limit).
pub const SIZES: [usize; 6] = [4, 8, 16, 32, 64, 197];

/// Random plants per size.
pub const PLANTS: u64 = 5;

/// Where the study's design files are written (read again by `examples/benchmarks.rs`).
pub const DESIGNS: &str = "target/scaling-designs";

/// The study's plant of size `nx` and seed `seed` (see the module documentation).
fn spec(nx: usize) -> PlantSpec {
    PlantSpec {
        a_div: (nx as f64).sqrt(),
        shift: Shift::Uniform { base: 0.65, spread: 0.6 },
        ..PlantSpec::scaling_study(nx)
    }
}

/// Writes the design file of plant `seed` of size `nx`; returns its path.
fn design_file(nx: usize, seed: u64) -> PathBuf {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (nx as u64) << 8);
    let plant = random_plant(&mut rng, &spec(nx));
    let text = design_text(&format!("scaling-{nx}-{seed}"), &plant, Some(100.0), "[lmi]\nform = \"structured\"\n");
    std::fs::create_dir_all(DESIGNS).expect("target/ is writable");
    let path = Path::new(DESIGNS).join(format!("nx{nx}-seed{seed}.toml"));
    std::fs::write(&path, text).expect("target/ is writable");
    path
}

fn processes(c: &mut Criterion) {
    let bin = env!("CARGO_BIN_EXE_chaosmask");
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10).warm_up_time(Duration::from_secs(1));
    for nx in SIZES {
        g.measurement_time(Duration::from_secs(if nx > 100 { 40 } else { 4 }));
        for seed in 1..=PLANTS {
            let path = design_file(nx, seed);
            g.bench_with_input(BenchmarkId::new(format!("synth process/{nx}"), seed), &path, |b, p| {
                b.iter(|| {
                    let out = Command::new(bin).args(["synth", "-q"]).arg(p).output().unwrap();
                    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&out.stderr));
                })
            });
        }
    }
    g.finish();
}

fn stages(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    let settings = AnalysisSettings::for_synthesis();
    for nx in SIZES.into_iter().filter(|&nx| nx <= 64) {
        let d = load(&design_file(nx, 1)).unwrap();
        let bx = measure_box(&d).unwrap();
        let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
        let a = analyze_with_box(&d, bx.clone(), Some(&sc), &settings).unwrap();
        let co = a.design_coordinates();
        let ell = co.lipschitz.upper;
        let ls = LmiSettings::default();
        g.bench_with_input(BenchmarkId::new("delta_jw 1e-8 hamiltonian", nx), &nx, |b, _| {
            b.iter(|| delta_jw(co.system.a_bar.as_ref(), co.system.c_bar.as_ref(), 1e-8, Method::Hamiltonian).unwrap())
        });
        let st = ObserverLmi::new(&co.system, &co.mask.phi, LmiForm::Structured, 0.0, 1e-6);
        g.bench_with_input(BenchmarkId::new("riccati feasibility", nx), &nx, |b, _| {
            b.iter(|| riccati_certificate(&st, ell.powi(-2), &ls.riccati).expect("the route certifies these designs"))
        });
        g.bench_with_input(BenchmarkId::new("structured margin (planned routes)", nx), &nx, |b, _| {
            b.iter(|| lipschitz_margin(&st, ell, &ls).unwrap())
        });
        if nx <= 32 {
            // The SDP the planner no longer takes above 24 x 24: what the route saves.
            g.bench_with_input(BenchmarkId::new("structured feasibility by SDP", nx), &nx, |b, _| {
                b.iter(|| sdp(&st, ell.powi(-2), &ls).unwrap())
            });
        }
        g.bench_with_input(BenchmarkId::new("synth (all stages, in process)", nx), &nx, |b, _| {
            b.iter(|| synth(&d, &settings, &mut Quiet).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, processes, stages);
criterion_main!(benches);
