//! The observer LMI of docs/method.md §2 in both forms, as data and as a Clarabel problem.
//!
//! With `At = Abar + alpha I` (decay rate alpha), selection matrices `E_out` (n x r) and `E_in`
//! (n x c), and `gamma = ell^-2`, the LMI in `P` (n x n, symmetric) and `N` (n x ny) is
//!
//! ```text
//!   M(P, N, gamma) = [ P At + At' P - N Cbar - Cbar' N' + E_in E_in'   P E_out  ]  <= -eps I,
//!                    [ E_out' P                                      -gamma I ]
//!   P >= eps I.
//! ```
//!
//! The paper's form (Proposition 1) has `E_out = I_n`, `E_in = [I_nxi; 0]`; the structured form
//! keeps only the mask rows where `phi_i` is not zero (`E_out`) and the coordinates that occur in
//! `phi` (`E_in`). For a given gain `L` the same LMI in `P` alone uses `At - L Cbar` and no `N`.
//!
//! The digital protocol's LMI (docs/method.md §12) is the same data in discrete time, written
//! in the delta operator so that it stays well conditioned as the sample period `h` shrinks
//! (the plain Schur form subtracts `P` from `A' P A`, two numbers of size `||P||` whose
//! difference is of size `h ||P||`). With `At = (Abar_d / rho - I) / h`, `Ct = Cbar / (rho h)`,
//! `s = 1 / rho`, `gamma = (ell_h / h)^-2` and `N = P L`,
//!
//! ```text
//!   [ P At + At' P - N Ct - Ct' N' + E_in E_in'   s P E_out      sqrt(h) (P At - N Ct)' ]
//!   [ s E_out' P                                 -gamma I        sqrt(h) s E_out' P      ]  <= -eps I,
//!   [ sqrt(h) (P At - N Ct)                       sqrt(h) s P E_out   -P                  ]
//! ```
//!
//! exactly the discrete S-procedure `(Acl e + w)' P (Acl e + w) - rho^2 e' P e + ... < 0`
//! divided by `h` (with `w = h v`); as `h -> 0` it is the continuous LMI. The paper-like form
//! has `E_out = E_in = [I_nxi; 0]`, the structured form the rows and inputs of `phi_h`.

use super::sdp::{AffineSym, MatVar, SdpProblem, SymVar};
use crate::lmi::settings::LmiForm;
use crate::numerics::hinf::{HinfNorm, hinf_norm};
use crate::numerics::linalg::NoConvergence;
use crate::poly::PolyMap;
use crate::system::ExtendedSystem;
use faer::{Mat, MatRef};

/// Continuous or discrete time.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Time {
    /// `e' = (Abar - L Cbar) e + ...`: the continuous protocol.
    Continuous,
    /// `e+ = (Abar_d - L Cbar) e + ...` with the error's spectral radius at most `rho` (<= 1),
    /// in the delta operator at sample period `h`; `ell` is then `ell_h / h`.
    Discrete {
        /// The bound on the spectral radius built into `a_tilde` and `c_bar`.
        rho: f64,
        /// The sample period (s).
        h: f64,
    },
}

/// The data of one observer LMI.
#[derive(Clone, Debug, PartialEq)]
pub struct ObserverLmi {
    /// Which form.
    pub form: LmiForm,
    /// Continuous or discrete time.
    pub time: Time,
    /// `At = Abar + alpha I` (or `Abar + alpha I - L Cbar` for a given gain).
    pub a_tilde: Mat<f64>,
    /// `Cbar` (absent, i.e. 0 x n, for a given gain).
    pub c_bar: Mat<f64>,
    /// Indices of the columns of `E_out` in `0..n`.
    pub e_out: Vec<usize>,
    /// Indices of the columns of `E_in` in `0..n`.
    pub e_in: Vec<usize>,
    /// Decay rate alpha built into `a_tilde`.
    pub decay_rate: f64,
    /// Strictness margin.
    pub eps: f64,
}

/// The variables of an assembled problem.
#[derive(Clone, Debug)]
pub struct LmiVars {
    /// `P`.
    pub p: SymVar,
    /// `N` (absent for a given gain).
    pub n: Option<MatVar>,
    /// `gamma`, when it is a variable.
    pub gamma: Option<usize>,
}

/// How `gamma = ell^-2` enters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gamma {
    /// A fixed value.
    Fixed(f64),
    /// A decision variable.
    Variable,
}

