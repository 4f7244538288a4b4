//! Stage 6: the digital protocol (docs/method.md §12). The sensor's mask runs as a map at the
//! network's sample period `h` and the receiver is a discrete-time Lipschitz observer. From the
//! design's coordinates this stage builds the sampled model ([`model::DiscreteModel`]), checks
//! that the map's orbit stays in the box the receiver clips to, bounds the Lipschitz constant
//! of the map's nonlinear part over that box (certified, by the branch and bound of stage 2 on
//! the exact polynomial), and computes the discrete LMI's margin (one more form for the margin
//! driver of stage 5, checked by the same independent verifier).

pub mod attacks;
pub mod h_max;
pub mod map_box;
pub mod model;
pub mod settings;
pub mod sim;

use crate::design::{DigitalProtocol, Plant};
use crate::lipschitz::{LipschitzBound, LipschitzSettings, lipschitz_bound};
use crate::lmi::min_gain::MinGainResult;
use crate::lmi::observer_lmi::ObserverLmi;
use crate::lmi::settings::Objective;
use crate::lmi::verdict::gain_of;
use crate::lmi::{LmiSettings, Margin, lipschitz_margin, solve_feasibility};
use crate::numerics::linalg::{NoConvergence, eigenvalues, spectral_norm};
use crate::system::MaskModel;
use faer::Mat;
use model::{DiscreteModel, ModelError, SensorStep};
use serde::Serialize;
use settings::DigitalSettings;
use std::time::Instant;

/// Why the digital stage could not answer.
#[derive(Debug, thiserror::Error)]
pub enum DigitalError {
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A decomposition did not converge.
    #[error(transparent)]
    Numerics(#[from] NoConvergence),
    /// The sensor's orbit diverged.
    #[error("the sensor's map diverges from xi0 at step {0} (h too large for the integrator?)")]
    Diverged(usize),
}

/// The sensor's orbit against the box the receiver clips to.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxCheck {
    /// Map steps taken from `xi0` (the attractor stage's transient and horizon at `h`).
    pub steps: usize,
    /// Largest `|xi_i|` along the orbit after the transient, per coordinate.
    pub maxima: Vec<f64>,
    /// `max_i maxima_i / sigma_i`: at most 1 when the orbit stayed inside.
    pub worst_ratio: f64,
    /// Whether it did (then the Lipschitz bound over the box holds along the orbit measured).
    pub inside: bool,
}

/// The receiver's gain `L = P^-1 N` from a verified certificate of the LMI at the design's
/// `ell_h`.
#[derive(Clone, Debug, Serialize)]
pub struct DigitalGain {
    /// `Lbar` (n x ny).
    #[serde(rename = "L", serialize_with = "crate::serialize::mat")]
    pub l: Mat<f64>,
    /// `||Lbar||_2`.
    pub norm: f64,
    /// Spectral radius of `Abar_d - Lbar Cbar` (below 1: the linear part of the error decays),
    /// computed from the eigenvalues, a check beside the LMI's.
    pub spectral_radius: f64,
    /// The Lipschitz constant `ell_h` its certificate covers (the certified bound's upper end).
    pub ell_certified: f64,
    /// The gain's own discrete bounded-real norm `||E_in' (zI - Acl / rho)^-1 E_out / rho||_inf`
    /// on the unit circle, a certified bracket computed without the LMI.
    pub bounded_real: crate::numerics::hinf::HinfNorm,
    /// The exported gain's margin, `1 / (ell_h ||.||_inf upper)`: it tolerates any Lipschitz
    /// constant up to this multiple of `ell_h` (certified lower end; 0 when not stable).
    pub gain_margin: f64,
    /// The gain was given by the design (`[observer] L`) rather than synthesised.
    pub given: bool,
    /// It is the min-gain search's (`[lmi] objective = "min-gain"`), smaller than the
    /// feasibility solve's.
    pub min_gain: bool,
}

