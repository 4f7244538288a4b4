//! The time loop: the masked loop (plant, mask, extended observer with `sat_sigma`, and the
//! eavesdropper's estimator on the transmitted signal) and the unprotected loop (plant and
//! plain Luenberger estimator), stepped by fixed-step RK4 with the received signal and the
//! commanded input held over each step (sample and hold, like a digital receiver).
//!
//! Equations (design-notes.md §1, §7), with `u = -K xhat` computed at the sample:
//!   plant       x'    = A x + B (u + u_attack)
//!   mask        xi'   = Phi xi + phi(xi),             ybar = C x + Lambda xi
//!   observer    xhat' = Abar xhat + Bbar u + G(sat(xihat)) + Lbar (r - Cbar xhat)
//!   eavesdrop   xa'   = A xa + B u + L (r - C xa)
//! where `r` is what the receiver gets (ybar, plus noise, plus an attack).

use super::model::{SimModel, gemv};
use crate::numerics::ode::{Rk4Work, rk4_step};

/// A state norm above this ends a run as diverged.
pub const DIVERGENCE_BOUND: f64 = 1e8;

/// Scratch vectors for the right-hand sides.
#[derive(Clone, Debug)]
struct Scratch {
    u_total: Vec<f64>,
    sat: Vec<f64>,
    phi: Vec<f64>,
    innov: Vec<f64>,
}

impl Scratch {
    fn new(m: &SimModel) -> Self {
        Self { u_total: vec![0.0; m.nu()], sat: vec![0.0; m.nxi()], phi: vec![0.0; m.nxi()], innov: vec![0.0; m.ny()] }
    }
}

/// Plant + mask + extended observer (+ the eavesdropper's estimator on `r`).
/// State layout: `[x (nx), xi (nxi), xhat (n: xihat then plant part), xa (nx)]`.
#[derive(Clone, Debug)]
pub struct MaskedLoop {
    /// The state vector.
    pub s: Vec<f64>,
    /// Commanded input `-K xhat` held over the current step.
    pub u: Vec<f64>,
    work: Rk4Work,
    scratch: Scratch,
}

/// Plant + plain estimator. State layout: `[x (nx), xhat (nx)]`.
#[derive(Clone, Debug)]
pub struct PlainLoop {
    /// The state vector.
    pub s: Vec<f64>,
    /// Commanded input `-K xhat` held over the current step.
    pub u: Vec<f64>,
    work: Rk4Work,
    scratch: Scratch,
}

fn commanded(m: &SimModel, xhat_plant: &[f64], u: &mut [f64]) {
    gemv(u, &m.k, xhat_plant, 0.0);
    u.iter_mut().for_each(|v| *v = -*v);
}

fn bounded(s: &[f64]) -> bool {
    s.iter().all(|v| v.is_finite() && v.abs() < DIVERGENCE_BOUND)
}

impl MaskedLoop {
    /// Starts at `x0`, `xi0` with the estimates at zero.
    pub fn new(m: &SimModel) -> Self {
        let (nx, nxi, n) = (m.nx(), m.nxi(), m.n());
        let mut s = vec![0.0; nx + nxi + n + nx];
        s[..nx].copy_from_slice(&m.x0);
        s[nx..nx + nxi].copy_from_slice(&m.xi0);
        let len = s.len();
        Self { s, u: vec![0.0; m.nu()], work: Rk4Work::new(len), scratch: Scratch::new(m) }
    }

    /// The transmitted signal `ybar = C x + Lambda xi` now.
    pub fn transmitted(&self, m: &SimModel, out: &mut [f64]) {
        let (nx, nxi) = (m.nx(), m.nxi());
        gemv(out, &m.c, &self.s[..nx], 0.0);
        gemv(out, &m.lambda, &self.s[nx..nx + nxi], 1.0);
    }

    /// The innovation `r - Cbar xhat` for a received `r`.
    pub fn innovation(&self, m: &SimModel, r: &[f64], out: &mut [f64]) {
        let (nx, nxi, n) = (m.nx(), m.nxi(), m.n());
        gemv(out, &m.c_bar, &self.s[nx + nxi..nx + nxi + n], 0.0);
        for (o, ri) in out.iter_mut().zip(r) {
            *o = ri - *o;
        }
    }

