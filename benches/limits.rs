//! The benchmark at the documented limits: every command of `chaosmask` as a process, once per
//! design, on designs at the limits of docs/design-file.md, with its wall time and peak memory
//! (`wait4` on the child). Each run is capped (address space and wall time, [`RUN_MEMORY`] and
//! [`RUN_TIMEOUT`]) so that a blow-up shows as a failed row instead of taking the machine down.
//!
//! ```text
//! cargo build --release && cargo bench --bench limits [-- FILTER] [--bin PATH]
//! ```
//!
//! The designs (written to [`DESIGNS`]), at the limits of `chaosmask::design`:
//!
//! - `n200-*`: the extended-dimension limit `n = nxi + nx =` [`MAX_STATES`] (`nx = 197`, the
//!   Rossler mask at beta = 100), seeded random plants of the scaling study (benches/scaling.rs:
//!   lightly damped, one input, ny = 2), in both forms, with the feasibility and the min-gain
//!   objective;
//! - `lorenz200-*`: the Lorenz mask of designs/lorenz-b747.toml with a 197-state plant;
//! - `chain`: the mask-state limit [`MAX_MASK_STATES`] with a small plant: uncoupled Rossler
//!   copies (`nxi = 15`, `nx = 2`);
//! - `dense*`: masks at the mask-state limit whose every component is a dense cubic in all 16
//!   states (47 888 terms with the Jacobian, just below `MAX_PHI_WORK`), and a dense quartic in 10.
//!
//! `CHAOSMASK_LIMITS_N` (a comma-separated list of sizes), `CHAOSMASK_LIMITS_PLANTS` and
//! `CHAOSMASK_LIMITS_TIMEOUT` (seconds) look elsewhere or more quickly.
//!
//! It prints one Markdown table (median and worst over the designs of a case, per command) and
//! writes it to `target/limits.md`.

#[path = "../tests/suite/common/mod.rs"]
mod common;

use chaosmask::design::{MAX_MASK_STATES, MAX_STATES};
use common::{PlantSpec, ROSSLER_MASK, Shift, design_text, random_plant, toml_matrix};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Where the designs are written.
pub const DESIGNS: &str = "target/limits-designs";

/// Address-space cap of each run (bytes): a run that needs more fails instead of swapping the
/// machine out.
pub const RUN_MEMORY: u64 = 8 << 30;

/// Wall-time cap of each run.
pub const RUN_TIMEOUT: Duration = Duration::from_secs(600);

/// [`RUN_TIMEOUT`], or `CHAOSMASK_LIMITS_TIMEOUT` seconds when set.
fn timeout() -> Duration {
    std::env::var("CHAOSMASK_LIMITS_TIMEOUT").ok().and_then(|v| v.parse().ok()).map_or(RUN_TIMEOUT, Duration::from_secs)
}

/// Random plants per size.
pub const PLANTS: u64 = 5;

/// The scaling study's plant spec (benches/scaling.rs).
fn spec(nx: usize) -> PlantSpec {
    PlantSpec {
        a_div: (nx as f64).sqrt(),
        shift: Shift::Uniform { base: 0.65, spread: 0.6 },
        ..PlantSpec::scaling_study(nx)
    }
}

fn plant(nx: usize, seed: u64) -> common::Plant {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (nx as u64) << 8);
    random_plant(&mut rng, &spec(nx))
}

const LORENZ_MASK: &str = r#"[mask]
states = ["x", "y", "z"]
Phi = [[-10.0, 10.0, 0.0], [28.0, -1.0, 0.0], [0.0, 0.0, -2.6666666666666665]]
phi = ["0", "-x*z", "x*y"]
Lambda = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]
xi0 = [1.0, 1.0, 1.0]
[attractor]
transient = 50.0
horizon = 2000.0
margin = 0.02
"#;

