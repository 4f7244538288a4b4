//! The paper form's margin reduced to the kernel of `Cbar`: `N`, `P11` and `P21` eliminated,
//! then decided by a Riccati equation instead of an SDP.
//!
//! In the basis `V = [V1 W]` of [`ProjectedLmi`] (`W` spans `ker Cbar`), write
//! `P = V [[P11, P21'], [P21, P22]] V'`, `Abar12 = V1' At W`, `Abar22 = W' At W` and
//! `S = W' E_in E_in' W`. With `E_out = I` (the paper's form) the projected LMI's Schur
//! complement is
//!
//! ```text
//!   P21 Abar12 + P22 Abar22 + (..)' + S + (P21 P21' + P22^2) / gamma
//!     = (P21 + gamma Abar12')(..)' / gamma + P22 Abar22 + Abar22' P22 + P22^2 / gamma + S - gamma Abar12' Abar12,
//! ```
//!
//! whose first term is positive semidefinite and vanishes at `P21 = -gamma Abar12'`; `P11`
//! appears only in `P > 0`, which some `P11` satisfies iff `P22 > 0`. So the margin SDP is
//! equivalent to
//!
//! ```text
//!   min gamma  s.t.  [[P22 Abar22 + Abar22' P22 + S - gamma Abar12' Abar12, P22], [P22, -gamma I]] < 0,  P22 > 0,
//! ```
//!
//! Its infimum is not attained: it is approached as `P22` turns singular and `P11` grows
//! without bound. In `X = P22 / gamma`, `t = 1 / gamma` the Schur complement is the Riccati
//! inequality `X Abar22 + Abar22' X + X^2 + t S - Abar12' Abar12 < 0`, whose solutions all lie
//! below the maximal solution of the equation (Willems, 1971: the LQ form in `-Abar22`, with
//! `B = I`). So the LMI is feasible at `t` iff that maximal solution is positive definite: a
//! bisection on `t` ([`riccati_margin`]) finds the margin with no SDP, to the bisection's width
//! instead of a solver's gap (benches/NOTES.md compares it with the reduced SDP it replaced).
//! The certificate is built from the maximal solution
//! ([`ReducedLmi::maximal_solution`]) at a `gamma` slightly above the limit, the
//! best-conditioned `P22` there, and it is checked by the same independent
//! [`crate::lmi::certificate::verify`] as every other.

use super::candidate::{Candidate, CertificateOrigin, RouteRun};
use super::projected::ProjectedLmi;
use crate::lmi::certificate::Verified;
use crate::lmi::feasibility::{ReducedEvidence, SolveRoute};
use crate::lmi::observer_lmi::ObserverLmi;
use crate::lmi::settings::{LmiSettings, ProjectedSettings, ReducedSettings};
use crate::numerics::linalg::{NoConvergence, all_finite, frobenius, sym_eigenvalues};
use crate::numerics::riccati::care_stabilizing;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// The paper form's LMI reduced to `ker Cbar`: its data in the basis of [`ProjectedLmi`].
#[derive(Clone, Debug)]
pub struct ReducedLmi<'a> {
    proj: &'a ProjectedLmi<'a>,
    /// The certificate's settings.
    settings: ReducedSettings,
    /// `V1' At W` (ny x q).
    a12: Mat<f64>,
    /// `W' At W` (q x q).
    a22: Mat<f64>,
    /// `W' E_in E_in' W` (q x q).
    s: Mat<f64>,
    /// `Abar12' Abar12` (q x q).
    q0: Mat<f64>,
}

