//! Ordinary differential equation integrators shared by the attractor stage and the simulator:
//! adaptive Dormand-Prince 5(4) with its 4th-order dense output, and classical fixed-step RK4.
//!
//! Both work on caller-owned slices and allocate only when they are created, never per step.

/// Tolerances and limits of the adaptive integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dopri5Settings {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: f64,
    /// Largest step allowed (also bounds how coarse the dense trajectory can be).
    pub h_max: f64,
    /// Upper bound on accepted plus rejected steps before giving up.
    pub max_steps: u64,
}

impl Default for Dopri5Settings {
    fn default() -> Self {
        Self { rtol: 1e-9, atol: 1e-9, h_max: f64::INFINITY, max_steps: 50_000_000 }
    }
}

/// Why an integration stopped early.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The step size underflowed (stiffness or a singularity).
    #[error("step size underflow at t = {t}")]
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
    },
    /// `max_steps` was exhausted.
    #[error("more than {max_steps} steps before t_end (reached t = {t})")]
    TooManySteps {
        /// The limit.
        max_steps: u64,
        /// Time reached.
        t: f64,
    },
    /// The state stopped being finite.
    #[error("state is not finite at t = {t}")]
    NonFinite {
        /// Time reached.
        t: f64,
    },
}

/// Counters of an adaptive run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct OdeStats {
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
    /// Final time reached.
    pub t_final: f64,
}

/// What a step observer asks the integrator to do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Keep integrating.
    Continue,
    /// Stop now (the observer has seen enough, e.g. divergence).
    Stop,
}

/// An accepted step, with the dense-output interpolant over it.
pub struct Step<'a> {
    /// Start time of the step.
    pub t0: f64,
    /// End time of the step.
    pub t1: f64,
    /// State at `t0`.
    pub y0: &'a [f64],
    /// State at `t1`.
    pub y1: &'a [f64],
    /// Derivative at `t0`.
    pub f0: &'a [f64],
    /// Derivative at `t1`.
    pub f1: &'a [f64],
    rcont: [&'a [f64]; 5],
}

