//! The Lipschitz margin: the largest `ell` a design (or a given gain) tolerates, as a bracket.
//!
//! The LMI is linear in `gamma = ell^-2`, so one SDP minimising `gamma` (solved again with a
//! rescaled objective when `gamma` is small, see `rescaled_min`) estimates
//! `ell_max = gamma_min^-1/2`. For synthesis the infimum is approached only as the gain grows
//! without bound, so the solver's point sits on the boundary; the verified lower bound is a
//! certificate found at a slightly larger `gamma` (or the solver's own point, if it passes).
//! When synthesising an LMI up to [`ELIMINATE_MAX_DIM`], the SDP has `N` eliminated first
//! ([`ProjectedLmi`]: fewer variables and a smaller cone; measured on the paper's design,
//! 14 ms -> 8.2 ms for the paper's form), with its own certificates (see
//! [`CertificateOrigin`]); the SDP with `N` as a variable also runs when that gives no
//! certificate or a verified end more than 1 % below its estimate, and is the only SDP above
//! that size. In the paper's form (`E_out = I`, up to [`REDUCE_MAX_DIM`]) a smaller SDP runs
//! before that one, with `P11` and `P21` eliminated as well ([`ReducedLmi`]), whose certificate comes from the maximal
//! solution of a Riccati equation on `ker Cbar` (the paper's form on the reference design:
//! 8.9 ms -> 3.8 ms).
//! An LMI above [`RICCATI_ABOVE_DIM`] first tries, without an SDP, a Riccati-route certificate
//! at the eps floor (for a given gain: just above its bounded-real norm).

use super::certificate::{Certificate, best_gamma, verify};
use super::observer_lmi::{Gamma, LmiVars, ObserverLmi};
use super::projected::{ProjectedLmi, eliminated_margin};
use super::reduced::{ReducedLmi, reduced_margin};
use super::riccati::{RICCATI_ABOVE_DIM, RiccatiEvidence, not_needed, riccati_certificate};
use super::sdp::{SdpProblem, SdpSolution, SolverReport};
use super::solve::{LmiStatus, solve_lmi};
use crate::design::LmiForm;
use crate::numerics::linalg::NoConvergence;
use clarabel::solver::SolverStatus;
use serde::Serialize;

/// Largest LMI dimension whose margin SDP is solved again when its `gamma` is small; above it a
/// second solve costs tens of seconds, and the bracket is reported as a lower bound only.
pub const RESOLVE_MAX_DIM: usize = 64;

/// Largest LMI dimension whose margin SDP has `N` eliminated first. Every entry of the
/// projected block involves all of `P`, so its data are dense and larger problems factor more
/// slowly than the full form's: on the scaling study's structured margin, 153 ms against
/// 226 ms at a 20 x 20 LMI (nx = 16) but 3.1 s against 1.76 s at 36 x 36 (nx = 32).
pub const ELIMINATE_MAX_DIM: usize = 32;

/// Largest LMI dimension whose margin tries the reduced SDP first (the paper's form only, see
/// [`ReducedLmi`]). Each entry of its block involves two rows of `P22`, not all of `P`: on the
/// scaling study's paper form at a 38 x 38 LMI (nx = 16) it took 0.17 s against 0.26 s for
/// the full form.
pub const REDUCE_MAX_DIM: usize = 64;

/// Relative distance above the eps floor at which a certificate counts as the floor's (the
/// Riccati route's test point, and the eliminated SDP's acceptance bound there).
pub(super) const FLOOR_SLACK: f64 = 1e-3;

/// A solver's `gamma_min` at most this multiple of `eps` sits at the eps floor.
pub(super) const NEAR_FLOOR: f64 = 1.1;

/// Away from the eps floor, an eliminated SDP's bracket (N eliminated, or the reduced SDP)
/// stands alone when its verified end is at least this fraction of its estimate; otherwise the
/// next SDP runs too.
pub(super) const ACCEPT_RATIO: f64 = 0.99;

/// Relative increases of `gamma_min` tried, in order, for the verified lower bound.
const LADDER: [f64; 13] = [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0];

