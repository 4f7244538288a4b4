//! The eavesdropper, replay and false-data injection in discrete time, with the chi-square
//! detector `r'r > nu` on the receiver's innovation (docs/method.md §12). Noise-free and one run
//! per scenario: the continuous simulator's Monte Carlo study, CUSUM and ROC curves are not
//! repeated here.
//!
//! - The eavesdropper is the design's unprotected estimator run as a sampled receiver: its
//!   continuous gain `Lc` applied over each period through the zero-order hold, `xe+ = Ad xe +
//!   Bd u + Gamma Lc (ybar - C xe)`, `Gamma = int_0^h exp(A s) ds`; it sees the masked packets,
//!   and a second copy the unmasked outputs for comparison.
//! - Replay: over `[start, start + duration)` the receiver gets the packets recorded over the
//!   `duration` before, while the design's `input` is added to the plant's input.
//! - FDI: the attacker knows the plant and the unprotected loop (the eavesdropper's estimator
//!   with `u = -K xe`) and injects `a_k = phi_a_k - C dx_k + C dxe_k`, where `(dx, dxe)` is the
//!   attack's own effect on that loop, so the unprotected innovation is exactly `z_free + phi_a`
//!   (superposition). Noise-free, the unprotected detector stays silent when `||phi_a||^2 < nu`,
//!   so the size used is `min(M, f sqrt(nu))`, `f` the settings' stealth fraction (0.99 by
//!   default; the design's `M` is reported beside it).

use super::model::{DiscreteModel, SensorStep};
use super::sim::Receiver;
use crate::design::{Attack, FdiSignal, Plant};
use crate::numerics::dense::Dense;
use crate::numerics::expm::{ExpmOverflow, zoh};
use crate::numerics::linalg::{NoConvergence, eigenvalues};
use crate::system::MaskModel;
use faer::Mat;
use serde::Serialize;

/// What the scenarios run on.
pub struct AttackInputs<'a> {
    /// The sampled model.
    pub model: &'a DiscreteModel,
    /// The plant.
    pub plant: &'a Plant,
    /// The mask (observer coordinates).
    pub mask: &'a MaskModel,
    /// The receiver's gain.
    pub l: &'a Mat<f64>,
    /// The box the receiver clips to.
    pub sigma: &'a [f64],
    /// The unprotected estimator's continuous gain `Lc` (nx x ny).
    pub plain_gain: &'a Mat<f64>,
    /// Simulated time (s).
    pub t_end: f64,
    /// The detector's threshold `nu` on `r'r`.
    pub threshold: f64,
    /// The FDI's size as a fraction of `sqrt(nu)` (`DigitalSettings::fdi_stealth_fraction`).
    pub stealth_fraction: f64,
}

/// Why the scenarios could not run.
#[derive(Debug, thiserror::Error)]
pub enum AttackError {
    /// The eavesdropper's sampling overflowed.
    #[error("the eavesdropper's sampled gain: {0}")]
    Sampling(#[from] ExpmOverflow),
    /// An eigenvalue problem failed.
    #[error(transparent)]
    Numerics(#[from] NoConvergence),
}

/// The eavesdropper with and without the mask.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Eavesdropping {
    /// Spectral radius of `Ad - Gamma Lc C` (below 1: its error decays without the mask).
    pub spectral_radius: f64,
    /// Its plant-estimate error over the last tenth of the run (largest), on the masked packets.
    pub masked_floor: f64,
    /// The same on the unmasked outputs.
    pub unmasked_floor: f64,
    /// `||x||` over the last tenth (largest), the scale of the errors.
    pub state_scale: f64,
}

/// One replay.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplayResult {
    /// Start (s).
    pub start: f64,
    /// Length of recording and replay (s).
    pub duration: f64,
    /// First sample time at or after `start` with `r'r > nu` (`None`: not detected).
    pub detected_at: Option<f64>,
    /// Largest `r'r` during the replay.
    pub max_statistic: f64,
    /// Largest `r'r` over the same window with no attack (the false-alarm side).
    pub attack_free_max: f64,
}

