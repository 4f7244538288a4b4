//! The route planner: which ways to an LMI's answer are tried, in which order. Every size and
//! form gate of the LMI stage is here (their values are [`PlanSettings`]); feasibility, the
//! Lipschitz margin, the other form's margin, the decay-rate trade-off and the given-gain check
//! all ask this planner.
//!
//! Each route lives in its own file under `lmi/margin/` (the Riccati route's certificate in
//! `lmi/riccati.rs`); docs/method.md §8 derives them, and benches/NOTES.md says what each one
//! buys in a user-visible figure.

use super::observer_lmi::ObserverLmi;
use super::settings::{LmiForm, PlanSettings};
use serde::Serialize;

/// A way to an LMI's answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Route {
    /// `phi` affine (no gamma block): the LMI does not depend on `ell` and is solved once.
    Affine,
    /// The H-infinity observer Riccati equation: a certificate without an SDP (a failure proves
    /// nothing, and the next route decides).
    Riccati,
    /// The paper's form reduced to `ker Cbar` (`N`, `P11`, `P21` eliminated) and decided by a
    /// bisection on the reduced Riccati equation's maximal solution, its certificate lifted from
    /// that solution (no SDP).
    ReducedRiccati,
    /// The SDP with `N` eliminated by the projection lemma, `N` rebuilt in closed form.
    ProjectedSdp,
    /// The SDP with `N` a variable (the paper's formulation).
    #[serde(rename = "sdp")]
    FullSdp,
}

impl Route {
    /// The kebab-case name used in JSON and reports (`method` of a margin).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Affine => "affine",
            Self::Riccati => "riccati",
            Self::ReducedRiccati => "reduced-riccati",
            Self::ProjectedSdp => "projected-sdp",
            Self::FullSdp => "sdp",
        }
    }
}

/// What the routes are for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// A verdict at one `gamma` (synthesis, the given-gain check, the unprotected gain).
    Feasibility,
    /// The design's own Lipschitz margin.
    Margin,
    /// The other form's margin, shown side by side.
    ComparisonMargin,
}

/// The routes to try, in order, and how the SDP routes run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Tried in order; the last one's answer is final.
    pub routes: Vec<Route>,
    /// Whether a margin SDP whose `gamma` is small is solved again with a rescaled objective
    /// (false for a large LMI, whose bracket is then marked a lower bound).
    pub resolve: bool,
    /// Whether an SDP route's margin gets the eps-floor probe (false for a large LMI).
    pub probe_floor: bool,
    /// Why the plan is empty, when it is.
    pub skipped: Option<Skipped>,
}

/// A margin that is not computed, and why.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Skipped {
    /// The LMI's dimension.
    pub dim: usize,
    /// The largest dimension computed for this purpose.
    pub max_dim: usize,
}

/// The plan for `lmi` and `purpose` under the size and form gates of `settings`.
pub fn plan(lmi: &ObserverLmi, purpose: Purpose, settings: &PlanSettings) -> Plan {
    let dim = lmi.dim();
    let resolve = dim <= settings.resolve_max_dim;
    let probe_floor = dim <= settings.floor_probe_max_dim;
    let riccati_first = dim > settings.riccati_above_dim;
    let mut routes = Vec::new();
    match purpose {
        Purpose::Feasibility => {
            if riccati_first && !lmi.is_discrete() {
                routes.push(Route::Riccati);
            }
            routes.push(Route::FullSdp);
        }
        Purpose::ComparisonMargin if dim > settings.other_form_max_dim => {
            return Plan {
                routes,
                resolve,
                probe_floor,
                skipped: Some(Skipped { dim, max_dim: settings.other_form_max_dim }),
            };
        }
        Purpose::Margin | Purpose::ComparisonMargin => {
            if lmi.r() == 0 {
                routes.push(Route::Affine);
                return Plan { routes, resolve, probe_floor, skipped: None };
            }
            // The Riccati and eliminated routes are continuous-time constructions: a discrete
            // LMI goes to the full SDP.
            if lmi.is_discrete() {
                routes.push(Route::FullSdp);
                return Plan { routes, resolve, probe_floor, skipped: None };
            }
            // The eliminated routes need a gain variable and a kernel of Cbar; the routes
            // themselves check the rank of Cbar.
            let projectable = lmi.has_gain_variable() && lmi.ny() < lmi.n();
            if projectable && lmi.form == LmiForm::Paper && dim <= settings.reduce_max_dim {
                routes.push(Route::ReducedRiccati);
            }
            if riccati_first {
                routes.push(Route::Riccati);
            }
            if projectable && dim <= settings.eliminate_max_dim {
                routes.push(Route::ProjectedSdp);
            }
            routes.push(Route::FullSdp);
        }
    }
    Plan { routes, resolve, probe_floor, skipped: None }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn lmi(n: usize, ny: usize, form: LmiForm, r: usize) -> ObserverLmi {
        ObserverLmi {
            form,
            time: crate::lmi::observer_lmi::Time::Continuous,
            a_tilde: Mat::zeros(n, n),
            c_bar: Mat::zeros(ny, n),
            e_out: (0..r).collect(),
            e_in: vec![0],
            decay_rate: 0.0,
            eps: 1e-6,
        }
    }

    #[test]
    fn the_gates_pick_the_routes_by_size_and_form() {
        let s = PlanSettings::default();
        let routes = |l: &ObserverLmi, p: Purpose| plan(l, p, &s).routes;
        use Route::*;
        // The reference design's paper form (14 x 14) and structured form (8 x 8).
        assert_eq!(routes(&lmi(7, 2, LmiForm::Paper, 7), Purpose::Margin), [ReducedRiccati, ProjectedSdp, FullSdp]);
        assert_eq!(routes(&lmi(7, 2, LmiForm::Structured, 1), Purpose::Margin), [ProjectedSdp, FullSdp]);
        // 40 x 40: above the Riccati gate and too large to eliminate N; the paper's form reduced.
        assert_eq!(routes(&lmi(20, 2, LmiForm::Paper, 20), Purpose::Margin), [ReducedRiccati, Riccati, FullSdp]);
        assert_eq!(routes(&lmi(23, 2, LmiForm::Structured, 1), Purpose::Margin), [ProjectedSdp, FullSdp]);
        assert_eq!(routes(&lmi(39, 2, LmiForm::Structured, 1), Purpose::Margin), [Riccati, FullSdp]);
        // Above 64 x 64 no re-solve, and the Riccati route first.
        let big = lmi(67, 2, LmiForm::Structured, 1);
        assert_eq!(routes(&big, Purpose::Margin), [Riccati, FullSdp]);
        assert!(!plan(&big, Purpose::Margin, &s).resolve);
        assert_eq!(routes(&big, Purpose::Feasibility), [Riccati, FullSdp]);
        assert_eq!(routes(&lmi(7, 2, LmiForm::Structured, 1), Purpose::Feasibility), [FullSdp]);
        // The comparison margin stops at its own gate and says why.
        let p = plan(&lmi(35, 2, LmiForm::Paper, 35), Purpose::ComparisonMargin, &s);
        assert!(p.routes.is_empty() && p.skipped == Some(Skipped { dim: 70, max_dim: 64 }));
        // An affine phi (no gamma block), and a given gain (no N, nothing to eliminate).
        assert_eq!(routes(&lmi(7, 2, LmiForm::Structured, 0), Purpose::Margin), [Affine]);
        assert_eq!(routes(&lmi(7, 0, LmiForm::Paper, 7), Purpose::Margin), [FullSdp]);
    }
}
