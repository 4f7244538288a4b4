//! Driver: the beta search, `S = diag(1, .., 1/beta, .., 1)` chosen on a log scale for the best
//! Lipschitz margin `ell_max(beta) / ell(beta)`, both recomputed for every beta (scaling changes
//! `Abar`, `Cbar` and `ell`). A coarse log grid, then argmin's Brent on `log beta` around the
//! best grid point. `delta_jw(beta)` is reported beside it as the screening indicator.
//!
//! The choice is made stable against rounding (docs/method.md §4, "A choice that rounding does not move"): only points whose margin
//! bracket is resolved (verified end within `resolved_ratio` of the estimate) are eligible, and
//! among them the smallest grid beta whose margin is within `choice_tol` of the best; the
//! refinement's best point is chosen only when no grid point comes that close.

use crate::analysis::AnalysisError;
use crate::attractor::AttractorBox;
use crate::design::{Design, LmiSettings, ScalingMode};
use crate::lipschitz::{LipschitzSettings, lipschitz_bound};
use crate::lmi::{ObserverLmi, lipschitz_margin};
use crate::numerics::optimize::brent_minimize;
use crate::scaling::{Scaling, scale_mask};
use crate::system::{ExtendedSystem, MaskModel};
use crate::unobservability::{Method, delta_jw};
use serde::Serialize;
use std::time::Instant;

/// The beta search's settings: the LMI's and the Lipschitz bound's, and its own tolerances.
#[derive(Clone, Debug, PartialEq)]
pub struct BetaSearchSettings {
    /// The LMI stage's settings (the design's).
    pub lmi: LmiSettings,
    /// The Lipschitz bound's settings at each beta.
    pub lipschitz: LipschitzSettings,
    /// Width of the `delta_jw` bracket reported beside each point (default 1e-6).
    pub delta_tol: f64,
    /// Tolerance of the Brent refinement on `ln beta` (default 1e-3).
    pub brent_tol: f64,
    /// Steps of the Brent refinement (default 20).
    pub brent_steps: u64,
    /// A point is eligible for the choice when its verified margin is at least this fraction of
    /// its estimate (default 0.99, the margin routes' `accept_ratio`). A looser bracket's
    /// verified end depends on which certificate passed, and moves with rounding (measured on
    /// sprott-f-dcmotor: 178 to 505 under few-ulp changes of the design's matrices).
    pub resolved_ratio: f64,
    /// The smallest grid beta whose margin is within this fraction of the best eligible margin
    /// is chosen (default 0.02: the margins of a plateau differ by up to 1 % from beta to beta).
    pub choice_tol: f64,
}

impl BetaSearchSettings {
    /// The defaults around the design's LMI settings.
    pub fn new(lmi: &LmiSettings) -> Self {
        Self {
            lmi: lmi.clone(),
            lipschitz: LipschitzSettings::default(),
            delta_tol: 1e-6,
            brent_tol: 1e-3,
            brent_steps: 20,
            resolved_ratio: 0.99,
            choice_tol: 0.02,
        }
    }
}

/// One point of the search curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BetaPoint {
    /// The scaling factor.
    pub beta: f64,
    /// Certified `ell` in the scaled coordinates.
    pub ell: f64,
    /// Verified margin `ell_max_verified / ell` of the design's LMI form.
    pub margin: f64,
    /// The solver's estimate `ell_max_estimate / ell`.
    pub margin_estimate: f64,
    /// Whether the margin is a lower bound only (gamma at its eps floor).
    pub limited_by_eps: bool,
    /// Whether the bracket is resolved (verified end within `resolved_ratio` of the estimate),
    /// which makes the point eligible for the choice.
    pub resolved: bool,
    /// Whether the point is on the search's log grid (else the refinement's).
    pub on_grid: bool,
    /// Certified lower bound on `delta_jw` of the scaled pair.
    pub delta_lower: f64,
    /// Attained `delta_jw` of the scaled pair.
    pub delta_upper: f64,
}

/// The search result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BetaSearch {
    /// 0-based coordinate divided by beta.
    pub coordinate: usize,
    /// Scaling mode.
    pub mode: ScalingMode,
    /// Every point evaluated, sorted by beta.
    pub points: Vec<BetaPoint>,
    /// The chosen beta: the smallest grid beta whose resolved margin is within `choice_tol` of
    /// the best resolved margin (the refinement's best when no grid point is).
    pub beta: f64,
    /// Its margin.
    pub margin: f64,
    /// The best resolved margin found (the chosen one when it is set by the eps floor); the chosen
    /// margin is within `choice_tol` of it.
    pub best_margin: f64,
    /// The beta of `best_margin`.
    pub best_beta: f64,
    /// The tolerance of the choice (`BetaSearchSettings::choice_tol`).
    pub choice_tol: f64,
    /// The eligibility ratio (`BetaSearchSettings::resolved_ratio`).
    pub resolved_ratio: f64,
    /// Points whose bracket was not resolved (not eligible).
    pub unresolved: usize,
    /// The largest verified margin among them (0 if none): a certified figure, but not a
    /// reproducible one.
    pub unresolved_best: f64,
    /// Whether the chosen beta is the best resolved margin and an end of the search range (the
    /// margin may go on growing beyond it).
    pub at_range_end: bool,
    /// Wall time (s).
    pub seconds: f64,
}

