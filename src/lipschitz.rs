//! Stage 2: a certified bracket on the Lipschitz constant of `phi` over the WHOLE box
//! `prod [-sigma_i, sigma_i]` (the observer's clipped estimate can land anywhere in it):
//! `ell = sup_box ||J(xi)||_2`, bounded above rigorously by interval arithmetic on the
//! Jacobian with branch and bound, and below by the norm at evaluated points. The Jacobian is
//! the exact polynomial one, plus, for elementary-function terms, interval forward-mode
//! gradients with the generalised (Clarke) derivative at kinks (docs/method.md §13); a point on
//! a kink is never used for the lower end.

use crate::numerics::interval::Interval;
use crate::numerics::linalg::{NoConvergence, gram_apply, nonnegative_norm_upper, spectral_norm};
use crate::poly::{Jacobian, PolyMap};
use faer::{Mat, MatRef};
use serde::Serialize;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::Instant;

/// Relative inflation applied to a floating-point spectral norm so that it bounds the exact
/// norm of the same matrix: the SVD's backward error is below `n * u * ||M||`, far under this.
pub const NORM_SAFETY: f64 = 1e-12;

/// Why no Lipschitz bound was certified.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LipschitzError {
    /// A dense decomposition failed.
    #[error("numerical failure: {0}")]
    Numerics(NoConvergence),
    /// The enclosure of a Jacobian entry over the box is not finite: `phi` overflows a double
    /// there (an input error: the box or the expression is out of double range).
    #[error(
        "its derivative with respect to state {} overflows a double over the box (the enclosure of d phi_{}/d xi_{} over |xi_i| <= sigma_i reaches {}), so no Lipschitz bound can be certified; rescale the mask or bound the term",
        input + 1, row + 1, input + 1, crate::text::Number(*reached)
    )]
    Overflow {
        /// The component of `phi` (0-based).
        row: usize,
        /// The state it is differentiated by (0-based).
        input: usize,
        /// The end of the enclosure that is not finite (`inf`, `-inf` or NaN).
        reached: f64,
    },
}

/// The message carries the cause's text, so the cause is not also exposed as `source`.
impl From<NoConvergence> for LipschitzError {
    fn from(e: NoConvergence) -> Self {
        Self::Numerics(e)
    }
}

/// Settings of the branch and bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LipschitzSettings {
    /// Stop when `upper <= lower * (1 + rel_tol) + abs_tol`.
    pub rel_tol: f64,
    /// Absolute part of the stopping rule.
    pub abs_tol: f64,
    /// Most boxes to evaluate before returning a (still certified, wider) bracket.
    pub max_boxes: usize,
    /// Power iterations of the box bounds that avoid an SVD: the direction the top-direction
    /// bound works along and the vector of the Collatz-Wielandt norm bound (any gives a valid
    /// bound; more iterations a tighter one).
    pub power_iterations: usize,
}

impl Default for LipschitzSettings {
    fn default() -> Self {
        Self { rel_tol: 1e-6, abs_tol: 1e-12, max_boxes: 200_000, power_iterations: 8 }
    }
}

/// How the bracket was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LipschitzMethod {
    /// The Jacobian is constant: its norm is the constant.
    Constant,
    /// Interval branch and bound on the Jacobian entries.
    BranchAndBound,
    /// Interval branch and bound on the Jacobian entries, the elementary terms' gradients by
    /// interval forward mode with Clarke's generalised derivative at kinks.
    BranchAndBoundClarke,
}

