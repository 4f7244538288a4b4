//! Stage 5: observer synthesis by the LMI of design-notes.md §2 with Clarabel, and the
//! independent verification of every answer.
//!
//! [`synthesize`] solves the design's form with the design's objective at the design's `ell`
//! (or checks a given gain), and always computes the Lipschitz margin of both forms. LMIs above
//! [`RICCATI_ABOVE_DIM`] try the Riccati route ([`riccati`]) before an SDP: the same independent
//! check decides, and the SDP still settles whatever the route does not find.

pub mod certificate;
pub mod margin;
pub mod min_gain;
pub mod observer_lmi;
pub mod projected;
pub mod reduced;
pub mod riccati;
pub mod sdp;
pub mod solve;
pub mod tradeoff;
pub mod unprotected;

pub use certificate::{Certificate, verify};
pub use margin::{Margin, lipschitz_margin};
pub use min_gain::{MuSearch, min_gain};
pub use observer_lmi::{Gamma, ObserverLmi};
pub use riccati::{RICCATI_ABOVE_DIM, RiccatiEvidence, riccati_certificate, riccati_outcome};
pub use solve::{Gain, LmiStatus, SolveOutcome, gain_figures, solve_lmi};
pub use unprotected::unprotected_gain;

use crate::analysis::CoordinateAnalysis;
use crate::design::{LmiForm, LmiSettings, Objective};
use crate::numerics::linalg::NoConvergence;
use faer::Mat;
use serde::Serialize;
use std::time::Instant;

/// Largest LMI dimension for which the other form's margin (the side-by-side comparison) is
/// still computed.
pub const OTHER_FORM_MAX_DIM: usize = 64;

/// The synthesis (or given-gain check) with its evidence.
#[derive(Clone, Debug, Serialize)]
pub struct Synthesis {
    /// The certified Lipschitz bound used, in the design's coordinates.
    pub ell: f64,
    /// `gamma = ell^-2`.
    pub gamma: f64,
    /// The form the gain comes from.
    pub form: LmiForm,
    /// The objective used.
    pub objective: Objective,
    /// Certified decay rate alpha.
    pub decay_rate: f64,
    /// Strictness margin eps.
    pub eps: f64,
    /// True when the design gave the gain (`[observer] L`) and it was checked, not synthesised.
    pub given_gain: bool,
    /// The verdict, the solver's report, the certificate and the gain.
    pub outcome: SolveOutcome,
    /// The mu search of the min-gain objective.
    pub mu_search: Option<MuSearch>,
    /// Lipschitz margins: the design's form first, then the other form (unless skipped).
    pub margins: Vec<Margin>,
    /// Why the other form's margin was not computed, when it was not.
    pub skipped: Option<String>,
    /// Wall time (s).
    pub seconds: f64,
}

impl Synthesis {
    /// The margin of the design's form.
    pub fn margin(&self) -> &Margin {
        &self.margins[0]
    }

    /// The margin of a given form.
    pub fn margin_of(&self, form: LmiForm) -> Option<&Margin> {
        self.margins.iter().find(|m| m.form == form)
    }
}

/// A second, independent test of every verified gain: a certificate at `ell` implies a Hurwitz
/// `Abar - Lbar Cbar` and `||E_in'(sI - Acl)^-1 E_out||_inf < 1 / ell` (bounded-real lemma).
/// A contradiction downgrades the verdict to "unverified".
fn consistent(mut out: SolveOutcome, ell: f64) -> SolveOutcome {
    if out.status != LmiStatus::Feasible {
        return out;
    }
    if let Some(g) = &out.gain {
        if !g.hurwitz {
            out.status = LmiStatus::Unverified;
            out.message = format!(
                "unverified: the certificate passed but Abar - L Cbar is not Hurwitz (slowest pole {:.3e})",
                g.slowest_pole
            );
        } else if g.hinf.lower * ell >= 1.0 {
            out.status = LmiStatus::Unverified;
            out.message = format!(
                "unverified: the certificate passed but the bounded-real test contradicts it (||H||_inf >= {:.6e} >= 1/ell = {:.6e})",
                g.hinf.lower,
                1.0 / ell
            );
        }
    }
    out
}

