//! What to change when a design is not feasible: hints drawn from the synthesis (the margin, the
//! other form's margin, the scaling, the decay rate). The reasoning is here, with the stage that
//! owns it; `Display` words each hint for every output.

use super::settings::LmiForm;
use super::synthesis::Synthesis;
use crate::numerics::pbh::Detectability;
use crate::text::Number;
use serde::Serialize;
use std::fmt;

/// One hint.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "hint", rename_all = "kebab-case")]
pub enum Hint {
    /// The design's form tolerates less than the mask needs.
    MarginBelowOne {
        /// The form.
        form: LmiForm,
        /// Its verified `ell_max`.
        ell_max: f64,
        /// The mask's certified `ell`.
        ell: f64,
        /// `ell_max / ell`.
        margin: f64,
    },
    /// The other form has a margin above 1.
    OtherForm {
        /// The form.
        form: LmiForm,
        /// Its verified margin.
        margin: f64,
        /// The margin is a lower bound only.
        lower_bound: bool,
    },
    /// No scaling is used: scale the states whose equations carry `phi`.
    TryScaling {
        /// Their names.
        states: Vec<String>,
        /// The first one, 1-based.
        coordinate: usize,
    },
    /// A certified decay rate takes room from the Lipschitz margin.
    LowerDecayRate {
        /// The design's decay rate.
        decay_rate: f64,
    },
    /// `(Abar, Cbar)` is not detectable: an unobservable mode does not decay, so no gain, form,
    /// scaling or Lipschitz bound makes the LMI feasible.
    NotDetectable {
        /// The mode, `[re, im]`.
        eigenvalue: [f64; 2],
        /// Its direction, the states it lives on with their weights.
        direction: String,
    },
    /// An unobservable stable mode caps the tolerable ell below the mask's (docs/method.md §3.5).
    ModeCap {
        /// The mode, `[re, im]`.
        eigenvalue: [f64; 2],
        /// Its direction, the states it lives on with their weights.
        direction: String,
        /// The cap on `ell_max`.
        ell_max: f64,
        /// The mask's certified ell.
        ell: f64,
        /// The design's decay rate (part of the cap).
        decay_rate: f64,
    },
    /// The min-gain objective did not give the gain, so it is the feasibility gain; and why.
    MinGainNotApplied {
        /// Why.
        why: super::min_gain::MinGainSkip,
    },
}

/// Hints for `s` (none when it is feasible, except a note on the objective). `detectability` is
/// the PBH test in the design's coordinates; `scaled` says whether the design uses a scaling;
/// `phi_rows` are the mask states whose equations carry `phi` (0-based); `states` names the
/// extended state (mask states first).
pub fn hints(
    s: &Synthesis,
    detectability: &Detectability,
    scaled: bool,
    phi_rows: &[usize],
    states: &[String],
) -> Vec<Hint> {
    let mut out = Vec::new();
    if s.outcome.feasible().is_some() {
        if let Some(why) = &s.min_gain_skipped {
            out.push(Hint::MinGainNotApplied { why: why.clone() });
        }
        return out;
    }
    let m = s.margin();
    // A margin of at least 1 holds a certificate that decides the verdict (synthesis.rs), so
    // the design is not feasible for another reason and this hint would be false.
    if m.margin < 1.0 {
        out.push(Hint::MarginBelowOne { form: m.form, ell_max: m.ell_max_verified, ell: s.ell, margin: m.margin });
    }
    // A mode that does not decay rules out every form, scaling and decay rate: say so alone.
    if let Some(mode) = detectability.undetectable_modes().next() {
        out.push(Hint::NotDetectable {
            eigenvalue: mode.eigenvalue,
            direction: crate::text::direction(&mode.direction, states),
        });
        return out;
    }
    if let Some(cap) = s.mode_cap.as_ref().filter(|c| c.ell_max < s.ell) {
        out.push(Hint::ModeCap {
            eigenvalue: cap.eigenvalue,
            direction: crate::text::direction(&cap.direction, states),
            ell_max: cap.ell_max,
            ell: s.ell,
            decay_rate: s.decay_rate,
        });
    }
    if let Some(other) = s.margins.get(1).filter(|o| o.margin > 1.0) {
        out.push(Hint::OtherForm { form: other.form, margin: other.margin, lower_bound: other.limited_by_eps });
    }
    if !scaled && let Some(&k) = phi_rows.first() {
        let names = phi_rows.iter().map(|&i| states[i].clone()).collect();
        out.push(Hint::TryScaling { states: names, coordinate: k + 1 });
    }
    if s.decay_rate > 0.0 {
        out.push(Hint::LowerDecayRate { decay_rate: s.decay_rate });
    }
    out
}

impl fmt::Display for Hint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::MarginBelowOne { form, ell_max, ell, margin } => write!(
                f,
                "the {} form tolerates ell up to {ell_max:.4} (verified) but the mask needs ell = {ell:.4}: margin {margin:.3} < 1",
                form.as_str(),
                ell_max = Number::of(ell_max),
                ell = Number::of(ell),
                margin = Number::of(margin)
            ),
            Self::OtherForm { form, margin, lower_bound } => write!(
                f,
                "the {} form has margin {margin:.3}{}: set [lmi] form = \"{}\"",
                form.as_str(),
                if *lower_bound { " (a lower bound)" } else { "" },
                form.as_str(),
                margin = Number::of(margin)
            ),
            Self::TryScaling { states, coordinate } => write!(
                f,
                "try a coordinate scaling of the state(s) whose equations carry phi ({}): [scaling] search = {{ coordinate = {coordinate}, beta_min = 1.0, beta_max = 1000.0 }} with mode = \"mask\" or \"coordinates\"",
                states.join(", ")
            ),
            Self::LowerDecayRate { decay_rate } => {
                write!(
                    f,
                    "lower [lmi] decay_rate (now {decay_rate}): a smaller certified decay leaves more room",
                    decay_rate = Number::of(decay_rate)
                )
            }
            Self::NotDetectable { eigenvalue, direction } => write!(
                f,
                "(Abar, Cbar) is not detectable: the mode {} (direction {direction}) is unobservable and does not decay, so no gain, LMI form, scaling or smaller Lipschitz bound can make the design feasible; make that mode visible in the sent signal (Lambda v != 0 for its direction v) or change the mask",
                crate::text::eigenvalue(*eigenvalue)
            ),
            Self::ModeCap { eigenvalue, direction, ell_max, ell, decay_rate } => write!(
                f,
                "the unobservable mode {} (direction {direction}) caps the tolerable ell at {} in these coordinates (docs/method.md §3.5), below ell = {}: no gain does better; make that mode visible in the sent signal (Lambda v != 0){}",
                crate::text::eigenvalue(*eigenvalue),
                crate::text::num(*ell_max),
                crate::text::num(*ell),
                if *decay_rate > 0.0 { ", or lower the decay rate, which the cap subtracts" } else { "" }
            ),
            Self::MinGainNotApplied { why } => {
                write!(f, "objective min-gain not applied, so this is the feasibility gain: {why}")
            }
        }
    }
}
