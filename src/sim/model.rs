//! The data of the simulated loops in the observer's (scaled) coordinates, compiled for the
//! time loop: small dense matrices ([`crate::numerics::dense::Dense`]), and the closed-loop
//! blocks precomputed once so each RK4 stage costs one block-diagonal product.

use super::settings::SimulationSettings;
use crate::design::Design;
use crate::numerics::dense::Dense;
use crate::poly::{CompiledPolyMap, PolyMap};
use crate::system::{ExtendedSystem, MaskModel};
use faer::{Mat, c64};

/// Everything the time loop needs.
#[derive(Clone, Debug)]
pub struct SimModel {
    /// Plant `A`.
    pub a: Dense,
    /// Plant `B`.
    pub b: Dense,
    /// Plant `C`.
    pub c: Dense,
    /// Feedback `K` (u = -K xhat).
    pub k: Dense,
    /// Mask linear part (scaled).
    pub phi_linear: Dense,
    /// Mask polynomial part (scaled).
    pub phi: PolyMap,
    /// The same, flattened for the time loop.
    pub phi_compiled: CompiledPolyMap,
    /// Mask output matrix (scaled, by mode).
    pub lambda: Dense,
    /// `Bbar`.
    pub b_bar: Dense,
    /// `Cbar`.
    pub c_bar: Dense,
    /// The extended observer's gain `Lbar`.
    pub l_bar: Dense,
    /// The unprotected estimator's (and the eavesdropper's) gain.
    pub l_plain: Dense,
    /// `Abar - Lbar Cbar`.
    pub a_cl_bar: Dense,
    /// `A - L C`.
    pub a_cl: Dense,
    /// Box the observer clips `xihat` to (and the sensor's mask `xi`, when `saturate`).
    pub sigma: Vec<f64>,
    /// The certified Lipschitz bound of the mask's nonlinearity over `sigma`.
    pub ell: f64,
    /// The sensor's mask evaluates `phi` at `sat_sigma(xi)` (the design's `[mask] saturate`).
    pub saturate: bool,
    /// Initial mask state (scaled).
    pub xi0: Vec<f64>,
    /// Initial plant state.
    pub x0: Vec<f64>,
    /// The same matrices as faer matrices, for the linear analyses of the simulated loop.
    pub mats: ModelMats,
    /// Eigenvalues of `Abar - Lbar Cbar` (the observer poles, as the synthesis computed them).
    pub observer_poles: Vec<c64>,
    /// Whether the unprotected gain was designed by the toolkit (the design gave none).
    pub plain_gain_designed: bool,
    /// The design's simulator settings.
    pub settings: SimulationSettings,
}

/// `u = -K xhat_plant`.
#[inline]
pub fn commanded(m: &SimModel, xhat_plant: &[f64], u: &mut [f64]) {
    m.k.mv(xhat_plant, u);
    u.iter_mut().for_each(|v| *v = -*v);
}

/// The gains the simulated loops run with.
#[derive(Clone, Copy, Debug)]
pub struct LoopGains<'a> {
    /// The extended observer's gain `Lbar` (n x ny).
    pub observer: &'a Mat<f64>,
    /// Its poles, eigenvalues of `Abar - Lbar Cbar`.
    pub observer_poles: &'a [c64],
    /// The unprotected estimator's (and the eavesdropper's) gain `L` (nx x ny).
    pub plain: &'a Mat<f64>,
    /// Whether `plain` was designed by the toolkit (the design gave none).
    pub plain_designed: bool,
}

/// The model's matrices in faer form.
#[derive(Clone, Debug)]
pub struct ModelMats {
    /// `A`.
    pub a: Mat<f64>,
    /// `B`.
    pub b: Mat<f64>,
    /// `C`.
    pub c: Mat<f64>,
    /// `K`.
    pub k: Mat<f64>,
    /// `Abar`.
    pub a_bar: Mat<f64>,
    /// `Bbar`.
    pub b_bar: Mat<f64>,
    /// `Cbar`.
    pub c_bar: Mat<f64>,
    /// `Lbar`.
    pub l_bar: Mat<f64>,
    /// `L`.
    pub l_plain: Mat<f64>,
}

