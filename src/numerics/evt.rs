//! Extreme-value statistics of the largest observations: an upper confidence limit for the end
//! point of a bounded variable, and the level a much longer sample exceeds with a given
//! probability under an exponential tail (docs/method.md §10).
//!
//! The `m` largest of many independent maxima, `x_1 >= ... >= x_m`, are modelled as the first
//! points of a Poisson process whose mean number of points above `x` is `((theta - x) / c)^k`
//! near the end point `theta` (Hall 1982, "On estimating the endpoint of a distribution"): with
//! `Gamma_j` the sums of `j` unit exponentials, `theta - x_j = c Gamma_j^(1/k)`. Two pivots
//! follow, free of `theta` and `c`:
//! - `(theta - x_1) / (x_1 - x_m)`: since `Gamma_1 / Gamma_m` is Beta(1, m - 1),
//!   `P((theta - x_1) / (x_1 - x_m) > r) = (1 - (r / (1 + r))^k)^(m - 1)`, which gives the end
//!   point's one-sided limit `x_1 + (x_1 - x_m) u / (1 - u)`, `u = (1 - q^(1/(m-1)))^(1/k)`, at
//!   level `1 - q` for a known `k`; it grows with `k`;
//! - the mean spacing ratio `T = mean_j (x_1 - x_j) / (x_1 - x_m)` over `1 < j < m`, whose law
//!   depends on `k` alone and moves up with it: the largest `k` whose simulated law puts at least
//!   `q` below the observed `T` is a one-sided upper limit of `k` at level `1 - q`.
//!
//! The end point's limit is the first pivot's at the second's `k`, each at `q = p / 2`, so it
//! holds with probability at least `1 - p` under the model, for any `k`. When no tail index up
//! to [`MAX_TAIL_INDEX`] is excluded, the end point is not bounded by the data and the tail is
//! read as exponential: the level exceeded with probability at most `p` over `ratio` times as
//! many observations, the tail's unknown scale integrated out exactly. That level bounds lighter
//! tails too, so the bound is the smaller of the two.

use serde::Serialize;

/// Tail indices above this are read as an exponential tail (the end point not bounded).
pub const MAX_TAIL_INDEX: f64 = 64.0;
/// Smallest tail index considered (maxima piling up at the end point).
const MIN_TAIL_INDEX: f64 = 0.1;
/// Simulated draws of the spacing statistic (common to every `k`): at least this many, and at
/// least `100 / q` so that the `q`-quantile is the 100th order statistic or beyond.
const SIMULATIONS: usize = 200_000;
/// Points of the log-spaced grid of tail indices.
const TAIL_GRID: usize = 25;
/// See [`DEFAULT_CURVE`].
#[rustfmt::skip]
const TABLE: [f64; TAIL_GRID] = [
    0.013883839742711063, 0.025703417305171998, 0.0428376392608165, 0.06673927119500095, 0.09867567358113634, 0.14034325735303016, 0.19088591320366255, 0.24962805111185846, 0.31320495978183255, 0.3730586007212739, 0.425361659746476, 0.46221001131551986, 0.48944244292292677, 0.5087284810131963, 0.5231903590437814, 0.5353204948623363, 0.5443410091656616, 0.5501545628397534, 0.5548454823128658, 0.5586740793163062, 0.5610381236740196, 0.5633413494200895, 0.5649593124646092, 0.5662463230942991, 0.5671975610883238,
];
/// Seed of the simulated draws (the bound is a deterministic function of the data).
const SEED: u64 = 0x05ee_de7d;

/// The tail fit of the largest observations and the upper bounds it gives.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TailFit {
    /// Number of largest observations used.
    pub m: usize,
    /// The largest observation.
    pub largest: f64,
    /// One-sided upper limit of the tail index `k` (`k = 1`: density finite and positive at the
    /// end point; `k < 1`: maxima piling up there; `None`: not below [`MAX_TAIL_INDEX`]).
    pub tail_index_upper: Option<f64>,
    /// One-sided upper confidence limit of the end point (`None`: the data do not bound it).
    pub end_point_upper: Option<f64>,
    /// The level that `ratio` times as many observations exceed with probability `p` under an
    /// exponential tail, its scale at the upper confidence limit.
    pub exponential_level: f64,
    /// The bound: the end point's limit when there is one, else the exponential level (and
    /// never above the exponential level, which holds for every lighter tail too).
    pub upper: f64,
}