/// Where the certificate behind a margin's verified end came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CertificateOrigin {
    /// No certificate: nothing verified.
    None,
    /// The margin SDP's own `(P, N)`, at the smallest gamma it certifies.
    SolverPoint,
    /// A feasibility solve at a slightly larger gamma, the bisection fallback, or (with `phi`
    /// affine, no gamma block) the LMI itself.
    FeasibilitySolve,
    /// The `N`-eliminated SDP's `P` with `N` built in closed form.
    ClosedFormN,
    /// At the eps floor: that `P` with its output coupling `P E_out` scaled down, `N` in
    /// closed form.
    ScaledCoupling,
    /// At the eps floor: a feasibility solve of the full form at `eps (1 + FLOOR_SLACK)`.
    FloorSolve,
    /// The Riccati route (no SDP).
    Riccati,
    /// The reduced SDP's estimate, the certificate's `P` lifted from the maximal solution of
    /// the reduced Riccati equation just above it, `N` in closed form ([`ReducedLmi`]).
    MaximalRiccati,
}

impl CertificateOrigin {
    /// The kebab-case name used in JSON and reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::SolverPoint => "solver-point",
            Self::FeasibilitySolve => "feasibility-solve",
            Self::ClosedFormN => "closed-form-n",
            Self::ScaledCoupling => "scaled-coupling",
            Self::FloorSolve => "floor-solve",
            Self::Riccati => "riccati",
            Self::MaximalRiccati => "maximal-riccati",
        }
    }
}

/// The margin bracket and its evidence.
#[derive(Clone, Debug, Serialize)]
pub struct Margin {
    /// Form of the LMI.
    pub form: LmiForm,
    /// The design's `ell` (certified upper bound on the Lipschitz constant).
    pub ell: f64,
    /// The solver's `gamma_min` (NaN when the margin SDP gave none; by the Riccati route: `eps`
    /// at the floor, or the squared lower bound of a given gain's bounded-real norm).
    pub gamma_min: f64,
    /// `gamma_min^-1/2`: the solver's estimate of `ell_max` (not verified).
    pub ell_max_estimate: f64,
    /// The largest `ell` with a certificate that passed the independent check (0 if none).
    pub ell_max_verified: f64,
    /// `ell_max_verified / ell`: the design's figure of merit (> 1: feasible with room).
    pub margin: f64,
    /// `ell_max_estimate / ell`.
    pub margin_estimate: f64,
    /// True when the bracket is a lower bound only: `gamma_min` sits at the floor `eps` that
    /// `-gamma I <= -eps I` imposes, or it was too small for the solver's tolerance and the LMI
    /// too large (above [`RESOLVE_MAX_DIM`]) to solve again. The true `ell_max` may be larger
    /// (even unbounded).
    pub limited_by_eps: bool,
    /// Clarabel's report of the margin SDP.
    pub solver: SolverReport,
    /// The certificate behind `ell_max_verified`.
    #[serde(skip)]
    pub certificate: Option<Certificate>,
    /// SDPs solved for this bracket.
    pub solves: usize,
    /// How the Riccati route found the certificate, when it did (then no SDP was solved): at
    /// the eps floor when synthesising, just above the bounded-real norm for a given gain.
    pub riccati: Option<RiccatiEvidence>,
    /// True when `gamma_min` came from an SDP with `N` eliminated ([`ProjectedLmi`], or
    /// [`ReducedLmi`]).
    pub n_eliminated: bool,
    /// Where the certificate behind `ell_max_verified` came from.
    pub certificate_origin: CertificateOrigin,
}

impl Margin {
    /// True when `gamma_min` came from the reduced SDP ([`ReducedLmi`]: the paper's form with
    /// `N`, `P11` and `P21` eliminated), the only source of a maximal-Riccati certificate.
    pub fn reduced(&self) -> bool {
        self.certificate_origin == CertificateOrigin::MaximalRiccati
    }