    /// `||xbar - xhat||` with `xbar = col(xi, x)`.
    pub fn estimation_error(&self, m: &SimModel) -> f64 {
        let (nx, nxi) = (m.nx(), m.nxi());
        let xh = &self.s[nx + nxi..nx + nxi + m.n()];
        let mut e = 0.0;
        for i in 0..nxi {
            e += (self.s[nx + i] - xh[i]).powi(2);
        }
        for i in 0..nx {
            e += (self.s[i] - xh[nxi + i]).powi(2);
        }
        e.sqrt()
    }

    /// `||x - xa||`, the eavesdropper's error.
    pub fn eavesdrop_error(&self, m: &SimModel) -> f64 {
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

    /// Whether every state is finite and below [`DIVERGENCE_BOUND`].
    pub fn bounded(&self) -> bool {
        bounded(&self.s)
    }

    /// One RK4 step of length `dt` with `r` received and `u_attack` added at the actuator.
    pub fn step(&mut self, m: &SimModel, t: f64, dt: f64, r: &[f64], u_attack: &[f64]) {
        let (nx, nxi, n) = (m.nx(), m.nxi(), m.n());
        commanded(m, &self.s[nx + nxi + nxi..nx + nxi + n], &mut self.u);
        let u = &self.u;
        let sc = &mut self.scratch;
        for (t_, (a, b)) in sc.u_total.iter_mut().zip(u.iter().zip(u_attack)) {
            *t_ = a + b;
        }
        rk4_step(
            |_, y, dy| {
                let (x, rest) = y.split_at(nx);
                let (xi, rest) = rest.split_at(nxi);
                let (xh, xa) = rest.split_at(n);
                let (dx, drest) = dy.split_at_mut(nx);
                let (dxi, drest) = drest.split_at_mut(nxi);
                let (dxh, dxa) = drest.split_at_mut(n);
                // Plant.
                gemv(dx, &m.a, x, 0.0);
                gemv(dx, &m.b, &sc.u_total, 1.0);
                // Mask.
                gemv(dxi, &m.phi_linear, xi, 0.0);
                m.phi.eval_into(xi, &mut sc.phi);
                for (d, p) in dxi.iter_mut().zip(&sc.phi) {
                    *d += p;
                }
                // Extended observer with sat_sigma.
                gemv(&mut sc.innov, &m.c_bar, xh, 0.0);
                for (i, r_i) in r.iter().enumerate() {
                    sc.innov[i] = r_i - sc.innov[i];
                }
                gemv(dxh, &m.a_bar, xh, 0.0);
                gemv(dxh, &m.b_bar, u, 1.0);
                gemv(dxh, &m.l_bar, &sc.innov, 1.0);
                for i in 0..nxi {
                    sc.sat[i] = xh[i].clamp(-m.sigma[i], m.sigma[i]);
                }
                m.phi.eval_into(&sc.sat, &mut sc.phi);
                for (d, p) in dxh.iter_mut().zip(&sc.phi) {
                    *d += p;
                }
                // Eavesdropper on the received signal.
                gemv(&mut sc.innov, &m.c, xa, 0.0);
                for (i, r_i) in r.iter().enumerate() {
                    sc.innov[i] = r_i - sc.innov[i];
                }
                gemv(dxa, &m.a, xa, 0.0);
                gemv(dxa, &m.b, u, 1.0);
                gemv(dxa, &m.l_plain, &sc.innov, 1.0);
            },
            t,
            dt,
            &mut self.s,
            &mut self.work,
        );
    }
}

impl PlainLoop {
    /// Starts at `x0` with the estimate at zero.
    pub fn new(m: &SimModel) -> Self {
        let nx = m.nx();
        let mut s = vec![0.0; 2 * nx];
        s[..nx].copy_from_slice(&m.x0);
        Self { s, u: vec![0.0; m.nu()], work: Rk4Work::new(2 * nx), scratch: Scratch::new(m) }
    }

