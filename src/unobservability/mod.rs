//! Stage 4: the distance to unobservability of `(Abar, Cbar)` (docs/method.md §3).
//!
//! `delta_jw = min_{w real} s(w)`, `s(w) = sigma_min([j w I - A; C])` (the paper's Lemma 1), as a
//! certified bracket by two independent methods, and Eising's distance `delta_c` (the minimum
//! over the whole complex plane, the paper's Definition 1) beside it.
//!
//! Guarantee: the true minimum lies in `[lower, upper]`, up to the floating-point error of the
//! SVD and eigenvalue routines (a relative error near machine precision of `||[A; C]||`).

mod bnb;
mod circle;
mod curve;
mod eising;
mod level_set;
mod minimum;

pub use circle::{circle_distance, circle_distance_level_set};
pub use curve::SingularValueCurve;
pub use eising::{EisingBracket, eising_distance};
pub use minimum::Method;
use minimum::certified_minimum;

use crate::numerics::linalg::{NoConvergence, spectral_norm};
use crate::numerics::lipschitz1d::Bracket1d;
use crate::text::Number;
use faer::MatRef;
use serde::Serialize;
use std::time::Instant;

/// Settings of the stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnobservabilitySettings {
    /// Width of the certified bracket on `delta_jw`.
    pub tol: f64,
    /// Primary method.
    pub method: Method,
    /// Also run the other method and compare.
    pub cross_check: bool,
    /// Width of the bracket on Eising's `delta_c` (`None`: do not compute it).
    pub eising_tol: Option<f64>,
    /// Points of the sweep curve returned for plots (0: none).
    pub sweep_points: usize,
    /// Largest `n` whose cross-check runs (default 100): the branch and bound takes about 1900
    /// SVDs of the `(n + ny) x n` pencil, 0.9 s at n = 67 and about 11 s at n = 200.
    pub cross_check_max_n: usize,
    /// Largest `n` whose Eising distance is computed (default 40): about 250 level-set
    /// problems, each a `2n x 2n` Hamiltonian eigenproblem, 7.9 s at n = 67 and about 200 s at
    /// n = 200.
    pub eising_max_n: usize,
}

impl Default for UnobservabilitySettings {
    fn default() -> Self {
        Self {
            tol: 1e-6,
            method: Method::Hamiltonian,
            cross_check: true,
            eising_tol: Some(1e-5),
            sweep_points: 600,
            cross_check_max_n: 100,
            eising_max_n: 40,
        }
    }
}

/// A certified bracket on `delta_jw` with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DeltaBracket {
    /// Certified lower bound.
    pub lower: f64,
    /// Attained value (upper bound).
    pub upper: f64,
    /// The frequency `w*` where `upper` is attained (rad/s).
    pub omega: f64,
    /// Method used.
    pub method: Method,
    /// Whether the bracket met the tolerance (otherwise it is still certified, but wider).
    pub converged: bool,
    /// Evaluations of `s(w)` (branch and bound) or Hamiltonian eigenvalue problems (level sets).
    pub evaluations: usize,
    /// Wall time (s).
    pub seconds: f64,
}

impl DeltaBracket {
    fn from_1d(b: Bracket1d, method: Method, seconds: f64) -> Self {
        Self {
            lower: b.lower.max(0.0),
            upper: b.upper,
            omega: b.argmin,
            method,
            converged: b.converged,
            evaluations: b.evaluations,
            seconds,
        }
    }
}

/// The sweep `(w, s(w))` on a log-plus-linear grid, for plots.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Sweep {
    /// Frequencies (rad/s), increasing.
    pub omega: Vec<f64>,
    /// `s(w)`.
    pub s: Vec<f64>,
}

/// The stage's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unobservability {
    /// The paper's `delta_jw` by the primary method (flattened into this object in JSON:
    /// `lower`, `upper`, `omega`, ...).
    #[serde(flatten)]
    pub delta_jw: DeltaBracket,
    /// The same by the other method, when asked for.
    pub cross_check: Option<DeltaBracket>,
    /// Whether the two brackets overlap (agree to their tolerances).
    pub methods_agree: Option<bool>,
    /// Eising's distance over the complex plane, when asked for.
    pub delta_c: Option<EisingBracket>,
    /// The search interval for w is `[0, omega_max]`, `omega_max = ||A||_2 + upper`.
    pub omega_max: f64,
    /// Sweep curve for the report.
    pub sweep: Sweep,
    /// Disagreements and other notes.
    pub warnings: Vec<String>,
}