    /// The bracket `[cert.ell, gamma_min^-1/2]` (its upper end raised to `cert.ell` when the
    /// certificate, of the strict LMI, reaches beyond an estimate that carries the SDP's eps
    /// margins); `solves` is 1 and `n_eliminated` unset, for the caller to change.
    pub(super) fn from_certificate(
        lmi: &ObserverLmi,
        ell: f64,
        gamma_min: f64,
        cert: Certificate,
        solver: SolverReport,
        limited_by_eps: bool,
        certificate_origin: CertificateOrigin,
    ) -> Self {
        let ell_max_estimate = gamma_min.powf(-0.5).max(cert.ell);
        Self {
            form: lmi.form,
            ell,
            gamma_min,
            ell_max_estimate,
            ell_max_verified: cert.ell,
            margin: cert.ell / ell,
            margin_estimate: ell_max_estimate / ell,
            limited_by_eps,
            solver,
            certificate: Some(cert),
            solves: 1,
            riccati: None,
            n_eliminated: false,
            certificate_origin,
        }
    }
}

/// The margin of `lmi` relative to the design's `ell`.
pub fn lipschitz_margin(lmi: &ObserverLmi, ell: f64) -> Result<Margin, NoConvergence> {
    if lmi.r() == 0 {
        // phi is affine: no Lipschitz term, so the LMI does not depend on ell. It tolerates
        // every ell when it is feasible (a checked certificate), none otherwise.
        let (out, _, _) = solve_lmi(lmi, 0.0, |_, _| {})?;
        let feasible = out.status == LmiStatus::Feasible;
        let ell_max = if feasible { f64::INFINITY } else { 0.0 };
        return Ok(Margin {
            form: lmi.form,
            ell,
            gamma_min: 0.0,
            ell_max_estimate: ell_max,
            ell_max_verified: ell_max,
            margin: ell_max,
            margin_estimate: ell_max,
            limited_by_eps: false,
            solver: out.solver,
            certificate: if feasible { out.certificate } else { None },
            solves: 1,
            riccati: None,
            n_eliminated: false,
            certificate_origin: if feasible { CertificateOrigin::FeasibilitySolve } else { CertificateOrigin::None },
        });
    }
    if lmi.dim() > RICCATI_ABOVE_DIM {
        let found = if lmi.has_gain_variable() { floor_by_riccati(lmi, ell) } else { given_gain_by_riccati(lmi, ell) };
        if let Some(m) = found {
            return Ok(m);
        }
    }
    let mut solves = 0;
    // The best bracket so far that did not stand alone.
    let mut weak: Option<Margin> = None;
    let proj = if lmi.dim() <= REDUCE_MAX_DIM.max(ELIMINATE_MAX_DIM) { ProjectedLmi::new(lmi)? } else { None };
    if let Some(proj) = proj {
        let red = if lmi.dim() <= REDUCE_MAX_DIM { ReducedLmi::new(&proj) } else { None };
        if let Some(red) = red {
            let found = reduced_margin(lmi, &red, ell)?;
            solves += found.solves;
            match found.margin {
                Some(m) if found.accepted => return Ok(m),
                other => weak = stronger(weak, other),
            }
        }
        if lmi.dim() <= ELIMINATE_MAX_DIM {
            let found = eliminated_margin(lmi, &proj, ell)?;
            solves += found.solves;
            match found.margin {
                Some(m) if found.accepted => return Ok(Margin { solves, ..m }),
                other => weak = stronger(weak, other),
            }
        }
    }
    // The full form; a weaker bracket from an eliminated SDP is kept if it verifies more.
    let full = full_form_margin(lmi, ell, solves)?;
    Ok(match weak {
        Some(w) if w.ell_max_verified > full.ell_max_verified => Margin { solves: full.solves, ..w },
        _ => full,
    })
}

