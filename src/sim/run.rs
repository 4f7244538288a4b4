//! One simulation run: the masked and the unprotected loop side by side under one attack plan,
//! with optional sensor noise, window statistics for the detector and thinned traces.

use super::engine::{FdiFilter, MaskedLoop, PlainLoop, StepMaps};
use super::model::SimModel;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The time shape of the stealthy FDI term `phi_a`.
#[derive(Clone, Debug, PartialEq)]
pub enum PhiA {
    /// `M d sin(omega t)`, t from the attack start.
    Sine {
        /// Amplitude.
        m: f64,
        /// Unit direction.
        direction: Vec<f64>,
        /// Angular frequency.
        omega: f64,
    },
    /// `M d`.
    Constant {
        /// Amplitude.
        m: f64,
        /// Unit direction.
        direction: Vec<f64>,
    },
    /// `scale * (vr cos(omega t) - vi sin(omega t))` (the worst-case direction of T(jw)).
    Phasor {
        /// Real part of the direction.
        vr: Vec<f64>,
        /// Imaginary part of the direction.
        vi: Vec<f64>,
        /// Angular frequency.
        omega: f64,
        /// Scale making the peak norm equal to M.
        scale: f64,
    },
}

impl PhiA {
    /// `phi_a` at `t` seconds after the attack start.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        match self {
            Self::Sine { m, direction, omega } => {
                let s = m * (omega * t).sin();
                out.iter_mut().zip(direction).for_each(|(o, d)| *o = s * d);
            }
            Self::Constant { m, direction } => out.iter_mut().zip(direction).for_each(|(o, d)| *o = m * d),
            Self::Phasor { vr, vi, omega, scale } => {
                let (c, s) = ((omega * t).cos(), (omega * t).sin());
                for i in 0..out.len() {
                    out[i] = scale * (vr[i] * c - vi[i] * s);
                }
            }
        }
    }
}

/// The attack applied in a run (times in steps).
#[derive(Clone, Debug, PartialEq)]
pub enum Plan {
    /// No attack.
    None,
    /// Replay of `[start - len, start)` over `[start, start + len)` with `input` at the actuator.
    Replay {
        /// First replayed step.
        start: usize,
        /// Length in steps.
        len: usize,
        /// Harmful input.
        input: Vec<f64>,
    },
    /// Stealthy FDI over `[start, end)`.
    Fdi {
        /// First attacked step.
        start: usize,
        /// End step (exclusive).
        end: usize,
        /// The term `phi_a`.
        phi_a: PhiA,
    },
}

/// A run's configuration.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// Number of steps.
    pub steps: usize,
    /// Step (s).
    pub dt: f64,
    /// The attack.
    pub plan: Plan,
    /// Step windows `[k0, k1)` in which the detector statistics are kept.
    pub windows: Vec<(usize, usize)>,
    /// Sensor noise `(std, seed)`.
    pub noise: Option<(f64, u64)>,
    /// Detector threshold for the first-alarm times.
    pub threshold: f64,
    /// Keep thinned traces.
    pub trace: bool,
    /// First step of the steady-state part of an FDI window (default: its second half).
    pub steady_from: Option<usize>,
    /// Run the eavesdropper's estimator on the masked signal (the attack-free scenario).
    pub eavesdropper: bool,
}

/// Detector statistics in one window, for the masked `[0]` and unprotected `[1]` loop.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowStats {
    /// The window in steps.
    pub window: (usize, usize),
    /// Largest `g = z'z` in the window.
    pub max_g: [f64; 2],
    /// First time (s, from the window start) with `g > threshold`.
    pub first_alarm: [Option<f64>; 2],
    /// Records of the running maximum of `g`: `(time from window start, g)` each time it grows.
    pub records: [Vec<(f64, f64)>; 2],
}

