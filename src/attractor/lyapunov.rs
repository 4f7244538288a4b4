//! Stage 1's second piece of evidence: the largest Lyapunov exponent of the mask along the
//! trajectory the box is measured on, and what it says about the mask (docs/method.md §10.2).
//!
//! A mask protects only if it is chaotic: a mask that settles to an equilibrium or a periodic
//! orbit is predictable, and a box measured over a horizon too short to have visited the
//! attractor bounds `phi` on a piece of it, not on the attractor. Both show in the exponent
//! `lambda` times the horizon `T`: `lambda T` is the number of e-foldings by which nearby
//! trajectories separate over the horizon. It grows without bound on a chaotic attractor, is
//! bounded on a periodic orbit (the tangent vector along the orbit neither grows nor decays),
//! and falls without bound at a stable equilibrium.
//!
//! The exponent is estimated by integrating the tangent direction with the state (Benettin's
//! method in continuous form): with `J(xi)` the Jacobian of the vector field and `u` the tangent
//! vector, `u' = J u - q u` and `s' = q` with `q = u'J u / u'u`, so `|u|` stays constant in exact
//! arithmetic and `s(t)` is the logarithmic growth of an unnormalised tangent vector. The
//! horizon is cut into equal blocks; the estimate is the mean block rate and its standard error
//! is the blocks' standard deviation over the square root of their number.

use super::settings::AttractorSettings;
use crate::numerics::ode::{Dopri5Settings, Flow, OdeError, OdeStats, dopri5};
use crate::poly::{Expr, Polynomial};
use crate::system::MaskModel;
use crate::text::Number;
use serde::Serialize;

/// The largest Lyapunov exponent over the horizon, with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LyapunovEstimate {
    /// Mean rate over the blocks (1/s): the estimate of the largest exponent.
    pub exponent: f64,
    /// Standard error of the mean over the blocks (1/s).
    pub std_error: f64,
    /// Rate of each block (1/s).
    pub blocks: Vec<f64>,
    /// `exponent * horizon`: the e-foldings of nearby trajectories' separation over the horizon.
    pub lyapunov_times: f64,
    /// Path length of the trajectory over the horizon divided by the diameter of its box
    /// (measured at the step ends of this integration): how many times it crossed its box.
    pub crossings: f64,
    /// What the estimate says at the settings' confidence ([`LyapunovEstimate::dynamics`]).
    pub dynamics: MaskDynamics,
    /// The thresholds it was read with.
    pub thresholds: Thresholds,
    /// Integrator counters (state and tangent together).
    pub steps: OdeStats,
}

/// The thresholds an estimate is read with (from [`AttractorSettings`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Thresholds {
    /// The horizon (s).
    pub horizon: f64,
    /// Standard errors a verdict must clear.
    pub confidence: f64,
    /// E-foldings over the horizon needed for "chaotic" or "settles".
    pub min_lyapunov_times: f64,
    /// Box crossings below which an undecided estimate means "horizon too short".
    pub min_crossings: f64,
}

/// What the exponent says about the mask over the horizon, at the settings' confidence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaskDynamics {
    /// `(lambda - z se) T >= min_lyapunov_times`: nearby trajectories separate, the mask is
    /// chaotic over the horizon and the box is measured over an attractor it explores.
    Chaotic,
    /// `(lambda + z se) T <= -min_lyapunov_times`: nearby trajectories converge; the mask settles
    /// to a stable equilibrium (or another stable set) and gives no protection.
    Settles,
    /// Neither, and the trajectory crossed its box fewer than `min_crossings` times: the horizon
    /// is too short to tell.
    HorizonTooShort,
    /// Neither, though the trajectory crossed its box many times: a periodic or quasi-periodic
    /// orbit (`lambda` about 0), which gives no protection.
    Regular,
}

impl MaskDynamics {
    /// The name used in every output.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Chaotic => "chaotic",
            Self::Settles => "settles",
            Self::HorizonTooShort => "horizon-too-short",
            Self::Regular => "regular",
        }
    }

    /// Whether the box is evidence of a chaotic attractor (the only case a mask protects).
    pub fn is_chaotic(self) -> bool {
        self == Self::Chaotic
    }
}

impl Thresholds {
    /// The thresholds of `settings`.
    pub fn of(settings: &AttractorSettings) -> Self {
        Self {
            horizon: settings.horizon,
            confidence: settings.lyapunov_confidence,
            min_lyapunov_times: settings.min_lyapunov_times,
            min_crossings: settings.min_crossings,
        }
    }

