//! The choice rules of the scaling search: by margin, made stable against rounding, and by gain.

use super::point::BetaPoint;

/// The search's score of a point: its margin when resolved and not set by the eps floor
/// (infinite as `f64::MAX`), else 0.
pub(super) fn score(p: &BetaPoint) -> f64 {
    match p.resolved && !p.limited_by_eps {
        false => 0.0,
        true if p.margin.is_finite() => p.margin,
        true => f64::MAX,
    }
}

/// The chosen point and the best one.
pub(super) struct Choice<'a> {
    /// The point chosen.
    pub chosen: &'a BetaPoint,
    /// The best point by the rule's objective.
    pub best: &'a BetaPoint,
}

/// The choice rule over `pts` (sorted by beta, not empty). The best point by [`score`] (the
/// smallest beta among equal scores), then the smallest grid point within `tol` of it, else the
/// best itself. A margin set by the eps floor is a lower bound that does not tell betas apart:
/// when one on the grid is feasible (at least 1) and within `tol` of the best score, the
/// smallest such beta is chosen. With no such point and no resolved one, the best verified
/// margin.
pub(super) fn choose(pts: &[BetaPoint], tol: f64) -> Choice<'_> {
    let by = |f: &dyn Fn(&BetaPoint) -> f64| {
        pts.iter().enumerate().max_by(|(ia, a), (ib, b)| f(a).total_cmp(&f(b)).then(ib.cmp(ia))).map(|(_, p)| p)
    };
    let resolved = pts.iter().any(|p| score(p) > 0.0);
    let best =
        if resolved { by(&score) } else { by(&|p: &BetaPoint| p.margin.min(f64::MAX)) }.expect("points is not empty");
    let floor = (1.0 - tol) * if resolved { score(best) } else { 0.0 };
    let at_floor = pts.iter().find(|p| p.on_grid && p.limited_by_eps && p.margin >= floor.max(1.0));
    if let Some(p) = at_floor {
        return Choice { chosen: p, best: p };
    }
    let chosen = pts.iter().find(|p| p.on_grid && score(p) > 0.0 && score(p) >= floor).unwrap_or(best);
    Choice { chosen, best }
}

