//! Stage 5's main function: the synthesis at the design's `ell` in the design's form and
//! objective (or the check of a given gain), with the Lipschitz margins of both forms.

use super::certificate::Verified;
use super::feasibility::{MarginEvidence, SolveRoute, Solved, solve_feasibility};
use super::gain_margin::gain_margin;
use super::margin::{Margin, lipschitz_margin, margin_by_plan};
use super::min_gain::{MinGainResult, MinGainSkip, MuSearch, min_gain};
use super::mode_cap::{ModeCap, mode_cap};
use super::observer_lmi::ObserverLmi;
use super::plan::{Purpose, plan};
use super::settings::{LmiForm, LmiSettings, Objective};
use super::solve::Found;
use super::verdict::{Gain, Infeasibility, Outcome, Unverified, Verdict, gain_figures, gain_of};
use crate::analysis::CoordinateAnalysis;
use crate::numerics::linalg::NoConvergence;
use faer::Mat;
use serde::Serialize;
use std::time::Instant;

/// The other form's margin, when it was not computed: its LMI is above the comparison's size
/// limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct SkippedForm {
    /// The form.
    pub form: LmiForm,
    /// Its LMI's dimension.
    pub dim: usize,
    /// The largest dimension compared.
    pub max_dim: usize,
}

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
    /// The verdict and the route that settled it.
    #[serde(skip)]
    pub outcome: Outcome,
    /// The figures of a given gain, verified or not.
    pub given: Option<Gain>,
    /// The mu search of the min-gain objective, when its gain is the one kept.
    pub mu_search: Option<MuSearch>,
    /// Why the min-gain objective did not give the gain, when it was asked for and did not.
    pub min_gain_skipped: Option<MinGainSkip>,
    /// The cap the unobservable modes of `(Abar, Cbar)` put on the design form's `ell_max`
    /// (docs/method.md §3.5), when one applies.
    pub mode_cap: Option<ModeCap>,
    /// The exported gain's own margin (docs/method.md §2.8): the largest ell its fixed-gain LMI
    /// certifies, over ell; for a given gain, the design form's margin. `None` without a gain.
    pub gain_margin: Option<Margin>,
    /// Lipschitz margins (the LMI's headroom, the best over all gains): the design's form first, then the other form (unless skipped).
    pub margins: Vec<Margin>,
    /// The other form's margin, when it was not computed.
    pub skipped: Option<SkippedForm>,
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

    /// The gain the verdict is about (verified or contradicted), or a given gain's figures.
    pub fn gain(&self) -> Option<&Gain> {
        self.outcome.gain().or(self.given.as_ref())
    }
}

/// The verdict of a synthesis answer: a certificate gives its gain `P^-1 N`.
fn synthesised(lmi: &ObserverLmi, solved: Solved, settings: &LmiSettings) -> Result<Outcome, NoConvergence> {
    let verdict = match solved.found {
        Found::Certificate(cert) => feasible(lmi, cert, settings)?,
        other => unproved(other),
    };
    Ok(Outcome { verdict, route: solved.route })
}

fn feasible(lmi: &ObserverLmi, cert: Verified, settings: &LmiSettings) -> Result<Verdict, NoConvergence> {
    let l = gain_of(&cert).expect("a synthesis certificate has N");
    let gain = gain_figures(lmi, l, settings.bounded_real_tol)?;
    Ok(Verdict::Feasible { certificate: cert, gain })
}

/// The verdict of an answer without a certificate.
fn unproved(found: Found) -> Verdict {
    match found {
        Found::Certificate(_) => unreachable!("certificates are handled by the caller"),
        Found::Infeasible { dual, last_point } => Verdict::Infeasible(Infeasibility::Dual { dual, last_point }),
        Found::Unverified(point) => Verdict::Unverified(Unverified::CheckFailed(point)),
        Found::Failed(f) => Verdict::Failed(f),
    }
}

