//! Detector-relative stealth (docs/method.md §7.8): the attacker knows the plant, the
//! unprotected estimator and its chi-square detector `z'z > nu`, and sizes the FDI so that the
//! unprotected detector's alarm rate stays inside the false-alarm rate's confidence interval.
//!
//! The unprotected loop is linear and the injection makes its innovation exactly
//! `z_free + phi_a` at the samples (§7.4), so its alarm rate at any size `M` follows from the
//! attack-free innovations of the seeded runs without running them again:
//! `rate(M) = (1/R) #{runs: max_k ||z_free_k + (M / M0) phi_a0_k||^2 > nu}`. The largest `M` with
//! `rate(M)` at most the interval's upper end is found by doubling, then bisection. The masked
//! loop (nonlinear) is then simulated at that `M` on the same seeds ([`super::detection::Stealth`]).

use super::settings::DetectorSettings;

/// `max_k ||z_k + s phi_k||^2` over one run's samples (`ny` per sample).
fn window_max(z_free: &[f32], phi: &[f64], ny: usize, s: f64) -> f64 {
    z_free
        .chunks_exact(ny)
        .zip(phi.chunks_exact(ny))
        .map(|(z, p)| z.iter().zip(p).map(|(&z, &p)| (f64::from(z) + s * p).powi(2)).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The unprotected alarm rate over `runs` (each its attack-free innovations) when `phi` (the
/// injection's term at the design's size, `ny` per sample) is scaled by `s`.
pub fn unprotected_rate(runs: &[&[f32]], phi: &[f64], ny: usize, s: f64, nu: f64) -> f64 {
    runs.iter().filter(|z| window_max(z, phi, ny, s) > nu).count() as f64 / runs.len().max(1) as f64
}

/// The largest scale `s` of `phi` with `unprotected_rate(s) <= bound`, less the settings'
/// back-off (0 when even the attack-free runs exceed it); the rate is searched from 0 up,
/// doubling from 1, then bisected.
pub fn largest_stealthy_scale(
    runs: &[&[f32]],
    phi: &[f64],
    ny: usize,
    (nu, bound): (f64, f64),
    settings: &DetectorSettings,
) -> f64 {
    let ok = |s: f64| unprotected_rate(runs, phi, ny, s, nu) <= bound;
    if !ok(0.0) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..settings.stealth_doublings {
        if !ok(hi) {
            break;
        }
        lo = hi;
        hi *= 2.0;
    }
    if ok(hi) {
        return hi;
    }
    for _ in 0..settings.stealth_bisections {
        let mid = 0.5 * (lo + hi);
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo * (1.0 - settings.stealth_back_off)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_is_where_the_alarm_count_first_exceeds_the_bound() {
        // Two runs, one output, three samples; phi = (0, 1, 0). Run maxima of (z + s phi)^2:
        // run 1 z = (0.1, 0.2, 0.1) -> (0.2 + s)^2; run 2 z = (0.5, -0.3, 0.0) -> max(0.25, (s - 0.3)^2).
        let r1 = [0.1f32, 0.2, 0.1];
        let r2 = [0.5f32, -0.3, 0.0];
        let runs: Vec<&[f32]> = vec![&r1, &r2];
        let phi = [0.0, 1.0, 0.0];
        let (nu, d) = (1.0, DetectorSettings::default());
        let back_off = d.stealth_back_off;
        // Rate 0 up to s = 0.8 (run 1 reaches 1 there), 1/2 up to s = 1.3 (run 2), then 1.
        assert_eq!(unprotected_rate(&runs, &phi, 1, 0.79, nu), 0.0);
        assert_eq!(unprotected_rate(&runs, &phi, 1, 1.0, nu), 0.5);
        assert_eq!(unprotected_rate(&runs, &phi, 1, 1.31, nu), 1.0);
        // The crossings less the back-off (f32's 0.2 and 0.3 move them by about 1e-8).
        let s0 = largest_stealthy_scale(&runs, &phi, 1, (nu, 0.0), &d);
        assert!((s0 / (1.0 - back_off) - 0.8).abs() < 1e-7, "{s0}");
        let s1 = largest_stealthy_scale(&runs, &phi, 1, (nu, 0.5), &d);
        assert!((s1 / (1.0 - back_off) - 1.3).abs() < 1e-7, "{s1}");
        // Attack-free runs already above the bound: no stealthy size.
        assert_eq!(largest_stealthy_scale(&runs, &phi, 1, (0.01, 0.0), &d), 0.0);
    }
}