impl ObserverLmi {
    /// The LMI for synthesising a gain for `sys` with mask nonlinearity `phi` (in the same
    /// coordinates).
    pub fn new(sys: &ExtendedSystem, phi: &PolyMap, form: LmiForm, decay_rate: f64, eps: f64) -> Self {
        let n = sys.n();
        let (e_out, e_in) = match form {
            LmiForm::Paper => ((0..n).collect(), (0..sys.nxi).collect()),
            LmiForm::Structured => (phi.active_rows(), phi.active_inputs()),
        };
        let a_tilde = Mat::from_fn(n, n, |i, j| sys.a_bar[(i, j)] + if i == j { decay_rate } else { 0.0 });
        Self { form, time: Time::Continuous, a_tilde, c_bar: sys.c_bar.clone(), e_out, e_in, decay_rate, eps }
    }

    /// The discrete-time LMI (delta form) for the sampled extended system `sys` (its `a_bar`
    /// is `Abar_d`) at period `h` with the map's nonlinear part `phi_d`, the error's spectral
    /// radius at most `rho`. Its `ell` is `ell_h / h`.
    pub fn discrete(sys: &ExtendedSystem, phi_d: &PolyMap, form: LmiForm, (rho, h): (f64, f64), eps: f64) -> Self {
        let (e_out, e_in) = match form {
            LmiForm::Paper => ((0..sys.nxi).collect(), (0..sys.nxi).collect()),
            LmiForm::Structured => (phi_d.active_rows(), phi_d.active_inputs()),
        };
        let n = sys.n();
        let a_tilde = Mat::from_fn(n, n, |i, j| (sys.a_bar[(i, j)] / rho - f64::from(u8::from(i == j))) / h);
        Self {
            form,
            time: Time::Discrete { rho, h },
            a_tilde,
            c_bar: &sys.c_bar * (1.0 / (rho * h)),
            e_out,
            e_in,
            decay_rate: 0.0,
            eps,
        }
    }

    /// The factor `s` on the `E_out` blocks: `1 / rho` in discrete time, 1 in continuous.
    pub fn out_scale(&self) -> f64 {
        match self.time {
            Time::Continuous => 1.0,
            Time::Discrete { rho, .. } => 1.0 / rho,
        }
    }

    /// `sqrt(h)` on the delta form's last block row (0 in continuous time).
    pub fn delta_weight(&self) -> f64 {
        match self.time {
            Time::Continuous => 0.0,
            Time::Discrete { h, .. } => h.sqrt(),
        }
    }

    /// Whether this is the discrete-time LMI.
    pub fn is_discrete(&self) -> bool {
        matches!(self.time, Time::Discrete { .. })
    }

    /// The LMI in `P` alone that certifies the given gain `l` (n x ny).
    pub fn for_gain(&self, l: &Mat<f64>) -> Self {
        let a_cl = &self.a_tilde - l * &self.c_bar;
        let n = a_cl.nrows();
        Self { a_tilde: a_cl, c_bar: Mat::zeros(0, n), ..self.clone() }
    }

    /// Extended dimension n.
    pub fn n(&self) -> usize {
        self.a_tilde.nrows()
    }

    /// Dimension of the LMI's main block: `n + r` in continuous time (`2n` in the paper's
    /// form), `2n + r` in discrete time (the delta form's extra block row).
    pub fn dim(&self) -> usize {
        self.n() + self.r() + if self.is_discrete() { self.n() } else { 0 }
    }

    /// The bounded-real norm of the closed loop `a_cl` (this LMI's `At - L Ct`) in this LMI's
    /// structure and units, bracketed to `rel_tol`: a closed loop tolerates any `ell < 1 / upper`
    /// (bounded-real lemma). In continuous time `||E_in' (sI - a_cl)^-1 E_out||_inf`; in
    /// discrete time the norm on the unit circle of the plain closed loop `Abar_d - L Cbar =
    /// rho (I + h a_cl)` (see [`Self::bounded_real_norm_discrete`]) times `h`, so that `ell` is
    /// in the delta form's units `ell_h / h` as everywhere else in the LMI; `stable` is then
    /// the closed loop's spectral radius below `rho`.
    pub fn bounded_real_norm(&self, a_cl: MatRef<'_, f64>, rel_tol: f64) -> Result<HinfNorm, NoConvergence> {
        let n = self.n();
        if let Time::Discrete { rho, h } = self.time {
            let plain = Mat::from_fn(n, n, |i, j| rho * (h * a_cl[(i, j)] + f64::from(u8::from(i == j))));
            let d = self.bounded_real_norm_discrete(plain.as_ref(), rel_tol)?;
            return Ok(HinfNorm { lower: h * d.lower, upper: h * d.upper, ..d });
        }
        let e_out = Mat::from_fn(n, self.r(), |i, q| f64::from(u8::from(self.e_out[q] == i)));
        let e_in_t = Mat::from_fn(self.e_in.len(), n, |q, i| f64::from(u8::from(self.e_in[q] == i)));
        hinf_norm(a_cl, e_out.as_ref(), e_in_t.as_ref(), rel_tol)
    }

