//! One simulation run: the masked and the unprotected loop side by side under one attack plan,
//! with optional sensor noise, window statistics for the detector and thinned traces.

use super::engine::{FdiFilter, MaskedLoop, PlainLoop, StepMaps};
use super::exact::STAGES;
use super::model::{SimModel, commanded};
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
    /// Keep the unprotected loop's attack-free innovation `z - phi_a` at every FDI sample (for
    /// the detector-relative stealth calibration, docs/method.md §7.8).
    pub record_plain: bool,
    /// The CUSUM detector's normalisation and bias, when it runs beside chi-square.
    pub cusum: Option<CusumWeights>,
    /// Keep what an eavesdropper intercepts at every sample (the received `ybar` and the
    /// commanded `u`) and the receiver's plant estimate beside it.
    pub record_transmitted: bool,
    /// Accumulate both loops' innovation moments `sum z z'` over the last two thirds (the
    /// detection study's pilot run, which normalises the CUSUM).
    pub record_moments: bool,
    /// Run the masked loop alone: the unprotected loop stays at rest and its statistics at
    /// zero (the detection study's runs at a stealthy size get them by superposition instead).
    pub masked_only: bool,
}

impl RunConfig {
    /// `steps` steps of `dt` with the detector threshold `threshold`, and nothing else: no
    /// attack, noise, windows, trace, eavesdropper, CUSUM or recording (the base a run set
    /// starts from with struct update).
    pub fn new(steps: usize, dt: f64, threshold: f64) -> Self {
        Self {
            steps,
            dt,
            plan: Plan::None,
            windows: Vec::new(),
            noise: None,
            threshold,
            trace: false,
            steady_from: None,
            eavesdropper: false,
            record_plain: false,
            cusum: None,
            record_transmitted: false,
            record_moments: false,
            masked_only: false,
        }
    }
}

/// The CUSUM detector on the normalised innovation (docs/method.md §7.8):
/// `S_k = max(0, S_(k-1) + z_k' W z_k - b)` per loop, from 0 at each window's start, with `W`
/// the inverse of the attack-free innovation covariance and `b` above its mean `ny`.
#[derive(Clone, Debug, PartialEq)]
pub struct CusumWeights {
    /// `W` per loop (masked `[0]`, unprotected `[1]`), row-major `ny x ny`.
    pub inv_cov: [Vec<f64>; 2],
    /// The bias `b` (the same for both loops).
    pub bias: f64,
}

impl CusumWeights {
    /// `z' W z` for loop `k`.
    pub fn distance(&self, k: usize, z: &[f64]) -> f64 {
        let n = z.len();
        let w = &self.inv_cov[k];
        (0..n).map(|i| z[i] * (0..n).map(|j| w[i * n + j] * z[j]).sum::<f64>()).sum()
    }

    /// The statistic after one sample of distance `r`: `max(0, stat + r - b)`.
    pub fn update(&self, stat: f64, r: f64) -> f64 {
        (stat + r - self.bias).max(0.0)
    }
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
    /// Samples in the window, and those with `g > threshold`.
    pub samples: usize,
    /// Samples with `g > threshold`.
    pub alarms: [usize; 2],
    /// Last time (s, from the window start) with `g > threshold`.
    pub last_alarm: [Option<f64>; 2],
    /// The CUSUM statistic at the last sample.
    pub cusum: [f64; 2],
    /// Its largest value in the window.
    pub cusum_max: [f64; 2],
    /// Records of its running maximum: `(time from window start, S)` each time it grows.
    pub cusum_records: [Vec<(f64, f64)>; 2],
}

impl WindowStats {
    /// The fraction of the window's samples at which loop `k` alarmed.
    pub fn alarm_fraction(&self, k: usize) -> f64 {
        self.alarms[k] as f64 / self.samples.max(1) as f64
    }
}

impl WindowStats {
    /// First time (s from the window start) at which `g` exceeded `nu`, for loop `k`.
    pub fn first_passage(&self, k: usize, nu: f64) -> Option<f64> {
        self.records[k].iter().find(|(_, g)| *g > nu).map(|(t, _)| *t)
    }