/// The check of a given gain `l`: feasible with its own figures, or, without a certificate and
/// with a closed loop that is not Hurwitz, infeasible by Lyapunov.
fn given_gain(solved: Solved, figures: &Gain) -> Outcome {
    let verdict = match solved.found {
        Found::Certificate(cert) => Verdict::Feasible { certificate: cert, gain: figures.clone() },
        // Lyapunov: P > 0 with P Acl + Acl' P < 0 exists only for a Hurwitz Acl.
        other if !figures.hurwitz => {
            let (last_point, dual) = match other {
                Found::Infeasible { dual, last_point } => (last_point, Some(dual)),
                Found::Unverified(point) => (Some(point), None),
                Found::Failed(f) => (f.last_point, f.dual),
                Found::Certificate(_) => unreachable!("matched above"),
            };
            Verdict::Infeasible(Infeasibility::NotHurwitz {
                slowest_pole: figures.slowest_pole,
                discrete: figures.discrete,
                last_point,
                dual,
            })
        }
        other => unproved(other),
    };
    Outcome { verdict, route: solved.route }
}

/// A second, independent test of every verified gain: a certificate at `ell` implies a Hurwitz
/// `Abar - Lbar Cbar` and `||E_in'(sI - Acl)^-1 E_out||_inf < 1 / ell` (bounded-real lemma).
/// A contradiction downgrades the verdict to "unverified".
fn consistent(out: Outcome, ell: f64) -> Outcome {
    let Outcome { verdict, route } = out;
    let verdict = match verdict {
        Verdict::Feasible { certificate, gain } if !gain.hurwitz => {
            Verdict::Unverified(Unverified::NotHurwitz { certificate: certificate.into_certificate(), gain })
        }
        Verdict::Feasible { certificate, gain } if gain.hinf.lower * ell >= 1.0 => {
            Verdict::Unverified(Unverified::BoundedReal { certificate: certificate.into_certificate(), gain, ell })
        }
        v => v,
    };
    Outcome { verdict, route }
}

/// A feasible synthesis whose exported gain's own LMI certifies less than `ell` is not verified:
/// the certificate was for `P^-1 N` in exact arithmetic, and the gain as exported does not carry it.
fn gain_checked(out: Outcome, gain_margin: Option<&Margin>, ell: f64) -> Outcome {
    let Outcome { verdict, route } = out;
    let verdict = match (verdict, gain_margin) {
        (Verdict::Feasible { certificate, gain }, Some(m)) if m.margin < 1.0 => {
            Verdict::Unverified(Unverified::GainMargin {
                certificate: certificate.into_certificate(),
                gain,
                ell,
                ell_max: m.ell_max_verified,
            })
        }
        (v, _) => v,
    };
    Outcome { verdict, route }
}

/// The certificate decides: when the answer at `ell` has no certificate (a solver failure, an
/// unverified point) but the design form's margin holds one, verified on the same LMI at
/// `gamma_max = ell_max^-2 <= gamma`, that certificate proves the LMI at the design's `gamma`
/// too: `gamma` enters the LMI only as the block `-gamma I`, so `M(gamma) = M(gamma_max) -
/// (gamma - gamma_max) diag(0, I) < 0` (docs/method.md §8.5). Checking it again at `gamma` itself
/// would only lose the proof to rounding when `gamma` is huge (a tiny `ell`: the tolerance grows
/// with `gamma`). The answer becomes feasible with that certificate's gain. An infeasibility
/// proof is never overridden (it would contradict the margin's certificate).
fn reconciled(
    out: Outcome,
    margin: &Margin,
    lmi: &ObserverLmi,
    given: Option<&Gain>,
    gamma: f64,
    settings: &LmiSettings,
) -> Result<Outcome, NoConvergence> {
    let open = matches!(out.verdict, Verdict::Failed(_) | Verdict::Unverified(Unverified::CheckFailed(_)));
    let Some(cert) = margin.certificate.clone().filter(|c| open && c.gamma <= gamma) else {
        return Ok(out);
    };
    let verdict = match given {
        Some(figures) => Verdict::Feasible { certificate: cert, gain: figures.clone() },
        None if cert.n.is_some() => feasible(lmi, cert, settings)?,
        None => return Ok(out),
    };
    let route = SolveRoute::Margin(MarginEvidence {
        ell_max_verified: margin.ell_max_verified,
        origin: margin.certificate_origin.as_str(),
        superseded: out.to_string(),
    });
    Ok(Outcome { verdict, route })
}

/// The verdict of the design's form, with the given gain's figures and the min-gain evidence.
struct FormOutcome {
    outcome: Outcome,
    given: Option<Gain>,
    mu_search: Option<MuSearch>,
    min_gain_skipped: Option<MinGainSkip>,
}

