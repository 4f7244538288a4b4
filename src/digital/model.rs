//! The digital protocol's model (docs/method.md §12): the sensor's map `xi+ = A_h xi +
//! phi_h(xi)` (one integrator step of the mask in the observer's coordinates, expanded exactly),
//! the plant sampled with a zero-order hold, and the extended discrete system
//! `z+ = Abar_d z + Bbar_d u + G phi_h(xi)`, `ybar = Cbar z`.

use crate::design::Plant;
use crate::numerics::dense::Dense;
use crate::numerics::expm::{ExpmOverflow, zoh};
use crate::numerics::linalg::{block_diag, hcat, vcat};
use crate::numerics::ode::{Rk4Work, rk4_step};
use crate::poly::CompiledPolyMap;
use crate::poly::map::{Integrator, MapTooLarge, SplitMap, integrator_map};
use crate::system::{ExtendedSystem, MaskModel};
use faer::Mat;

/// Why the discrete model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The map's expansion is too large.
    #[error("the sensor's map: {0}")]
    Map(#[from] MapTooLarge),
    /// The plant's exponential overflowed.
    #[error("the sampled plant: {0}")]
    Sampling(#[from] ExpmOverflow),
}

/// The sampled extended system and the sensor's map.
#[derive(Clone, Debug)]
pub struct DiscreteModel {
    /// Sample period `h` (s).
    pub sample_time: f64,
    /// The integrator whose step is the map.
    pub integrator: Integrator,
    /// The map, split into `A_h` and `phi_h`.
    pub map: SplitMap,
    /// `Ad = exp(A h)`.
    pub a_d: Mat<f64>,
    /// `Bd = int_0^h exp(A s) ds B`.
    pub b_d: Mat<f64>,
    /// `Abar_d = diag(A_h, Ad)`, `Bbar_d = [0; Bd]`, `Cbar = [Lambda C]`.
    pub system: ExtendedSystem,
}

impl DiscreteModel {
    /// The model of `plant` and `mask` (observer coordinates) at period `h`, the map expanded
    /// with at most `terms` terms per component and stage.
    pub fn new(
        plant: &Plant,
        mask: &MaskModel,
        h: f64,
        integrator: Integrator,
        terms: usize,
    ) -> Result<Self, ModelError> {
        let map = integrator_map(mask.phi_linear.as_ref(), &mask.phi, h, integrator, terms)?;
        let (a_d, b_d) = zoh(plant.a.as_ref(), plant.b.as_ref(), h)?;
        let nxi = mask.nxi();
        let system = ExtendedSystem {
            a_bar: block_diag(map.a.as_ref(), a_d.as_ref()),
            b_bar: vcat(Mat::<f64>::zeros(nxi, plant.nu()).as_ref(), b_d.as_ref()),
            c_bar: hcat(mask.lambda.as_ref(), plant.c.as_ref()),
            nxi,
        };
        Ok(Self { sample_time: h, integrator, map, a_d, b_d, system })
    }
}

/// The sensor's step computed numerically, as its firmware does: one step of `integrator` on
/// `xi' = Phi xi + phi(xi)` (a second route to the expanded map, equal to it up to rounding),
/// or for a map mask `xi <- Phi xi + phi(xi)` itself.
pub struct SensorStep {
    phi_linear: Dense,
    phi: CompiledPolyMap,
    h: f64,
    integrator: Integrator,
    work: Rk4Work,
    /// Heun's and Euler's stages and Heun's predictor.
    k: [Vec<f64>; 3],
}

impl SensorStep {
    /// The step of `mask` at period `h`.
    pub fn new(mask: &MaskModel, h: f64, integrator: Integrator) -> Self {
        let n = mask.nxi();
        Self {
            phi_linear: Dense::from_mat(&mask.phi_linear),
            phi: CompiledPolyMap::new(&mask.phi),
            h,
            integrator,
            work: Rk4Work::new(n),
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        }
    }

    /// `Phi x + phi(x)`: each row summed from 0 with `j` ascending, then `phi`'s terms added
    /// in order (the generated C code's order).
    fn field(phi_linear: &Dense, phi: &CompiledPolyMap, x: &[f64], out: &mut [f64]) {
        phi_linear.mv(x, out);
        phi.eval_add(x, out);
    }

    /// `xi <- F_h(xi)`.
    pub fn step(&mut self, xi: &mut [f64]) {
        let (pl, phi, h) = (&self.phi_linear, &self.phi, self.h);
        match self.integrator {
            Integrator::Rk4 => rk4_step(|_, s, ds| Self::field(pl, phi, s, ds), 0.0, h, xi, &mut self.work),
            Integrator::Map => {
                Self::field(pl, phi, xi, &mut self.k[0]);
                xi.copy_from_slice(&self.k[0]);
            }
            Integrator::Euler => {
                Self::field(pl, phi, xi, &mut self.k[0]);
                xi.iter_mut().zip(&self.k[0]).for_each(|(x, k)| *x += h * k);
            }
            Integrator::Heun => {
                let [k1, k2, pred] = &mut self.k;
                Self::field(pl, phi, xi, k1);
                pred.iter_mut().zip(xi.iter().zip(k1.iter())).for_each(|(p, (x, k))| *p = x + h * k);
                Self::field(pl, phi, pred, k2);
                xi.iter_mut().zip(k1.iter().zip(k2.iter())).for_each(|(x, (a, b))| *x += 0.5 * h * (a + b));
            }
        }
    }
}