    /// First time (s from the window start) at which the CUSUM statistic exceeded `tau`.
    pub fn first_passage_cusum(&self, k: usize, tau: f64) -> Option<f64> {
        self.cusum_records[k].iter().find(|(_, v)| *v > tau).map(|(t, _)| *t)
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
    /// The settle time: from this time (s) on `||xbar - xhat|| <= settle_fraction ||xbar(0) -
    /// xhat(0)||` at every sample to the end; `None` when the run ends above that level.
    pub settle_time: Option<f64>,
    /// RMS of the eavesdropper's error over the last third, masked and unmasked.
    pub eavesdrop_rms: [f64; 2],
    /// Largest `||dz||` over the FDI window, masked and unmasked.
    pub dz_max: [f64; 2],
    /// Largest `||dz||` over the steady-state part of the FDI window.
    pub dz_max_steady: [f64; 2],
    /// For a phasor FDI (a sinusoid at `omega`): the steady part's complex amplitude of the
    /// masked `dz` at `omega`, `(2 / N) sum_k dz_k e^(-j omega tau_k)` over its `N` samples (`tau`
    /// from the attack start), which rejects the slow transients and the other frequencies.
    pub steady_phasor: Option<Vec<faer::c64>>,
    /// The same over each whole block of `worst_case.block_periods` periods of the steady part,
    /// in order (an incomplete last block left out): their spread is the estimate's.
    pub steady_phasor_blocks: Vec<Vec<faer::c64>>,
    /// With `record_plain`: the unprotected loop's innovation minus `phi_a` at every FDI sample
    /// (ny per sample), which is its attack-free innovation (the injection is exactly stealthy).
    pub plain_free: Vec<f32>,
    /// With `record_moments`: the sum of `z z'` (row-major, per loop) over the samples of the
    /// last two thirds: the attack-free innovation covariance a pilot run measures.
    pub innovation_moments: [Vec<f64>; 2],
    /// The number of samples in those sums.
    pub moment_samples: usize,
    /// With `record_transmitted`: the received `ybar`, the commanded `u` and the receiver's
    /// plant estimate `xhat` at every sample, concatenated per kind.
    pub transmitted: [Vec<f64>; 3],
    /// Largest deviation `||xhat^a - xhat||` of the unprotected estimator (FDI).
    pub estimate_deviation: f64,
    /// Detector statistics per configured window.
    pub windows: Vec<WindowStats>,
    /// Thinned traces (when asked for).
    pub traces: Option<Traces>,
    /// `Some((t, which))` when a loop diverged.
    pub diverged: Option<(f64, &'static str)>,
    /// Time (s) the sensor's mask state spent outside the box `sigma` (saturated, when the
    /// design saturates the mask).
    pub mask_outside_box: f64,
}

/// The received signals and scratch vectors of one run, allocated once.
struct Workspace {
    /// `ybar` of the masked loop and `y` of the unprotected one, as transmitted.
    ybar: Vec<f64>,
    y: Vec<f64>,
    /// This step's sensor noise (the same for both loops).
    noise: Vec<f64>,
    /// What the receivers get: transmitted + noise + attack.
    rm: Vec<f64>,
    rp: Vec<f64>,
    /// The FDI injection `a` and its term `phi_a`.
    a: Vec<f64>,
    phi_a: Vec<f64>,
    /// A continuous injection: `phi_a` and `a` at the next step's four RK4 stages, and `a_i - a_1`.
    phi_stages: Vec<f64>,
    a_stages: Vec<f64>,
    stage_extra: Vec<f64>,
    /// Innovations (attacked and nominal).
    z: Vec<f64>,
    zr: Vec<f64>,
    nominal: Vec<f64>,
    zero_u: Vec<f64>,
    /// The commanded input recorded at a sample.
    u_rec: Vec<f64>,
    /// The replay's recordings of both loops.
    buf_m: Vec<f64>,
    buf_p: Vec<f64>,
}

impl Workspace {
    fn new(ny: usize, nu: usize, replay_len: usize) -> Self {
        let v = || vec![0.0; ny];
        Self {
            ybar: v(),
            y: v(),
            noise: v(),
            rm: v(),
            rp: v(),
            a: v(),
            phi_a: v(),
            phi_stages: vec![0.0; 4 * ny],
            a_stages: vec![0.0; 4 * ny],
            stage_extra: vec![0.0; 4 * ny],
            z: v(),
            zr: v(),
            nominal: v(),
            zero_u: vec![0.0; nu],
            u_rec: vec![0.0; nu],
            buf_m: vec![0.0; replay_len * ny],
            buf_p: vec![0.0; replay_len * ny],
        }
    }
}

/// The loops of one run and what they have measured so far.
struct Stepper<'a> {
    m: &'a SimModel,
    cfg: &'a RunConfig,
    maps: StepMaps,
    masked: MaskedLoop,
    plain: PlainLoop,
    /// Nominal copies of the loops for the innovation differences of an FDI run.
    masked_ref: Option<MaskedLoop>,
    plain_ref: Option<PlainLoop>,
    filter: Option<FdiFilter>,
    rng: Option<ChaCha8Rng>,
    noise_std: f64,
    ws: Workspace,
    out: RunOutput,
    traces: Option<Traces>,
    stride: usize,
    third: usize,
    eav_ss: [f64; 2],
    eav_n: usize,
    settle_level: f64,
    /// The last sample at which the estimation error was above `settle_level`.
    last_above: Option<usize>,
    /// The steady part's running sums of `dz e^(-j omega tau)` per block of
    /// `worst_case.block_periods` periods, with their sample counts.
    phasor_blocks: Vec<(Vec<faer::c64>, usize)>,
    /// The first steady sample, and the samples per block.
    phasor_start: usize,
    phasor_block: usize,
}

/// What one step measured and attacked.
struct Sample {
    /// A recording replaces the received signal (and the actuator attack is on) over the next
    /// step.
    replaying: bool,
    /// Whether the FDI is on at this sample.
    attacking: bool,
}

impl<'a> Stepper<'a> {
    fn new(m: &'a SimModel, cfg: &'a RunConfig) -> Self {
        let masked = MaskedLoop::new(m, cfg.eavesdropper);
        let plain = PlainLoop::new(m);
        let fdi = matches!(cfg.plan, Plan::Fdi { .. });
        let nominal = fdi && cfg.noise.is_none();
        let replay_len = match &cfg.plan {
            Plan::Replay { len, .. } => *len,
            _ => 0,
        };
        let mut out = RunOutput {
            windows: cfg.windows.iter().map(|&w| WindowStats { window: w, ..Default::default() }).collect(),
            ..Default::default()
        };
        let stride = (cfg.steps / m.settings.trace_points).max(1);
        out.error_initial = masked.estimation_error(m);
        Self {
            m,
            cfg,
            maps: StepMaps::new(m, cfg.dt),
            // The nominal loops measure dz, which only the noise-free FDI runs report; the
            // detection study's noise runs count alarms and need none (half the work).
            masked_ref: nominal.then(|| masked.clone()),
            plain_ref: nominal.then(|| plain.clone()),
            filter: fdi.then(|| FdiFilter::new(m)),
            masked,
            plain,
            rng: cfg.noise.map(|(_, seed)| ChaCha8Rng::seed_from_u64(seed)),
            noise_std: cfg.noise.map_or(0.0, |(s, _)| s),
            ws: Workspace::new(m.ny(), m.nu(), replay_len),
            traces: cfg.trace.then(|| Traces::with_capacity(cfg.steps / stride + 2)),
            stride,
            third: cfg.steps - cfg.steps / 3,
            eav_ss: [0.0; 2],
            eav_n: 0,
            settle_level: m.settings.settle_fraction * out.error_initial,
            last_above: None,
            phasor_blocks: Vec::new(),
            phasor_start: 0,
            phasor_block: 1,
            out,
        }
    }