/// The verdict of the design's form: the given gain's check, the min-gain search or a
/// feasibility solve. The min-gain gain is kept only when it is smaller than the feasibility
/// gain (one more SDP); otherwise the reason it was not kept is recorded.
fn outcome(
    lmi: &ObserverLmi,
    base: &ObserverLmi,
    given: Option<&Mat<f64>>,
    gamma: f64,
    settings: &LmiSettings,
) -> Result<FormOutcome, NoConvergence> {
    let plain = |outcome| FormOutcome { outcome, given: None, mu_search: None, min_gain_skipped: None };
    Ok(match (given, settings.objective) {
        (Some(l), _) => {
            let solved = solve_feasibility(lmi, gamma, settings)?;
            // The user's gain: its figures are always shown, verified or not.
            let figures = gain_figures(base, l.clone(), settings.bounded_real_tol)?;
            FormOutcome { given: Some(figures.clone()), ..plain(given_gain(solved, &figures)) }
        }
        (None, Objective::MinGain) => {
            let searched = min_gain(lmi, gamma, settings)?;
            let feasibility = synthesised(lmi, solve_feasibility(lmi, gamma, settings)?, settings)?;
            match searched {
                MinGainResult::Applied(found) => {
                    let (cert, route, search) = *found;
                    let min = Outcome { verdict: feasible(lmi, cert, settings)?, route };
                    let norm = |o: &Outcome| o.feasible().map(|(_, g)| g.norm);
                    match (norm(&min), norm(&feasibility)) {
                        (Some(a), Some(b)) if a >= b => FormOutcome {
                            min_gain_skipped: Some(MinGainSkip::NotImproved { min_gain_norm: a, feasibility_norm: b }),
                            ..plain(feasibility)
                        },
                        _ => FormOutcome { mu_search: Some(search), ..plain(min) },
                    }
                }
                MinGainResult::NotApplied(why) => FormOutcome { min_gain_skipped: Some(why), ..plain(feasibility) },
            }
        }
        (None, Objective::Feasibility) => plain(synthesised(lmi, solve_feasibility(lmi, gamma, settings)?, settings)?),
    })
}

/// The gain the design's objective would export for `lmi` at `ell`, by the synthesis's own route
/// (a feasibility solve, or the min-gain search kept only when it improves on it), with its
/// figures; `None` unless a certificate was verified and the bounded-real test agrees. The
/// scaling search compares gains with it (docs/method.md §4.1).
pub fn design_gain(lmi: &ObserverLmi, ell: f64, settings: &LmiSettings) -> Result<Option<Gain>, NoConvergence> {
    let found = outcome(lmi, lmi, None, ell.powi(-2), settings)?.outcome;
    Ok(consistent(found, ell).feasible().map(|(_, g)| g.clone()))
}

/// What a synthesis reads, whatever the protocol: the LMI data of each form (continuous, or the
/// discrete delta form of the sampled design), the certified Lipschitz bound in the LMI's units
/// (`ell`, or `ell_h / h` in discrete time), and the unobservable modes that cap `ell_max`.
pub struct SynthesisProblem<'a> {
    /// The LMI of a form, before any gain is fixed.
    pub lmi_of: &'a dyn Fn(LmiForm) -> ObserverLmi,
    /// The certified Lipschitz bound, in the LMI's units.
    pub ell: f64,
    /// The unobservable modes of `(Abar, Cbar)` (docs/method.md §3.5); empty when not computed.
    pub modes: &'a [crate::numerics::pbh::UnobservableMode],
}

/// Whether `problem` has a verified gain in the design's form and objective (or `given` passes),
/// without the margins: the verdict of [`synthesize_problem`] when its solve settles it (a
/// certificate, a consistent bounded-real test, and the exported gain's own LMI holding at the
/// design's `ell`), `false` where only the margin's certificate could rescue it. Cheap enough to
/// ask at many sample periods (the `h_max` search); every `true` is a proof.
pub fn verifies(
    problem: &SynthesisProblem<'_>,
    settings: &LmiSettings,
    given: Option<&Mat<f64>>,
) -> Result<bool, NoConvergence> {
    let ell = problem.ell;
    let gamma = ell.powi(-2);
    let mut base = (problem.lmi_of)(settings.form);
    if ell == 0.0 {
        base.e_out.clear();
    }
    let lmi = given.map_or_else(|| base.clone(), |l| base.for_gain(l));
    let found = consistent(outcome(&lmi, &base, given, gamma, settings)?.outcome, ell);
    let Some((cert, gain)) = found.feasible() else { return Ok(false) };
    if given.is_some() || super::certificate::verify(&base.for_gain(&gain.l), &cert.p, None, gamma)?.passed().is_some()
    {
        return Ok(true);
    }
    Ok(gain_margin(&base, &gain.l, Some(&cert.p), ell, settings)?.margin >= 1.0)
}