impl<'a> ReducedLmi<'a> {
    /// The reduction of `proj`, or `None` unless `E_out = I` (the paper's form): only then do
    /// `P21` and `P11` drop out.
    pub fn new(proj: &'a ProjectedLmi<'a>, settings: &ReducedSettings) -> Option<Self> {
        let lmi = proj.lmi();
        let n = lmi.n();
        let mut covered = vec![false; n];
        lmi.e_out.iter().for_each(|&k| covered[k] = true);
        if lmi.e_out.len() != n || !covered.iter().all(|&c| c) {
            return None;
        }
        let split = proj.split();
        let ny = split.s.len();
        let w = split.kernel();
        let v1 = split.v.subcols(0, ny);
        let aw = &lmi.a_tilde * w;
        let a12 = v1.transpose() * &aw;
        let a22 = w.transpose() * &aw;
        let s = Mat::from_fn(w.ncols(), w.ncols(), |i, j| lmi.e_in.iter().map(|&k| w[(k, i)] * w[(k, j)]).sum());
        let q0 = a12.transpose() * &a12;
        Some(Self { proj, settings: settings.clone(), a12, a22, s, q0 })
    }

    /// Dimension `2 (n - ny)` of the reduced LMI.
    #[cfg(test)]
    pub fn dim(&self) -> usize {
        2 * self.a22.nrows()
    }

    /// The maximal solution `X` of `X Abar22 + Abar22' X + X^2 + t S - Abar12' Abar12 + kappa I = 0`
    /// (`Abar22 + X` anti-stable), which bounds every solution of the inequality from above;
    /// `None` when the Hamiltonian has eigenvalues on or near the imaginary axis or the
    /// relative residual exceeds `max_residual` (far past the boundary, rounding can split
    /// eigenvalues on the axis: the iteration then converges to a subspace that solves nothing).
    pub fn maximal_solution(&self, t: f64, kappa: f64) -> Option<Mat<f64>> {
        let q = self.a22.nrows();
        // With Y = -X: (-Abar22)' Y + Y (-Abar22) + Y Y + R = 0, stabilising iff -Abar22 + Y is.
        let f = Mat::from_fn(q, q, |i, j| -self.a22[(i, j)]);
        let r = Mat::from_fn(q, q, |i, j| t * self.s[(i, j)] - self.q0[(i, j)] + if i == j { kappa } else { 0.0 });
        let sol = care_stabilizing(f.as_ref(), Mat::<f64>::identity(q, q).as_ref(), r.as_ref())?;
        // Far past the boundary, rounding can split eigenvalues on the axis: the iteration then
        // converges to a subspace that solves nothing.
        if sol.relative_residual.is_nan() || sol.relative_residual > self.settings.max_residual {
            return None;
        }
        Some(Mat::from_fn(q, q, |i, j| -sol.x[(i, j)]))
    }

    /// The full `P` for `P22 = gamma X`: `P21 = -gamma Abar12'` and
    /// `P11 = P21' P22^-1 P21 + c I` with `c` the fraction `p11_slack` of
    /// `max(|P21' P22^-1 P21|, |P22|)`; `None` unless `X` is positive definite.
    pub fn lift(&self, x: &Mat<f64>, gamma: f64) -> Option<Mat<f64>> {
        let split = self.proj.split();
        let (ny, q) = (split.s.len(), x.nrows());
        let p22 = x * faer::Scale(gamma);
        let llt = p22.llt(Side::Lower).ok()?;
        let p21 = self.a12.transpose() * faer::Scale(-gamma);
        let schur = p21.transpose() * llt.solve(&p21);
        let c = self.settings.p11_slack * frobenius(schur.as_ref()).max(frobenius(p22.as_ref()));
        let inner = Mat::from_fn(ny + q, ny + q, |i, j| match (i < ny, j < ny) {
            (true, true) => schur[(i, j)] + if i == j { c } else { 0.0 },
            (true, false) => p21[(j - ny, i)],
            (false, true) => p21[(i - ny, j)],
            (false, false) => p22[(i - ny, j - ny)],
        });
        let p = &split.v * inner * split.v.transpose();
        let p = Mat::from_fn(p.nrows(), p.ncols(), |i, j| 0.5 * (p[(i, j)] + p[(j, i)]));
        all_finite(p.as_ref()).then_some(p)
    }

