//! The parameter-recovery attack (docs/method.md §11): from an intercepted window of `ybar` and
//! `u`, minimise the structure-aware observer's innovation energy over the prior box by
//! argmin's Nelder-Mead from seeded multi-starts, in parallel, within an evaluation budget.

use super::observer::{Eavesdropper, Recording};
use super::params::KeyParams;
use super::settings::{KeySettings, RecoverySettings};
use crate::design::Plant;
use crate::system::MaskModel;
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::{Cell, RefCell};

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
}

impl Setting<'_> {
    /// The eavesdropper's observer with the parameters at relative errors `rel`.
    pub fn observer(&self, rel: &[f64]) -> Eavesdropper {
        Eavesdropper::new(&self.key.perturbed(self.mask, rel), self.plant, self.l_bar, self.sigma)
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
struct Energy<'a> {
    setting: &'a Setting<'a>,
    rec: &'a Recording,
    samples: (usize, usize, usize),
    prior: f64,
    budget: usize,
    used: &'a Cell<usize>,
    best: &'a RefCell<(f64, Vec<f64>)>,
}

impl CostFunction for Energy<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, r: &Self::Param) -> Result<f64, Error> {
        // Past the budget nothing is evaluated: the simplex sees the worst cost and the run
        // ends at its iteration cap (argmin's Nelder-Mead cannot take an error at its start).
        if self.used.get() >= self.budget {
            return Ok(f64::MAX);
        }
        self.used.set(self.used.get() + 1);
        let clamped: Vec<f64> = r.iter().map(|v| v.clamp(-self.prior, self.prior)).collect();
        let outside: f64 = r.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum();
        let e = self.setting.observer(&clamped).run(self.rec, self.samples).innovation_energy;
        let c = if e.is_finite() { e * (1.0 + 1e3 * outside) } else { f64::MAX };
        let mut best = self.best.borrow_mut();
        if c < best.0 {
            *best = (c, clamped);
        }
        Ok(c)
    }
}

/// One Nelder-Mead run from `x0` (relative errors), its simplex spanning a tenth of the prior,
/// stopped by the evaluation budget or by the simplex's spread falling below 1e-14.
pub fn run_start(
    setting: &Setting<'_>,
    rec: &Recording,
    samples: (usize, usize, usize),
    x0: Vec<f64>,
    s: &KeySettings,
) -> Start {
    let r: &RecoverySettings = &s.recovery;
    let (used, best) = (Cell::new(0), RefCell::new((f64::INFINITY, x0.clone())));
    let energy = Energy { setting, rec, samples, prior: s.prior, budget: r.evaluations, used: &used, best: &best };
    let mut simplex = vec![x0.clone()];
    for i in 0..x0.len() {
        let mut v = x0.clone();
        v[i] += if v[i] > 0.0 { -0.1 } else { 0.1 } * s.prior;
        simplex.push(v);
    }
    // The best point seen is the result, whether the simplex converged or the budget ran out.
    let _ = NelderMead::new(simplex)
        .with_sd_tolerance(1e-14)
        .and_then(|solver| Executor::new(energy, solver).configure(|st| st.max_iters(r.evaluations as u64)).run());
    let (cost, relative_error) = best.into_inner();
    Start { relative_error, cost, evaluations: used.get() }
}

/// The seeded starts, uniform in the prior box.
pub fn starts(n: usize, s: &KeySettings) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x005E_ED0F_5747);
    (0..s.recovery.starts).map(|_| (0..n).map(|_| rng.random_range(-s.prior..=s.prior)).collect()).collect()
}