/// One false-data injection.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FdiResult {
    /// Start (s).
    pub start: f64,
    /// The design's stealth bound `M`.
    pub m_design: f64,
    /// The size used, `min(M, f sqrt(nu))` (`f` = 0.99 by default): the unprotected detector's statistic is at most
    /// its square, below `nu`.
    pub m_used: f64,
    /// First sample time at or after `start` with `r'r > nu` on the protected receiver.
    pub detected_at: Option<f64>,
    /// Largest `r'r` of the protected receiver during the attack.
    pub max_statistic: f64,
    /// Largest `||x - x_free||` the attack caused.
    pub plant_deviation: f64,
}

/// The scenarios' results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DigitalAttacks {
    /// The detector's threshold.
    pub threshold: f64,
    /// The eavesdropper.
    pub eavesdrop: Eavesdropping,
    /// The replays.
    pub replay: Vec<ReplayResult>,
    /// The injections.
    pub fdi: Vec<FdiResult>,
}

/// How the packets are tampered with.
enum Tamper<'a> {
    None,
    /// From step `start` on, `packets` (ny each) replace the transmitted ones; `input` is
    /// added to the plant's input meanwhile.
    Replay {
        start: usize,
        packets: &'a [f64],
        input: &'a [f64],
    },
    /// From step `start` on, `a` (ny per step) is added to the transmitted packets.
    Inject {
        start: usize,
        a: &'a [f64],
    },
}

/// One run's records.
struct Trace {
    stat: Vec<f64>,
    x: Vec<f64>,
    ybar: Vec<f64>,
    eaves_masked: Vec<f64>,
    eaves_clear: Vec<f64>,
    x_norm: Vec<f64>,
}

/// The unprotected estimator as a sampled receiver.
struct Plain {
    a: Dense,
    b: Dense,
    g: Dense,
    c: Dense,
    x: Vec<f64>,
    r: Vec<f64>,
    next: Vec<f64>,
}

impl Plain {
    fn new(model: &DiscreteModel, g: &Mat<f64>, plant: &Plant) -> Self {
        let (nx, ny) = (plant.nx(), plant.ny());
        Self {
            a: Dense::from_mat(&model.a_d),
            b: Dense::from_mat(&model.b_d),
            g: Dense::from_mat(g),
            c: Dense::from_mat(&plant.c),
            x: vec![0.0; nx],
            r: vec![0.0; ny],
            next: vec![0.0; nx],
        }
    }

    fn step(&mut self, y: &[f64], u: &[f64]) {
        self.c.mv(&self.x, &mut self.r);
        self.r.iter_mut().zip(y).for_each(|(r, y)| *r = y - *r);
        self.a.mv(&self.x, &mut self.next);
        self.b.mv_add(u, &mut self.next);
        self.g.mv_add(&self.r, &mut self.next);
        std::mem::swap(&mut self.x, &mut self.next);
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).powi(2)).sum::<f64>().sqrt()
}

