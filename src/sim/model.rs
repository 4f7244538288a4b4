//! The data of the simulated loops in the observer's (scaled) coordinates, compiled for the
//! time loop: small dense row-major matrices with allocation-free products, and the closed-loop
//! blocks precomputed once so each RK4 stage costs one block-diagonal product.

use crate::design::Design;
use crate::poly::{CompiledPolyMap, PolyMap};
use crate::system::{ExtendedSystem, MaskModel};
use faer::Mat;

/// A small dense matrix, column-major, with products written as column updates
/// (`out += a_j x_j`), which the compiler vectorises without reassociating sums.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Dense {
    /// From a faer matrix.
    pub fn from_mat(m: &Mat<f64>) -> Self {
        let (rows, cols) = (m.nrows(), m.ncols());
        let data = (0..cols).flat_map(|j| (0..rows).map(move |i| (i, j))).map(|(i, j)| m[(i, j)]).collect();
        Self { rows, cols, data }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[j * self.rows + i]
    }

    /// `out = M x`.
    #[inline]
    pub fn mv(&self, x: &[f64], out: &mut [f64]) {
        for o in &mut out[..self.rows] {
            *o = 0.0;
        }
        self.mv_add(x, out);
    }

    /// `out += M x`. Matrices of up to 16 rows use a kernel specialised to their row count,
    /// which keeps the column accumulator in registers and unrolls the row loop.
    #[inline]
    pub fn mv_add(&self, x: &[f64], out: &mut [f64]) {
        let (d, x) = (&self.data, &x[..self.cols]);
        match self.rows {
            0 => {}
            1 => kernel::<1>(d, x, out),
            2 => kernel::<2>(d, x, out),
            3 => kernel::<3>(d, x, out),
            4 => kernel::<4>(d, x, out),
            5 => kernel::<5>(d, x, out),
            6 => kernel::<6>(d, x, out),
            7 => kernel::<7>(d, x, out),
            8 => kernel::<8>(d, x, out),
            9 => kernel::<9>(d, x, out),
            10 => kernel::<10>(d, x, out),
            11 => kernel::<11>(d, x, out),
            12 => kernel::<12>(d, x, out),
            13 => kernel::<13>(d, x, out),
            14 => kernel::<14>(d, x, out),
            15 => kernel::<15>(d, x, out),
            16 => kernel::<16>(d, x, out),
            r => {
                let out = &mut out[..r];
                for (col, &xj) in d.chunks_exact(r).zip(x) {
                    for (o, a) in out.iter_mut().zip(col) {
                        *o += a * xj;
                    }
                }
            }
        }
    }
}

/// `out[..R] += M x` for a column-major `M` with `R` rows.
#[inline(always)]
fn kernel<const R: usize>(data: &[f64], x: &[f64], out: &mut [f64]) {
    let out: &mut [f64; R] = (&mut out[..R]).try_into().expect("R rows");
    let mut acc = *out;
    for (col, &xj) in data.chunks_exact(R).zip(x) {
        let col: &[f64; R] = col.try_into().expect("R rows");
        for i in 0..R {
            acc[i] += col[i] * xj;
        }
    }
    *out = acc;
}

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
    /// Box the observer clips `xihat` to.
    pub sigma: Vec<f64>,
    /// Initial mask state (scaled).
    pub xi0: Vec<f64>,
    /// Initial plant state.
    pub x0: Vec<f64>,
    /// The same matrices as faer matrices, for the linear analyses of the simulated loop.
    pub mats: ModelMats,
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
