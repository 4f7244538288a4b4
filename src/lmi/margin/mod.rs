//! The Lipschitz margin: the largest `ell` a design (or a given gain) tolerates, as a bracket
//! `[verified, estimate]` (docs/method.md §2, §8).
//!
//! One driver over the routes the planner gives ([`crate::lmi::plan`]): each route, in its own
//! file here, returns a [`Candidate`] (a bracket with its certificate and evidence); the first
//! that [`accepted`] says stands alone is the margin, and otherwise the candidate that verifies
//! the most after the last route (the full SDP, which always answers). One constructor
//! ([`Margin::from_candidate`]) builds every margin. The LMI is linear in `gamma = ell^-2`, so
//! each SDP route minimises `gamma`; its infimum is approached only as the gain grows without
//! bound, so the verified end comes from a certificate at a slightly larger `gamma`, checked by
//! the same independent [`crate::lmi::certificate::verify`] as everything else.

mod affine;
mod candidate;
mod full;
mod minimize;
mod projected;
mod reduced;
mod riccati;

pub use candidate::{Candidate, CertificateOrigin};

use super::certificate::Verified;
use super::feasibility::SolveRoute;
use super::observer_lmi::ObserverLmi;
use super::plan::{Plan, Route};
use super::settings::{LmiForm, LmiSettings};
use crate::numerics::linalg::NoConvergence;
use serde::Serialize;

/// The margin bracket and its evidence.
#[derive(Clone, Debug, Serialize)]
pub struct Margin {
    /// Form of the LMI.
    pub form: LmiForm,
    /// The design's `ell` (certified upper bound on the Lipschitz constant).
    pub ell: f64,
    /// The route's `gamma_min` (NaN when it gave none; by the Riccati route: `eps` at the floor,
    /// or the squared lower bound of a given gain's bounded-real norm).
    pub gamma_min: f64,
    /// The estimate of `ell_max` (not verified), at least the verified end.
    pub ell_max_estimate: f64,
    /// The largest `ell` with a certificate that passed the independent check (0 if none).
    pub ell_max_verified: f64,
    /// `ell_max_verified / ell`: the design's figure of merit (> 1: feasible with room).
    pub margin: f64,
    /// `ell_max_estimate / ell`.
    pub margin_estimate: f64,
    /// True when the bracket is a lower bound only: `gamma_min` sits at the floor `eps` that
    /// `-gamma I <= -eps I` imposes, or it was too small for the solver's tolerance and the LMI
    /// too large to solve again. The true `ell_max` may be larger (even unbounded).
    pub limited_by_eps: bool,
    /// The route that gave the bracket.
    pub route: Route,
    /// Where the certificate behind `ell_max_verified` came from.
    pub certificate_origin: CertificateOrigin,
    /// The route's solver report, or the Riccati route's evidence (then no SDP was solved).
    pub evidence: SolveRoute,
    /// The certificate behind `ell_max_verified`.
    #[serde(skip)]
    pub certificate: Option<Verified>,
    /// SDPs solved for this bracket, over all routes tried (the eps-floor probe's included).
    pub solves: usize,
    /// The verified `ell_max` of the eps-floor probe (the same SDP routes at a smaller `eps`),
    /// when it ran; more than `floor_probe_growth` above `ell_max_verified` marks the figure
    /// `limited_by_eps`.
    pub floor_probe: Option<f64>,
}

/// `value / ell`, with `ell = 0` (an affine `phi`) giving `value` itself (infinite or 0).
fn relative(value: f64, ell: f64) -> f64 {
    if ell == 0.0 { value } else { value / ell }
}

impl Margin {
    /// The one constructor: the bracket of `candidate`, found by `route` after `solves` SDPs in
    /// all. The estimate is raised to the verified end when the certificate, of the strict LMI,
    /// reaches beyond an estimate that carries the SDP's eps margins.
    pub fn from_candidate(lmi: &ObserverLmi, ell: f64, route: Route, c: Candidate, solves: usize) -> Self {
        let verified = c.verified();
        let estimate = if c.ell_max_estimate.is_nan() { f64::NAN } else { c.ell_max_estimate.max(verified) };
        Self {
            form: lmi.form,
            ell,
            gamma_min: c.gamma_min,
            ell_max_estimate: estimate,
            ell_max_verified: verified,
            margin: relative(verified, ell),
            margin_estimate: relative(estimate, ell),
            limited_by_eps: c.limited_by_eps,
            route,
            certificate_origin: c.origin,
            evidence: c.evidence,
            certificate: c.certificate,
            solves,
            floor_probe: None,
        }
    }
}

impl Margin {
    /// Raises the verified end to `ell_max` with the certificate `certificate` (from `origin`),
    /// when that is more than the bracket verified; the estimate is raised with it.
    pub fn raise_verified(&mut self, ell_max: f64, certificate: Verified, origin: CertificateOrigin) {
        if ell_max <= self.ell_max_verified {
            return;
        }
        self.ell_max_verified = ell_max;
        self.margin = relative(ell_max, self.ell);
        if self.ell_max_estimate.is_nan() || self.ell_max_estimate < ell_max {
            self.ell_max_estimate = ell_max;
            self.margin_estimate = relative(ell_max, self.ell);
        }
        self.certificate = Some(certificate);
        self.certificate_origin = origin;
    }
}

