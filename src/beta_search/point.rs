//! The scaling search's settings and results: a point, and one line (one coordinate varied).

use crate::design::{LmiSettings, ScalingMode, SearchObjective};
use crate::lipschitz::LipschitzSettings;
use crate::scaling::Scaling;
use crate::text::Number;
use serde::Serialize;

/// The scaling search's settings: the LMI's and the Lipschitz bound's, and its own tolerances.
#[derive(Clone, Debug, PartialEq)]
pub struct BetaSearchSettings {
    /// The LMI stage's settings (the design's).
    pub lmi: LmiSettings,
    /// The Lipschitz bound's settings at each beta.
    pub lipschitz: LipschitzSettings,
    /// Width of the `delta_jw` bracket reported beside each point (default 1e-6).
    pub delta_tol: f64,
    /// Tolerance of the Brent refinement on `ln beta` (default 1e-3).
    pub brent_tol: f64,
    /// Steps of the Brent refinement (default 20).
    pub brent_steps: u64,
    /// A point is eligible for the choice when its verified margin is at least this fraction of
    /// its estimate (default 0.99, the margin routes' `accept_ratio`). A looser bracket's
    /// verified end depends on which certificate passed, and moves with rounding (measured on
    /// sprott-f-dcmotor: 178 to 505 under few-ulp changes of the design's matrices).
    pub resolved_ratio: f64,
    /// The smallest grid beta whose margin (or, for the gain objective, `1 / ||L||`) is within
    /// this fraction of the best is chosen (default 0.02: the margins of a plateau differ by up
    /// to 1 % from beta to beta). The full-diagonal search moves a coordinate only for a gain of
    /// more than this fraction.
    pub choice_tol: f64,
    /// Worker threads for the grid points (default: the cores available). The points are
    /// independent and the result does not depend on the count.
    pub threads: usize,
}

impl BetaSearchSettings {
    /// The defaults around the design's LMI settings.
    pub fn new(lmi: &LmiSettings) -> Self {
        Self {
            lmi: lmi.clone(),
            lipschitz: LipschitzSettings::default(),
            delta_tol: 1e-6,
            brent_tol: 1e-3,
            brent_steps: 20,
            resolved_ratio: 0.99,
            choice_tol: 0.02,
            threads: crate::parallel::available_threads(),
        }
    }
}

/// One point of the search curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BetaPoint {
    /// The scaling factor.
    pub beta: f64,
    /// Certified `ell` in the scaled coordinates.
    pub ell: f64,
    /// Verified margin `ell_max_verified / ell` of the design's LMI form.
    pub margin: f64,
    /// The solver's estimate `ell_max_estimate / ell`.
    pub margin_estimate: f64,
    /// Whether the margin is a lower bound only (gamma at its eps floor).
    pub limited_by_eps: bool,
    /// Whether the bracket is resolved (verified end within `resolved_ratio` of the estimate),
    /// which makes the point eligible for the choice.
    pub resolved: bool,
    /// Whether the point is on the search's log grid (else the refinement's).
    pub on_grid: bool,
    /// Certified lower bound on `delta_jw` of the scaled pair.
    pub delta_lower: f64,
    /// Attained `delta_jw` of the scaled pair.
    pub delta_upper: f64,
    /// For the gain objective, at a point whose verified margin reaches the target: `||L||` of
    /// the gain the design's objective exports there (verified). `None` otherwise.
    pub gain_norm: Option<f64>,
}

