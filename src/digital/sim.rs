//! The digital protocol simulated exactly at the samples (docs/method.md §12): the sensor's map
//! (computed numerically, as firmware does), the plant sampled with its zero-order hold, the
//! discrete observer and the state feedback on its estimate. Every product is a plain loop in a
//! fixed order (the generated C code does the same arithmetic in the same order).

use super::model::{DiscreteModel, Rows, SensorStep};
use crate::design::Plant;
use crate::poly::CompiledPolyMap;
use crate::system::MaskModel;
use faer::Mat;
use serde::Serialize;

/// The discrete Lipschitz observer `z+ = Abar_d z + Bbar_d u + G phi_h(sat xi) + L (ybar -
/// Cbar z)`.
pub struct Receiver {
    a: Rows,
    b: Rows,
    c: Rows,
    l: Rows,
    phi: CompiledPolyMap,
    sigma: Vec<f64>,
    nxi: usize,
    /// The estimate `zhat`.
    pub z: Vec<f64>,
    sat: Vec<f64>,
    phi_out: Vec<f64>,
    next: Vec<f64>,
}

impl Receiver {
    /// The receiver of `model` with gain `l`, clipping the mask estimate to `sigma`, from
    /// `zhat = 0`.
    pub fn new(model: &DiscreteModel, l: &Mat<f64>, sigma: &[f64]) -> Self {
        let n = model.system.n();
        let nxi = model.system.nxi;
        Self {
            a: Rows::new(&model.system.a_bar),
            b: Rows::new(&model.system.b_bar),
            c: Rows::new(&model.system.c_bar),
            l: Rows::new(l),
            phi: CompiledPolyMap::new(&model.map.phi),
            sigma: sigma.to_vec(),
            nxi,
            z: vec![0.0; n],
            sat: vec![0.0; nxi],
            phi_out: vec![0.0; nxi],
            next: vec![0.0; n],
        }
    }

    /// One packet: the innovation `r = ybar - Cbar zhat` into `r`, then the update with `u`.
    pub fn step(&mut self, ybar: &[f64], u: &[f64], r: &mut [f64]) {
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = ybar[i] - self.c.row(i, &self.z, 0.0);
        }
        for k in 0..self.nxi {
            self.sat[k] = self.z[k].clamp(-self.sigma[k], self.sigma[k]);
        }
        self.phi.eval_into(&self.sat, &mut self.phi_out);
        for i in 0..self.z.len() {
            let mut acc = self.a.row(i, &self.z, 0.0);
            acc = self.b.row(i, u, acc);
            acc = self.l.row(i, r, acc);
            if i < self.nxi {
                acc += self.phi_out[i];
            }
            self.next[i] = acc;
        }
        std::mem::swap(&mut self.z, &mut self.next);
    }
}

/// One run of the digital loop.
#[derive(Clone, Debug, Serialize)]
pub struct DigitalRun {
    /// Samples.
    pub steps: usize,
    /// Sample period (s).
    pub h: f64,
    /// `||z_k - zhat_k||` at every sample (the extended error, observer coordinates).
    pub error: Vec<f64>,
    /// `||x_k - xhat_k||` at every sample.
    pub plant_error: Vec<f64>,
    /// The plant's outputs `y_k` (ny per sample; not in JSON).
    #[serde(skip)]
    pub y: Vec<f64>,
    /// The commands `u_k` (nu per sample; not in JSON).
    #[serde(skip)]
    pub u: Vec<f64>,
    /// What was sent, `ybar_k` (not in JSON).
    #[serde(skip)]
    pub ybar: Vec<f64>,
    /// The receiver's plant estimate before each update, `xhat_k` (not in JSON).
    #[serde(skip)]
    pub xhat: Vec<f64>,
}

/// `steps` samples of the loop: the sensor's mask from `mask.xi0` (observer coordinates), the
/// plant from `plant.x0`, the receiver from zero with gain `l`; `u_k = -K xhat_k`.
pub fn simulate(
    model: &DiscreteModel,
    plant: &Plant,
    mask: &MaskModel,
    l: &Mat<f64>,
    sigma: &[f64],
    steps: usize,
) -> DigitalRun {
    let (nxi, nx, ny, nu) = (mask.nxi(), plant.nx(), plant.ny(), plant.nu());
    let mut sensor = SensorStep::new(mask, model.sample_time, model.integrator);
    let mut receiver = Receiver::new(model, l, sigma);
    let (mut xi, mut x) = (mask.xi0.clone(), plant.x0.clone());
    let (c, lambda, k, a_d, b_d) = (
        Rows::new(&plant.c),
        Rows::new(&mask.lambda),
        Rows::new(&plant.k),
        Rows::new(&model.a_d),
        Rows::new(&model.b_d),
    );
    let (mut y, mut ybar, mut u, mut r, mut xn) =
        (vec![0.0; ny], vec![0.0; ny], vec![0.0; nu], vec![0.0; ny], vec![0.0; nx]);
    let mut run = DigitalRun {
        steps,
        h: model.sample_time,
        error: Vec::with_capacity(steps),
        plant_error: Vec::with_capacity(steps),
        y: Vec::with_capacity(steps * ny),
        u: Vec::with_capacity(steps * nu),
        ybar: Vec::with_capacity(steps * ny),
        xhat: Vec::with_capacity(steps * nx),
    };
    for _ in 0..steps {
        let xhat = &receiver.z[nxi..];
        let e2: f64 = xi.iter().chain(&x).zip(&receiver.z).map(|(a, b)| (a - b).powi(2)).sum();
        let p2: f64 = x.iter().zip(xhat).map(|(a, b)| (a - b).powi(2)).sum();
        run.error.push(e2.sqrt());
        run.plant_error.push(p2.sqrt());
        for i in 0..ny {
            y[i] = c.row(i, &x, 0.0);
            ybar[i] = y[i] + lambda.row(i, &xi, 0.0);
        }
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = -k.row(i, xhat, 0.0);
        }
        run.y.extend_from_slice(&y);
        run.u.extend_from_slice(&u);
        run.ybar.extend_from_slice(&ybar);
        run.xhat.extend_from_slice(xhat);
        receiver.step(&ybar, &u, &mut r);
        for (i, v) in xn.iter_mut().enumerate() {
            *v = b_d.row(i, &u, a_d.row(i, &x, 0.0));
        }
        std::mem::swap(&mut x, &mut xn);
        sensor.step(&mut xi);
    }
    run
}
