//! Stage 6: the digital protocol (docs/method.md §12). The sensor's mask runs as a map at the
//! network's sample period `h` and the receiver is a discrete-time Lipschitz observer. From the
//! design's coordinates this stage builds the sampled model ([`model::DiscreteModel`]), checks
//! that the map's orbit stays in the box the receiver clips to, bounds the Lipschitz constant
//! of the map's nonlinear part over that box (certified, by the branch and bound of stage 2 on
//! the exact polynomial), and computes the discrete LMI's margin (one more form for the margin
//! driver of stage 5, checked by the same independent verifier).

pub mod attacks;
pub mod describe;
pub mod h_max;
pub mod map_box;
pub mod model;
pub mod settings;
pub mod sim;

use crate::design::{DigitalProtocol, Plant};
use crate::lipschitz::{LipschitzBound, LipschitzSettings, lipschitz_bound};
use crate::lmi::observer_lmi::ObserverLmi;
use crate::lmi::settings::LmiForm;
use crate::lmi::{Gain, LmiSettings, LmiStatus, Margin, Synthesis, SynthesisProblem, synthesize_problem};
use crate::numerics::hinf::HinfNorm;
use crate::numerics::linalg::NoConvergence;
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
    #[error("{}: {model}", model_key(model))]
    Model {
        /// Why.
        #[from]
        model: ModelError,
    },
    /// A decomposition did not converge.
    #[error("numerical failure: {0}")]
    Numerics(NoConvergence),
    /// The sensor's orbit diverged.
    #[error("protocol.sample_time: the sensor's map diverges from xi0 at step {0} (h too large for the integrator?)")]
    Diverged(usize),
    /// A map mask's orbits never moved a coordinate: the box has zero width there.
    #[error(
        "mask.map: the map's box has zero width in {state} (its orbits stay at 0 there): the map is not chaotic from those starts; choose another map or xi0"
    )]
    ZeroBox {
        /// Name of the state (`xi1`, ... when the caller has no names).
        state: String,
    },
    /// The sensor map's nonlinear part overflows a double over the box.
    #[error("protocol.integrator: component {} of the sensor's map, phi_h: {source}", overflow_row(source) + 1)]
    Overflow {
        /// The Lipschitz stage's error.
        source: crate::lipschitz::LipschitzError,
    },
}

fn model_key(e: &ModelError) -> &'static str {
    match e {
        ModelError::Map(_) => "protocol.integrator",
        ModelError::Sampling(_) => "protocol.sample_time",
    }
}

fn overflow_row(e: &crate::lipschitz::LipschitzError) -> usize {
    match e {
        crate::lipschitz::LipschitzError::Overflow { row, .. } => *row,
        crate::lipschitz::LipschitzError::Numerics(_) => 0,
    }
}

impl From<NoConvergence> for DigitalError {
    fn from(e: NoConvergence) -> Self {
        Self::Numerics(e)
    }
}

impl From<crate::lipschitz::LipschitzError> for DigitalError {
    fn from(e: crate::lipschitz::LipschitzError) -> Self {
        match e {
            crate::lipschitz::LipschitzError::Numerics(n) => Self::Numerics(n),
            overflow => Self::Overflow { source: overflow },
        }
    }
}

impl DigitalError {
    /// Whether the design's input is what is wrong (exit 2): a map too large to expand, a
    /// sampled plant that overflows, a map whose orbits diverge, never move or overflow.
    pub fn is_input(&self) -> bool {
        !matches!(self, Self::Numerics(_))
    }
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

/// The receiver's gain, the synthesis's verified one, in the digital protocol's terms.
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
    /// on the unit circle, a certified bracket computed without the LMI (`ell_h` tolerated
    /// below `1 / upper`).
    pub bounded_real: HinfNorm,
    /// The exported gain's own margin: the largest `ell_h` its fixed-gain discrete LMI
    /// certifies, over `ell_h` (verified lower end, at least 1 for a verified gain;
    /// docs/method.md §2.8).
    pub gain_margin: f64,
    /// The gain was given by the design (`[observer] L`) rather than synthesised.
    pub given: bool,
    /// It is the min-gain search's (`[lmi] objective = "min-gain"`), smaller than the
    /// feasibility solve's.
    pub min_gain: bool,
}

impl DigitalGain {
    /// The digital view of the synthesis's verified gain `g` at period `h` (the LMI's units are
    /// `ell_h / h`; this gain's are `ell_h`).
    fn of(g: &Gain, synthesis: &Synthesis, h: f64, ell_h: f64) -> Self {
        let hinf = &g.hinf;
        Self {
            l: g.l.clone(),
            norm: g.norm,
            spectral_radius: g.slowest_pole,
            ell_certified: ell_h,
            bounded_real: HinfNorm { lower: hinf.lower / h, upper: hinf.upper / h, ..*hinf },
            gain_margin: synthesis.gain_margin.as_ref().map_or(0.0, |m| m.margin),
            given: synthesis.given_gain,
            min_gain: synthesis.mu_search.is_some(),
        }
    }
}

