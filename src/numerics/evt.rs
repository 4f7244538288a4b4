//! Extreme-value statistics of block maxima: the Gumbel law fitted by maximum likelihood, and
//! the quantile of the maximum over many more blocks than were observed (docs/method.md §2.1).
//!
//! The Gumbel law `G(x) = exp(-exp(-(x - mu) / beta))` is the limit law of block maxima with
//! light (exponential-type) tails. The maximum of a bounded attractor's coordinate has a finite
//! right end point (a Weibull-type tail), for which the Gumbel extrapolation is conservative:
//! it keeps growing like `beta ln N` where the true maxima level off.

use serde::Serialize;

/// Entries of the inverse Fisher information of the Gumbel law per observation, in units of
/// `beta^2`: `Var(mu) = 1.1087 beta^2 / n`, `Var(beta) = 0.6079 beta^2 / n`,
/// `Cov = 0.2570 beta^2 / n` (from `I = [[1, -(1 - g)], [-(1 - g), pi^2/6 + (1 - g)^2]] / beta^2`,
/// g Euler's constant).
const INV_FISHER: [f64; 3] = [1.108_665, 0.257_022, 0.607_927];

/// Bisection steps of the likelihood equation (each halves the bracket `[0, mean - min]`).
const BISECTION_STEPS: usize = 200;

/// A Gumbel law fitted to block maxima by maximum likelihood.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GumbelFit {
    /// Location `mu` (the mode of the block maxima).
    pub mu: f64,
    /// Scale `beta >= 0` (0 when every block maximum is the same).
    pub beta: f64,
    /// Number of block maxima fitted.
    pub n: usize,
}

/// Fits the Gumbel law to `x` (at least two finite values) by maximum likelihood: `beta` solves
/// `beta = mean(x) - sum(x e^{-x/beta}) / sum(e^{-x/beta})` (a bisection on `[0, mean - min]`,
/// where the equation changes sign), and `mu = -beta ln(mean(e^{-x/beta}))`.
pub fn fit_gumbel(x: &[f64]) -> GumbelFit {
    let n = x.len();
    let min = x.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = x.iter().sum::<f64>() / n as f64;
    let spread = mean - min;
    if n < 2 || spread <= 0.0 || !spread.is_finite() {
        return GumbelFit { mu: mean, beta: 0.0, n };
    }
    // Weights shifted by the minimum so that none overflows: w_j = e^{-(x_j - min)/beta} <= 1.
    let weighted_mean = |beta: f64| {
        let (mut sw, mut swx) = (0.0, 0.0);
        for &v in x {
            let w = (-(v - min) / beta).exp();
            sw += w;
            swx += w * (v - min);
        }
        min + swx / sw
    };
    let g = |beta: f64| beta - mean + weighted_mean(beta);
    let (mut lo, mut hi) = (0.0, spread);
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) < 0.0 { lo = mid } else { hi = mid }
    }
    let beta = 0.5 * (lo + hi);
    let mean_w = x.iter().map(|&v| (-(v - min) / beta).exp()).sum::<f64>() / n as f64;
    GumbelFit { mu: min - beta * mean_w.ln(), beta, n }
}

impl GumbelFit {
    /// The factor `c` with `mu + c beta` the level that the maximum of `blocks` independent
    /// block maxima exceeds with probability `exceedance`: `c = ln(blocks) - ln(-ln(1 - p))`.
    pub fn quantile_factor(blocks: f64, exceedance: f64) -> f64 {
        blocks.ln() - (-(-exceedance).ln_1p()).ln()
    }

    /// The level `mu + c beta` that the maximum of `blocks` block maxima exceeds with
    /// probability `exceedance` under the fitted law.
    pub fn max_quantile(&self, blocks: f64, exceedance: f64) -> f64 {
        self.mu + Self::quantile_factor(blocks, exceedance) * self.beta
    }

    /// The standard error of [`GumbelFit::max_quantile`] from the fit's asymptotic covariance
    /// (the delta method): `beta sqrt((1.1087 + 2 c 0.2570 + c^2 0.6079) / n)`.
    pub fn max_quantile_std_error(&self, blocks: f64, exceedance: f64) -> f64 {
        let c = Self::quantile_factor(blocks, exceedance);
        let [vm, cov, vb] = INV_FISHER;
        self.beta * ((vm + 2.0 * c * cov + c * c * vb) / self.n.max(1) as f64).sqrt()
    }