    /// The largest verified `ell` among certificates built from the maximal solution at
    /// `gamma (1 + rho)`, `rho` along `back_off`, each `kappa` in turn (relative to
    /// `1 + |Abar12' Abar12| + |Abar22|^2`) until one verifies within `2 rho` of `gamma`; stops
    /// once no larger `rho` can do better. `N` comes from `projected`'s closed form.
    pub fn certify_near(&self, gamma: f64, projected: &ProjectedSettings) -> Result<Option<Verified>, NoConvergence> {
        let scale = 1.0 + frobenius(self.q0.as_ref()) + frobenius(self.a22.as_ref()).powi(2);
        let back_off = &self.settings.back_off;
        let mut best: Option<Verified> = None;
        for (i, rho) in back_off.iter().enumerate() {
            let g = gamma * (1.0 + rho);
            for &kappa in &self.settings.kappas {
                let Some(x) = self.maximal_solution(1.0 / g, kappa * scale) else { continue };
                if sym_eigenvalues(x.as_ref())?.first().is_none_or(|&l| l <= 0.0) {
                    continue;
                }
                let Some(p) = self.lift(&x, g) else { continue };
                if let Some(c) = self.proj.certify(&p, projected)? {
                    // At most 2 rho above the solver's gamma is all this back-off can give; a
                    // certificate further off (its N's margin swamped the strictness) lets the
                    // next kappa try.
                    let enough = c.gamma <= gamma * (1.0 + 2.0 * rho);
                    if best.as_ref().is_none_or(|b| c.ell > b.ell) {
                        best = Some(c);
                    }
                    if enough {
                        break;
                    }
                }
            }
            // A certificate built at gamma (1 + rho') verifies about (gamma (1 + rho'))^-1/2.
            let next = back_off.get(i + 1).map_or(f64::INFINITY, |r| (gamma * (1.0 + r)).powf(-0.5));
            if best.as_ref().is_some_and(|b| b.ell >= next) {
                break;
            }
        }
        Ok(best)
    }
}

/// Whether the reduced LMI is feasible at `t = 1 / gamma`: its maximal Riccati solution exists
/// and is positive definite (docs/method.md §8.7: every solution of the inequality lies below
/// it, so it is positive definite whenever some solution is).
fn admits(red: &ReducedLmi<'_>, t: f64) -> Result<bool, NoConvergence> {
    Ok(match red.maximal_solution(t, 0.0) {
        Some(x) => sym_eigenvalues(x.as_ref())?.first().is_some_and(|&l| l > 0.0),
        None => false,
    })
}

/// The margin of the paper's form without an SDP: a bisection on `ln ell` with [`admits`]
/// (doublings or halvings from the design's `ell` to the octave where the answer changes, then
/// `bisection_steps` in that octave), the estimate its upper end and the verified end a
/// certificate from the maximal solution just above the `gamma` it finds
/// ([`ReducedLmi::certify_near`]). Nothing when `Cbar` cannot be projected, the form is not the
/// paper's, or the LMI is feasible at the eps floor (the floor's certificates are the other
/// routes').
pub fn riccati_margin(lmi: &ObserverLmi, ell: f64, settings: &LmiSettings) -> Result<RouteRun, NoConvergence> {
    let Some(proj) = ProjectedLmi::new(lmi)? else { return Ok(RouteRun::nothing(0)) };
    let m = &settings.margin;
    let Some(red) = ReducedLmi::new(&proj, &m.reduced) else { return Ok(RouteRun::nothing(0)) };
    let started = std::time::Instant::now();
    let floor_ell = (lmi.eps * m.near_floor).powf(-0.5);
    let equations = std::cell::Cell::new(0);
    let ok = |ell: f64| {
        equations.set(equations.get() + 1);
        admits(&red, ell * ell)
    };
    // The octave [lo, hi] with lo admitted and hi not, from the design's ell up or down.
    let start = if ell > 0.0 { ell.min(0.5 * floor_ell) } else { 0.5 * floor_ell };
    let (mut lo, mut hi);
    if ok(start)? {
        (lo, hi) = (start, (2.0 * start).min(floor_ell));
        while ok(hi)? {
            if hi >= floor_ell {
                return Ok(RouteRun::nothing(0));
            }
            (lo, hi) = (hi, (2.0 * hi).min(floor_ell));
        }
    } else {
        (lo, hi) = (0.5 * start, start);
        let mut halvings = 0;
        while !ok(lo)? {
            halvings += 1;
            if halvings > m.reduced.search_halvings {
                return Ok(RouteRun::nothing(0));
            }
            (lo, hi) = (0.5 * lo, lo);
        }
    }
    for _ in 0..m.reduced.bisection_steps {
        let mid = (lo * hi).sqrt();
        if ok(mid)? { lo = mid } else { hi = mid }
    }
    let gamma_min = hi.powi(-2);
    let Some(cert) = red.certify_near(gamma_min, &m.projected)? else { return Ok(RouteRun::nothing(0)) };
    let equations = equations.get();
    let limited_by_eps = cert.gamma <= lmi.eps * (1.0 + m.floor_slack);
    let candidate = Candidate {
        gamma_min,
        ell_max_estimate: hi,
        certificate: Some(cert),
        origin: CertificateOrigin::MaximalRiccati,
        limited_by_eps,
        evidence: SolveRoute::Reduced(ReducedEvidence { equations, seconds: started.elapsed().as_secs_f64() }),
    };
    Ok(RouteRun { candidate: Some(candidate), solves: 0 })
}