/// Whichever of two brackets verifies the larger `ell`.
fn stronger(a: Option<Margin>, b: Option<Margin>) -> Option<Margin> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.ell_max_verified > a.ell_max_verified { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The margin from the SDP with `N` a variable, `solves` SDPs having been spent already.
fn full_form_margin(lmi: &ObserverLmi, ell: f64, mut solves: usize) -> Result<Margin, NoConvergence> {
    let (vars, sol, n, unresolved) = margin_sdp(lmi);
    solves += n;
    let mut origin = CertificateOrigin::SolverPoint;
    let gv = vars.gamma.expect("gamma is a variable");
    let usable = usable(&sol);
    let gamma_min = if usable { sol.x[gv] } else { f64::NAN };
    let mut best: Option<Certificate> = None;
    if usable && gamma_min > 0.0 {
        // The solver's own point first, at the smallest gamma it certifies (Schur complement),
        // then at the solver's gamma; only then new solves at slightly larger gammas.
        let p = vars.p.value(&sol.x);
        let n = vars.n.as_ref().map(|v| v.value(&sol.x));
        if let Some(g) = best_gamma(lmi, &p, n.as_ref())? {
            let at = verify(lmi, &p, n.as_ref(), g * (1.0 + 1e-7) + f64::MIN_POSITIVE)?;
            if at.passed {
                best = Some(at);
            }
        }
        if best.is_none() {
            let own = verify(lmi, &p, n.as_ref(), gamma_min)?;
            if own.passed {
                best = Some(own);
            }
        }
        if best.is_none() {
            for d in LADDER {
                let g = gamma_min * (1.0 + d);
                let (out, _, _) = solve_lmi(lmi, g, |_, _| {})?;
                solves += 1;
                if out.status == LmiStatus::Feasible {
                    best = out.certificate;
                    origin = CertificateOrigin::FeasibilitySolve;
                    break;
                }
            }
        }
    }
    if best.is_none() {
        let (cert, n) = bisect_verified(lmi)?;
        best = cert;
        solves += n;
        origin = CertificateOrigin::FeasibilitySolve;
    }
    if best.is_none() {
        origin = CertificateOrigin::None;
    }
    let ell_max_verified = best.as_ref().map_or(0.0, |c| c.ell);
    // The solver's gamma carries the eps slack, so its point may certify a slightly larger ell
    // than its own estimate: the bracket's upper end is then the verified value.
    let ell_max_estimate = if gamma_min > 0.0 { gamma_min.powf(-0.5).max(ell_max_verified) } else { f64::NAN };
    Ok(Margin {
        form: lmi.form,
        ell,
        gamma_min,
        ell_max_estimate,
        ell_max_verified,
        margin: ell_max_verified / ell,
        margin_estimate: ell_max_estimate / ell,
        limited_by_eps: unresolved || gamma_min <= lmi.eps * NEAR_FLOOR,
        solver: sol.report,
        certificate: best,
        solves,
        riccati: None,
        n_eliminated: false,
        certificate_origin: origin,
    })
}

/// For a large LMI with a given gain: the bounded-real lemma makes `ell_max` exactly
/// `1 / ||E_in' (sI - At)^-1 E_out||_inf`, whose level-set bracket gives the estimate; the
/// verified end is a Riccati-route certificate just above the norm's upper bound.
fn given_gain_by_riccati(lmi: &ObserverLmi, ell: f64) -> Option<Margin> {
    let h = lmi.bounded_real_norm(lmi.a_tilde.as_ref(), 1e-9).ok()?;
    if !(h.stable && h.upper.is_finite() && h.lower > 0.0) {
        return None;
    }
    // Like the SDP, stop at the eps floor.
    let floor = lmi.eps * (1.0 + FLOOR_SLACK);
    for slack in [1e-3, 1e-2, 1e-1] {
        let gamma = (h.upper * (1.0 + slack)).powi(2).max(floor);
        let Some((cert, ev)) = riccati_certificate(lmi, gamma) else { continue };
        let at_floor = gamma == floor;
        let gamma_min = if at_floor { lmi.eps } else { h.lower * h.lower };
        return Some(riccati_margin(lmi, ell, cert, ev, gamma_min, at_floor));
    }
    None
}

/// For a large LMI, the eps floor first: `gamma >= eps` is built into the SDP's form of the LMI
/// (`M <= -eps I`), so a verified
/// certificate at `eps (1 + FLOOR_SLACK)` brackets `ell_max` within the LMI's own limit
/// `eps^-1/2` without an SDP (a lower bound only on the true margin, like any eps-floor result).
fn floor_by_riccati(lmi: &ObserverLmi, ell: f64) -> Option<Margin> {
    let (cert, ev) = riccati_certificate(lmi, lmi.eps * (1.0 + FLOOR_SLACK))?;
    Some(riccati_margin(lmi, ell, cert, ev, lmi.eps, true))
}

/// The bracket of a Riccati-route certificate (no SDP solved), `gamma_min` as the caller
/// derived it.
fn riccati_margin(
    lmi: &ObserverLmi,
    ell: f64,
    cert: Certificate,
    ev: RiccatiEvidence,
    gamma_min: f64,
    limited_by_eps: bool,
) -> Margin {
    let m =
        Margin::from_certificate(lmi, ell, gamma_min, cert, not_needed(), limited_by_eps, CertificateOrigin::Riccati);
    Margin { solves: 0, riccati: Some(ev), ..m }
}

/// Whether a margin SDP's answer has a finite point to read `gamma` from.
fn usable(sol: &SdpSolution) -> bool {
    matches!(
        sol.status,
        SolverStatus::Solved
            | SolverStatus::AlmostSolved
            | SolverStatus::InsufficientProgress
            | SolverStatus::MaxIterations
    ) && sol.x.iter().all(|v| v.is_finite())
}

/// Whether an SDP converged (solved or almost) to a finite point.
pub(super) fn converged(sol: &SdpSolution) -> bool {
    matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) && sol.x.iter().all(|v| v.is_finite())
}

