//! Verdicts that do not depend on the machine (docs/method.md §4, "A choice that rounding does not move", and §8.5, "The eps-floor probe"). `check` runs on
//! every shipped design under what differs between machines: every matrix entry moved by a few
//! ulps (seeded), `OPENBLAS_NUM_THREADS` = 1 and 2, and `RAYON_NUM_THREADS` = 1 and 2. The
//! verdict and the LMI status must not move; the margin and `||L||` must stay within
//! `FIGURE_TOL` of the unperturbed run's, except a margin marked as a lower bound (set by the
//! LMI's strictness floor), whose value is not a property of the design: it must still be
//! marked, and clear `min_margin` as before.
//!
//! Why 5 %: the figures rest on the attractor box, estimated from chaotic trajectories that a
//! few-ulp change decorrelates after about 40 Lyapunov times, so the estimate is redrawn from a
//! new sample. Where the block maxima bound the end points (docs/method.md §10), the estimate
//! sits close to the measured maxima and the figures moved by at most 2.3 % over 12 seeds.
//! Where they do not (lorenz-b747), the box is an exponential-tail level `x_m + S c`, `S` the
//! sum of 39 excesses (relative standard deviation 1/sqrt(39) = 16 %, several per cent on the
//! Lorenz box), so those figures get `EXPONENTIAL_TOL`, 20 % (12.8 % measured over 6 seeds with
//! the first form of the level). The verdict must not move in either case.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value as Json;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");
/// Relative tolerance of the margin and `||L||` (see the module comment).
const FIGURE_TOL: f64 = 0.05;
/// The same for a design whose box is an exponential-tail level in some coordinate.
const EXPONENTIAL_TOL: f64 = 0.2;

/// The tolerance of a design's figures: [`EXPONENTIAL_TOL`] when its box estimate has a
/// coordinate whose end point the data do not bound, else [`FIGURE_TOL`].
fn figure_tol(design: &Path) -> f64 {
    let d = chaosmask::design::load(design).unwrap();
    let mask = chaosmask::system::MaskModel::from_mask(&d.mask);
    let b = chaosmask::attractor::attractor_box(&mask, &d.attractor, &d.mask.states).unwrap();
    if b.estimate.fits.iter().any(|f| f.end_point_upper.is_none_or(|t| t > f.exponential_level)) {
        EXPONENTIAL_TOL
    } else {
        FIGURE_TOL
    }
}
/// Seeds of the perturbed copies.
const SEEDS: [u64; 6] = [1, 2, 3, 4, 5, 6];
/// The matrix keys whose entries are moved.
const MATRICES: [(&str, &str); 6] =
    [("plant", "A"), ("plant", "B"), ("plant", "C"), ("plant", "K"), ("mask", "Phi"), ("mask", "Lambda")];

/// The shipped designs with inline matrices. A design that reads its matrices from data files
/// (designs/b747-rossler-files.toml) is left out: its perturbed copy, in a temporary folder,
/// would not find them, and its numbers are the reference design's, which is run here
/// (tests/matrix_files.rs holds them equal to the bit).
fn shipped() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("designs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| chaosmask::design::load(p).unwrap().source.data_files.is_empty())
        .collect();
    v.sort();
    v
}

/// `x` moved by `k` ulps (0 stays 0: its ulp is a denormal, not a rounding-level change).
fn nudge(x: f64, k: i32) -> f64 {
    let mut y = x;
    for _ in 0..k.unsigned_abs() {
        y = if k > 0 { y.next_up() } else { y.next_down() };
    }
    if x == 0.0 { x } else { y }
}

/// Moves every number inside `v` by 1 to 3 ulps, either way.
fn perturb(v: &mut toml::Value, rng: &mut ChaCha8Rng) {
    match v {
        toml::Value::Array(a) => a.iter_mut().for_each(|x| perturb(x, rng)),
        toml::Value::Float(x) => *x = nudge(*x, rng.random_range(1..=3) * if rng.random() { 1 } else { -1 }),
        toml::Value::Integer(i) if *i != 0 => {
            let k = rng.random_range(1..=3) * if rng.random() { 1 } else { -1 };
            *v = toml::Value::Float(nudge(*i as f64, k));
        }
        _ => {}
    }
}