#[cfg(test)]
mod tests {
    use super::super::projected::tests::lmi3;
    use super::super::{Margin, accepted};
    use super::*;
    use crate::lmi::plan::Route;
    use crate::lmi::settings::LmiForm;
    use crate::numerics::linalg::{mat_from_rows, max_abs};

    /// x1' = a11 x1 + 0.5 x2 + phi, x2' = 2 x1 - 3 x2, y = x2: `ker Cbar = span{e1}`, so
    /// `Abar22 = a11`, `Abar12 = +-2`, `S = 1`.
    fn lmi2(a11: f64) -> ObserverLmi {
        ObserverLmi {
            form: LmiForm::Paper,
            time: crate::lmi::observer_lmi::Time::Continuous,
            a_tilde: mat_from_rows(&[vec![a11, 0.5], vec![2.0, -3.0]]),
            c_bar: mat_from_rows(&[vec![0.0, 1.0]]),
            e_out: vec![0, 1],
            e_in: vec![0],
            decay_rate: 0.0,
            eps: 1e-9,
        }
    }

    #[test]
    fn only_the_paper_form_is_reduced() {
        let mut lmi = lmi3();
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        assert_eq!(ReducedLmi::new(&proj, &ReducedSettings::default()).unwrap().dim(), 4);
        lmi.e_out = vec![0, 2];
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        assert!(ReducedLmi::new(&proj, &ReducedSettings::default()).is_none());
    }

    #[test]
    fn the_maximal_solution_is_the_larger_root_in_one_dimension() {
        // 2 a X + X^2 + t - 4 + kappa = 0 has the roots -a +- sqrt(a^2 + 4 - t - kappa); the
        // maximal one (a + X anti-stable, i.e. a + X > 0) takes the + sign.
        for a in [-1.0, 1.0] {
            let lmi = lmi2(a);
            let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
            let red = ReducedLmi::new(&proj, &ReducedSettings::default()).unwrap();
            for (t, kappa) in [(1.0, 0.0), (3.0, 1e-3), (4.5, 0.0)] {
                let x = red.maximal_solution(t, kappa).unwrap();
                let want = -a + (a * a + 4.0 - t - kappa).sqrt();
                assert!((x[(0, 0)] - want).abs() < 1e-12 * (1.0 + want.abs()), "a {a} t {t}: {} vs {want}", x[(0, 0)]);
            }
            // Past a^2 + 4 - t = 0 the Hamiltonian's eigenvalues are on the imaginary axis.
            assert!(red.maximal_solution(a * a + 4.5, 0.0).is_none());
        }
    }

