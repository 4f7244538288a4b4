//! The scaling search's two objectives and its full-diagonal form (docs/method.md §4.1), checked
//! against a second route: designs with the scaling fixed (`beta = b` or `S = [..]`) run through
//! the whole synthesis, which computes the box's scaled bound, the margin and the exported gain
//! on its own.

use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::{Design, SearchObjective, parse_design};
use chaosmask::lmi::LmiStatus;
use chaosmask::lmi::usability::Finding;
use chaosmask::pipeline::synth;
use chaosmask::report::ReportInputs;
use chaosmask::{Quiet, SynthReport};
use std::path::Path;

const BETA_SEARCH: &str = include_str!("../../designs/b747-rossler-beta-search.toml");
const SEARCH_LINE: &str = "search = { coordinate = 3, beta_min = 1.0, beta_max = 1000.0, points = 9 }";

/// The shipped beta-search design with its `[scaling]` body replaced by `scaling` (the mode
/// line is kept).
fn with_scaling(scaling: &str) -> (Design, SynthReport) {
    assert_eq!(BETA_SEARCH.matches(SEARCH_LINE).count(), 1, "the shipped design changed");
    let text = BETA_SEARCH.replace(SEARCH_LINE, scaling);
    let d = parse_design(text.as_bytes(), Path::new("search.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    (d, r)
}

/// The exported `||L||` and the LMI headroom of a synthesis, which must be feasible.
fn norm_and_headroom(r: &SynthReport) -> (f64, f64) {
    assert_eq!(r.synthesis.outcome.status(), LmiStatus::Feasible, "{}", r.synthesis.outcome);
    (r.synthesis.gain().unwrap().norm, r.synthesis.margin().margin)
}

#[test]
fn the_gain_objective_trades_margin_for_the_smallest_gain_that_meets_its_target() {
    let (_, by_margin) = with_scaling(SEARCH_LINE);
    let (_, by_gain) = with_scaling(
        "search = { coordinate = 3, beta_min = 1.0, beta_max = 1000.0, points = 9, objective = \"gain\" }",
    );
    let b = by_gain.beta_search.as_ref().unwrap();
    assert_eq!(b.objective, SearchObjective::Gain { target_margin: 2.0 });
    assert!(!b.target_unmet);
    let (norm, headroom) = norm_and_headroom(&by_gain);
    let (margin_norm, margin_headroom) = norm_and_headroom(&by_margin);
    // The trade: less headroom than the margin objective's choice, still above the target, for
    // a gain at least 2x smaller (measured 147 against 391).
    assert!(headroom >= 2.0 && headroom < margin_headroom, "{headroom} {margin_headroom}");
    assert!(norm < 0.5 * margin_norm, "{norm} against {margin_norm}");
    // Second route: every grid beta as a fixed-beta design. A point has a gain exactly when its
    // headroom reaches the target, and the chosen one has the smallest norm among them.
    let mut eligible = Vec::new();
    for p in b.points.iter().filter(|p| p.on_grid) {
        let (_, fixed) = with_scaling(&format!("beta = {:e}\ncoordinate = 3", p.beta));
        let headroom = fixed.synthesis.margin().margin;
        assert_eq!(p.gain_norm.is_some(), headroom >= 2.0, "beta {}: headroom {headroom}", p.beta);
        if headroom >= 2.0 {
            let n = fixed.synthesis.gain().unwrap().norm;
            assert!((n / p.gain_norm.unwrap() - 1.0).abs() < 1e-6, "beta {}: {n} against {:?}", p.beta, p.gain_norm);
            eligible.push(n);
        }
    }
    assert!(eligible.len() >= 3, "{eligible:?}");
    let least = eligible.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(norm <= 1.02 * least + 1e-9, "chosen {norm}, smallest {least}");
    // The exported gain is the chosen point's.
    assert!((norm / b.gain_norm.unwrap() - 1.0).abs() < 1e-9);
}

#[test]
fn an_unreachable_target_falls_back_to_the_margin_and_says_so() {
    let (_, r) = with_scaling(
        "search = { coordinate = 3, beta_min = 1.0, beta_max = 10.0, points = 5, objective = \"gain\", target_margin = 1000 }",
    );
    let b = r.beta_search.as_ref().unwrap();
    assert!(b.target_unmet && b.gain_norm.is_none());
    assert!(b.points.iter().all(|p| p.margin < 1000.0 && p.gain_norm.is_none()));
    // The margin chose: the largest margin of the range (it grows with beta).
    let best = b.points.iter().map(|p| p.margin).fold(0.0, f64::max);
    assert!(b.margin >= 0.98 * best, "{} against {best}", b.margin);
    assert!(b.choice_note().contains("no point reached the target margin 1000"), "{}", b.choice_note());
}

#[test]
fn the_full_diagonal_search_beats_one_coordinate_and_is_a_local_optimum() {
    let (_, one) = with_scaling(SEARCH_LINE);
    let (_, r) = with_scaling("search = { coordinate = \"all\", beta_min = 0.1, beta_max = 1000.0, points = 9 }");
    let ds = r.diagonal_search.as_ref().unwrap();
    assert!(ds.converged, "{}", ds.note());
    assert!(ds.lines.len() >= 6 && ds.lines.len() <= 9, "{}", ds.lines.len());
    let one_margin = one.beta_search.as_ref().unwrap().margin;
    assert!(ds.margin > 10.0 * one_margin, "diagonal {} against one coordinate {one_margin}", ds.margin);
    assert!((ds.start_margin - one.beta_search.as_ref().unwrap().points[0].margin).abs() < 1e-9, "S = I in both");
    // The synthesis ran at the chosen S: the fixed-S design reproduces its margin.
    let fixed_s = |s: &[f64]| {
        let list: Vec<String> = s.iter().map(|v| format!("{v:e}")).collect();
        with_scaling(&format!("S = [{}]", list.join(", "))).1
    };
    let at = fixed_s(&ds.s);
    assert!((at.synthesis.margin().margin / ds.margin - 1.0).abs() < 1e-6);
    assert!((r.synthesis.margin().margin / ds.margin - 1.0).abs() < 1e-9);
    // No grid neighbour of a coordinate (inside the range) does better than the choice rule's
    // 2 % plus rounding.
    let step = (1000.0f64 / 0.1).powf(1.0 / 8.0);
    for c in 0..3 {
        for f in [step, 1.0 / step] {
            let mut s = ds.s.clone();
            s[c] *= f;
            if !(1.0 / 1000.0 * 0.999..=10.0 * 1.001).contains(&s[c]) {
                continue;
            }
            let m = fixed_s(&s).synthesis.margin().margin;
            assert!(m <= 1.03 * ds.margin, "S = {s:?}: margin {m} beats {}", ds.margin);
        }
    }
    // Entries at an end of the range are named, in the findings and so in the check gate.
    for &c in &ds.at_range_end {
        let beta = 1.0 / ds.s[c];
        assert!((beta / 0.1 - 1.0).abs() < 1e-9 || (beta / 1000.0 - 1.0).abs() < 1e-9, "{c}: beta {beta}");
        assert!(
            r.findings.iter().any(|f| matches!(f, Finding::BetaAtRangeEnd { coordinate, .. } if *coordinate == c)),
            "{:?}",
            r.findings
        );
    }
}

#[test]
fn the_full_diagonal_search_with_the_gain_objective_finds_a_smaller_gain() {
    let (_, one) = with_scaling(
        "search = { coordinate = 3, beta_min = 1.0, beta_max = 1000.0, points = 9, objective = \"gain\" }",
    );
    let (d, r) = with_scaling(
        "search = { coordinate = \"all\", beta_min = 0.1, beta_max = 1000.0, points = 9, objective = \"gain\" }",
    );
    let ds = r.diagonal_search.as_ref().unwrap();
    let (norm, headroom) = norm_and_headroom(&r);
    assert!(headroom >= 2.0, "{headroom}");
    let one_norm = one.beta_search.as_ref().unwrap().gain_norm.unwrap();
    assert!(norm < 0.5 * one_norm, "diagonal {norm} against one coordinate {one_norm}");
    assert!((norm / ds.gain_norm.unwrap() - 1.0).abs() < 1e-9);
    // Every accepted step lowered the norm by more than 2 % (or first reached the target).
    let mut current = ds.start_gain_norm;
    for l in ds.lines.iter().filter(|l| l.accepted) {
        let n = l.search.gain_norm.unwrap();
        if let Some(c) = current {
            assert!(n * 1.02 < c, "{n} after {c}");
        }
        current = Some(n);
    }
    // The report renders the steps as they ran: one row each, the moves marked.
    let summary = chaosmask::system::summarize(&d).unwrap();
    let inputs = ReportInputs {
        design: &d,
        synth: &r,
        sim: None,
        sim_error: Some("not run".into()),
        tradeoff: &[],
        summary: &summary,
        long_run: Err("not run".into()),
        key: None,
    };
    let rep = chaosmask::report::build(&inputs).unwrap();
    assert!(rep.markdown.contains("## Diagonal scaling search"));
    assert_eq!(rep.markdown.matches("| moved |").count(), ds.moves());
    assert_eq!(rep.markdown.matches("| kept |").count(), ds.lines.len() - ds.moves());
    assert!(rep.figures.iter().any(|f| f.file == "diagonal_search.svg"));
}
