//! The "min-gain" objective: minimise `t` subject to the LMI, `||N||_2 <= t` and `P >= mu I`,
//! so that `||Lbar|| = ||P^-1 N|| <= t / mu`; the scalar `mu` is searched on a coarse log grid
//! at fixed positions (whole multiples of `grid_decades` decades), then on a fixed comb between
//! the neighbours of the best grid point, up to the largest feasible `mu` (docs/method.md §8.9).
//! Each evaluation is verified; the kept one has the smallest actual `||Lbar||`, up to a tie.

use super::certificate::Verified;
use super::feasibility::{SolveRoute, Solved};
use super::observer_lmi::{Gamma, ObserverLmi, norm_bound, p_minus};
use super::sdp::SdpProblem;
use super::settings::{LmiSettings, Profile};
use super::solve::{Found, solve_lmi_with};
use super::verdict::{gain_figures, gain_of};
use crate::numerics::linalg::{NoConvergence, spectral_norm};
use serde::Serialize;

/// The mu search and its curve.
#[derive(Clone, Debug, Serialize)]
pub struct MuSearch {
    /// Largest `mu` with `P >= mu I` feasible.
    pub mu_max: f64,
    /// The chosen `mu`.
    pub mu: f64,
    /// The chosen bound `t / mu` on `||Lbar||`.
    pub bound: f64,
    /// `[mu, t / mu, ||Lbar||_2]` at every verified evaluation, sorted by mu.
    pub curve: Vec<[f64; 3]>,
    /// SDPs solved.
    pub solves: usize,
}

/// Why the min-gain objective did not give the gain (the gain is then the feasibility gain).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum MinGainSkip {
    /// The LMI's PSD block is above the SDP size limit, so no min-gain SDP is run.
    AboveSizeLimit {
        /// The LMI's dimension.
        dim: usize,
        /// The solver's `max_psd_dim`.
        max_psd_dim: usize,
    },
    /// No `mu > 0` with `P >= (eps + mu) I` keeps the LMI feasible (or that SDP failed): the
    /// bound `t / mu` on `||Lbar||` has no denominator.
    NoPositiveMu,
    /// The mu search ran, but none of its solutions passed the independent check.
    NoneVerified {
        /// SDPs solved.
        solves: usize,
    },
    /// The search's best verified gain is not smaller than the feasibility solve's.
    NotImproved {
        /// `||Lbar||_2` of the search's best gain.
        min_gain_norm: f64,
        /// `||Lbar||_2` of the feasibility gain, which is kept.
        feasibility_norm: f64,
    },
}

impl std::fmt::Display for MinGainSkip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::AboveSizeLimit { dim, max_psd_dim } => write!(
                f,
                "the LMI is {dim} x {dim}, above the SDP size limit max_psd_dim = {max_psd_dim}, so no min-gain SDP was run"
            ),
            Self::NoPositiveMu => write!(
                f,
                "no mu > 0 keeps the LMI feasible with P >= (eps + mu) I, so the bound t / mu on ||L|| does not exist"
            ),
            Self::NoneVerified { solves } => {
                write!(f, "none of its {solves} SDP solutions passed the independent eigenvalue check")
            }
            Self::NotImproved { min_gain_norm, feasibility_norm } => write!(
                f,
                "its best verified gain (||L|| = {}) is not smaller than the feasibility gain's ({}), which is kept",
                crate::text::num(*min_gain_norm),
                crate::text::num(*feasibility_norm)
            ),
        }
    }
}

/// What the min-gain search gave: a verified answer with its search, or why it gave none.
pub enum MinGainResult {
    /// The verified answer with the smallest `||Lbar||`, its route and the search.
    Applied(Box<(Verified, SolveRoute, MuSearch)>),
    /// No answer, and why.
    NotApplied(MinGainSkip),
}

/// The largest `mu` with `P >= (eps + mu) I` and the LMI feasible; `None` if that SDP fails.
fn mu_max(lmi: &ObserverLmi, gamma: f64, settings: &LmiSettings) -> Option<f64> {
    let mut prob = SdpProblem::new();
    let vars = lmi.add_to(&mut prob, Gamma::Fixed(gamma));
    let mu = prob.scalar();
    prob.at_least(mu, 0.0);
    prob.psd(&p_minus(&vars.p, lmi.eps, Some(mu)));
    prob.minimize_var(mu, -1.0);
    let sol = prob.solve(&settings.solver, Profile::Accurate);
    (sol.converged_status() && sol.x[mu].is_finite() && sol.x[mu] > 0.0).then(|| sol.x[mu])
}

/// The natural logarithms of the points `10^(step k)`, `k` whole, in `[lo, hi]` (log10 units),
/// with the ends themselves when fewer than two fall inside.
fn fixed_grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let mut g: Vec<f64> = (first..=last).map(|k| k as f64 * step).collect();
    if g.len() < 2 {
        g = vec![lo, hi];
    }
    g.into_iter().map(|v| v * std::f64::consts::LN_10).collect()
}

/// One evaluation: `mu`, the bound `t / (eps + mu)`, the answer, and `||Lbar||` when verified.
struct Evaluation {
    mu: f64,
    bound: f64,
    solved: Solved,
    norm: Option<f64>,
}

