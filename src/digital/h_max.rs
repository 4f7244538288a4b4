//! The largest sample period with a verified digital design (docs/method.md §12): bisection
//! on `ln h` between a period that verifies and one that does not, and the curve of the margin
//! and the gain's norm against `h` for the figure.

use super::{Context, digital_design, verifies};
use crate::design::DigitalProtocol;
use serde::Serialize;

/// One point of the curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HPoint {
    /// The sample period (s).
    pub h: f64,
    /// The verified margin (0 when nothing verified).
    pub margin: f64,
    /// `||L||_2` of the verified gain (NaN when none).
    pub gain_norm: f64,
    /// Whether the design verified at this `h`.
    pub feasible: bool,
}

/// The search's answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HMax {
    /// The largest `h` found to verify (`None`: not even the range's lower end).
    pub verified: Option<f64>,
    /// The smallest `h` found not to verify above it (`None`: the range's upper end verifies).
    pub fails: Option<f64>,
    /// Digital designs evaluated.
    pub evaluations: usize,
}

/// Whether the design verifies at `h` (a period at which the map or the sampling fails does
/// not), with its point of the curve.
fn point(cx: &Context<'_>, protocol: &DigitalProtocol, h: f64) -> HPoint {
    match digital_design(cx, &DigitalProtocol { sample_time: h, ..*protocol }) {
        Ok(d) => HPoint {
            h,
            margin: if d.feasible { d.margin.margin } else { 0.0 },
            gain_norm: d.gain.as_ref().map_or(f64::NAN, |g| g.norm),
            feasible: d.feasible,
        },
        Err(_) => HPoint { h, margin: 0.0, gain_norm: f64::NAN, feasible: false },
    }
}

/// `h_max` for the design's integrator: from the design's own `h`, whose verdict
/// (`verified_at_h`, the design's own) seeds the search, doubled (or halved) within the range
/// until the verdict changes, then bisected on `ln h` to the settings' ratio. A design verified
/// at its `h` gets an `h_max` of at least `h`, inside the range or not.
pub fn h_max(cx: &Context<'_>, protocol: &DigitalProtocol, verified_at_h: bool) -> HMax {
    let s = &cx.settings.h_max;
    let [lo, hi] = s.range;
    let mut evaluations = 0;
    // A period at which the map or the sampling fails does not verify.
    let mut ok = |h: f64| {
        evaluations += 1;
        let at = DigitalProtocol { sample_time: h, ..*protocol };
        verifies(cx, &at).unwrap_or(false)
    };
    let h = protocol.sample_time;
    let (mut good, mut bad) = if verified_at_h {
        let mut g = h;
        loop {
            if g >= hi {
                return HMax { verified: Some(g), fails: None, evaluations };
            }
            let next = (2.0 * g).min(hi);
            if !ok(next) {
                break (g, next);
            }
            g = next;
        }
    } else {
        let mut b = h;
        loop {
            if b <= lo {
                return HMax { verified: None, fails: Some(b), evaluations };
            }
            let next = (0.5 * b).max(lo);
            if ok(next) {
                break (next, b);
            }
            b = next;
        }
    };
    while bad / good > s.ratio {
        let mid = (good * bad).sqrt();
        if ok(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    HMax { verified: Some(good), fails: Some(bad), evaluations }
}

/// The margin and the gain's norm at `settings.h_max.curve_points` periods log-spaced over the
/// range, for the figure.
pub fn margin_curve(cx: &Context<'_>, protocol: &DigitalProtocol) -> Vec<HPoint> {
    let [lo, hi] = cx.settings.h_max.range;
    let n = cx.settings.h_max.curve_points.max(2);
    (0..n)
        .map(|k| {
            let h = (lo.ln() + (hi.ln() - lo.ln()) * k as f64 / (n - 1) as f64).exp();
            point(cx, protocol, h)
        })
        .collect()
}