    /// The reading of an exponent `exponent +- std_error` and a crossing count.
    pub fn read(&self, exponent: f64, std_error: f64, crossings: f64) -> MaskDynamics {
        let (t, z, need) = (self.horizon, self.confidence, self.min_lyapunov_times);
        if (exponent - z * std_error) * t >= need {
            MaskDynamics::Chaotic
        } else if (exponent + z * std_error) * t <= -need {
            MaskDynamics::Settles
        } else if crossings < self.min_crossings {
            MaskDynamics::HorizonTooShort
        } else {
            MaskDynamics::Regular
        }
    }
}

impl std::fmt::Display for LyapunovEstimate {
    /// The sentence every output quotes for the mask's dynamics.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let th = &self.thresholds;
        let (lam, se, z, need) = (self.exponent, self.std_error, th.confidence, th.min_lyapunov_times);
        let exp =
            format!("largest Lyapunov exponent {lam:.4} +- {se:.4} /s", lam = Number::of(lam), se = Number::of(se));
        match self.dynamics {
            MaskDynamics::Chaotic => write!(
                f,
                "chaotic: {exp}, so nearby trajectories separate by {:.1} e-foldings over the {} s horizon (at least {need} needed, at {z} standard errors); the trajectory crossed its box {:.0} times",
                Number::of(self.lyapunov_times),
                Number::of(th.horizon),
                Number::of(self.crossings),
                need = Number::of(need),
                z = Number::of(z)
            ),
            MaskDynamics::Settles => write!(
                f,
                "not chaotic: the mask settles ({exp}: nearby trajectories converge, by {:.1} e-foldings over the {} s horizon), so its output becomes predictable and the mask gives no protection; choose a chaotic mask",
                Number::of(-self.lyapunov_times),
                Number::of(th.horizon)
            ),
            MaskDynamics::HorizonTooShort => write!(
                f,
                "attractor.horizon = {} s is too short to have visited the attractor: the trajectory crossed its box {:.1} times (at least {} needed) and nearby trajectories separated by {:.2} e-foldings ({exp}; at least {need} needed); the box bounds phi on a piece of the trajectory, not on the attractor: lengthen the horizon",
                Number::of(th.horizon),
                Number::of(self.crossings),
                Number::of(th.min_crossings),
                Number::of(self.lyapunov_times),
                need = Number::of(need)
            ),
            MaskDynamics::Regular => write!(
                f,
                "not shown chaotic: over the {} s horizon the trajectory crossed its box {:.0} times, but nearby trajectories separated by only {:.2} e-foldings ({exp}; at least {need} needed at {z} standard errors): a periodic or quasi-periodic orbit, which is predictable and gives no protection (if the mask is chaotic after all, lengthen attractor.horizon)",
                Number::of(th.horizon),
                Number::of(self.crossings),
                Number::of(self.lyapunov_times),
                need = Number::of(need),
                z = Number::of(z)
            ),
        }
    }
}

/// The Jacobian of `Phi xi + phi(xi)` as its non-zero entries.
struct TangentField<'a> {
    mask: &'a MaskModel,
    /// `(row, column, d p_row / d xi_column)` for every entry of the polynomial part that is
    /// not identically zero.
    entries: Vec<(usize, usize, Polynomial)>,
    /// `(row, term)`: the elementary-function terms, whose gradients forward mode gives.
    elementary: Vec<(usize, Expr)>,
}

impl<'a> TangentField<'a> {
    fn new(mask: &'a MaskModel) -> Self {
        let jac = mask.phi.jacobian();
        let n = mask.nxi();
        let mut entries = Vec::new();
        for i in 0..n {
            for k in 0..n {
                let p = jac.entry(i, k);
                if !p.is_zero() {
                    entries.push((i, k, p.clone()));
                }
            }
        }
        let elementary = mask.phi.elementary_terms().map(|(i, e)| (i, e.clone())).collect();
        Self { mask, entries, elementary }
    }

