//! Certified global minimisation of a Lipschitz function of one variable on an interval
//! (Piyavskii-Shubert branch and bound).
//!
//! The function may be known only up to a bracket at each point (`lo <= f(x) <= hi`), which is
//! how a nested minimisation passes its own certified results up. With Lipschitz constant `L`,
//! on `[x1, x2]` the function is at least `max((lo1 + lo2 - L w) / 2, max(lo1, lo2) - L w)`;
//! the smallest such bound over all intervals bounds the global minimum from below, and the
//! smallest `hi` seen bounds it from above.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// A certified bracket `lower <= min f <= upper` and where the upper bound was attained.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Bracket1d {
    /// Certified lower bound on the minimum.
    pub lower: f64,
    /// Smallest value found (an upper bound on the minimum).
    pub upper: f64,
    /// Where `upper` was attained.
    pub argmin: f64,
    /// Function evaluations spent by the branch and bound.
    pub evaluations: usize,
    /// Whether `upper - lower <= tol` was reached within the evaluation budget.
    pub converged: bool,
}

struct Piece {
    bound: f64,
    x1: f64,
    lo1: f64,
    x2: f64,
    lo2: f64,
}

impl PartialEq for Piece {
    fn eq(&self, o: &Self) -> bool {
        self.bound == o.bound
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Piece {
    // Reversed: BinaryHeap is a max-heap and we want the smallest bound first.
    fn cmp(&self, o: &Self) -> Ordering {
        o.bound.total_cmp(&self.bound)
    }
}

fn piece(x1: f64, lo1: f64, x2: f64, lo2: f64, l: f64) -> Piece {
    let w = x2 - x1;
    let bound = (0.5 * (lo1 + lo2 - l * w)).max(lo1.max(lo2) - l * w);
    Piece { bound, x1, lo1, x2, lo2 }
}

/// Minimises `f` over `[a, b]` given its Lipschitz constant `l`. `f(x)` returns a bracket
/// `(lo, hi)` on the value at `x` (`lo == hi` for exact evaluations). `seeds` are extra
/// starting points (e.g. a locally polished minimiser); an initial uniform grid of `grid`
/// points is always used. Stops when `upper - lower <= tol` or after `max_evals` evaluations.
#[allow(clippy::too_many_arguments)]
pub fn minimize<F, E>(
    mut f: F,
    a: f64,
    b: f64,
    l: f64,
    tol: f64,
    grid: usize,
    seeds: &[f64],
    max_evals: usize,
) -> Result<Bracket1d, E>
where
    F: FnMut(f64) -> Result<(f64, f64), E>,
{
    assert!(b >= a && l > 0.0 && tol > 0.0);
    let grid = grid.max(2);
    let mut pts: Vec<f64> = (0..grid).map(|k| a + (b - a) * k as f64 / (grid - 1) as f64).collect();
    pts.extend(seeds.iter().copied().filter(|s| (a..=b).contains(s)));
    pts.sort_by(f64::total_cmp);
    pts.dedup();
    let mut evals = 0;
    let mut upper = (f64::INFINITY, a);
    let mut vals = Vec::with_capacity(pts.len());
    for &x in &pts {
        let (lo, hi) = f(x)?;
        evals += 1;
        if hi < upper.0 {
            upper = (hi, x);
        }
        vals.push(lo);
    }
    let mut heap = BinaryHeap::new();
    for i in 0..pts.len().saturating_sub(1) {
        heap.push(piece(pts[i], vals[i], pts[i + 1], vals[i + 1], l));
    }
    if pts.len() == 1 {
        return Ok(Bracket1d { lower: vals[0], upper: upper.0, argmin: upper.1, evaluations: evals, converged: true });
    }
    loop {
        let top = heap.pop().expect("at least one interval");
        if upper.0 - top.bound <= tol || evals >= max_evals {
            let converged = upper.0 - top.bound <= tol;
            return Ok(Bracket1d {
                lower: top.bound.min(upper.0),
                upper: upper.0,
                argmin: upper.1,
                evaluations: evals,
                converged,
            });
        }
        let w = top.x2 - top.x1;
        // The minimiser of the saw-tooth, kept away from the ends.
        let x = (0.5 * (top.x1 + top.x2) + (top.lo1 - top.lo2) / (2.0 * l)).clamp(top.x1 + 0.05 * w, top.x2 - 0.05 * w);
        let (lo, hi) = f(x)?;
        evals += 1;
        if hi < upper.0 {
            upper = (hi, x);
        }
        heap.push(piece(top.x1, top.lo1, x, lo, l));
        heap.push(piece(x, lo, top.x2, top.lo2, l));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_global_minimum_of_multimodal_function() {
        // f(x) = |sin(3x)| + 0.1 |x - 2| has Lipschitz constant 3.1 and its global minimum
        // 0.1 |pi - 2| ... at the zero of sin(3x) nearest 2, x = pi * 2 / 3.
        let f = |x: f64| -> Result<(f64, f64), ()> {
            let v = (3.0 * x).sin().abs() + 0.1 * (x - 2.0).abs();
            Ok((v, v))
        };
        let r = minimize(f, 0.5, 6.0, 3.1, 1e-9, 16, &[], 1_000_000).unwrap();
        let x_star = 2.0 * std::f64::consts::PI / 3.0;
        let f_star = 0.1 * (x_star - 2.0).abs();
        assert!(r.converged);
        assert!(r.lower <= f_star + 1e-15 && f_star <= r.upper + 1e-15, "{r:?} vs {f_star}");
        assert!(r.upper - r.lower <= 1e-9);
        assert!((r.argmin - x_star).abs() < 1e-6);
    }
}
