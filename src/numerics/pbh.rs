//! Detectability of a pair `(A, C)` by the Popov-Belevitch-Hautus test (docs/method.md §3.5):
//! an eigenvalue `lambda` of `A` is unobservable when `[lambda I - A; C]` loses rank, and the pair
//! is detectable when every unobservable eigenvalue has `Re lambda < 0`.

use super::linalg::{NoConvergence, eigenvalues, spectral_norm, vcat};
use faer::{Mat, MatRef, c64};
use serde::Serialize;

/// Tolerances of the PBH test, each relative to `||[A; C]||_2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbhSettings {
    /// An eigenvalue is unobservable when `sigma_min([lambda I - A; C])` is at most this times
    /// `||[A; C]||_2` (default 1e-8: an exactly unobservable mode gives about 1e-15, a mode
    /// observable through an entry of relative size 1e-8 or more is reported observable).
    pub rank_tol: f64,
    /// An unobservable mode counts as stable only when `Re lambda` is below minus this times
    /// `||[A; C]||_2` (default 1e-9), so a zero eigenvalue computed as -1e-17 is not stable.
    pub stability_tol: f64,
}

impl Default for PbhSettings {
    fn default() -> Self {
        Self { rank_tol: 1e-8, stability_tol: 1e-9 }
    }
}

/// One unobservable eigenvalue of `A` (one of each conjugate pair, `Im lambda >= 0`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnobservableMode {
    /// The eigenvalue `[re, im]`.
    pub eigenvalue: [f64; 2],
    /// A unit vector `v` with `A v = lambda v` and `C v = 0` (to the tolerance), as `[re, im]`
    /// per state, scaled so that its largest entry is real and positive.
    pub direction: Vec<[f64; 2]>,
    /// `sigma_min([lambda I - A; C])`, the PBH residual.
    pub residual: f64,
    /// The dimension of the unobservable eigenspace (singular values below the tolerance).
    pub multiplicity: usize,
    /// `Re lambda < -stability_tol * ||[A; C]||`: the mode decays by itself.
    pub stable: bool,
}

/// The PBH test of `(A, C)`: its unobservable modes and the tolerance it used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Detectability {
    /// The unobservable modes, by increasing real part.
    pub modes: Vec<UnobservableMode>,
    /// The absolute rank tolerance used, `rank_tol * ||[A; C]||_2`.
    pub tolerance: f64,
    /// No unobservable mode has `Re lambda >= 0`.
    pub detectable: bool,
}

impl Detectability {
    /// The unobservable modes that are not stable: the reason the pair is not detectable.
    pub fn undetectable_modes(&self) -> impl Iterator<Item = &UnobservableMode> {
        self.modes.iter().filter(|m| !m.stable)
    }
}

/// The PBH test of `(a, c)`. `observable` is the rank test's answer when the caller has it: an
/// observable pair has no unobservable mode, so no eigenvalue is tested.
pub fn pbh_test(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    observable: bool,
    settings: &PbhSettings,
) -> Result<Detectability, NoConvergence> {
    let n = a.nrows();
    let norm = spectral_norm(vcat(a, c).as_ref())?.max(f64::MIN_POSITIVE);
    let tolerance = settings.rank_tol * norm;
    let mut modes: Vec<UnobservableMode> = Vec::new();
    if !observable && n > 0 {
        for lambda in eigenvalues(a)? {
            // One of each conjugate pair, and one per cluster of equal eigenvalues.
            let seen = modes.iter().any(|m| {
                let d = c64::new(m.eigenvalue[0] - lambda.re, m.eigenvalue[1] - lambda.im);
                d.norm() <= settings.rank_tol.sqrt() * norm
            });
            if lambda.im < 0.0 || seen {
                continue;
            }
            let (residual, direction, multiplicity) = kernel_at(a, c, lambda, tolerance)?;
            if residual <= tolerance {
                modes.push(UnobservableMode {
                    eigenvalue: [lambda.re, lambda.im],
                    direction,
                    residual,
                    multiplicity,
                    stable: lambda.re < -settings.stability_tol * norm,
                });
            }
        }
    }
    let detectable = modes.iter().all(|m| m.stable);
    Ok(Detectability { modes, tolerance, detectable })
}

