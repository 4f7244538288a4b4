//! The shipped designs whose mask uses elementary functions: designs/chua-dcmotor.toml (abs),
//! designs/hopfield-tanh-dcmotor.toml (tanh) and designs/thomas-b747.toml (sin). Each has the
//! outcome its description states (Chua and Hopfield feasible, with an estimate that converges
//! in simulation; Thomas infeasible at its unobservable mode's cap, and the one-channel Hopfield
//! variant the description names infeasible at its cap); its certified Lipschitz bracket sits on
//! a closed form derived here without the tool (by hand, and by nalgebra's SVD), to the branch
//! and bound's rel_tol; its mask is chaotic by an independent Benettin estimate, which the
//! tool's own Lyapunov exponent agrees with within their combined standard errors; and
//! `chaosmask check` passes it.

use crate::common;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::attractor::lyapunov::MaskDynamics;

use chaosmask::design::{Design, LmiForm, load, parse_design};
use chaosmask::lipschitz::{LipschitzBound, LipschitzSettings, lipschitz_bound};
use chaosmask::lmi::LmiStatus;
use chaosmask::pipeline::{simulate, synth};
use chaosmask::sim::{Scenario, SimOptions};
use chaosmask::system::MaskModel;
use chaosmask::{Quiet, SynthReport};
use nalgebra::Matrix3;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

const CHUA: &str = "designs/chua-dcmotor.toml";
const HOPFIELD: &str = "designs/hopfield-tanh-dcmotor.toml";
const THOMAS: &str = "designs/thomas-b747.toml";

/// The branch and bound's stopping rule (`LipschitzSettings::default().rel_tol`).
const REL_TOL: f64 = 1e-6;

// Chua's double scroll (alpha = 15.6, m0 = -8/7, m1 = -5/7): phi_1 = -alpha (m0 - m1)/2
// (|x + 1| - |x - 1|), whose slope is -alpha (m0 - m1) on (-1, 1) and 0 outside.
const CHUA_ALPHA: f64 = 15.6;
const CHUA_M0: f64 = -8.0 / 7.0;
const CHUA_M1: f64 = -5.0 / 7.0;

/// The Hopfield network's weights, the variant with W21 = 2 that the design uses (the printed
/// 1.9995 is the `w21` argument where a test needs it).
fn hopfield_w(w21: f64) -> Matrix3<f64> {
    Matrix3::new(2.0, -1.2, 0.0, w21, 1.71, 1.15, -4.75, 0.0, 1.1)
}

/// Thomas' damping.
const THOMAS_B: f64 = 0.208186;

