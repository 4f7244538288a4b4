//! Writes BENCHMARKS.md and benches/scaling.svg from criterion's results, with the machine's
//! description, the targets and the scaling study's fitted exponents. The one command:
//!
//! ```text
//! cargo bench && cargo run --release --example benchmarks
//! ```
//!
//! It also measures the peak memory of `chaosmask synth` as a process (`wait4` on the child).

use chaosmask::report::chart::{Chart, PALETTE, Series, svg};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// (criterion id, target in ms, what a Python user would run, for comparison)
const TARGETS: [(&str, f64, &str); 24] = [
    ("analysis/delta_jw 1e-8 hamiltonian", 1.0, "8001-point numpy SVD sweep with refinement: about 140 ms"),
    ("lmi/paper feasibility", 5.0, "the paper's LMI through cvxpy + Clarabel: about 13 ms"),
    ("lmi/paper margin", 5.0, ""),
    ("lmi/structured feasibility", 2.0, ""),
    ("lmi/structured margin", 2.0, ""),
    ("simulation/60 s at dt 1e-3, masked loop alone, exact receiver", 14.6, "RK4 in Python: about 7 s"),
    ("simulation/60 s at dt 1e-3, masked loop alone, hold receiver", 10.0, ""),
    ("simulation/60 s at dt 1e-3, masked and unprotected loops", f64::NAN, ""),
    ("analysis/attractor box 2000 s at 1e-9", 20.0, "scipy solve_ivp: about 1.1 s"),
    ("process/chaosmask synth designs/b747-rossler.toml", 50.0, ""),
    ("process/chaosmask analyze designs/b747-rossler.toml", 500.0, ""),
    ("process/chaosmask analyze designs/lorenz-b747.toml", 500.0, ""),
    // 3 s for the pipeline and 5 s for the known-structure study its [key] asks for (the issue's
    // sweep target; the reference's recovery budget is smaller than the issue's).
    ("process/chaosmask report designs/b747-rossler.toml", 8000.0, ""),
    ("adversary/key sensitivity, 9 one-at-a-time + 8 random directions x 20 deltas", 5000.0, ""),
    ("adversary/recovery attack, 32 starts x 2000 evaluations", 60000.0, ""),
    // The digital protocol's issue: its synth within 1.5 x the continuous synth's 50 ms target
    // (the process also runs the h_max search), the search under 1 s, 60 s at 1 ms under 5 ms.
    ("digital/process: chaosmask synth designs/b747-rossler-digital.toml", 75.0, ""),
    ("digital/h_max search from 10 ms", 1000.0, ""),
    ("digital/60 s at h = 1 ms, the exact digital loop", 5.0, ""),
    ("digital/process: chaosmask synth designs/b747-henon-digital.toml", 75.0, ""),
    // No target in the issue: the continuous report's 8 s.
    ("digital/process: chaosmask report designs/b747-rossler-digital.toml", 8000.0, ""),
    // Masks with elementary functions: the certified bound of Chua's mask within 10x of the
    // polynomial bound's 9.3 us, and analyze on it within 0.5 s; the other two shipped masks
    // with functions held to the same 0.5 s.
    ("elementary/certified Lipschitz bound, designs/chua-dcmotor.toml", 0.093, ""),
    ("elementary/process: chaosmask analyze designs/chua-dcmotor.toml", 500.0, ""),
    ("elementary/process: chaosmask analyze designs/hopfield-tanh-dcmotor.toml", 500.0, ""),
    ("elementary/process: chaosmask analyze designs/thomas-b747.toml", 500.0, ""),
];

/// The scaling study's targets for `synth` as a process on the worst plant of a size: 0.7 s at
/// every nx up to 64, 10 s at the extended-dimension limit (nx = 197, n = 200), and 100 MiB
/// peak memory at every size.
const SCALING_TARGET_MS: [(usize, f64); 2] = [(64, 700.0), (197, 10_000.0)];

/// Peak memory target of `synth` on every plant of the scaling study (MiB).
const SCALING_MEMORY_MIB: f64 = 100.0;

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "new") && p.join("estimates.json").exists() {
                out.push(p);
            } else {
                walk(&p, out);
            }
        }
    }
}

/// Median times in ms by criterion id ("group/function" or "group/function/parameter").
fn results(root: &Path) -> BTreeMap<String, (f64, f64, f64)> {
    let mut dirs = Vec::new();
    walk(root, &mut dirs);
    let mut m = BTreeMap::new();
    for d in dirs {
        let read = |f: &str| -> Option<Value> { serde_json::from_str(&std::fs::read_to_string(d.join(f)).ok()?).ok() };
        let (Some(b), Some(e)) = (read("benchmark.json"), read("estimates.json")) else { continue };
        let id = b["full_id"].as_str().unwrap_or_default().to_string();
        let med = &e["median"];
        let ms = |v: &Value| v.as_f64().unwrap_or(f64::NAN) / 1e6;
        m.insert(
            id,
            (
                ms(&med["point_estimate"]),
                ms(&med["confidence_interval"]["lower_bound"]),
                ms(&med["confidence_interval"]["upper_bound"]),
            ),
        );
    }
    m
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mem = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .next()
                .map(|l| l.split_whitespace().nth(1).unwrap_or("0").parse::<f64>().unwrap_or(0.0) / 1048576.0)
        })
        .unwrap_or(0.0);
    format!("{cpu}, {cores} cores available, {mem:.0} GiB memory")
}

