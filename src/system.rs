//! The mask model and the extended system `(Abar, Bbar, Cbar)` of docs/method.md §1, and the
//! summary `chaosmask validate` prints.

use crate::design::{Design, Mask, Plant};
use crate::numerics::linalg::{self, NoConvergence, block_diag, hcat};
use crate::numerics::pbh::{Detectability, PbhSettings, pbh_test};
use crate::poly::PolyMap;
use faer::{Mat, c64};
use serde::Serialize;

/// The mask `xi' = Phi xi + phi(xi)`, `d = Lambda xi` in the coordinates the observer uses.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskModel {
    /// Linear part `Phi`.
    pub phi_linear: Mat<f64>,
    /// Polynomial part `phi`.
    pub phi: PolyMap,
    /// Output matrix `Lambda`.
    pub lambda: Mat<f64>,
    /// Initial state.
    pub xi0: Vec<f64>,
}

impl MaskModel {
    /// The mask exactly as the design file writes it (unscaled).
    pub fn from_mask(mask: &Mask) -> Self {
        Self {
            phi_linear: mask.phi_linear.clone(),
            phi: mask.phi.clone(),
            lambda: mask.lambda.clone(),
            xi0: mask.xi0.clone(),
        }
    }

    /// Number of mask states.
    pub fn nxi(&self) -> usize {
        self.xi0.len()
    }

    /// Writes `Phi xi + phi(xi)` into `out`.
    pub fn vector_field(&self, xi: &[f64], out: &mut [f64]) {
        self.phi.eval_into(xi, out);
        for (i, o) in out.iter_mut().enumerate().take(self.nxi()) {
            *o += xi.iter().enumerate().map(|(k, x)| self.phi_linear[(i, k)] * x).sum::<f64>();
        }
    }
}

/// The extended system for `xbar = col(xi, x)`:
/// `Abar = diag(Phi, A)`, `Bbar = col(0, B)`, `Cbar = [Lambda C]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtendedSystem {
    /// `Abar` (n x n).
    pub a_bar: Mat<f64>,
    /// `Bbar` (n x nu).
    pub b_bar: Mat<f64>,
    /// `Cbar` (ny x n).
    pub c_bar: Mat<f64>,
    /// Number of mask states (the first block of `xbar`).
    pub nxi: usize,
}

impl ExtendedSystem {
    /// Assembles the extended system from a plant and a mask model.
    pub fn new(plant: &Plant, mask: &MaskModel) -> Self {
        let nxi = mask.nxi();
        let a_bar = block_diag(mask.phi_linear.as_ref(), plant.a.as_ref());
        let b_bar = linalg::vcat(Mat::<f64>::zeros(nxi, plant.nu()).as_ref(), plant.b.as_ref());
        let c_bar = hcat(mask.lambda.as_ref(), plant.c.as_ref());
        Self { a_bar, b_bar, c_bar, nxi }
    }

    /// Extended dimension n.
    pub fn n(&self) -> usize {
        self.a_bar.nrows()
    }

    /// Number of outputs.
    pub fn ny(&self) -> usize {
        self.c_bar.nrows()
    }
}

/// A complex number as `[re, im]` for JSON.
pub fn complex_pair(z: c64) -> [f64; 2] {
    [z.re, z.im]
}

/// What `chaosmask validate` reports about a design.
#[derive(Clone, Debug, Serialize)]
pub struct DesignSummary {
    /// Design name.
    pub name: String,
    /// Plant states.
    pub nx: usize,
    /// Plant inputs.
    pub nu: usize,
    /// Outputs.
    pub ny: usize,
    /// Mask states.
    pub nxi: usize,
    /// Eigenvalues of `A`, as `[re, im]`.
    pub eig_a: Vec<[f64; 2]>,
    /// Eigenvalues of `Phi`, as `[re, im]`.
    pub eig_phi: Vec<[f64; 2]>,
    /// Eigenvalues of `A - B K` (the state-feedback loop), when `K` is given.
    pub eig_a_bk: Option<Vec<[f64; 2]>>,
    /// Rank of the observability matrix of the unscaled `(Abar, Cbar)` (computed as the dimension
    /// of the observable subspace, [`linalg::observable_dimension`]).
    pub observability_rank: usize,
    /// Whether the unscaled `(Abar, Cbar)` is observable (rank = n).
    pub observable: bool,
    /// The PBH test of the unscaled `(Abar, Cbar)`: its unobservable modes.
    pub detectability: Detectability,
    /// The mask nonlinearity as parsed (canonical form).
    pub phi: Vec<String>,
    /// SHA-256 of the design file.
    pub sha256: String,
    /// The data files the design's matrices were read from (key path, path as written, SHA-256),
    /// in the order read; empty when every matrix is inline.
    pub data_files: Vec<crate::design::DataFile>,
}

/// Summarises a validated design (dimensions, spectra, observability of `(Abar, Cbar)`).
pub fn summarize(design: &Design) -> Result<DesignSummary, NoConvergence> {
    let plant = &design.plant;
    let sys = ExtendedSystem::new(plant, &MaskModel::from_mask(&design.mask));
    let pairs = |m: &Mat<f64>| -> Result<Vec<[f64; 2]>, NoConvergence> {
        Ok(linalg::eigenvalues(m.as_ref())?.into_iter().map(complex_pair).collect())
    };
    let eig_a_bk = if plant.nu() > 0 && linalg::max_abs(plant.k.as_ref()) > 0.0 {
        Some(pairs(&(&plant.a - &plant.b * &plant.k))?)
    } else {
        None
    };
    let rank = linalg::observable_dimension(sys.a_bar.as_ref(), sys.c_bar.as_ref());
    let detectability = pbh_test(sys.a_bar.as_ref(), sys.c_bar.as_ref(), rank == sys.n(), &PbhSettings::default())?;
    Ok(DesignSummary {
        name: design.name.clone(),
        nx: plant.nx(),
        nu: plant.nu(),
        ny: plant.ny(),
        nxi: design.mask.nxi(),
        eig_a: pairs(&plant.a)?,
        eig_phi: pairs(&design.mask.phi_linear)?,
        eig_a_bk,
        observability_rank: rank,
        observable: rank == sys.n(),
        detectability,
        phi: (0..design.mask.phi.dim()).map(|i| design.mask.phi.component_text(i, &design.mask.states)).collect(),
        sha256: design.source.sha256.clone(),
        data_files: design.source.data_files.clone(),
    })
}
