//! The attacks a design lists, as step windows and signals, and what every run set shares: the
//! step count, the divergence check with its likely cause, and the seeded streams.

use super::error::SimError;
use super::model::SimModel;
use super::run::{PhiA, RunOutput};
use crate::design::{Attack, Design, FdiSignal};
use crate::text::Number;

/// Steps of `t` seconds at `dt`, rounded.
pub(super) fn steps_of(t: f64, dt: f64) -> usize {
    (t / dt).round() as usize
}

/// `Err` naming the loop, the time and the likely cause when `out` diverged.
pub(super) fn check(model: &SimModel, out: &RunOutput, scenario: &'static str) -> Result<(), SimError> {
    match out.diverged {
        Some((t, which)) => {
            let cause = if out.mask_outside_box > 0.0 {
                format!(
                    "the sensor's mask left the box the observer clips to for {:.3} s before, where the observer's guarantee no longer holds ([mask] saturate = true keeps it inside)",
                    Number::of(out.mask_outside_box)
                )
            } else if let Some(p) =
                model.observer_poles.iter().filter(|z| z.re >= 0.0).max_by(|a, b| a.re.total_cmp(&b.re))
                && which == "masked loop"
            {
                format!(
                    "the gain does not stabilise the observer: Abar - Lbar Cbar has the pole {}",
                    crate::text::eigenvalue([p.re, p.im])
                )
            } else if which == "unprotected loop" {
                "the unprotected estimator's gain L does not stabilise its loop".to_string()
            } else {
                "the step is inside RK4's stability region for every linear block (checked before the run), so the gain does not hold the nonlinear loop at this amplitude".to_string()
            };
            Err(SimError::Diverged { scenario, which, t, cause })
        }
        None => Ok(()),
    }
}

/// The FDI signal of size `m` along `direction`, and its description.
pub(super) fn phi_a_of(m: f64, direction: &[f64], signal: &FdiSignal) -> (PhiA, String) {
    match signal {
        FdiSignal::Sine { omega } => (
            PhiA::Sine { m, direction: direction.to_vec(), omega: *omega },
            format!("M d sin({omega} (t - start)), d = {direction:.3?}", omega = Number::of(omega)),
        ),
        FdiSignal::Constant => {
            (PhiA::Constant { m, direction: direction.to_vec() }, format!("M d, d = {direction:.3?}"))
        }
    }
}

/// A detection window `[k0, k1)` in steps.
pub(super) type Window = (usize, usize);

/// The replay attack the design lists, with its window in steps.
pub(super) struct ReplayPlan {
    pub start: f64,
    pub duration: f64,
    pub input: Vec<f64>,
    pub window: Window,
}

/// The FDI attack the design lists, with its window in steps.
pub(super) struct FdiPlan {
    pub start: f64,
    pub m: f64,
    pub direction: Vec<f64>,
    pub signal: FdiSignal,
    pub window: Window,
}

/// Every replay and every FDI attack of `design`, in its order, their windows clipped to
/// `steps + 1`.
pub(super) fn attack_plans(design: &Design, steps: usize) -> (Vec<ReplayPlan>, Vec<FdiPlan>) {
    let dt = design.simulation.dt;
    let replay = design.attacks.iter().filter_map(|a| match a {
        Attack::Replay { start, duration, input } => Some(ReplayPlan {
            start: *start,
            duration: *duration,
            input: input.clone(),
            window: (steps_of(*start, dt), steps_of(start + duration, dt).min(steps + 1)),
        }),
        _ => None,
    });
    let fdi = design.attacks.iter().filter_map(|a| match a {
        Attack::Fdi { start, duration, m, direction, signal } => Some(FdiPlan {
            start: *start,
            m: *m,
            direction: direction.clone(),
            signal: signal.clone(),
            window: (steps_of(*start, dt), duration.map_or(steps + 1, |d| steps_of(start + d, dt).min(steps + 1))),
        }),
        _ => None,
    });
    (replay.collect(), fdi.collect())
}

/// The FDI term `shape` at every sample of the window `w` (`ny` each).
pub(super) fn fdi_terms(shape: &PhiA, w: Window, dt: f64, ny: usize) -> Vec<f64> {
    let mut out = vec![0.0; (w.1 - w.0) * ny];
    for (k, chunk) in out.chunks_exact_mut(ny).enumerate() {
        shape.eval(k as f64 * dt, chunk);
    }
    out
}

/// Seed of run `i` of set `set` (0: calibration, 1: validation, 2: replay, 3: FDI).
pub(super) fn seed(base: u64, set: u64, i: usize) -> u64 {
    // SplitMix64 of a combined key: independent streams per set and run.
    let mut z = base ^ (set << 56) ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
