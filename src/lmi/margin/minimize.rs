//! The margin SDPs' shared step: minimise the `gamma` a route adds to a fresh problem, solving
//! again with a rescaled objective while `gamma` is small. Clarabel's relative gap is
//! normalised by `max(1, |objective|)`, so below 1 its tolerance is absolute (1e-6), too coarse
//! for the tiny `gamma` of a large margin (measured on the reference design's structured form:
//! `ell_max` 252 instead of the eps floor's 1000).

use crate::lmi::sdp::{SdpProblem, SdpSolution};
use crate::lmi::settings::{LmiSettings, Profile};

/// A minimised `gamma`: the route's variables, the index of `gamma`, the last solution.
pub struct Minimum<V> {
    /// The route's variables.
    pub vars: V,
    /// Index of `gamma` among the problem's variables.
    pub gamma: usize,
    /// The last solution kept.
    pub sol: SdpSolution,
    /// SDPs solved.
    pub solves: usize,
    /// A small `gamma` was left unresolved (re-solves were not allowed: a large LMI).
    pub unresolved: bool,
}

impl<V> Minimum<V> {
    /// The solver's `gamma`.
    pub fn gamma_min(&self) -> f64 {
        self.sol.x[self.gamma]
    }
}

/// Minimises the `gamma` that `build` adds to a fresh problem, solving again with the objective
/// scaled by `1 / gamma` while the scaled objective is below `settings.margin.rescale_below` and
/// `gamma` above `settled` (at most `settings.margin.max_solves` solves; none again when
/// `resolve` is false, which is then returned as unresolved). `build` returns its variables and
/// the index of `gamma`.
pub fn rescaled_min<V>(
    settings: &LmiSettings,
    resolve: bool,
    settled: f64,
    build: impl Fn(&mut SdpProblem) -> (V, usize),
) -> Minimum<V> {
    let solve = |scale: f64| {
        let mut prob = SdpProblem::new();
        let (vars, gamma) = build(&mut prob);
        prob.minimize_var(gamma, scale);
        let sol = prob.solve(&settings.solver, Profile::Fast);
        (vars, gamma, sol)
    };
    let mut scale = 1.0;
    let (vars, gamma, sol) = solve(scale);
    let mut best = Minimum { vars, gamma, sol, solves: 1, unresolved: false };
    while best.solves < settings.margin.max_solves && best.sol.converged() {
        let g = best.gamma_min();
        // Done once the scaled objective is large enough: its absolute accuracy (1e-6) is then a
        // small fraction of gamma.
        if !(g > settled && g * scale < settings.margin.rescale_below) {
            break;
        }
        if !resolve {
            best.unresolved = true;
            return best;
        }
        // Scaled by 1 / gamma the objective is about 1 at the last point.
        scale = 1.0 / g;
        let (vars, gamma, sol) = solve(scale);
        let solves = best.solves + 1;
        // A re-solve that does not converge to a smaller positive gamma leaves the last one.
        let next = sol.x[gamma];
        if !(sol.converged() && next > 0.0 && next < g) {
            best.solves = solves;
            break;
        }
        best = Minimum { vars, gamma, sol, solves, unresolved: false };
    }
    best
}