/// `copies` uncoupled Rossler prototype-4 systems (states `x1 ..`), each seen through the
/// reference design's `Lambda` rows, with a 2-state plant.
fn chain(copies: usize) -> String {
    let n = 3 * copies;
    let names: Vec<String> = (1..=n).map(|i| format!("\"x{i}\"")).collect();
    let mut phi_lin = vec![vec![0.0; n]; n];
    let mut phi = Vec::new();
    let mut lambda = vec![vec![0.0; n]; 2];
    let mut xi0 = Vec::new();
    for c in 0..copies {
        let (a, b, z) = (3 * c, 3 * c + 1, 3 * c + 2);
        phi_lin[a][b] = -1.0;
        phi_lin[a][z] = -1.0;
        phi_lin[b][a] = 1.0;
        phi_lin[z][b] = 0.5;
        phi_lin[z][z] = -0.5;
        phi.extend(["\"0\"".to_string(), "\"0\"".to_string(), format!("\"-0.5*x{}^2\"", b + 1)]);
        lambda[0][a] = 1.0;
        lambda[1][b] = 2.0;
        lambda[1][z] = 1.0;
        xi0.extend([0.1, 0.3 + 1e-4 * c as f64, 0.0]);
    }
    let xi0: Vec<String> = xi0.iter().map(|v| format!("{v:e}")).collect();
    format!(
        "name = \"chain{n}\"\n[plant]\nA = [[-1.0, 0.3], [0.0, -1.0]]\nC = [[1.0, 0.5], [0.5, 1.0]]\n[mask]\nstates = [{}]\nPhi = {}\nphi = [{}]\nLambda = {}\nxi0 = [{}]\n[scaling]\nbeta = 100.0\ncoordinate = 3\nmode = \"mask\"\n",
        names.join(", "),
        toml_matrix(&phi_lin),
        phi.join(", "),
        toml_matrix(&lambda),
        xi0.join(", ")
    )
}

/// A mask of `nxi` states whose every component is `c - 1e-3 (xi1 + .. + xik)^degree` on a
/// stable linear part, with the small plant of [`chain`]: the densest expressions of that
/// degree in `k` states.
fn dense(nxi: usize, k: usize, degree: u32) -> String {
    let names: Vec<String> = (1..=nxi).map(|i| format!("xi{i}")).collect();
    let sum = names[..k].join("+");
    let phi: Vec<String> = (0..nxi).map(|i| format!("\"{}-1e-3*({sum})^{degree}\"", 1.0 + 0.1 * i as f64)).collect();
    let phi_lin: Vec<Vec<f64>> = (0..nxi)
        .map(|i| {
            (0..nxi)
                .map(|j| {
                    if i == j {
                        -1.0
                    } else if j == (i + 1) % nxi {
                        0.5
                    } else if i == (j + 1) % nxi {
                        -0.5
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let lambda: Vec<Vec<f64>> = (0..2).map(|r| (0..nxi).map(|j| if j == r { 1.0 } else { 0.0 }).collect()).collect();
    let quoted: Vec<String> = names.iter().map(|s| format!("\"{s}\"")).collect();
    format!(
        "name = \"dense{nxi}-{k}-{degree}\"\n[plant]\nA = [[-1.0, 0.3], [0.0, -1.0]]\nC = [[1.0, 0.5], [0.5, 1.0]]\n[mask]\nstates = [{}]\nPhi = {}\nphi = [{}]\nLambda = {}\nxi0 = [{}]\n",
        quoted.join(", "),
        toml_matrix(&phi_lin),
        phi.join(", "),
        toml_matrix(&lambda),
        vec!["0.1"; nxi].join(", ")
    )
}

/// The dense masks `(nxi, k, degree)` of [`dense`]: at the mask-state limit, the densest
/// expressions the expression limits admit.
const DENSE: [(usize, usize, u32); 2] = [(16, 16, 3), (10, 10, 4)];

/// Plants per size: [`PLANTS`], or `CHAOSMASK_LIMITS_PLANTS` when set (a quick look).
fn plants() -> u64 {
    std::env::var("CHAOSMASK_LIMITS_PLANTS").ok().and_then(|v| v.parse().ok()).unwrap_or(PLANTS)
}

fn write(name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(DESIGNS).expect("target/ is writable");
    let p = Path::new(DESIGNS).join(format!("{name}.toml"));
    std::fs::write(&p, text).expect("target/ is writable");
    p
}

/// The extended dimensions benchmarked: the documented limit [`MAX_STATES`], or the
/// comma-separated list in `CHAOSMASK_LIMITS_N` (to look below or above it).
fn sizes() -> Vec<usize> {
    match std::env::var("CHAOSMASK_LIMITS_N") {
        Ok(v) => v.split(',').filter_map(|s| s.trim().parse().ok()).collect(),
        Err(_) => vec![MAX_STATES],
    }
}

/// The cases: (case name, design files).
fn cases() -> Vec<(String, Vec<PathBuf>)> {
    let mut out = Vec::new();
    for n in sizes() {
        let nx = n - 3;
        for (form, objective) in
            [("structured", "feasibility"), ("paper", "feasibility"), ("structured", "min-gain"), ("paper", "min-gain")]
        {
            let files = (1..=plants())
                .map(|seed| {
                    let extra = format!("[lmi]\nform = \"{form}\"\nobjective = \"{objective}\"\n");
                    let name = format!("n{n}-{form}-{objective}-{seed}");
                    write(&name, &design_text(&name, &plant(nx, seed), Some(100.0), &extra))
                })
                .collect();
            out.push((format!("n{n} {form} {objective}"), files));
        }
        let lorenz = (1..=plants())
            .map(|seed| {
                let name = format!("lorenz{n}-{seed}");
                let text = design_text(&name, &plant(nx, seed), None, "").replace(ROSSLER_MASK, LORENZ_MASK);
                write(&name, &text)
            })
            .collect();
        out.push((format!("lorenz{n} structured feasibility"), lorenz));
    }
    let copies = MAX_MASK_STATES / 3;
    out.push((format!("chain (nxi {}, nx 2)", 3 * copies), vec![write("chain", &chain(copies))]));
    for (nxi, k, degree) in DENSE {
        out.push((
            format!("dense nxi {nxi}, ({k} states)^{degree}"),
            vec![write(&format!("dense{nxi}-{k}-{degree}"), &dense(nxi, k, degree))],
        ));
    }
    out
}

/// One run: exit code (None: killed or timed out), wall time (s), peak resident memory (MiB).
fn run(bin: &Path, args: &[&str], design: &Path) -> (Option<i32>, f64, f64) {
    let started = Instant::now();
    let mut cmd = Command::new(bin);
    cmd.args(args).arg(design).stdout(Stdio::null()).stderr(Stdio::null());
    // SAFETY: setrlimit is async-signal-safe; it only lowers this child's own limit.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit { rlim_cur: RUN_MEMORY, rlim_max: RUN_MEMORY };
            libc::setrlimit(libc::RLIMIT_AS, &lim);
            Ok(())
        });
    }
    // Reaped by `wait4` below, which also gives its peak memory.
    #[allow(clippy::zombie_processes)]
    let child = cmd.spawn().expect("the binary runs");
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: wait4 on our own child; it writes into the zeroed struct we own.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        let rc = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut ru) };
        if rc == pid {
            break;
        }
        if started.elapsed() > timeout() {
            // SAFETY: our own child, still unreaped.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    (code, started.elapsed().as_secs_f64(), ru.ru_maxrss as f64 / 1024.0)
}

fn median_worst(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let m = if v.len() % 2 == 1 { v[v.len() / 2] } else { 0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2]) };
    (m, *v.last().unwrap_or(&f64::NAN))
}

