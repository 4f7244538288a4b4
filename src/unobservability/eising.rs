//! Eising's distance to unobservability `delta_c = min over complex lambda of
//! sigma_min([lambda I - A; C])` (the paper's Definition 1), as a certified bracket.
//!
//! Writing `lambda = x + j w`, `delta_c = min_x f(x)` with `f(x) = delta_jw(A - x I, C)`. Each
//! `f(x)` comes as a certified bracket from the level-set method, and `f` is 1-Lipschitz in `x`
//! (a minimum over `w` of functions 1-Lipschitz in `x`), so the outer minimisation is the same
//! Piyavskii-Shubert branch and bound over `x in [-R, R]`, `R = ||A||_2 + delta_jw`: a 2-D
//! branch and bound over the complex plane whose inner dimension is solved exactly. Since
//! `x = 0` is one of the points, `delta_c <= delta_jw` holds by construction.

use super::curve::SingularValueCurve;
use crate::numerics::linalg::{NoConvergence, eigenvalues, spectral_norm};
use crate::numerics::lipschitz1d::minimize;
use faer::MatRef;
use serde::Serialize;
use std::time::Instant;

/// Outer evaluation budget.
const MAX_EVALUATIONS: usize = 20_000;

/// A certified bracket on `delta_c` and where it is attained.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EisingBracket {
    /// Certified lower bound.
    pub lower: f64,
    /// Attained value.
    pub upper: f64,
    /// The minimising `lambda` as `[re, im]`.
    pub lambda: [f64; 2],
    /// Outer evaluations (each a certified `delta_jw` of a shifted pair).
    pub evaluations: usize,
    /// Whether the bracket met the tolerance.
    pub converged: bool,
    /// Wall time (s).
    pub seconds: f64,
}

/// Eising's distance of `(A, C)` to a certified bracket of width `tol`; `delta_jw_upper` is
/// any attained value of the paper's quantity (it bounds the search region).
pub fn eising_distance(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    tol: f64,
    delta_jw_upper: f64,
) -> Result<EisingBracket, NoConvergence> {
    let started = Instant::now();
    let r = spectral_norm(a)? + delta_jw_upper;
    let mut seeds: Vec<f64> = eigenvalues(a)?.iter().map(|z| z.re).filter(|x| x.abs() <= r).collect();
    seeds.push(0.0);
    let inner_tol = 0.25 * tol;
    // The imaginary part of the best lambda seen, for the report.
    let mut best = (f64::INFINITY, 0.0);
    let f = |x: f64| -> Result<(f64, f64), NoConvergence> {
        let mut curve = SingularValueCurve::new(a, c, x);
        let (b, _) = super::minimum::certified_minimum(&mut curve, inner_tol)?;
        if b.upper < best.0 {
            best = (b.upper, b.argmin);
        }
        Ok((b.lower.max(0.0), b.upper))
    };
    let res = minimize(f, -r, r, 1.0, tol, 32, &seeds, MAX_EVALUATIONS)?;
    let w = best.1;
    Ok(EisingBracket {
        lower: res.lower.max(0.0),
        upper: res.upper,
        lambda: [res.argmin, w],
        evaluations: res.evaluations,
        converged: res.converged,
        seconds: started.elapsed().as_secs_f64(),
    })
}
