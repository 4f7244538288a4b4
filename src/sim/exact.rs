//! The exact receiver (docs/method.md §7.1): each loop of a continuous design integrated as one
//! system by RK4, with `u = -K xhat` and the received signal `r = ybar + (r_k - ybar_k)`
//! evaluated at every stage. Only what comes from outside the loop is held over the step: the
//! sensor noise, an injection and a replayed recording (`r = r_k` while a recording plays).
//!
//! Then the masked loop's estimation error obeys RK4 applied to the error dynamics (RK4 commutes
//! with the linear change of variables to `(xbar, xbar - xhat)`), which keep `e = 0` invariant
//! while the mask stays in the box: without noise and attacks the error falls to rounding.
//!
//! Masked loop, state `[x, xi, xhat, xa]`:
//!   u = -K xhat_plant,  r = track (C x + Lambda xi) + offset
//!   x' = A x + B (u + u_attack),  xi' = Phi xi + phi(xi)  (phi(sat xi) when saturated)
//!   xhat' = (Abar - Lbar Cbar) xhat + Bbar u + Lbar r + G phi(sat xihat)
//!   xa' = (A - L C) xa + B u + L r
//! Unprotected loop, state `[x, xhat]`, linear, so RK4's exact map with inputs
//! `[u_attack, offset]` (one map while tracking, one while replaying):
//!   x' = A x - B K xhat + B u_attack,  xhat' = track L C x + (A - L C - B K) xhat + L offset

use super::model::SimModel;
use crate::numerics::dense::{Dense, saturate};
use crate::numerics::linalg::add_block;
use crate::numerics::ode::{Rk4Work, rk4_linear_maps, rk4_step};
use faer::Mat;

/// The RK4 stage times within a step, as fractions of it.
pub const STAGES: [f64; 4] = [0.0, 0.5, 0.5, 1.0];

/// One RK4 step of the linear `y' = M y + N w(t)` with the input's four stage values
/// `w_1..w_4`: `y+ = Phi y + sum_i G_i w_i` with `G_1 = h/6 (I + hM + h^2 M^2 / 2 + h^3 M^3 / 4) N`,
/// `G_2 = h/6 (2I + hM + h^2 M^2 / 2) N`, `G_3 = h/6 (2I + hM) N`, `G_4 = h/6 N` (expand the
/// stages); a held input gives `sum_i G_i = Gamma` of [`rk4_linear_maps`].
pub fn stage_gains(m: &Mat<f64>, n: &Mat<f64>, h: f64) -> [Mat<f64>; 4] {
    let d = m.nrows();
    let id = Mat::<f64>::identity(d, d);
    let hm = m * h;
    let hm2 = &hm * &hm;
    let hm3 = &hm2 * &hm;
    let c = h / 6.0;
    [
        (&id + &hm + &hm2 * 0.5 + &hm3 * 0.25) * n * c,
        (&id * 2.0 + &hm + &hm2 * 0.5) * n * c,
        (&id * 2.0 + &hm) * n * c,
        n * c,
    ]
}

/// The exact receiver's maps of the unprotected loop, for one value of `track`.
#[derive(Clone, Debug)]
struct PlainMap {
    phi: Dense,
    gamma_u: Dense,
    /// `G_1..G_4` of the held-part offset, and their sum (a constant offset).
    g: [Dense; 4],
    g_sum: Dense,
}

/// The exact receiver's maps of the unprotected loop.
#[derive(Clone, Debug)]
pub struct ExactPlainMaps {
    track: PlainMap,
    replay: PlainMap,
}

