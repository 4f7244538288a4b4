//! A small modelling layer over Clarabel for linear matrix inequalities: scalar variables,
//! affine symmetric matrix expressions, PSD and non-negativity constraints, a linear objective.
//!
//! Clarabel solves `min q'x  s.t.  s = b - A x,  s in K`. A constraint `F(x) >= 0` (PSD) with
//! `F(x) = F0 + sum_k x_k F_k` becomes one `PSDTriangleConeT(d)` block with `b = svec(F0)` and
//! column `k` of `A` equal to `-svec(F_k)`, where `svec` stacks the UPPER triangle column by
//! column, `(0,0), (0,1), (1,1), (0,2), (1,2), (2,2), ...`, off-diagonal entries times sqrt(2)
//! (so that `svec(X)'svec(Y) = trace(XY)`).

use super::settings::{Profile, SolverSettings};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use faer::Mat;
use serde::Serialize;

unsafe extern "C" {
    fn openblas_set_num_threads(n: std::ffi::c_int);
}

/// OpenBLAS's own threads only slow down the small dense kernels of these SDPs (benches/NOTES.md),
/// so they are switched off once per process.
fn single_threaded_blas() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    // SAFETY: a plain setter in the linked OpenBLAS, called once before any BLAS work of ours.
    ONCE.call_once(|| unsafe { openblas_set_num_threads(1) });
}

/// Index of entry `(i, j)`, `i <= j`, in the upper-triangle column-major stacking.
pub fn svec_index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// `svec` of a symmetric matrix (upper triangle, column by column, off-diagonals times sqrt 2).
pub fn svec(m: &Mat<f64>) -> Vec<f64> {
    let d = m.nrows();
    let mut v = vec![0.0; d * (d + 1) / 2];
    for j in 0..d {
        for i in 0..=j {
            let s = if i == j { 1.0 } else { std::f64::consts::SQRT_2 };
            v[svec_index(i, j)] = s * 0.5 * (m[(i, j)] + m[(j, i)]);
        }
    }
    v
}

/// Inverse of [`svec`].
pub fn smat(v: &[f64], d: usize) -> Mat<f64> {
    Mat::from_fn(d, d, |i, j| {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        let s = if a == b { 1.0 } else { std::f64::consts::FRAC_1_SQRT_2 };
        s * v[svec_index(a, b)]
    })
}

/// An affine symmetric matrix expression `F(x) = F0 + sum_k x_k F_k` of dimension `dim`,
/// stored entry by entry on the upper triangle (entry `(i, j)` is the value of both `F_ij` and
/// `F_ji`).
#[derive(Clone, Debug)]
pub struct AffineSym {
    dim: usize,
    constant: Vec<f64>,
    terms: Vec<Vec<(usize, f64)>>,
}

impl AffineSym {
    /// The zero expression.
    pub fn zeros(dim: usize) -> Self {
        let m = dim * (dim + 1) / 2;
        Self { dim, constant: vec![0.0; m], terms: vec![Vec::new(); m] }
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    fn idx(i: usize, j: usize) -> usize {
        if i <= j { svec_index(i, j) } else { svec_index(j, i) }
    }

    /// Adds `coef * x_var` to entry `(i, j)` (and so to `(j, i)`).
    pub fn add_var(&mut self, i: usize, j: usize, var: usize, coef: f64) {
        if coef != 0.0 {
            self.terms[Self::idx(i, j)].push((var, coef));
        }
    }

    /// Adds the constant `v` to entry `(i, j)` (and so to `(j, i)`).
    pub fn add_const(&mut self, i: usize, j: usize, v: f64) {
        self.constant[Self::idx(i, j)] += v;
    }

    /// `-F`.
    pub fn negated(mut self) -> Self {
        self.constant.iter_mut().for_each(|c| *c = -*c);
        self.terms.iter_mut().flatten().for_each(|(_, c)| *c = -*c);
        self
    }
}

/// A variable that is a symmetric `d x d` matrix, one scalar per upper-triangle entry.
#[derive(Clone, Debug)]
pub struct SymVar {
    d: usize,
    first: usize,
}

impl SymVar {
    /// The scalar variable holding entry `(i, j)` (either order).
    pub fn at(&self, i: usize, j: usize) -> usize {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        self.first + svec_index(a, b)
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// The matrix value in a solution `x`.
    pub fn value(&self, x: &[f64]) -> Mat<f64> {
        Mat::from_fn(self.d, self.d, |i, j| x[self.at(i, j)])
    }
}

/// A variable that is a general `r x c` matrix.
#[derive(Clone, Debug)]
pub struct MatVar {
    r: usize,
    c: usize,
    first: usize,
}

impl MatVar {
    /// The scalar variable holding entry `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> usize {
        self.first + i * self.c + j
    }

