//! One line of the scaling search: one coordinate's beta on a log grid (in parallel), refined
//! with Brent on `log beta`, chosen by the objective's rule.

use super::choice::{choose, choose_gain, score};
use super::point::{BetaPoint, BetaSearch, BetaSearchSettings};
use crate::analysis::AnalysisError;
use crate::attractor::AttractorBox;
use crate::design::{Design, SearchObjective, SearchSpec};
use crate::lipschitz::lipschitz_bound;
use crate::lmi::{ObserverLmi, design_gain, lipschitz_margin};
use crate::numerics::optimize::brent_minimize;
use crate::scaling::{Scaling, scale_mask};
use crate::system::{ExtendedSystem, MaskModel};
use crate::unobservability::{Method, delta_jw};
use std::time::Instant;

/// Evaluates the margin and `delta_jw` (and, for the gain objective at a point that reaches the
/// target margin, the exported `||L||`) at the scaling `S = diag(s)`; `beta` is the value the
/// point is recorded under.
pub fn scaling_point(
    design: &Design,
    bx: &AttractorBox,
    s: &[f64],
    beta: f64,
    spec: &SearchSpec,
    settings: &BetaSearchSettings,
) -> Result<BetaPoint, AnalysisError> {
    let lmi = &settings.lmi;
    let base = MaskModel::from_mask(&design.mask);
    let sc = Scaling { s: s.to_vec(), mode: spec.mode, beta: None, coordinate: None };
    let mask = scale_mask(&base, &sc);
    let sigma: Vec<f64> = bx.sigma.iter().zip(&sc.s).map(|(a, b)| a * b).collect();
    let ell = lipschitz_bound(&mask.phi, &sigma, &[], &settings.lipschitz)?.upper;
    let sys = ExtendedSystem::new(&design.plant, &mask);
    let mut obs = ObserverLmi::new(&sys, &mask.phi, lmi.form, lmi.decay_rate, lmi.eps);
    if ell == 0.0 {
        obs.e_out.clear();
    }
    let m = lipschitz_margin(&obs, ell, lmi)?;
    let d = delta_jw(sys.a_bar.as_ref(), sys.c_bar.as_ref(), settings.delta_tol, Method::Hamiltonian)?;
    let resolved = m.margin == f64::INFINITY || m.margin >= settings.resolved_ratio * m.margin_estimate;
    let gain_norm = match spec.objective {
        SearchObjective::Gain { target_margin } if m.margin >= target_margin => {
            design_gain(&obs, ell, lmi)?.map(|g| g.norm)
        }
        _ => None,
    };
    Ok(BetaPoint {
        beta,
        ell,
        margin: m.margin,
        margin_estimate: m.margin_estimate,
        limited_by_eps: m.limited_by_eps,
        resolved,
        on_grid: false,
        delta_lower: d.lower,
        delta_upper: d.upper,
        gain_norm,
    })
}

/// The diagonal `base` with coordinate `c` set to `1 / beta`.
pub(super) fn with_beta(base: &[f64], c: usize, beta: f64) -> Vec<f64> {
    let mut s = base.to_vec();
    s[c] = 1.0 / beta;
    s
}

/// Evaluates the margin and `delta_jw` at `S = diag(1, .., 1/beta at coordinate, .., 1)`.
pub fn beta_point(
    design: &Design,
    bx: &AttractorBox,
    coordinate: usize,
    beta: f64,
    spec: &SearchSpec,
    settings: &BetaSearchSettings,
) -> Result<BetaPoint, AnalysisError> {
    let base = vec![1.0; design.mask.nxi()];
    scaling_point(design, bx, &with_beta(&base, coordinate, beta), beta, spec, settings)
}