impl SimModel {
    /// Builds the model from the design, the mask and system in the observer's coordinates,
    /// the box there with the Lipschitz bound `ell` over it, and the gains.
    pub fn new(
        design: &Design,
        mask: &MaskModel,
        sys: &ExtendedSystem,
        (sigma, ell): (&[f64], f64),
        gains: LoopGains<'_>,
    ) -> Self {
        let (l_bar, l_plain) = (gains.observer, gains.plain);
        let p = &design.plant;
        let a_cl_bar = &sys.a_bar - l_bar * &sys.c_bar;
        let a_cl = &p.a - l_plain * &p.c;
        Self {
            a: Dense::from_mat(&p.a),
            b: Dense::from_mat(&p.b),
            c: Dense::from_mat(&p.c),
            k: Dense::from_mat(&p.k),
            phi_linear: Dense::from_mat(&mask.phi_linear),
            phi: mask.phi.clone(),
            phi_compiled: CompiledPolyMap::new(&mask.phi),
            lambda: Dense::from_mat(&mask.lambda),
            b_bar: Dense::from_mat(&sys.b_bar),
            c_bar: Dense::from_mat(&sys.c_bar),
            l_bar: Dense::from_mat(l_bar),
            l_plain: Dense::from_mat(l_plain),
            a_cl_bar: Dense::from_mat(&a_cl_bar),
            a_cl: Dense::from_mat(&a_cl),
            sigma: sigma.to_vec(),
            ell,
            saturate: design.mask.saturate,
            xi0: mask.xi0.clone(),
            x0: p.x0.clone(),
            mats: ModelMats {
                a: p.a.clone(),
                b: p.b.clone(),
                c: p.c.clone(),
                k: p.k.clone(),
                a_bar: sys.a_bar.clone(),
                b_bar: sys.b_bar.clone(),
                c_bar: sys.c_bar.clone(),
                l_bar: l_bar.clone(),
                l_plain: l_plain.clone(),
            },
            observer_poles: gains.observer_poles.to_vec(),
            plain_gain_designed: gains.plain_designed,
            settings: design.simulation.clone(),
        }
    }

    /// Plant states.
    pub fn nx(&self) -> usize {
        self.a.rows()
    }
    /// Mask states.
    pub fn nxi(&self) -> usize {
        self.phi_linear.rows()
    }
    /// Outputs.
    pub fn ny(&self) -> usize {
        self.c.rows()
    }
    /// Inputs.
    pub fn nu(&self) -> usize {
        self.b.cols()
    }
    /// Extended dimension.
    pub fn n(&self) -> usize {
        self.nx() + self.nxi()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
        (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)] * x[j]).sum()).collect()
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p - q).abs() <= 1e-13 * (1.0 + q.abs()))
    }

    #[test]
    fn products_match_the_definition_for_specialised_and_generic_sizes() {
        // Row counts on both sides of the 16-row specialisation, square and not.
        for (r, c) in [(1, 1), (3, 3), (7, 7), (4, 3), (2, 7), (16, 16), (17, 17), (20, 5), (25, 25)] {
            let m = Mat::from_fn(r, c, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.25 * j as f64);
            let x: Vec<f64> = (0..c).map(|j| 0.5 - 0.3 * j as f64).collect();
            let d = Dense::from_mat(&m);
            let want = reference(&m, &x);
            let mut out = vec![f64::NAN; r];
            d.mv(&x, &mut out);
            assert!(close(&out, &want), "mv {r}x{c}");
            let mut acc: Vec<f64> = (0..r).map(|i| i as f64).collect();
            d.mv_add(&x, &mut acc);
            let shifted: Vec<f64> = want.iter().enumerate().map(|(i, w)| w + i as f64).collect();
            assert!(close(&acc, &shifted), "mv_add {r}x{c}");
            let offset: Vec<f64> = (0..r).map(|i| 2.0 - i as f64).collect();
            d.mv_offset(&x, &offset, &mut out);
            let with_offset: Vec<f64> = want.iter().zip(&offset).map(|(w, o)| w + o).collect();
            assert!(close(&out, &with_offset), "mv_offset {r}x{c}");
            if r == c {
                let mut y = x.clone();
                let mut scratch = vec![0.0; r];
                d.mv_in_place(&mut y, &mut scratch);
                assert!(close(&y, &want), "mv_in_place {r}x{c}");
            }
        }
    }
}
