//! Driver: the beta search, `S = diag(1, .., 1/beta, .., 1)` chosen on a log scale for the best
//! Lipschitz margin `ell_max(beta) / ell(beta)`, both recomputed for every beta (scaling changes
//! `Abar`, `Cbar` and `ell`). A coarse log grid, then argmin's Brent on `log beta` around the
//! best grid point. `delta_jw(beta)` is reported beside it as the screening indicator.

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
    /// The chosen beta (best verified margin; the smallest beta among equal margins).
    pub beta: f64,
    /// Its margin.
    pub margin: f64,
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
    Ok(BetaPoint {
        beta,
        ell,
        margin: m.margin,
        margin_estimate: m.margin_estimate,
        limited_by_eps: m.limited_by_eps,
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
        pts.push(beta_point(design, bx, coordinate, b, mode, settings)?);
        progress(k + 1, points);
    }
    let score = |p: &BetaPoint| if p.margin.is_finite() { p.margin } else { f64::MAX };
    let best_k = (0..pts.len())
        .max_by(|&a, &b| score(&pts[a]).total_cmp(&score(&pts[b])).then(b.cmp(&a)))
        .expect("at least 3 grid points");
    // Refine between the neighbours unless the margin is saturated at the eps floor.
    if !pts[best_k].limited_by_eps && pts[best_k].margin > 0.0 {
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
    pts.sort_by(|a, b| a.beta.total_cmp(&b.beta));
    pts.dedup_by(|a, b| a.beta == b.beta);
    let best = pts
        .iter()
        .enumerate()
        .max_by(|(ia, a), (ib, b)| score(a).total_cmp(&score(b)).then(ib.cmp(ia)))
        .map(|(_, p)| p.clone())
        .expect("points is not empty");
    Ok(BetaSearch {
        coordinate,
        mode,
        points: pts,
        beta: best.beta,
        margin: best.margin,
        seconds: started.elapsed().as_secs_f64(),
    })
}
