//! The H-infinity norm `||C (sI - A)^-1 B||_inf` of a stable system as a certified bracket, by
//! the level-set method of [`super::hamiltonian`] on `H(g) = [[A, B B'/g], [-C'C/g, -A']]`
//! (Bruinsma-Steinbuch). The bounded-real check of an observer gain uses it. Its discrete
//! counterpart on the unit circle, [`hinf_norm_discrete`], runs the same iteration through the
//! Cayley map of [`super::hamiltonian::circle_level_set_extremum`].

use super::hamiltonian::{Extremum, circle_level_set_extremum, level_set_extremum};
use super::linalg::{NoConvergence, eigenvalues, max_abs};
use faer::prelude::*;
use faer::{Mat, MatRef, c64};
use serde::Serialize;

/// A bracket on the H-infinity norm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HinfNorm {
    /// Attained value `sigma_max(G(j w*))` (a lower bound).
    pub lower: f64,
    /// Certified upper bound (infinite when `A` is not Hurwitz).
    pub upper: f64,
    /// The frequency `w*` (rad/s; for the discrete norm, the angle `theta*` in rad).
    pub omega: f64,
    /// Whether `A` is Hurwitz (for the discrete norm: Schur, spectral radius below 1).
    pub stable: bool,
}

/// `sigma_max(C (z I - A)^-1 B)` at `z = e^{j theta}`.
pub fn gain_at_angle(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    theta: f64,
) -> Result<f64, NoConvergence> {
    sigma_max_at(a, b, c, c64::new(theta.cos(), theta.sin()))
}

/// The discrete H-infinity norm `sup over |z| = 1 of sigma_max(C (z I - A)^-1 B)` to relative
/// bracket width `rel_tol`, by level sets of the pencil `L - z M`, `L = [[A, B B'/g], [0, I]]`,
/// `M = [[I, 0], [C'C/g, A']]` (its unit-circle eigenvalues are where `g` is a singular value;
/// eliminate `u = C x / g`, `v = B' p / g` from `z x = A x + B v`, `conj(z) p = A' p + C' u`).
/// Infinite unless `A` is Schur stable; an unresolved test gives an explicitly uncertified
/// (infinite) upper end.
pub fn hinf_norm_discrete(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    rel_tol: f64,
) -> Result<HinfNorm, NoConvergence> {
    let poles = eigenvalues(a)?;
    let stable = poles.iter().all(|z| z.norm() < 1.0);
    if !stable {
        return Ok(HinfNorm { lower: f64::INFINITY, upper: f64::INFINITY, omega: 0.0, stable });
    }
    if max_abs(b) == 0.0 || max_abs(c) == 0.0 {
        return Ok(HinfNorm { lower: 0.0, upper: 0.0, omega: 0.0, stable });
    }
    let mut seeds = vec![0.0, std::f64::consts::PI];
    seeds.extend(poles.iter().map(|z| z.im.atan2(z.re).abs()));
    let g0 = seeds.iter().map(|&t| gain_at_angle(a, b, c, t)).try_fold(0.0_f64, |m, v| v.map(|v| m.max(v)))?;
    let (bbt, ctc, n) = (b * b.transpose(), c.transpose() * c, a.nrows());
    let pencil = |g: f64| {
        let id = |i: usize, j: usize| f64::from(u8::from(i == j));
        let l = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => a[(i, j)],
            (true, false) => bbt[(i, j - n)] / g,
            (false, true) => 0.0,
            (false, false) => id(i - n, j - n),
        });
        let m = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => id(i, j),
            (true, false) => 0.0,
            (false, true) => ctc[(i - n, j)] / g,
            (false, false) => a[(j - n, i - n)],
        });
        (l, m)
    };
    let curve = |t: f64| gain_at_angle(a, b, c, t);
    match circle_level_set_extremum(curve, pencil, &seeds, rel_tol * g0, Extremum::Max)? {
        Some(br) => Ok(HinfNorm { lower: br.lower, upper: br.upper, omega: br.argmin, stable }),
        None => Ok(HinfNorm { lower: g0, upper: f64::INFINITY, omega: 0.0, stable }),
    }
}

