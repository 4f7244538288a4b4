//! Discrete maps of a polynomial mask: one step of a one-step integrator of
//! `xi' = Phi xi + phi(xi)` at period `h`, expanded exactly into a polynomial map and split into
//! its linear part and the rest, `F_h(xi) = A_h xi + phi_h(xi)` (docs/method.md §12).

use super::expr::Expr;
use super::phi_map::PolyMap;
use super::polynomial::{Monomial, Polynomial};
use faer::{Mat, MatRef};

/// The one-step integrator whose step is the sensor's map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Classical fourth-order Runge-Kutta.
    Rk4,
    /// Heun's second-order method (explicit trapezoid).
    Heun,
    /// Explicit Euler.
    Euler,
    /// No integrator: the mask is itself a discrete map (`[mask] map`), `Phi` its degree-1
    /// part and `phi` the rest (constants and higher degrees).
    Map,
}

impl Integrator {
    /// Its name in the design file.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rk4 => "rk4",
            Self::Heun => "heun",
            Self::Euler => "euler",
            Self::Map => "map",
        }
    }

    /// Every integrator a design file may name (not [`Integrator::Map`], which a map mask
    /// implies).
    pub const ALL: [Self; 3] = [Self::Rk4, Self::Heun, Self::Euler];
}

/// Why the step could not be expanded into a map.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MapTooLarge {
    /// The expansion would exceed the term limit.
    #[error("the expanded map has more than {limit} terms (reached while expanding component {component})")]
    Terms {
        /// The limit.
        limit: usize,
        /// 1-based component where it was reached.
        component: usize,
    },
    /// A higher-order step of a mask with elementary functions has no exact expansion.
    #[error("the {0} step of a mask with elementary functions has no exact expansion; use euler or a map mask")]
    Elementary(&'static str),
}

/// A polynomial discrete map split as `F(xi) = A xi + phi_d(xi)`.
#[derive(Clone, Debug, PartialEq)]
pub struct SplitMap {
    /// The linear part `A` (the degree-1 coefficients).
    pub a: Mat<f64>,
    /// The rest: constants and terms of degree two and more.
    pub phi: PolyMap,
}

/// `p(q_1, .., q_n)`: the polynomial with `subs[k]` in place of variable `k`, expanded, or
/// `None` past `limit` terms.
pub fn compose(p: &Polynomial, subs: &[Polynomial], limit: usize) -> Option<Polynomial> {
    let nv = subs.first().map_or(0, Polynomial::nvars);
    // powers[k][e] = subs[k]^e, built on demand.
    let mut powers: Vec<Vec<Polynomial>> = subs.iter().map(|_| vec![Polynomial::constant(nv, 1.0)]).collect();
    let mut out = Polynomial::zero(nv);
    for t in p.terms() {
        let mut term = Polynomial::constant(nv, t.coef);
        for (k, &e) in t.powers.iter().enumerate() {
            while powers[k].len() <= e as usize {
                let next = powers[k].last().expect("starts with 1").mul(&subs[k]);
                if next.terms().len() > limit {
                    return None;
                }
                powers[k].push(next);
            }
            if e > 0 {
                term = term.mul(&powers[k][e as usize]);
                if term.terms().len() > limit {
                    return None;
                }
            }
        }
        out = out.add(&term);
        if out.terms().len() > limit {
            return None;
        }
    }
    Some(out)
}

/// The vector field `f(xi) = Phi xi + phi(xi)` as polynomials.
fn field(phi_linear: MatRef<'_, f64>, phi: &PolyMap) -> Vec<Polynomial> {
    let n = phi.dim();
    (0..n)
        .map(|i| {
            let lin = (0..n)
                .filter(|&j| phi_linear[(i, j)] != 0.0)
                .map(|j| Polynomial::variable(n, j).scale(phi_linear[(i, j)]));
            lin.fold(phi.components()[i].clone(), |acc, t| acc.add(&t))
        })
        .collect()
}

/// `x + c k` componentwise, `x` the identity map.
fn shifted(k: &[Polynomial], c: f64) -> Vec<Polynomial> {
    let n = k.len();
    k.iter().enumerate().map(|(i, ki)| Polynomial::variable(n, i).add(&ki.scale(c))).collect()
}

/// `f(subs)` for every component, or the component where the limit was passed.
fn apply(f: &[Polynomial], subs: &[Polynomial], limit: usize) -> Result<Vec<Polynomial>, MapTooLarge> {
    f.iter()
        .enumerate()
        .map(|(i, fi)| compose(fi, subs, limit).ok_or(MapTooLarge::Terms { limit, component: i + 1 }))
        .collect()
}