/// One line of the search: one coordinate varied, the others held.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BetaSearch {
    /// 0-based coordinate divided by beta.
    pub coordinate: usize,
    /// Scaling mode.
    pub mode: ScalingMode,
    /// What was optimised.
    pub objective: SearchObjective,
    /// The diagonal of `S` at the chosen beta (the held coordinates as given, 1 for a
    /// one-coordinate search).
    #[serde(rename = "S")]
    pub s: Vec<f64>,
    /// Every point evaluated, sorted by beta.
    pub points: Vec<BetaPoint>,
    /// The chosen beta: the smallest grid beta whose resolved margin is within `choice_tol` of
    /// the best resolved margin (the refinement's best when no grid point is); for the gain
    /// objective, the smallest grid beta whose `||L||` is within `choice_tol` of the smallest
    /// among the points that reach the target margin.
    pub beta: f64,
    /// Its margin.
    pub margin: f64,
    /// Its exported gain's `||L||` (the gain objective only).
    pub gain_norm: Option<f64>,
    /// The gain objective found no point whose verified margin reaches the target, and the
    /// margin chose instead.
    pub target_unmet: bool,
    /// The best point by the objective: the best resolved margin (the chosen one when it is set
    /// by the eps floor), or the smallest `||L||`; the chosen point is within `choice_tol` of it.
    pub best_margin: f64,
    /// The beta of the best point.
    pub best_beta: f64,
    /// The best point's `||L||` (the gain objective only).
    pub best_gain_norm: Option<f64>,
    /// The tolerance of the choice (`BetaSearchSettings::choice_tol`).
    pub choice_tol: f64,
    /// The eligibility ratio (`BetaSearchSettings::resolved_ratio`).
    pub resolved_ratio: f64,
    /// Points whose bracket was not resolved (not eligible).
    pub unresolved: usize,
    /// The largest verified margin among them (0 if none): a certified figure, but not a
    /// reproducible one.
    pub unresolved_best: f64,
    /// Whether the chosen beta is the best point and an end of the search range (the objective
    /// may go on improving beyond it).
    pub at_range_end: bool,
    /// Wall time (s).
    pub seconds: f64,
}

impl BetaSearch {
    /// The chosen point.
    pub fn chosen(&self) -> &BetaPoint {
        self.points.iter().find(|p| p.beta == self.beta).expect("the chosen beta is one of the points")
    }

    /// The scaling the search chose.
    pub fn scaling(&self) -> Scaling {
        let one = self.s.iter().enumerate().all(|(i, &v)| i == self.coordinate || v == 1.0);
        match one {
            true => Scaling::beta(self.s.len(), self.coordinate, self.beta, self.mode),
            false => Scaling { s: self.s.clone(), mode: self.mode, beta: None, coordinate: None },
        }
    }

    /// How the choice was made and how stable its figure is, in one sentence for the text
    /// output and the report.
    pub fn choice_note(&self) -> String {
        let num = crate::text::num;
        let mut s = match (self.objective, self.gain_norm) {
            (SearchObjective::Gain { target_margin }, Some(norm)) => {
                let n = self.points.iter().filter(|p| p.gain_norm.is_some()).count();
                let best = self.best_gain_norm.unwrap_or(norm);
                if self.beta == self.best_beta {
                    format!(
                        "the smallest ||L|| ({}) among the {n} point(s) whose verified margin is at least the target {}",
                        num(norm),
                        num(target_margin)
                    )
                } else {
                    format!(
                        "the smallest grid beta whose ||L|| ({}) is within {:.0} % of the smallest ({} at beta = {}) among the {n} point(s) whose verified margin is at least the target {}",
                        num(norm),
                        Number::of(100.0 * self.choice_tol),
                        num(best),
                        num(self.best_beta),
                        num(target_margin)
                    )
                }
            }
            (objective, _) => {
                let mut s = String::new();
                if let SearchObjective::Gain { target_margin } = objective {
                    s.push_str(&format!(
                        "no point reached the target margin {}, so the margin chose instead: ",
                        num(target_margin)
                    ));
                }
                s.push_str(&self.margin_note());
                s
            }
        };
        if self.unresolved > 0 {
            s.push_str(&format!(
                "; {} point(s) with a loose bracket (verified below {:.0} % of the estimate, up to {} verified) were not eligible",
                self.unresolved,
                Number::of(100.0 * self.resolved_ratio),
                num(self.unresolved_best)
            ));
        }
        if self.at_range_end {
            s.push_str("; the chosen beta is an end of the search range, where the objective may go on improving");
        }
        s
    }

    /// How the margin chose.
    fn margin_note(&self) -> String {
        if self.chosen().limited_by_eps {
            format!(
                "at beta = {} the margin is already set by the LMI's strictness floor eps (a certified lower bound that moves with rounding and does not tell betas apart), so this smallest such grid beta is chosen",
                crate::text::num(self.beta)
            )
        } else if self.beta == self.best_beta {
            "the best resolved margin".to_string()
        } else {
            format!(
                "the smallest grid beta within {:.0} % of the best resolved margin {} (at beta = {}), a choice that rounding-level changes do not move",
                Number::of(100.0 * self.choice_tol),
                crate::text::num(self.best_margin),
                crate::text::num(self.best_beta)
            )
        }
    }
}