/// A copy of `design` in `dir` with every matrix entry moved by a few ulps.
fn perturbed_copy(design: &Path, dir: &Path, seed: u64) -> PathBuf {
    let mut doc: toml::Value = toml::from_str(&std::fs::read_to_string(design).unwrap()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut moved = 0;
    for (table, key) in MATRICES {
        if let Some(m) = doc.get_mut(table).and_then(|t| t.get_mut(key)) {
            perturb(m, &mut rng);
            moved += 1;
        }
    }
    assert!(moved >= 5, "{}: only {moved} matrices found", design.display());
    let out = dir.join(format!("s{seed}-{}", design.file_name().unwrap().to_string_lossy()));
    std::fs::write(&out, toml::to_string(&doc).unwrap()).unwrap();
    out
}

/// `check --format json` on `paths` with extra environment variables: the results by design.
fn check(paths: &[PathBuf], env: &[(&str, &str)]) -> Vec<Json> {
    let out = Command::new(BIN)
        .arg("check")
        .args(["--format", "json"])
        .args(paths)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    assert!(out.status.code().is_some_and(|c| c <= 1), "check: {}", String::from_utf8_lossy(&out.stderr));
    let v: Json = serde_json::from_slice(&out.stdout).unwrap();
    v.as_array().unwrap().clone()
}

/// Compares one result with the baseline's; `what` names the variation.
fn compare(base: &Json, got: &Json, what: &str, tol: f64) -> Vec<String> {
    let name = base["design"].as_str().unwrap();
    let mut bad = Vec::new();
    for key in ["verdict", "lmi_status", "margin_lower_bound"] {
        if base[key] != got[key] {
            bad.push(format!("{name} ({what}): {key} {} -> {}", base[key], got[key]));
        }
    }
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(f64::MIN_POSITIVE);
    let lower_bound = base["margin_lower_bound"].as_bool().unwrap();
    if let (Some(a), Some(b)) = (base["margin"].as_f64(), got["margin"].as_f64())
        && !lower_bound
        && rel(a, b) > tol
    {
        bad.push(format!("{name} ({what}): margin {a} -> {b}"));
    }
    if let (Some(a), Some(b)) = (base["gain_norm"].as_f64(), got["gain_norm"].as_f64())
        && rel(a, b) > tol
    {
        bad.push(format!("{name} ({what}): ||L|| {a} -> {b}"));
    }
    if base["gain_norm"].is_null() != got["gain_norm"].is_null() {
        bad.push(format!("{name} ({what}): gain {} -> {}", base["gain_norm"], got["gain_norm"]));
    }
    bad
}

#[test]
fn verdicts_and_figures_survive_rounding_and_thread_counts() {
    let designs = shipped();
    assert!(designs.len() >= 7, "the shipped designs");
    let base = check(&designs, &[]);
    assert_eq!(base.len(), designs.len());
    // The baseline itself: every shipped design passes its own [check].
    for r in &base {
        assert_eq!(r["verdict"], "pass", "{r}");
    }
    let tols: Vec<f64> = designs.iter().map(|d| figure_tol(d)).collect();
    assert!(tols.contains(&FIGURE_TOL), "most shipped designs bound their end points");
    let mut bad = Vec::new();
    for (blas, rayon) in [("1", "1"), ("1", "2"), ("2", "1"), ("2", "2")] {
        let got = check(&designs, &[("OPENBLAS_NUM_THREADS", blas), ("RAYON_NUM_THREADS", rayon)]);
        let what = format!("OPENBLAS_NUM_THREADS={blas} RAYON_NUM_THREADS={rayon}");
        for ((b, g), &tol) in base.iter().zip(&got).zip(&tols) {
            bad.extend(compare(b, g, &what, tol));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let copies: Vec<(usize, u64, PathBuf)> = SEEDS
        .iter()
        .flat_map(|&s| designs.iter().enumerate().map(move |(k, d)| (k, s, d.clone())))
        .map(|(k, s, d)| (k, s, perturbed_copy(&d, dir.path(), s)))
        .collect();
    let paths: Vec<PathBuf> = copies.iter().map(|c| c.2.clone()).collect();
    let got = check(&paths, &[]);
    let mut spread = vec![0.0_f64; designs.len()];
    for ((k, seed, _), g) in copies.iter().zip(&got) {
        bad.extend(compare(&base[*k], g, &format!("matrix entries moved by ulps, seed {seed}"), tols[*k]));
        if let (Some(a), Some(b)) = (base[*k]["gain_norm"].as_f64(), g["gain_norm"].as_f64()) {
            spread[*k] = spread[*k].max((a - b).abs() / a);
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    // The perturbation is real: it moves some figure (the box is a chaotic trajectory's maximum).
    assert!(spread.iter().any(|&s| s > 0.0), "no figure moved: the copies were not perturbed");
}

#[test]
fn a_perturbed_copy_moves_every_nonzero_entry_by_at_most_three_ulps() {
    let dir = tempfile::tempdir().unwrap();
    let d = Path::new("designs/b747-rossler.toml");
    let copy = perturbed_copy(d, dir.path(), 7);
    let a: toml::Value = toml::from_str(&std::fs::read_to_string(d).unwrap()).unwrap();
    let b: toml::Value = toml::from_str(&std::fs::read_to_string(copy).unwrap()).unwrap();
    let flat = |v: &toml::Value| -> Vec<f64> {
        fn walk(v: &toml::Value, out: &mut Vec<f64>) {
            match v {
                toml::Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
                toml::Value::Float(x) => out.push(*x),
                toml::Value::Integer(i) => out.push(*i as f64),
                _ => {}
            }
        }
        let mut out = Vec::new();
        walk(v, &mut out);
        out
    };
    let mut moved = 0;
    for (t, k) in MATRICES {
        let (x, y) = (flat(&a[t][k]), flat(&b[t][k]));
        assert_eq!(x.len(), y.len());
        for (p, q) in x.iter().zip(&y) {
            if *p == 0.0 {
                assert_eq!(*q, 0.0);
                continue;
            }
            let ulp = p.abs().next_up() - p.abs();
            let steps = ((p - q).abs() / ulp).round();
            assert!((1.0..=3.0).contains(&steps) || (p - q).abs() <= 3.0 * ulp * 2.0, "{t}.{k}: {p} -> {q}");
            assert_ne!(p, q, "{t}.{k}: {p} not moved");
            moved += 1;
        }
    }
    assert!(moved > 20, "{moved} entries moved");
    // Everything else is untouched.
    assert_eq!(a["attractor"], b["attractor"]);
    assert_eq!(a["mask"]["xi0"], b["mask"]["xi0"]);
}
