//! The worst-case FDI of the visibility analysis (docs/method.md §7.7): the direction and
//! frequency where `T(jw)` is smallest, its predictions, and how long its run must settle.

use super::error::SimError;
use super::model::SimModel;
use super::sampled;
use super::visibility::{self, TransferT, Visibility, visibility};
use crate::design::Design;
use crate::numerics::linalg;
use faer::Mat;

/// The FDI visibility of `T(jw)` and what the worst-case sinusoid's run needs, for every FDI
/// attack (they differ only in M).
pub(super) struct WorstCase {
    pub vis: Visibility,
    /// Worst-case direction at `vis.omega` and its phasor peak.
    pub dir: Vec<faer::c64>,
    pub peak: f64,
    /// Peak gain of the sampled-data transfer along `dir`, relative to `peak`.
    pub sampled_ratio: f64,
    /// Settling time before the steady-state peak is measured, and the span of the run (s).
    pub settle: f64,
    pub span: f64,
}

impl WorstCase {
    /// The visibility analysis of `design`'s loops and the worst-case run's timing at step `dt`.
    pub fn new(design: &Design, model: &SimModel, dt: f64) -> Result<Self, SimError> {
        let mm = &model.mats;
        let t = TransferT::new(&mm.a_bar, &mm.c_bar, &mm.l_bar, &design.plant.a, &design.plant.c, &mm.l_plain);
        let ss = &model.settings;
        let w_max = ss.visibility.w_max_factor * model.observer_poles.iter().map(|z| z.norm()).fold(1.0, f64::max);
        let vis = visibility(&t, w_max, &ss.visibility)?;
        let (dir, _) = t.worst_direction(vis.omega)?;
        let peak = visibility::phasor_peak(&dir, vis.omega);
        let td = sampled::SampledT::new(model, dt).at(vis.omega);
        let tdv = visibility::mul_vec(&td, &dir);
        let sampled_ratio = visibility::phasor_peak(&tdv, vis.omega) / peak;
        // Long enough for every transient to die out, then the peak over the last periods.
        let plant = &design.plant;
        let decay = [
            &model.observer_poles,
            &linalg::eigenvalues((&plant.a - &plant.b * &plant.k).as_ref())?,
            &linalg::eigenvalues((&plant.a - &mm.l_plain * &plant.c).as_ref())?,
        ]
        .iter()
        .flat_map(|p| p.iter().map(|z| -z.re))
        .fold(f64::INFINITY, f64::min)
        .max(ss.worst_case.min_decay);
        let period = if vis.omega > 0.0 { 2.0 * std::f64::consts::PI / vis.omega } else { 1.0 };
        let settle = (ss.worst_case.time_constants / decay).min(ss.worst_case.max_settle);
        let span = settle + ss.worst_case.periods * period;
        Ok(Self { vis, dir, peak, sampled_ratio, settle, span })
    }

    /// `peak(T_mean v) / peak(v)` for `T` with `Abar + G jbar E` in place of `Abar`: the
    /// prediction with the mask's mean Jacobian `jbar` over the measured window.
    pub fn mean_jacobian_ratio(&self, model: &SimModel, jbar: &Mat<f64>) -> Result<f64, SimError> {
        let mm = &model.mats;
        let mut a_mean = mm.a_bar.clone();
        linalg::add_block(&mut a_mean, 0, 0, jbar, 1.0);
        let t = TransferT::new(&a_mean, &mm.c_bar, &mm.l_bar, &mm.a, &mm.c, &mm.l_plain);
        let tv = t.apply(self.vis.omega, &self.dir);
        Ok(visibility::phasor_peak(&tv, self.vis.omega) / self.peak)
    }
}

/// The standard error of the mean of `v` (sample standard deviation over `sqrt(n)`); `None`
/// for fewer than two values.
pub(super) fn standard_error(v: &[f64]) -> Option<f64> {
    (v.len() >= 2).then(|| crate::numerics::stats::mean_and_standard_error(v).1)
}
