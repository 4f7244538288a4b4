//! The "min-gain" objective: minimise `t` subject to the LMI, `||N||_2 <= t` and `P >= mu I`,
//! so that `||Lbar|| = ||P^-1 N|| <= t / mu`; the scalar `mu` is searched in 1-D with argmin's
//! Brent method on `log mu` between 0 and the largest feasible `mu`.

use super::observer_lmi::{Gamma, ObserverLmi, norm_bound, p_minus};
use super::sdp::SdpProblem;
use super::solve::{LmiStatus, SolveOutcome, solve_lmi_with};
use crate::numerics::linalg::NoConvergence;
use crate::numerics::optimize::brent_minimize;
use clarabel::solver::SolverStatus;
use serde::Serialize;

/// Points of the coarse log grid over mu.
const GRID: usize = 7;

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

/// The largest `mu` with `P >= (eps + mu) I` and the LMI feasible; `None` if that SDP fails.
fn mu_max(lmi: &ObserverLmi, gamma: f64) -> Option<f64> {
    let mut prob = SdpProblem::new();
    let vars = lmi.add_to(&mut prob, Gamma::Fixed(gamma));
    let mu = prob.scalar();
    prob.at_least(mu, 0.0);
    prob.psd(&p_minus(&vars.p, lmi.eps, Some(mu)));
    prob.minimize_var(mu, -1.0);
    let sol = prob.solve(SdpProblem::default_settings());
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved if sol.x[mu].is_finite() && sol.x[mu] > 0.0 => {
            Some(sol.x[mu])
        }
        _ => None,
    }
}

/// Solves the min-gain problem at one `mu`: returns the outcome and the bound `t / (eps + mu)`.
fn at_mu(lmi: &ObserverLmi, gamma: f64, mu: f64) -> Result<(SolveOutcome, f64), NoConvergence> {
    let mut t_var = None;
    let (out, sol, _) = solve_lmi_with(lmi, gamma, SdpProblem::fast_settings(), |prob, vars| {
        let t = prob.scalar();
        let nv = vars.n.as_ref().expect("min-gain needs N");
        prob.psd(&norm_bound(nv, lmi.n(), lmi.ny(), t));
        prob.psd(&p_minus(&vars.p, lmi.eps + mu, None));
        prob.minimize_var(t, 1.0);
        t_var = Some(t);
    })?;
    let t = t_var.map_or(f64::NAN, |t| sol.x.get(t).copied().unwrap_or(f64::NAN));
    Ok((out, t / (lmi.eps + mu)))
}

/// Minimum-gain synthesis at `gamma`. Falls back to `None` for the search (and the caller to a
/// plain feasibility solve) when no positive `mu_max` exists.
pub fn min_gain(lmi: &ObserverLmi, gamma: f64) -> Result<Option<(SolveOutcome, MuSearch)>, NoConvergence> {
    let Some(mu_hi) = mu_max(lmi, gamma) else { return Ok(None) };
    let mut evaluated: Vec<(f64, f64, SolveOutcome)> = Vec::new();
    // ln(t / mu) at one mu, recording the evaluation; infeasible points count as +huge.
    let eval = |log_mu: f64, evaluated: &mut Vec<(f64, f64, SolveOutcome)>| -> Result<f64, NoConvergence> {
        let mu = log_mu.exp();
        let (out, bound) = at_mu(lmi, gamma, mu)?;
        let value = if out.status == LmiStatus::Feasible && bound.is_finite() { bound.ln() } else { f64::MAX.ln() };
        evaluated.push((mu, bound, out));
        Ok(value)
    };
    // A coarse log grid over the whole feasible range, then Brent between the neighbours of
    // the best grid point.
    let (lo, hi) = ((mu_hi * 1e-9).ln(), (mu_hi * (1.0 - 1e-3)).ln());
    let grid: Vec<f64> = (0..GRID).map(|k| lo + (hi - lo) * k as f64 / (GRID - 1) as f64).collect();
    let mut values = Vec::with_capacity(GRID);
    for &g in &grid {
        values.push(eval(g, &mut evaluated)?);
    }
    let k = (0..GRID).min_by(|&a, &b| values[a].total_cmp(&values[b])).expect("grid is not empty");
    let (a, b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(GRID - 1)]);
    let mut failure = None;
    let _ = brent_minimize(
        |log_mu| {
            eval(log_mu, &mut evaluated).map_err(|e| {
                failure = Some(e.clone());
                e.to_string()
            })
        },
        a,
        b,
        2e-2,
        12,
    );
    if let Some(e) = failure {
        return Err(e);
    }
    let solves = evaluated.len() + 1;
    let mut curve: Vec<[f64; 3]> =
        evaluated.iter().filter_map(|(mu, b, o)| o.gain.as_ref().map(|g| [*mu, *b, g.norm])).collect();
    curve.sort_by(|a, b| a[0].total_cmp(&b[0]));
    // Keep the verified evaluation with the smallest actual ||Lbar||.
    let best =
        evaluated.into_iter().filter(|(_, _, o)| o.status == LmiStatus::Feasible && o.gain.is_some()).min_by(|a, b| {
            let na = a.2.gain.as_ref().map_or(f64::INFINITY, |g| g.norm);
            let nb = b.2.gain.as_ref().map_or(f64::INFINITY, |g| g.norm);
            na.total_cmp(&nb)
        });
    Ok(best.map(|(mu, bound, out)| (out, MuSearch { mu_max: mu_hi, mu, bound, curve, solves })))
}