fn other(form: LmiForm) -> LmiForm {
    match form {
        LmiForm::Paper => LmiForm::Structured,
        LmiForm::Structured => LmiForm::Paper,
    }
}

/// The Riccati route's verified outcome for an LMI above [`RICCATI_ABOVE_DIM`] (where an SDP
/// costs seconds to minutes), `None` for smaller LMIs or when the route finds nothing.
pub(crate) fn riccati_first(lmi: &ObserverLmi, gamma: f64) -> Option<SolveOutcome> {
    if lmi.dim() > RICCATI_ABOVE_DIM { riccati_outcome(lmi, gamma) } else { None }
}

/// The feasibility verdict of `lmi` at `gamma`: the Riccati route first above
/// [`RICCATI_ABOVE_DIM`], the SDP ([`solve_lmi`]) otherwise or when the route finds nothing.
/// "Feasible" always means the independent check passed.
pub fn solve_feasibility(lmi: &ObserverLmi, gamma: f64) -> Result<SolveOutcome, NoConvergence> {
    match riccati_first(lmi, gamma) {
        Some(out) => Ok(out),
        None => Ok(solve_lmi(lmi, gamma, |_, _| {})?.0),
    }
}

/// Synthesises a gain for the coordinates in `coords` (or checks `given`), with the margins of
/// both forms.
pub fn synthesize(
    coords: &CoordinateAnalysis,
    settings: &LmiSettings,
    given: Option<&Mat<f64>>,
) -> Result<Synthesis, NoConvergence> {
    let started = Instant::now();
    let ell = coords.lipschitz.upper;
    let gamma = ell.powi(-2);
    let lmi_of = |form: LmiForm| {
        let mut l = ObserverLmi::new(&coords.system, &coords.mask.phi, form, settings.decay_rate, settings.eps);
        if ell == 0.0 {
            // No nonlinearity to dominate: the gamma block disappears.
            l.e_out.clear();
        }
        l
    };
    let forms = [settings.form, other(settings.form)];
    let mut margins = Vec::with_capacity(2);
    let mut outcome = None;
    let mut mu_search = None;
    let mut skipped = None;
    for (k, &form) in forms.iter().enumerate() {
        let base = lmi_of(form);
        let lmi = match given {
            Some(l) => base.for_gain(l),
            None => base.clone(),
        };
        let dim = lmi.dim();
        if k > 0 && dim > OTHER_FORM_MAX_DIM {
            skipped = Some(format!(
                "the {} form's margin is not computed: its LMI is {dim} x {dim} (more than {OTHER_FORM_MAX_DIM}), which the dense SDP path would take minutes for; the design's own form is solved",
                form.as_str()
            ));
            continue;
        }
        margins.push(lipschitz_margin(&lmi, ell)?);
        if k > 0 {
            continue;
        }
        let out = match (given, settings.objective) {
            (Some(l), _) => {
                let mut out = solve_feasibility(&lmi, gamma)?;
                // The user's gain: its figures are always shown, verified or not.
                let figures = gain_figures(&base, l.clone())?;
                if !figures.hurwitz && out.status != LmiStatus::Feasible {
                    // Lyapunov: P > 0 with P Acl + Acl' P < 0 exists only for a Hurwitz Acl.
                    out.status = LmiStatus::Infeasible;
                    out.message = format!(
                        "infeasible: Abar - L Cbar is not Hurwitz (an observer pole has real part {:.4e} >= 0), so no P > 0 can satisfy the LMI",
                        figures.slowest_pole
                    );
                }
                out.gain = Some(figures);
                out
            }
            (None, Objective::MinGain) => match min_gain(&lmi, gamma)? {
                Some((out, search)) => {
                    mu_search = Some(search);
                    out
                }
                None => solve_lmi(&lmi, gamma, |_, _| {})?.0,
            },
            (None, Objective::Feasibility) => solve_feasibility(&lmi, gamma)?,
        };
        outcome = Some(consistent(out, ell));
    }
    Ok(Synthesis {
        ell,
        gamma,
        form: settings.form,
        objective: settings.objective,
        decay_rate: settings.decay_rate,
        eps: settings.eps,
        given_gain: given.is_some(),
        outcome: outcome.expect("the design's form is solved"),
        mu_search,
        margins,
        skipped,
        seconds: started.elapsed().as_secs_f64(),
    })
}
