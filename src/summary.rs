//! The machine-readable summary of a synthesis (`synth --json`, `check --format json`, and the
//! figures the report quotes). It only rearranges results; it computes nothing.

use crate::attractor::MaskDynamics;
use crate::beta_search::{BetaSearch, DiagonalSearch};
use crate::design::{Design, LmiForm, Objective, ScalingMode};
use crate::lmi::mode_cap::ModeCap;
use crate::lmi::sdp::{InfeasibilityCertificate, SolverReport};
use crate::lmi::{CertificateOrigin, Hint, LmiStatus, MinGainSkip, MuSearch, RiccatiEvidence, Synthesis};
use crate::numerics::linalg::mat_to_rows;
use crate::numerics::pbh::Detectability;
use crate::record::SynthReport;
use serde::Serialize;

/// One form's margin.
#[derive(Clone, Debug, Serialize)]
pub struct MarginSummary {
    /// The form.
    pub form: LmiForm,
    /// Verified largest tolerable ell.
    pub ell_max: f64,
    /// The solver's estimate above it.
    pub ell_max_estimate: f64,
    /// `ell_max / ell`.
    pub margin: f64,
    /// `ell_max_estimate / ell`.
    pub margin_estimate: f64,
    /// The bracket is a lower bound only (gamma at the eps floor or below the solver's resolution).
    pub limited_by_eps: bool,
    /// The route that found the bracket (docs/method.md §8.5): "reduced-riccati" (the paper's
    /// form with `N`, `P11` and `P21` eliminated, decided by a bisection on a Riccati equation on
    /// `ker Cbar`, no SDP), "projected-sdp" (Clarabel on the LMI with `N` eliminated, the
    /// certificate's `N` built from `P`), "sdp" (Clarabel with `N` a variable, or a given gain),
    /// "riccati" (no SDP: the Riccati route's bisection below the eps floor, or for a given gain
    /// its bounded-real bracket) or "affine" (no gamma block).
    pub method: &'static str,
    /// Where the certificate behind `ell_max` came from.
    pub certificate: CertificateOrigin,
}

/// The LMI part.
#[derive(Clone, Debug, Serialize)]
pub struct LmiSummary {
    /// "feasible" | "infeasible" | "unverified" | "failed".
    pub status: LmiStatus,
    /// One sentence on the verdict.
    pub message: String,
    /// The form the gain comes from.
    pub form: LmiForm,
    /// The objective.
    pub objective: Objective,
    /// Whether a given gain was checked instead of synthesised.
    pub given_gain: bool,
    /// Strictness margin.
    pub eps: f64,
    /// Certified decay rate alpha.
    pub decay_rate: f64,
    /// Certified Lipschitz bound used.
    pub ell: f64,
    /// Largest eigenvalue of the assembled LMI (NaN when there is no point).
    pub max_eig_lmi: f64,
    /// Smallest eigenvalue of P.
    pub min_eig_p: f64,
    /// Rounding allowance on the LMI eigenvalues.
    pub tol_lmi: f64,
    /// Verified largest tolerable ell of the design's form.
    pub ell_max: f64,
    /// The solver's estimate of it.
    pub ell_max_estimate: f64,
    /// `ell_max / ell` of the design's form: the LMI's headroom, the best over all gains.
    pub margin: f64,
    /// Both forms' headroom, the design's first.
    pub margins: Vec<MarginSummary>,
    /// The exported gain's own margin (its fixed-gain LMI; docs/method.md §2.8), which
    /// `check`'s `min_margin` gates; null without a gain.
    pub gain_margin: Option<MarginSummary>,
    /// Why the other form's margin was not computed, when it was not.
    pub other_form_skipped: Option<String>,
    /// Clarabel's report of the design's solve (null when the Riccati route settled it).
    pub solver: Option<SolverReport>,
    /// The Riccati route's evidence when it found the certificate (then no SDP was solved).
    pub riccati: Option<RiccatiEvidence>,
    /// The checked infeasibility certificate, when there is one.
    pub infeasibility: Option<InfeasibilityCertificate>,
    /// The mu search of the min-gain objective, when its gain is the one kept.
    pub mu_search: Option<MuSearch>,
    /// Why the min-gain objective did not give the gain, when it was asked for and did not.
    pub min_gain_not_applied: Option<MinGainSkip>,
    /// The cap the unobservable modes put on this form's `ell_max` (docs/method.md §3.5).
    pub mode_cap: Option<ModeCap>,
}