impl ExactPlainMaps {
    /// The maps of `m` at step `dt`.
    pub fn new(m: &SimModel, dt: f64) -> Self {
        let mm = &m.mats;
        let (nx, nu, ny) = (m.nx(), m.nu(), m.ny());
        let bk = &mm.b * &mm.k;
        let lc = &mm.l_plain * &mm.c;
        let map = |track: f64| {
            let big = Mat::from_fn(2 * nx, 2 * nx, |i, j| match (i < nx, j < nx) {
                (true, true) => mm.a[(i, j)],
                (true, false) => -bk[(i, j - nx)],
                (false, true) => track * lc[(i - nx, j)],
                (false, false) => mm.a[(i - nx, j - nx)] - lc[(i - nx, j - nx)] - bk[(i - nx, j - nx)],
            });
            let n_u = Mat::from_fn(2 * nx, nu, |i, j| if i < nx { mm.b[(i, j)] } else { 0.0 });
            let n_off = Mat::from_fn(2 * nx, ny, |i, j| if i < nx { 0.0 } else { mm.l_plain[(i - nx, j)] });
            let (p, gu) = rk4_linear_maps(&big, &n_u, dt);
            let g = stage_gains(&big, &n_off, dt);
            let g_sum = &g[0] + &g[1] + &g[2] + &g[3];
            PlainMap {
                phi: Dense::from_mat(&p),
                gamma_u: Dense::from_mat(&gu),
                g: g.map(|x| Dense::from_mat(&x)),
                g_sum: Dense::from_mat(&g_sum),
            }
        };
        Self { track: map(1.0), replay: map(0.0) }
    }

    /// One step of the unprotected loop's state `s = [x, xhat]` with `r` received at the
    /// sample; `stage` (4 ny) adds to the held part at each stage (a continuous injection's
    /// `a_i - a_1`). `offset`, `tmp` (ny) and `scratch` (2 nx) are work space.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        m: &SimModel,
        s: &mut [f64],
        r: &[f64],
        track: bool,
        u_attack: &[f64],
        stage: Option<&[f64]>,
        work: (&mut [f64], &mut [f64], &mut [f64]),
    ) {
        let (offset, tmp, scratch) = work;
        let (nx, ny) = (m.nx(), m.ny());
        offset.copy_from_slice(r);
        if track {
            // offset = r_k - C x_k
            m.c.mv(&s[..nx], tmp);
            offset.iter_mut().zip(tmp.iter()).for_each(|(o, y)| *o -= y);
        }
        let map = if track { &self.track } else { &self.replay };
        map.phi.mv_in_place(s, scratch);
        map.gamma_u.mv_add(u_attack, s);
        match stage {
            None => map.g_sum.mv_add(offset, s),
            Some(extra) => {
                for (i, g) in map.g.iter().enumerate() {
                    for (t, (o, e)) in tmp.iter_mut().zip(offset.iter().zip(&extra[i * ny..(i + 1) * ny])) {
                        *t = o + e;
                    }
                    g.mv_add(tmp, s);
                }
            }
        }
    }
}

/// A continuous FDI attacker's copy of the unprotected loop (docs/method.md §7.4), state
/// `[x_s, xh_s]`: `x_s' = A x_s - B K xh_s`, `xh_s' = (A - B K) xh_s + L phi_a(t)`, and the
/// injection `a = C (xh_s - x_s) + phi_a` at every RK4 stage.
#[derive(Clone, Debug)]
pub struct ExactCopy {
    m_copy: Dense,
    n_l: Dense,
    /// The state after the step being prepared.
    next: Vec<f64>,
    rk4: Rk4Work,
}

impl ExactCopy {
    /// The copy's model.
    pub fn new(m: &SimModel) -> Self {
        let mm = &m.mats;
        let (nx, ny) = (m.nx(), m.ny());
        let bk = &mm.b * &mm.k;
        let big = Mat::from_fn(2 * nx, 2 * nx, |i, j| match (i < nx, j < nx) {
            (true, true) => mm.a[(i, j)],
            (true, false) => -bk[(i, j - nx)],
            (false, true) => 0.0,
            (false, false) => mm.a[(i - nx, j - nx)] - bk[(i - nx, j - nx)],
        });
        let n_l = Mat::from_fn(2 * nx, ny, |i, j| if i < nx { 0.0 } else { mm.l_plain[(i - nx, j)] });
        Self {
            m_copy: Dense::from_mat(&big),
            n_l: Dense::from_mat(&n_l),
            next: vec![0.0; 2 * nx],
            rk4: Rk4Work::new(2 * nx),
        }
    }