/// Synthesises a gain for the coordinates in `coords` (or checks `given`), with the margins of
/// both forms: [`synthesize_problem`] on the continuous LMI of `coords`.
pub fn synthesize(
    coords: &CoordinateAnalysis,
    settings: &LmiSettings,
    given: Option<&Mat<f64>>,
) -> Result<Synthesis, NoConvergence> {
    let lmi_of =
        |form: LmiForm| ObserverLmi::new(&coords.system, &coords.mask.phi, form, settings.decay_rate, settings.eps);
    let problem = SynthesisProblem { lmi_of: &lmi_of, ell: coords.lipschitz.upper, modes: &coords.detectability.modes };
    synthesize_problem(&problem, settings, given)
}

/// The synthesis of `problem` in the design's form and objective (or the check of `given`),
/// with the margins of both forms, the exported gain's own margin, and the verdict: `Feasible`
/// only with a certificate that passed the independent check, a consistent bounded-real test
/// and an exported gain whose own LMI certifies at least `ell` (gain margin >= 1).
pub fn synthesize_problem(
    problem: &SynthesisProblem<'_>,
    settings: &LmiSettings,
    given: Option<&Mat<f64>>,
) -> Result<Synthesis, NoConvergence> {
    let started = Instant::now();
    let ell = problem.ell;
    let gamma = ell.powi(-2);
    let lmi_of = |form: LmiForm| {
        let mut l = (problem.lmi_of)(form);
        if ell == 0.0 {
            // No nonlinearity to dominate: the gamma block disappears.
            l.e_out.clear();
        }
        l
    };
    let with_gain = |base: &ObserverLmi| given.map_or_else(|| base.clone(), |l| base.for_gain(l));
    let base = lmi_of(settings.form);
    let lmi = with_gain(&base);
    let other = with_gain(&lmi_of(settings.form.other()));
    let comparison = plan(&other, Purpose::ComparisonMargin, &settings.plan);
    let skipped = comparison.skipped.map(|s| SkippedForm { form: other.form, dim: s.dim, max_dim: s.max_dim });
    // The margins and the verdict are independent: they run side by side (the margins of a
    // large LMI take as long as its verdict).
    let (margins, verdict) = std::thread::scope(|scope| {
        let margins = scope.spawn(|| -> Result<Vec<Margin>, NoConvergence> {
            let mut margins = vec![lipschitz_margin(&lmi, ell, settings)?];
            margins.extend(margin_by_plan(&other, ell, &comparison, settings)?);
            Ok(margins)
        });
        let verdict = outcome(&lmi, &base, given, gamma, settings);
        (margins.join().expect("the margin worker does not panic"), verdict)
    });
    let (margins, FormOutcome { outcome, given: given_figures, mu_search, min_gain_skipped }) = (margins?, verdict?);
    let outcome = reconciled(outcome, &margins[0], &lmi, given_figures.as_ref(), gamma, settings)?;
    let outcome = consistent(outcome, ell);
    let gain_margin = match (given, outcome.feasible()) {
        (Some(_), _) => Some(margins[0].clone()),
        (None, Some((cert, gain))) => Some(gain_margin(&base, &gain.l, Some(&cert.p), ell, settings)?),
        _ => None,
    };
    let outcome = gain_checked(outcome, gain_margin.as_ref(), ell);
    let mode_cap = mode_cap(&lmi, problem.modes);
    Ok(Synthesis {
        ell,
        gamma,
        form: settings.form,
        objective: settings.objective,
        decay_rate: settings.decay_rate,
        eps: settings.eps,
        given_gain: given.is_some(),
        outcome,
        given: given_figures,
        mu_search,
        min_gain_skipped,
        mode_cap,
        gain_margin,
        margins,
        skipped,
        seconds: started.elapsed().as_secs_f64(),
    })
}
