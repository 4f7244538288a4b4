//! The sampled-data counterpart of `T(s)`: the exact discrete-time transfer from `phi_a` to the
//! masked innovation difference of the SIMULATED loops (sample and hold at `dt`, RK4 steps),
//! linearised by dropping the mask nonlinearity's variation. It predicts what the simulator
//! measures, including the effect of the receiver's hold, which matters in the near-cancelling
//! directions where `T(jw)` is small.
//!
//! For `s' = M s + N w` with `w` held, one RK4 step is exactly `s+ = Phi s + Gamma w`
//! ([`rk4_linear_maps`]).

use super::model::SimModel;
use crate::numerics::ode::rk4_linear_maps;
use faer::prelude::*;
use faer::{Mat, c64};

/// The RK4 step maps `(Phi, Gamma)` of `s' = M s + N w` (see [`rk4_linear_maps`]).
pub fn rk4_maps(m: &Mat<f64>, n: &Mat<f64>, h: f64) -> (Mat<f64>, Mat<f64>) {
    rk4_linear_maps(m, n, h)
}

fn put(dst: &mut Mat<f64>, r: usize, c: usize, src: &Mat<f64>, scale: f64) {
    for j in 0..src.ncols() {
        for i in 0..src.nrows() {
            dst[(r + i, c + j)] += scale * src[(i, j)];
        }
    }
}

/// The discrete-time system `X+ = Ad X + Bd phi`, `dz = Cd X + phi` of the simulated loops:
/// the attacker's copy of the unprotected loop `(x_s, xh_s)` and the masked loop's deviation
/// `(dx, dxh)` from its nominal run.
pub struct SampledT {
    ad: Mat<f64>,
    bd: Mat<f64>,
    cd: Mat<f64>,
    h: f64,
}

impl SampledT {
    /// Builds the system for the model at step `h`.
    pub fn new(model: &SimModel, h: f64) -> Self {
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
        Self { ad, bd, cd, h }
    }

    /// `T_d(e^{j w h}) = Cd (zI - Ad)^-1 Bd + I`.
    pub fn at(&self, w: f64) -> Mat<c64> {
        let d = self.ad.nrows();
        let z = c64::new((w * self.h).cos(), (w * self.h).sin());
        let m = Mat::from_fn(d, d, |i, j| if i == j { z } else { c64::new(0.0, 0.0) } - c64::new(self.ad[(i, j)], 0.0));
        let bc = Mat::from_fn(d, self.bd.ncols(), |i, j| c64::new(self.bd[(i, j)], 0.0));
        let x = m.partial_piv_lu().solve(&bc);
        let cc = Mat::from_fn(self.cd.nrows(), d, |i, j| c64::new(self.cd[(i, j)], 0.0));
        let mut t = &cc * &x;
        for i in 0..t.nrows() {
            t[(i, i)] += c64::new(1.0, 0.0);
        }
        t
    }
}
