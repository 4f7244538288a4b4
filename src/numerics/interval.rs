//! Closed intervals with outward rounding: every operation returns an interval that contains
//! the exact real result for all real operands in its inputs.
//!
//! Rust has no control of the FPU rounding mode, so each bound computed in round-to-nearest is
//! pushed one ulp outward (`next_down` / `next_up`). Round-to-nearest errs by at most half an
//! ulp, so the widened bound is on the safe side of the exact value.

/// A closed interval `[lo, hi]` with `lo <= hi` (both finite or infinite, never NaN).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

fn down(x: f64) -> f64 {
    if x == 0.0 { x } else { x.next_down() }
}

fn up(x: f64) -> f64 {
    if x == 0.0 { x } else { x.next_up() }
}

impl Interval {
    /// The interval `[lo, hi]`; panics in debug builds if `lo > hi`.
    pub fn new(lo: f64, hi: f64) -> Self {
        debug_assert!(lo <= hi, "interval [{lo}, {hi}] is empty");
        Self { lo, hi }
    }

    /// The degenerate interval `[x, x]` (exact: `x` is a float).
    pub fn point(x: f64) -> Self {
        Self { lo: x, hi: x }
    }

    /// Midpoint (rounded; not a rigorous quantity).
    pub fn mid(&self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    /// Width `hi - lo` (rounded).
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// Rigorous upper bound on `|x|` for `x` in the interval.
    pub fn mag(&self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// Enclosure of `x^p` over the interval, exact in shape (even powers of an interval that
    /// contains 0 start at 0).
    pub fn powi(self, p: u32) -> Self {
        if p == 0 {
            return Self::point(1.0);
        }
        let mut r = self;
        for _ in 1..p {
            r = r * self;
        }
        if p % 2 == 0 {
            let lo = if self.lo <= 0.0 && self.hi >= 0.0 { 0.0 } else { r.lo.max(0.0) };
            Self { lo, hi: r.hi }
        } else {
            r
        }
    }
}

impl std::ops::Add for Interval {
    type Output = Self;
    /// Enclosure of the sum (both bounds widened by one ulp).
    fn add(self, o: Self) -> Self {
        Self { lo: down(self.lo + o.lo), hi: up(self.hi + o.hi) }
    }
}

impl std::ops::Sub for Interval {
    type Output = Self;
    /// Enclosure of the difference.
    fn sub(self, o: Self) -> Self {
        self + Self { lo: -o.hi, hi: -o.lo }
    }
}

impl std::ops::Mul for Interval {
    type Output = Self;
    /// Enclosure of the product.
    fn mul(self, o: Self) -> Self {
        let c = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi];
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self { lo: down(lo), hi: up(hi) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_power_of_straddling_interval() {
        let x = Interval::new(-1.0, 2.0);
        let sq = x.powi(2);
        assert_eq!(sq.lo, 0.0);
        assert!(sq.hi >= 4.0 && sq.hi < 4.0 + 1e-14);
    }

    /// `got` encloses `[lo, hi]` and is at most a few ulps wider on each side.
    fn tight(got: Interval, lo: f64, hi: f64) {
        let slack = |x: f64| 4.0 * f64::EPSILON * x.abs().max(f64::MIN_POSITIVE);
        assert!(got.lo <= lo && got.hi >= hi, "{got:?} does not enclose [{lo}, {hi}]");
        assert!(got.lo >= lo - slack(lo) && got.hi <= hi + slack(hi), "{got:?} is wider than [{lo}, {hi}]");
    }

    #[test]
    fn midpoint_width_and_magnitude_by_hand() {
        let x = Interval::new(-5.0, 3.0);
        assert_eq!((x.mid(), x.width(), x.mag()), (-1.0, 8.0, 5.0));
        let y = Interval::new(-2.0, 7.0);
        assert_eq!((y.mid(), y.width(), y.mag()), (2.5, 9.0, 7.0));
        assert_eq!(Interval::point(-0.5).mag(), 0.5);
    }

    #[test]
    fn negative_results_are_rounded_outward_on_both_sides() {
        // Exact results by hand: -8 .. -3 for [-2, -1] [3, 4]; the sum of -0.1 and -0.2 lies
        // strictly between the doubles around -0.30000000000000004.
        tight(Interval::new(-2.0, -1.0) * Interval::new(3.0, 4.0), -8.0, -3.0);
        let s = Interval::point(-0.1) + Interval::point(-0.2);
        assert!(s.lo < -0.1 + -0.2 && -0.1 + -0.2 < s.hi, "{s:?}");
        tight(Interval::new(1.0, 2.0) - Interval::new(3.0, 5.0), -4.0, -1.0);
    }

    #[test]
    fn powers_by_hand() {
        tight(Interval::new(-3.0, -2.0).powi(3), -27.0, -8.0);
        // An odd power of an interval around 0 is enclosed (repeated products: [-8, 4], wider
        // than the exact [-8, 1], never narrower).
        let odd = Interval::new(-2.0, 1.0).powi(3);
        assert!(odd.lo <= -8.0 && odd.hi >= 1.0 && odd.lo >= -8.0 - 1e-14, "{odd:?}");
        tight(Interval::new(-3.0, -2.0).powi(2), 4.0, 9.0);
        tight(Interval::new(-1.0, 2.0).powi(4), 0.0, 16.0);
        tight(Interval::new(2.0, 3.0).powi(5), 32.0, 243.0);
        tight(Interval::new(2.0, 3.0).powi(2), 4.0, 9.0);
        tight(Interval::new(2.0, 3.0).powi(4), 16.0, 81.0);
        assert_eq!(Interval::new(-7.0, 7.0).powi(0), Interval::point(1.0));
    }

    #[test]
    fn sum_encloses_inexact_result() {
        // 0.1 + 0.2 is not 0.3 in binary; the enclosure must contain the exact decimal sum of
        // the two doubles, which lies strictly between the neighbouring doubles.
        let s = Interval::point(0.1) + Interval::point(0.2);
        assert!(s.lo < 0.1 + 0.2 && s.hi > 0.1 + 0.2);
    }
}