    /// The transmitted signal `y = C x` now.
    pub fn transmitted(&self, m: &SimModel, out: &mut [f64]) {
        gemv(out, &m.c, &self.s[..m.nx()], 0.0);
    }

    /// The innovation `r - C xhat`.
    pub fn innovation(&self, m: &SimModel, r: &[f64], out: &mut [f64]) {
        gemv(out, &m.c, &self.s[m.nx()..], 0.0);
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

    /// Whether every state is finite and below [`DIVERGENCE_BOUND`].
    pub fn bounded(&self) -> bool {
        bounded(&self.s)
    }

    /// One RK4 step with `r` received and `u_attack` at the actuator.
    pub fn step(&mut self, m: &SimModel, t: f64, dt: f64, r: &[f64], u_attack: &[f64]) {
        let nx = m.nx();
        commanded(m, &self.s[nx..], &mut self.u);
        let u = &self.u;
        let sc = &mut self.scratch;
        for (t_, (a, b)) in sc.u_total.iter_mut().zip(u.iter().zip(u_attack)) {
            *t_ = a + b;
        }
        rk4_step(
            |_, y, dy| {
                let (x, xh) = y.split_at(nx);
                let (dx, dxh) = dy.split_at_mut(nx);
                gemv(dx, &m.a, x, 0.0);
                gemv(dx, &m.b, &sc.u_total, 1.0);
                gemv(&mut sc.innov, &m.c, xh, 0.0);
                for (i, r_i) in r.iter().enumerate() {
                    sc.innov[i] = r_i - sc.innov[i];
                }
                gemv(dxh, &m.a, xh, 0.0);
                gemv(dxh, &m.b, u, 1.0);
                gemv(dxh, &m.l_plain, &sc.innov, 1.0);
            },
            t,
            dt,
            &mut self.s,
            &mut self.work,
        );
    }
}

/// The FDI attacker's copy of the unprotected estimator's deviation (design-notes.md §7): a
/// copy of the unprotected loop started at zero and driven by the injection alone. With
/// `e = x - xhat` of the copy, `dx = -e` obeys `dx' = (A - L C) dx + L a`, and the injection
/// `a = C dx + phi_a` makes the copy's innovation exactly `phi_a`. Simulated with the receiver's
/// own sample-and-hold discretization, so that stealth against the unprotected estimator is
/// exact at the samples (by superposition: the loop is linear).
#[derive(Clone, Debug)]
pub struct FdiFilter {
    copy: PlainLoop,
    r: Vec<f64>,
    zero_u: Vec<f64>,
}

impl FdiFilter {
    /// Starts at rest.
    pub fn new(m: &SimModel) -> Self {
        let mut copy = PlainLoop::new(m);
        copy.s.iter_mut().for_each(|v| *v = 0.0);
        Self { copy, r: vec![0.0; m.ny()], zero_u: vec![0.0; m.nu()] }
    }

    /// The injection `a = C dx + phi_a = -(innovation of the copy without a) + phi_a`, i.e.
    /// `C (xhat - x) + phi_a` of the copy now.
    pub fn injection(&self, m: &SimModel, phi_a: &[f64], out: &mut [f64]) {
        // innovation(r = C x) = C x - C xhat, so a = phi_a - that.
        let nx = m.nx();
        gemv(out, &m.c, &self.copy.s[nx..], 0.0);
        gemv(out, &m.c, &self.copy.s[..nx], -1.0);
        for (o, p) in out.iter_mut().zip(phi_a) {
            *o = p - *o;
        }
    }

    /// Advances the copy over one step with the injection `a` received on top of its own output.
    pub fn step(&mut self, m: &SimModel, t: f64, dt: f64, a: &[f64]) {
        self.copy.transmitted(m, &mut self.r);
        for (r, a) in self.r.iter_mut().zip(a) {
            *r += a;
        }
        self.copy.step(m, t, dt, &self.r, &self.zero_u);
    }
}
