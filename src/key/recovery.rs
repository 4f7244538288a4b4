//! The parameter-recovery attack (docs/method.md §11): from an intercepted window of `ybar` and
//! `u`, minimise the structure-aware observer's innovation energy over the prior box by
//! argmin's Nelder-Mead or L-BFGS (central-difference gradients) from seeded multi-starts, in
//! parallel, within an evaluation budget.

use super::observer::{Drive, Eavesdropper, Recording, Scored};
use super::params::KeyParams;
use super::settings::{KeySettings, Method, RecoverySettings};
use crate::design::Plant;
use crate::system::MaskModel;
use argmin::core::{CostFunction, Error, Executor, Gradient};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::neldermead::NelderMead;
use argmin::solver::quasinewton::LBFGS;
use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::{Cell, RefCell};

/// The cost of a guess whose observer diverged, times one plus its spectral abscissa: above any
/// innovation energy of a bounded run (`ybar` is bounded by the box and the plant's state).
const DIVERGED: f64 = 1e12;

/// Weight of the quadratic penalty on the distance outside the prior box.
const OUTSIDE: f64 = 1e3;

/// What the eavesdropper's observer needs besides the guessed mask.
pub struct Setting<'a> {
    /// The true mask (observer coordinates).
    pub mask: &'a MaskModel,
    /// The secret parameters.
    pub key: &'a KeyParams,
    /// The plant.
    pub plant: &'a Plant,
    /// The receiver's gain.
    pub l_bar: &'a Mat<f64>,
    /// The box the receiver clips to.
    pub sigma: &'a [f64],
    /// The recording's forcing, shared by every guess.
    pub drive: &'a Drive,
}

impl Setting<'_> {
    /// The eavesdropper's observer with the parameters at relative errors `rel`.
    pub fn observer(&self, rel: &[f64]) -> Eavesdropper {
        Eavesdropper::new(&self.key.perturbed(self.mask, rel), self.plant, self.l_bar, self.sigma)
    }

    /// The eavesdropper's run over `samples` of `rec` with the parameters at relative errors
    /// `rel`.
    pub fn score(&self, rel: &[f64], rec: &Recording, samples: (usize, usize, usize)) -> Scored {
        self.observer(rel).run(rec, self.drive, samples)
    }
}

/// One start's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Start {
    /// Its best relative errors of the parameters.
    pub relative_error: Vec<f64>,
    /// Its best innovation energy.
    pub cost: f64,
    /// Cost evaluations it used.
    pub evaluations: usize,
}

/// The innovation energy at relative errors `r` (clamped to the prior box, with a quadratic
/// penalty outside it so that the simplex returns), counting evaluations and keeping the best
/// point seen (so that a run stopped by the budget still reports it).
#[derive(Clone, Copy)]
struct Energy<'a> {
    setting: &'a Setting<'a>,
    rec: &'a Recording,
    samples: (usize, usize, usize),
    prior: f64,
    budget: usize,
    used: &'a Cell<usize>,
    best: &'a RefCell<(f64, Vec<f64>)>,
    /// Whether a spent budget is an error (L-BFGS) rather than the worst cost (Nelder-Mead).
    stop_with_error: bool,
    /// Central-difference step in relative error.
    step: f64,
}

impl Energy<'_> {
    /// The cost at `r`, or `None` once the budget is spent (nothing is evaluated then).
    fn eval(&self, r: &[f64]) -> Option<f64> {
        if self.used.get() >= self.budget {
            return None;
        }
        self.used.set(self.used.get() + 1);
        let clamped: Vec<f64> = r.iter().map(|v| v.clamp(-self.prior, self.prior)).collect();
        let outside: f64 = r.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum();
        let obs = self.setting.observer(&clamped);
        let e = obs.run(self.rec, self.setting.drive, self.samples).innovation_energy;
        // A diverged guess costs more than any finite energy and less the closer its linear
        // part is to stability, so that both minimisers find their way back.
        let e = if e.is_finite() { e } else { DIVERGED * (1.0 + obs.abscissa().clamp(0.0, 1e6)) };
        let c = e * (1.0 + OUTSIDE * outside);
        let mut best = self.best.borrow_mut();
        if c < best.0 {
            *best = (c, clamped);
        }
        Some(c)
    }
}