/// The gain part.
#[derive(Clone, Debug, Serialize)]
pub struct GainSummary {
    /// `Lbar` as rows.
    #[serde(rename = "L")]
    pub l: Vec<Vec<f64>>,
    /// `||Lbar||_2`.
    pub norm: f64,
    /// Largest real part of the observer poles.
    pub slowest_pole: f64,
    /// Whether `Abar - Lbar Cbar` is Hurwitz.
    pub hurwitz: bool,
    /// Largest ell this gain is proved to tolerate (bounded-real test).
    pub ell_tolerated: f64,
}

/// The scaling part.
#[derive(Clone, Debug, Serialize)]
pub struct ScalingSummary {
    /// Diagonal of S.
    #[serde(rename = "S")]
    pub s: Vec<f64>,
    /// beta, when `S = diag(1, .., 1/beta, .., 1)`.
    pub beta: Option<f64>,
    /// 1-based coordinate divided by beta.
    pub coordinate: Option<usize>,
    /// The mode.
    pub mode: ScalingMode,
}

impl From<&crate::scaling::Scaling> for ScalingSummary {
    fn from(sc: &crate::scaling::Scaling) -> Self {
        Self { s: sc.s.clone(), beta: sc.beta, coordinate: sc.coordinate.map(|c| c + 1), mode: sc.mode }
    }
}

/// A given gain in the other scaling mode.
#[derive(Clone, Debug, Serialize)]
pub struct OtherModeSummary {
    /// That mode.
    pub mode: ScalingMode,
    /// Its verdict.
    pub status: LmiStatus,
    /// Why.
    pub message: String,
    /// Whether the gain makes `Abar - L Cbar` Hurwitz there.
    pub hurwitz: Option<bool>,
    /// Slowest pole there.
    pub slowest_pole: Option<f64>,
    /// Margin of the design's form there.
    pub margin: f64,
}

/// The mask's dynamics over the box's horizon (docs/method.md §10.2).
#[derive(Clone, Debug, Serialize)]
pub struct MaskSummary {
    /// "chaotic" | "settles" | "horizon-too-short" | "regular".
    pub dynamics: MaskDynamics,
    /// Largest Lyapunov exponent (1/s), the mean over the horizon's blocks.
    pub lyapunov_exponent: f64,
    /// Its standard error over the blocks (1/s).
    pub lyapunov_std_error: f64,
    /// `exponent * horizon`.
    pub lyapunov_times: f64,
    /// Box crossings over the horizon.
    pub crossings: f64,
    /// One sentence on it.
    pub message: String,
}

/// `synth --json`.
#[derive(Clone, Debug, Serialize)]
pub struct SynthSummary {
    /// Design name.
    pub design: String,
    /// SHA-256 of the design file.
    pub design_sha256: String,
    /// The data files the design's matrices were read from (key path, path as written, SHA-256);
    /// empty when every matrix is inline.
    pub design_data_files: Vec<crate::design::DataFile>,
    /// The design's verdict: `lmi.status`, except "unverified" when the mask is not shown
    /// chaotic over the box's horizon (`mask`).
    pub status: LmiStatus,
    /// The mask's dynamics, on which the box's evidence rests.
    pub mask: MaskSummary,
    /// The PBH test of `(Abar, Cbar)` in the design's coordinates.
    pub detectability: Detectability,
    /// The LMI.
    pub lmi: LmiSummary,
    /// The gain (absent when none was found).
    pub gain: Option<GainSummary>,
    /// Observer poles `[re, im]` (empty without a gain).
    pub observer_poles: Vec<[f64; 2]>,
    /// The scaling the gain is for.
    pub scaling: ScalingSummary,
    /// The one-coordinate scaling search, when one ran.
    pub beta_search: Option<BetaSearch>,
    /// The full-diagonal scaling search, when one ran.
    pub diagonal_search: Option<DiagonalSearch>,
    /// A given gain checked in the other scaling mode.
    pub other_mode: Option<OtherModeSummary>,
    /// What to change, or what was not applied (as `synth` prints them).
    pub hints: Vec<Hint>,
    /// What makes the verified design hard to deploy, each with its figure and limit.
    pub warnings: Vec<crate::lmi::usability::Finding>,
    /// The attractor stage's warnings (a design margin below the box estimate, a loose estimate).
    pub box_warnings: Vec<String>,
    /// Seconds spent in the synthesis stage.
    pub seconds: f64,
}