/// One step of `integrator` at period `h` on `xi' = Phi xi + phi(xi)`, expanded exactly (to
/// rounding of the coefficients) and split; at most `limit` terms per component and stage. For
/// [`Integrator::Map`] the mask is already the map: `(Phi, phi)` is returned as it is.
pub fn integrator_map(
    phi_linear: MatRef<'_, f64>,
    phi: &PolyMap,
    h: f64,
    integrator: Integrator,
    limit: usize,
) -> Result<SplitMap, MapTooLarge> {
    if integrator == Integrator::Map {
        return Ok(SplitMap { a: phi_linear.to_owned(), phi: phi.clone() });
    }
    if !phi.is_polynomial() {
        return elementary_map(phi_linear, phi, h, integrator, limit);
    }
    let n = phi.dim();
    let f = field(phi_linear, phi);
    let id: Vec<Polynomial> = (0..n).map(|i| Polynomial::variable(n, i)).collect();
    let k1 = apply(&f, &id, limit)?;
    // (stage weights, increments) per method: x+ = x + h sum_i w_i k_i.
    let (ks, w): (Vec<Vec<Polynomial>>, Vec<f64>) = match integrator {
        Integrator::Euler => (vec![k1], vec![1.0]),
        Integrator::Heun => {
            let k2 = apply(&f, &shifted(&k1, h), limit)?;
            (vec![k1, k2], vec![0.5, 0.5])
        }
        Integrator::Map => unreachable!("returned above"),
        Integrator::Rk4 => {
            let k2 = apply(&f, &shifted(&k1, 0.5 * h), limit)?;
            let k3 = apply(&f, &shifted(&k2, 0.5 * h), limit)?;
            let k4 = apply(&f, &shifted(&k3, h), limit)?;
            (vec![k1, k2, k3, k4], vec![1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0])
        }
    };
    let full: Vec<Polynomial> =
        (0..n).map(|i| ks.iter().zip(&w).fold(id[i].clone(), |acc, (k, &wi)| acc.add(&k[i].scale(h * wi)))).collect();
    Ok(split(full))
}

/// [`integrator_map`] for a mask with elementary terms (a map mask is returned before): the Euler step
/// `xi + h (Phi xi + p(xi) + e(xi))` expands exactly, its polynomial part as for a polynomial
/// mask and the elementary terms `e` scaled by `h`. The higher-order steps compose `phi` with
/// itself and have no such expansion; the design file refuses them, and they are refused here.
fn elementary_map(
    phi_linear: MatRef<'_, f64>,
    phi: &PolyMap,
    h: f64,
    integrator: Integrator,
    limit: usize,
) -> Result<SplitMap, MapTooLarge> {
    match integrator {
        Integrator::Euler => {
            let poly = integrator_map(phi_linear, &PolyMap::new(phi.components().to_vec()), h, integrator, limit)?;
            let elementary =
                phi.elementary().iter().map(|ts| ts.iter().map(|e| Expr::scale(h, e.clone())).collect()).collect();
            Ok(SplitMap { a: poly.a, phi: PolyMap::with_elementary(poly.phi.components().to_vec(), elementary) })
        }
        Integrator::Rk4 | Integrator::Heun | Integrator::Map => Err(MapTooLarge::Elementary(integrator.name())),
    }
}

/// Splits a map into the degree-1 coefficients of its polynomial part and the rest (its
/// elementary terms stay in the rest).
pub fn split_map(map: &PolyMap) -> SplitMap {
    let components: Vec<Polynomial> = map.components().to_vec();
    let s = split(components);
    SplitMap { a: s.a, phi: PolyMap::with_elementary(s.phi.components().to_vec(), map.elementary().to_vec()) }
}