    /// From the copy's state `s` and `phi_a` at the four stages (`phi`, 4 ny), the injections
    /// `a_i` at the RK4 stage states (into `a`, 4 ny); the state after the step is kept for
    /// [`ExactCopy::commit`].
    pub fn prepare(&mut self, m: &SimModel, s: &[f64], dt: f64, phi: &[f64], a: &mut [f64]) {
        let (nx, ny) = (m.nx(), m.ny());
        let (m_copy, n_l) = (&self.m_copy, &self.n_l);
        self.next.copy_from_slice(s);
        // rk4_step evaluates the four stages in order: the counter picks each stage's phi_a.
        let mut call = 0;
        rk4_step(
            |_, y, dy| {
                let (p, out) = (&phi[call * ny..(call + 1) * ny], &mut a[call * ny..(call + 1) * ny]);
                call += 1;
                for (r, o) in out.iter_mut().enumerate() {
                    *o = p[r] + (0..nx).map(|j| m.c.at(r, j) * (y[nx + j] - y[j])).sum::<f64>();
                }
                m_copy.mv(y, dy);
                n_l.mv_add(p, dy);
            },
            0.0,
            dt,
            &mut self.next,
            &mut self.rk4,
        );
    }

    /// Writes the state after the prepared step into `s`.
    pub fn commit(&self, s: &mut [f64]) {
        s.copy_from_slice(&self.next);
    }
}

/// The exact receiver's work space of the masked loop, with its linear part as one matrix:
/// `y' = M y + N_off offset + N_u u_attack + [0; phi(xi); phi(sat xihat); 0]`, with `u = -K xhat`
/// and `r = track (C x + Lambda xi) + offset` folded into `M` (one matrix per value of `track`).
#[derive(Clone, Debug)]
pub struct ExactWork {
    m_track: Dense,
    m_replay: Dense,
    n_off: Dense,
    n_u: Dense,
    offset: Vec<f64>,
    ybar: Vec<f64>,
    tmp: Vec<f64>,
    /// The forcing `N_off (offset + extra_i) + N_u u_attack` at each of the four stages (only
    /// the first is written when the step has no stage inputs: it holds for all four).
    consts: Vec<f64>,
    sat: Vec<f64>,
    sat_xi: Vec<f64>,
    rk4: Rk4Work,
}

impl ExactWork {
    /// Work space for a masked-loop state of length `len` (`eavesdropper`: `xa` included).
    pub fn new(m: &SimModel, len: usize, eavesdropper: bool) -> Self {
        let mm = &m.mats;
        let (nx, nxi, n, ny, nu) = (m.nx(), m.nxi(), m.n(), m.ny(), m.nu());
        let (ox, oxi, oxh, oxa) = (0, nx, nx + nxi, nx + nxi + n);
        let oxp = oxh + nxi;
        let phi_lin = Mat::from_fn(nxi, nxi, |i, j| m.phi_linear.at(i, j));
        let lambda = Mat::from_fn(ny, nxi, |i, j| m.lambda.at(i, j));
        let a_cl_bar = &mm.a_bar - &mm.l_bar * &mm.c_bar;
        let a_cl = &mm.a - &mm.l_plain * &mm.c;
        let build = |w: f64| {
            let mut big = Mat::<f64>::zeros(len, len);
            add_block(&mut big, ox, ox, &mm.a, 1.0);
            add_block(&mut big, ox, oxp, &(&mm.b * &mm.k), -1.0);
            add_block(&mut big, oxi, oxi, &phi_lin, 1.0);
            add_block(&mut big, oxh, oxh, &a_cl_bar, 1.0);
            add_block(&mut big, oxh, oxp, &(&mm.b_bar * &mm.k), -1.0);
            add_block(&mut big, oxh, ox, &(&mm.l_bar * &mm.c), w);
            add_block(&mut big, oxh, oxi, &(&mm.l_bar * &lambda), w);
            if eavesdropper {
                add_block(&mut big, oxa, oxa, &a_cl, 1.0);
                add_block(&mut big, oxa, oxp, &(&mm.b * &mm.k), -1.0);
                add_block(&mut big, oxa, ox, &(&mm.l_plain * &mm.c), w);
                add_block(&mut big, oxa, oxi, &(&mm.l_plain * &lambda), w);
            }
            Dense::from_mat(&big)
        };
        let n_off = Mat::from_fn(len, ny, |i, j| match i {
            _ if (oxh..oxa).contains(&i) => mm.l_bar[(i - oxh, j)],
            _ if eavesdropper && i >= oxa => mm.l_plain[(i - oxa, j)],
            _ => 0.0,
        });
        let n_u = Mat::from_fn(len, nu, |i, j| if i < nx { mm.b[(i, j)] } else { 0.0 });
        Self {
            m_track: build(1.0),
            m_replay: build(0.0),
            n_off: Dense::from_mat(&n_off),
            n_u: Dense::from_mat(&n_u),
            offset: vec![0.0; ny],
            ybar: vec![0.0; ny],
            tmp: vec![0.0; ny],
            consts: vec![0.0; 4 * len],
            sat: vec![0.0; nxi],
            sat_xi: vec![0.0; nxi],
            rk4: Rk4Work::new(len),
        }
    }
}