/// The certified bracket with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LipschitzBound {
    /// Certified upper bound on `sup_box ||J||_2` (this is what the LMI uses).
    pub upper: f64,
    /// Largest `||J||_2` found at an evaluated point.
    pub lower: f64,
    /// The point where `lower` was attained.
    pub lower_point: Vec<f64>,
    /// For a Jacobian affine in xi (phi of degree <= 2): the exact sup, attained at a vertex.
    pub vertex_exact: Option<f64>,
    /// Whether the bracket met the tolerance.
    pub converged: bool,
    /// Boxes evaluated by the branch and bound.
    pub boxes: usize,
    /// Method used.
    pub method: LipschitzMethod,
    /// Degree of the Jacobian's polynomial entries (for a `phi` with elementary terms, of its
    /// polynomial part only).
    pub jacobian_degree: u32,
    /// Coordinates the Jacobian depends on (0-based).
    pub variables: Vec<usize>,
    /// Wall time (s).
    pub seconds: f64,
}

fn norm_at(jac: &Jacobian, x: &[f64], buf: &mut [f64]) -> Result<f64, NoConvergence> {
    Ok(smooth_norm_at(jac, x, buf)?.unwrap_or(0.0))
}

/// `||J(x)||_2`, or `None` when `x` lies on a kink of an elementary term (there the
/// forward-mode value need not be a derivative, so it is no evidence for the lower end).
fn smooth_norm_at(jac: &Jacobian, x: &[f64], buf: &mut [f64]) -> Result<Option<f64>, NoConvergence> {
    let n = jac.dim();
    if !jac.eval_smooth(x, buf) {
        return Ok(None);
    }
    let m = Mat::from_fn(n, n, |i, k| buf[i * n + k]);
    spectral_norm(m.as_ref()).map(Some)
}

fn round_up(x: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x.next_up() }
}

/// A rigorous upper bound on `||J(x)||_2` for all `x` in the box, from the entry enclosures:
/// the smallest of `|| |J| ||_2` (entrywise magnitudes), `||J(c)||_2 + ||R||_2` (midpoint
/// matrix plus entrywise radius) and [`top_direction_bound`] at the centre, each inflated by
/// `NORM_SAFETY`; the norms of the non-negative `|J|` and `R` by the Collatz-Wielandt bound
/// (no SVD), the midpoint's by its SVD. `j0` is the Jacobian at the box centre (row-major),
/// which the caller has already evaluated for the lower end.
fn box_upper(jac: &Jacobian, bx: &[Interval], j0: &[f64], iterations: usize) -> Result<f64, NoConvergence> {
    let n = jac.dim();
    let enc = jac.eval_interval(bx);
    let j0 = Mat::from_fn(n, n, |i, k| j0[i * n + k]);
    let b3 = top_direction_bound(j0.as_ref(), &enc, iterations)?;
    let mag = Mat::from_fn(n, n, |i, k| enc[i * n + k].mag());
    let b1 = round_up(nonnegative_norm_upper(mag.as_ref(), iterations) * (1.0 + NORM_SAFETY));
    let mid = Mat::from_fn(n, n, |i, k| enc[i * n + k].mid());
    let rad = Mat::from_fn(n, n, |i, k| {
        let e = enc[i * n + k];
        let m = e.mid();
        round_up((e.hi - m).max(m - e.lo))
    });
    let b2 = round_up(
        spectral_norm(mid.as_ref())? * (1.0 + NORM_SAFETY)
            + nonnegative_norm_upper(rad.as_ref(), iterations) * (1.0 + NORM_SAFETY),
    );
    Ok(b1.min(b2).min(b3))
}

