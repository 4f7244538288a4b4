//! The margin SDP with `N` eliminated by the projection lemma (Gahinet & Apkarian, 1994).
//!
//! With `W` an orthonormal basis of `ker Cbar` and `U = diag(W, I_r)`, some `N` gives
//! `M(P, N, gamma) + delta I < 0` if and only if `U' (M(P, 0, gamma) + delta I) U < 0`: the
//! `N C + C' N'` term spans exactly the directions that `U` removes. The SDP in `P` and `gamma`
//! alone has no `N` variable and an `(n - ny + r)`-square cone instead of an `(n + r)`-square
//! one (the paper's form on the reference design: 29 variables and a 12 x 12 cone instead of 43
//! and 14 x 14). Its answer is `P`; the certificate's `N` is built from `P` in closed form
//! ([`ProjectedLmi::multiplier_for`]) and the pair is checked by the same independent [`verify`].
//! At the eps floor `P` first has its output coupling scaled down
//! ([`ProjectedLmi::with_output_coupling_scaled`]), and failing that the full form is solved at
//! the floor. These certificates satisfy the strict LMI (`M < 0`, `P > 0`), not necessarily
//! the SDP's `M <= -eps I`, `P >= eps I`.

use super::candidate::{Candidate, CertificateOrigin, RouteRun, sdp_evidence};
use super::minimize::rescaled_min;
use crate::lmi::certificate::{Check, Verified, verify};
use crate::lmi::feasibility::sdp;
use crate::lmi::observer_lmi::{ObserverLmi, p_minus};
use crate::lmi::sdp::{AffineSym, SdpProblem, SymVar};
use crate::lmi::settings::{LmiSettings, ProjectedSettings};
use crate::numerics::linalg::{NoConvergence, RowSpaceSplit, row_space_split, sym_eigenvalues};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// The observer LMI with `N` eliminated: the LMI's data and the split of `R^n` by `Cbar`.
#[derive(Clone, Debug)]
pub struct ProjectedLmi<'a> {
    lmi: &'a ObserverLmi,
    split: RowSpaceSplit,
}

impl<'a> ProjectedLmi<'a> {
    /// The projected form of `lmi`, or `None` when it has no gain variable, `Cbar` is
    /// rank-deficient, or `Cbar` has no kernel (nothing to project on).
    pub fn new(lmi: &'a ObserverLmi) -> Result<Option<Self>, NoConvergence> {
        if !lmi.has_gain_variable() || lmi.ny() >= lmi.n() {
            return Ok(None);
        }
        Ok(row_space_split(lmi.c_bar.as_ref())?.map(|split| Self { lmi, split }))
    }