    /// The signals at sample `k`: transmitted, noise, and the attack of the plan.
    fn receive(&mut self, k: usize) -> Sample {
        let (m, ws, ny) = (self.m, &mut self.ws, self.m.ny());
        self.masked.transmitted(m, &mut ws.ybar);
        self.plain.transmitted(m, &mut ws.y);
        if let Some(rng) = self.rng.as_mut() {
            let std = self.noise_std;
            ws.noise.iter_mut().for_each(|v| *v = std * Distribution::<f64>::sample(&StandardNormal, rng));
        }
        for i in 0..ny {
            ws.rm[i] = ws.ybar[i] + ws.noise[i];
            ws.rp[i] = ws.y[i] + ws.noise[i];
        }
        let mut sample = Sample { replaying: false, attacking: false };
        match &self.cfg.plan {
            Plan::None => {}
            Plan::Replay { start, len, .. } => {
                if k + len >= *start && k < *start {
                    let j = k + len - start;
                    ws.buf_m[j * ny..(j + 1) * ny].copy_from_slice(&ws.rm);
                    ws.buf_p[j * ny..(j + 1) * ny].copy_from_slice(&ws.rp);
                } else if k >= *start && k < start + len {
                    let j = k - start;
                    ws.rm.copy_from_slice(&ws.buf_m[j * ny..(j + 1) * ny]);
                    ws.rp.copy_from_slice(&ws.buf_p[j * ny..(j + 1) * ny]);
                    sample.replaying = true;
                }
            }
            Plan::Fdi { start, end, phi_a: shape } => {
                if k >= *start && k < *end {
                    sample.attacking = true;
                    let (tau, dt) = ((k - start) as f64 * self.cfg.dt, self.cfg.dt);
                    shape.eval(tau, &mut ws.phi_a);
                    let filter = self.filter.as_mut().expect("fdi filter");
                    filter.injection(m, &ws.phi_a, &mut ws.a);
                    if filter.continuous() {
                        // Stage 1 is the sample itself and stages 2 and 3 share their time.
                        for (i, c) in STAGES.iter().enumerate() {
                            let (done, rest) = ws.phi_stages.split_at_mut(i * ny);
                            let out = &mut rest[..ny];
                            match i {
                                0 => out.copy_from_slice(&ws.phi_a),
                                2 => out.copy_from_slice(&done[ny..2 * ny]),
                                _ => shape.eval(tau + c * dt, out),
                            }
                        }
                        filter.prepare(m, dt, &ws.phi_stages, &mut ws.a_stages);
                        for (e, (a_i, a_1)) in
                            ws.stage_extra.iter_mut().zip(ws.a_stages.iter().zip(ws.a_stages[..ny].iter().cycle()))
                        {
                            *e = a_i - a_1;
                        }
                    }
                    for i in 0..ny {
                        ws.rm[i] += ws.a[i];
                        ws.rp[i] += ws.a[i];
                    }
                }
            }
        }
        sample
    }

