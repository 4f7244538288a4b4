//! The sampled-data counterpart of `T(s)`: the exact discrete-time transfer from `phi_a` to the
//! masked innovation difference of the SIMULATED loops (RK4 steps at `dt`, the injection held
//! over each step, and with the held receiver the received signal and the input too),
//! linearised by dropping the mask nonlinearity's variation. It predicts what the simulator
//! measures, including the effect of the receiver's hold, which matters in the near-cancelling
//! directions where `T(jw)` is small.
//!
//! For `s' = M s + N w` with `w` held, one RK4 step is exactly `s+ = Phi s + Gamma w`
//! ([`rk4_linear_maps`]).

use super::exact::{STAGES, stage_gains};
use super::model::SimModel;
use super::settings::Receiver;
use crate::numerics::linalg::add_block as put;
use crate::numerics::ode::rk4_linear_maps;
use faer::prelude::*;
use faer::{Mat, c64};

/// The RK4 step maps `(Phi, Gamma)` of `s' = M s + N w` (see [`rk4_linear_maps`]).
pub fn rk4_maps(m: &Mat<f64>, n: &Mat<f64>, h: f64) -> (Mat<f64>, Mat<f64>) {
    rk4_linear_maps(m, n, h)
}

/// The discrete-time system `X+ = Ad X + Bd phi`, `dz = Cd X + phi` of the simulated loops:
/// the attacker's copy of the unprotected loop `(x_s, xh_s)` and the masked loop's deviation
/// `(dx, dxh)` from its nominal run.
pub struct SampledT {
    ad: Mat<f64>,
    bd: Mat<f64>,
    /// The exact receiver's stage gains `G_1..G_4` of `phi_a` (`None`: `phi_a` held, `bd`).
    stage_bd: Option<[Mat<f64>; 4]>,
    cd: Mat<f64>,
    h: f64,
}

impl SampledT {
    /// Builds the system for the model at step `h`, for the model's receiver.
    pub fn new(model: &SimModel, h: f64) -> Self {
        match model.settings.receiver {
            Receiver::Exact => Self::exact(model, h),
            Receiver::Hold => Self::held(model, h),
        }
    }

    /// The exact receiver's loops: a continuous attacker, `a = C (xh_s - x_s) + phi` at every
    /// stage, so the only input is `phi_a`, evaluated at the four stages as the simulator does
    /// (`Bd(w) = sum_i G_i e^{j w c_i h}`, [`stage_gains`]).
    fn exact(model: &SimModel, h: f64) -> Self {
        let mm = &model.mats;
        let (a, b, c, k) = (&mm.a, &mm.b, &mm.c, &mm.k);
        let (ab, bb, cb, lb, l) = (&mm.a_bar, &mm.b_bar, &mm.c_bar, &mm.l_bar, &mm.l_plain);
        let (nx, n, ny, nxi) = (model.nx(), model.n(), model.ny(), model.nxi());
        let dim = 3 * nx + n;
        let (o_xs, o_xhs, o_dx, o_dxh) = (0, nx, 2 * nx, 3 * nx);
        let mut mc = Mat::<f64>::zeros(dim, dim);
        // Attacker's copy: x_s' = A x_s - B K xh_s, xh_s' = (A - B K) xh_s + L phi.
        put(&mut mc, o_xs, o_xs, a, 1.0);
        put(&mut mc, o_xs, o_xhs, &(b * k), -1.0);
        put(&mut mc, o_xhs, o_xhs, &(a - b * k), 1.0);
        // Masked deviation: dx' = A dx - B K dxh_p,
        // dxh' = (Abar - Lbar Cbar) dxh - Bbar K dxh_p + Lbar (C dx + C (xh_s - x_s) + phi).
        put(&mut mc, o_dx, o_dx, a, 1.0);
        put(&mut mc, o_dx, o_dxh + nxi, &(b * k), -1.0);
        put(&mut mc, o_dxh, o_dxh, &(ab - lb * cb), 1.0);
        put(&mut mc, o_dxh, o_dxh + nxi, &(bb * k), -1.0);
        let lbc = lb * c;
        put(&mut mc, o_dxh, o_dx, &lbc, 1.0);
        put(&mut mc, o_dxh, o_xhs, &lbc, 1.0);
        put(&mut mc, o_dxh, o_xs, &lbc, -1.0);
        let mut nc = Mat::<f64>::zeros(dim, ny);
        put(&mut nc, o_xhs, 0, l, 1.0);
        put(&mut nc, o_dxh, 0, lb, 1.0);
        let (ad, bd) = rk4_maps(&mc, &nc, h);
        let stage_bd = Some(stage_gains(&mc, &nc, h));
        // dz = C dx + a - Cbar dxh with a = C (xh_s - x_s) + phi.
        let mut cd = Mat::<f64>::zeros(ny, dim);
        put(&mut cd, 0, o_xs, c, -1.0);
        put(&mut cd, 0, o_xhs, c, 1.0);
        put(&mut cd, 0, o_dx, c, 1.0);
        put(&mut cd, 0, o_dxh, cb, -1.0);
        Self { ad, bd, stage_bd, cd, h }
    }

