//! The digital protocol simulated exactly at the samples (docs/method.md §12): the sensor's map
//! (computed numerically, as firmware does), the plant sampled with its zero-order hold, the
//! discrete observer and the state feedback on its estimate. Every product is a
//! [`crate::numerics::dense::Dense`] product, each entry summed over `j` ascending from its start
//! value (the generated C code does the same arithmetic in the same order).

use super::model::{DiscreteModel, SensorStep};
use crate::design::Plant;
use crate::numerics::dense::{Dense, saturate};
use crate::poly::CompiledPolyMap;
use crate::system::MaskModel;
use faer::Mat;
use serde::Serialize;

/// The discrete Lipschitz observer `z+ = Abar_d z + Bbar_d u + G phi_h(sat xi) + L (ybar -
/// Cbar z)`.
pub struct Receiver {
    a: Dense,
    b: Dense,
    c: Dense,
    l: Dense,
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
            a: Dense::from_mat(&model.system.a_bar),
            b: Dense::from_mat(&model.system.b_bar),
            c: Dense::from_mat(&model.system.c_bar),
            l: Dense::from_mat(l),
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
        self.c.mv(&self.z, r);
        r.iter_mut().zip(ybar).for_each(|(ri, y)| *ri = y - *ri);
        saturate(&self.z[..self.nxi], &self.sigma, &mut self.sat);
        self.phi.eval_into(&self.sat, &mut self.phi_out);
        self.a.mv(&self.z, &mut self.next);
        self.b.mv_add(u, &mut self.next);
        self.l.mv_add(r, &mut self.next);
        self.next.iter_mut().zip(&self.phi_out).for_each(|(v, p)| *v += p);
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
    /// The plant's state `x_k` (nx per sample; not in JSON).
    #[serde(skip)]
    pub x: Vec<f64>,
}

/// The plant between the samples, exactly, against the receiver's estimate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Intersample {
    /// Points per period where the plant is evaluated (`t_k + j h / points`, `j = 1 .. points - 1`).
    pub points: usize,
    /// Largest `||x(t) - xhat_k||` over the run: the estimate held until the next packet.
    pub held_max: f64,
    /// Largest `||x(t) - xhat(t)||` over the run, `xhat(t)` the estimate propagated by the
    /// plant's exponential with the held input (`exp(A tau) (x_k - xhat_k)`).
    pub predicted_max: f64,
    /// The same two over the last tenth of the run.
    pub held_floor: f64,
    /// See `held_floor`.
    pub predicted_floor: f64,
}

/// The intersample error of `run`: the plant at `points - 1` points inside every period by its
/// zero-order hold over the sub-period (Van Loan's exponential), the estimate held or propagated.
pub fn intersample(
    run: &DigitalRun,
    plant: &Plant,
    points: usize,
) -> Result<Intersample, crate::numerics::expm::ExpmOverflow> {
    let (nx, nu) = (plant.nx(), plant.nu());
    let maps = (1..points.max(2))
        .map(|j| {
            let (a, b) =
                crate::numerics::expm::zoh(plant.a.as_ref(), plant.b.as_ref(), run.h * j as f64 / points as f64)?;
            Ok((Dense::from_mat(&a), Dense::from_mat(&b)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (mut xt, mut et, mut e) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
    let tail = run.steps - run.steps.div_ceil(10);
    let mut out = Intersample { points, held_max: 0.0, predicted_max: 0.0, held_floor: 0.0, predicted_floor: 0.0 };
    for k in 0..run.steps {
        let (x, xh, u) = (&run.x[k * nx..(k + 1) * nx], &run.xhat[k * nx..(k + 1) * nx], &run.u[k * nu..(k + 1) * nu]);
        e.iter_mut().zip(x.iter().zip(xh)).for_each(|(e, (a, b))| *e = a - b);
        for (a, b) in &maps {
            a.mv(x, &mut xt);
            b.mv_add(u, &mut xt);
            a.mv(&e, &mut et);
            let held = xt.iter().zip(xh).map(|(p, q)| (p - q).powi(2)).sum::<f64>().sqrt();
            let predicted = et.iter().map(|v| v * v).sum::<f64>().sqrt();
            out.held_max = out.held_max.max(held);
            out.predicted_max = out.predicted_max.max(predicted);
            if k >= tail {
                out.held_floor = out.held_floor.max(held);
                out.predicted_floor = out.predicted_floor.max(predicted);
            }
        }
    }
    Ok(out)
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
    let dense = Dense::from_mat;
    let (c, lambda, k) = (dense(&plant.c), dense(&mask.lambda), dense(&plant.k));
    let (a_d, b_d) = (dense(&model.a_d), dense(&model.b_d));
    let (mut y, mut d, mut ybar, mut u, mut r, mut xn) =
        (vec![0.0; ny], vec![0.0; ny], vec![0.0; ny], vec![0.0; nu], vec![0.0; ny], vec![0.0; nx]);
    let mut run = DigitalRun {
        steps,
        h: model.sample_time,
        error: Vec::with_capacity(steps),
        plant_error: Vec::with_capacity(steps),
        y: Vec::with_capacity(steps * ny),
        u: Vec::with_capacity(steps * nu),
        ybar: Vec::with_capacity(steps * ny),
        xhat: Vec::with_capacity(steps * nx),
        x: Vec::with_capacity(steps * nx),
    };
    for _ in 0..steps {
        let xhat = &receiver.z[nxi..];
        let e2: f64 = xi.iter().chain(&x).zip(&receiver.z).map(|(a, b)| (a - b).powi(2)).sum();
        let p2: f64 = x.iter().zip(xhat).map(|(a, b)| (a - b).powi(2)).sum();
        run.error.push(e2.sqrt());
        run.plant_error.push(p2.sqrt());
        c.mv(&x, &mut y);
        lambda.mv(&xi, &mut d);
        ybar.iter_mut().zip(y.iter().zip(&d)).for_each(|(b, (y, d))| *b = y + d);
        k.mv(xhat, &mut u);
        u.iter_mut().for_each(|v| *v = -*v);
        run.y.extend_from_slice(&y);
        run.u.extend_from_slice(&u);
        run.ybar.extend_from_slice(&ybar);
        run.xhat.extend_from_slice(xhat);
        run.x.extend_from_slice(&x);
        receiver.step(&ybar, &u, &mut r);
        a_d.mv(&x, &mut xn);
        b_d.mv_add(&u, &mut xn);
        std::mem::swap(&mut x, &mut xn);
        sensor.step(&mut xi);
    }
    run
}