fn margins(s: &Synthesis) -> Vec<MarginSummary> {
    s.margins.iter().map(margin_summary).collect()
}

fn margin_summary(m: &crate::lmi::margin::Margin) -> MarginSummary {
    MarginSummary {
        form: m.form,
        ell_max: m.ell_max_verified,
        ell_max_estimate: m.ell_max_estimate,
        margin: m.margin,
        margin_estimate: m.margin_estimate,
        limited_by_eps: m.limited_by_eps,
        certificate: m.certificate_origin,
        method: m.route.as_str(),
    }
}

/// Builds the summary of a synthesis report.
pub fn synth_summary(design: &Design, r: &SynthReport) -> SynthSummary {
    let s = &r.synthesis;
    let out = &s.outcome;
    let cert = out.checked_point();
    let m = s.margin();
    let coords = r.analysis.design_coordinates();
    let lyap = &r.analysis.attractor.lyapunov;
    SynthSummary {
        design: design.name.clone(),
        design_sha256: design.source.sha256.clone(),
        design_data_files: design.source.data_files.clone(),
        status: r.status(),
        mask: MaskSummary {
            dynamics: lyap.dynamics,
            lyapunov_exponent: lyap.exponent,
            lyapunov_std_error: lyap.std_error,
            lyapunov_times: lyap.lyapunov_times,
            crossings: lyap.crossings,
            message: lyap.to_string(),
        },
        detectability: coords.detectability.clone(),
        lmi: LmiSummary {
            status: out.status(),
            message: out.to_string(),
            form: s.form,
            objective: s.objective,
            given_gain: s.given_gain,
            eps: s.eps,
            decay_rate: s.decay_rate,
            ell: s.ell,
            max_eig_lmi: cert.map_or(f64::NAN, |c| c.max_eig_lmi),
            min_eig_p: cert.map_or(f64::NAN, |c| c.min_eig_p),
            tol_lmi: cert.map_or(f64::NAN, |c| c.tol_lmi),
            ell_max: m.ell_max_verified,
            ell_max_estimate: m.ell_max_estimate,
            margin: m.margin,
            margins: margins(s),
            gain_margin: s.gain_margin.as_ref().map(margin_summary),
            other_form_skipped: s.skipped.map(|k| k.to_string()),
            solver: out.solver().cloned(),
            riccati: out.route.riccati().cloned(),
            infeasibility: out.dual().cloned(),
            mu_search: s.mu_search.clone(),
            min_gain_not_applied: s.min_gain_skipped.clone(),
            mode_cap: s.mode_cap.clone(),
        },
        gain: s.gain().map(|g| GainSummary {
            l: mat_to_rows(g.l.as_ref()),
            norm: g.norm,
            slowest_pole: g.slowest_pole,
            hurwitz: g.hurwitz,
            ell_tolerated: g.ell_tolerated,
        }),
        observer_poles: s.gain().map_or(Vec::new(), |g| g.poles.iter().map(|z| [z.re, z.im]).collect()),
        scaling: ScalingSummary::from(&coords.scaling),
        beta_search: r.beta_search.clone(),
        diagonal_search: r.diagonal_search.clone(),
        other_mode: r.other_mode.as_ref().map(|o| OtherModeSummary {
            mode: o.mode,
            status: o.synthesis.outcome.status(),
            message: o.synthesis.outcome.to_string(),
            hurwitz: o.synthesis.gain().map(|g| g.hurwitz),
            slowest_pole: o.synthesis.gain().map(|g| g.slowest_pole),
            margin: o.synthesis.margin().margin,
        }),
        hints: r.hints.clone(),
        warnings: r.findings.clone(),
        box_warnings: r.analysis.attractor.warnings.clone(),
        seconds: s.seconds,
    }
}