/// A bound on `||M||_2` over every `M` in the interval matrix `enc` (row-major) that sees the
/// direction of `J0`'s largest stretch (docs/method.md §9): with `v` the top right singular
/// vector of any matrix `J0`, `E = M - J0` (entrywise `|E| <= R`), `s1^2 >= ||J0 v||^2 + r`,
/// `s2^2 >= ||J0 P||_F^2 + r >= ||J0 P||^2 + r` (`P` the projector on `v`'s complement,
/// `r = ||P J0'J0 v||`),
/// `a >= ||R |v| ||` and `b >= ||R||`,
/// `||M|| <= sqrt((s1 + a)^2 + b^2 s1^2 / (s1^2 - s2^2))`. Unlike `||J0|| + ||R||`, the first-order
/// term only counts `R` along `v`, so a maximum that is flat in other directions is not
/// overestimated at first order. Infinite when `s1^2 - s2^2` is not clearly positive.
fn top_direction_bound(j0: MatRef<'_, f64>, enc: &[Interval], iterations: usize) -> Result<f64, NoConvergence> {
    let n = j0.nrows();
    if n == 0 || !j0.is_all_finite() {
        return Ok(f64::INFINITY);
    }
    // v: a few power iterations on J0'J0 from the all-ones vector (any unit v gives a valid
    // bound; the closer to the top singular vector, the tighter).
    let gram = |x: &[f64]| gram_apply(j0, x);
    let unit = |x: Vec<f64>| -> Option<Vec<f64>> {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        (norm > 0.0 && norm.is_finite()).then(|| x.into_iter().map(|v| v / norm).collect())
    };
    let Some(mut v) = unit(vec![1.0; n]) else { return Ok(f64::INFINITY) };
    for _ in 0..iterations {
        match unit(gram(&v)) {
            Some(w) => v = w,
            None => return Ok(f64::INFINITY),
        }
    }
    let jv: Vec<f64> = (0..n).map(|i| (0..n).map(|k| j0[(i, k)] * v[k]).sum()).collect();
    let g11: f64 = jv.iter().map(|x| x * x).sum();
    // G v - (v'G v) v with G = J0'J0: the part of G v off v.
    let gv = gram(&v);
    let r = (0..n).map(|k| (gv[k] - g11 * v[k]).powi(2)).sum::<f64>().sqrt();
    // ||J0 P||^2 <= ||J0 P||_F^2 = ||J0||_F^2 - ||J0 v||^2 (v a unit vector).
    let frob: f64 = (0..n).flat_map(|i| (0..n).map(move |k| (i, k))).map(|(i, k)| j0[(i, k)] * j0[(i, k)]).sum();
    let mu = (frob - g11).max(0.0) * (1.0 + 4.0 * n as f64 * f64::EPSILON) + 4.0 * n as f64 * f64::EPSILON * frob;
    let safe = 1.0 + NORM_SAFETY;
    let s1sq = (g11 + r) * safe;
    let s2sq = (mu + r) * safe;
    let gap = s1sq - s2sq * safe;
    if gap <= 1e-9 * s1sq {
        return Ok(f64::INFINITY);
    }
    let rad = Mat::from_fn(n, n, |i, k| {
        let e = enc[i * n + k];
        round_up((e.hi - j0[(i, k)]).max(j0[(i, k)] - e.lo).max(0.0))
    });
    let a = (0..n).map(|i| (0..n).map(|k| rad[(i, k)] * v[k].abs()).sum::<f64>().powi(2)).sum::<f64>().sqrt() * safe;
    // ||R||_2 <= sqrt(||R||_1 ||R||_inf) for the non-negative R.
    let col = (0..n).map(|k| (0..n).map(|i| rad[(i, k)]).sum::<f64>()).fold(0.0, f64::max);
    let row = (0..n).map(|i| (0..n).map(|k| rad[(i, k)]).sum::<f64>()).fold(0.0, f64::max);
    let b = (col * row).sqrt() * safe;
    let s1 = s1sq.sqrt() * safe;
    Ok(round_up(((s1 + a).powi(2) + b * b * s1sq / gap).sqrt() * safe))
}

struct Node {
    upper: f64,
    bx: Vec<Interval>,
}

impl PartialEq for Node {
    fn eq(&self, o: &Self) -> bool {
        self.upper == o.upper
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        self.upper.total_cmp(&o.upper)
    }
}