/// Peak resident memory (MiB) of `chaosmask synth` on a design, from `wait4` on that child alone
/// (getrusage of all children would count what `cargo run` ran before).
fn synth_peak_memory(design: &Path) -> Option<f64> {
    let bin = Path::new("target/release/chaosmask");
    if !bin.exists() {
        return None;
    }
    let child = std::process::Command::new(bin)
        .args(["synth", "-q"])
        .arg(design)
        .stdout(std::process::Stdio::null())
        .spawn()
        .ok()?;
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: wait4 on our own child; it writes into the zeroed struct we own.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    (rc == pid && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) <= 1).then(|| ru.ru_maxrss as f64 / 1024.0)
}

/// The median and the largest of `v`.
fn median_worst(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let m = if v.len() % 2 == 1 { v[v.len() / 2] } else { 0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2]) };
    (m, *v.last().unwrap_or(&f64::NAN))
}

/// The scaling study's process table: per size, the median and the worst plant's time and peak
/// memory, against the targets; and whether every target is met.
fn scaling_processes(o: &mut String, res: &BTreeMap<String, (f64, f64, f64)>) -> anyhow::Result<()> {
    let mut by_size: BTreeMap<usize, Vec<(String, f64)>> = BTreeMap::new();
    for (id, (med, _, _)) in res {
        let parts: Vec<&str> = id.split('/').collect();
        if let ["scaling", "synth process", nx, seed] = parts[..]
            && let Ok(nx) = nx.parse::<usize>()
        {
            by_size.entry(nx).or_default().push((seed.to_string(), *med));
        }
    }
    if by_size.is_empty() {
        return Ok(());
    }
    writeln!(o, "\n## Scaling study: `chaosmask synth` as a process\n")?;
    writeln!(
        o,
        "Five seeded random plants per size (benches/scaling.rs: lightly damped stable plants, one input, ny = 2, the Rossler mask at beta = 100, structured form); criterion's median per plant, then the median and the worst plant. Peak memory from `wait4` on one run of each plant. Targets: the worst plant at most 0.7 s up to nx = 64, at most 10 s at n = 200, and at most 100 MiB everywhere.\n"
    )?;
    writeln!(o, "| nx | n | median plant | worst plant | target | peak memory, median / worst | met |")?;
    writeln!(o, "|---|---|---|---|---|---|---|")?;
    for (nx, runs) in &by_size {
        let mut times: Vec<f64> = runs.iter().map(|r| r.1).collect();
        let (med, worst) = median_worst(&mut times);
        let mut mem: Vec<f64> = runs
            .iter()
            .filter_map(|(seed, _)| {
                synth_peak_memory(&Path::new("target/scaling-designs").join(format!("nx{nx}-seed{seed}.toml")))
            })
            .collect();
        let (mem_med, mem_worst) = median_worst(&mut mem);
        let target = SCALING_TARGET_MS.iter().find(|(upto, _)| nx <= upto).map_or(f64::NAN, |t| t.1);
        let met = worst <= target && mem_worst <= SCALING_MEMORY_MIB;
        writeln!(
            o,
            "| {nx} | {} | {} | {} | {} | {mem_med:.1} / {mem_worst:.1} MiB | {} |",
            nx + 3,
            fmt_ms(med),
            fmt_ms(worst),
            fmt_ms(target),
            if met { "yes" } else { "**no**" }
        )?;
    }
    Ok(())
}

fn fmt_ms(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else if v < 0.1 {
        format!("{:.1} us", v * 1e3)
    } else if v < 1000.0 {
        format!("{v:.2} ms")
    } else {
        format!("{:.2} s", v / 1e3)
    }
}

/// Least-squares slope of log(time) against log(n).
fn exponent(points: &[(f64, f64)]) -> f64 {
    let k = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x.ln(), b + y.ln()));
    let (mx, my) = (sx / k, sy / k);
    let (num, den) =
        points.iter().fold((0.0, 0.0), |(n, d), (x, y)| (n + (x.ln() - mx) * (y.ln() - my), d + (x.ln() - mx).powi(2)));
    num / den
}

