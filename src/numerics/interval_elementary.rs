//! Elementary functions over intervals, with outward rounding: `abs`, `min`, `max`, `tanh`,
//! `sin`, `cos`, `exp`, and the hull. Each returns an interval that contains the exact real
//! result for every real operand in its input.
//!
//! `abs`, `min`, `max` and the hull are exact on the bounds. `tanh`, `sin`, `cos` and `exp`
//! come from the platform's libm, which is not correctly rounded: glibc documents errors of at
//! most 2 ulp for them on x86-64. Each such bound is pushed [`LIBM_ULPS`] ulps outward, twice
//! that error, and clamped to the function's range.

use super::interval::Interval;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Ulps by which a libm result is widened before it is used as a bound.
pub const LIBM_ULPS: u32 = 4;

/// Beyond this magnitude the argument reduction of `sin`/`cos` is not trusted to locate the
/// extrema, and the enclosure is the whole range `[-1, 1]`.
pub const TRIG_REDUCTION_LIMIT: f64 = 1e9;

fn widen_down(mut x: f64) -> f64 {
    for _ in 0..LIBM_ULPS {
        x = x.next_down();
    }
    x
}

fn widen_up(mut x: f64) -> f64 {
    for _ in 0..LIBM_ULPS {
        x = x.next_up();
    }
    x
}

/// Whether some `offset + k * TAU` (k an integer) may lie in `[a, b]`: true whenever rounding
/// leaves the answer in doubt, so a "false" is certain.
fn may_contain(a: f64, b: f64, offset: f64) -> bool {
    let (ka, kb) = ((a - offset) / TAU, (b - offset) / TAU);
    let slack = 1e-9 + 8.0 * f64::EPSILON * ka.abs().max(kb.abs());
    (kb + slack).floor() >= (ka - slack).ceil()
}

impl std::ops::Neg for Interval {
    type Output = Self;
    /// `-x` (exact).
    fn neg(self) -> Self {
        Self { lo: -self.hi, hi: -self.lo }
    }
}

impl Interval {
    /// The smallest interval containing both.
    pub fn hull(self, o: Self) -> Self {
        Self { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }

    /// Enclosure of `|x|` (exact).
    pub fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Self { lo: 0.0, hi: (-self.lo).max(self.hi) }
        }
    }

    /// Enclosure of `min(x, y)` (exact).
    pub fn min(self, o: Self) -> Self {
        Self { lo: self.lo.min(o.lo), hi: self.hi.min(o.hi) }
    }

    /// Enclosure of `max(x, y)` (exact).
    pub fn max(self, o: Self) -> Self {
        Self { lo: self.lo.max(o.lo), hi: self.hi.max(o.hi) }
    }

    /// Enclosure of `tanh(x)` (monotone), inside `[-1, 1]`.
    pub fn tanh(self) -> Self {
        Self { lo: widen_down(self.lo.tanh()).max(-1.0), hi: widen_up(self.hi.tanh()).min(1.0) }
    }

    /// Enclosure of `exp(x)` (monotone), never below 0; `+inf` when it overflows.
    pub fn exp(self) -> Self {
        Self { lo: widen_down(self.lo.exp()).max(0.0), hi: widen_up(self.hi.exp()) }
    }

    /// Enclosure of `sin(x)`, inside `[-1, 1]`.
    pub fn sin(self) -> Self {
        self.periodic(f64::sin, FRAC_PI_2, -FRAC_PI_2)
    }

    /// Enclosure of `cos(x)`, inside `[-1, 1]`.
    pub fn cos(self) -> Self {
        self.periodic(f64::cos, 0.0, PI)
    }

    /// A 2 pi-periodic function with range [-1, 1], its maxima at `top + 2 k pi` and minima at
    /// `bottom + 2 k pi`, monotone in between: the values at the ends, widened, and 1 or -1
    /// wherever an extremum may lie inside.
    fn periodic(self, f: fn(f64) -> f64, top: f64, bottom: f64) -> Self {
        let whole = Self { lo: -1.0, hi: 1.0 };
        let big = self.lo.abs().max(self.hi.abs());
        if !big.is_finite() || big > TRIG_REDUCTION_LIMIT || self.width() >= TAU {
            return whole;
        }
        let (fa, fb) = (f(self.lo), f(self.hi));
        let mut lo = widen_down(fa.min(fb)).max(-1.0);
        let mut hi = widen_up(fa.max(fb)).min(1.0);
        if may_contain(self.lo, self.hi, top) {
            hi = 1.0;
        }
        if may_contain(self.lo, self.hi, bottom) {
            lo = -1.0;
        }
        Self { lo, hi }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `got` contains every value of `f` on a fine grid of `x` (a second, pointwise route).
    fn encloses_grid(x: Interval, got: Interval, f: fn(f64) -> f64) {
        for i in 0..=2000 {
            let t = x.lo + (x.hi - x.lo) * f64::from(i) / 2000.0;
            let v = f(t);
            assert!(got.lo <= v && v <= got.hi, "{got:?} misses f({t}) = {v}");
        }
    }

    #[test]
    fn exact_functions_by_hand() {
        let x = Interval::new(-3.0, 2.0);
        assert_eq!(x.abs(), Interval::new(0.0, 3.0));
        assert_eq!(Interval::new(-3.0, -2.0).abs(), Interval::new(2.0, 3.0));
        assert_eq!(x.min(Interval::new(-1.0, 1.0)), Interval::new(-3.0, 1.0));
        assert_eq!(x.max(Interval::new(-1.0, 1.0)), Interval::new(-1.0, 2.0));
        assert_eq!(x.hull(Interval::new(5.0, 6.0)), Interval::new(-3.0, 6.0));
    }

    #[test]
    fn sin_and_cos_find_interior_extrema() {
        // [1, 2] holds pi/2: sin's max 1 is inside, its min is sin(1) at the left end.
        let s = Interval::new(1.0, 2.0).sin();
        assert_eq!(s.hi, 1.0);
        assert!(s.lo <= 1f64.sin() && s.lo > 1f64.sin() - 1e-15);
        // [0.5, 1.5] holds no extremum of cos: the enclosure is [cos 1.5, cos 0.5], a few ulps wide.
        let c = Interval::new(0.5, 1.5).cos();
        assert!(c.lo <= 1.5f64.cos() && c.lo > 1.5f64.cos() - 1e-15);
        assert!(c.hi >= 0.5f64.cos() && c.hi < 0.5f64.cos() + 1e-15);
        // [3, 3.3] holds pi: cos reaches -1 there.
        assert_eq!(Interval::new(3.0, 3.3).cos().lo, -1.0);
        assert_eq!(Interval::new(0.0, 7.0).sin(), Interval::new(-1.0, 1.0));
        for x in [Interval::new(-4.0, -1.0), Interval::new(10.0, 12.5), Interval::new(-0.1, 0.1)] {
            encloses_grid(x, x.sin(), f64::sin);
            encloses_grid(x, x.cos(), f64::cos);
        }
    }

    #[test]
    fn monotone_functions_enclose_their_end_values() {
        for x in [Interval::new(-2.0, 0.5), Interval::new(3.0, 4.0), Interval::new(-30.0, -20.0)] {
            encloses_grid(x, x.tanh(), f64::tanh);
            encloses_grid(x, x.exp(), f64::exp);
        }
        assert!(Interval::new(-40.0, 40.0).tanh().hi <= 1.0);
        assert_eq!(Interval::new(0.0, 1000.0).exp().hi, f64::INFINITY);
    }
}