impl CostFunction for Energy<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, r: &Self::Param) -> Result<f64, Error> {
        // Past the budget the simplex sees the worst cost and the run ends at its iteration cap
        // (argmin's Nelder-Mead cannot take an error at its start); the quasi-Newton method is
        // stopped by an error.
        // L-BFGS descends the energy's logarithm: the energy spans twenty decades between a
        // far guess and the truth, and its logarithm's gradient is scaled alike everywhere.
        match (self.eval(r), self.stop_with_error) {
            (Some(c), true) => Ok(c.ln()),
            (Some(c), false) => Ok(c),
            (None, false) => Ok(f64::MAX),
            (None, true) => Err(Error::msg("evaluation budget spent")),
        }
    }
}

impl Gradient for Energy<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    /// Central differences of step `gradient_step` (two evaluations per parameter, counted in
    /// the budget).
    fn gradient(&self, r: &Self::Param) -> Result<Vec<f64>, Error> {
        let h = self.step;
        let mut g = Vec::with_capacity(r.len());
        let mut x = r.clone();
        for i in 0..r.len() {
            x[i] = r[i] + h;
            let up = self.cost(&x)?;
            x[i] = r[i] - h;
            let down = self.cost(&x)?;
            x[i] = r[i];
            g.push((up - down) / (2.0 * h));
        }
        Ok(g)
    }
}

/// One run from `x0` (relative errors) by the design's method, stopped by the evaluation
/// budget or by the method's own convergence: Nelder-Mead's simplex, spanning a tenth of the
/// prior, when its spread falls below 1e-14; L-BFGS (More-Thuente line search) when its line
/// search fails to decrease the cost.
pub fn run_start(
    setting: &Setting<'_>,
    rec: &Recording,
    samples: (usize, usize, usize),
    x0: Vec<f64>,
    s: &KeySettings,
) -> Start {
    let r: &RecoverySettings = &s.recovery;
    let (used, best) = (Cell::new(0), RefCell::new((f64::INFINITY, x0.clone())));
    let energy = Energy {
        setting,
        rec,
        samples,
        prior: s.prior,
        budget: r.evaluations,
        used: &used,
        best: &best,
        stop_with_error: r.method == Method::Lbfgs,
        step: r.gradient_step * s.prior,
    };
    let iters = r.evaluations as u64;
    // The best point seen is the result, whether the method converged or the budget ran out.
    match r.method {
        Method::NelderMead => {
            let mut simplex = vec![x0.clone()];
            for i in 0..x0.len() {
                let mut v = x0.clone();
                v[i] += if v[i] > 0.0 { -0.1 } else { 0.1 } * s.prior;
                simplex.push(v);
            }
            let _ = NelderMead::new(simplex)
                .with_sd_tolerance(1e-14)
                .and_then(|solver| Executor::new(energy, solver).configure(|st| st.max_iters(iters)).run());
        }
        Method::Lbfgs => {
            // A failed line search ends a run early; it restarts from the best point with a
            // fresh memory while that still improves the cost and budget is left.
            let mut from = x0;
            loop {
                let before = best.borrow().0;
                let solver = LBFGS::new(MoreThuenteLineSearch::new(), r.lbfgs_memory);
                let _ = Executor::new(energy, solver).configure(|st| st.param(from.clone()).max_iters(iters)).run();
                let (after, at) = best.borrow().clone();
                if used.get() >= r.evaluations || after >= before || after.is_nan() {
                    break;
                }
                from = at;
            }
        }
    }
    let (cost, relative_error) = best.into_inner();
    Start { relative_error, cost, evaluations: used.get() }
}

/// The seeded starts, uniform in the prior box.
pub fn starts(n: usize, s: &KeySettings) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x005E_ED0F_5747);
    (0..s.recovery.starts).map(|_| (0..n).map(|_| rng.random_range(-s.prior..=s.prior)).collect()).collect()
}