impl TailFit {
    /// The same fit for the observations multiplied by `k > 0` (every level scales, the tail
    /// index and `m` stay).
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            largest: self.largest * k,
            end_point_upper: self.end_point_upper.map(|t| t * k),
            exponential_level: self.exponential_level * k,
            upper: self.upper * k,
            ..self.clone()
        }
    }
}

/// The mean spacing ratio `mean_j (x_1 - x_j) / (x_1 - x_m)`, `1 < j < m`, of descending `x`.
fn spacing_statistic(x: &[f64]) -> f64 {
    let m = x.len();
    let d = x[0] - x[m - 1];
    x[1..m - 1].iter().map(|v| (x[0] - v) / d).sum::<f64>() / (m - 2) as f64
}

/// A quantile curve: `(ln k, quantile)` pairs, shared between callers.
type Curve = std::sync::Arc<Vec<(f64, f64)>>;

/// The `q`-quantile curve of the spacing statistic for `m` points ([`simulate_curve`]): the
/// tabulated one for the attractor stage's defaults, `(m, q) = (40, 5e-4)` (a test recomputes
/// it), else simulated once per `(m, q)` in a process.
fn quantile_curve(m: usize, q: f64) -> Curve {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<(usize, u64), Curve>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(c) = cache.lock().expect("no panic while holding the cache").get(&(m, q.to_bits())) {
        return c.clone();
    }
    let curve = if (m, q) == DEFAULT_CURVE.0 {
        DEFAULT_CURVE.1.iter().enumerate().map(|(i, &t)| (grid_ln_k(i), t)).collect()
    } else {
        simulate_curve(m, q)
    };
    let curve = Arc::new(curve);
    cache.lock().expect("no panic while holding the cache").insert((m, q.to_bits()), curve.clone());
    curve
}

/// `ln k` at point `i` of the log-spaced grid of [`TAIL_GRID`] tail indices from
/// [`MIN_TAIL_INDEX`] to [`MAX_TAIL_INDEX`].
fn grid_ln_k(i: usize) -> f64 {
    let (lo, hi) = (MIN_TAIL_INDEX.ln(), MAX_TAIL_INDEX.ln());
    lo + (hi - lo) * i as f64 / (TAIL_GRID - 1) as f64
}

/// The `q`-quantiles of the attractor stage's default `(m, q) = (40, 5e-4)` on the grid of
/// [`simulate_curve`], as it computes them (`the_tabulated_curve_is_the_simulated_one`
/// recomputes them): the 200 000-draw simulation would take about a second of every command.
const DEFAULT_CURVE: ((usize, f64), [f64; TAIL_GRID]) = ((40, 5e-4), TABLE);

/// The `q`-quantile of the spacing statistic's law for `m` points at each tail index of a
/// log-spaced grid from [`MIN_TAIL_INDEX`] to [`MAX_TAIL_INDEX`], as `(ln k, quantile)` (from
/// [`SIMULATIONS`] seeded draws common to every `k`, made non-decreasing in `k`).
fn simulate_curve(m: usize, q: f64) -> Vec<(f64, f64)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(SEED);
    // ln Gamma_j of every draw, one row of m per draw.
    let draws = SIMULATIONS.max((100.0 / q).ceil() as usize);
    let mut ln_gamma = Vec::with_capacity(draws * m);
    for _ in 0..draws {
        let mut g = 0.0;
        for _ in 0..m {
            g -= rng.random_range(f64::MIN_POSITIVE..1.0f64).ln();
            ln_gamma.push(g.ln());
        }
    }
    // The r-th smallest of N draws (1-based) has P(T < it) = r / (N + 1) on average, at most q
    // for r = floor(q (N + 1)).
    let rank = (((q * (draws + 1) as f64).floor() as usize).max(1) - 1).min(draws - 1);
    let mut running = f64::NEG_INFINITY;
    let mut t = vec![0.0; draws];
    let mut y = vec![0.0; m];
    let curve: Vec<(f64, f64)> = (0..TAIL_GRID)
        .map(|i| {
            let ln_k = grid_ln_k(i);
            let inv_k = (-ln_k).exp();
            for (ti, row) in t.iter_mut().zip(ln_gamma.chunks_exact(m)) {
                // x_j = theta - c Gamma_j^(1/k) with theta = 0, c = 1: descending, as observed.
                for (xj, lg) in y.iter_mut().zip(row) {
                    *xj = -(lg * inv_k).exp();
                }
                *ti = spacing_statistic(&y);
            }
            let (_, nth, _) = t.select_nth_unstable_by(rank, f64::total_cmp);
            running = running.max(*nth);
            (ln_k, running)
        })
        .collect();
    curve
}

