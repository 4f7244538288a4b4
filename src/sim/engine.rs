//! The time loop: the masked loop (plant, mask, extended observer with `sat_sigma`, and the
//! eavesdropper's estimator on the received signal) and the unprotected loop (plant and plain
//! Luenberger estimator), stepped by fixed-step RK4. Two receivers ([`Receiver`],
//! docs/method.md §7.1): the exact one ([`super::exact`]) integrates each loop as one system
//! with `u = -K xhat` and the received signal evaluated at every stage; the held one (this
//! file's `step`s) holds the received signal and the commanded input over each step (sample and
//! hold, like a digital receiver).
//!
//! Equations (docs/method.md §1, §7), with `u = -K xhat`:
//!   plant       x'    = A x + B (u + u_attack)
//!   mask        xi'   = Phi xi + phi(xi),             ybar = C x + Lambda xi
//!               (phi(sat(xi)) when the design saturates the sensor's mask)
//!   observer    xhat' = (Abar - Lbar Cbar) xhat + Bbar u + G(sat(xihat)) + Lbar r
//!   eavesdrop   xa'   = (A - L C) xa + B u + L r
//! where `r` is what the receiver gets (ybar, plus noise, plus an attack).
//!
//! With `u` and `r` held, these blocks do not interact within a step, and RK4 applied to the
//! whole system equals RK4 applied to each block. The linear blocks (plant, eavesdropper, the
//! whole unprotected loop) therefore take RK4's exact step map, precomputed once
//! ([`crate::numerics::ode::rk4_linear_maps`]); only the mask and the extended observer, which
//! carry `phi`, run the four stages. Nothing is allocated per step.

use super::exact::{ExactCopy, ExactPlainMaps, ExactWork, masked_step};
use super::model::{SimModel, commanded};
use super::settings::Receiver;
use crate::numerics::dense::{Dense, saturate};
use crate::numerics::ode::{Rk4Work, rk4_linear_maps, rk4_step};
use faer::Mat;

fn bounded(s: &[f64], bound: f64) -> bool {
    s.iter().all(|v| v.is_finite() && v.abs() < bound)
}

/// RK4's exact step maps of the linear blocks at step `dt`.
#[derive(Clone, Debug)]
pub struct StepMaps {
    /// Step (s).
    pub dt: f64,
    /// The receiver the maps are for.
    pub receiver: Receiver,
    plant_phi: Dense,
    plant_gamma: Dense,
    eav_phi: Dense,
    eav_gamma_u: Dense,
    eav_gamma_r: Dense,
    plain_phi: Dense,
    plain_gamma: Dense,
    /// The exact receiver's unprotected loop, tracking the plant and replayed.
    exact_plain: Option<ExactPlainMaps>,
}

impl StepMaps {
    /// The maps of `m` at step `dt` for the model's receiver.
    pub fn new(m: &SimModel, dt: f64) -> Self {
        let mm = &m.mats;
        let (nx, nu, ny) = (m.nx(), m.nu(), m.ny());
        let (pp, pg) = rk4_linear_maps(&mm.a, &mm.b, dt);
        let a_cl = &mm.a - &mm.l_plain * &mm.c;
        let bl = Mat::from_fn(nx, nu + ny, |i, j| if j < nu { mm.b[(i, j)] } else { mm.l_plain[(i, j - nu)] });
        let (ep, eg) = rk4_linear_maps(&a_cl, &bl, dt);
        // Unprotected loop: [x; xhat]' = [[A, 0], [0, A - L C]] [x; xhat] + [[B, 0, 0], [0, B, L]] [u_tot; u; r].
        let mut big = Mat::<f64>::zeros(2 * nx, 2 * nx);
        let mut inp = Mat::<f64>::zeros(2 * nx, 2 * nu + ny);
        for i in 0..nx {
            for j in 0..nx {
                big[(i, j)] = mm.a[(i, j)];
                big[(nx + i, nx + j)] = a_cl[(i, j)];
            }
            for j in 0..nu {
                inp[(i, j)] = mm.b[(i, j)];
                inp[(nx + i, nu + j)] = mm.b[(i, j)];
            }
            for j in 0..ny {
                inp[(nx + i, 2 * nu + j)] = mm.l_plain[(i, j)];
            }
        }
        let (lp, lg) = rk4_linear_maps(&big, &inp, dt);
        let cols = |g: &Mat<f64>, from: usize, to: usize| {
            Dense::from_mat(&Mat::from_fn(g.nrows(), to - from, |i, j| g[(i, from + j)]))
        };
        let receiver = m.settings.receiver;
        Self {
            dt,
            receiver,
            exact_plain: (receiver == Receiver::Exact).then(|| ExactPlainMaps::new(m, dt)),
            plant_phi: Dense::from_mat(&pp),
            plant_gamma: Dense::from_mat(&pg),
            eav_phi: Dense::from_mat(&ep),
            eav_gamma_u: cols(&eg, 0, nu),
            eav_gamma_r: cols(&eg, nu, nu + ny),
            plain_phi: Dense::from_mat(&lp),
            plain_gamma: Dense::from_mat(&lg),
        }
    }
}