    #[test]
    fn the_lifted_p_turns_the_kernel_block_into_the_riccati_expression() {
        // For P lifted from X at gamma, with W and V1 taken from the split and everything else
        // assembled here from P: W'PW = gamma X, W'P V1 = -gamma Abar12', P > 0, and
        // W'(P A + A'P + E_in E_in')W + W'P P W / gamma = gamma (X Abar22 + Abar22' X + X^2
        // + S / gamma - Abar12' Abar12), the completed square having vanished.
        let lmi = lmi3();
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let red = ReducedLmi::new(&proj, &ReducedSettings::default()).unwrap();
        let split = proj.split();
        let (w, v1) = (split.kernel().to_owned(), split.v.subcols(0, 1).to_owned());
        let x = mat_from_rows(&[vec![0.7, 0.1], vec![0.1, 0.4]]);
        let gamma = 2.5;
        let p = red.lift(&x, gamma).unwrap();
        assert!(sym_eigenvalues(p.as_ref()).unwrap()[0] > 0.0);
        let a = &lmi.a_tilde;
        let a12 = v1.transpose() * a * &w;
        let a22 = w.transpose() * a * &w;
        assert!(max_abs((w.transpose() * &p * &w - &x * faer::Scale(gamma)).as_ref()) < 1e-12);
        assert!(max_abs((w.transpose() * &p * &v1 + a12.transpose() * faer::Scale(gamma)).as_ref()) < 1e-12);
        let mut xp = &p * a + a.transpose() * &p;
        xp[(0, 0)] += 1.0;
        let lhs = w.transpose() * (&xp + (&p * &p) * faer::Scale(1.0 / gamma)) * &w;
        let s = Mat::from_fn(2, 2, |i, j| w[(0, i)] * w[(0, j)]);
        let riccati =
            &x * &a22 + a22.transpose() * &x + &x * &x + s * faer::Scale(1.0 / gamma) - a12.transpose() * &a12;
        let rhs = riccati * faer::Scale(gamma);
        assert!(max_abs((&lhs - &rhs).as_ref()) < 1e-10 * (1.0 + max_abs(rhs.as_ref())), "{lhs:?} vs {rhs:?}");
    }

    #[test]
    fn the_reduced_sdp_keeps_the_margin_sdp_s_answer() {
        // Three answers to one question: the reduced Riccati route, the SDP with only N
        // eliminated (an independent formulation), and a bisection on t for a positive definite
        // maximal Riccati solution carried to the end here (200 steps on t from 1e-6 to 1e6).
        let lmi = lmi3();
        let proj = ProjectedLmi::new(&lmi).unwrap().unwrap();
        let red = ReducedLmi::new(&proj, &ReducedSettings::default()).unwrap();
        let feasible = |t: f64| {
            red.maximal_solution(t, 0.0)
                .is_some_and(|x| sym_eigenvalues(x.as_ref()).unwrap().first().is_some_and(|&l| l > 0.0))
        };
        let (mut lo, mut hi) = (1e-6, 1e6);
        assert!(feasible(lo) && !feasible(hi));
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if feasible(mid) { lo = mid } else { hi = mid }
        }
        let exact = lo.sqrt();
        let s = LmiSettings::default();
        let c = riccati_margin(&lmi, 1.0, &s).unwrap().candidate.unwrap();
        assert!(accepted(Route::ReducedRiccati, &c, lmi.eps, &s) && c.origin == CertificateOrigin::MaximalRiccati);
        let m = Margin::from_candidate(&lmi, 1.0, Route::ReducedRiccati, c, 0);
        let e = super::super::projected::margin(&lmi, true, &s).unwrap().candidate.unwrap();
        let eliminated = Margin::from_candidate(&lmi, 1.0, Route::ProjectedSdp, e, 0);
        // The route's bisection stops at 7e-7 relative; the SDP at a gap of 1e-6 (absolute below
        // an objective of 1) with the eps = 1e-6 margins: 1e-5 on ell leaves room for both.
        for (name, est) in [("reduced", m.ell_max_estimate), ("eliminated", eliminated.ell_max_estimate)] {
            assert!((est / exact - 1.0).abs() < 1e-5, "{name} estimate {est} vs {exact}");
        }
        assert!(m.ell_max_verified < exact && m.ell_max_verified > 0.999 * exact, "{} vs {exact}", m.ell_max_verified);
        assert!(m.certificate.is_some());
    }
}