/// The largest tail index whose law of the spacing statistic puts at least `q` at or below
/// `t_obs`, for `m` points (`None`: [`MAX_TAIL_INDEX`] is not excluded), interpolated in `ln k`
/// on [`quantile_curve`].
fn tail_index_upper(t_obs: f64, m: usize, q: f64) -> Option<f64> {
    let curve = quantile_curve(m, q);
    let last = curve[curve.len() - 1];
    if t_obs >= last.1 {
        return None;
    }
    if t_obs < curve[0].1 {
        return Some(MIN_TAIL_INDEX);
    }
    let i = curve.iter().position(|c| c.1 > t_obs).unwrap_or(curve.len() - 1);
    let ((a, ta), (b, tb)) = (curve[i - 1], curve[i]);
    let w = if tb > ta { (t_obs - ta) / (tb - ta) } else { 1.0 };
    Some((a + w * (b - a)).exp())
}

/// Fits the tail of the `m` largest of `values` (at least 3 distinct) and bounds it: the end
/// point's one-sided limit at the normal quantile of `p`, and the exponential-tail level for
/// `ratio` times as many observations exceeded with probability `p`.
pub fn tail_fit(values: &[f64], m: usize, ratio: f64, p: f64) -> TailFit {
    let mut x: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    x.sort_by(|a, b| b.total_cmp(a));
    x.truncate(m.max(3));
    let largest = x.first().copied().unwrap_or(0.0);
    let m = x.len();
    let spread = largest - x.last().copied().unwrap_or(largest);
    if m < 3 || spread <= 0.0 {
        return TailFit {
            m,
            largest,
            tail_index_upper: None,
            end_point_upper: Some(largest),
            exponential_level: largest,
            upper: largest,
        };
    }
    let exponential_level = exponential_level(&x, ratio, p);
    let tail_index_upper = tail_index_upper(spacing_statistic(&x), m, 0.5 * p);
    let end_point_upper = tail_index_upper.map(|k| end_point_limit(&x, k, 0.5 * p));
    let upper = end_point_upper.map_or(exponential_level, |t| t.min(exponential_level)).max(largest);
    TailFit { m, largest, tail_index_upper, end_point_upper, exponential_level, upper }
}

/// The pivot's one-sided limit of the end point at level `1 - q` for tail index `k`:
/// `x_1 + (x_1 - x_m) u / (1 - u)`, `u = (1 - q^(1/(m-1)))^(1/k)`.
pub fn end_point_limit(x: &[f64], k: f64, q: f64) -> f64 {
    let m = x.len();
    let u = (1.0 - q.powf(1.0 / (m - 1) as f64)).powf(1.0 / k);
    x[0] + (x[0] - x[m - 1]) * u / (1.0 - u)
}