impl Step<'_> {
    /// Component `i` of the 4th-order dense output at `t0 + theta (t1 - t0)`, `theta` in [0, 1].
    pub fn interpolate(&self, i: usize, theta: f64) -> f64 {
        let [r1, r2, r3, r4, r5] = self.rcont;
        let th1 = 1.0 - theta;
        r1[i] + theta * (r2[i] + th1 * (r3[i] + theta * (r4[i] + th1 * r5[i])))
    }
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Integrates `y' = f(t, y)` from `t0` to `t_end` with Dormand-Prince 5(4), calling `observe`
/// after every accepted step. On return `y` holds the state at the time reached.
pub fn dopri5<F, O>(
    mut f: F,
    t0: f64,
    y: &mut [f64],
    t_end: f64,
    settings: &Dopri5Settings,
    mut observe: O,
) -> Result<OdeStats, OdeError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
    O: FnMut(&Step<'_>) -> Flow,
{
    let n = y.len();
    let mut k = vec![vec![0.0; n]; 7];
    let mut ytmp = vec![0.0; n];
    let mut ynew = vec![0.0; n];
    let mut rc = vec![vec![0.0; n]; 5];
    let mut stats = OdeStats { t_final: t0, ..OdeStats::default() };
    let mut t = t0;
    if !y.iter().all(|v| v.is_finite()) {
        return Err(OdeError::NonFinite { t });
    }
    f(t, y, &mut k[0]);
    stats.evaluations += 1;

    let span = t_end - t0;
    if span <= 0.0 {
        return Ok(stats);
    }
    let h_max = settings.h_max.min(span);
    let mut h = initial_step(&mut f, t, y, &k[0], settings, h_max, &mut ytmp, &mut ynew);
    stats.evaluations += 1;
    let mut err_old: f64 = 1e-4;
    let mut last_rejected = false;

    loop {
        if stats.accepted + stats.rejected >= settings.max_steps {
            return Err(OdeError::TooManySteps { max_steps: settings.max_steps, t });
        }
        let last = t + h >= t_end - 1e-12 * span.abs();
        if last {
            h = t_end - t;
        }
        if h.abs() < 16.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(OdeError::StepSizeUnderflow { t });
        }
        // Stages.
        let (k1, rest) = k.split_at_mut(1);
        let k1 = &k1[0];
        let [k2, k3, k4, k5, k6, k7] = rest else { unreachable!() };
        for i in 0..n {
            ytmp[i] = y[i] + h * A21 * k1[i];
        }
        f(t + C2 * h, &ytmp, k2);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        f(t + C3 * h, &ytmp, k3);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        f(t + C4 * h, &ytmp, k4);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        f(t + C5 * h, &ytmp, k5);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        f(t + h, &ytmp, k6);
        for i in 0..n {
            ynew[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        f(t + h, &ynew, k7);
        stats.evaluations += 6;

        let mut err = 0.0;
        for i in 0..n {
            let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sk = settings.atol + settings.rtol * y[i].abs().max(ynew[i].abs());
            err += (e / sk).powi(2);
        }
        let err = (err / n.max(1) as f64).sqrt();
        if !err.is_finite() {
            if !ynew.iter().all(|v| v.is_finite()) && h.abs() < 1e-10 * span.abs() {
                return Err(OdeError::NonFinite { t });
            }
            h *= 0.1;
            stats.rejected += 1;
            last_rejected = true;
            continue;
        }

        if err <= 1.0 {
            // Accept: dense output coefficients, then hand the step to the observer.
            for i in 0..n {
                let dy = ynew[i] - y[i];
                let bspl = h * k1[i] - dy;
                rc[0][i] = y[i];
                rc[1][i] = dy;
                rc[2][i] = bspl;
                rc[3][i] = dy - h * k7[i] - bspl;
                rc[4][i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            }
            stats.accepted += 1;
            let t_new = if last { t_end } else { t + h };
            let flow = observe(&Step {
                t0: t,
                t1: t_new,
                y0: y,
                y1: &ynew,
                f0: k1,
                f1: k7,
                rcont: [&rc[0], &rc[1], &rc[2], &rc[3], &rc[4]],
            });
            y.copy_from_slice(&ynew);
            k.swap(0, 6);
            t = t_new;
            stats.t_final = t;
            if last || flow == Flow::Stop {
                return Ok(stats);
            }
            // PI step-size control (Hairer's beta = 0.04).
            let fac = 0.9 * err.max(1e-10).powf(-0.17) * err_old.powf(0.04);
            let fac = fac.clamp(0.2, 10.0);
            h *= if last_rejected { fac.min(1.0) } else { fac };
            h = h.min(h_max);
            err_old = err.max(1e-4);
            last_rejected = false;
        } else {
            let fac = (0.9 * err.powf(-0.2)).max(0.2);
            h *= fac;
            stats.rejected += 1;
            last_rejected = true;
        }
    }
}

/// Hairer's starting-step heuristic (one extra evaluation).
#[allow(clippy::too_many_arguments)]
fn initial_step<F>(
    f: &mut F,
    t: f64,
    y: &[f64],
    f0: &[f64],
    s: &Dopri5Settings,
    h_max: f64,
    ytmp: &mut [f64],
    f1: &mut [f64],
) -> f64
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let n = y.len().max(1) as f64;
    let sk = |i: usize| s.atol + s.rtol * y[i].abs();
    let d0 = (y.iter().enumerate().map(|(i, v)| (v / sk(i)).powi(2)).sum::<f64>() / n).sqrt();
    let d1 = (f0.iter().enumerate().map(|(i, v)| (v / sk(i)).powi(2)).sum::<f64>() / n).sqrt();
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
    h0 = h0.min(h_max);
    for i in 0..y.len() {
        ytmp[i] = y[i] + h0 * f0[i];
    }
    f(t + h0, ytmp, f1);
    let d2 = (f1.iter().zip(f0).enumerate().map(|(i, (a, b))| ((a - b) / sk(i)).powi(2)).sum::<f64>() / n).sqrt() / h0;
    let dm = d1.max(d2);
    let h1 = if dm <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / dm).powf(0.2) };
    (100.0 * h0).min(h1).min(h_max)
}