/// `sigma_min([lambda I - a; c])`, its right singular vector (normalised as
/// [`UnobservableMode::direction`]) and how many singular values are at most `tol`.
fn kernel_at(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    lambda: c64,
    tol: f64,
) -> Result<(f64, Vec<[f64; 2]>, usize), NoConvergence> {
    let (n, p) = (a.nrows(), c.nrows());
    let m = Mat::<c64>::from_fn(n + p, n, |i, j| {
        if i < n {
            let diag = if i == j { lambda } else { c64::new(0.0, 0.0) };
            diag - c64::new(a[(i, j)], 0.0)
        } else {
            c64::new(c[(i - n, j)], 0.0)
        }
    });
    let svd = m.thin_svd().map_err(|_| NoConvergence("complex SVD"))?;
    let s = svd.S().column_vector();
    let k = (0..n).min_by(|&i, &j| s[i].re.total_cmp(&s[j].re)).expect("n >= 1");
    let small = (0..n).filter(|&i| s[i].re <= tol).count();
    let v = svd.V().col(k);
    let big = (0..n).max_by(|&i, &j| v[i].norm().total_cmp(&v[j].norm())).expect("n >= 1");
    let phase = v[big].conj() * (1.0 / v[big].norm().max(f64::MIN_POSITIVE));
    let direction = (0..n)
        .map(|i| {
            let z = v[i] * phase;
            [z.re, z.im]
        })
        .collect();
    Ok((s[k].re, direction, small))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::mat_from_rows;

    /// A by hand: A = diag(-2, 0, -1 +- 3j as a 2x2 block), C sees only the first state. Every
    /// eigenvalue except -2 is unobservable; 0 makes the pair undetectable.
    #[test]
    fn the_unobservable_modes_of_a_block_diagonal_pair_by_hand() {
        let a = mat_from_rows(&[
            vec![-2.0, 0.0, 0.0, 0.0],
            vec![0.0, 0.0, 0.0, 0.0],
            vec![0.0, 0.0, -1.0, 3.0],
            vec![0.0, 0.0, -3.0, -1.0],
        ]);
        let c = mat_from_rows(&[vec![1.0, 0.0, 0.0, 0.0]]);
        let d = pbh_test(a.as_ref(), c.as_ref(), false, &PbhSettings::default()).unwrap();
        assert!(!d.detectable);
        let eig: Vec<[f64; 2]> = d.modes.iter().map(|m| m.eigenvalue).collect();
        assert_eq!(eig.len(), 2, "{eig:?}");
        assert!((eig[0][0] + 1.0).abs() < 1e-12 && (eig[0][1] - 3.0).abs() < 1e-12, "{eig:?}");
        assert!(eig[1][0].abs() < 1e-12 && eig[1][1] == 0.0, "{eig:?}");
        // The zero mode is e2, and it is the one that is not stable.
        let zero = &d.modes[1];
        assert!(!zero.stable && d.modes[0].stable);
        assert!((zero.direction[1][0] - 1.0).abs() < 1e-12 && zero.direction[1][1].abs() < 1e-12);
        assert!(zero.direction.iter().enumerate().all(|(i, z)| i == 1 || z[0].hypot(z[1]) < 1e-12));
        // The complex mode lives on states 3 and 4 with equal weight: (e3 + j e4) / sqrt 2 up to phase.
        let v = &d.modes[0].direction;
        assert!(v[0][0].hypot(v[0][1]) < 1e-12 && v[1][0].hypot(v[1][1]) < 1e-12);
        assert!((v[2][0].hypot(v[2][1]) - 0.5f64.sqrt()).abs() < 1e-12, "{v:?}");
        assert!(d.modes.iter().all(|m| m.residual <= d.tolerance && m.multiplicity == 1));
    }

    /// A Jordan block seen through its first state is observable; the rank test's shortcut is
    /// not taken (`observable = false`), so the PBH test itself finds nothing.
    #[test]
    fn an_observable_pair_has_no_unobservable_mode_and_a_repeated_kernel_is_counted() {
        let a = mat_from_rows(&[vec![-1.0, 1.0], vec![0.0, -1.0]]);
        let c = mat_from_rows(&[vec![1.0, 0.0]]);
        let d = pbh_test(a.as_ref(), c.as_ref(), false, &PbhSettings::default()).unwrap();
        assert!(d.modes.is_empty() && d.detectable, "{d:?}");
        // Two equal decoupled modes, neither seen: one mode of multiplicity 2.
        let a = mat_from_rows(&[vec![-1.0, 0.0, 0.0], vec![0.0, -1.0, 0.0], vec![0.0, 0.0, -3.0]]);
        let c = mat_from_rows(&[vec![0.0, 0.0, 1.0]]);
        let d = pbh_test(a.as_ref(), c.as_ref(), false, &PbhSettings::default()).unwrap();
        assert_eq!(d.modes.len(), 1, "{d:?}");
        assert_eq!(d.modes[0].multiplicity, 2);
        assert!(d.detectable && d.modes[0].stable);
    }
}
