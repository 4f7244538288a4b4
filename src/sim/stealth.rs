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

use super::run::{CusumWeights, WindowStats};
use super::settings::DetectorSettings;

/// The unprotected loop's detectors the attacker sizes against: chi-square `(nu, bound)`, and
/// optionally the CUSUM (its weights, threshold `tau` and bound), each rate at most its bound.
#[derive(Clone, Copy, Debug)]
pub struct Unprotected<'a> {
    /// The chi-square threshold and the upper end of its false-alarm interval.
    pub chi: (f64, f64),
    /// The CUSUM's weights (the unprotected loop's, index 1), threshold and bound.
    pub cusum: Option<(&'a CusumWeights, f64, f64)>,
}

/// Calls `f(j, z_j)` with `z_j = z_free_j + s phi_j` for every sample `j` of one run (`ny`
/// per sample): the unprotected innovation at scale `s`, by superposition.
fn for_each_superposed(z_free: &[f32], phi: &[f64], ny: usize, s: f64, mut f: impl FnMut(usize, &[f64])) {
    let mut z = vec![0.0; ny];
    for (j, (zf, p)) in z_free.chunks_exact(ny).zip(phi.chunks_exact(ny)).enumerate() {
        for i in 0..ny {
            z[i] = f64::from(zf[i]) + s * p[i];
        }
        f(j, &z);
    }
}

/// The largest CUSUM statistic over one run's samples when `phi` is scaled by `s` (the
/// statistic from 0 at the window's start, as the simulator runs it).
pub fn cusum_window_max(z_free: &[f32], phi: &[f64], ny: usize, s: f64, c: &CusumWeights) -> f64 {
    let (mut stat, mut max) = (0.0f64, 0.0f64);
    for_each_superposed(z_free, phi, ny, s, |_, z| {
        stat = c.update(stat, c.distance(1, z));
        max = max.max(stat);
    });
    max
}

/// Fills the unprotected loop's (index 1) detector statistics of a window as the time loop
/// keeps them (`max_g` and its records, the CUSUM's maximum and its records), from one run's
/// attack-free innovations with `phi` scaled by `s` added: what simulating the unprotected loop
/// at that size would record, by superposition (docs/method.md §7.8).
pub fn fill_unprotected(
    w: &mut WindowStats,
    (z_free, phi): (&[f32], &[f64]),
    ny: usize,
    s: f64,
    dt: f64,
    cusum: Option<&CusumWeights>,
) {
    let mut stat = 0.0f64;
    for_each_superposed(z_free, phi, ny, s, |j, z| {
        let tw = j as f64 * dt;
        let g: f64 = z.iter().map(|v| v * v).sum();
        if g > w.max_g[1] {
            w.max_g[1] = g;
            w.records[1].push((tw, g));
        }
        if let Some(c) = cusum {
            stat = c.update(stat, c.distance(1, z));
            if stat > w.cusum_max[1] {
                w.cusum_max[1] = stat;
                w.cusum_records[1].push((tw, stat));
            }
        }
    });
}

/// The unprotected CUSUM's alarm rate over `runs` at scale `s` of `phi`, threshold `tau`.
pub fn unprotected_cusum_rate(runs: &[&[f32]], phi: &[f64], ny: usize, s: f64, (c, tau): (&CusumWeights, f64)) -> f64 {
    let above = crate::parallel::map_ordered(
        runs,
        crate::parallel::available_threads(),
        |z| cusum_window_max(z, phi, ny, s, c) > tau,
        |_| {},
    );
    above.iter().filter(|a| **a).count() as f64 / runs.len().max(1) as f64
}

/// `max_k ||z_k + s phi_k||^2` over one run's samples (`ny` per sample).
fn window_max(z_free: &[f32], phi: &[f64], ny: usize, s: f64) -> f64 {
    let mut max = 0.0f64;
    for_each_superposed(z_free, phi, ny, s, |_, z| max = max.max(z.iter().map(|v| v * v).sum::<f64>()));
    max
}

