//! The data of the simulated loops in the observer's (scaled) coordinates, as nalgebra
//! matrices for allocation-free matrix-vector products in the time loop.

use crate::design::Design;
use crate::poly::PolyMap;
use crate::system::{ExtendedSystem, MaskModel};
use faer::Mat;
use nalgebra::{DMatrix, DVectorView, DVectorViewMut};

/// `out = beta * out + m x` without allocating.
pub fn gemv(out: &mut [f64], m: &DMatrix<f64>, x: &[f64], beta: f64) {
    let mut o = DVectorViewMut::from_slice(out, m.nrows());
    o.gemv(1.0, m, &DVectorView::from_slice(x, m.ncols()), beta);
}

fn dm(m: &Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// Everything the time loop needs.
#[derive(Clone, Debug)]
pub struct SimModel {
    /// Plant `A`.
    pub a: DMatrix<f64>,
    /// Plant `B`.
    pub b: DMatrix<f64>,
    /// Plant `C`.
    pub c: DMatrix<f64>,
    /// Feedback `K` (u = -K xhat).
    pub k: DMatrix<f64>,
    /// Mask linear part (scaled).
    pub phi_linear: DMatrix<f64>,
    /// Mask polynomial part (scaled).
    pub phi: PolyMap,
    /// Mask output matrix (scaled, by mode).
    pub lambda: DMatrix<f64>,
    /// `Abar`.
    pub a_bar: DMatrix<f64>,
    /// `Bbar`.
    pub b_bar: DMatrix<f64>,
    /// `Cbar`.
    pub c_bar: DMatrix<f64>,
    /// The extended observer's gain `Lbar`.
    pub l_bar: DMatrix<f64>,
    /// The unprotected estimator's (and the eavesdropper's) gain.
    pub l_plain: DMatrix<f64>,
    /// Box the observer clips `xihat` to.
    pub sigma: Vec<f64>,
    /// Initial mask state (scaled).
    pub xi0: Vec<f64>,
    /// Initial plant state.
    pub x0: Vec<f64>,
}

impl SimModel {
    /// Builds the model from the design, the mask and system in the observer's coordinates,
    /// the box there, the extended gain and the unprotected gain.
    pub fn new(
        design: &Design,
        mask: &MaskModel,
        sys: &ExtendedSystem,
        sigma: &[f64],
        l_bar: &Mat<f64>,
        l_plain: &Mat<f64>,
    ) -> Self {
        let p = &design.plant;
        Self {
            a: dm(&p.a),
            b: dm(&p.b),
            c: dm(&p.c),
            k: dm(&p.k),
            phi_linear: dm(&mask.phi_linear),
            phi: mask.phi.clone(),
            lambda: dm(&mask.lambda),
            a_bar: dm(&sys.a_bar),
            b_bar: dm(&sys.b_bar),
            c_bar: dm(&sys.c_bar),
            l_bar: dm(l_bar),
            l_plain: dm(l_plain),
            sigma: sigma.to_vec(),
            xi0: mask.xi0.clone(),
            x0: p.x0.clone(),
        }
    }

    /// Plant states.
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
    /// Mask states.
    pub fn nxi(&self) -> usize {
        self.phi_linear.nrows()
    }
    /// Outputs.
    pub fn ny(&self) -> usize {
        self.c.nrows()
    }
    /// Inputs.
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }
    /// Extended dimension.
    pub fn n(&self) -> usize {
        self.nx() + self.nxi()
    }
}