    /// The measurements at sample `k` (estimation error, eavesdropper, detector windows, FDI
    /// differences, traces); returns the estimation error.
    fn measure(&mut self, k: usize, sample: &Sample) -> f64 {
        let (m, cfg) = (self.m, self.cfg);
        let ny = m.ny();
        let t = k as f64 * cfg.dt;
        // The estimation error: every sample when it is traced or settles the run; the detection
        // study's noise runs (no trace) need it only at the end.
        let e =
            if cfg.trace || cfg.noise.is_none() || k == cfg.steps { self.masked.estimation_error(m) } else { f64::NAN };
        if e > self.settle_level {
            self.last_above = Some(k);
        }
        if k >= self.third && cfg.eavesdropper {
            self.eav_ss[0] += self.masked.eavesdrop_error(m).powi(2);
            self.eav_ss[1] += self.plain.estimation_error(m).powi(2);
            self.eav_n += 1;
        }
        let ws = &mut self.ws;
        if cfg.record_transmitted {
            let xh = self.masked.estimate(m);
            commanded(m, &xh[m.nxi()..], &mut ws.u_rec);
            let rec = &mut self.out.transmitted;
            rec[0].extend_from_slice(&ws.rm);
            rec[1].extend_from_slice(&ws.u_rec);
            rec[2].extend_from_slice(&xh[m.nxi()..]);
        }
        let moments = cfg.record_moments && k >= self.third;
        let mut r = [0.0; 2];
        self.masked.innovation(m, &ws.rm, &mut ws.z);
        let g_m = ws.z.iter().map(|v| v * v).sum::<f64>();
        if let Some(c) = &cfg.cusum {
            r[0] = c.distance(0, &ws.z);
        }
        if moments {
            add_outer(&mut self.out.innovation_moments[0], &ws.z);
        }
        let mut g_p = 0.0;
        if !cfg.masked_only {
            self.plain.innovation(m, &ws.rp, &mut ws.z);
            g_p = ws.z.iter().map(|v| v * v).sum::<f64>();
            if let Some(c) = &cfg.cusum {
                r[1] = c.distance(1, &ws.z);
            }
            if moments {
                add_outer(&mut self.out.innovation_moments[1], &ws.z);
                self.out.moment_samples += 1;
            }
            if cfg.record_plain && sample.attacking {
                self.out.plain_free.extend(ws.z.iter().zip(&ws.phi_a).map(|(z, p)| (z - p) as f32));
            }
        }
        for w in self.out.windows.iter_mut() {
            if k >= w.window.0 && k < w.window.1 {
                let tw = (k - w.window.0) as f64 * cfg.dt;
                w.samples += 1;
                for (idx, g) in [g_m, g_p].into_iter().enumerate() {
                    if g > cfg.threshold {
                        w.alarms[idx] += 1;
                        w.last_alarm[idx] = Some(tw);
                    }
                    if g > w.max_g[idx] {
                        w.max_g[idx] = g;
                        w.records[idx].push((tw, g));
                    }
                    if g > cfg.threshold && w.first_alarm[idx].is_none() {
                        w.first_alarm[idx] = Some(tw);
                    }
                    if let Some(c) = &cfg.cusum {
                        w.cusum[idx] = c.update(w.cusum[idx], r[idx]);
                        if w.cusum[idx] > w.cusum_max[idx] {
                            w.cusum_max[idx] = w.cusum[idx];
                            w.cusum_records[idx].push((tw, w.cusum[idx]));
                        }
                    }
                }
            }
        }
        let (mut dzm, mut dzp) = (0.0, 0.0);
        // The steady-state part of an FDI window: from steady_from (default its second half).
        let steady = match &cfg.plan {
            Plan::Fdi { start, end, .. } => {
                sample.attacking && k >= cfg.steady_from.unwrap_or(start + (end - start) / 2)
            }
            _ => false,
        };
        if let (Some(mr), Some(pr)) = (self.masked_ref.as_ref(), self.plain_ref.as_ref()) {
            // Nominal loops receive the same noise, no attack.
            self.masked.innovation(m, &ws.rm, &mut ws.z);
            mr.transmitted(m, &mut ws.nominal);
            for i in 0..ny {
                ws.nominal[i] += ws.noise[i];
            }
            mr.innovation(m, &ws.nominal, &mut ws.zr);
            dzm = (0..ny).map(|i| (ws.z[i] - ws.zr[i]).powi(2)).sum::<f64>().sqrt();
            if let Plan::Fdi { start, phi_a: PhiA::Phasor { omega, .. }, .. } = &cfg.plan
                && steady
            {
                let tau = (k - start) as f64 * cfg.dt;
                let e = faer::c64::new((omega * tau).cos(), -(omega * tau).sin());
                if self.phasor_blocks.is_empty() {
                    let period = if *omega > 0.0 { 2.0 * std::f64::consts::PI / omega } else { 1.0 };
                    self.phasor_start = k;
                    self.phasor_block =
                        ((m.settings.worst_case.block_periods * period / cfg.dt).round() as usize).max(1);
                }
                let b = (k - self.phasor_start) / self.phasor_block;
                if b == self.phasor_blocks.len() {
                    self.phasor_blocks.push((vec![faer::c64::new(0.0, 0.0); ny], 0));
                }
                let (acc, n) = &mut self.phasor_blocks[b];
                for (a, i) in acc.iter_mut().zip(0..ny) {
                    *a += e * (ws.z[i] - ws.zr[i]);
                }
                *n += 1;
            }
            self.plain.innovation(m, &ws.rp, &mut ws.z);
            pr.transmitted(m, &mut ws.nominal);
            for i in 0..ny {
                ws.nominal[i] += ws.noise[i];
            }
            pr.innovation(m, &ws.nominal, &mut ws.zr);
            dzp = (0..ny).map(|i| (ws.z[i] - ws.zr[i]).powi(2)).sum::<f64>().sqrt();
            if matches!(cfg.plan, Plan::Fdi { .. }) && sample.attacking {
                let out = &mut self.out;
                out.dz_max[0] = out.dz_max[0].max(dzm);
                out.dz_max[1] = out.dz_max[1].max(dzp);
                if steady {
                    out.dz_max_steady[0] = out.dz_max_steady[0].max(dzm);
                    out.dz_max_steady[1] = out.dz_max_steady[1].max(dzp);
                }
                let dev =
                    self.plain.estimate(m).iter().zip(pr.estimate(m)).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
                out.estimate_deviation = out.estimate_deviation.max(dev);
            }
        }
        if let Some(tr) = self.traces.as_mut()
            && k % self.stride == 0
        {
            tr.t.push(t);
            tr.error_masked.push(e);
            tr.error_plant.push(self.masked.plant_error(m));
            let xh = self.masked.estimate(m);
            tr.eavesdrop_masked.push(self.masked.eavesdrop_error(m));
            tr.eavesdrop_unmasked.push(self.plain.estimation_error(m));
            tr.innovation_masked.push(g_m.sqrt());
            tr.innovation_unmasked.push(g_p.sqrt());
            tr.dz_masked.push(dzm);
            tr.dz_unmasked.push(dzp);
            tr.xi.push(self.masked.mask_state(m).to_vec());
            tr.xi_hat.push(xh[..m.nxi()].to_vec());
        }
        e
    }