/// Plant + mask + extended observer (+ optionally the eavesdropper's estimator on `r`).
/// State layout: `[x (nx), xi (nxi), xhat (n: xihat then plant part), xa (nx, if kept)]`.
#[derive(Clone, Debug)]
pub struct MaskedLoop {
    /// The state vector.
    pub s: Vec<f64>,
    /// Commanded input `-K xhat` held over the current step.
    pub u: Vec<f64>,
    eavesdropper: bool,
    forcing: Vec<f64>,
    u_total: Vec<f64>,
    scratch: Vec<f64>,
    sat: Vec<f64>,
    sat_xi: Vec<f64>,
    /// Steps after which the mask's state lay outside the box `sigma` in some coordinate.
    pub outside_steps: u64,
    work: Rk4Work,
    /// The exact receiver's work space.
    exact: Option<ExactWork>,
}

impl MaskedLoop {
    /// Starts at `x0`, `xi0` with the estimates at zero; `eavesdropper` adds the attacker's
    /// estimator on the received signal.
    pub fn new(m: &SimModel, eavesdropper: bool) -> Self {
        let (nx, nxi, n) = (m.nx(), m.nxi(), m.n());
        let len = nx + nxi + n + if eavesdropper { nx } else { 0 };
        let mut s = vec![0.0; len];
        s[..nx].copy_from_slice(&m.x0);
        s[nx..nx + nxi].copy_from_slice(&m.xi0);
        Self {
            s,
            u: vec![0.0; m.nu()],
            eavesdropper,
            forcing: vec![0.0; n],
            u_total: vec![0.0; m.nu()],
            scratch: vec![0.0; nx],
            sat: vec![0.0; nxi],
            sat_xi: vec![0.0; nxi],
            outside_steps: 0,
            work: Rk4Work::new(nxi + n),
            exact: (m.settings.receiver == Receiver::Exact).then(|| ExactWork::new(m, len, eavesdropper)),
        }
    }

    /// The transmitted signal `ybar = C x + Lambda xi` now.
    pub fn transmitted(&self, m: &SimModel, out: &mut [f64]) {
        let (nx, nxi) = (m.nx(), m.nxi());
        m.c.mv(&self.s[..nx], out);
        m.lambda.mv_add(&self.s[nx..nx + nxi], out);
    }

    /// The innovation `r - Cbar xhat` for a received `r`.
    pub fn innovation(&self, m: &SimModel, r: &[f64], out: &mut [f64]) {
        m.c_bar.mv(self.estimate(m), out);
        for (o, ri) in out.iter_mut().zip(r) {
            *o = ri - *o;
        }
    }

    /// `||xbar - xhat||` with `xbar = col(xi, x)`.
    pub fn estimation_error(&self, m: &SimModel) -> f64 {
        let (nx, nxi) = (m.nx(), m.nxi());
        let xh = self.estimate(m);
        let mask: f64 = (0..nxi).map(|i| (self.s[nx + i] - xh[i]).powi(2)).sum();
        (mask + self.plant_error(m).powi(2)).sqrt()
    }