fn main() -> anyhow::Result<()> {
    let res = results(Path::new("target/criterion"));
    if res.is_empty() {
        anyhow::bail!("no criterion results under target/criterion: run `cargo bench` first");
    }
    let mut o = String::new();
    writeln!(o, "# Benchmarks\n")?;
    writeln!(
        o,
        "Measured on this machine: {}. Medians of criterion samples (release build), with the 95 % interval.",
        machine()
    )?;
    writeln!(o, "Regenerate with `cargo bench && cargo run --release --example benchmarks`.\n")?;
    writeln!(o, "## Targets\n")?;
    writeln!(o, "| benchmark | median | 95 % interval | target | met | a Python user's equivalent |")?;
    writeln!(o, "|---|---|---|---|---|---|")?;
    for (id, target, py) in TARGETS {
        let (med, lo, hi) = res.get(id).copied().unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let met = if target.is_nan() || med.is_nan() {
            "-"
        } else if med <= target {
            "yes"
        } else {
            "**no**"
        };
        writeln!(
            o,
            "| {id} | {} | [{}, {}] | {} | {met} | {py} |",
            fmt_ms(med),
            fmt_ms(lo),
            fmt_ms(hi),
            if target.is_nan() { "-".into() } else { fmt_ms(target) }
        )?;
    }
    if let Some(mb) = synth_peak_memory(Path::new("designs/b747-rossler.toml")) {
        writeln!(
            o,
            "| peak memory of `chaosmask synth designs/b747-rossler.toml` | {mb:.1} MiB | | 50 MiB | {} | |",
            if mb <= 50.0 { "yes" } else { "**no**" }
        )?;
    }
    writeln!(o, "\n## Every stage\n")?;
    writeln!(o, "| benchmark | median | 95 % interval |")?;
    writeln!(o, "|---|---|---|")?;
    for (id, (med, lo, hi)) in res.iter().filter(|(id, _)| !id.starts_with("scaling/")) {
        writeln!(o, "| {id} | {} | [{}, {}] |", fmt_ms(*med), fmt_ms(*lo), fmt_ms(*hi))?;
    }
    scaling_processes(&mut o, &res)?;
    // Scaling study.
    let mut stages: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for (id, (med, _, _)) in res.iter().filter(|(id, _)| id.starts_with("scaling/")) {
        let parts: Vec<&str> = id.split('/').collect();
        if let [_, stage, nx] = parts[..]
            && let Ok(nx) = nx.parse::<f64>()
        {
            stages.entry(stage.to_string()).or_default().push((nx + 3.0, *med));
        }
    }
    for pts in stages.values_mut() {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    if !stages.is_empty() {
        writeln!(o, "\n## Scaling study: the stages\n")?;
        writeln!(
            o,
            "The first plant of each size (nx = 4 .. 64; n = nx + 3), in process. The exponent is the least-squares slope of log time against log n.\n"
        )?;
        let sizes: Vec<f64> = {
            let mut s: Vec<f64> = stages.values().flatten().map(|p| p.0).collect();
            s.sort_by(f64::total_cmp);
            s.dedup();
            s
        };
        write!(o, "| stage |")?;
        for n in &sizes {
            write!(o, " n = {n} |")?;
        }
        writeln!(o, " exponent |")?;
        writeln!(o, "|---|{}---|", "---|".repeat(sizes.len()))?;
        for (stage, pts) in &stages {
            write!(o, "| {stage} |")?;
            for n in &sizes {
                match pts.iter().find(|p| p.0 == *n) {
                    Some(p) => write!(o, " {} |", fmt_ms(p.1))?,
                    None => write!(o, " - |")?,
                }
            }
            writeln!(o, " {:.2} |", if pts.len() >= 2 { exponent(pts) } else { f64::NAN })?;
        }
        let chart = Chart {
            title: "Time per stage against the extended dimension n (log-log)".into(),
            x_label: "n = nx + 3".into(),
            y_label: "median time (ms)".into(),
            series: stages
                .iter()
                .enumerate()
                .map(|(k, (name, pts))| {
                    Series::new(
                        name.clone(),
                        pts.iter().map(|p| p.0).collect(),
                        pts.iter().map(|p| p.1).collect(),
                        PALETTE[k % PALETTE.len()],
                    )
                })
                .collect(),
            log_x: true,
            log_y: true,
            legend: chaosmask::report::chart::Legend::UpperLeft,
            ..Chart::default()
        };
        std::fs::write("benches/scaling.svg", svg(&chart, 1000, 560).map_err(anyhow::Error::msg)?)?;
        writeln!(o, "\n![Scaling study](benches/scaling.svg)\n")?;
    }
    let notes = Path::new("benches/NOTES.md");
    if let Ok(n) = std::fs::read_to_string(notes) {
        writeln!(o, "\n{}", n.trim())?;
    }
    std::fs::write("BENCHMARKS.md", o)?;
    println!("wrote BENCHMARKS.md and benches/scaling.svg ({} results)", res.len());
    Ok(())
}