impl WindowStats {
    /// First time (s from the window start) at which `g` exceeded `nu`, for loop `k`.
    pub fn first_passage(&self, k: usize, nu: f64) -> Option<f64> {
        self.records[k].iter().find(|(_, g)| *g > nu).map(|(t, _)| *t)
    }
}

/// Thinned time series for plots.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Traces {
    /// Times (s).
    pub t: Vec<f64>,
    /// `||xbar - xhat||` of the masked loop.
    pub error_masked: Vec<f64>,
    /// `||x - xhat||` (plant part only) of the masked loop.
    pub error_plant: Vec<f64>,
    /// The eavesdropper's error on the masked signal.
    pub eavesdrop_masked: Vec<f64>,
    /// The eavesdropper's error on the unmasked signal.
    pub eavesdrop_unmasked: Vec<f64>,
    /// `||z||` of the masked loop.
    pub innovation_masked: Vec<f64>,
    /// `||z||` of the unprotected loop.
    pub innovation_unmasked: Vec<f64>,
    /// `||dz||` of the masked loop (FDI runs).
    pub dz_masked: Vec<f64>,
    /// `||dz||` of the unprotected loop (FDI runs).
    pub dz_unmasked: Vec<f64>,
    /// Mask states, one vector per time.
    pub xi: Vec<Vec<f64>>,
    /// Their estimates.
    pub xi_hat: Vec<Vec<f64>>,
}

impl Traces {
    /// Empty traces with room for `n` samples each (so the time loop never reallocates).
    pub fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            t: v(),
            error_masked: v(),
            error_plant: v(),
            eavesdrop_masked: v(),
            eavesdrop_unmasked: v(),
            innovation_masked: v(),
            innovation_unmasked: v(),
            dz_masked: v(),
            dz_unmasked: v(),
            xi: Vec::with_capacity(n),
            xi_hat: Vec::with_capacity(n),
        }
    }
}