    /// The held receiver's loops: `r` and `u` held over each step.
    fn held(model: &SimModel, h: f64) -> Self {
        let mm = &model.mats;
        let (a, b, c, k) = (&mm.a, &mm.b, &mm.c, &mm.k);
        let (ab, bb, cb, lb, l) = (&mm.a_bar, &mm.b_bar, &mm.c_bar, &mm.l_bar, &mm.l_plain);
        let (nx, n, ny, nu, nxi) = (model.nx(), model.n(), model.ny(), model.nu(), model.nxi());
        // Attacker's copy: x' = A x + B u, xh' = A xh + B u + L (r - C xh); inputs (r, u).
        let mut ms = Mat::<f64>::zeros(2 * nx, 2 * nx);
        put(&mut ms, 0, 0, a, 1.0);
        put(&mut ms, nx, nx, &(a - l * c), 1.0);
        let mut ns = Mat::<f64>::zeros(2 * nx, ny + nu);
        put(&mut ns, 0, ny, b, 1.0);
        put(&mut ns, nx, 0, l, 1.0);
        put(&mut ns, nx, ny, b, 1.0);
        // Masked deviation: dx' = A dx + B du, dxh' = (Abar - Lbar Cbar) dxh + Bbar du + Lbar dr.
        let mut mmat = Mat::<f64>::zeros(nx + n, nx + n);
        put(&mut mmat, 0, 0, a, 1.0);
        put(&mut mmat, nx, nx, &(ab - lb * cb), 1.0);
        let mut nm = Mat::<f64>::zeros(nx + n, ny + nu);
        put(&mut nm, 0, ny, b, 1.0);
        put(&mut nm, nx, 0, lb, 1.0);
        put(&mut nm, nx, ny, bb, 1.0);
        let (phs, gas) = rk4_maps(&ms, &ns, h);
        let (phm, gam) = rk4_maps(&mmat, &nm, h);
        // State X = [x_s, xh_s, dx, dxh]; held inputs as functions of X and phi:
        //   r_s = C xh_s + phi, u_s = -K xh_s,
        //   dr = C dx + C (xh_s - x_s) + phi, du = -K dxh_plant.
        let dim = 3 * nx + n;
        let (o_xs, o_xhs, o_dx, o_dxh) = (0, nx, 2 * nx, 3 * nx);
        let mut gs = Mat::<f64>::zeros(ny + nu, dim);
        put(&mut gs, 0, o_xhs, c, 1.0);
        put(&mut gs, ny, o_xhs, k, -1.0);
        let mut gm = Mat::<f64>::zeros(ny + nu, dim);
        put(&mut gm, 0, o_dx, c, 1.0);
        put(&mut gm, 0, o_xhs, c, 1.0);
        put(&mut gm, 0, o_xs, c, -1.0);
        put(&mut gm, ny, o_dxh + nxi, k, -1.0);
        let mut hphi = Mat::<f64>::zeros(ny + nu, ny);
        put(&mut hphi, 0, 0, &Mat::<f64>::identity(ny, ny), 1.0);
        let mut ad = Mat::<f64>::zeros(dim, dim);
        put(&mut ad, 0, 0, &phs, 1.0);
        put(&mut ad, o_dx, o_dx, &phm, 1.0);
        put(&mut ad, 0, 0, &(&gas * &gs), 1.0);
        put(&mut ad, o_dx, 0, &(&gam * &gm), 1.0);
        let mut bd = Mat::<f64>::zeros(dim, ny);
        put(&mut bd, 0, 0, &(&gas * &hphi), 1.0);
        put(&mut bd, o_dx, 0, &(&gam * &hphi), 1.0);
        // dz = dr - Cbar dxh = C dx + C (xh_s - x_s) + phi - Cbar dxh.
        let mut cd = Mat::<f64>::zeros(ny, dim);
        put(&mut cd, 0, o_dx, c, 1.0);
        put(&mut cd, 0, o_xhs, c, 1.0);
        put(&mut cd, 0, o_xs, c, -1.0);
        put(&mut cd, 0, o_dxh, cb, -1.0);
        Self { ad, bd, stage_bd: None, cd, h }
    }

    /// `T_d(e^{j w h}) = Cd (zI - Ad)^-1 Bd + I`.
    pub fn at(&self, w: f64) -> Mat<c64> {
        let d = self.ad.nrows();
        let z = c64::new((w * self.h).cos(), (w * self.h).sin());
        let m = Mat::from_fn(d, d, |i, j| if i == j { z } else { c64::new(0.0, 0.0) } - c64::new(self.ad[(i, j)], 0.0));
        let bc = match &self.stage_bd {
            None => Mat::from_fn(d, self.bd.ncols(), |i, j| c64::new(self.bd[(i, j)], 0.0)),
            Some(g) => {
                let phase = |c: f64| c64::new((w * c * self.h).cos(), (w * c * self.h).sin());
                Mat::from_fn(d, self.bd.ncols(), |i, j| {
                    STAGES.iter().zip(g).map(|(&c, gi)| phase(c) * gi[(i, j)]).fold(c64::new(0.0, 0.0), |a, b| a + b)
                })
            }
        };
        let x = m.partial_piv_lu().solve(&bc);
        let cc = Mat::from_fn(self.cd.nrows(), d, |i, j| c64::new(self.cd[(i, j)], 0.0));
        let mut t = &cc * &x;
        for i in 0..t.nrows() {
            t[(i, i)] += c64::new(1.0, 0.0);
        }
        t
    }
}