fn run(inp: &AttackInputs<'_>, g: &Mat<f64>, steps: usize, tamper: &Tamper<'_>) -> Trace {
    let (model, plant, mask) = (inp.model, inp.plant, inp.mask);
    let (nx, ny, nu, nxi) = (plant.nx(), plant.ny(), plant.nu(), mask.nxi());
    let mut sensor = SensorStep::new(mask, model.sample_time, model.integrator);
    let mut receiver = Receiver::new(model, inp.l, inp.sigma);
    let (mut masked, mut clear) = (Plain::new(model, g, plant), Plain::new(model, g, plant));
    let (mut xi, mut x) = (mask.xi0.clone(), plant.x0.clone());
    let dense = Dense::from_mat;
    let (c, lambda, k, a_d, b_d) =
        (dense(&plant.c), dense(&mask.lambda), dense(&plant.k), dense(&model.a_d), dense(&model.b_d));
    let (mut y, mut d, mut ybar, mut recv, mut u, mut u_plant, mut r, mut xn) = (
        vec![0.0; ny],
        vec![0.0; ny],
        vec![0.0; ny],
        vec![0.0; ny],
        vec![0.0; nu],
        vec![0.0; nu],
        vec![0.0; ny],
        vec![0.0; nx],
    );
    let mut t = Trace {
        stat: Vec::with_capacity(steps),
        x: Vec::with_capacity(steps * nx),
        ybar: Vec::with_capacity(steps * ny),
        eaves_masked: Vec::with_capacity(steps),
        eaves_clear: Vec::with_capacity(steps),
        x_norm: Vec::with_capacity(steps),
    };
    for step in 0..steps {
        t.x.extend_from_slice(&x);
        t.x_norm.push(x.iter().map(|v| v * v).sum::<f64>().sqrt());
        t.eaves_masked.push(distance(&x, &masked.x));
        t.eaves_clear.push(distance(&x, &clear.x));
        c.mv(&x, &mut y);
        lambda.mv(&xi, &mut d);
        ybar.iter_mut().zip(y.iter().zip(&d)).for_each(|(b, (y, d))| *b = y + d);
        t.ybar.extend_from_slice(&ybar);
        recv.copy_from_slice(&ybar);
        u_plant.iter_mut().for_each(|v| *v = 0.0);
        match *tamper {
            Tamper::Replay { start, packets, input } if step >= start && (step - start) * ny < packets.len() => {
                let j = (step - start) * ny;
                recv.copy_from_slice(&packets[j..j + ny]);
                u_plant.copy_from_slice(input);
            }
            Tamper::Inject { start, a } if step >= start && (step - start) * ny < a.len() => {
                let j = (step - start) * ny;
                recv.iter_mut().zip(&a[j..j + ny]).for_each(|(v, a)| *v += a);
            }
            _ => {}
        }
        k.mv(&receiver.z[nxi..], &mut u);
        u.iter_mut().for_each(|v| *v = -*v);
        receiver.step(&recv, &u, &mut r);
        t.stat.push(r.iter().map(|v| v * v).sum());
        masked.step(&recv, &u);
        clear.step(&y, &u);
        u_plant.iter_mut().zip(&u).for_each(|(p, u)| *p += u);
        a_d.mv(&x, &mut xn);
        b_d.mv_add(&u_plant, &mut xn);
        std::mem::swap(&mut x, &mut xn);
        sensor.step(&mut xi);
    }
    t
}

/// The injection `a_k` over `len` steps that makes the unprotected loop's innovation exactly
/// `z_free + phi_a` (module docs): the loop `xe+ = Ad xe + Bd u + g (y - C xe)`, `u = -K xe`.
pub fn fdi_injection(model: &DiscreteModel, plant: &Plant, g: &Mat<f64>, phi_a: &[f64], len: usize) -> Vec<f64> {
    let (nx, ny, nu) = (plant.nx(), plant.ny(), plant.nu());
    let dense = Dense::from_mat;
    let (a_d, b_d, c, k, gd) = (dense(&model.a_d), dense(&model.b_d), dense(&plant.c), dense(&plant.k), dense(g));
    let (mut dx, mut dxe, mut nx_, mut nxe) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
    let (mut cdx, mut cdxe, mut du) = (vec![0.0; ny], vec![0.0; ny], vec![0.0; nu]);
    let mut a = Vec::with_capacity(len * ny);
    for step in 0..len {
        c.mv(&dx, &mut cdx);
        c.mv(&dxe, &mut cdxe);
        let phi = &phi_a[step * ny..(step + 1) * ny];
        a.extend((0..ny).map(|i| phi[i] - cdx[i] + cdxe[i]));
        k.mv(&dxe, &mut du);
        du.iter_mut().for_each(|v| *v = -*v);
        a_d.mv(&dx, &mut nx_);
        b_d.mv_add(&du, &mut nx_);
        a_d.mv(&dxe, &mut nxe);
        b_d.mv_add(&du, &mut nxe);
        gd.mv_add(phi, &mut nxe);
        std::mem::swap(&mut dx, &mut nx_);
        std::mem::swap(&mut dxe, &mut nxe);
    }
    a
}