    /// The matrix value in a solution `x`.
    pub fn value(&self, x: &[f64]) -> Mat<f64> {
        Mat::from_fn(self.r, self.c, |i, j| x[self.at(i, j)])
    }
}

/// The problem being built.
#[derive(Default)]
pub struct SdpProblem {
    nvars: usize,
    objective: Vec<f64>,
    rows_b: Vec<f64>,
    triplets: (Vec<usize>, Vec<usize>, Vec<f64>),
    cones: Vec<SupportedConeT<f64>>,
    /// (row offset, dimension) of each PSD block, for reading the dual.
    psd_blocks: Vec<(usize, usize)>,
}

/// What Clarabel reported, kept as evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolverReport {
    /// Clarabel's status, as Clarabel names it (e.g. "Solved", "PrimalInfeasible").
    pub status: String,
    /// Iterations.
    pub iterations: u32,
    /// Primal objective.
    pub objective: f64,
    /// Primal residual.
    pub r_prim: f64,
    /// Dual residual.
    pub r_dual: f64,
    /// Solve time reported by Clarabel (s).
    pub solve_time: f64,
    /// Number of scalar variables.
    pub variables: usize,
    /// Number of constraint rows.
    pub rows: usize,
}

/// Clarabel's answer.
#[derive(Clone, Debug)]
pub struct SdpSolution {
    /// The raw status.
    pub status: SolverStatus,
    /// Primal point.
    pub x: Vec<f64>,
    /// Dual point (an infeasibility certificate when the status says so).
    pub z: Vec<f64>,
    /// The report.
    pub report: SolverReport,
}

/// The one place where Clarabel's statuses are read (as Clarabel's own `SolverStatus` methods
/// do): what each question about an answer accepts.
impl SdpSolution {
    /// Clarabel converged: solved or almost solved (the status alone).
    pub fn converged_status(&self) -> bool {
        matches!(self.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
    }

    /// Clarabel converged to a finite point.
    pub fn converged(&self) -> bool {
        self.converged_status() && self.finite()
    }

    /// Clarabel claims primal infeasibility (its dual is then a candidate certificate).
    pub fn claims_infeasible(&self) -> bool {
        matches!(self.status, SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible)
    }

    /// Clarabel stopped with a finite point worth checking: converged, or stopped early by an
    /// iteration or time limit, insufficient progress or a numerical error.
    pub fn has_point(&self) -> bool {
        matches!(
            self.status,
            SolverStatus::Solved
                | SolverStatus::AlmostSolved
                | SolverStatus::MaxIterations
                | SolverStatus::MaxTime
                | SolverStatus::InsufficientProgress
                | SolverStatus::NumericalError
        ) && self.finite()
    }

    /// A margin SDP's point to read `gamma` from: converged, or stopped by the iteration limit or
    /// insufficient progress (a numerical error or a time limit leaves no usable estimate).
    pub fn has_estimate(&self) -> bool {
        matches!(
            self.status,
            SolverStatus::Solved
                | SolverStatus::AlmostSolved
                | SolverStatus::InsufficientProgress
                | SolverStatus::MaxIterations
        ) && self.finite()
    }

    fn finite(&self) -> bool {
        self.x.iter().all(|v| v.is_finite())
    }
}

/// Smallest radius an infeasibility certificate must exclude to count (see
/// [`InfeasibilityCertificate`]).
pub const MIN_EXCLUDED_RADIUS: f64 = 1e4;

/// An independently checked certificate of primal infeasibility (Farkas): for `z` in the dual
/// cone, every feasible `x` has `0 <= z's = b'z - (A'z)'x <= b'z + ||A'z||_inf ||x||_1`. So with
/// `b'z < 0` no feasible `x` has `||x||_1 < radius = -b'z / ||A'z||_inf` (infinite when
/// `A'z = 0`). The solver's `z` is first projected onto the dual cone, so that membership is
/// exact and only `A'z = 0` is approximate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InfeasibilityCertificate {
    /// `b'z` after projection and normalisation `||z||_2 = 1` (negative for a certificate).
    pub b_dot_z: f64,
    /// `||A'z||_inf` after the same projection and normalisation.
    pub residual: f64,
    /// Smallest eigenvalue of the solver's dual PSD blocks before projection.
    pub min_dual_eigenvalue: f64,
    /// No feasible point has `||x||_1` below this.
    pub excluded_radius: f64,
    /// Whether `b'z < 0` and `excluded_radius >= MIN_EXCLUDED_RADIUS`.
    pub valid: bool,
}