/// `delta_jw` of `(A, C)` by one method, to the bracket width `tol`.
pub fn delta_jw(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    tol: f64,
    method: Method,
) -> Result<DeltaBracket, NoConvergence> {
    let started = Instant::now();
    let mut curve = SingularValueCurve::new(a, c, 0.0);
    match method {
        Method::BranchAndBound => {
            let b = bnb::minimize_s(&mut curve, tol)?;
            Ok(DeltaBracket::from_1d(b, method, started.elapsed().as_secs_f64()))
        }
        Method::Hamiltonian => {
            let (b, used) = certified_minimum(&mut curve, tol)?;
            Ok(DeltaBracket::from_1d(b, used, started.elapsed().as_secs_f64()))
        }
    }
}

/// A log-plus-linear grid on `[0, w_max]` and `s` on it.
pub fn sweep(a: MatRef<'_, f64>, c: MatRef<'_, f64>, w_max: f64, points: usize) -> Result<Sweep, NoConvergence> {
    if points == 0 {
        return Ok(Sweep::default());
    }
    let mut curve = SingularValueCurve::new(a, c, 0.0);
    let lin = points / 2;
    let log = points - lin;
    let mut omega: Vec<f64> = (0..lin).map(|k| w_max * k as f64 / (lin.max(2) - 1) as f64).collect();
    let lo = (w_max * 1e-4).max(1e-6).ln();
    let hi = w_max.max(1e-6).ln();
    omega.extend((0..log).map(|k| (lo + (hi - lo) * k as f64 / (log.max(2) - 1) as f64).exp()));
    omega.sort_by(f64::total_cmp);
    omega.dedup();
    let s = omega.iter().map(|&w| curve.s(w)).collect::<Result<_, _>>()?;
    Ok(Sweep { omega, s })
}

/// Runs the stage: `delta_jw` (primary method and optional cross-check), `delta_c`, the sweep.
pub fn distance_to_unobservability(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    settings: &UnobservabilitySettings,
) -> Result<Unobservability, NoConvergence> {
    let primary = delta_jw(a, c, settings.tol, settings.method)?;
    let mut warnings = Vec::new();
    if primary.method != settings.method {
        warnings.push(format!(
            "the {:?} method could not resolve the imaginary-axis test; delta_jw comes from the branch and bound",
            settings.method
        ));
    }
    // The optional parts, each skipped above its size limit (and the warnings say so).
    let n = a.nrows();
    let run_cross_check = settings.cross_check && n <= settings.cross_check_max_n;
    let eising_tol = settings.eising_tol.filter(|_| n <= settings.eising_max_n);
    if settings.cross_check && !run_cross_check {
        warnings.push(format!(
            "no cross-check by the {:?} method: n = {n} is above its size limit {} (the primary bracket is certified on its own)",
            primary.method.other(),
            settings.cross_check_max_n
        ));
    }
    if settings.eising_tol.is_some() && eising_tol.is_none() {
        warnings.push(format!(
            "Eising's distance delta_c not computed: n = {n} is above its size limit {}",
            settings.eising_max_n
        ));
    }
    let (cross_check, methods_agree) = if run_cross_check {
        let other = delta_jw(a, c, settings.tol, primary.method.other())?;
        // Both brackets contain the true minimum, so they must overlap (up to rounding).
        let slack = 1e-12 * (1.0 + primary.upper);
        let agree = other.lower <= primary.upper + slack && primary.lower <= other.upper + slack;
        if !agree {
            warnings.push(format!(
                "the two methods disagree: [{:.9}, {:.9}] ({:?}) vs [{:.9}, {:.9}] ({:?}); the pair may be ill-conditioned",
                Number::of(primary.lower), Number::of(primary.upper), primary.method, Number::of(other.lower), Number::of(other.upper), other.method
            ));
        }
        (Some(other), Some(agree))
    } else {
        (None, None)
    };
    let norm_a = spectral_norm(a)?;
    let omega_max = norm_a + primary.upper;
    let delta_c = match eising_tol {
        Some(tol) => Some(eising_distance(a, c, tol, primary.upper)?),
        None => None,
    };
    let sweep = sweep(a, c, omega_max, settings.sweep_points)?;
    Ok(Unobservability { delta_jw: primary, cross_check, methods_agree, delta_c, omega_max, sweep, warnings })
}
