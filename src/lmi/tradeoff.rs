//! The decay-rate trade-off: for several certified decay rates alpha, the Lipschitz margin,
//! the smallest gain (min-gain objective) and the slowest observer pole, side by side.

use super::feasibility::sdp;
use super::margin::lipschitz_margin;
use super::min_gain::{MinGainResult, min_gain};
use super::observer_lmi::ObserverLmi;
use super::plan::{Purpose, Route, plan};
use super::riccati::riccati_certificate;
use super::settings::LmiSettings;
use super::solve::{Found, LmiStatus};
use super::verdict::{gain_figures, gain_of};
use crate::analysis::CoordinateAnalysis;
use crate::numerics::linalg::NoConvergence;
use serde::Serialize;

/// One row of the trade-off.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TradeoffRow {
    /// Certified decay rate.
    pub alpha: f64,
    /// Verdict of the min-gain synthesis at the design's ell.
    pub status: LmiStatus,
    /// Verified Lipschitz margin at this alpha.
    pub margin: f64,
    /// `||Lbar||_2` of the min-gain solution (or of the Riccati route's gain, see `by_riccati`).
    pub gain_norm: Option<f64>,
    /// Slowest observer pole of that solution.
    pub slowest_pole: Option<f64>,
    /// True when the gain is the Riccati route's central gain, not the min-gain solution (the
    /// planner puts the Riccati route first for this LMI's size).
    pub by_riccati: bool,
}

/// The default decay rates of the trade-off table.
pub const DEFAULT_ALPHAS: [f64; 5] = [0.0, 0.05, 0.1, 0.2, 0.4];

/// One row of the trade-off.
fn row(coords: &CoordinateAnalysis, settings: &LmiSettings, alpha: f64) -> Result<TradeoffRow, NoConvergence> {
    let ell = coords.lipschitz.upper;
    let gamma = ell.powi(-2);
    let mut lmi = ObserverLmi::new(&coords.system, &coords.mask.phi, settings.form, alpha, settings.eps);
    if ell == 0.0 {
        lmi.e_out.clear();
    }
    let margin = lipschitz_margin(&lmi, ell, settings)?.margin;
    // Where the planner puts the Riccati route first, a min-gain search is a dozen SDPs of
    // seconds each: the row shows the Riccati route's central gain instead (and says so).
    let riccati = match plan(&lmi, Purpose::Feasibility, &settings.plan).routes.first() {
        Some(Route::Riccati) => riccati_certificate(&lmi, gamma, &settings.riccati),
        _ => None,
    };
    let by_riccati = riccati.is_some();
    let found = match riccati {
        Some((cert, _)) => Found::Certificate(cert),
        None => match min_gain(&lmi, gamma, settings)? {
            MinGainResult::Applied(found) => Found::Certificate(found.0),
            MinGainResult::NotApplied(_) => sdp(&lmi, gamma, settings)?.found,
        },
    };
    let gain = match found.verified().and_then(gain_of) {
        Some(l) => Some(gain_figures(&lmi, l, settings.bounded_real_tol)?),
        None => None,
    };
    Ok(TradeoffRow {
        alpha,
        status: found.status(),
        margin,
        gain_norm: gain.as_ref().map(|g| g.norm),
        slowest_pole: gain.as_ref().map(|g| g.slowest_pole),
        by_riccati,
    })
}

/// Computes the trade-off in the design's form for each alpha, the rows in parallel over the
/// available cores (each row is an independent set of SDPs).
pub fn decay_tradeoff(
    coords: &CoordinateAnalysis,
    settings: &LmiSettings,
    alphas: &[f64],
) -> Result<Vec<TradeoffRow>, NoConvergence> {
    let threads = crate::parallel::available_threads();
    crate::parallel::map_ordered(alphas, threads, |&a| row(coords, settings, a), |_| ()).into_iter().collect()
}