/// The one acceptance rule: whether a route's candidate stands alone (no later route runs).
/// An affine or Riccati-route bracket does (the affine LMI is exact; the Riccati route is only
/// planned where an SDP costs seconds). At the eps floor (the solver's `gamma` within
/// `near_floor` of `eps`) a certificate within `floor_slack` of the floor does; elsewhere a
/// verified end of at least `accept_ratio` of the solver's estimate. The full SDP's bracket is
/// final but never cuts short: an earlier bracket that verifies more wins.
pub fn accepted(route: Route, c: &Candidate, eps: f64, settings: &LmiSettings) -> bool {
    let m = &settings.margin;
    match route {
        Route::Affine | Route::Riccati => true,
        Route::FullSdp => false,
        Route::ReducedRiccati | Route::ProjectedSdp => match &c.certificate {
            None => false,
            Some(cert) if c.gamma_min <= eps * m.near_floor => cert.gamma <= eps * (1.0 + m.floor_slack),
            Some(cert) => cert.ell >= m.accept_ratio * c.gamma_min.powf(-0.5),
        },
    }
}

/// Runs one route.
fn run(
    route: Route,
    lmi: &ObserverLmi,
    ell: f64,
    plan: &Plan,
    settings: &LmiSettings,
) -> Result<candidate::RouteRun, NoConvergence> {
    match route {
        Route::Affine => affine::margin(lmi, settings),
        Route::Riccati => Ok(riccati::margin(lmi, ell, settings)),
        Route::ReducedRiccati => reduced::riccati_margin(lmi, ell, settings),
        Route::ProjectedSdp => projected::margin(lmi, plan.resolve, settings),
        Route::FullSdp => full::margin(lmi, plan.resolve, settings),
    }
}

/// The margin of `lmi` relative to the design's `ell`, by the planner's margin routes.
pub fn lipschitz_margin(lmi: &ObserverLmi, ell: f64, settings: &LmiSettings) -> Result<Margin, NoConvergence> {
    let plan = super::plan::plan(lmi, super::plan::Purpose::Margin, &settings.plan);
    Ok(margin_by_plan(lmi, ell, &plan, settings)?.expect("a margin plan ends with a route that always answers"))
}

/// The margin of `lmi` relative to the design's `ell`, by the routes of `plan` (none for an
/// empty plan).
pub fn margin_by_plan(
    lmi: &ObserverLmi,
    ell: f64,
    plan: &Plan,
    settings: &LmiSettings,
) -> Result<Option<Margin>, NoConvergence> {
    let mut solves = 0;
    let mut best: Option<(Route, Candidate)> = None;
    for &route in &plan.routes {
        let found = run(route, lmi, ell, plan, settings)?;
        solves += found.solves;
        let Some(c) = found.candidate else { continue };
        if accepted(route, &c, lmi.eps, settings) {
            best = Some((route, c));
            break;
        }
        // Ties go to the later route (the full SDP's bracket, when it verifies as much).
        best = match best {
            Some((r, b)) if b.verified() > c.verified() => Some((r, b)),
            _ => Some((route, c)),
        };
    }
    let Some((route, c)) = best else { return Ok(None) };
    let mut margin = Margin::from_candidate(lmi, ell, route, c, solves);
    probe_floor(lmi, plan, settings, &mut margin)?;
    Ok(Some(margin))
}