/// `sigma_max(C (j w I - A)^-1 B)`.
pub fn gain_at(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>, w: f64) -> Result<f64, NoConvergence> {
    sigma_max_at(a, b, c, c64::new(0.0, w))
}

/// `sigma_max(C (z I - A)^-1 B)` at a complex `z`.
fn sigma_max_at(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>, z: c64) -> Result<f64, NoConvergence> {
    let n = a.nrows();
    let m = Mat::from_fn(n, n, |i, j| if i == j { z - a[(i, j)] } else { c64::new(-a[(i, j)], 0.0) });
    let bc = Mat::from_fn(n, b.ncols(), |i, j| c64::new(b[(i, j)], 0.0));
    let x = m.partial_piv_lu().solve(&bc);
    let cc = Mat::from_fn(c.nrows(), n, |i, j| c64::new(c[(i, j)], 0.0));
    let s = (&cc * &x).singular_values().map_err(|_| NoConvergence("complex SVD"))?;
    Ok(s.first().copied().unwrap_or(0.0))
}

/// The H-infinity norm to relative bracket width `rel_tol`.
pub fn hinf_norm(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    rel_tol: f64,
) -> Result<HinfNorm, NoConvergence> {
    let poles = eigenvalues(a)?;
    let stable = poles.iter().all(|z| z.re < 0.0);
    if !stable {
        return Ok(HinfNorm { lower: f64::INFINITY, upper: f64::INFINITY, omega: 0.0, stable });
    }
    if max_abs(b) == 0.0 || max_abs(c) == 0.0 {
        return Ok(HinfNorm { lower: 0.0, upper: 0.0, omega: 0.0, stable });
    }
    let mut seeds = vec![0.0];
    seeds.extend(poles.iter().map(|z| z.im.abs()));
    seeds.extend(poles.iter().map(|z| z.norm()));
    let g0 = seeds.iter().map(|&w| gain_at(a, b, c, w)).try_fold(0.0_f64, |m, v| v.map(|v| m.max(v)))?;
    let bbt = b * b.transpose();
    let ctc = c.transpose() * c;
    let n = a.nrows();
    let ham = |g: f64| {
        Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => a[(i, j)],
            (true, false) => bbt[(i, j - n)] / g,
            (false, true) => -ctc[(i - n, j)] / g,
            (false, false) => -a[(j - n, i - n)],
        })
    };
    let tol = rel_tol * g0;
    match level_set_extremum(|w| gain_at(a, b, c, w), ham, &seeds, tol, Extremum::Max)? {
        Some(br) => Ok(HinfNorm { lower: br.lower, upper: br.upper, omega: br.argmin, stable }),
        None => {
            // Unresolved level-set test: fall back to a dense frequency sweep with a crude,
            // explicitly uncertified upper estimate (never used to declare anything verified).
            let w_top = seeds.iter().copied().fold(1.0, f64::max) * 100.0;
            let mut best = (g0, 0.0);
            for k in 0..20_000 {
                let w = w_top * (k as f64 / 20_000.0).powi(2);
                let v = gain_at(a, b, c, w)?;
                if v > best.0 {
                    best = (v, w);
                }
            }
            Ok(HinfNorm { lower: best.0, upper: f64::INFINITY, omega: best.1, stable })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::mat_from_rows;

    #[test]
    fn gain_at_is_the_transfer_modulus_and_a_zero_input_or_output_has_norm_zero() {
        // G(jw) = 1 / (1 - w^2 + 2 z j w) for the system of the test below.
        let z = 0.1;
        let a = mat_from_rows(&[vec![0.0, 1.0], vec![-1.0, -2.0 * z]]);
        let b = mat_from_rows(&[vec![0.0], vec![1.0]]);
        let c = mat_from_rows(&[vec![1.0, 0.0]]);
        for w in [0.0_f64, 0.5, 1.0, 3.0] {
            let exact = 1.0 / ((1.0 - w * w).powi(2) + (2.0 * z * w).powi(2)).sqrt();
            let g = gain_at(a.as_ref(), b.as_ref(), c.as_ref(), w).unwrap();
            assert!((g - exact).abs() <= 1e-12 * exact, "w = {w}: {g} vs {exact}");
        }
        // B = 0 or C = 0 (not both): the norm is exactly 0, with no level-set search.
        let zero_b = mat_from_rows(&[vec![0.0], vec![0.0]]);
        let zero_c = mat_from_rows(&[vec![0.0, 0.0]]);
        for (b, c) in [(&zero_b, &c), (&b, &zero_c)] {
            let h = hinf_norm(a.as_ref(), b.as_ref(), c.as_ref(), 1e-9).unwrap();
            assert_eq!((h.lower, h.upper, h.stable), (0.0, 0.0, true));
        }
        // A marginally stable A (a pole at 0) is not Hurwitz: the norm is infinite.
        let marginal = mat_from_rows(&[vec![0.0, 1.0], vec![0.0, -1.0]]);
        let h = hinf_norm(marginal.as_ref(), b.as_ref(), c.as_ref(), 1e-9).unwrap();
        assert!(!h.stable && h.upper == f64::INFINITY);
    }

    /// `1 / (z - a)` peaks at `z = sign(a)` with `1 / (1 - |a|)`; a resonant pair
    /// `z^2 - 2 r cos(p) z + r^2` against its value on a fine grid of the circle.
    #[test]
    fn the_discrete_norm_matches_closed_forms_and_a_grid() {
        let one = mat_from_rows(&[vec![1.0]]);
        for a in [0.5, -0.7, 0.95] {
            let h = hinf_norm_discrete(mat_from_rows(&[vec![a]]).as_ref(), one.as_ref(), one.as_ref(), 1e-10).unwrap();
            let exact = 1.0 / (1.0 - f64::abs(a));
            assert!(h.lower <= exact * (1.0 + 1e-12) && exact <= h.upper * (1.0 + 1e-12), "{a}: {h:?}");
            assert!((h.omega - if a > 0.0 { 0.0 } else { std::f64::consts::PI }).abs() < 1e-6, "{a}: {h:?}");
        }
        let (r, p) = (0.9f64, 0.8f64);
        let a = mat_from_rows(&[vec![0.0, 1.0], vec![-r * r, 2.0 * r * p.cos()]]);
        let (b, c) = (mat_from_rows(&[vec![0.0], vec![1.0]]), mat_from_rows(&[vec![1.0, 0.0]]));
        let h = hinf_norm_discrete(a.as_ref(), b.as_ref(), c.as_ref(), 1e-10).unwrap();
        let grid = (0..=200_000)
            .map(|k| gain_at_angle(a.as_ref(), b.as_ref(), c.as_ref(), std::f64::consts::PI * k as f64 / 2e5).unwrap())
            .fold(0.0, f64::max);
        assert!(grid <= h.upper * (1.0 + 1e-12) && h.lower >= grid * (1.0 - 1e-6), "{h:?} vs grid {grid}");
        let unstable = mat_from_rows(&[vec![1.0]]);
        assert!(!hinf_norm_discrete(unstable.as_ref(), one.as_ref(), one.as_ref(), 1e-9).unwrap().stable);
    }

    #[test]
    fn second_order_resonance_peak() {
        // G(s) = 1 / (s^2 + 2 z s + 1): peak 1 / (2 z sqrt(1 - z^2)) at w = sqrt(1 - 2 z^2).
        let z = 0.1;
        let a = mat_from_rows(&[vec![0.0, 1.0], vec![-1.0, -2.0 * z]]);
        let b = mat_from_rows(&[vec![0.0], vec![1.0]]);
        let c = mat_from_rows(&[vec![1.0, 0.0]]);
        let h = hinf_norm(a.as_ref(), b.as_ref(), c.as_ref(), 1e-9).unwrap();
        let exact = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        assert!(h.lower <= exact * (1.0 + 1e-12) && exact <= h.upper * (1.0 + 1e-12), "{h:?} vs {exact}");
        assert!(h.upper - h.lower <= 1e-8 * exact);
        assert!((h.omega - (1.0 - 2.0 * z * z).sqrt()).abs() < 1e-5);
    }
}