    /// The LMI this projects.
    pub fn lmi(&self) -> &'a ObserverLmi {
        self.lmi
    }

    /// The split of `R^n` by `Cbar` (its SVD), whose `V` holds the kernel basis `W`.
    pub fn split(&self) -> &RowSpaceSplit {
        &self.split
    }

    /// Adds `P` and a variable `gamma` to `prob` and imposes `U' M(P, 0, gamma) U <= -eps I`
    /// and `P >= eps I`; returns `P` and the index of `gamma`.
    pub fn add_to(&self, prob: &mut SdpProblem) -> (SymVar, usize) {
        let lmi = self.lmi;
        let n = lmi.n();
        let w = self.split.kernel();
        let q = w.ncols();
        let aw = &lmi.a_tilde * w;
        let p = prob.sym(n);
        let gamma = prob.scalar();
        let mut m = AffineSym::zeros(q + lmi.r());
        for j in 0..q {
            for i in 0..=j {
                // (W' P At W)_ij + (W' P At W)_ji = sum_kl P_kl (W_ki (At W)_lj + W_kj (At W)_li)
                for k in 0..n {
                    for l in 0..n {
                        let c = w[(k, i)] * aw[(l, j)] + w[(k, j)] * aw[(l, i)];
                        if c != 0.0 {
                            m.add_var(i, j, p.at(k, l), c);
                        }
                    }
                }
                let e_in: f64 = lmi.e_in.iter().map(|&k| w[(k, i)] * w[(k, j)]).sum();
                m.add_const(i, j, e_in);
            }
        }
        for (col, &k) in lmi.e_out.iter().enumerate() {
            // (W' P E_out)_i,col = sum_l W_li P_lk
            for i in 0..q {
                for l in 0..n {
                    if w[(l, i)] != 0.0 {
                        m.add_var(i, q + col, p.at(l, k), w[(l, i)]);
                    }
                }
            }
            m.add_var(q + col, q + col, gamma, -1.0);
        }
        let mut f = m.negated();
        for i in 0..q + lmi.r() {
            f.add_const(i, i, -lmi.eps);
        }
        prob.psd(&f);
        prob.psd(&p_minus(&p, lmi.eps, None));
        (p, gamma)
    }

    /// `P E_out` (n x r): the columns of `P` that the gamma block couples to.
    fn output_coupling(&self, p: &Mat<f64>) -> Mat<f64> {
        let lmi = self.lmi;
        Mat::from_fn(lmi.n(), lmi.r(), |i, col| p[(i, lmi.e_out[col])])
    }

    /// `X(P) + delta I = P At + At' P + E_in E_in' + delta I` (without the `N` term).
    fn x_plus(&self, p: &Mat<f64>, delta: f64) -> Mat<f64> {
        let pa = p * &self.lmi.a_tilde;
        let mut x = &pa + pa.transpose();
        for &k in &self.lmi.e_in {
            x[(k, k)] += 1.0;
        }
        for i in 0..x.nrows() {
            x[(i, i)] += delta;
        }
        x
    }

    /// The `N` that makes `M(P, N, gamma) <= -delta I` whenever the kernel block
    /// `W' Y W` of `Y = X(P) + delta I + P E_out E_out' P / (gamma - delta)` is negative
    /// semidefinite (`gamma > delta`). In the basis `V = [V1 W]`, with `Cbar = U S V1'`,
    /// `N = V [K1; K2] S^-1 U'` where `K1 = (V1' Y V1 + delta I) / 2` and `K2 = W' Y V1` turn
    /// the Schur complement `Y - N Cbar - Cbar' N'` into `diag(-delta I, W' Y W)`.
    pub fn multiplier_for(&self, p: &Mat<f64>, gamma: f64, delta: f64) -> Mat<f64> {
        debug_assert!(gamma > delta, "gamma {gamma} must exceed delta {delta}");
        let lmi = self.lmi;
        let (n, ny) = (lmi.n(), lmi.ny());
        let mut y = self.x_plus(p, delta);
        let pe = self.output_coupling(p);
        y += (&pe * pe.transpose()) * faer::Scale(1.0 / (gamma - delta));
        let v = &self.split.v;
        let yv = v.transpose() * &y * v;
        let k = Mat::from_fn(n, ny, |i, j| {
            if i < ny { 0.5 * (0.5 * (yv[(i, j)] + yv[(j, i)]) + if i == j { delta } else { 0.0 }) } else { yv[(i, j)] }
        });
        let vk = v * &k;
        let vks = Mat::from_fn(n, ny, |i, j| vk[(i, j)] / self.split.s[j]);
        vks * self.split.u.transpose()
    }

    /// `P - (1 - s) P E_out (E_out' P E_out)^-1 E_out' P`: positive definite for `0 < s <= 1`
    /// (its eigenvalues relative to `P` are 1 and `s`), with `P E_out` scaled by `s` and
    /// `W' X(P) W` changed only by terms in `W' P E_out`. At the eps floor the SDP drives
    /// `W' P E_out` to zero but not the rest of `P E_out`, which the closed-form `N` must cancel
    /// at a cost of order `|P E_out|^2 / eps`; this `P` needs `s^2` of it. `None` when
    /// `E_out' P E_out` is not positive definite.
    pub fn with_output_coupling_scaled(&self, p: &Mat<f64>, s: f64) -> Option<Mat<f64>> {
        let lmi = self.lmi;
        let pe = self.output_coupling(p);
        let epe = Mat::from_fn(lmi.r(), lmi.r(), |a, b| pe[(lmi.e_out[a], b)]);
        let llt = epe.llt(Side::Lower).ok()?;
        let down = &pe * llt.solve(pe.transpose());
        let q = p - down * faer::Scale(1.0 - s);
        Some(Mat::from_fn(q.nrows(), q.ncols(), |i, j| 0.5 * (q[(i, j)] + q[(j, i)])))
    }

    /// The smallest `gamma` (not below `eps`, the LMI's own floor) that `P` certifies, as a
    /// certificate that passed [`verify`]. The margin `delta` built into `N` starts at
    /// `s.first_delta eps` and grows (to `s.rounding_multiple` times the check's rounding
    /// allowance, at least `s.delta_growth`-fold) while the check fails on that margin alone.
    /// `None` when `P` is not positive definite to the check, the kernel block `W' X(P) W` is not
    /// negative definite, or `s.max_tries` margins fail.
    pub fn certify(&self, p: &Mat<f64>, s: &ProjectedSettings) -> Result<Option<Verified>, NoConvergence> {
        let lmi = self.lmi;
        let w = self.split.kernel();
        let b = w.transpose() * self.output_coupling(p);
        let mut delta = s.first_delta * lmi.eps;
        for _ in 0..s.max_tries {
            // The smallest gamma with W'(X + delta I)W + B B' / (gamma - delta) < 0 is
            // delta + lambda_max(B' (-W'(X + delta I)W)^-1 B) (Schur complement).
            let x = self.x_plus(p, delta);
            let neg_g = -(w.transpose() * &x * w);
            let Ok(llt) = neg_g.llt(Side::Lower) else { return Ok(None) };
            let h = sym_eigenvalues((b.transpose() * llt.solve(&b)).as_ref())?.last().copied().unwrap_or(0.0);
            let gamma = (delta + (h * (1.0 + s.gamma_slack)).max(s.min_gamma_over_delta * delta)).max(lmi.eps);
            let n_mat = self.multiplier_for(p, gamma, delta);
            let cert = match verify(lmi, p, Some(&n_mat), gamma)? {
                Check::Passed(v) => return Ok(Some(v)),
                Check::Failed(cert) => cert,
            };
            if cert.min_eig_p.is_nan() || cert.min_eig_p <= cert.tol_p {
                return Ok(None);
            }
            delta = (s.rounding_multiple * cert.tol_lmi).max(s.delta_growth * delta);
        }
        Ok(None)
    }
}