/// The eps-floor probe (docs/method.md §8.5): an SDP route's headroom is solved again at
/// `eps * floor_probe` when the plan allows it; when the verified `ell_max` then grows by more than
/// `floor_probe_growth`, the figure is set by the strictness floor, not by the design (an
/// eps-limited headroom grows as `eps^-1/2`, tenfold here), and is marked a lower bound only.
fn probe_floor(
    lmi: &ObserverLmi,
    plan: &Plan,
    settings: &LmiSettings,
    margin: &mut Margin,
) -> Result<(), NoConvergence> {
    let m = &settings.margin;
    let sdp_route = matches!(margin.route, Route::ProjectedSdp | Route::FullSdp);
    if !sdp_route || !plan.probe_floor || margin.limited_by_eps || margin.ell_max_verified <= 0.0 {
        return Ok(());
    }
    let mut probe = lmi.clone();
    probe.eps = lmi.eps * m.floor_probe;
    let sdp_routes = plan.routes.iter().copied().filter(|r| matches!(r, Route::ProjectedSdp | Route::FullSdp));
    let mut solves = 0;
    let mut reached = 0.0_f64;
    for route in sdp_routes {
        let found = run(route, &probe, margin.ell, plan, settings)?;
        solves += found.solves;
        reached = reached.max(found.candidate.map_or(0.0, |c| c.verified()));
    }
    margin.solves += solves;
    margin.floor_probe = Some(reached);
    if reached > (1.0 + m.floor_probe_growth) * margin.ell_max_verified {
        margin.limited_by_eps = true;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{AnalysisSettings, analyze};
    use crate::design::{ScalingMode, load};
    use crate::lmi::plan::{Purpose, plan};
    use crate::scaling::Scaling;
    use faer::Mat;

    #[test]
    fn a_small_gamma_is_solved_again_only_when_the_plan_allows_it() {
        // The reference design's structured form at beta = 100: gamma about 1e-5 on the first
        // solve, the eps floor 1e-6 after the rescaled one (tests/suite/lmi.rs checks the value).
        let d = load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
        let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
        let a = analyze(&d, Some(&sc), &AnalysisSettings::for_synthesis()).unwrap();
        let c = a.scaled.as_ref().unwrap();
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Structured, 0.0, 1e-6);
        let s = LmiSettings::default();
        let gamma_of = |prob: &mut crate::lmi::sdp::SdpProblem| {
            let vars = lmi.add_to(prob, crate::lmi::observer_lmi::Gamma::Variable);
            let g = vars.gamma.unwrap();
            (vars, g)
        };
        let min = minimize::rescaled_min(&s, true, 0.0, gamma_of);
        assert!(min.solves >= 2 && !min.unresolved, "{} solves", min.solves);
        let min = minimize::rescaled_min(&s, false, 0.0, gamma_of);
        assert!(min.solves == 1 && min.unresolved, "{} solves", min.solves);
        // The planner allows it up to resolve_max_dim.
        let mut small = s.plan.clone();
        small.resolve_max_dim = lmi.dim() - 1;
        assert!(plan(&lmi, Purpose::Margin, &s.plan).resolve && !plan(&lmi, Purpose::Margin, &small).resolve);
    }

    #[test]
    fn an_affine_phi_tolerates_every_ell_only_when_the_lmi_is_feasible() {
        // No gamma block (E_out empty): x' = A x with y = x2. With A = diag(-1, -2) any gain
        // works (ell_max infinite, with a certificate); with A = diag(1, -2) the mode x1 is
        // unstable and unobservable, so (P A + A'P)_11 = 2 p11 > 0 whatever N is: none.
        let lmi = |a11: f64| ObserverLmi {
            form: LmiForm::Structured,
            time: crate::lmi::observer_lmi::Time::Continuous,
            a_tilde: Mat::from_fn(2, 2, |i, j| {
                if i != j {
                    0.0
                } else if i == 0 {
                    a11
                } else {
                    -2.0
                }
            }),
            c_bar: Mat::from_fn(1, 2, |_, j| f64::from(u8::from(j == 1))),
            e_out: vec![],
            e_in: vec![0],
            decay_rate: 0.0,
            eps: 1e-6,
        };
        let s = LmiSettings::default();
        let margin = |l: &ObserverLmi| lipschitz_margin(l, 1.0, &s).unwrap();
        let good = margin(&lmi(-1.0));
        assert!(good.ell_max_verified.is_infinite() && good.route == Route::Affine);
        assert!(good.certificate.as_ref().is_some_and(|c| c.max_eig_lmi < 0.0));
        assert_eq!(good.certificate_origin, CertificateOrigin::AffineSolve);
        let bad = margin(&lmi(1.0));
        assert_eq!(bad.ell_max_verified, 0.0);
        assert!(bad.certificate.is_none() && bad.certificate_origin == CertificateOrigin::None);
    }

    #[test]
    fn eliminating_n_keeps_the_margin_sdp_s_answer() {
        // The unscaled reference pair in the paper's form, where the SDP with N as a variable
        // converges (ell_max about 0.7476): the two SDPs describe the same set of gamma
        // (projection lemma), so their optima agree to the solver's tolerance (a gap of 1e-6 on
        // gamma about 1.8, 1e-5 leaves a factor 18).
        let d = load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
        let a = analyze(&d, None, &AnalysisSettings::for_synthesis()).unwrap();
        let c = &a.unscaled;
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Paper, 0.0, 1e-6);
        let s = LmiSettings::default();
        let full = full::margin(&lmi, true, &s).unwrap().candidate.unwrap().gamma_min;
        let eliminated = projected::margin(&lmi, true, &s).unwrap().candidate.expect("the eliminated SDP settles it");
        assert!(accepted(Route::ProjectedSdp, &eliminated, lmi.eps, &s));
        assert_eq!(eliminated.origin, CertificateOrigin::ClosedFormN);
        let g = eliminated.gamma_min;
        assert!((g / full - 1.0).abs() < 1e-5, "eliminated {g} vs full {full}");
        // Its certificate is within the acceptance ratio of the full SDP's estimate.
        let v = eliminated.verified();
        assert!(v > 0.999 * full.powf(-0.5), "{v} vs {}", full.powf(-0.5));
    }
}