/// Splits polynomial components into the degree-1 coefficients and the rest.
pub fn split(components: Vec<Polynomial>) -> SplitMap {
    let n = components.len();
    let mut a = Mat::zeros(n, n);
    let rest = components
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            let mut others: Vec<Monomial> = Vec::with_capacity(p.terms().len());
            for t in p.terms() {
                match t.powers.iter().position(|&e| e == 1) {
                    Some(j) if t.degree() == 1 => a[(i, j)] = t.coef,
                    _ => others.push(t.clone()),
                }
            }
            Polynomial::from_terms(n, others)
        })
        .collect();
    SplitMap { a, phi: PolyMap::new(rest) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::linalg::mat_from_rows;
    use crate::numerics::ode::{Rk4Work, rk4_step};

    /// The Rossler prototype-4 mask of the reference design.
    fn rossler() -> (Mat<f64>, PolyMap) {
        let phi_linear = mat_from_rows(&[vec![0.0, -1.0, -1.0], vec![1.0, 0.0, 0.0], vec![0.0, 0.5, -0.5]]);
        let mut sq = Polynomial::variable(3, 1).mul(&Polynomial::variable(3, 1));
        sq = sq.scale(-0.5);
        (phi_linear, PolyMap::new(vec![Polynomial::zero(3), Polynomial::zero(3), sq]))
    }

    #[test]
    fn the_expanded_rk4_map_is_one_rk4_step() {
        // A second algorithm: the integrator of the simulator, stepped numerically.
        let (pl, phi) = rossler();
        let h = 0.05;
        let m = integrator_map(pl.as_ref(), &phi, h, Integrator::Rk4, 100_000).unwrap();
        // Only xi3 is nonlinear and it is driven by xi2, whose own equation is linear: the
        // stages compose the square with polynomials of degree 1 then 2, degree 4 in all.
        assert_eq!(m.phi.degree(), 4);
        let mut work = Rk4Work::new(3);
        for x0 in [[0.1, 0.3, 0.0], [1.5, -2.0, 0.7], [-1.8, 2.4, -2.2]] {
            let mut x = x0.to_vec();
            rk4_step(
                |_, s, ds| {
                    for i in 0..3 {
                        ds[i] = (0..3).map(|j| pl[(i, j)] * s[j]).sum::<f64>();
                    }
                    ds[2] += -0.5 * s[1] * s[1];
                },
                0.0,
                h,
                &mut x,
                &mut work,
            );
            let mut y = vec![0.0; 3];
            m.phi.eval_into(&x0, &mut y);
            for i in 0..3 {
                y[i] += (0..3).map(|j| m.a[(i, j)] * x0[j]).sum::<f64>();
                assert!((y[i] - x[i]).abs() < 1e-14 * (1.0 + x[i].abs()), "{x0:?}: {y:?} vs {x:?}");
            }
        }
    }

    #[test]
    fn the_linear_part_is_the_taylor_polynomial_and_euler_and_heun_are_exact() {
        let (pl, phi) = rossler();
        let h = 0.1;
        // RK4 reproduces exp(h Phi) to degree 4: A_h = I + hPhi + (hPhi)^2/2 + (hPhi)^3/6 + (hPhi)^4/24.
        let hp = &pl * h;
        let hp2 = &hp * &hp;
        let hp3 = &hp2 * &hp;
        let hp4 = &hp3 * &hp;
        let id = Mat::<f64>::identity(3, 3);
        let want = &id + &hp + &hp2 * 0.5 + &hp3 * (1.0 / 6.0) + &hp4 * (1.0 / 24.0);
        let m = integrator_map(pl.as_ref(), &phi, h, Integrator::Rk4, 100_000).unwrap();
        assert!((0..3).all(|i| (0..3).all(|j| (m.a[(i, j)] - want[(i, j)]).abs() < 1e-15)));
        // Euler: x + h f(x), so A = I + h Phi and phi_d = h phi.
        let e = integrator_map(pl.as_ref(), &phi, h, Integrator::Euler, 100).unwrap();
        assert!((0..3).all(|i| (0..3).all(|j| (e.a[(i, j)] - (id[(i, j)] + h * pl[(i, j)])).abs() < 1e-16)));
        assert_eq!(e.phi, PolyMap::new(phi.components().iter().map(|p| p.scale(h)).collect()));
        // Heun on the same mask: the square of a linear stage, degree 2.
        let hn = integrator_map(pl.as_ref(), &phi, h, Integrator::Heun, 100).unwrap();
        assert_eq!(hn.phi.degree(), 2);
    }

    /// `x' = x^2`: every stage squares the last, so the degrees are 2^stages (Heun 4, RK4 16),
    /// and the RK4 step's terms are those of a polynomial of degree 16 in one variable.
    #[test]
    fn a_fully_quadratic_field_doubles_its_degree_per_stage() {
        let zero = Mat::<f64>::zeros(1, 1);
        let sq = PolyMap::new(vec![Polynomial::variable(1, 0).mul(&Polynomial::variable(1, 0))]);
        let rk4 = integrator_map(zero.as_ref(), &sq, 0.1, Integrator::Rk4, 1000).unwrap();
        assert_eq!(rk4.phi.degree(), 16);
        assert_eq!(integrator_map(zero.as_ref(), &sq, 0.1, Integrator::Heun, 1000).unwrap().phi.degree(), 4);
        // x+ for x = 0.3 against the stages computed by hand.
        let (h, x) = (0.1f64, 0.3f64);
        let k1 = x * x;
        let k2 = (x + 0.5 * h * k1).powi(2);
        let k3 = (x + 0.5 * h * k2).powi(2);
        let k4 = (x + h * k3).powi(2);
        let want = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        let mut y = [0.0];
        rk4.phi.eval_into(&[x], &mut y);
        assert!((y[0] + rk4.a[(0, 0)] * x - want).abs() < 1e-15, "{} vs {want}", y[0] + rk4.a[(0, 0)] * x);
    }

    #[test]
    fn the_term_limit_is_an_error_not_a_hang() {
        // x' = x^2 has a 16-term RK4 stage k4: a limit of 5 is passed there.
        let zero = Mat::<f64>::zeros(1, 1);
        let sq = PolyMap::new(vec![Polynomial::variable(1, 0).mul(&Polynomial::variable(1, 0))]);
        let e = integrator_map(zero.as_ref(), &sq, 0.1, Integrator::Rk4, 5).unwrap_err();
        assert_eq!(e, MapTooLarge::Terms { limit: 5, component: 1 });
    }
}