/// The margin from the SDP with `N` eliminated: the solver's `gamma` is the estimate, and the
/// verified end is the smallest `gamma` its `P` certifies with `N` in closed form (at the eps
/// floor, from `P` with its output coupling scaled down, or else a full-form floor solve).
/// Nothing when `Cbar` cannot be projected, the SDP does not converge or no certificate passes.
pub fn margin(lmi: &ObserverLmi, resolve: bool, settings: &LmiSettings) -> Result<RouteRun, NoConvergence> {
    let Some(proj) = ProjectedLmi::new(lmi)? else { return Ok(RouteRun::nothing(0)) };
    let m = &settings.margin;
    // Near the floor the first solve's absolute accuracy suffices: the floor's test settles it.
    let near_floor = lmi.eps * m.near_floor;
    let min = rescaled_min(settings, resolve, near_floor, |prob| proj.add_to(prob));
    let mut solves = min.solves;
    let gamma_min = min.gamma_min();
    if !(min.sol.converged() && gamma_min > 0.0) {
        return Ok(RouteRun::nothing(solves));
    }
    let p = min.vars.value(&min.sol.x);
    let floor = lmi.eps * (1.0 + m.floor_slack);
    let found = if gamma_min <= near_floor {
        // The solver's P would need an N of order |P E_out|^2 / eps, beyond the check's
        // rounding allowance; the same P with its output coupling scaled by s needs s^2 of it.
        let mut best: Option<Verified> = None;
        for &s in &m.projected.coupling_scales {
            let Some(shrunk) = proj.with_output_coupling_scaled(&p, s) else { break };
            let Some(c) = proj.certify(&shrunk, &m.projected)? else { continue };
            let done = c.gamma <= floor;
            if best.as_ref().is_none_or(|b| c.gamma < b.gamma) {
                best = Some(c);
            }
            if done {
                break;
            }
        }
        match best {
            Some(c) if c.gamma <= floor => Some((c, CertificateOrigin::ScaledCoupling)),
            best => {
                let solved = sdp(lmi, floor, settings)?;
                solves += 1;
                match solved.found.into_verified() {
                    Some(c) => Some((c, CertificateOrigin::FloorSolve)),
                    None => best.map(|c| (c, CertificateOrigin::ScaledCoupling)),
                }
            }
        }
    } else {
        proj.certify(&p, &m.projected)?.map(|c| (c, CertificateOrigin::ClosedFormN))
    };
    let Some((cert, origin)) = found else { return Ok(RouteRun::nothing(solves)) };
    let limited_by_eps = min.unresolved || gamma_min <= near_floor || cert.gamma <= floor;
    let candidate = Candidate {
        gamma_min,
        ell_max_estimate: gamma_min.powf(-0.5),
        certificate: Some(cert),
        origin,
        limited_by_eps,
        evidence: sdp_evidence(&min.sol),
    };
    Ok(RouteRun { candidate: Some(candidate), solves })
}

#[cfg(test)]
pub(in crate::lmi) mod tests {
    use super::*;
    use crate::lmi::settings::LmiForm;
    use crate::numerics::linalg::mat_from_rows;
    use faer::Mat;