/// A closed-form reason why the discrete LMI has no solution for any gain (docs/method.md §12):
/// when every row the nonlinearity enters (`E_out`) is also one of its inputs (`E_in`), a
/// decrease `|e+|_P < rho |e|_P` against every `|w| <= ell_h |E_in' e|` needs `ell_h < rho`, in
/// both forms, whatever `P` and `L`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Obstruction {
    /// The certified Lipschitz bound the LMI uses.
    pub ell_h: f64,
    /// The spectral-radius bound.
    pub rho: f64,
    /// The attained lower end of the Lipschitz bracket is at least `rho` too: no tighter
    /// Lipschitz bound over this box can remove the obstruction.
    pub attained: bool,
}

/// The obstruction of `lmi` at the bracket `lipschitz`, if any.
fn obstruction(lmi: &ObserverLmi, lipschitz: &LipschitzBound, rho: f64) -> Option<Obstruction> {
    let nested = lmi.e_out.iter().all(|i| lmi.e_in.contains(i));
    (nested && lipschitz.upper >= rho).then_some(Obstruction {
        ell_h: lipschitz.upper,
        rho,
        attained: lipschitz.lower >= rho,
    })
}

/// What the digital stage found for one sample period.
#[derive(Clone, Debug, Serialize)]
pub struct DigitalDesign {
    /// The sample period (s).
    pub sample_time: f64,
    /// The map's integrator.
    pub integrator: crate::poly::map::Integrator,
    /// The spectral-radius bound `rho` the LMI was built with (`[protocol] spectral_radius`).
    pub spectral_radius_bound: f64,
    /// Highest degree of `phi_h`.
    pub map_degree: u32,
    /// Terms of `phi_h`'s polynomial part, over its components.
    pub map_terms: usize,
    /// Elementary-function terms of `phi_h` (abs, tanh, ...), over its components.
    pub map_elementary_terms: usize,
    /// The orbit against the box.
    pub box_check: BoxCheck,
    /// Certified bracket of `phi_h`'s Lipschitz constant over the box.
    pub lipschitz: LipschitzBound,
    /// Certified bracket on the discrete distance to unobservability of `(Abar_d, Cbar)`,
    /// `min over |z| = 1 of sigma_min([z I - Abar_d; Cbar])` (a screening figure, as in
    /// continuous time: the LMI decides).
    pub unobservability: crate::numerics::lipschitz1d::Bracket1d,
    /// The same by the second, independent method (level sets of the Cayley-transformed
    /// pencil); `None` when its unit-circle test could not be resolved numerically.
    pub unobservability_level_set: Option<crate::numerics::lipschitz1d::Bracket1d>,
    /// Whether the two brackets overlap (they must, up to rounding).
    pub unobservability_agree: Option<bool>,
    /// The discrete LMI's margin in the design's form, relative to `lipschitz.upper` (its
    /// `ell` fields are in the delta form's units, `ell_h / h`).
    pub margin: Margin,
    /// Set when the LMI cannot be feasible for any gain ([`Obstruction`]).
    pub obstruction: Option<Obstruction>,
    /// The gain, when the certificate at `ell_h` passed the independent check.
    pub gain: Option<DigitalGain>,
    /// Verified: the certificate at `ell_h` passed the independent check and the orbit stayed
    /// in the box.
    pub feasible: bool,
    /// The model (not in JSON).
    #[serde(skip)]
    pub model: DiscreteModel,
    /// Wall time (s).
    pub seconds: f64,
}

/// Everything a digital design reads besides its protocol: the plant, the mask in the design's
/// coordinates (the scaled ones when it scales) and the box the receiver clips to, the attractor
/// stage's transient and horizon (s), and the settings.
#[derive(Clone, Copy)]
pub struct Context<'a> {
    /// The plant.
    pub plant: &'a Plant,
    /// The mask (a flow, or for [`crate::poly::map::Integrator::Map`] the map itself).
    pub mask: &'a MaskModel,
    /// The box's half-widths.
    pub sigma: &'a [f64],
    /// The attractor stage's transient and horizon (s), the box check's span.
    pub span: (f64, f64),
    /// The LMI settings (form, eps, solver).
    pub lmi: &'a LmiSettings,
    /// The digital stage's settings.
    pub settings: &'a DigitalSettings,
    /// A given extended gain to check instead of synthesising (`[observer] L`).
    pub gain: Option<&'a Mat<f64>>,
}