impl SdpProblem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// A new scalar variable.
    pub fn scalar(&mut self) -> usize {
        self.nvars += 1;
        self.objective.push(0.0);
        self.nvars - 1
    }

    /// A new symmetric matrix variable.
    pub fn sym(&mut self, d: usize) -> SymVar {
        let first = self.nvars;
        for _ in 0..d * (d + 1) / 2 {
            self.scalar();
        }
        SymVar { d, first }
    }

    /// A new general matrix variable.
    pub fn mat(&mut self, r: usize, c: usize) -> MatVar {
        let first = self.nvars;
        for _ in 0..r * c {
            self.scalar();
        }
        MatVar { r, c, first }
    }

    /// Adds `coef * x_var` to the (minimised) objective.
    pub fn minimize_var(&mut self, var: usize, coef: f64) {
        self.objective[var] += coef;
    }

    /// Imposes `F(x) >= 0` (positive semidefinite).
    pub fn psd(&mut self, f: &AffineSym) {
        let row0 = self.rows_b.len();
        let d = f.dim;
        for j in 0..d {
            for i in 0..=j {
                let u = svec_index(i, j);
                let s = if i == j { 1.0 } else { std::f64::consts::SQRT_2 };
                self.rows_b.push(s * f.constant[u]);
                for &(var, coef) in &f.terms[u] {
                    self.triplets.0.push(row0 + u);
                    self.triplets.1.push(var);
                    self.triplets.2.push(-s * coef);
                }
            }
        }
        self.psd_blocks.push((row0, d));
        self.cones.push(SupportedConeT::PSDTriangleConeT(d));
    }

    /// Imposes `x_var >= lower`.
    pub fn at_least(&mut self, var: usize, lower: f64) {
        let row = self.rows_b.len();
        self.rows_b.push(-lower);
        self.triplets.0.push(row);
        self.triplets.1.push(var);
        self.triplets.2.push(-1.0);
        self.cones.push(SupportedConeT::NonnegativeConeT(1));
    }

    /// The slack `s = b - A x` (the stacked cone vectors) at a point `x`.
    pub fn slack(&self, x: &[f64]) -> Vec<f64> {
        let mut s = self.rows_b.clone();
        for ((&r, &c), &v) in self.triplets.0.iter().zip(&self.triplets.1).zip(&self.triplets.2) {
            s[r] -= v * x[c];
        }
        s
    }

    /// Whether the objective is identically zero (a pure feasibility problem).
    pub fn is_feasibility(&self) -> bool {
        self.objective.iter().all(|&c| c == 0.0)
    }

    /// Number of scalar variables.
    pub fn nvars(&self) -> usize {
        self.nvars
    }

    fn a_matrix(&self) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(
            self.rows_b.len(),
            self.nvars,
            self.triplets.0.clone(),
            self.triplets.1.clone(),
            self.triplets.2.clone(),
        )
    }

    /// Solves with Clarabel in the given accuracy profile ([`SolverSettings::clarabel`]: the
    /// settings follow from the profile, whether the problem has an objective, and its size).
    pub fn solve(&self, settings: &SolverSettings, profile: Profile) -> SdpSolution {
        single_threaded_blas();
        let max_psd_dim = settings.max_psd_dim;
        let settings = settings.clarabel(profile, self.is_feasibility(), self.nvars);
        let p = CscMatrix::zeros((self.nvars, self.nvars));
        let a = self.a_matrix();
        let report = |status: String, iterations, objective, r_prim, r_dual, solve_time| SolverReport {
            status,
            iterations,
            objective,
            r_prim,
            r_dual,
            solve_time,
            variables: self.nvars,
            rows: self.rows_b.len(),
        };
        if let Some(&(_, d)) = self.psd_blocks.iter().find(|&&(_, d)| d > max_psd_dim) {
            let why = format!(
                "not run: a {d} x {d} PSD block is above the SDP size limit {max_psd_dim} (lmi solver max_psd_dim)"
            );
            return SdpSolution {
                status: SolverStatus::Unsolved,
                x: vec![f64::NAN; self.nvars],
                z: Vec::new(),
                report: report(why, 0, f64::NAN, f64::NAN, f64::NAN, 0.0),
            };
        }
        match DefaultSolver::new(&p, &self.objective, &a, &self.rows_b, &self.cones, settings) {
            Ok(mut solver) => {
                solver.solve();
                let s = &solver.solution;
                SdpSolution {
                    status: s.status,
                    x: s.x.clone(),
                    z: s.z.clone(),
                    report: report(
                        format!("{:?}", s.status),
                        s.iterations,
                        s.obj_val,
                        s.r_prim,
                        s.r_dual,
                        s.solve_time,
                    ),
                }
            }
            Err(e) => SdpSolution {
                status: SolverStatus::NumericalError,
                x: vec![f64::NAN; self.nvars],
                z: Vec::new(),
                report: report(format!("setup failed: {e}"), 0, f64::NAN, f64::NAN, f64::NAN, 0.0),
            },
        }
    }

    /// Checks a claimed infeasibility certificate `z` independently of the solver.
    pub fn check_infeasibility(&self, z: &[f64]) -> InfeasibilityCertificate {
        let invalid = InfeasibilityCertificate {
            b_dot_z: f64::NAN,
            residual: f64::NAN,
            min_dual_eigenvalue: f64::NAN,
            excluded_radius: 0.0,
            valid: false,
        };
        if z.len() != self.rows_b.len() || z.iter().any(|v| !v.is_finite()) {
            return invalid;
        }
        // Project onto the dual cone (self-dual: PSD blocks clipped, non-negative parts clipped).
        let mut zp = z.to_vec();
        let mut min_eig = f64::INFINITY;
        let mut row = 0;
        for cone in &self.cones {
            match cone {
                SupportedConeT::PSDTriangleConeT(d) => {
                    let len = d * (d + 1) / 2;
                    let block = smat(&z[row..row + len], *d);
                    let Ok(eig) = block.self_adjoint_eigen(faer::Side::Lower) else { return invalid };
                    let (u, s) = (eig.U(), eig.S());
                    min_eig = min_eig.min((0..*d).map(|k| s[k]).fold(f64::INFINITY, f64::min));
                    let clipped =
                        Mat::from_fn(*d, *d, |i, j| (0..*d).map(|k| u[(i, k)] * s[k].max(0.0) * u[(j, k)]).sum());
                    zp[row..row + len].copy_from_slice(&svec(&clipped));
                    row += len;
                }
                SupportedConeT::NonnegativeConeT(k) => {
                    for v in &mut zp[row..row + k] {
                        min_eig = min_eig.min(*v);
                        *v = v.max(0.0);
                    }
                    row += k;
                }
                _ => unreachable!("only PSD and non-negative cones are built"),
            }
        }
        let norm = zp.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 0.0 {
            return InfeasibilityCertificate { min_dual_eigenvalue: min_eig, ..invalid };
        }
        zp.iter_mut().for_each(|v| *v /= norm);
        let b_dot_z: f64 = self.rows_b.iter().zip(&zp).map(|(b, z)| b * z).sum();
        let mut atz = vec![0.0; self.nvars];
        for ((&r, &c), &v) in self.triplets.0.iter().zip(&self.triplets.1).zip(&self.triplets.2) {
            atz[c] += v * zp[r];
        }
        let residual = atz.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let excluded_radius =
            if b_dot_z < 0.0 { if residual > 0.0 { -b_dot_z / residual } else { f64::INFINITY } } else { 0.0 };
        InfeasibilityCertificate {
            b_dot_z,
            residual,
            min_dual_eigenvalue: min_eig,
            excluded_radius,
            valid: b_dot_z < 0.0 && excluded_radius >= MIN_EXCLUDED_RADIUS,
        }
    }
}