    /// A 3-state LMI with one output (kernel of dimension 2).
    pub(in crate::lmi) fn lmi3() -> ObserverLmi {
        ObserverLmi {
            form: LmiForm::Paper,
            time: crate::lmi::observer_lmi::Time::Continuous,
            a_tilde: mat_from_rows(&[vec![-1.0, 2.0, 0.0], vec![0.0, -0.5, 1.0], vec![1.0, 0.0, -2.0]]),
            c_bar: mat_from_rows(&[vec![1.0, 1.0, 0.0]]),
            e_out: vec![0, 1, 2],
            e_in: vec![0],
            decay_rate: 0.0,
            eps: 1e-6,
        }
    }

    #[test]
    fn the_built_gain_turns_the_schur_complement_into_the_kernel_block() {
        // For any P, gamma and delta, Y - N C - C'N' (Y as in multiplier_for) has the kernel block
        // W'YW in the W directions and -delta I in the row space, so its eigenvalues are those
        // of W'YW together with -delta. Y is rebuilt here from its definition.
        let lmi = lmi3();
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let p = mat_from_rows(&[vec![2.0, 0.3, -0.1], vec![0.3, 1.0, 0.2], vec![-0.1, 0.2, 0.5]]);
        let (gamma, delta) = (4.0, 1e-3);
        let n = proj.multiplier_for(&p, gamma, delta);
        let a = &lmi.a_tilde;
        let c = &lmi.c_bar;
        let mut y = &p * a + a.transpose() * &p + (&p * &p) * faer::Scale(1.0 / (gamma - delta));
        y[(0, 0)] += 1.0 + delta;
        y[(1, 1)] += delta;
        y[(2, 2)] += delta;
        let schur = &y - &n * c - c.transpose() * n.transpose();
        // ker C = span{(1, -1, 0)/sqrt2, (0, 0, 1)}, written by hand.
        let s = 0.5_f64.sqrt();
        let w = mat_from_rows(&[vec![s, 0.0], vec![-s, 0.0], vec![0.0, 1.0]]);
        let mut expected = sym_eigenvalues((w.transpose() * &y * &w).as_ref()).unwrap();
        expected.push(-delta);
        expected.sort_by(f64::total_cmp);
        let got = sym_eigenvalues(schur.as_ref()).unwrap();
        for (g, e) in got.iter().zip(&expected) {
            assert!((g - e).abs() < 1e-12 * (1.0 + e.abs()), "{got:?} vs {expected:?}");
        }
    }

    #[test]
    fn scaling_the_output_coupling_keeps_p_definite() {
        // E_out = (e0, e2) here. P' = P - (1 - s) P E (E'PE)^-1 E'P has P'E = s PE, and the
        // eigenvalues of P^-1 P' are 1 (once, n - r = 1) and s (r = 2 times).
        let mut lmi = lmi3();
        lmi.e_out = vec![0, 2];
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let p = mat_from_rows(&[vec![2.0, 0.3, -0.1], vec![0.3, 1.0, 0.2], vec![-0.1, 0.2, 0.5]]);
        let s = 1e-3;
        let q = proj.with_output_coupling_scaled(&p, s).unwrap();
        for col in [0, 2] {
            for i in 0..3 {
                assert!((q[(i, col)] - s * p[(i, col)]).abs() < 1e-15, "({i}, {col})");
            }
        }
        let mut rel = crate::numerics::linalg::eigenvalues((p.partial_piv_lu().solve(&q)).as_ref()).unwrap();
        rel.sort_by(|a, b| a.re.total_cmp(&b.re));
        for (z, want) in rel.iter().zip([s, s, 1.0]) {
            assert!((z.re - want).abs() < 1e-12 && z.im.abs() < 1e-12, "{rel:?}");
        }
    }

    #[test]
    fn the_multiplier_splits_the_schur_complement_with_two_outputs() {
        // ny = 2 with a non-trivial U: in the basis V of the SVD, V'(Y - N C - C'N')V must be
        // diag(-delta I_2, W'YW) block by block (Y rebuilt here from its definition).
        let mut lmi = lmi3();
        lmi.c_bar = mat_from_rows(&[vec![1.0, 2.0, 0.0], vec![0.5, -1.0, 1.0]]);
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let p = mat_from_rows(&[vec![2.0, 0.3, -0.1], vec![0.3, 1.0, 0.2], vec![-0.1, 0.2, 0.5]]);
        let (gamma, delta) = (3.0, 1e-2);
        let n = proj.multiplier_for(&p, gamma, delta);
        let (a, c) = (&lmi.a_tilde, &lmi.c_bar);
        let mut y = &p * a + a.transpose() * &p + (&p * &p) * faer::Scale(1.0 / (gamma - delta));
        y[(0, 0)] += 1.0;
        for i in 0..3 {
            y[(i, i)] += delta;
        }
        let schur = &y - &n * c - c.transpose() * n.transpose();
        let v = &proj.split.v;
        let sv = v.transpose() * &schur * v;
        let yv = v.transpose() * &y * v;
        for i in 0..3 {
            for j in 0..3 {
                let want = match (i < 2, j < 2) {
                    (true, true) => -delta * f64::from(u8::from(i == j)),
                    (false, false) => yv[(i, j)],
                    _ => 0.0,
                };
                assert!((sv[(i, j)] - want).abs() < 1e-12 * (1.0 + want.abs()), "({i}, {j}): {} vs {want}", sv[(i, j)]);
            }
        }
    }