fn first_above(stat: &[f64], from: usize, to: usize, nu: f64, h: f64) -> Option<f64> {
    (from..to.min(stat.len())).find(|&k| stat[k] > nu).map(|k| k as f64 * h)
}

fn window_max(v: &[f64], from: usize, to: usize) -> f64 {
    v[from.min(v.len())..to.min(v.len())].iter().fold(0.0, |m, x| m.max(*x))
}

/// Runs the eavesdropper and the design's replays and injections in discrete time.
pub fn digital_attacks(inp: &AttackInputs<'_>, attacks: &[Attack]) -> Result<DigitalAttacks, AttackError> {
    let (h, nu, ny, nx) = (inp.model.sample_time, inp.threshold, inp.plant.ny(), inp.plant.nx());
    let steps = ((inp.t_end / h).round() as usize).max(2);
    let (_, g) = zoh(inp.plant.a.as_ref(), inp.plain_gain.as_ref(), h)?;
    let plain_cl = &inp.model.a_d - &g * &inp.plant.c;
    let spectral_radius = eigenvalues(plain_cl.as_ref())?.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let free = run(inp, &g, steps, &Tamper::None);
    let tail = steps - steps.div_ceil(10);
    let eavesdrop = Eavesdropping {
        spectral_radius,
        masked_floor: window_max(&free.eaves_masked, tail, steps),
        unmasked_floor: window_max(&free.eaves_clear, tail, steps),
        state_scale: window_max(&free.x_norm, tail, steps),
    };
    let step_of = |t: f64| ((t / h).round() as usize).min(steps);
    let mut replay = Vec::new();
    let mut fdi = Vec::new();
    for attack in attacks {
        match attack {
            Attack::Eavesdrop => {}
            Attack::Replay { start, duration, input } => {
                let (s, len) = (step_of(*start), step_of(*duration).max(1));
                let rec_from = s.saturating_sub(len);
                let packets = &free.ybar[rec_from * ny..s * ny];
                let tr = run(inp, &g, steps, &Tamper::Replay { start: s, packets, input });
                let end = s + packets.len() / ny;
                replay.push(ReplayResult {
                    start: *start,
                    duration: *duration,
                    detected_at: first_above(&tr.stat, s, end, nu, h),
                    max_statistic: window_max(&tr.stat, s, end),
                    attack_free_max: window_max(&free.stat, s, end),
                });
            }
            Attack::Fdi { start, duration, m, direction, signal } => {
                let s = step_of(*start);
                let end = duration.map_or(steps, |d| (s + step_of(d)).min(steps));
                let m_used = m.min(inp.stealth_fraction * nu.sqrt());
                let phi_a: Vec<f64> = (s..end)
                    .flat_map(|k| {
                        let shape = match signal {
                            FdiSignal::Constant => 1.0,
                            FdiSignal::Sine { omega } => (omega * (k - s) as f64 * h).sin(),
                        };
                        direction.iter().map(move |d| m_used * d * shape)
                    })
                    .collect();
                let a = fdi_injection(inp.model, inp.plant, &g, &phi_a, end - s);
                let tr = run(inp, &g, steps, &Tamper::Inject { start: s, a: &a });
                let deviation = (s..end)
                    .map(|k| distance(&tr.x[k * nx..(k + 1) * nx], &free.x[k * nx..(k + 1) * nx]))
                    .fold(0.0, f64::max);
                fdi.push(FdiResult {
                    start: *start,
                    m_design: *m,
                    m_used,
                    detected_at: first_above(&tr.stat, s, end, nu, h),
                    max_statistic: window_max(&tr.stat, s, end),
                    plant_deviation: deviation,
                });
            }
        }
    }
    Ok(DigitalAttacks { threshold: nu, eavesdrop, replay, fdi })
}