/// Searches `s[coordinate] = 1 / beta` for beta in `[spec.beta_min, spec.beta_max]` with
/// `spec.points` grid points, the other entries of `base` held, then refines (the margin
/// objective, or the gain objective when no grid point reaches its target). `progress` is called
/// once per grid point.
pub fn beta_search(
    design: &Design,
    bx: &AttractorBox,
    spec: &SearchSpec,
    base: &[f64],
    coordinate: usize,
    settings: &BetaSearchSettings,
    mut progress: impl FnMut(),
) -> Result<BetaSearch, AnalysisError> {
    let started = Instant::now();
    let (lo, hi, points) = (spec.beta_min.ln(), spec.beta_max.ln(), spec.points);
    let at = |b: f64| scaling_point(design, bx, &with_beta(base, coordinate, b), b, spec, settings);
    let grid: Vec<f64> = (0..points).map(|k| (lo + (hi - lo) * k as f64 / (points - 1) as f64).exp()).collect();
    let mut pts = Vec::with_capacity(points + 20);
    for p in crate::parallel::map_ordered(&grid, settings.threads, |&b| at(b), |_| progress()) {
        pts.push(BetaPoint { on_grid: true, ..p? });
    }
    let best_k = (0..pts.len())
        .max_by(|&a, &b| score(&pts[a]).total_cmp(&score(&pts[b])).then(b.cmp(&a)))
        .expect("at least 3 grid points");
    let gain_found = pts.iter().any(|p| p.gain_norm.is_some());
    // Refine the margin between the neighbours unless it is saturated at the eps floor or the
    // gain objective already has its candidates.
    if !gain_found && !pts[best_k].limited_by_eps && score(&pts[best_k]) > 0.0 {
        let a = pts[best_k.saturating_sub(1)].beta.ln();
        let b = pts[(best_k + 1).min(pts.len() - 1)].beta.ln();
        let mut extra = Vec::new();
        let mut failure: Option<AnalysisError> = None;
        let _ = brent_minimize(
            |lb| match at(lb.exp()) {
                Ok(p) => {
                    let v = -score(&p);
                    extra.push(p);
                    Ok(v)
                }
                Err(e) => {
                    let msg = e.to_string();
                    failure = Some(e);
                    Err(msg)
                }
            },
            a,
            b,
            settings.brent_tol,
            settings.brent_steps,
        );
        if let Some(e) = failure {
            return Err(e);
        }
        pts.extend(extra);
    }
    pts.sort_by(|a, b| a.beta.total_cmp(&b.beta).then(b.on_grid.cmp(&a.on_grid)));
    pts.dedup_by(|a, b| a.beta == b.beta);
    let by_gain = match spec.objective {
        SearchObjective::Gain { .. } => choose_gain(&pts, settings.choice_tol),
        SearchObjective::Margin => None,
    };
    let target_unmet = matches!(spec.objective, SearchObjective::Gain { .. }) && by_gain.is_none();
    let choice = by_gain.unwrap_or_else(|| choose(&pts, settings.choice_tol));
    let (chosen, best) = (choice.chosen.clone(), choice.best.clone());
    let unresolved: Vec<f64> = pts.iter().filter(|p| !p.resolved).map(|p| p.margin).collect();
    let at_end = chosen.beta == pts[0].beta || chosen.beta == pts[pts.len() - 1].beta;
    let at_range_end = at_end && chosen.beta == best.beta && !chosen.limited_by_eps;
    Ok(BetaSearch {
        coordinate,
        mode: spec.mode,
        objective: spec.objective,
        s: with_beta(base, coordinate, chosen.beta),
        beta: chosen.beta,
        margin: chosen.margin,
        gain_norm: chosen.gain_norm,
        target_unmet,
        best_margin: best.margin,
        best_beta: best.beta,
        best_gain_norm: best.gain_norm,
        choice_tol: settings.choice_tol,
        resolved_ratio: settings.resolved_ratio,
        unresolved: unresolved.len(),
        unresolved_best: unresolved.into_iter().fold(0.0, f64::max),
        at_range_end,
        points: pts,
        seconds: started.elapsed().as_secs_f64(),
    })
}