/// Runs the sensor's map from `mask.xi0` over `transient + horizon` seconds and compares its
/// maxima after the transient with `sigma`.
fn check_box(
    (mask, sigma): (&MaskModel, &[f64]),
    p: &DigitalProtocol,
    span: (f64, f64),
    settings: &DigitalSettings,
) -> Result<BoxCheck, DigitalError> {
    let h = p.sample_time;
    let (transient, total) = ((span.0 / h).ceil() as usize, ((span.0 + span.1) / h).ceil() as usize);
    let steps = total.min(settings.box_check_steps);
    let mut step = SensorStep::new(mask, h, p.integrator);
    let mut xi = mask.xi0.clone();
    let mut maxima = vec![0.0f64; xi.len()];
    for k in 0..steps {
        step.step(&mut xi);
        if !xi.iter().all(|v| v.is_finite() && v.abs() < 1e12) {
            return Err(DigitalError::Diverged(k + 1));
        }
        if k >= transient.min(steps / 2) {
            maxima.iter_mut().zip(&xi).for_each(|(m, v)| *m = m.max(v.abs()));
        }
    }
    let worst_ratio = maxima.iter().zip(sigma).map(|(m, s)| m / s).fold(0.0, f64::max);
    Ok(BoxCheck { steps, maxima, worst_ratio, inside: worst_ratio <= 1.0 })
}

/// The parts of a digital design that do not need an SDP: the model, the box check, the
/// Lipschitz bound and the LMI's data.
struct Prepared {
    model: DiscreteModel,
    box_check: BoxCheck,
    lipschitz: LipschitzBound,
    lmi: ObserverLmi,
}

fn prepare(cx: &Context<'_>, protocol: &DigitalProtocol) -> Result<Prepared, DigitalError> {
    let Context { plant, mask, sigma, span, lmi, settings, .. } = *cx;
    let h = protocol.sample_time;
    let model = DiscreteModel::new(plant, mask, h, protocol.integrator, settings.map_terms)?;
    let box_check = check_box((mask, sigma), protocol, span, settings)?;
    let lipschitz = lipschitz_bound(&model.map.phi, sigma, &[], &LipschitzSettings::default())?;
    // The delta form's Lipschitz constant is ell_h / h; the margin is a ratio, the same in both.
    let lmi = ObserverLmi::discrete(&model.system, &model.map.phi, lmi.form, (protocol.spectral_radius, h), lmi.eps);
    Ok(Prepared { model, box_check, lipschitz, lmi })
}

/// The gain of a verified certificate of `p`'s LMI at its own `ell_h`: a feasibility solve
/// (the interior point's central solution, as the continuous synthesis does), not the margin's
/// certificate, which sits at the boundary of the feasible set with the slowest error decay.
/// A given gain is checked instead: the LMI in `P` alone for it must verify.
fn certified_gain(
    p: &Prepared,
    h: f64,
    (lmi, given): (&LmiSettings, Option<&Mat<f64>>),
) -> Result<Option<Mat<f64>>, DigitalError> {
    let gamma = (p.lipschitz.upper / h).powi(-2);
    Ok(match given {
        Some(l) => solve_feasibility(&p.lmi.for_gain(l), gamma, lmi)?.found.into_verified().map(|_| l.clone()),
        None => solve_feasibility(&p.lmi, gamma, lmi)?.found.into_verified().as_ref().and_then(gain_of),
    })
}