    /// `||x - xhat||` over the plant part only.
    pub fn plant_error(&self, m: &SimModel) -> f64 {
        let (nx, nxi) = (m.nx(), m.nxi());
        let xh = self.estimate(m);
        (0..nx).map(|i| (self.s[i] - xh[nxi + i]).powi(2)).sum::<f64>().sqrt()
    }

    /// `||x - xa||`, the eavesdropper's error (NaN when the loop has no eavesdropper).
    pub fn eavesdrop_error(&self, m: &SimModel) -> f64 {
        if !self.eavesdropper {
            return f64::NAN;
        }
        let (nx, nxi, n) = (m.nx(), m.nxi(), m.n());
        let xa = &self.s[nx + nxi + n..];
        (0..nx).map(|i| (self.s[i] - xa[i]).powi(2)).sum::<f64>().sqrt()
    }

    /// The observer's estimate `xhat` (xihat first).
    pub fn estimate<'a>(&'a self, m: &SimModel) -> &'a [f64] {
        let (nx, nxi) = (m.nx(), m.nxi());
        &self.s[nx + nxi..nx + nxi + m.n()]
    }

    /// The mask state `xi`.
    pub fn mask_state<'a>(&'a self, m: &SimModel) -> &'a [f64] {
        &self.s[m.nx()..m.nx() + m.nxi()]
    }

    /// Whether every state is finite and below the model's divergence bound.
    pub fn bounded(&self, m: &SimModel) -> bool {
        bounded(&self.s, m.settings.divergence_bound)
    }

    /// One step of `maps.dt` with `r` received at the sample and `u_attack` added at the
    /// actuator. `track`: the received signal follows the transmitted one within the step (the
    /// exact receiver adds `r - ybar` at the sample to `ybar` at each stage); false while a
    /// recording is replayed (`r` itself, held).
    /// `stage` (4 ny, exact receiver only): what a continuous injection adds to `r` at each RK4
    /// stage beyond its value at the sample.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        m: &SimModel,
        maps: &StepMaps,
        t: f64,
        r: &[f64],
        track: bool,
        u_attack: &[f64],
        stage: Option<&[f64]>,
    ) {
        if maps.receiver == Receiver::Exact {
            self.step_exact(m, maps, t, (r, track), u_attack, stage);
        } else {
            self.step_held(m, maps, t, r, u_attack);
        }
        if self.mask_state(m).iter().zip(&m.sigma).any(|(x, b)| x.abs() > *b) {
            self.outside_steps += 1;
        }
    }

    /// The exact receiver's step (docs/method.md §7.1).
    fn step_exact(
        &mut self,
        m: &SimModel,
        maps: &StepMaps,
        t: f64,
        (r, track): (&[f64], bool),
        u_attack: &[f64],
        stage: Option<&[f64]>,
    ) {
        commanded(m, &self.s[m.nx() + 2 * m.nxi()..m.nx() + m.nxi() + m.n()], &mut self.u);
        let work = self.exact.as_mut().expect("an exact-receiver loop has its work space");
        masked_step(m, &mut self.s, work, t, maps.dt, r, track, u_attack, stage);
    }

    /// The held receiver's step: `r` and `u = -K xhat` held over the step.
    fn step_held(&mut self, m: &SimModel, maps: &StepMaps, t: f64, r: &[f64], u_attack: &[f64]) {
        let (nx, nxi, n) = (m.nx(), m.nxi(), m.n());
        let (oxi, oxh, oxa) = (nx, nx + nxi, nx + nxi + n);
        commanded(m, &self.s[oxh + nxi..oxa], &mut self.u);
        for (t_, (a, b)) in self.u_total.iter_mut().zip(self.u.iter().zip(u_attack)) {
            *t_ = a + b;
        }
        // Plant: RK4's exact map.
        maps.plant_phi.mv_in_place(&mut self.s[..nx], &mut self.scratch);
        maps.plant_gamma.mv_add(&self.u_total, &mut self.s[..nx]);
        // Eavesdropper: RK4's exact map.
        if self.eavesdropper {
            maps.eav_phi.mv_in_place(&mut self.s[oxa..], &mut self.scratch);
            maps.eav_gamma_u.mv_add(&self.u, &mut self.s[oxa..]);
            maps.eav_gamma_r.mv_add(r, &mut self.s[oxa..]);
        }
        // Mask and extended observer: RK4 stages, the observer's forcing held.
        m.b_bar.mv(&self.u, &mut self.forcing);
        m.l_bar.mv_add(r, &mut self.forcing);
        let (forcing, sat, sat_xi) = (&self.forcing, &mut self.sat, &mut self.sat_xi);
        rk4_step(
            |_, y, dy| {
                let (xi, xh) = y.split_at(nxi);
                let (dxi, dxh) = dy.split_at_mut(nxi);
                m.phi_linear.mv(xi, dxi);
                if m.saturate {
                    saturate(xi, &m.sigma, sat_xi);
                    m.phi_compiled.eval_add(sat_xi, dxi);
                } else {
                    m.phi_compiled.eval_add(xi, dxi);
                }
                m.a_cl_bar.mv_offset(xh, forcing, dxh);
                saturate(&xh[..nxi], &m.sigma, sat);
                // G(sat(xihat)) = col(phi(sat(xihat)), 0): phi adds to the xihat rows only.
                m.phi_compiled.eval_add(sat, &mut dxh[..nxi]);
            },
            t,
            maps.dt,
            &mut self.s[oxi..oxa],
            &mut self.work,
        );
    }
}

