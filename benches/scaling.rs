//! Scaling study: seeded random stable, observable plants with nx = 4, 8, 16, 32, 64, the
//! Rossler prototype-4 mask (beta = 100, "mask" mode) and ny = 2, through every stage.
//! `cargo bench --bench scaling`; BENCHMARKS.md fits the exponents.

use chaosmask::Quiet;
use chaosmask::analysis::{AnalysisSettings, analyze_with_box, measure_box};
use chaosmask::design::{Design, LmiForm, parse_design};
use chaosmask::lmi::feasibility::sdp;
use chaosmask::lmi::riccati::riccati_certificate;
use chaosmask::lmi::{LmiSettings, ObserverLmi, lipschitz_margin};
use chaosmask::pipeline::synth;
use chaosmask::scaling::Scaling;
use chaosmask::sim::run::{Plan, RunConfig, run};
use chaosmask::unobservability::{Method, delta_jw};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Duration;

/// Plant sizes of the study.
pub const SIZES: [usize; 5] = [4, 8, 16, 32, 64];

fn rows(m: &[Vec<f64>]) -> String {
    let r: Vec<String> = m
        .iter()
        .map(|row| format!("[{}]", row.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(", ")))
        .collect();
    format!("[{}]", r.join(",\n  "))
}

/// A seeded random design: A = R - (rho + 0.1 + |N(0,1)|) I (stable), B nx x 1, C 2 x nx dense
/// (observable with probability 1), the paper's Rossler mask with beta = 100 in "mask" mode.
pub fn random_design(nx: usize, seed: u64) -> Design {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ nx as u64);
    let r: Vec<Vec<f64>> =
        (0..nx).map(|_| (0..nx).map(|_| rng.random_range(-1.0..1.0) / (nx as f64).sqrt()).collect()).collect();
    let shift = 1.6 + rng.random_range(0.0..0.2);
    let a: Vec<Vec<f64>> =
        (0..nx).map(|i| (0..nx).map(|j| r[i][j] - if i == j { shift } else { 0.0 }).collect()).collect();
    let b: Vec<Vec<f64>> = (0..nx).map(|_| vec![rng.random_range(-1.0..1.0)]).collect();
    let c: Vec<Vec<f64>> = (0..2).map(|_| (0..nx).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
    let text = format!(
        r#"name = "random-{nx}"
[plant]
A = {}
B = {}
C = {}
[mask]
states = ["xi1", "xi2", "xi3"]
Phi = [[0.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.5, -0.5]]
phi = ["0", "0", "-0.5*xi2^2"]
Lambda = [[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]]
xi0 = [0.1, 0.3, 0.0]
[scaling]
beta = 100.0
coordinate = 3
mode = "mask"
[lmi]
form = "structured"
"#,
        rows(&a),
        rows(&b),
        rows(&c)
    );
    parse_design(text.as_bytes(), Path::new("random.toml")).expect("valid random design")
}

fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    let settings = AnalysisSettings::for_synthesis();
    for nx in SIZES {
        let d = random_design(nx, 42);
        let bx = measure_box(&d).unwrap();
        let sc = Scaling::beta(3, 2, 100.0, chaosmask::design::ScalingMode::Mask);
        let a = analyze_with_box(&d, bx.clone(), Some(&sc), &settings).unwrap();
        let co = a.design_coordinates();
        let ell = co.lipschitz.upper;
        let ls = LmiSettings::default();
        g.bench_with_input(BenchmarkId::new("delta_jw 1e-8 hamiltonian", nx), &nx, |b, _| {
            b.iter(|| delta_jw(co.system.a_bar.as_ref(), co.system.c_bar.as_ref(), 1e-8, Method::Hamiltonian).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("analysis stages 2-4", nx), &nx, |b, _| {
            b.iter(|| analyze_with_box(&d, bx.clone(), Some(&sc), &settings).unwrap())
        });
        let st = ObserverLmi::new(&co.system, &co.mask.phi, LmiForm::Structured, 0.0, 1e-6);
        g.bench_with_input(BenchmarkId::new("riccati feasibility", nx), &nx, |b, _| {
            b.iter(|| riccati_certificate(&st, ell.powi(-2), &ls.riccati).expect("the route certifies these designs"))
        });
        if st.dim() <= ls.plan.riccati_above_dim {
            // The SDP path; above this size synth takes the Riccati route, and one SDP solve
            // takes 10 to 17 s (see BENCHMARKS.md).
            g.bench_with_input(BenchmarkId::new("structured feasibility", nx), &nx, |b, _| {
                b.iter(|| sdp(&st, ell.powi(-2), &ls).unwrap())
            });
            g.bench_with_input(BenchmarkId::new("structured margin", nx), &nx, |b, _| {
                b.iter(|| lipschitz_margin(&st, ell, &ls).unwrap())
            });
        }
        if nx <= 16 {
            // The paper's form is a (2n x 2n) PSD cone: from nx = 32 on one solve takes tens of
            // seconds (see BENCHMARKS.md), and synth skips its side-by-side margin there.
            let pa = ObserverLmi::new(&co.system, &co.mask.phi, LmiForm::Paper, 0.0, 1e-6);
            g.bench_with_input(BenchmarkId::new("paper feasibility", nx), &nx, |b, _| {
                b.iter(|| sdp(&pa, ell.powi(-2), &ls).unwrap())
            });
        }
        let r = synth(&d, &settings, &mut Quiet).unwrap();
        if r.synthesis.gain().is_some() {
            let m = chaosmask::pipeline::simulation_model(&d, &r).unwrap();
            let cfg = RunConfig {
                steps: 60_000,
                dt: 1e-3,
                plan: Plan::None,
                windows: vec![],
                noise: None,
                threshold: 1e-4,
                trace: false,
                steady_from: None,
                eavesdropper: true,
            };
            g.bench_with_input(BenchmarkId::new("simulation 60 s", nx), &nx, |b, _| b.iter(|| run(&m, &cfg)));
        }
        g.bench_with_input(BenchmarkId::new("synth (all stages)", nx), &nx, |b, _| {
            b.iter(|| synth(&d, &settings, &mut Quiet).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, scaling);
criterion_main!(benches);