    /// The closed loop of this LMI's `At - L Ct` in the protocol's own terms: `Abar - L Cbar`
    /// in continuous time, `Abar_d - L Cbar = rho (I + h a_cl)` in discrete time (without the
    /// decay rate, which the continuous `At` holds).
    pub fn plain_closed_loop(&self, a_cl: MatRef<'_, f64>) -> Mat<f64> {
        let n = self.n();
        match self.time {
            Time::Continuous => Mat::from_fn(n, n, |i, j| a_cl[(i, j)] - if i == j { self.decay_rate } else { 0.0 }),
            Time::Discrete { rho, h } => {
                Mat::from_fn(n, n, |i, j| rho * (h * a_cl[(i, j)] + f64::from(u8::from(i == j))))
            }
        }
    }

    /// The discrete bounded-real norm `||E_in' (z I - a_cl_d / rho)^-1 E_out / rho||` on the unit
    /// circle for the plain closed loop `a_cl_d = Abar_d - L Cbar` (not the delta form): with
    /// `e_k = rho^k et_k` the error tolerates any `ell_h < 1 / upper` with decay `rho` per sample
    /// (`rho = 1` for a continuous LMI).
    pub fn bounded_real_norm_discrete(&self, a_cl_d: MatRef<'_, f64>, rel_tol: f64) -> Result<HinfNorm, NoConvergence> {
        let rho = match self.time {
            Time::Discrete { rho, .. } => rho,
            Time::Continuous => 1.0,
        };
        let n = self.n();
        let a = Mat::from_fn(n, n, |i, j| a_cl_d[(i, j)] / rho);
        let e_out = Mat::from_fn(n, self.r(), |i, q| f64::from(u8::from(self.e_out[q] == i)) / rho);
        let e_in_t = Mat::from_fn(self.e_in.len(), n, |q, i| f64::from(u8::from(self.e_in[q] == i)));
        crate::numerics::hinf::hinf_norm_discrete(a.as_ref(), e_out.as_ref(), e_in_t.as_ref(), rel_tol)
    }

    /// Number of outputs (0 for a given gain).
    pub fn ny(&self) -> usize {
        self.c_bar.nrows()
    }

    /// Number of rows of `E_out` in use (the size of the gamma block).
    pub fn r(&self) -> usize {
        self.e_out.len()
    }

    /// Whether `N` is a decision variable (false for a given gain).
    pub fn has_gain_variable(&self) -> bool {
        self.ny() > 0
    }

    /// Adds `P`, `N` (when synthesising) and `gamma` (when variable) to `prob`, imposes
    /// `M <= -eps I` and `P >= eps I`, and returns the variables.
    pub fn add_to(&self, prob: &mut SdpProblem, gamma: Gamma) -> LmiVars {
        let n = self.n();
        let ny = self.ny();
        let p = prob.sym(n);
        let nv = self.has_gain_variable().then(|| prob.mat(n, ny));
        let gv = match gamma {
            Gamma::Variable => Some(prob.scalar()),
            Gamma::Fixed(_) => None,
        };
        let m = self.lmi_matrix(&p, nv.as_ref(), gamma, gv);
        // -M - eps I >= 0
        let mut f = m.negated();
        for i in 0..self.dim() {
            f.add_const(i, i, -self.eps);
        }
        prob.psd(&f);
        prob.psd(&p_minus(&p, self.eps, None));
        LmiVars { p, n: nv, gamma: gv }
    }

    /// `M(P, N, gamma)` as an expression: the continuous blocks, and in discrete time the
    /// delta form's last block row and column besides (upper triangle: that row's blocks enter
    /// transposed, at rows `j < n + r`, columns `n + r + i`).
    fn lmi_matrix(&self, p: &SymVar, nv: Option<&MatVar>, gamma: Gamma, gv: Option<usize>) -> AffineSym {
        let (n, ny) = (self.n(), self.ny());
        let a = &self.a_tilde;
        let c = &self.c_bar;
        let s = self.out_scale();
        let mut m = AffineSym::zeros(self.dim());
        for j in 0..n {
            for i in 0..=j {
                // (P At)_ij + (P At)_ji
                for k in 0..n {
                    m.add_var(i, j, p.at(i, k), a[(k, j)]);
                    m.add_var(i, j, p.at(j, k), a[(k, i)]);
                }
                // -(N C)_ij - (N C)_ji
                if let Some(nv) = nv {
                    for l in 0..ny {
                        m.add_var(i, j, nv.at(i, l), -c[(l, j)]);
                        m.add_var(i, j, nv.at(j, l), -c[(l, i)]);
                    }
                }
            }
        }
        for &k in &self.e_in {
            m.add_const(k, k, 1.0);
        }
        for (q, &k) in self.e_out.iter().enumerate() {
            for i in 0..n {
                m.add_var(i, n + q, p.at(i, k), s);
            }
            match (gamma, gv) {
                (Gamma::Fixed(g), _) => m.add_const(n + q, n + q, -g),
                (Gamma::Variable, Some(v)) => m.add_var(n + q, n + q, v, -1.0),
                (Gamma::Variable, None) => unreachable!(),
            }
        }
        if self.is_discrete() {
            self.add_delta_blocks(&mut m, p, nv);
        }
        m
    }

