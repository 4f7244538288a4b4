//! The cap an unobservable mode puts on the tolerable Lipschitz bound (docs/method.md §3.5).
//!
//! If `Abar v = lambda v` and `Cbar v = 0` (unit `v`), then `(At - L Cbar) v = (lambda + alpha) v`
//! for every gain, and `v* M v < 0` for the LMI's Schur form
//! `He(P (At - L Cbar)) + E_in E_in' + ell^2 P E_out E_out' P` reads
//! `-2 d p + a + ell^2 ||E_out' P v||^2 < 0` with `d = -Re lambda - alpha`, `p = v* P v > 0`
//! and `a = ||E_in' v||^2`. When `v` lies in the range of `E_out`, `||E_out' P v|| >= p`, so
//! `ell^2 p^2 - 2 d p + a < 0` must have a solution `p > 0`: `ell < d / sqrt(a)`. When `d <= 0`
//! no `ell`, not even 0, is feasible.

use super::observer_lmi::ObserverLmi;
use crate::numerics::pbh::UnobservableMode;
use serde::Serialize;

/// A direction's weight outside `E_out`'s range (squared norm) below which it counts as inside.
pub const SUPPORT_TOL: f64 = 1e-20;

/// The least of the caps the unobservable modes put on `ell_max` in one form.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModeCap {
    /// The mode that sets it, `[re, im]`.
    pub eigenvalue: [f64; 2],
    /// Its direction (as [`UnobservableMode::direction`]).
    pub direction: Vec<[f64; 2]>,
    /// No certificate exists for `ell >= ell_max` (0: none at any ell, not even without `phi`).
    pub ell_max: f64,
    /// `d = -Re lambda - alpha`, the mode's decay beyond the certified rate.
    pub decay: f64,
    /// `a = ||E_in' v||^2`, the mode's weight in the coordinates `phi` reads.
    pub weight: f64,
}

/// The cap of one mode on `lmi`, when the argument of the module documentation applies.
fn cap_of(lmi: &ObserverLmi, mode: &UnobservableMode) -> Option<ModeCap> {
    let w = |i: usize| mode.direction[i][0].powi(2) + mode.direction[i][1].powi(2);
    let decay = -mode.eigenvalue[0] - lmi.decay_rate;
    let weight: f64 = lmi.e_in.iter().map(|&i| w(i)).sum();
    let ell_max = if decay <= 0.0 {
        0.0
    } else {
        let outside: f64 = (0..mode.direction.len()).filter(|i| !lmi.e_out.contains(i)).map(w).sum();
        if weight == 0.0 || outside > SUPPORT_TOL || lmi.e_out.is_empty() {
            return None;
        }
        decay / weight.sqrt()
    };
    Some(ModeCap { eigenvalue: mode.eigenvalue, direction: mode.direction.clone(), ell_max, decay, weight })
}

/// The smallest cap over `modes` on the LMI `lmi`, when any mode has one.
pub fn mode_cap(lmi: &ObserverLmi, modes: &[UnobservableMode]) -> Option<ModeCap> {
    modes.iter().filter_map(|m| cap_of(lmi, m)).min_by(|a, b| a.ell_max.total_cmp(&b.ell_max))
}