    /// `y = (xi, u, s)`: writes `(f(xi), J u - q u, q)` into `dy`.
    fn eval(&self, y: &[f64], dy: &mut [f64], ju: &mut [f64]) {
        let n = self.mask.nxi();
        let (xi, u) = (&y[..n], &y[n..2 * n]);
        self.mask.vector_field(xi, &mut dy[..n]);
        for (i, j) in ju.iter_mut().enumerate() {
            *j = (0..n).map(|k| self.mask.phi_linear[(i, k)] * u[k]).sum();
        }
        for (i, k, p) in &self.entries {
            ju[*i] += p.eval(xi) * u[*k];
        }
        if !self.elementary.is_empty() {
            let mut g = vec![0.0; n];
            for (i, e) in &self.elementary {
                g.iter_mut().for_each(|v| *v = 0.0);
                e.gradient(xi, 1.0, &mut g);
                ju[*i] += g.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        let uu: f64 = u.iter().map(|v| v * v).sum();
        let q = if uu > 0.0 { u.iter().zip(ju.iter()).map(|(a, b)| a * b).sum::<f64>() / uu } else { 0.0 };
        for i in 0..n {
            dy[n + i] = ju[i] - q * u[i];
        }
        dy[2 * n] = q;
    }
}

/// Estimates the largest Lyapunov exponent of `mask` from `xi0` over the box's horizon (after
/// its transient), with `settings.lyapunov_blocks` blocks, and reads it
/// ([`Thresholds::read`]).
pub fn largest_lyapunov(mask: &MaskModel, settings: &AttractorSettings) -> Result<LyapunovEstimate, OdeError> {
    let n = mask.nxi();
    let field = TangentField::new(mask);
    let mut ju = vec![0.0; n];
    let mut y = Vec::with_capacity(2 * n + 1);
    y.extend_from_slice(&mask.xi0);
    // A generic tangent direction: unit weights with alternating signs, normalised.
    let unit = 1.0 / (n as f64).sqrt();
    y.extend((0..n).map(|i| if i % 2 == 0 { unit } else { -unit }));
    y.push(0.0);
    let (t0, horizon) = (settings.transient, settings.horizon);
    let blocks = settings.lyapunov_blocks.max(2);
    let block = horizon / blocks as f64;
    let ode = Dopri5Settings {
        rtol: settings.lyapunov_rtol,
        atol: settings.lyapunov_rtol,
        h_max: settings.max_step(),
        ..Dopri5Settings::default()
    };
    // s at the block boundaries t0, t0 + block, ..., t0 + horizon.
    let mut marks: Vec<f64> = Vec::with_capacity(blocks + 1);
    let mut path = 0.0;
    let mut sigma = vec![0.0_f64; n];
    let s_index = 2 * n;
    let steps = dopri5(
        |_, y, dy| field.eval(y, dy, &mut ju),
        0.0,
        &mut y,
        t0 + horizon,
        &ode,
        |step| {
            // A diverging mask is the box's error to report; stop here.
            let norm = step.y1[..n].iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() || norm > settings.divergence_bound {
                return Flow::Stop;
            }
            let h = step.t1 - step.t0;
            while marks.len() <= blocks {
                let tm = t0 + marks.len() as f64 * block;
                if tm > step.t1 + 1e-12 * horizon.max(1.0) {
                    break;
                }
                let th = if h > 0.0 { ((tm - step.t0) / h).clamp(0.0, 1.0) } else { 1.0 };
                marks.push(step.interpolate(s_index, th));
            }
            if step.t1 > t0 {
                // Path length of the part after the transient (chord of the step).
                let frac = if step.t0 < t0 { (step.t1 - t0) / h } else { 1.0 };
                let d: f64 = (0..n).map(|i| (step.y1[i] - step.y0[i]).powi(2)).sum::<f64>().sqrt();
                path += frac * d;
                for (s, y) in sigma.iter_mut().zip(step.y1) {
                    *s = s.max(y.abs());
                }
            }
            Flow::Continue
        },
    )?;
    while marks.len() <= blocks {
        // The end of the horizon is the integrator's last point.
        marks.push(y[s_index]);
    }
    let rates: Vec<f64> = marks.windows(2).map(|w| (w[1] - w[0]) / block).collect();
    let (mean, std_error) = crate::numerics::stats::mean_and_standard_error(&rates);
    let diameter = 2.0 * sigma.iter().map(|s| s * s).sum::<f64>().sqrt();
    let crossings = if diameter > 0.0 { path / diameter } else { 0.0 };
    let thresholds = Thresholds::of(settings);
    Ok(LyapunovEstimate {
        exponent: mean,
        std_error,
        blocks: rates,
        lyapunov_times: mean * horizon,
        crossings,
        dynamics: thresholds.read(mean, std_error, crossings),
        thresholds,
        steps,
    })
}