    /// The delta form's last block row `[sqrt(h) (P At - N Ct), sqrt(h) s P E_out, -P]`.
    fn add_delta_blocks(&self, m: &mut AffineSym, p: &SymVar, nv: Option<&MatVar>) {
        let (n, ny, r) = (self.n(), self.ny(), self.r());
        let (a, c, s, w) = (&self.a_tilde, &self.c_bar, self.out_scale(), self.delta_weight());
        let low = n + r;
        for j in 0..n {
            for i in 0..=j {
                m.add_var(low + i, low + j, p.at(i, j), -1.0);
            }
        }
        for i in 0..n {
            for j in 0..n {
                // w (P At - N Ct)_ij at (j, low + i).
                for k in 0..n {
                    m.add_var(j, low + i, p.at(i, k), w * a[(k, j)]);
                }
                if let Some(nv) = nv {
                    for l in 0..ny {
                        m.add_var(j, low + i, nv.at(i, l), -w * c[(l, j)]);
                    }
                }
            }
            for (q, &k) in self.e_out.iter().enumerate() {
                m.add_var(n + q, low + i, p.at(i, k), w * s);
            }
        }
    }

    /// The LMI matrix `M(P, N, gamma)` assembled numerically from values, by a route
    /// independent of [`ObserverLmi::add_to`] (dense products).
    pub fn assemble(&self, p: &Mat<f64>, n_mat: Option<&Mat<f64>>, gamma: f64) -> Mat<f64> {
        let n = self.n();
        let r = self.r();
        let pa = p * &self.a_tilde;
        let mut x = &pa + pa.transpose();
        let mut off = pa.clone();
        if let Some(nm) = n_mat {
            let nc = nm * &self.c_bar;
            x = &x - &nc - nc.transpose();
            off = &off - &nc;
        }
        for &k in &self.e_in {
            x[(k, k)] += 1.0;
        }
        let (s, w) = (self.out_scale(), self.delta_weight());
        let low = n + r;
        let mut m = Mat::zeros(self.dim(), self.dim());
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = x[(i, j)];
            }
            for (q, &k) in self.e_out.iter().enumerate() {
                m[(i, n + q)] = s * p[(i, k)];
                m[(n + q, i)] = s * p[(i, k)];
            }
        }
        for q in 0..r {
            m[(n + q, n + q)] = -gamma;
        }
        if self.is_discrete() {
            // The last block row [w (P At - N Ct), w s P E_out, -P] and its transpose.
            for i in 0..n {
                for j in 0..n {
                    m[(low + i, j)] = w * off[(i, j)];
                    m[(j, low + i)] = w * off[(i, j)];
                    m[(low + i, low + j)] = -p[(i, j)];
                }
                for (q, &k) in self.e_out.iter().enumerate() {
                    m[(low + i, n + q)] = w * s * p[(i, k)];
                    m[(n + q, low + i)] = w * s * p[(i, k)];
                }
            }
        }
        m
    }
}

/// `P - (eps + mu) I` as an expression (`mu` a variable when given).
pub fn p_minus(p: &SymVar, eps: f64, mu: Option<usize>) -> AffineSym {
    let n = p.dim();
    let mut f = AffineSym::zeros(n);
    for j in 0..n {
        for i in 0..=j {
            f.add_var(i, j, p.at(i, j), 1.0);
        }
        f.add_const(j, j, -eps);
        if let Some(mu) = mu {
            f.add_var(j, j, mu, -1.0);
        }
    }
    f
}

/// `[[t I_ny, N'], [N, t I_n]] >= 0`, i.e. `||N||_2 <= t`.
pub fn norm_bound(n_var: &MatVar, n: usize, ny: usize, t: usize) -> AffineSym {
    let mut f = AffineSym::zeros(ny + n);
    for a in 0..ny {
        f.add_var(a, a, t, 1.0);
    }
    for i in 0..n {
        f.add_var(ny + i, ny + i, t, 1.0);
        for a in 0..ny {
            f.add_var(a, ny + i, n_var.at(i, a), 1.0);
        }
    }
    f
}