/// The commands timed on every design.
const COMMANDS: [&[&str]; 6] = [
    &["validate"],
    &["synth", "-q"],
    &["check", "-q"],
    &["analyze", "-q"],
    &["simulate", "-q"],
    &["report", "-q", "--force", "-o", "target/limits-report"],
];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let bin = args
        .iter()
        .position(|a| a == "--bin")
        .and_then(|i| args.get(i + 1))
        .map_or_else(|| PathBuf::from("target/release/chaosmask"), PathBuf::from);
    let filter = args.iter().find(|a| !a.starts_with("--") && Path::new(a) != bin).cloned().unwrap_or_default();
    let mut o = String::new();
    writeln!(o, "| case | command | designs | exit codes | median time | worst time | median / worst peak memory |")
        .unwrap();
    writeln!(o, "|---|---|---|---|---|---|---|").unwrap();
    for (case, files) in cases() {
        for command in COMMANDS {
            let label = format!("{case} {}", command[0]);
            if !label.contains(&filter) {
                continue;
            }
            let (mut codes, mut times, mut mems) = (Vec::new(), Vec::new(), Vec::new());
            for f in &files {
                let (code, t, m) = run(&bin, command, f);
                eprintln!("{label} {}: exit {code:?} {t:.2} s {m:.1} MiB", f.display());
                codes.push(code.map_or("killed".to_string(), |c| c.to_string()));
                times.push(t);
                mems.push(m);
            }
            codes.dedup();
            let (tm, tw) = median_worst(&mut times);
            let (mm, mw) = median_worst(&mut mems);
            let line = format!(
                "| {case} | {} | {} | {} | {tm:.2} s | {tw:.2} s | {mm:.0} / {mw:.0} MiB |",
                command[0],
                files.len(),
                codes.join(", ")
            );
            println!("{line}");
            writeln!(o, "{line}").unwrap();
        }
    }
    std::fs::write("target/limits.md", o).expect("target/ is writable");
}