/// Plant + plain estimator. State layout: `[x (nx), xhat (nx)]`.
#[derive(Clone, Debug)]
pub struct PlainLoop {
    /// The state vector.
    pub s: Vec<f64>,
    /// Commanded input `-K xhat` held over the current step.
    pub u: Vec<f64>,
    inputs: Vec<f64>,
    scratch: Vec<f64>,
    /// The exact receiver's held offset and stage input (2 ny).
    stage_work: Vec<f64>,
}

impl PlainLoop {
    /// Starts at `x0` with the estimate at zero.
    pub fn new(m: &SimModel) -> Self {
        let nx = m.nx();
        let mut s = vec![0.0; 2 * nx];
        s[..nx].copy_from_slice(&m.x0);
        Self {
            s,
            u: vec![0.0; m.nu()],
            inputs: vec![0.0; 2 * m.nu() + m.ny()],
            scratch: vec![0.0; 2 * nx],
            stage_work: vec![0.0; 2 * m.ny()],
        }
    }

    /// A copy at rest (all states zero), e.g. for the FDI attacker's model of the loop.
    pub fn at_rest(m: &SimModel) -> Self {
        let mut l = Self::new(m);
        l.s.iter_mut().for_each(|v| *v = 0.0);
        l
    }

    /// The transmitted signal `y = C x` now.
    pub fn transmitted(&self, m: &SimModel, out: &mut [f64]) {
        m.c.mv(&self.s[..m.nx()], out);
    }

    /// The innovation `r - C xhat`.
    pub fn innovation(&self, m: &SimModel, r: &[f64], out: &mut [f64]) {
        m.c.mv(&self.s[m.nx()..], out);
        for (o, ri) in out.iter_mut().zip(r) {
            *o = ri - *o;
        }
    }

    /// `||x - xhat||` (the eavesdropper's error when its gain is the estimator's).
    pub fn estimation_error(&self, m: &SimModel) -> f64 {
        let nx = m.nx();
        (0..nx).map(|i| (self.s[i] - self.s[nx + i]).powi(2)).sum::<f64>().sqrt()
    }

