//! The full-diagonal scaling search `S = diag(1/beta_1, .., 1/beta_n)` (docs/method.md §4.1):
//! cyclic coordinate search from `S = I`. Each step is the one-coordinate search
//! ([`super::beta_search`]) with the other entries held at their current values; its choice
//! replaces the current entry only when it improves the objective by more than `choice_tol`
//! (a margin that grows by more than that fraction, or a `||L||` that falls by more; a point that
//! reaches the gain objective's target always beats one that does not). The search stops after
//! a pass over the coordinates that moves none (converged) or after `sweeps` passes.

use super::line::{beta_search, scaling_point};
use super::point::{BetaPoint, BetaSearch, BetaSearchSettings};
use crate::analysis::AnalysisError;
use crate::attractor::AttractorBox;
use crate::design::{Design, ScalingMode, SearchObjective, SearchSpec};
use crate::scaling::Scaling;
use crate::text::Number;
use serde::Serialize;
use std::time::Instant;

/// One step of the coordinate search.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiagonalLine {
    /// The pass it belongs to (1-based).
    pub sweep: usize,
    /// Whether its choice replaced the coordinate's entry.
    pub accepted: bool,
    /// The one-coordinate search, the other entries held.
    pub search: BetaSearch,
}

/// The full-diagonal search's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiagonalSearch {
    /// Scaling mode.
    pub mode: ScalingMode,
    /// What was optimised.
    pub objective: SearchObjective,
    /// The chosen diagonal of `S`.
    #[serde(rename = "S")]
    pub s: Vec<f64>,
    /// The verified margin at the chosen `S`.
    pub margin: f64,
    /// The exported gain's `||L||` at the chosen `S` (the gain objective, when the target is met).
    pub gain_norm: Option<f64>,
    /// The verified margin at `S = I`, where the search starts.
    pub start_margin: f64,
    /// The exported gain's `||L||` at `S = I` (the gain objective, when the target is met there).
    pub start_gain_norm: Option<f64>,
    /// Every step, in order.
    pub lines: Vec<DiagonalLine>,
    /// Passes made.
    pub sweeps: usize,
    /// The largest number of passes (`[scaling] search.sweeps`).
    pub max_sweeps: usize,
    /// Whether the last pass moved no coordinate (else the pass limit stopped the search).
    pub converged: bool,
    /// The 0-based coordinates whose entry was set by a step that chose the end of the range as
    /// its best point (the objective may go on improving beyond it).
    pub at_range_end: Vec<usize>,
    /// Wall time (s).
    pub seconds: f64,
}

impl DiagonalSearch {
    /// The scaling the search chose.
    pub fn scaling(&self) -> Scaling {
        Scaling { s: self.s.clone(), mode: self.mode, beta: None, coordinate: None }
    }

    /// What the search found and how it stopped, in one sentence for the text output and the
    /// report.
    pub fn note(&self) -> String {
        let num = crate::text::num;
        let figures = |margin: f64, gain: Option<f64>| match gain {
            Some(g) => format!("margin {}, ||L|| {}", num(margin), num(g)),
            None => format!("margin {}", num(margin)),
        };
        let points: usize = self.lines.iter().map(|l| l.search.points.len()).sum();
        let s: Vec<String> = self.s.iter().map(|&v| num(v)).collect();
        let mut out = format!(
            "S = [{}] ({}) from S = I ({}); {} step(s) in {} pass(es), {} moved a coordinate, {} points in {:.2} s; {}",
            s.join(", "),
            figures(self.margin, self.gain_norm),
            figures(self.start_margin, self.start_gain_norm),
            self.lines.len(),
            self.sweeps,
            self.moves(),
            points,
            Number::of(self.seconds),
            if self.converged {
                "converged: the last pass moved no coordinate"
            } else {
                "stopped at the pass limit (sweeps) while still moving: more passes may do better"
            }
        );
        if let SearchObjective::Gain { target_margin } = self.objective
            && self.gain_norm.is_none()
        {
            out.push_str(&format!("; no step reached the target margin {}, so the margin chose", num(target_margin)));
        }
        if !self.at_range_end.is_empty() {
            let c: Vec<String> = self.at_range_end.iter().map(|c| (c + 1).to_string()).collect();
            out.push_str(&format!("; mask state(s) {} at the end of the range", c.join(", ")));
        }
        out
    }