    /// Advances every loop by one step from sample `k`; `Err` names the loop that left the bound.
    fn advance(&mut self, k: usize, sample: &Sample) -> Result<(), &'static str> {
        let (m, maps, ny) = (self.m, &self.maps, self.m.ny());
        let t = k as f64 * self.cfg.dt;
        let ws = &mut self.ws;
        let track = !sample.replaying;
        let continuous = self.filter.as_ref().is_some_and(FdiFilter::continuous);
        let stage = (sample.attacking && continuous).then_some(&ws.stage_extra[..]);
        let u_att: &[f64] = match (&self.cfg.plan, sample.replaying) {
            (Plan::Replay { input, .. }, true) => input,
            _ => &ws.zero_u,
        };
        self.masked.step(m, maps, t, &ws.rm, track, u_att, stage);
        if !self.cfg.masked_only {
            self.plain.step(m, maps, &ws.rp, track, u_att, stage);
        }
        if let (Some(mr), Some(pr)) = (self.masked_ref.as_mut(), self.plain_ref.as_mut()) {
            mr.transmitted(m, &mut ws.nominal);
            for i in 0..ny {
                ws.nominal[i] += ws.noise[i];
            }
            mr.step(m, maps, t, &ws.nominal, true, &ws.zero_u, None);
            pr.transmitted(m, &mut ws.nominal);
            for i in 0..ny {
                ws.nominal[i] += ws.noise[i];
            }
            pr.step(m, maps, &ws.nominal, true, &ws.zero_u, None);
        }
        if let Some(f) = self.filter.as_mut()
            && sample.attacking
        {
            f.step(m, maps, &ws.a);
        }
        if !self.masked.bounded(m) {
            Err("masked loop")
        } else if !self.plain.bounded(m) {
            Err("unprotected loop")
        } else {
            Ok(())
        }
    }