/// [`certified_gain`] with its evidence: the norm, the spectral radius and the gain's own
/// bounded-real margin.
fn design_gain(
    p: &Prepared,
    h: f64,
    (lmi, given): (&LmiSettings, Option<&Mat<f64>>),
    settings: &DigitalSettings,
) -> Result<Option<DigitalGain>, DigitalError> {
    let Some(l) = certified_gain(p, h, (lmi, given))? else { return Ok(None) };
    // The design's objective: the min-gain search's gain, kept only when it is smaller.
    let mut min_gain = false;
    let l = if given.is_none() && lmi.objective == Objective::MinGain {
        let gamma = (p.lipschitz.upper / h).powi(-2);
        match crate::lmi::min_gain::min_gain(&p.lmi, gamma, lmi)? {
            MinGainResult::Applied(found) => match gain_of(&found.0) {
                Some(m) if spectral_norm(m.as_ref())? < spectral_norm(l.as_ref())? => {
                    min_gain = true;
                    m
                }
                _ => l,
            },
            MinGainResult::NotApplied(_) => l,
        }
    } else {
        l
    };
    let a_cl = &p.model.system.a_bar - &l * &p.model.system.c_bar;
    let spectral_radius = eigenvalues(a_cl.as_ref())?.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let bounded_real = p.lmi.bounded_real_norm_discrete(a_cl.as_ref(), settings.hinf_rel_tol)?;
    let gain_margin = if bounded_real.upper.is_finite() && bounded_real.upper > 0.0 {
        1.0 / (p.lipschitz.upper * bounded_real.upper)
    } else {
        0.0
    };
    Ok(Some(DigitalGain {
        norm: spectral_norm(l.as_ref())?,
        l,
        spectral_radius,
        ell_certified: p.lipschitz.upper,
        bounded_real,
        gain_margin,
        given: given.is_some(),
        min_gain,
    }))
}

/// Whether a digital design at `protocol`'s period verifies (the box check and the
/// certificate at `ell_h`; no margin), for the `h_max` search.
pub fn verifies(cx: &Context<'_>, protocol: &DigitalProtocol) -> Result<bool, DigitalError> {
    let p = prepare(cx, protocol)?;
    Ok(p.box_check.inside && certified_gain(&p, protocol.sample_time, (cx.lmi, cx.gain))?.is_some())
}

/// The digital stage in the context `cx` at the protocol's sample period.
pub fn digital_design(cx: &Context<'_>, protocol: &DigitalProtocol) -> Result<DigitalDesign, DigitalError> {
    let started = Instant::now();
    let (h, lmi) = (protocol.sample_time, cx.lmi);
    let p = prepare(cx, protocol)?;
    let sys = &p.model.system;
    let (a_d, c_bar, tol) = (sys.a_bar.as_ref(), sys.c_bar.as_ref(), cx.settings.distance_tol);
    let unobservability = crate::unobservability::circle_distance(a_d, c_bar, tol)?;
    // A numerical failure of the second method leaves it unresolved, not the design failed.
    let unobservability_level_set = crate::unobservability::circle_distance_level_set(a_d, c_bar, tol).ok().flatten();
    let unobservability_agree = unobservability_level_set.as_ref().map(|b| {
        let slack = 1e-12 * (1.0 + b.upper);
        b.lower <= unobservability.upper + slack && unobservability.lower <= b.upper + slack
    });
    let margin = lipschitz_margin(&p.lmi, p.lipschitz.upper / h, lmi)?;
    let gain = design_gain(&p, h, (lmi, cx.gain), cx.settings)?;
    let feasible = p.box_check.inside && gain.is_some();
    let obstruction = obstruction(&p.lmi, &p.lipschitz, protocol.spectral_radius);
    Ok(DigitalDesign {
        sample_time: h,
        integrator: protocol.integrator,
        spectral_radius_bound: protocol.spectral_radius,
        map_degree: p.model.map.phi.degree(),
        map_terms: p.model.map.phi.components().iter().map(|q| q.terms().len()).sum(),
        map_elementary_terms: p.model.map.phi.elementary().iter().map(Vec::len).sum(),
        box_check: p.box_check,
        lipschitz: p.lipschitz,
        unobservability,
        unobservability_level_set,
        unobservability_agree,
        margin,
        obstruction,
        gain,
        feasible,
        model: p.model,
        seconds: started.elapsed().as_secs_f64(),
    })
}