    /// The steps that moved a coordinate.
    pub fn moves(&self) -> usize {
        self.lines.iter().filter(|l| l.accepted).count()
    }
}

/// Whether `new` improves on `current` by more than `tol` under the search's objective.
fn improves(new: &BetaPoint, current: &BetaPoint, tol: f64) -> bool {
    match (new.gain_norm, current.gain_norm) {
        (Some(a), Some(b)) => a * (1.0 + tol) < b,
        (Some(_), None) => true,
        (None, Some(_)) => false,
        (None, None) => new.margin > (1.0 + tol) * current.margin,
    }
}

/// Runs the full-diagonal search with at most `sweeps` passes; `progress` is called once per
/// grid point.
pub fn diagonal_search(
    design: &Design,
    bx: &AttractorBox,
    spec: &SearchSpec,
    sweeps: usize,
    settings: &BetaSearchSettings,
    mut progress: impl FnMut(),
) -> Result<DiagonalSearch, AnalysisError> {
    let started = Instant::now();
    let n = design.mask.nxi();
    let mut s = vec![1.0; n];
    let start = scaling_point(design, bx, &s, 1.0, spec, settings)?;
    let mut current = start.clone();
    let mut lines = Vec::new();
    let mut range_end = vec![false; n];
    let (mut done, mut converged) = (0, false);
    while done < sweeps && !converged {
        done += 1;
        let mut moved = false;
        for (c, end) in range_end.iter_mut().enumerate() {
            let search = beta_search(design, bx, spec, &s, c, settings, &mut progress)?;
            let accepted = improves(search.chosen(), &current, settings.choice_tol);
            if accepted {
                s.clone_from(&search.s);
                current = search.chosen().clone();
                *end = search.at_range_end;
                moved = true;
            }
            lines.push(DiagonalLine { sweep: done, accepted, search });
        }
        converged = !moved;
    }
    Ok(DiagonalSearch {
        mode: spec.mode,
        objective: spec.objective,
        s,
        margin: current.margin,
        gain_norm: current.gain_norm,
        start_margin: start.margin,
        start_gain_norm: start.gain_norm,
        lines,
        sweeps: done,
        max_sweeps: sweeps,
        converged,
        at_range_end: (0..n).filter(|&c| range_end[c]).collect(),
        seconds: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(margin: f64, gain: Option<f64>) -> BetaPoint {
        BetaPoint {
            beta: 1.0,
            ell: 1.0,
            margin,
            margin_estimate: margin,
            limited_by_eps: false,
            resolved: true,
            on_grid: true,
            delta_lower: 0.0,
            delta_upper: 0.0,
            gain_norm: gain,
        }
    }

    #[test]
    fn a_move_must_beat_the_current_point_by_more_than_the_tolerance() {
        // Margin: 1.03 > 1.02 * 1.0 moves, 1.01 does not.
        assert!(improves(&pt(1.03, None), &pt(1.0, None), 0.02));
        assert!(!improves(&pt(1.01, None), &pt(1.0, None), 0.02));
        // Gain: 9.7 * 1.02 = 9.894 < 10 moves, 9.9 does not; the margin no longer matters.
        assert!(improves(&pt(2.0, Some(9.7)), &pt(50.0, Some(10.0)), 0.02));
        assert!(!improves(&pt(90.0, Some(9.9)), &pt(2.0, Some(10.0)), 0.02));
        // Reaching the target beats any margin; losing it never moves.
        assert!(improves(&pt(2.0, Some(1e6)), &pt(1.9, None), 0.02));
        assert!(!improves(&pt(50.0, None), &pt(2.0, Some(1e6)), 0.02));
    }
}