/// Preallocated stage storage for [`rk4_step`].
#[derive(Clone, Debug)]
pub struct Rk4Work {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4Work {
    /// Storage for a system of dimension `n`.
    pub fn new(n: usize) -> Self {
        Self { k1: vec![0.0; n], k2: vec![0.0; n], k3: vec![0.0; n], k4: vec![0.0; n], tmp: vec![0.0; n] }
    }
}

/// One classical Runge-Kutta step of size `h` in place: `y <- y(t + h)` to 4th order.
#[inline]
pub fn rk4_step<F>(mut f: F, t: f64, h: f64, y: &mut [f64], w: &mut Rk4Work)
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    f(t, y, &mut w.k1);
    for ((tmp, y), k) in w.tmp.iter_mut().zip(y.iter()).zip(&w.k1) {
        *tmp = y + 0.5 * h * k;
    }
    f(t + 0.5 * h, &w.tmp, &mut w.k2);
    for ((tmp, y), k) in w.tmp.iter_mut().zip(y.iter()).zip(&w.k2) {
        *tmp = y + 0.5 * h * k;
    }
    f(t + 0.5 * h, &w.tmp, &mut w.k3);
    for ((tmp, y), k) in w.tmp.iter_mut().zip(y.iter()).zip(&w.k3) {
        *tmp = y + h * k;
    }
    f(t + h, &w.tmp, &mut w.k4);
    let h6 = h / 6.0;
    for ((((y, k1), k2), k3), k4) in y.iter_mut().zip(&w.k1).zip(&w.k2).zip(&w.k3).zip(&w.k4) {
        *y += h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
}

/// The exact effect of one [`rk4_step`] on a linear system `s' = M s + N w` with `w` held:
/// `s+ = Phi s + Gamma w` with `Phi = sum_{k<=4} (hM)^k / k!` and
/// `Gamma = h sum_{k<=3} (hM)^k / (k+1)! N` (RK4 reproduces the Taylor polynomial of degree 4).
pub fn rk4_linear_maps(m: &faer::Mat<f64>, n: &faer::Mat<f64>, h: f64) -> (faer::Mat<f64>, faer::Mat<f64>) {
    let d = m.nrows();
    let hm = m * h;
    let id = faer::Mat::<f64>::identity(d, d);
    let hm2 = &hm * &hm;
    let hm3 = &hm2 * &hm;
    let hm4 = &hm3 * &hm;
    let phi = &id + &hm + &hm2 * 0.5 + &hm3 * (1.0 / 6.0) + &hm4 * (1.0 / 24.0);
    let psi = &id + &hm * 0.5 + &hm2 * (1.0 / 6.0) + &hm3 * (1.0 / 24.0);
    (phi, &psi * n * h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_maps_equal_an_rk4_step() {
        let m = faer::Mat::from_fn(3, 3, |i, j| [[-0.5, 2.0, 0.1], [-2.0, -0.5, 1.0], [0.3, 0.0, -1.5]][i][j]);
        let n = faer::Mat::from_fn(3, 2, |i, j| [[1.0, 0.0], [0.5, -1.0], [0.0, 2.0]][i][j]);
        let (w, h) = ([0.7, -0.2], 0.05);
        let mut y = [1.0, -0.5, 2.0];
        let y0 = y;
        let mut work = Rk4Work::new(3);
        rk4_step(
            |_, x, dx| {
                (0..3).for_each(|i| {
                    dx[i] = (0..3).map(|j| m[(i, j)] * x[j]).sum::<f64>() + n[(i, 0)] * w[0] + n[(i, 1)] * w[1]
                })
            },
            0.0,
            h,
            &mut y,
            &mut work,
        );
        let (phi, gamma) = rk4_linear_maps(&m, &n, h);
        for i in 0..3 {
            let v: f64 = (0..3).map(|j| phi[(i, j)] * y0[j]).sum::<f64>() + gamma[(i, 0)] * w[0] + gamma[(i, 1)] * w[1];
            assert!((v - y[i]).abs() < 1e-14, "{v} vs {}", y[i]);
        }
    }

    /// Harmonic oscillator x'' = -x: exact solution (cos t, -sin t) from (1, 0).
    fn osc(_t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    #[test]
    fn dopri5_meets_tolerance_and_dense_output_is_accurate() {
        let mut y = [1.0, 0.0];
        let s = Dopri5Settings { rtol: 1e-10, atol: 1e-10, ..Default::default() };
        let mut worst_dense: f64 = 0.0;
        let stats = dopri5(osc, 0.0, &mut y, 20.0, &s, |st| {
            for &th in &[0.25, 0.5, 0.75] {
                let t = st.t0 + th * (st.t1 - st.t0);
                worst_dense = worst_dense.max((st.interpolate(0, th) - t.cos()).abs());
            }
            Flow::Continue
        })
        .unwrap();
        assert!((y[0] - 20f64.cos()).abs() < 1e-8, "end error {}", (y[0] - 20f64.cos()).abs());
        assert!((y[1] + 20f64.sin()).abs() < 1e-8);
        // The interpolant is 4th order: with steps tuned to 1e-10 its error stays near that.
        assert!(worst_dense < 1e-8, "dense output error {worst_dense}");
        assert!(stats.accepted > 10 && stats.t_final == 20.0);
    }

    #[test]
    fn rk4_error_is_fourth_order() {
        // Halving h must divide the global error by about 2^4 = 16.
        let run = |h: f64| {
            let mut y = [1.0, 0.0];
            let mut w = Rk4Work::new(2);
            let steps = (10.0 / h).round() as usize;
            for k in 0..steps {
                rk4_step(osc, k as f64 * h, h, &mut y, &mut w);
            }
            (y[0] - 10f64.cos()).abs()
        };
        let ratio = run(0.02) / run(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