/// Evaluates the margin and `delta_jw` at one beta.
pub fn beta_point(
    design: &Design,
    bx: &AttractorBox,
    coordinate: usize,
    beta: f64,
    mode: ScalingMode,
    settings: &BetaSearchSettings,
) -> Result<BetaPoint, AnalysisError> {
    let lmi = &settings.lmi;
    let base = MaskModel::from_mask(&design.mask);
    let sc = Scaling::beta(base.nxi(), coordinate, beta, mode);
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
    })
}

/// Searches beta in `[beta_min, beta_max]` with `points` grid points, then refines.
#[allow(clippy::too_many_arguments)]
pub fn beta_search(
    design: &Design,
    bx: &AttractorBox,
    coordinate: usize,
    beta_min: f64,
    beta_max: f64,
    points: usize,
    mode: ScalingMode,
    settings: &BetaSearchSettings,
    mut progress: impl FnMut(usize, usize),
) -> Result<BetaSearch, AnalysisError> {
    let started = Instant::now();
    let (lo, hi) = (beta_min.ln(), beta_max.ln());
    let mut pts = Vec::with_capacity(points + 20);
    for k in 0..points {
        let b = (lo + (hi - lo) * k as f64 / (points - 1) as f64).exp();
        let mut p = beta_point(design, bx, coordinate, b, mode, settings)?;
        p.on_grid = true;
        pts.push(p);
        progress(k + 1, points);
    }
    let best_k = (0..pts.len())
        .max_by(|&a, &b| score(&pts[a]).total_cmp(&score(&pts[b])).then(b.cmp(&a)))
        .expect("at least 3 grid points");
    // Refine between the neighbours unless the margin is saturated at the eps floor.
    if !pts[best_k].limited_by_eps && score(&pts[best_k]) > 0.0 {
        let a = pts[best_k.saturating_sub(1)].beta.ln();
        let b = pts[(best_k + 1).min(pts.len() - 1)].beta.ln();
        let mut extra = Vec::new();
        let mut failure: Option<AnalysisError> = None;
        let _ = brent_minimize(
            |lb| match beta_point(design, bx, coordinate, lb.exp(), mode, settings) {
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
    let choice = choose(&pts, settings.choice_tol);
    let (chosen, best) = (choice.chosen.clone(), choice.best.clone());
    let unresolved: Vec<f64> = pts.iter().filter(|p| !p.resolved).map(|p| p.margin).collect();
    let at_end = chosen.beta == pts[0].beta || chosen.beta == pts[pts.len() - 1].beta;
    let at_range_end = at_end && chosen.beta == best.beta && !chosen.limited_by_eps;
    Ok(BetaSearch {
        coordinate,
        mode,
        beta: chosen.beta,
        margin: chosen.margin,
        best_margin: best.margin,
        best_beta: best.beta,
        choice_tol: settings.choice_tol,
        resolved_ratio: settings.resolved_ratio,
        unresolved: unresolved.len(),
        unresolved_best: unresolved.into_iter().fold(0.0, f64::max),
        at_range_end,
        points: pts,
        seconds: started.elapsed().as_secs_f64(),
    })
}

impl BetaSearch {
    /// How the choice was made and how stable its margin is, in one sentence for the text
    /// output and the report.
    pub fn choice_note(&self) -> String {
        let chosen = self.points.iter().find(|p| p.beta == self.beta);
        let mut s = if chosen.is_some_and(|p| p.limited_by_eps) {
            format!(
                "at beta = {} the margin is already set by the LMI's strictness floor eps (a certified lower bound that moves with rounding and does not tell betas apart), so this smallest such grid beta is chosen",
                crate::text::num(self.beta)
            )
        } else if self.beta == self.best_beta {
            "the best resolved margin".to_string()
        } else {
            format!(
                "the smallest grid beta within {:.0} % of the best resolved margin {} (at beta = {}), a choice that rounding-level changes do not move",
                100.0 * self.choice_tol,
                crate::text::num(self.best_margin),
                crate::text::num(self.best_beta)
            )
        };
        if self.unresolved > 0 {
            s.push_str(&format!(
                "; {} point(s) with a loose bracket (verified below {:.0} % of the estimate, up to {} verified) were not eligible",
                self.unresolved,
                100.0 * self.resolved_ratio,
                crate::text::num(self.unresolved_best)
            ));
        }
        if self.at_range_end {
            s.push_str("; the chosen beta is an end of the search range, where the margin may go on growing");
        }
        s
    }
}

/// The search's score of a point: its margin when resolved and not set by the eps floor
/// (infinite as `f64::MAX`), else 0.
fn score(p: &BetaPoint) -> f64 {
    match p.resolved && !p.limited_by_eps {
        false => 0.0,
        true if p.margin.is_finite() => p.margin,
        true => f64::MAX,
    }
}

/// The chosen point and the best one.
struct Choice<'a> {
    chosen: &'a BetaPoint,
    best: &'a BetaPoint,
}

/// The choice rule over `pts` (sorted by beta, not empty). The best point by [`score`] (the
/// smallest beta among equal scores), then the smallest grid point within `tol` of it, else the
/// best itself. A margin set by the eps floor is a lower bound that does not tell betas apart:
/// when one on the grid is feasible (at least 1) and within `tol` of the best score, the
/// smallest such beta is chosen. With no such point and no resolved one, the best verified
/// margin.
fn choose(pts: &[BetaPoint], tol: f64) -> Choice<'_> {
    let by = |f: &dyn Fn(&BetaPoint) -> f64| {
        pts.iter().enumerate().max_by(|(ia, a), (ib, b)| f(a).total_cmp(&f(b)).then(ib.cmp(ia))).map(|(_, p)| p)
    };
    let resolved = pts.iter().any(|p| score(p) > 0.0);
    let best =
        if resolved { by(&score) } else { by(&|p: &BetaPoint| p.margin.min(f64::MAX)) }.expect("points is not empty");
    let floor = (1.0 - tol) * if resolved { score(best) } else { 0.0 };
    let at_floor = pts.iter().find(|p| p.on_grid && p.limited_by_eps && p.margin >= floor.max(1.0));
    if let Some(p) = at_floor {
        return Choice { chosen: p, best: p };
    }
    let chosen = pts.iter().find(|p| p.on_grid && score(p) > 0.0 && score(p) >= floor).unwrap_or(best);
    Choice { chosen, best }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point with the fields the choice reads.
    fn pt(beta: f64, margin: f64, estimate: f64, limited: bool, on_grid: bool) -> BetaPoint {
        BetaPoint {
            beta,
            ell: 1.0,
            margin,
            margin_estimate: estimate,
            limited_by_eps: limited,
            resolved: margin >= 0.99 * estimate,
            on_grid,
            delta_lower: 0.0,
            delta_upper: 0.0,
        }
    }

    #[test]
    fn a_plateau_gives_its_smallest_grid_beta_and_a_loose_spike_is_not_eligible() {
        // 170 is within 2 % of the best resolved 172; the spike (216 of an estimate 400) is not
        // resolved, so it neither wins nor sets the best.
        let pts = [
            pt(1.0, 10.0, 10.0, false, true),
            pt(2.0, 170.0, 170.0, false, true),
            pt(3.0, 216.0, 400.0, false, true),
            pt(4.0, 172.0, 172.0, false, true),
        ];
        let c = choose(&pts, 0.02);
        assert_eq!((c.chosen.beta, c.best.beta), (2.0, 4.0));
        // With a 1 % tolerance 170 is out (172 * 0.99 = 170.28): the best itself.
        assert_eq!(choose(&pts, 0.01).chosen.beta, 4.0);
    }

    #[test]
    fn a_floor_set_margin_gives_the_smallest_feasible_grid_beta_at_the_floor() {
        let pts = [
            pt(1.0, 0.5, 0.5, true, true),
            pt(2.0, 80.0, 160.0, true, true),
            pt(3.0, 505.0, 505.0, true, true),
            pt(4.0, 171.0, 171.0, true, true),
        ];
        // beta = 1 is at the floor too, but infeasible (0.5 < 1).
        assert_eq!(choose(&pts, 0.02).chosen.beta, 2.0);
        // A resolved margin above every floor-set one wins over them.
        let mut more = pts.to_vec();
        more.push(pt(5.0, 600.0, 600.0, false, true));
        assert_eq!(choose(&more, 0.02).chosen.beta, 5.0);
    }

    #[test]
    fn a_refined_peak_is_chosen_only_when_no_grid_point_comes_within_tolerance() {
        let mut pts =
            vec![pt(1.0, 1.0, 1.0, false, true), pt(2.0, 5.0, 5.0, false, true), pt(3.0, 1.0, 1.0, false, true)];
        pts.insert(2, pt(2.1, 6.0, 6.0, false, false));
        assert_eq!(choose(&pts, 0.02).chosen.beta, 2.1);
        // 5.0 is within 20 % of 6.0: the grid point.
        assert_eq!(choose(&pts, 0.2).chosen.beta, 2.0);
    }

    #[test]
    fn with_no_resolved_point_the_largest_verified_margin_is_chosen() {
        let pts = [pt(1.0, 3.0, 9.0, false, true), pt(2.0, 4.0, 9.0, false, true), pt(3.0, 2.0, 9.0, false, true)];
        let c = choose(&pts, 0.02);
        assert_eq!((c.chosen.beta, c.best.beta), (2.0, 2.0));
    }
}