    /// The upper bound `max_quantile + z std_error`: the quantile with its estimation error.
    pub fn upper_bound(&self, blocks: f64, exceedance: f64, z: f64) -> f64 {
        self.max_quantile(blocks, exceedance) + z * self.max_quantile_std_error(blocks, exceedance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Gumbel variates by the inverse of the distribution function, `mu - beta ln(-ln u)`.
    fn sample(mu: f64, beta: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| mu - beta * (-rng.random_range(1e-300..1.0f64).ln()).ln()).collect()
    }

    #[test]
    fn the_fit_recovers_known_parameters_within_its_standard_errors() {
        let (mu, beta, n) = (3.0, 0.4, 4000);
        let f = fit_gumbel(&sample(mu, beta, n, 7));
        let se_mu = beta * (INV_FISHER[0] / n as f64).sqrt();
        let se_beta = beta * (INV_FISHER[2] / n as f64).sqrt();
        assert!((f.mu - mu).abs() < 4.0 * se_mu, "{f:?}");
        assert!((f.beta - beta).abs() < 4.0 * se_beta, "{f:?}");
        // Method of moments as a second estimator: beta = s sqrt(6) / pi.
        let x = sample(mu, beta, n, 7);
        let m = x.iter().sum::<f64>() / n as f64;
        let s = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        assert!((f.beta - s * 6f64.sqrt() / std::f64::consts::PI).abs() < 0.03 * beta);
    }

    #[test]
    fn equal_maxima_give_a_zero_scale_and_the_value_itself() {
        let f = fit_gumbel(&[2.5; 10]);
        assert_eq!((f.mu, f.beta), (2.5, 0.0));
        assert_eq!(f.upper_bound(1e4, 1e-3, 2.0), 2.5);
    }

    #[test]
    fn the_quantile_of_the_maximum_is_exceeded_at_the_stated_rate() {
        // The maximum of N = 50 Gumbel(0, 1) variates exceeds mu + c beta with probability p:
        // count it over 20 000 independent maxima (binomial standard error 0.0021 at p = 0.05).
        let (blocks, p) = (50.0, 0.05);
        let level = GumbelFit { mu: 0.0, beta: 1.0, n: 1 }.max_quantile(blocks, p);
        let maxima = 20_000;
        let x = sample(0.0, 1.0, maxima * 50, 11);
        let over = x.chunks(50).filter(|c| c.iter().copied().fold(f64::MIN, f64::max) > level).count();
        let rate = over as f64 / maxima as f64;
        assert!((rate - p).abs() < 4.0 * 0.0021, "rate {rate}");
        // And in closed form: 1 - G(level)^N = p.
        assert!((1.0 - (-(-level).exp() * blocks).exp() - p).abs() < 1e-12);
    }

    #[test]
    fn the_standard_error_matches_the_spread_of_repeated_fits() {
        // 400 fits of n = 64 maxima each: the empirical standard deviation of the fitted
        // quantile agrees with the delta method's to within its own sampling error (about
        // 1 / sqrt(2 * 400) = 3.5 %, and the asymptotics at n = 64, so 15 %).
        let (blocks, p, n) = (1000.0, 0.01, 64);
        let q: Vec<f64> = (0..400).map(|k| fit_gumbel(&sample(2.0, 0.5, n, 100 + k)).max_quantile(blocks, p)).collect();
        let m = q.iter().sum::<f64>() / q.len() as f64;
        let sd = (q.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (q.len() - 1) as f64).sqrt();
        let se = GumbelFit { mu: 2.0, beta: 0.5, n }.max_quantile_std_error(blocks, p);
        assert!((sd / se - 1.0).abs() < 0.15, "sd {sd} se {se}");
        let truth = GumbelFit { mu: 2.0, beta: 0.5, n }.max_quantile(blocks, p);
        assert!((m - truth).abs() < 0.15 * se, "mean {m} truth {truth}");
    }
}