fn synthesised(path: &'static str) -> &'static (Design, SynthReport) {
    static CELLS: [OnceLock<(Design, SynthReport)>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let k = [CHUA, HOPFIELD, THOMAS].iter().position(|p| *p == path).expect("one of the three designs");
    CELLS[k].get_or_init(|| {
        let d = load(Path::new(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
        let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap_or_else(|e| panic!("{path}: {e}"));
        (d, r)
    })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The design's phi at `x`, as the tool evaluates it.
fn phi_at(d: &Design, x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    d.mask.phi.eval_into(x, &mut out);
    out
}

/// A few points in and beyond the box, kinks of abs included.
fn probe_points() -> Vec<[f64; 3]> {
    let v = [-3.7, -1.0, -0.4, 0.0, 0.3, 1.0, 2.9];
    let mut pts = Vec::new();
    for (i, a) in v.iter().enumerate() {
        pts.push([*a, v[(i + 2) % v.len()], v[(i + 5) % v.len()]]);
    }
    pts
}

/// Asserts the certified bracket against the closed form `exact`: both ends within the branch
/// and bound's stopping rule of it (`upper <= lower (1 + rel_tol) + abs_tol`, so `REL_TOL` plus
/// rounding), the lower end never above it (it is attained) and the upper end never below it
/// (soundness).
fn assert_bracket(name: &str, b: &LipschitzBound, exact: f64) {
    let tol = REL_TOL + 1e-12;
    assert!(b.lower <= exact * (1.0 + 1e-12), "{name}: lower {} above the closed form {exact}", b.lower);
    assert!(rel(b.lower, exact) <= tol, "{name}: lower {} vs closed form {exact}", b.lower);
    assert!(b.upper >= exact * (1.0 - 1e-12), "{name}: upper {} below the closed form {exact}: unsound", b.upper);
    assert!(
        rel(b.upper, exact) <= tol,
        "{name}: upper {} vs closed form {exact}: relative gap {:.3e} > {REL_TOL:e} (converged: {}, {} boxes)",
        b.upper,
        rel(b.upper, exact),
        b.converged,
        b.boxes
    );
}

/// Asserts that `path`'s report `r` is infeasible for the reason its description gives: the
/// unobservable mode's cap (docs/method.md §3.5) is `cap`, the verified ell_max of both forms
/// meets it, and a valid Farkas certificate backs the verdict.
fn assert_infeasible_at_the_mode_cap(path: &str, r: &SynthReport, cap: f64) {
    let s = &r.synthesis;
    assert_eq!(s.outcome.status(), LmiStatus::Infeasible, "{path}: {}", s.outcome);
    assert_eq!(r.status(), LmiStatus::Infeasible, "{path}");
    assert!(s.outcome.dual().expect("an infeasibility certificate").valid, "{path}: the dual does not check");
    assert!(s.gain().is_none(), "{path}: an infeasible design has no gain");
    let mc = s.mode_cap.as_ref().expect("the unobservable mode's cap");
    assert!(rel(mc.ell_max, cap) < 1e-9, "{path}: mode cap {} vs {cap}", mc.ell_max);
    assert!(mc.ell_max < s.ell, "{path}: the cap {} must lie below ell {}", mc.ell_max, s.ell);
    assert_eq!(s.margins.len(), 2, "{path}: both forms' margins");
    for m in &s.margins {
        // The cap is a theorem: no certificate beats it. The description says both forms reach it.
        assert!(
            m.ell_max_verified <= cap * (1.0 + REL_TOL),
            "{path} {:?}: {} beats the cap {cap}",
            m.form,
            m.ell_max_verified
        );
        assert!(
            m.ell_max_verified >= cap * (1.0 - 1e-4),
            "{path} {:?}: {} well below the cap {cap}",
            m.form,
            m.ell_max_verified
        );
        assert!(m.margin < 1.0 && rel(m.margin, m.ell_max_verified / s.ell) < 1e-12, "{path} {:?}", m.form);
    }
}

/// A Benettin estimate: the mean rate over `BENETTIN_BLOCKS` equal blocks of the horizon and its
/// standard error (the blocks' standard deviation over the square root of their number, as the
/// tool computes its own).
#[derive(Clone, Copy, Debug)]
struct Benettin {
    exponent: f64,
    std_error: f64,
}

const BENETTIN_BLOCKS: usize = 20;

/// The largest Lyapunov exponent of `xi' = f(xi)` from `x0` by Benettin's method: RK4 of the
/// state and one tangent vector at step `dt`, renormalised every step, averaged over `horizon`
/// after a transient of 200 s. `fj` writes `f(x)` and `J(x) u`.
fn benettin(
    fj: impl Fn(&[f64; 3], &[f64; 3]) -> ([f64; 3], [f64; 3]),
    x0: [f64; 3],
    dt: f64,
    horizon: f64,
) -> Benettin {
    let transient = 200.0;
    let field = |s: &[f64; 6]| {
        let (f, ju) = fj(&[s[0], s[1], s[2]], &[s[3], s[4], s[5]]);
        [f[0], f[1], f[2], ju[0], ju[1], ju[2]]
    };
    let axpy = |s: &[f64; 6], h: f64, k: &[f64; 6]| std::array::from_fn::<f64, 6, _>(|i| s[i] + h * k[i]);
    let mut s = [x0[0], x0[1], x0[2], 1.0, 0.0, 0.0];
    let steps = ((transient + horizon) / dt).round() as usize;
    let skip = (transient / dt).round() as usize;
    let per_block = (steps - skip) / BENETTIN_BLOCKS;
    let mut block_sums = [0.0; BENETTIN_BLOCKS];
    for k in 0..steps {
        let k1 = field(&s);
        let k2 = field(&axpy(&s, dt / 2.0, &k1));
        let k3 = field(&axpy(&s, dt / 2.0, &k2));
        let k4 = field(&axpy(&s, dt, &k3));
        s = std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        let nu = (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]).sqrt();
        for v in &mut s[3..] {
            *v /= nu;
        }
        if k >= skip {
            block_sums[((k - skip) / per_block).min(BENETTIN_BLOCKS - 1)] += nu.ln();
        }
    }
    // The last block takes the remainder of the steps (none when they divide evenly).
    let lengths: Vec<f64> = (0..BENETTIN_BLOCKS)
        .map(|b| if b + 1 < BENETTIN_BLOCKS { per_block } else { steps - skip - per_block * b } as f64 * dt)
        .collect();
    let rates: Vec<f64> = block_sums.iter().zip(&lengths).map(|(s, t)| s / t).collect();
    let exponent = block_sums.iter().sum::<f64>() / lengths.iter().sum::<f64>();
    let n = BENETTIN_BLOCKS as f64;
    let mean = rates.iter().sum::<f64>() / n;
    let var = rates.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Benettin { exponent, std_error: (var / n).sqrt() }
}

fn chua_lyapunov(x0: [f64; 3], horizon: f64) -> Benettin {
    let (a, m0, m1, beta) = (CHUA_ALPHA, CHUA_M0, CHUA_M1, 28.0);
    let fj = |x: &[f64; 3], u: &[f64; 3]| {
        let h = m1 * x[0] + 0.5 * (m0 - m1) * ((x[0] + 1.0).abs() - (x[0] - 1.0).abs());
        let dh = if x[0].abs() < 1.0 { m0 } else { m1 };
        let f = [a * (x[1] - x[0] - h), x[0] - x[1] + x[2], -beta * x[1]];
        let ju = [a * (-1.0 - dh) * u[0] + a * u[1], u[0] - u[1] + u[2], -beta * u[1]];
        (f, ju)
    };
    benettin(fj, x0, 0.002, horizon)
}

fn hopfield_lyapunov(w: Matrix3<f64>, x0: [f64; 3], horizon: f64) -> Benettin {
    let fj = |x: &[f64; 3], u: &[f64; 3]| {
        let t = x.map(f64::tanh);
        let f = std::array::from_fn(|i| -x[i] + (0..3).map(|j| w[(i, j)] * t[j]).sum::<f64>());
        let ju = std::array::from_fn(|i| -u[i] + (0..3).map(|j| w[(i, j)] * (1.0 - t[j] * t[j]) * u[j]).sum::<f64>());
        (f, ju)
    };
    benettin(fj, x0, 0.01, horizon)
}

fn thomas_lyapunov(x0: [f64; 3], horizon: f64) -> Benettin {
    let b = THOMAS_B;
    let fj = |x: &[f64; 3], u: &[f64; 3]| {
        let f = [x[1].sin() - b * x[0], x[2].sin() - b * x[1], x[0].sin() - b * x[2]];
        let ju = [x[1].cos() * u[1] - b * u[0], x[2].cos() * u[2] - b * u[1], x[0].cos() * u[0] - b * u[2]];
        (f, ju)
    };
    benettin(fj, x0, 0.01, horizon)
}

fn xi0(d: &Design) -> [f64; 3] {
    [d.mask.xi0[0], d.mask.xi0[1], d.mask.xi0[2]]
}

/// The Benettin estimate of each design's mask from its xi0 (computed once per test binary):
/// Chua over 5000 s, Hopfield (W21 = 2) over 20000 s, Thomas over 40000 s.
fn independent_lyapunov(path: &'static str) -> Benettin {
    static CELLS: [OnceLock<Benettin>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let k = [CHUA, HOPFIELD, THOMAS].iter().position(|p| *p == path).expect("one of the three designs");
    *CELLS[k].get_or_init(|| {
        let x0 = xi0(&synthesised(path).0);
        match k {
            0 => chua_lyapunov(x0, 5000.0),
            1 => hopfield_lyapunov(hopfield_w(2.0), x0, 20000.0),
            _ => thomas_lyapunov(x0, 40000.0),
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Chua's circuit: feasible in the structured form, unscaled.
// ---------------------------------------------------------------------------------------------

#[test]
fn chua_is_feasible_verified_and_the_estimate_converges() {
    let (d, r) = synthesised(CHUA);
    let s = &r.synthesis;
    assert_eq!(r.status(), LmiStatus::Feasible, "{}", s.outcome);
    assert!(s.outcome.feasible().is_some(), "a verified certificate");
    let gain = s.gain().unwrap();
    assert!(gain.hurwitz && gain.norm < 50.0, "||L|| = {}", gain.norm);
    // The description: structured margin about 150 (at the eps floor), the paper's about 0.15.
    let structured = s.margin_of(LmiForm::Structured).unwrap().margin;
    let paper = s.margin_of(LmiForm::Paper).unwrap().margin;
    assert!(structured > 100.0, "structured margin {structured}");
    assert!((0.1..0.2).contains(&paper), "paper margin {paper}");
    assert!(r.analysis.scaled.is_none(), "unscaled");

    let sim = simulate(d, r, &SimOptions { scenario: Scenario::None, ..SimOptions::default() }, &mut Quiet).unwrap();
    let n = &sim.no_attack;
    assert!(n.final_error < 1e-6 * n.initial_error, "the error falls by more than 1e6: {n:?}");
}

#[test]
fn chua_bound_is_alpha_times_the_slope_change() {
    let (d, r) = synthesised(CHUA);
    // The design's phi is the kink the closed form is about, at kinks and away from them.
    let k = -CHUA_ALPHA * (CHUA_M0 - CHUA_M1) / 2.0;
    for p in probe_points() {
        let want = [k * ((p[0] + 1.0).abs() - (p[0] - 1.0).abs()), 0.0, 0.0];
        let got = phi_at(d, &p);
        for i in 0..3 {
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * (1.0 + want[i].abs()),
                "phi{}({p:?}) = {} vs {}",
                i + 1,
                got[i],
                want[i]
            );
        }
    }
    let c = r.analysis.design_coordinates();
    assert!(c.attractor.sigma[0] > 1.0, "the box contains (-1, 1): sigma_x = {}", c.attractor.sigma[0]);
    // Slope -alpha (m0 - m1) inside (-1, 1), 0 outside: the sup norm is alpha |m0 - m1| = 15.6 * 3/7.
    let exact = 15.6 * 3.0 / 7.0;
    assert_eq!(LipschitzSettings::default().rel_tol, REL_TOL, "the tolerance is the stopping rule's");
    assert!(rel(CHUA_ALPHA * (CHUA_M0 - CHUA_M1).abs(), exact) < 1e-15);
    assert_bracket("chua", &c.lipschitz, exact);
    assert_eq!(r.synthesis.ell, c.lipschitz.upper, "the LMI uses the certified upper end");
}

// ---------------------------------------------------------------------------------------------
// The Hopfield network: feasible through three channels; one channel is capped by the
// unobservable plane at -1.
// ---------------------------------------------------------------------------------------------

#[test]
fn hopfield_is_feasible_verified_and_the_estimate_converges() {
    let (d, r) = synthesised(HOPFIELD);
    let s = &r.synthesis;
    assert_eq!(r.status(), LmiStatus::Feasible, "{}", s.outcome);
    assert!(s.outcome.feasible().is_some(), "a verified certificate");
    assert!(r.analysis.scaled.is_none(), "unscaled");
    assert!(s.mode_cap.is_none(), "Lambda = I leaves no unobservable mode to cap ell_max");
    // The description: structured margin 179.9 (at the eps floor), the paper's 0.300, the
    // exported gain's own margin 1.60 (what check's min_margin = 1 gates), ||L|| = 12.43.
    let structured = s.margin_of(LmiForm::Structured).unwrap();
    assert!(structured.margin > 100.0, "structured margin {}", structured.margin);
    let paper = s.margin_of(LmiForm::Paper).unwrap().margin;
    assert!((0.25..0.35).contains(&paper), "paper margin {paper}");
    let own = s.gain_margin.as_ref().expect("a feasible verdict has the gain's own margin");
    assert!(own.margin >= 1.0 && own.ell_max_verified >= s.ell, "the exported gain's margin {}", own.margin);
    assert!((1.5..1.7).contains(&own.margin), "the description's gain margin 1.60: {}", own.margin);
    let gain = s.gain().unwrap();
    assert!(gain.hurwitz && (12.0..13.0).contains(&gain.norm), "||L|| = {}", gain.norm);

    let sim = simulate(d, r, &SimOptions { scenario: Scenario::None, ..SimOptions::default() }, &mut Quiet).unwrap();
    let n = &sim.no_attack;
    assert!(n.final_error < 1e-3 * n.initial_error, "the error falls by more than 1e3: {n:?}");
    assert!(n.settle_time.is_some_and(|t| t < 5.0), "below 1e-3 of its start after 2.5 s: {n:?}");
}

/// The description's one-channel version: the plant's speed sensor alone, `Lambda = [[1, 0, 0]]`
/// (as in the other DC-motor designs). Phi = -I and `Lambda v = 0` on a plane: unobservable modes
/// at -1 that cap ell_max at 1 - alpha = 1 in both forms, so the margin is 1 / ||W||_2 = 0.180.
#[test]
fn hopfield_with_one_channel_is_infeasible_at_the_cap_of_its_unobservable_plane() {
    let text = std::fs::read_to_string(HOPFIELD).unwrap();
    let text = common::replace_once(&text, "C = [\n  [1.0, 0.0],\n  [0.0, 1.0],\n  [1.0, 1.0],\n]", "C = [[0.0, 1.0]]");
    let text = common::replace_once(
        &text,
        "Lambda = [\n  [1.0, 0.0, 0.0],\n  [0.0, 1.0, 0.0],\n  [0.0, 0.0, 1.0],\n]",
        "Lambda = [[1.0, 0.0, 0.0]]",
    );
    let d = parse_design(text.as_bytes(), Path::new("hopfield-one-channel.toml")).unwrap();
    assert_eq!((d.plant.c.nrows(), d.mask.lambda.nrows()), (1, 1), "one channel");
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    assert!(r.analysis.scaled.is_none(), "unscaled");
    assert_infeasible_at_the_mode_cap("one channel", &r, 1.0);
    let margin = r.synthesis.margin().margin;
    assert!((0.17..0.19).contains(&margin), "the description's margin 0.180: {margin}");
    assert!(rel(margin, 1.0 / hopfield_w(2.0).singular_values().max()) < 1e-4, "1 / ||W||_2: {margin}");
    // No diagonal scaling helps: ||S W S^-1||_2 >= rho(W) > 1 for every S, and the cap stays 1.
    let rho = hopfield_w(2.0).complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    assert!(rho > 2.9 && rho < 3.0, "rho(W) = {rho}");
    for s in [[1.0, 1.0, 1.0], [1.0, 0.1, 1.0], [0.2, 1.0, 5.0], [3.0, 1.0, 0.3]] {
        let sc = Matrix3::from_diagonal(&s.into());
        let inv = Matrix3::from_diagonal(&s.map(|v| 1.0 / v).into());
        let norm = (sc * hopfield_w(2.0) * inv).singular_values().max();
        assert!(norm >= rho * (1.0 - 1e-12), "S = {s:?}: {norm} < rho {rho}");
    }
}

#[test]
fn hopfield_bound_is_the_norm_of_w() {
    let (d, r) = synthesised(HOPFIELD);
    let w = hopfield_w(2.0);
    for p in probe_points() {
        let got = phi_at(d, &p);
        let t = nalgebra::Vector3::from(p.map(f64::tanh));
        let want = w * t;
        for i in 0..3 {
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * (1.0 + want[i].abs()),
                "phi{}({p:?}) = {} vs {}",
                i + 1,
                got[i],
                want[i]
            );
        }
    }
    // J = W diag(1 - tanh^2): ||W D||_2 <= ||W||_2 ||D||_2 <= ||W||_2, with equality at xi = 0,
    // which every box -sigma..sigma contains.
    let exact = w.singular_values().max();
    assert!(rel(exact, 5.557833658393181) < 1e-12, "||W||_2 = {exact}");
    let c = r.analysis.design_coordinates();
    assert!(c.attractor.sigma.iter().all(|&s| s > 0.0));
    assert!(c.lipschitz.lower_point.iter().all(|&x| x == 0.0), "attained at 0: {:?}", c.lipschitz.lower_point);
    assert_bracket("hopfield", &c.lipschitz, exact);
    assert!(c.lipschitz.converged);
    assert_eq!(r.synthesis.ell, c.lipschitz.upper, "the LMI uses the certified upper end");
}

#[test]
fn hopfield_with_w21_2_is_chaotic_and_the_printed_weights_settle() {
    let (d, _) = synthesised(HOPFIELD);
    // Measured outside the tool: 0.054 /s over 20000 s from xi0 with W21 = 2; with the printed
    // 1.9995 the orbit from xi0 is chaotic for about 2000 s and then periodic (0.0023 at 20000 s,
    // falling like 1/t).
    let chaotic = independent_lyapunov(HOPFIELD);
    assert!((0.04..0.07).contains(&chaotic.exponent), "W21 = 2: {chaotic:?}");
    let printed = hopfield_lyapunov(hopfield_w(1.9995), xi0(d), 20000.0);
    assert!(printed.exponent < 0.005, "W21 = 1.9995: {printed:?}");
}

// ---------------------------------------------------------------------------------------------
// Thomas' attractor: infeasible by the unobservable mode at -b, for every beta.
// ---------------------------------------------------------------------------------------------

/// `||S P S^-1||_2` for Thomas' cyclic permutation `P` (rows x <- y, y <- z, z <- x), by the SVD.
fn thomas_scaled_norm(s: &[f64]) -> f64 {
    let p = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0);
    let sc = Matrix3::from_diagonal(&nalgebra::Vector3::new(s[0], s[1], s[2]));
    let inv = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0 / s[0], 1.0 / s[1], 1.0 / s[2]));
    (sc * p * inv).singular_values().max()
}

#[test]
fn thomas_is_infeasible_at_the_cap_and_no_beta_helps() {
    let (d, r) = synthesised(THOMAS);
    assert_infeasible_at_the_mode_cap(THOMAS, r, THOMAS_B);
    let b = r.beta_search.as_ref().expect("the design searches beta");
    assert!(b.points.len() >= 9);
    for p in &b.points {
        // S = diag(1, 1, 1/beta): J' = S P diag(cos) S^-1 has the entries 1, beta, 1/beta at 0.
        let exact = p.beta.max(1.0 / p.beta).max(1.0);
        assert!(rel(exact, thomas_scaled_norm(&[1.0, 1.0, 1.0 / p.beta])) < 1e-12);
        assert!(rel(p.ell, exact) <= REL_TOL, "beta {}: ell {} vs {exact}", p.beta, p.ell);
        // The cap b does not move with beta, so the margin is b / ell.
        assert!(rel(p.margin * p.ell, THOMAS_B) < 1e-5, "beta {}: margin {} x ell {}", p.beta, p.margin, p.ell);
    }
    assert!(rel(b.beta, 1.0) < 1e-9, "the best is no scaling: beta {}", b.beta);
    let sim = simulate(d, r, &SimOptions::default(), &mut Quiet);
    assert!(sim.is_err(), "an infeasible design has no gain to simulate");
}

#[test]
fn thomas_bound_is_the_largest_scaling_ratio() {
    let (d, r) = synthesised(THOMAS);
    for p in probe_points() {
        let want = [p[1].sin(), p[2].sin(), p[0].sin()];
        let got = phi_at(d, &p);
        for i in 0..3 {
            assert!((got[i] - want[i]).abs() <= 1e-12, "phi{}({p:?}) = {} vs {}", i + 1, got[i], want[i]);
        }
    }
    let c = r.analysis.design_coordinates();
    let s = &c.scaling.s;
    // J' = S P diag(cos(S^-1 xi')) S^-1: entries s_x/s_y cos y, s_y/s_z cos z, s_z/s_x cos x, so
    // the sup norm over a box containing 0 is the largest ratio (1 unscaled).
    let exact = (s[0] / s[1]).max(s[1] / s[2]).max(s[2] / s[0]);
    assert!(rel(exact, thomas_scaled_norm(s)) < 1e-12);
    assert_bracket("thomas", &c.lipschitz, exact);
    assert_eq!(r.synthesis.ell, c.lipschitz.upper);
    // Unscaled, and directly through the library on the box.
    assert_bracket("thomas unscaled", &r.analysis.unscaled.lipschitz, 1.0);
    let m = MaskModel::from_mask(&d.mask);
    let direct = lipschitz_bound(&m.phi, &r.analysis.attractor.sigma, &[], &LipschitzSettings::default()).unwrap();
    assert_bracket("thomas direct", &direct, 1.0);
}

#[test]
fn thomas_is_chaotic_slowly() {
    // Measured outside the tool: 0.0065 to 0.0068 /s over 40000 s from two starts.
    let l = independent_lyapunov(THOMAS);
    assert!((0.004..0.01).contains(&l.exponent), "{l:?}");
}

// ---------------------------------------------------------------------------------------------
// All three.
// ---------------------------------------------------------------------------------------------

/// The tool's estimate (one trajectory over the design's horizon, 20 blocks) and the Benettin
/// estimate here (another integrator from another transient, a longer horizon, 20 blocks) are
/// two independent samples of the same ergodic average, each with a block standard error, so
/// their difference has about the combined standard error sqrt(se_tool^2 + se_benettin^2).
/// Within 4 of them: a normal difference lies outside with probability 6e-5, and the margin
/// covers the block errors' own sampling error (20 blocks) and the finite horizons' O(1/T) bias.
/// Measured: Chua 0.4228 +- 0.0114 vs 0.4418 +- 0.0057 (1.49 combined standard errors apart),
/// Hopfield 0.0535 +- 0.0036 vs 0.0545 +- 0.0015 (0.25), Thomas 0.0067 +- 0.0011 vs
/// 0.0065 +- 0.0007 (0.09).
#[test]
fn the_tools_lyapunov_exponent_agrees_with_benettin() {
    for path in [CHUA, HOPFIELD, THOMAS] {
        let independent = independent_lyapunov(path);
        let l = &synthesised(path).1.analysis.attractor.lyapunov;
        assert_eq!(l.dynamics, MaskDynamics::Chaotic, "{path}: {}", l.dynamics.as_str());
        assert!(l.std_error > 0.0 && independent.std_error > 0.0, "{path}: {l} vs {independent:?}");
        let combined = l.std_error.hypot(independent.std_error);
        let diff = (l.exponent - independent.exponent).abs();
        assert!(
            diff <= 4.0 * combined,
            "{path}: tool {} +- {} vs Benettin {} +- {}: {:.2} combined standard errors apart",
            l.exponent,
            l.std_error,
            independent.exponent,
            independent.std_error,
            diff / combined
        );
    }
}

#[test]
fn chua_is_chaotic_by_benettin() {
    // Measured outside the tool: 0.434 to 0.447 /s over 5000 s.
    let l = independent_lyapunov(CHUA);
    assert!((0.38..0.5).contains(&l.exponent), "{l:?}");
}

#[test]
fn check_passes_each_design_as_a_process() {
    for path in [CHUA, HOPFIELD, THOMAS] {
        let out = Command::new(env!("CARGO_BIN_EXE_chaosmask")).args(["check", path]).output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{path}: {stdout}{}", String::from_utf8_lossy(&out.stderr));
        assert!(stdout.contains("1 designs: 1 passed, 0 failed, 0 invalid"), "{path}: {stdout}");
    }
}