/// Why a digital design is not verified at its sample period. Each reason is one gate of the
/// verdict; a design is verified only when none applies.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum NotVerified {
    /// The discrete LMI at `ell_h` has no verified answer for the design's gain (synthesised,
    /// or `[observer] L`): the synthesis's verdict says why (`synthesis.outcome`).
    Lmi {
        /// The verdict's status.
        status: LmiStatus,
        /// Whether the gain was the design's own (`[observer] L`).
        given_gain: bool,
    },
    /// The sensor's orbit from `xi0` leaves the box the Lipschitz bound holds on.
    OrbitLeavesBox {
        /// `max_i |xi_i| / sigma_i` along the orbit.
        worst_ratio: f64,
    },
    /// The mask is not shown chaotic over the horizon: its box is a settling or periodic
    /// orbit's, and its output is predictable (no protection).
    NotChaotic,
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
    /// `ell` fields are in the delta form's units, `ell_h / h`): the synthesis's first margin.
    pub margin: Margin,
    /// Set when the LMI cannot be feasible for any gain ([`Obstruction`]).
    pub obstruction: Option<Obstruction>,
    /// The gain, when the synthesis verified one (its certificate at `ell_h` passed the
    /// independent check and its own margin is at least 1).
    pub gain: Option<DigitalGain>,
    /// Why the design is not verified (empty when it is).
    pub not_verified: Vec<NotVerified>,
    /// Verified: no reason in `not_verified`.
    pub feasible: bool,
    /// The synthesis (stage 5, the continuous protocol's own) on the discrete LMI: the verdict
    /// with its certificate, both forms' margins, the exported gain's own margin (not in JSON;
    /// `margin` and `gain` carry its figures).
    #[serde(skip)]
    pub synthesis: Synthesis,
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
    /// Whether the mask the box was measured on is shown chaotic (the attractor stage's
    /// Lyapunov test for a flow, the map's own for a map mask).
    pub chaotic: bool,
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

/// The parts of a digital design that do not need an SDP: the model, the box check and the
/// Lipschitz bound.
struct Prepared {
    model: DiscreteModel,
    box_check: BoxCheck,
    lipschitz: LipschitzBound,
}

fn prepare(cx: &Context<'_>, protocol: &DigitalProtocol) -> Result<Prepared, DigitalError> {
    let Context { plant, mask, sigma, span, settings, .. } = *cx;
    let model = DiscreteModel::new(plant, mask, protocol.sample_time, protocol.integrator, settings.map_terms)?;
    let box_check = check_box((mask, sigma), protocol, span, settings)?;
    let lipschitz = lipschitz_bound(&model.map.phi, sigma, &[], &LipschitzSettings::default())?;
    Ok(Prepared { model, box_check, lipschitz })
}

impl Prepared {
    /// The discrete LMI (delta form) of `form` for this model.
    fn lmi(&self, form: LmiForm, protocol: &DigitalProtocol, eps: f64) -> ObserverLmi {
        let rho_h = (protocol.spectral_radius, protocol.sample_time);
        ObserverLmi::discrete(&self.model.system, &self.model.map.phi, form, rho_h, eps)
    }

    /// The synthesis problem: the discrete LMI of each form, `ell = ell_h / h` (the delta form's
    /// units; the margin is a ratio, the same in both).
    fn problem<'a>(&self, lmi_of: &'a dyn Fn(LmiForm) -> ObserverLmi, h: f64) -> SynthesisProblem<'a> {
        SynthesisProblem { lmi_of, ell: self.lipschitz.upper / h, modes: &[] }
    }
}

/// The gates of the verdict: the synthesis's, the orbit against the box, the mask's chaos.
fn gates(synthesis: &Synthesis, box_check: &BoxCheck, chaotic: bool) -> Vec<NotVerified> {
    let mut out = Vec::new();
    let status = synthesis.outcome.status();
    if status != LmiStatus::Feasible {
        out.push(NotVerified::Lmi { status, given_gain: synthesis.given_gain });
    }
    if !box_check.inside {
        out.push(NotVerified::OrbitLeavesBox { worst_ratio: box_check.worst_ratio });
    }
    if !chaotic {
        out.push(NotVerified::NotChaotic);
    }
    out
}

/// Whether a digital design at `protocol`'s period verifies (every gate of [`digital_design`]'s
/// verdict, by the synthesis's solve alone: no margins), for the `h_max` search.
pub fn verifies(cx: &Context<'_>, protocol: &DigitalProtocol) -> Result<bool, DigitalError> {
    let p = prepare(cx, protocol)?;
    if !(p.box_check.inside && cx.chaotic) {
        return Ok(false);
    }
    let lmi_of = |form: LmiForm| p.lmi(form, protocol, cx.lmi.eps);
    Ok(crate::lmi::verifies(&p.problem(&lmi_of, protocol.sample_time), cx.lmi, cx.gain)?)
}

/// The digital stage in the context `cx` at the protocol's sample period: the model, the box
/// check, the certified `ell_h`, both discrete distances, and stage 5's synthesis on the
/// discrete LMI, with the verdict's gates.
pub fn digital_design(cx: &Context<'_>, protocol: &DigitalProtocol) -> Result<DigitalDesign, DigitalError> {
    let started = Instant::now();
    let h = protocol.sample_time;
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
    let lmi_of = |form: LmiForm| p.lmi(form, protocol, cx.lmi.eps);
    let synthesis = synthesize_problem(&p.problem(&lmi_of, h), cx.lmi, cx.gain)?;
    let gain = synthesis.outcome.feasible().map(|(_, g)| DigitalGain::of(g, &synthesis, h, p.lipschitz.upper));
    let not_verified = gates(&synthesis, &p.box_check, cx.chaotic);
    let obstruction = obstruction(&lmi_of(cx.lmi.form), &p.lipschitz, protocol.spectral_radius);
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
        margin: synthesis.margin().clone(),
        obstruction,
        gain,
        feasible: not_verified.is_empty(),
        not_verified,
        synthesis,
        model: p.model,
        seconds: started.elapsed().as_secs_f64(),
    })
}