/// The unprotected alarm rate over `runs` (each its attack-free innovations) when `phi` (the
/// injection's term at the design's size, `ny` per sample) is scaled by `s`.
pub fn unprotected_rate(runs: &[&[f32]], phi: &[f64], ny: usize, s: f64, nu: f64) -> f64 {
    let above = crate::parallel::map_ordered(
        runs,
        crate::parallel::available_threads(),
        |z| window_max(z, phi, ny, s) > nu,
        |_| {},
    );
    above.iter().filter(|a| **a).count() as f64 / runs.len().max(1) as f64
}

/// The largest scale `s` of `phi` at which every detector of `det` alarms at most at its bound,
/// less the settings' back-off (0 when even the attack-free runs exceed it); searched from 0
/// up, doubling from 1, then bisected.
pub fn largest_stealthy_scale(
    runs: &[&[f32]],
    phi: &[f64],
    ny: usize,
    det: Unprotected<'_>,
    settings: &DetectorSettings,
) -> f64 {
    let (nu, bound) = det.chi;
    let ok = |s: f64| {
        unprotected_rate(runs, phi, ny, s, nu) <= bound
            && det.cusum.is_none_or(|(c, tau, b)| unprotected_cusum_rate(runs, phi, ny, s, (c, tau)) <= b)
    };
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
        let chi = |bound: f64| Unprotected { chi: (nu, bound), cusum: None };
        let s0 = largest_stealthy_scale(&runs, &phi, 1, chi(0.0), &d);
        assert!((s0 / (1.0 - back_off) - 0.8).abs() < 1e-7, "{s0}");
        let s1 = largest_stealthy_scale(&runs, &phi, 1, chi(0.5), &d);
        assert!((s1 / (1.0 - back_off) - 1.3).abs() < 1e-7, "{s1}");
        // Attack-free runs already above the bound: no stealthy size.
        let low = Unprotected { chi: (0.01, 0.0), cusum: None };
        assert_eq!(largest_stealthy_scale(&runs, &phi, 1, low, &d), 0.0);
    }

    #[test]
    fn the_cusum_by_hand_and_as_a_second_constraint() {
        // One output, W = 1, bias 0.5; run z = (0.5, 0.5, 0.5, 0.5), phi = (0, 1, 1, 0).
        // At s: r = (0.25, (0.5 + s)^2, (0.5 + s)^2, 0.25); S = 0, then (0.5 + s)^2 - 0.5 twice
        // (when positive), then - 0.25: the maximum is 2 ((0.5 + s)^2 - 0.5) for s >= 0.21.
        let z = [0.5f32; 4];
        let runs: Vec<&[f32]> = vec![&z];
        let phi = [0.0, 1.0, 1.0, 0.0];
        let c = CusumWeights { inv_cov: [vec![1.0], vec![1.0]], bias: 0.5 };
        assert!((cusum_window_max(&z, &phi, 1, 0.5, &c) - 1.0).abs() < 1e-12);
        assert_eq!(unprotected_cusum_rate(&runs, &phi, 1, 0.5, (&c, 0.99)), 1.0);
        assert_eq!(unprotected_cusum_rate(&runs, &phi, 1, 0.5, (&c, 1.01)), 0.0);
        // tau = 1: S_max = 2 (0.5 + s)^2 - 1 = 1 at s = 1 - 0.5 = 0.5; chi-square alone (nu = 4,
        // (0.5 + s)^2 = 4 at s = 1.5) allows three times more.
        let d = DetectorSettings::default();
        let alone = largest_stealthy_scale(&runs, &phi, 1, Unprotected { chi: (4.0, 0.0), cusum: None }, &d);
        assert!((alone / (1.0 - d.stealth_back_off) - 1.5).abs() < 1e-7, "{alone}");
        let both = Unprotected { chi: (4.0, 0.0), cusum: Some((&c, 1.0, 0.0)) };
        let s = largest_stealthy_scale(&runs, &phi, 1, both, &d);
        assert!((s / (1.0 - d.stealth_back_off) - 0.5).abs() < 1e-7, "{s}");
    }
}
