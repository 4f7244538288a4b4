//! The mask nonlinearity's Jacobian averaged along the sensor's trajectory (docs/method.md
//! §7.7): the observer's incremental term `G (phi(sat(xi + e)) - phi(sat(xi)))` linearised at
//! the mask's state is `G J(t) e` with a time-varying `J(t)`; its mean over the window a
//! lock-in measures is the linear time-invariant part of that term, which `T(jw)` leaves out.

use super::model::SimModel;
use crate::numerics::dense::saturate;
use crate::numerics::ode::{Rk4Work, rk4_step};
use faer::Mat;

/// The mean over the samples `k dt` in `[from, to]` of the observer's Jacobian
/// `d phi(sat(xi)) / d xi = J(sat xi) D(xi)` (`D` zeroes the columns of coordinates beyond the
/// box), along the sensor's mask trajectory from `xi0` at t = 0, stepped by RK4 at `dt` as the
/// simulator steps it. An estimate from one trajectory, not a bound.
pub fn mean_mask_jacobian(m: &SimModel, from: f64, to: f64, dt: f64) -> Mat<f64> {
    let n = m.nxi();
    let jac = m.phi.jacobian();
    let mut xi = m.xi0.clone();
    let mut work = Rk4Work::new(n);
    let (mut sat, mut j, mut sum) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
    let mut sat_stage = vec![0.0; n];
    let mut count = 0usize;
    let steps = (to / dt).round() as usize;
    let first = (from / dt).round() as usize;
    for k in 0..=steps {
        if k >= first {
            saturate(&xi, &m.sigma, &mut sat);
            jac.eval_into(&sat, &mut j);
            for (col, (&x, &s)) in xi.iter().zip(&m.sigma).enumerate() {
                if x.abs() <= s {
                    (0..n).for_each(|row| sum[row * n + col] += j[row * n + col]);
                }
            }
            count += 1;
        }
        if k < steps {
            rk4_step(
                |_, x, dx| {
                    m.phi_linear.mv(x, dx);
                    if m.saturate {
                        saturate(x, &m.sigma, &mut sat_stage);
                        m.phi_compiled.eval_add(&sat_stage, dx);
                    } else {
                        m.phi_compiled.eval_add(x, dx);
                    }
                },
                k as f64 * dt,
                dt,
                &mut xi,
                &mut work,
            );
        }
    }
    let count = count.max(1) as f64;
    Mat::from_fn(n, n, |row, col| sum[row * n + col] / count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::parse_design;
    use crate::pipeline::{simulation_model, synth};

    /// The Rossler mask's only Jacobian entry is `J_32 = -xi_2 / beta` in the reference design's
    /// coordinates, so the mean is `-mean(xi_2) / beta`. A second route to it: `xi_1' = -xi_2 -
    /// beta xi~_3` averages to `(xi_1(end) - xi_1(start)) / span`, so `mean(xi_2) = -beta
    /// mean(xi~_3)` up to `2 sigma_1 / span` (sigma_1 = 1.86), and the mean is `mean(xi~_3)`,
    /// which the test sums from its own trajectory (a different coordinate, not the Jacobian).
    #[test]
    fn the_reference_masks_mean_jacobian_is_minus_the_mean_of_xi2_over_beta() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/b747-rossler.toml");
        let d = parse_design(&std::fs::read(&path).unwrap(), &path).unwrap();
        let r = synth(&d, &Default::default(), &mut crate::Quiet).unwrap();
        let m = simulation_model(&d, &r).unwrap();
        let (from, to, dt) = (100.0, 1100.0, 1e-3);
        let jbar = mean_mask_jacobian(&m, from, to, dt);
        for row in 0..3 {
            for col in 0..3 {
                if (row, col) != (2, 1) {
                    assert_eq!(jbar[(row, col)], 0.0, "({row}, {col})");
                }
            }
        }
        // mean(xi~_3) over the same samples, by the identity mean(xi_2) = -beta mean(xi~_3) + O(1/span).
        let mut xi = m.xi0.clone();
        let mut work = Rk4Work::new(3);
        let (mut s3, mut count) = (0.0, 0.0);
        for k in 0..=((to / dt).round() as usize) {
            if k as f64 * dt >= from - 0.5 * dt {
                s3 += xi[2];
                count += 1.0;
            }
            rk4_step(
                |_, x, dx| {
                    m.phi_linear.mv(x, dx);
                    m.phi_compiled.eval_add(x, dx);
                },
                0.0,
                dt,
                &mut xi,
                &mut work,
            );
        }
        let beta = 100.0;
        let mean_xi2 = -beta * s3 / count;
        // J_32 = -xi_2 / beta: the mean is -mean(xi_2) / beta = mean(xi~_3), within the
        // boundary term 2 sigma_1 / (1000 s) / beta.
        let bound = 2.0 * 1.87 / (to - from) / beta;
        assert!((jbar[(2, 1)] + mean_xi2 / beta).abs() < bound, "{} vs {}", jbar[(2, 1)], -mean_xi2 / beta);
        assert!(jbar[(2, 1)] < -1e-3, "the Rossler xi_2 has a positive mean: {}", jbar[(2, 1)]);
    }
}