/// Exact `sup ||J||_2` over the box when the Jacobian is affine: `||J(xi)||_2` is then convex,
/// so the sup is attained at a vertex of the box (only the coordinates J depends on matter).
/// Returns `None` when J is not affine or has more than 20 such coordinates.
pub fn vertex_sup(phi: &PolyMap, sigma: &[f64]) -> Result<Option<(f64, Vec<f64>)>, NoConvergence> {
    let jac = phi.jacobian();
    let vars = jac.variables_used();
    if !jac.is_polynomial() || jac.degree() > 1 || vars.len() > 20 {
        return Ok(None);
    }
    let n = jac.dim();
    let mut buf = vec![0.0; n * n];
    let mut best = (f64::NEG_INFINITY, vec![0.0; n]);
    for mask in 0u32..(1u32 << vars.len()) {
        let mut x = vec![0.0; n];
        for (b, &k) in vars.iter().enumerate() {
            x[k] = if mask & (1 << b) != 0 { sigma[k] } else { -sigma[k] };
        }
        let v = norm_at(&jac, &x, &mut buf)?;
        if v > best.0 {
            best = (v, x);
        }
    }
    Ok(Some(best))
}

/// Certified bracket on the Lipschitz constant of `phi` over `prod [-sigma_i, sigma_i]`.
/// `samples` are extra points (e.g. attractor samples) where the norm is evaluated for the
/// lower bound.
/// A Jacobian entry whose enclosure over `root` is not finite is an overflow of `phi` there.
pub fn lipschitz_bound(
    phi: &PolyMap,
    sigma: &[f64],
    samples: &[Vec<f64>],
    settings: &LipschitzSettings,
) -> Result<LipschitzBound, LipschitzError> {
    let started = Instant::now();
    let jac = phi.jacobian();
    let n = jac.dim();
    let vars = jac.variables_used();
    let mut buf = vec![0.0; n * n];
    let root: Vec<Interval> = sigma.iter().map(|&s| Interval::new(-s, s)).collect();
    let enclosure = jac.eval_interval(&root);
    if let Some(k) = enclosure.iter().position(|e| !(e.lo.is_finite() && e.hi.is_finite())) {
        let e = enclosure[k];
        let reached = if e.hi.is_finite() { e.lo } else { e.hi };
        return Err(LipschitzError::Overflow { row: k / n, input: k % n, reached });
    }

    // Lower bound: the centre, the vertices (when few), the given samples.
    let mut lower = (norm_at(&jac, &vec![0.0; n], &mut buf)?, vec![0.0; n]);
    // Leaves the Jacobian at `x` in `buf` (box_upper reuses it at a box centre).
    let consider = |x: &[f64], lower: &mut (f64, Vec<f64>), buf: &mut [f64]| -> Result<(), NoConvergence> {
        match smooth_norm_at(&jac, x, buf)? {
            Some(v) if v > lower.0 => *lower = (v, x.to_vec()),
            _ => {}
        }
        Ok(())
    };
    let vertex_exact = vertex_sup(phi, sigma)?;
    if let Some((_, x)) = &vertex_exact {
        consider(x, &mut lower, &mut buf)?;
    } else if vars.len() <= 12 {
        for mask in 0u32..(1u32 << vars.len()) {
            let mut x = vec![0.0; n];
            for (b, &k) in vars.iter().enumerate() {
                x[k] = if mask & (1 << b) != 0 { sigma[k] } else { -sigma[k] };
            }
            consider(&x, &mut lower, &mut buf)?;
        }
    }
    for s in samples {
        let inside: Vec<f64> = s.iter().zip(sigma).map(|(v, b)| v.clamp(-b, *b)).collect();
        consider(&inside, &mut lower, &mut buf)?;
    }

    let method = match (jac.is_polynomial(), jac.degree()) {
        (false, _) => LipschitzMethod::BranchAndBoundClarke,
        (true, 0) => LipschitzMethod::Constant,
        (true, _) => LipschitzMethod::BranchAndBound,
    };
    let mut heap = BinaryHeap::new();
    jac.eval_into(&vec![0.0; n], &mut buf);
    heap.push(Node { upper: box_upper(&jac, &root, &buf, settings.power_iterations)?, bx: root });
    let mut boxes = 1;
    let done = |upper: f64, lower: f64| upper <= lower * (1.0 + settings.rel_tol) + settings.abs_tol;
    let mut converged = false;
    while let Some(top) = heap.peek() {
        if done(top.upper, lower.0) {
            converged = true;
            break;
        }
        if boxes >= settings.max_boxes || vars.is_empty() {
            break;
        }
        let node = heap.pop().expect("peeked");
        // Split the widest coordinate the Jacobian depends on.
        let &k = vars
            .iter()
            .max_by(|&&a, &&b| node.bx[a].width().total_cmp(&node.bx[b].width()))
            .expect("vars is not empty");
        let m = node.bx[k].mid();
        for half in [Interval::new(node.bx[k].lo, m), Interval::new(m, node.bx[k].hi)] {
            let mut child = node.bx.clone();
            child[k] = half;
            let centre: Vec<f64> = child.iter().map(Interval::mid).collect();
            consider(&centre, &mut lower, &mut buf)?;
            let upper = box_upper(&jac, &child, &buf, settings.power_iterations)?;
            boxes += 1;
            heap.push(Node { upper, bx: child });
        }
    }
    let upper = heap.peek().map_or(lower.0, |t| t.upper).max(lower.0);
    Ok(LipschitzBound {
        upper,
        lower: lower.0,
        lower_point: lower.1,
        vertex_exact: vertex_exact.map(|(v, _)| v),
        converged,
        boxes,
        method,
        jacobian_degree: jac.degree(),
        variables: vars,
        seconds: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic generator of numbers in [-1, 1] (no dependency on a seeded RNG crate).
    fn next(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn the_top_direction_bound_holds_for_sampled_members_and_can_beat_weyl() {
        // Soundness, by a second route: for random interval matrices, the norm of random members
        // (vertices and interior points) never exceeds the bound.
        let mut st = 7u64;
        for _ in 0..200 {
            let n = 3;
            let enc: Vec<Interval> = (0..n * n)
                .map(|_| {
                    let (c, r) = (3.0 * next(&mut st), 0.3 * next(&mut st).abs());
                    Interval::new(c - r, c + r)
                })
                .collect();
            let j0 = Mat::from_fn(n, n, |i, k| enc[i * n + k].mid());
            let bound = top_direction_bound(j0.as_ref(), &enc, 8).unwrap();
            for _ in 0..50 {
                let m = Mat::from_fn(n, n, |i, k| {
                    let e = enc[i * n + k];
                    let t = next(&mut st);
                    let t = if t.abs() > 0.5 { t.signum() } else { t };
                    e.mid() + t * 0.5 * (e.hi - e.lo)
                });
                assert!(spectral_norm(m.as_ref()).unwrap() <= bound, "a member above the bound");
            }
        }
        // J0 = diag(2, 1) with radius 0.01 on the second column only: Weyl's bound is
        // 2 + ||R|| = 2.01; along J0's top direction (e1) R is zero, so a = 0 and the bound is
        // sqrt(4 + b^2 4/3) with b = ||R|| = 0.01 * sqrt(2): 2.0000667 by hand. (Eight power
        // iterations from (1, 1) leave v about 4^-8 off e1, so the bound is 6e-6 above.)
        let enc = [Interval::point(2.0), Interval::new(-0.01, 0.01), Interval::point(0.0), Interval::new(0.99, 1.01)];
        let j0 = Mat::from_fn(2, 2, |i, k| enc[i * 2 + k].mid());
        let bound = top_direction_bound(j0.as_ref(), &enc, 8).unwrap();
        let by_hand = (4.0f64 + 2e-4 * 4.0 / 3.0).sqrt();
        assert!(bound >= by_hand && bound <= by_hand * (1.0 + 1e-5), "{bound} vs {by_hand}");
        assert!(bound < 2.01);
    }
}