    /// `U = diag(W, I_r)`, which maps the projected LMI's space into the full LMI's.
    fn kernel_embedding(proj: &ProjectedLmi<'_>) -> Mat<f64> {
        let w = proj.split.kernel();
        let (n, q, r) = (w.nrows(), w.ncols(), proj.lmi.r());
        Mat::from_fn(n + r, q + r, |i, j| match (i < n, j < q) {
            (true, true) => w[(i, j)],
            (false, false) => f64::from(u8::from(i - n == j - q)),
            _ => 0.0,
        })
    }

    #[test]
    fn the_projected_sdp_data_are_the_projected_lmi() {
        // The cone slack at a point (P, gamma) must be svec(-U'(M(P, 0, gamma) + eps I)U) with
        // U = diag(W, I) and M from the independent assembly.
        let lmi = lmi3();
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let mut prob = SdpProblem::new();
        let (pv, gv) = proj.add_to(&mut prob);
        let p = mat_from_rows(&[vec![2.0, 0.3, -0.1], vec![0.3, 1.0, 0.2], vec![-0.1, 0.2, 0.5]]);
        let gamma = 0.7;
        let mut x = vec![0.0; prob.nvars()];
        for j in 0..3 {
            for i in 0..=j {
                x[pv.at(i, j)] = p[(i, j)];
            }
        }
        x[gv] = gamma;
        let slack = prob.slack(&x);
        let u = kernel_embedding(&proj);
        let mut m = u.transpose() * lmi.assemble(&p, None, gamma) * &u;
        for i in 0..u.ncols() {
            m[(i, i)] += lmi.eps;
        }
        let want = crate::lmi::sdp::svec(&(-m));
        for (k, (got, want)) in slack.iter().zip(&want).enumerate() {
            assert!((got - want).abs() < 1e-12 * (1.0 + want.abs()), "entry {k}: {got} vs {want}");
        }
    }

    #[test]
    fn certify_reaches_the_smallest_gamma_its_p_allows() {
        // For a P whose kernel block is negative definite, the certificate's gamma is within
        // the margins (delta, GAMMA_SLACK) of the smallest gamma the projected Schur complement
        // allows; that gamma is recomputed here by bisection on the projected matrix.
        let lmi = lmi3();
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let p = mat_from_rows(&[vec![1.5, 0.4, 0.2], vec![0.4, 1.2, 0.3], vec![0.2, 0.3, 0.8]]);
        let cert = proj.certify(&p, &ProjectedSettings::default()).unwrap().expect("this P certifies some gamma");
        let u = kernel_embedding(&proj);
        let negative = |g: f64| {
            let m = lmi.assemble(&p, None, g);
            *sym_eigenvalues((u.transpose() * m * &u).as_ref()).unwrap().last().unwrap() < 0.0
        };
        let (mut lo, mut hi) = (1e-9_f64, 1e9_f64);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if negative(mid) { hi = mid } else { lo = mid }
        }
        assert!(cert.gamma >= lo * (1.0 - 1e-9), "{} below {lo}", cert.gamma);
        assert!(cert.gamma <= hi * (1.0 + 1e-5) + 1e-5, "{} far above {hi}", cert.gamma);
    }

    #[test]
    fn a_rank_deficient_output_matrix_is_not_projected() {
        let mut lmi = lmi3();
        lmi.c_bar = mat_from_rows(&[vec![1.0, 1.0, 0.0], vec![2.0, 2.0, 0.0]]);
        assert!(ProjectedLmi::new(&lmi).unwrap().is_none());
        let given = lmi3().for_gain(&mat_from_rows(&[vec![1.0], vec![0.0], vec![0.0]]));
        assert!(ProjectedLmi::new(&given).unwrap().is_none());
    }
}