/// The gain objective's choice over `pts` (sorted by beta): among the points with an exported
/// gain (those whose verified margin reached the target), the smallest `||L||` (the smallest beta
/// among equal norms), then the smallest grid beta whose norm is within `tol` of it, else the
/// best itself. `None` when no point reached the target.
pub(super) fn choose_gain(pts: &[BetaPoint], tol: f64) -> Option<Choice<'_>> {
    let with_gain = || pts.iter().filter_map(|p| p.gain_norm.map(|g| (p, g)));
    let (best, least) = with_gain().fold(None, |acc: Option<(&BetaPoint, f64)>, (p, g)| match acc {
        Some((_, a)) if a <= g => acc,
        _ => Some((p, g)),
    })?;
    let chosen = with_gain().find(|(p, g)| p.on_grid && *g <= (1.0 + tol) * least).map_or(best, |(p, _)| p);
    Some(Choice { chosen, best })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point with the fields the choice reads.
    fn pt(beta: f64, margin: f64, estimate: f64, limited: bool, on_grid: bool) -> BetaPoint {
        BetaPoint {
            beta,
            ell: 1.0,
            margin,
            margin_estimate: estimate,
            limited_by_eps: limited,
            resolved: margin >= 0.99 * estimate,
            on_grid,
            delta_lower: 0.0,
            delta_upper: 0.0,
            gain_norm: None,
        }
    }

    #[test]
    fn a_plateau_gives_its_smallest_grid_beta_and_a_loose_spike_is_not_eligible() {
        // 170 is within 2 % of the best resolved 172; the spike (216 of an estimate 400) is not
        // resolved, so it neither wins nor sets the best.
        let pts = [
            pt(1.0, 10.0, 10.0, false, true),
            pt(2.0, 170.0, 170.0, false, true),
            pt(3.0, 216.0, 400.0, false, true),
            pt(4.0, 172.0, 172.0, false, true),
        ];
        let c = choose(&pts, 0.02);
        assert_eq!((c.chosen.beta, c.best.beta), (2.0, 4.0));
        // With a 1 % tolerance 170 is out (172 * 0.99 = 170.28): the best itself.
        assert_eq!(choose(&pts, 0.01).chosen.beta, 4.0);
    }

    #[test]
    fn a_floor_set_margin_gives_the_smallest_feasible_grid_beta_at_the_floor() {
        let pts = [
            pt(1.0, 0.5, 0.5, true, true),
            pt(2.0, 80.0, 160.0, true, true),
            pt(3.0, 505.0, 505.0, true, true),
            pt(4.0, 171.0, 171.0, true, true),
        ];
        // beta = 1 is at the floor too, but infeasible (0.5 < 1).
        assert_eq!(choose(&pts, 0.02).chosen.beta, 2.0);
        // A resolved margin above every floor-set one wins over them.
        let mut more = pts.to_vec();
        more.push(pt(5.0, 600.0, 600.0, false, true));
        assert_eq!(choose(&more, 0.02).chosen.beta, 5.0);
    }

    #[test]
    fn a_refined_peak_is_chosen_only_when_no_grid_point_comes_within_tolerance() {
        let mut pts =
            vec![pt(1.0, 1.0, 1.0, false, true), pt(2.0, 5.0, 5.0, false, true), pt(3.0, 1.0, 1.0, false, true)];
        pts.insert(2, pt(2.1, 6.0, 6.0, false, false));
        assert_eq!(choose(&pts, 0.02).chosen.beta, 2.1);
        // 5.0 is within 20 % of 6.0: the grid point.
        assert_eq!(choose(&pts, 0.2).chosen.beta, 2.0);
    }

    #[test]
    fn with_no_resolved_point_the_largest_verified_margin_is_chosen() {
        let pts = [pt(1.0, 3.0, 9.0, false, true), pt(2.0, 4.0, 9.0, false, true), pt(3.0, 2.0, 9.0, false, true)];
        let c = choose(&pts, 0.02);
        assert_eq!((c.chosen.beta, c.best.beta), (2.0, 2.0));
    }

    /// `pt` with an exported gain of norm `g`.
    fn with_gain(p: BetaPoint, g: f64) -> BetaPoint {
        BetaPoint { gain_norm: Some(g), ..p }
    }

    #[test]
    fn the_gain_choice_takes_the_smallest_norm_or_the_smallest_grid_beta_near_it() {
        // Norms 40, 12.1, 12 (refined), 30; without a gain, 1 and 5 have not reached the target.
        let pts = [
            pt(1.0, 1.5, 1.5, false, true),
            with_gain(pt(2.0, 3.0, 3.0, false, true), 40.0),
            with_gain(pt(3.0, 5.0, 5.0, false, true), 12.1),
            with_gain(pt(3.5, 6.0, 6.0, false, false), 12.0),
            with_gain(pt(4.0, 9.0, 9.0, false, true), 30.0),
            pt(5.0, 20.0, 20.0, false, true),
        ];
        let c = choose_gain(&pts, 0.02).expect("points reached the target");
        // 12.1 <= 1.02 * 12: the grid point; the best is the refined one.
        assert_eq!((c.chosen.beta, c.best.beta), (3.0, 3.5));
        // At 0.5 % the grid point is out (12.1 > 12.06): the best itself.
        assert_eq!(choose_gain(&pts, 0.005).map(|c| c.chosen.beta), Some(3.5));
        // Equal norms: the smaller beta is the best.
        let tie = [with_gain(pt(1.0, 3.0, 3.0, false, true), 7.0), with_gain(pt(2.0, 3.0, 3.0, false, true), 7.0)];
        assert_eq!(choose_gain(&tie, 0.0).map(|c| (c.chosen.beta, c.best.beta)), Some((1.0, 1.0)));
        // No point with a gain: no choice (the margin decides).
        assert!(choose_gain(&pts[..1], 0.02).is_none());
    }
}