/// Solves the min-gain problem at one `mu`.
fn at_mu(lmi: &ObserverLmi, gamma: f64, mu: f64, settings: &LmiSettings) -> Result<Evaluation, NoConvergence> {
    let mut t_var = None;
    let (found, sol, _) = solve_lmi_with(lmi, gamma, &settings.solver, Profile::Fast, |prob, vars| {
        let t = prob.scalar();
        let nv = vars.n.as_ref().expect("min-gain needs N");
        prob.psd(&norm_bound(nv, lmi.n(), lmi.ny(), t));
        prob.psd(&p_minus(&vars.p, lmi.eps + mu, None));
        prob.minimize_var(t, 1.0);
        t_var = Some(t);
    })?;
    let t = t_var.map_or(f64::NAN, |t| sol.x.get(t).copied().unwrap_or(f64::NAN));
    let norm = match found.verified().and_then(gain_of) {
        Some(l) => Some(spectral_norm(l.as_ref())?),
        None => None,
    };
    Ok(Evaluation { mu, bound: t / (lmi.eps + mu), solved: Solved { found, route: SolveRoute::Sdp(sol.report) }, norm })
}

/// Minimum-gain synthesis at `gamma`: the verified answer with the smallest `||Lbar||` and the
/// search, or why there is none (the caller falls back to a plain feasibility solve).
pub fn min_gain(lmi: &ObserverLmi, gamma: f64, settings: &LmiSettings) -> Result<MinGainResult, NoConvergence> {
    let s = &settings.min_gain;
    // Every evaluation is an SDP with the LMI as its largest block: above the solver's size
    // limit none would run, so none is assembled (at n = 200 that took 0.6 GB).
    if lmi.dim() > settings.solver.max_psd_dim {
        return Ok(MinGainResult::NotApplied(MinGainSkip::AboveSizeLimit {
            dim: lmi.dim(),
            max_psd_dim: settings.solver.max_psd_dim,
        }));
    }
    let Some(mu_hi) = mu_max(lmi, gamma, settings) else {
        return Ok(MinGainResult::NotApplied(MinGainSkip::NoPositiveMu));
    };
    let mut evaluated: Vec<Evaluation> = Vec::new();
    // ln(t / mu) at one mu, recording the evaluation; unverified points count as +huge.
    let eval = |log_mu: f64, evaluated: &mut Vec<Evaluation>| -> Result<f64, NoConvergence> {
        let e = at_mu(lmi, gamma, log_mu.exp(), settings)?;
        let verified = matches!(e.solved.found, Found::Certificate(_)) && e.bound.is_finite();
        let value = if verified { e.bound.ln() } else { f64::MAX.ln() };
        evaluated.push(e);
        Ok(value)
    };
    // The points sit at fixed positions (whole multiples of the step in log10 mu), not at
    // fractions of mu_max: mu_max is itself an SDP's answer and moves by a few per cent with
    // rounding, and the gains along the flat stretch of near-minimal norms tolerate different
    // ell, so points that moved with it would move the exported gain's margin.
    let grid = fixed_grid((mu_hi * s.lowest).log10(), (mu_hi * (1.0 - s.below_max)).log10(), s.grid_decades);
    let mut values = Vec::with_capacity(grid.len());
    for &g in &grid {
        values.push(eval(g, &mut evaluated)?);
    }
    let k = (0..grid.len()).min_by(|&a, &b| values[a].total_cmp(&values[b])).expect("grid is not empty");
    // Between the neighbours of the best point; above the last one, up to the next fixed
    // position (keeping the points below the range's top), so that the top is searched too.
    let top = (mu_hi * (1.0 - s.below_max)).ln();
    let a = grid[k.saturating_sub(1)];
    let b = if k + 1 < grid.len() { grid[k + 1] } else { grid[k] + s.grid_decades * std::f64::consts::LN_10 };
    for i in 1..=s.comb {
        let x = a + (b - a) * i as f64 / (s.comb + 1) as f64;
        if x < top {
            eval(x, &mut evaluated)?;
        }
    }
    let solves = evaluated.len() + 1;
    let mut curve: Vec<[f64; 3]> = evaluated.iter().filter_map(|e| e.norm.map(|n| [e.mu, e.bound, n])).collect();
    curve.sort_by(|a, b| a[0].total_cmp(&b[0]));
    // Of the verified evaluations within `norm_tie` of the smallest actual ||Lbar||, keep the one
    // whose gain tolerates the largest ell (the first of equals, in mu order).
    let smallest = evaluated.iter().filter_map(|e| e.norm).fold(f64::INFINITY, f64::min);
    let mut near: Vec<Evaluation> =
        evaluated.into_iter().filter(|e| e.norm.is_some_and(|n| n <= smallest * (1.0 + s.norm_tie))).collect();
    near.sort_by(|a, b| a.mu.total_cmp(&b.mu));
    let mut best: Option<(f64, Evaluation)> = None;
    for e in near {
        let l = e.solved.found.verified().and_then(gain_of).expect("a verified evaluation has a gain");
        let tolerated = gain_figures(lmi, l, settings.bounded_real_tol)?.ell_tolerated;
        if best.as_ref().is_none_or(|(t, _)| tolerated > *t) {
            best = Some((tolerated, e));
        }
    }
    let best = best.map(|(_, e)| e);
    let applied = best.and_then(|e| {
        let search = MuSearch { mu_max: mu_hi, mu: e.mu, bound: e.bound, curve, solves };
        e.solved.found.into_verified().map(|cert| MinGainResult::Applied(Box::new((cert, e.solved.route, search))))
    });
    Ok(applied.unwrap_or(MinGainResult::NotApplied(MinGainSkip::NoneVerified { solves })))
}