/// What one run measured.
#[derive(Clone, Debug, Default)]
pub struct RunOutput {
    /// `||xbar - xhat||` at t = 0.
    pub error_initial: f64,
    /// `||xbar - xhat||` at the end.
    pub error_final: f64,
    /// Last time (s) with `||xbar - xhat|| > settle_fraction ||xbar(0) - xhat(0)||` (the settle
    /// time).
    pub settle_time: Option<f64>,
    /// RMS of the eavesdropper's error over the last third, masked and unmasked.
    pub eavesdrop_rms: [f64; 2],
    /// Largest `||dz||` over the FDI window, masked and unmasked.
    pub dz_max: [f64; 2],
    /// Largest `||dz||` over the steady-state part of the FDI window.
    pub dz_max_steady: [f64; 2],
    /// Largest deviation `||xhat^a - xhat||` of the unprotected estimator (FDI).
    pub estimate_deviation: f64,
    /// Detector statistics per configured window.
    pub windows: Vec<WindowStats>,
    /// Thinned traces (when asked for).
    pub traces: Option<Traces>,
    /// `Some((t, which))` when a loop diverged.
    pub diverged: Option<(f64, &'static str)>,
}

/// Runs the loops.
pub fn run(m: &SimModel, cfg: &RunConfig) -> RunOutput {
    let (ny, nu, nxi) = (m.ny(), m.nu(), m.nxi());
    let dt = cfg.dt;
    let maps = StepMaps::new(m, dt);
    let mut masked = MaskedLoop::new(m, cfg.eavesdropper);
    let mut plain = PlainLoop::new(m);
    let fdi = matches!(cfg.plan, Plan::Fdi { .. });
    // Nominal copies for the innovation differences of an FDI run.
    let mut masked_ref = fdi.then(|| masked.clone());
    let mut plain_ref = fdi.then(|| plain.clone());
    let mut filter = fdi.then(|| FdiFilter::new(m));

    let mut rng = cfg.noise.map(|(_, seed)| ChaCha8Rng::seed_from_u64(seed));
    let noise_std = cfg.noise.map_or(0.0, |(s, _)| s);
    let (mut ybar, mut y, mut noise) = (vec![0.0; ny], vec![0.0; ny], vec![0.0; ny]);
    let (mut rm, mut rp, mut a) = (vec![0.0; ny], vec![0.0; ny], vec![0.0; ny]);
    let (mut z, mut zr, mut phi_a) = (vec![0.0; ny], vec![0.0; ny], vec![0.0; ny]);
    let zero_u = vec![0.0; nu];
    let replay_len = match &cfg.plan {
        Plan::Replay { len, .. } => *len,
        _ => 0,
    };
    let mut nominal = vec![0.0; ny];
    let mut buf_m = vec![0.0; replay_len * ny];
    let mut buf_p = vec![0.0; replay_len * ny];

    let mut out = RunOutput {
        windows: cfg.windows.iter().map(|&w| WindowStats { window: w, ..Default::default() }).collect(),
        ..Default::default()
    };
    let stride = (cfg.steps / m.settings.trace_points).max(1);
    let mut tr = cfg.trace.then(|| Traces::with_capacity(cfg.steps / stride + 2));
    let third = cfg.steps - cfg.steps / 3;
    let mut eav_ss = [0.0_f64; 2];
    let mut eav_n = 0usize;
    out.error_initial = masked.estimation_error(m);
    let settle_level = m.settings.settle_fraction * out.error_initial;

    for k in 0..=cfg.steps {
        let t = k as f64 * dt;
        masked.transmitted(m, &mut ybar);
        plain.transmitted(m, &mut y);
        if let Some(rng) = rng.as_mut() {
            noise.iter_mut().for_each(|v| *v = noise_std * Distribution::<f64>::sample(&StandardNormal, rng));
        }
        for i in 0..ny {
            rm[i] = ybar[i] + noise[i];
            rp[i] = y[i] + noise[i];
        }
        let mut u_att: &[f64] = &zero_u;
        let mut attacking = false;
        match &cfg.plan {
            Plan::None => {}
            Plan::Replay { start, len, input } => {
                if k + len >= *start && k < *start {
                    let j = k + len - start;
                    buf_m[j * ny..(j + 1) * ny].copy_from_slice(&rm);
                    buf_p[j * ny..(j + 1) * ny].copy_from_slice(&rp);
                } else if k >= *start && k < start + len {
                    let j = k - start;
                    rm.copy_from_slice(&buf_m[j * ny..(j + 1) * ny]);
                    rp.copy_from_slice(&buf_p[j * ny..(j + 1) * ny]);
                    u_att = input;
                }
            }
            Plan::Fdi { start, end, phi_a: shape } => {
                if k >= *start && k < *end {
                    attacking = true;
                    shape.eval((k - start) as f64 * dt, &mut phi_a);
                    filter.as_ref().expect("fdi filter").injection(m, &phi_a, &mut a);
                    for i in 0..ny {
                        rm[i] += a[i];
                        rp[i] += a[i];
                    }
                }
            }
        }
        // Measurements at the sample.
        let e = masked.estimation_error(m);
        if e > settle_level {
            out.settle_time = Some(t);
        }
        if k >= third && cfg.eavesdropper {
            eav_ss[0] += masked.eavesdrop_error(m).powi(2);
            eav_ss[1] += plain.estimation_error(m).powi(2);
            eav_n += 1;
        }
        masked.innovation(m, &rm, &mut z);
        let g_m = z.iter().map(|v| v * v).sum::<f64>();
        let zm_norm = g_m.sqrt();
        plain.innovation(m, &rp, &mut z);
        let g_p = z.iter().map(|v| v * v).sum::<f64>();
        for w in out.windows.iter_mut() {
            if k >= w.window.0 && k < w.window.1 {
                let tw = (k - w.window.0) as f64 * dt;
                for (idx, g) in [g_m, g_p].into_iter().enumerate() {
                    if g > w.max_g[idx] {
                        w.max_g[idx] = g;
                        w.records[idx].push((tw, g));
                    }
                    if g > cfg.threshold && w.first_alarm[idx].is_none() {
                        w.first_alarm[idx] = Some(tw);
                    }
                }
            }
        }
        let (mut dzm, mut dzp) = (0.0, 0.0);
        if let (Some(mr), Some(pr)) = (masked_ref.as_ref(), plain_ref.as_ref()) {
            // Nominal loops receive the same noise, no attack.
            masked.innovation(m, &rm, &mut z);
            mr.transmitted(m, &mut nominal);
            for i in 0..ny {
                nominal[i] += noise[i];
            }
            mr.innovation(m, &nominal, &mut zr);
            dzm = (0..ny).map(|i| (z[i] - zr[i]).powi(2)).sum::<f64>().sqrt();
            plain.innovation(m, &rp, &mut z);
            pr.transmitted(m, &mut nominal);
            for i in 0..ny {
                nominal[i] += noise[i];
            }
            pr.innovation(m, &nominal, &mut zr);
            dzp = (0..ny).map(|i| (z[i] - zr[i]).powi(2)).sum::<f64>().sqrt();
            if let Plan::Fdi { start, end, .. } = &cfg.plan
                && attacking
            {
                out.dz_max[0] = out.dz_max[0].max(dzm);
                out.dz_max[1] = out.dz_max[1].max(dzp);
                if k >= cfg.steady_from.unwrap_or(start + (end - start) / 2) {
                    out.dz_max_steady[0] = out.dz_max_steady[0].max(dzm);
                    out.dz_max_steady[1] = out.dz_max_steady[1].max(dzp);
                }
                let dev =
                    plain.estimate(m).iter().zip(pr.estimate(m)).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
                out.estimate_deviation = out.estimate_deviation.max(dev);
            }
        }
        if let Some(tr) = tr.as_mut()
            && k % stride == 0
        {
            tr.t.push(t);
            tr.error_masked.push(e);
            tr.error_plant.push(masked.plant_error(m));
            let xh = masked.estimate(m);
            tr.eavesdrop_masked.push(masked.eavesdrop_error(m));
            tr.eavesdrop_unmasked.push(plain.estimation_error(m));
            tr.innovation_masked.push(zm_norm);
            tr.innovation_unmasked.push(g_p.sqrt());
            tr.dz_masked.push(dzm);
            tr.dz_unmasked.push(dzp);
            tr.xi.push(masked.mask_state(m).to_vec());
            tr.xi_hat.push(xh[..nxi].to_vec());
        }
        if k == cfg.steps {
            out.error_final = e;
            break;
        }
        // Advance.
        masked.step(m, &maps, t, &rm, u_att);
        plain.step(m, &maps, &rp, u_att);
        if let (Some(mr), Some(pr)) = (masked_ref.as_mut(), plain_ref.as_mut()) {
            mr.transmitted(m, &mut nominal);
            for i in 0..ny {
                nominal[i] += noise[i];
            }
            mr.step(m, &maps, t, &nominal, &zero_u);
            pr.transmitted(m, &mut nominal);
            for i in 0..ny {
                nominal[i] += noise[i];
            }
            pr.step(m, &maps, &nominal, &zero_u);
        }
        if let Some(f) = filter.as_mut() {
            if attacking {
                f.step(m, &maps, &a);
            }
        }
        let bad = if !masked.bounded(m) {
            Some("masked loop")
        } else if !plain.bounded(m) {
            Some("unprotected loop")
        } else {
            None
        };
        if let Some(which) = bad {
            out.diverged = Some((t + dt, which));
            out.error_final = f64::NAN;
            break;
        }
    }
    out.eavesdrop_rms = [(eav_ss[0] / eav_n.max(1) as f64).sqrt(), (eav_ss[1] / eav_n.max(1) as f64).sqrt()];
    out.traces = tr;
    out
}