    fn finish(mut self) -> RunOutput {
        // The lock-in amplitude: (2 / N) sum over the steady samples, overall and per whole block.
        let blocks = std::mem::take(&mut self.phasor_blocks);
        if let Some((first, _)) = blocks.first() {
            let total: usize = blocks.iter().map(|(_, n)| n).sum();
            let sum = blocks.iter().fold(vec![faer::c64::new(0.0, 0.0); first.len()], |mut acc, (v, _)| {
                acc.iter_mut().zip(v).for_each(|(a, b)| *a += b);
                acc
            });
            self.out.steady_phasor = Some(sum.into_iter().map(|a| a * (2.0 / total as f64)).collect());
            self.out.steady_phasor_blocks = blocks
                .into_iter()
                .filter(|(_, n)| *n == self.phasor_block)
                .map(|(v, n)| v.into_iter().map(|a| a * (2.0 / n as f64)).collect())
                .collect();
        }
        // Settled: below the level from the sample after the last one above it to the end;
        // never, when the run ends above it (or diverged).
        // Untracked (noise runs without a trace measure the error at the end only): no settle time.
        let tracked = self.cfg.trace || self.cfg.noise.is_none();
        self.out.settle_time = match tracked && self.out.error_final <= self.settle_level {
            true => Some(self.last_above.map_or(0.0, |k| (k + 1) as f64 * self.cfg.dt)),
            false => None,
        };
        let n = self.eav_n.max(1) as f64;
        self.out.eavesdrop_rms = [(self.eav_ss[0] / n).sqrt(), (self.eav_ss[1] / n).sqrt()];
        self.out.traces = self.traces;
        self.out.mask_outside_box = self.masked.outside_steps as f64 * self.cfg.dt;
        self.out
    }
}

/// `acc += z z'` (row-major; `acc` starts empty and is sized on first use).
fn add_outer(acc: &mut Vec<f64>, z: &[f64]) {
    let n = z.len();
    acc.resize(n * n, 0.0);
    for i in 0..n {
        for j in 0..n {
            acc[i * n + j] += z[i] * z[j];
        }
    }
}

/// Runs the loops.
pub fn run(m: &SimModel, cfg: &RunConfig) -> RunOutput {
    let mut s = Stepper::new(m, cfg);
    for k in 0..=cfg.steps {
        let sample = s.receive(k);
        let e = s.measure(k, &sample);
        if k == cfg.steps {
            s.out.error_final = e;
            break;
        }
        if let Err(which) = s.advance(k, &sample) {
            s.out.diverged = Some((k as f64 * cfg.dt + cfg.dt, which));
            s.out.error_final = f64::NAN;
            break;
        }
    }
    s.finish()
}