/// The SDP minimising `gamma`, with the search tolerances (the verified bound comes from the
/// certificate the solver's point gives). Clarabel's relative gap is normalised by
/// `max(1, |objective|)`, so below 1 its tolerance is absolute (1e-6), too coarse for the tiny
/// `gamma` of a large margin (measured on the reference design's structured form: `ell_max`
/// 252 instead of the eps floor's 1000). While the scaled objective is below 1e-2 the SDP is
/// solved again with the objective scaled by `1 / gamma`, at most twice, for LMIs up to
/// [`RESOLVE_MAX_DIM`]. Returns the last variables and solution, the number of solves, and
/// whether a small `gamma` was left unresolved (a larger LMI).
fn margin_sdp(lmi: &ObserverLmi) -> (LmiVars, SdpSolution, usize, bool) {
    margin_sdp_up_to(lmi, RESOLVE_MAX_DIM)
}

/// [`margin_sdp`] with the largest LMI dimension that is solved again as a parameter.
fn margin_sdp_up_to(lmi: &ObserverLmi, max_dim: usize) -> (LmiVars, SdpSolution, usize, bool) {
    let (vars, sol, solves, unresolved) = rescaled_min(lmi.dim(), max_dim, 0.0, |prob| {
        let vars = lmi.add_to(prob, Gamma::Variable);
        let gamma = vars.gamma.expect("gamma is a variable");
        (vars, gamma)
    });
    (vars.0, sol, solves, unresolved)
}

/// Minimises the `gamma` that `build` adds to a fresh problem, solving again with the objective
/// scaled by `1 / gamma` while the scaled objective is below 1e-2 and `gamma` above `settled`
/// (at most three solves; none again when `dim > max_dim`, which is then returned as
/// unresolved). `build` returns its variables and the index of `gamma`.
pub(super) fn rescaled_min<V>(
    dim: usize,
    max_dim: usize,
    settled: f64,
    build: impl Fn(&mut SdpProblem) -> (V, usize),
) -> ((V, usize), SdpSolution, usize, bool) {
    let solve = |scale: f64| {
        let mut prob = SdpProblem::new();
        let vars = build(&mut prob);
        prob.minimize_var(vars.1, scale);
        let sol = prob.solve(SdpProblem::fast_settings());
        (vars, sol)
    };
    let gamma_of = |(vars, sol): &((V, usize), SdpSolution)| sol.x[vars.1];
    let mut scale = 1.0;
    let mut best = solve(scale);
    let mut solves = 1;
    while solves < 3 && converged(&best.1) {
        let gamma = gamma_of(&best);
        // Done once the scaled objective is at least 1e-2: its absolute accuracy (1e-6) is
        // then at most 1e-4 of gamma.
        if !(gamma > settled && gamma * scale < 1e-2) {
            break;
        }
        if dim > max_dim {
            return (best.0, best.1, solves, true);
        }
        // Scaled by 1 / gamma the objective is about 1 at the last point.
        scale = 1.0 / gamma;
        let next = solve(scale);
        solves += 1;
        // A re-solve that does not converge to a smaller positive gamma leaves the last one.
        if !(converged(&next.1) && gamma_of(&next) > 0.0 && gamma_of(&next) < gamma) {
            break;
        }
        best = next;
    }
    (best.0, best.1, solves, false)
}