/// The level that `ratio` times as many observations exceed with probability at most `p` when
/// the excesses over `x_m` are exponential with unknown scale: with `S` the sum of the `m - 1`
/// observed excesses, a new excess `E` has `P(E > t S) = (1 + t)^-(m-1)` exactly (its scale
/// integrated out), and a union bound over the `ratio (m - 1)` excesses expected in the longer
/// sample gives `x_m + S ((ratio (m - 1) / p)^(1/(m-1)) - 1)`.
fn exponential_level(x: &[f64], ratio: f64, p: f64) -> f64 {
    let m = x.len();
    let xm = x[m - 1];
    let excesses = (m - 1) as f64;
    let sum: f64 = x[..m - 1].iter().map(|v| v - xm).sum();
    xm + sum * ((ratio * excesses / p).powf(1.0 / excesses) - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The largest `m` of `n` uniform variates on `[0, theta]` raised to `1/k`... more simply:
    /// `theta - U^{1/k}` has density `k y^{k-1}` near the end point `theta`.
    fn bounded_sample(theta: f64, k: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| theta - rng.random_range(0.0..1.0f64).powf(1.0 / k)).collect()
    }

    #[test]
    fn the_end_point_limit_covers_the_truth_at_about_its_confidence() {
        // 400 samples of n = 2000 with end point 1 and tail index 0.5, 1, 2 or 3: the limit at
        // p = 0.05 falls below the end point in at most 5 % of them (binomial sd 1.1 %, and the
        // Poisson model is the limit of the top 1 % of a sample, so up to 7 %).
        for k in [0.5, 1.0, 2.0, 3.0] {
            let mut misses = 0;
            let mut widths = Vec::new();
            for s in 0..400 {
                let f = tail_fit(&bounded_sample(1.0, k, 2000, s), 20, 100.0, 0.05);
                let up = f.end_point_upper.unwrap_or(f64::INFINITY);
                misses += usize::from(up < 1.0);
                widths.push(f.upper - f.largest);
            }
            let rate = misses as f64 / 400.0;
            assert!(rate <= 0.07, "k {k}: miss rate {rate}");
            widths.sort_by(f64::total_cmp);
            // And it is not vacuous: the median bound lies within 4 times the span of the top
            // 20 of 2000 above the largest, about (20 / 2000)^(1/k).
            let span = 0.01f64.powf(1.0 / k);
            assert!(widths[200] < 4.0 * span, "k {k}: median width {} span {span}", widths[200]);
        }
    }

    #[test]
    fn an_exponential_tail_is_not_bounded_and_its_level_covers_a_longer_sample() {
        // Exponential(1) variates: no end point. The level for 100 times as many observations
        // at p = 0.05 is exceeded by the maximum of such a sample in about 5 % of the cases.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut exp = |n: usize| (0..n).map(|_| -rng.random_range(1e-300..1.0f64).ln()).collect::<Vec<f64>>();
        let mut over = 0;
        let mut unbounded = 0;
        for _ in 0..200 {
            let f = tail_fit(&exp(500), 30, 100.0, 0.05);
            unbounded += usize::from(f.end_point_upper.is_none());
            let longer = exp(50_000).into_iter().fold(f64::MIN, f64::max);
            over += usize::from(longer > f.upper);
        }
        assert!(unbounded >= 150, "unbounded in {unbounded} of 200");
        assert!(over <= 20, "exceeded in {over} of 200");
    }

    #[test]
    fn the_pivot_limit_is_exact_for_a_known_tail_index() {
        // k = 1: the limit is x_1 + (x_1 - x_m)(p^(-1/(m-1)) - 1), and over 20 000 uniform
        // samples of n = 500 (m = 10, p = 0.05) it falls below the end point 1 in 5 % of them
        // (binomial sd 0.15 %).
        let x = [3.0, 2.9, 2.5, 2.0];
        let r = 0.05f64.powf(-1.0 / 3.0) - 1.0;
        assert!((end_point_limit(&x, 1.0, 0.05) - (3.0 + 1.0 * r)).abs() < 1e-12);
        let mut misses = 0;
        for s in 0..20_000 {
            let mut v = bounded_sample(1.0, 1.0, 500, 1000 + s);
            v.sort_by(|a, b| b.total_cmp(a));
            misses += usize::from(end_point_limit(&v[..10], 1.0, 0.05) < 1.0);
        }
        let rate = misses as f64 / 20_000.0;
        assert!((rate - 0.05).abs() < 4.0 * 0.0016, "rate {rate}");
    }

    #[test]
    fn the_spacing_statistic_moves_up_with_the_tail_index() {
        // At k = 1 the top points are a uniform sample's: spacings of a Poisson process, so
        // E[(Gamma_j - Gamma_1) / (Gamma_m - Gamma_1)] = (j - 1) / (m - 1) and E[T] = 1/2.
        let t: Vec<f64> = [0.5, 1.0, 4.0]
            .iter()
            .map(|&k| {
                (0..300)
                    .map(|s| {
                        let mut v = bounded_sample(1.0, k, 3000, 50 + s);
                        v.sort_by(|a, b| b.total_cmp(a));
                        spacing_statistic(&v[..20])
                    })
                    .sum::<f64>()
                    / 300.0
            })
            .collect();
        assert!(t[0] < t[1] && t[1] < t[2], "{t:?}");
        assert!((t[1] - 0.5).abs() < 0.02, "{t:?}");
    }

    #[test]
    fn the_tabulated_curve_is_the_simulated_one() {
        let ((m, q), table) = DEFAULT_CURVE;
        let simulated = simulate_curve(m, q);
        let got: Vec<f64> = simulated.iter().map(|c| c.1).collect();
        assert_eq!(got, table.to_vec(), "regenerate TABLE from simulate_curve(40, 5e-4)");
        assert_eq!(quantile_curve(m, q).as_slice(), simulated.as_slice());
    }

    #[test]
    fn equal_values_are_their_own_bound() {
        let f = tail_fit(&[2.5; 10], 5, 100.0, 1e-3);
        assert_eq!((f.upper, f.end_point_upper), (2.5, Some(2.5)));
    }
}