    /// The estimate `xhat`.
    pub fn estimate<'a>(&'a self, m: &SimModel) -> &'a [f64] {
        &self.s[m.nx()..]
    }

    /// The plant state `x`.
    pub fn plant_state<'a>(&'a self, m: &SimModel) -> &'a [f64] {
        &self.s[..m.nx()]
    }

    /// Whether every state is finite and below the model's divergence bound.
    pub fn bounded(&self, m: &SimModel) -> bool {
        bounded(&self.s, m.settings.divergence_bound)
    }

    /// One step of `maps.dt` (RK4's exact map: the loop is linear) with `r` received at the
    /// sample and `u_attack` at the actuator; `track` and `stage` as for [`MaskedLoop::step`].
    pub fn step(
        &mut self,
        m: &SimModel,
        maps: &StepMaps,
        r: &[f64],
        track: bool,
        u_attack: &[f64],
        stage: Option<&[f64]>,
    ) {
        if let Some(exact) = &maps.exact_plain {
            let (offset, tmp) = self.stage_work.split_at_mut(m.ny());
            exact.step(m, &mut self.s, r, track, u_attack, stage, (offset, tmp, &mut self.scratch));
            return;
        }
        let (nx, nu) = (m.nx(), m.nu());
        commanded(m, &self.s[nx..], &mut self.u);
        for (j, (&u, &att)) in self.u.iter().zip(u_attack).enumerate() {
            self.inputs[j] = u + att;
            self.inputs[nu + j] = u;
        }
        self.inputs[2 * nu..].copy_from_slice(r);
        maps.plain_phi.mv_in_place(&mut self.s, &mut self.scratch);
        maps.plain_gamma.mv_add(&self.inputs, &mut self.s);
    }
}

/// The FDI attacker's copy of the unprotected estimator's deviation (docs/method.md §7): a
/// copy of the unprotected loop started at rest and driven by the injection alone. With
/// `e = x - xhat` of the copy, `dx = -e` obeys `dx' = (A - L C) dx + L a`, and the injection
/// `a = C dx + phi_a` makes the copy's innovation exactly `phi_a`. The injection is computed at
/// the sample and held over the step; the copy is simulated with the receiver's own
/// discretization (either receiver), so that stealth against the unprotected estimator is
/// exact at the samples (by superposition: the loop is linear).
#[derive(Clone, Debug)]
pub struct FdiFilter {
    copy: PlainLoop,
    r: Vec<f64>,
    zero_u: Vec<f64>,
    /// The exact receiver's continuous attacker (its injection evaluated at every RK4 stage).
    exact: Option<ExactCopy>,
}

impl FdiFilter {
    /// Starts at rest.
    pub fn new(m: &SimModel) -> Self {
        Self {
            copy: PlainLoop::at_rest(m),
            r: vec![0.0; m.ny()],
            zero_u: vec![0.0; m.nu()],
            exact: (m.settings.receiver == Receiver::Exact).then(|| ExactCopy::new(m)),
        }
    }

    /// Whether the injection is continuous (the exact receiver): then [`FdiFilter::prepare`]
    /// gives it at the four RK4 stages of the next step.
    pub fn continuous(&self) -> bool {
        self.exact.is_some()
    }

    /// The continuous injection at the next step's four stages (`a`, 4 ny) from `phi_a` there
    /// (`phi`, 4 ny); the first is [`FdiFilter::injection`]'s.
    pub fn prepare(&mut self, m: &SimModel, dt: f64, phi: &[f64], a: &mut [f64]) {
        let exact = self.exact.as_mut().expect("prepare needs the exact receiver");
        exact.prepare(m, &self.copy.s, dt, phi, a);
    }

    /// The injection `a = C (xhat - x) + phi_a` of the copy now.
    pub fn injection(&self, m: &SimModel, phi_a: &[f64], out: &mut [f64]) {
        m.c.mv(self.copy.estimate(m), out);
        let x = self.copy.plant_state(m);
        for (i, o) in out.iter_mut().enumerate() {
            let cx: f64 = (0..m.nx()).map(|j| m.c.at(i, j) * x[j]).sum();
            *o += phi_a[i] - cx;
        }
    }

    /// Advances the copy over one step with the injection `a` received on top of its own output
    /// (the exact receiver: the step [`FdiFilter::prepare`] computed).
    pub fn step(&mut self, m: &SimModel, maps: &StepMaps, a: &[f64]) {
        if let Some(exact) = &self.exact {
            exact.commit(&mut self.copy.s);
            return;
        }
        self.copy.transmitted(m, &mut self.r);
        for (r, a) in self.r.iter_mut().zip(a) {
            *r += a;
        }
        self.copy.step(m, maps, &self.r, true, &self.zero_u, None);
    }
}