/// Fallback when the margin SDP gives no usable `gamma`: bisection on `log gamma` with
/// feasibility solves, keeping the smallest verified `gamma`.
fn bisect_verified(lmi: &ObserverLmi) -> Result<(Option<Certificate>, usize), NoConvergence> {
    let (mut lo, mut hi) = (-30.0_f64, 30.0_f64); // ln gamma
    let mut best = None;
    let mut solves = 0;
    let (out, _, _) = solve_lmi(lmi, hi.exp(), |_, _| {})?;
    solves += 1;
    if out.status != LmiStatus::Feasible {
        return Ok((None, solves));
    }
    best = out.certificate.or(best);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        let (out, _, _) = solve_lmi(lmi, mid.exp(), |_, _| {})?;
        solves += 1;
        if out.status == LmiStatus::Feasible {
            hi = mid;
            best = out.certificate;
        } else {
            lo = mid;
        }
        if hi - lo < 1e-4 {
            break;
        }
    }
    Ok((best, solves))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{AnalysisSettings, analyze};
    use crate::design::{ScalingMode, load};
    use crate::scaling::Scaling;
    use faer::Mat;

    #[test]
    fn a_small_gamma_is_solved_again_only_up_to_the_size_limit() {
        // The reference design's structured form at beta = 100: gamma about 1e-5 on the first
        // solve, the eps floor 1e-6 after the rescaled one (tests/lmi.rs checks the value).
        let d = load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
        let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
        let a = analyze(&d, Some(&sc), &AnalysisSettings::for_synthesis()).unwrap();
        let c = a.scaled.as_ref().unwrap();
        let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Structured, 0.0, 1e-6);
        let (_, _, solves, unresolved) = margin_sdp_up_to(&lmi, lmi.dim());
        assert!(solves >= 2 && !unresolved, "{solves} solves");
        // One dimension below this LMI's size: no second solve, and the result says so.
        let (_, _, solves, unresolved) = margin_sdp_up_to(&lmi, lmi.dim() - 1);
        assert!(solves == 1 && unresolved, "{solves} solves");
    }

    #[test]
    fn an_affine_phi_tolerates_every_ell_only_when_the_lmi_is_feasible() {
        // No gamma block (E_out empty): x' = A x with y = x2. With A = diag(-1, -2) any gain
        // works (ell_max infinite, with a certificate); with A = diag(1, -2) the mode x1 is
        // unstable and unobservable, so (P A + A'P)_11 = 2 p11 > 0 whatever N is: none.
        let lmi = |a11: f64| ObserverLmi {
            form: LmiForm::Structured,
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
        let good = lipschitz_margin(&lmi(-1.0), 1.0).unwrap();
        assert!(good.ell_max_verified.is_infinite());
        assert!(good.certificate.as_ref().is_some_and(|c| c.passed && c.max_eig_lmi < 0.0));
        let bad = lipschitz_margin(&lmi(1.0), 1.0).unwrap();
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
        let (vars, sol, _, _) = margin_sdp_up_to(&lmi, lmi.dim());
        let full = sol.x[vars.gamma.unwrap()];
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let found = eliminated_margin(&lmi, &proj, c.lipschitz.upper).unwrap();
        let m = found.margin.expect("the eliminated SDP settles it");
        assert!(found.accepted && m.certificate_origin == CertificateOrigin::ClosedFormN);
        assert!((m.gamma_min / full - 1.0).abs() < 1e-5, "eliminated {} vs full {full}", m.gamma_min);
        // Its certificate is within the acceptance ratio of the full SDP's estimate.
        assert!(m.ell_max_verified > 0.999 * full.powf(-0.5), "{} vs {}", m.ell_max_verified, full.powf(-0.5));
    }
}