/// One exact step of the masked loop's state `s = [x, xi, xhat, xa?]` over `dt` from `t`, with
/// `r` received at the sample; `stage` (4 ny) adds to the held part at each stage (a continuous
/// injection's `a_i - a_1`).
#[allow(clippy::too_many_arguments)]
pub fn masked_step(
    m: &SimModel,
    s: &mut [f64],
    w: &mut ExactWork,
    t: f64,
    dt: f64,
    r: &[f64],
    track: bool,
    u_attack: &[f64],
    stage: Option<&[f64]>,
) {
    let (nx, nxi, ny) = (m.nx(), m.nxi(), m.ny());
    let len = s.len();
    // The held part of the received signal: r_k - ybar_k while tracking, r_k while replaying.
    w.offset.copy_from_slice(r);
    if track {
        m.c.mv(&s[..nx], &mut w.ybar);
        m.lambda.mv_add(&s[nx..nx + nxi], &mut w.ybar);
        w.offset.iter_mut().zip(&w.ybar).for_each(|(o, y)| *o -= y);
    }
    // The forcing at each stage; one value for all four when nothing varies within the step.
    let forcings = if stage.is_some() { 4 } else { 1 };
    for i in 0..forcings {
        let c = &mut w.consts[i * len..(i + 1) * len];
        match stage {
            Some(e) => {
                w.tmp.iter_mut().zip(w.offset.iter().zip(&e[i * ny..(i + 1) * ny])).for_each(|(t, (o, x))| *t = o + x);
                w.n_off.mv(&w.tmp, c);
            }
            None => w.n_off.mv(&w.offset, c),
        }
        w.n_u.mv_add(u_attack, c);
    }
    let ExactWork { m_track, m_replay, consts, sat, sat_xi, rk4, .. } = w;
    let big = if track { &*m_track } else { &*m_replay };
    // rk4_step evaluates the four stages in order: the counter picks each stage's forcing.
    let mut call = 0;
    rk4_step(
        |_, y, dy| {
            let i = if forcings == 4 { call } else { 0 };
            big.mv_offset(y, &consts[i * len..(i + 1) * len], dy);
            call += 1;
            let xi = &y[nx..nx + nxi];
            if m.saturate {
                saturate(xi, &m.sigma, sat_xi);
                m.phi_compiled.eval_add(sat_xi, &mut dy[nx..nx + nxi]);
            } else {
                m.phi_compiled.eval_add(xi, &mut dy[nx..nx + nxi]);
            }
            // G(sat(xihat)) = col(phi(sat(xihat)), 0): phi adds to the xihat rows only.
            let oxh = nx + nxi;
            saturate(&y[oxh..oxh + nxi], &m.sigma, sat);
            m.phi_compiled.eval_add(sat, &mut dy[oxh..oxh + nxi]);
        },
        t,
        dt,
        s,
        rk4,
    );
}
