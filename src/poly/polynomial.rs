//! Polynomials in canonical form, polynomial maps, their Jacobians and compiled evaluation.

use super::expr::Expr;
use crate::numerics::interval::Interval;
use std::collections::BTreeMap;
use std::fmt;

/// One term `coef * prod_k x_k^powers[k]`; `powers.len()` is the number of variables.
#[derive(Clone, Debug, PartialEq)]
pub struct Monomial {
    /// The coefficient (never zero in a canonical polynomial).
    pub coef: f64,
    /// The exponent of each variable.
    pub powers: Vec<u32>,
}

impl Monomial {
    /// Total degree of the term.
    pub fn degree(&self) -> u32 {
        self.powers.iter().sum()
    }

    /// Value of the term at `x` (`x.len()` must equal the number of variables).
    pub fn eval(&self, x: &[f64]) -> f64 {
        let mut v = self.coef;
        for (&p, &xi) in self.powers.iter().zip(x) {
            if p > 0 {
                v *= xi.powi(p as i32);
            }
        }
        v
    }

    /// A rigorous enclosure of the term over the box `x` (outward-rounded interval arithmetic).
    pub fn eval_interval(&self, x: &[Interval]) -> Interval {
        let mut v = Interval::point(self.coef);
        for (&p, xi) in self.powers.iter().zip(x) {
            if p > 0 {
                v = v * xi.powi(p);
            }
        }
        v
    }
}

/// A polynomial in `nvars` real variables, kept in canonical form.
#[derive(Clone, Debug, PartialEq)]
pub struct Polynomial {
    nvars: usize,
    terms: Vec<Monomial>,
}

impl Polynomial {
    /// The zero polynomial in `nvars` variables.
    pub fn zero(nvars: usize) -> Self {
        Self { nvars, terms: Vec::new() }
    }

    /// The constant polynomial `c`.
    pub fn constant(nvars: usize, c: f64) -> Self {
        Self::from_terms(nvars, vec![Monomial { coef: c, powers: vec![0; nvars] }])
    }

    /// The polynomial `x_k` (the k-th variable, 0-based).
    pub fn variable(nvars: usize, k: usize) -> Self {
        let mut powers = vec![0; nvars];
        powers[k] = 1;
        Self::from_terms(nvars, vec![Monomial { coef: 1.0, powers }])
    }

    /// Builds a canonical polynomial from arbitrary terms (merges like terms, drops zeros).
    pub fn from_terms(nvars: usize, terms: Vec<Monomial>) -> Self {
        let mut map: BTreeMap<Vec<u32>, f64> = BTreeMap::new();
        for t in terms {
            debug_assert_eq!(t.powers.len(), nvars);
            *map.entry(t.powers).or_insert(0.0) += t.coef;
        }
        let terms =
            map.into_iter().filter(|(_, c)| *c != 0.0).map(|(powers, coef)| Monomial { coef, powers }).collect();
        Self { nvars, terms }
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.nvars
    }

    /// The canonical terms (sorted by exponent vector, no zero coefficients).
    pub fn terms(&self) -> &[Monomial] {
        &self.terms
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// Total degree (0 for constants and for the zero polynomial).
    pub fn degree(&self) -> u32 {
        self.terms.iter().map(Monomial::degree).max().unwrap_or(0)
    }

    /// The constant value, if the polynomial has no variable terms.
    pub fn as_constant(&self) -> Option<f64> {
        match self.terms.as_slice() {
            [] => Some(0.0),
            [t] if t.degree() == 0 => Some(t.coef),
            _ => None,
        }
    }

    /// Indices of the variables that occur with a non-zero exponent.
    pub fn variables_used(&self) -> Vec<usize> {
        (0..self.nvars).filter(|&k| self.terms.iter().any(|t| t.powers[k] > 0)).collect()
    }

    /// Value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms.iter().map(|t| t.eval(x)).sum()
    }

    /// A rigorous enclosure of the polynomial's range over the box `x`.
    pub fn eval_interval(&self, x: &[Interval]) -> Interval {
        self.terms.iter().fold(Interval::point(0.0), |acc, t| acc + t.eval_interval(x))
    }

    /// The exact partial derivative with respect to variable `k`.
    pub fn derivative(&self, k: usize) -> Self {
        let terms = self
            .terms
            .iter()
            .filter(|t| t.powers[k] > 0)
            .map(|t| {
                let mut powers = t.powers.clone();
                powers[k] -= 1;
                Monomial { coef: t.coef * f64::from(t.powers[k]), powers }
            })
            .collect();
        Self::from_terms(self.nvars, terms)
    }

    /// Sum of two polynomials in the same variables.
    pub fn add(&self, other: &Self) -> Self {
        let terms = self.terms.iter().chain(&other.terms).cloned().collect();
        Self::from_terms(self.nvars, terms)
    }

    /// `self * c`.
    pub fn scale(&self, c: f64) -> Self {
        let terms = self.terms.iter().map(|t| Monomial { coef: t.coef * c, powers: t.powers.clone() }).collect();
        Self::from_terms(self.nvars, terms)
    }

    /// Product of two polynomials.
    pub fn mul(&self, other: &Self) -> Self {
        let mut terms = Vec::with_capacity(self.terms.len() * other.terms.len());
        for a in &self.terms {
            for b in &other.terms {
                let powers = a.powers.iter().zip(&b.powers).map(|(p, q)| p + q).collect();
                terms.push(Monomial { coef: a.coef * b.coef, powers });
            }
        }
        Self::from_terms(self.nvars, terms)
    }

    /// Returns `q` with `q(y) = p(y_1 / s_1, .., y_n / s_n)` (exact on the coefficients).
    pub fn substitute_scaled(&self, s: &[f64]) -> Self {
        assert_eq!(s.len(), self.nvars, "one scale per variable");
        let terms = self
            .terms
            .iter()
            .map(|t| {
                let mut coef = t.coef;
                for (&p, &sk) in t.powers.iter().zip(s) {
                    coef /= sk.powi(p as i32);
                }
                Monomial { coef, powers: t.powers.clone() }
            })
            .collect();
        Self::from_terms(self.nvars, terms)
    }
}

/// Formats the polynomial with the given variable names, e.g. `-0.5*xi2^2 + xi1`.
pub struct Display<'a> {
    poly: &'a Polynomial,
    names: &'a [String],
}

impl Polynomial {
    /// A displayable form using `names` for the variables.
    pub fn display<'a>(&'a self, names: &'a [String]) -> Display<'a> {
        Display { poly: self, names }
    }
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.poly.terms.is_empty() {
            return write!(f, "0");
        }
        // Highest degree first reads more naturally.
        let mut terms: Vec<&Monomial> = self.poly.terms.iter().collect();
        terms.sort_by_key(|t| std::cmp::Reverse(t.degree()));
        for (i, t) in terms.iter().enumerate() {
            let (sign, mag) = if t.coef < 0.0 { ("-", -t.coef) } else { ("+", t.coef) };
            if i == 0 {
                if sign == "-" {
                    write!(f, "-")?;
                }
            } else {
                write!(f, " {sign} ")?;
            }
            let mut factors: Vec<String> = Vec::new();
            if mag != 1.0 || t.degree() == 0 {
                factors.push(format!("{mag}"));
            }
            for (k, &p) in t.powers.iter().enumerate() {
                match p {
                    0 => {}
                    1 => factors.push(self.names[k].clone()),
                    _ => factors.push(format!("{}^{p}", self.names[k])),
                }
            }
            write!(f, "{}", factors.join("*"))?;
        }
        Ok(())
    }
}

/// The mask nonlinearity `phi: R^n -> R^n`: per component, an exact polynomial plus a sum of
/// elementary-function terms ([`Expr`]; none for a polynomial mask).
#[derive(Clone, Debug, PartialEq)]
pub struct PolyMap {
    components: Vec<Polynomial>,
    elementary: Vec<Vec<Expr>>,
}

impl PolyMap {
    /// The polynomial map with these components, which must all be in `components.len()` variables.
    pub fn new(components: Vec<Polynomial>) -> Self {
        let n = components.len();
        Self::with_elementary(components, vec![Vec::new(); n])
    }

    /// The map `phi_i = components[i] + sum(elementary[i])`.
    pub fn with_elementary(components: Vec<Polynomial>, elementary: Vec<Vec<Expr>>) -> Self {
        let n = components.len();
        assert!(components.iter().all(|p| p.nvars() == n), "phi must map R^n to R^n");
        assert_eq!(elementary.len(), n, "one list of elementary terms per component");
        Self { components, elementary }
    }

    /// Number of states (inputs = outputs).
    pub fn dim(&self) -> usize {
        self.components.len()
    }

    /// The polynomial part of each component.
    pub fn components(&self) -> &[Polynomial] {
        &self.components
    }

    /// The elementary-function terms of each component (all empty for a polynomial map).
    pub fn elementary(&self) -> &[Vec<Expr>] {
        &self.elementary
    }

    /// True when no component has an elementary-function term.
    pub fn is_polynomial(&self) -> bool {
        self.elementary.iter().all(Vec::is_empty)
    }

    /// Writes `phi(x)` into `out`.
    pub fn eval_into(&self, x: &[f64], out: &mut [f64]) {
        for ((o, p), e) in out.iter_mut().zip(&self.components).zip(&self.elementary) {
            *o = p.eval(x) + e.iter().map(|t| t.eval(x)).sum::<f64>();
        }
    }

    /// Highest total degree of the polynomial parts.
    pub fn degree(&self) -> u32 {
        self.components.iter().map(Polynomial::degree).max().unwrap_or(0)
    }

    /// The Jacobian: exact polynomial entries plus the elementary terms' forward-mode gradients.
    pub fn jacobian(&self) -> Jacobian {
        let n = self.dim();
        let entries = self.components.iter().map(|p| (0..n).map(|k| p.derivative(k)).collect()).collect();
        Jacobian { entries, elementary: self.elementary.clone() }
    }

    /// Rows whose component is not identically zero (the structured LMI's `E_out`).
    pub fn active_rows(&self) -> Vec<usize> {
        (0..self.dim()).filter(|&i| !self.components[i].is_zero() || !self.elementary[i].is_empty()).collect()
    }

    /// Variables that occur in any component (the structured LMI's `E_in`).
    pub fn active_inputs(&self) -> Vec<usize> {
        let n = self.dim();
        let mut used = vec![false; n];
        for p in &self.components {
            for k in p.variables_used() {
                used[k] = true;
            }
        }
        for k in self.elementary.iter().flatten().flat_map(|e| e.variables_used(n)) {
            used[k] = true;
        }
        (0..n).filter(|&k| used[k]).collect()
    }

    /// `phi'(y) = S phi(S^-1 y)` for diagonal `S = diag(s)`: the mask nonlinearity in scaled
    /// coordinates `y = S x`, transformed exactly on the coefficients.
    pub fn scaled(&self, s: &[f64]) -> Self {
        let components = self.components.iter().zip(s).map(|(p, &si)| p.substitute_scaled(s).scale(si)).collect();
        let elementary = self
            .elementary
            .iter()
            .zip(s)
            .map(|(terms, &si)| terms.iter().map(|e| Expr::scale(si, e.substitute_scaled(s))).collect())
            .collect();
        Self::with_elementary(components, elementary)
    }

    /// Component `i` as parsed, with `names` for the variables (`poly + term + ...`).
    pub fn component_text(&self, i: usize, names: &[String]) -> String {
        let poly = &self.components[i];
        let mut parts: Vec<String> = Vec::new();
        if !poly.is_zero() || self.elementary[i].is_empty() {
            parts.push(poly.display(names).to_string());
        }
        parts.extend(self.elementary[i].iter().map(|e| e.display(names).to_string()));
        parts.join(" + ").replace("+ -", "- ")
    }
}

/// A [`PolyMap`] flattened for fast repeated evaluation in a time loop: one list of terms with
/// their factors, integer powers by multiplication, then the elementary terms. Same values as
/// [`PolyMap::eval_into`] up to rounding.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledPolyMap {
    dim: usize,
    /// (component, coefficient, first factor, end of factors)
    terms: Vec<(usize, f64, usize, usize)>,
    /// (variable, power >= 1)
    factors: Vec<(usize, u32)>,
    /// (component, term)
    elementary: Vec<(usize, Expr)>,
}

impl CompiledPolyMap {
    /// Flattens `phi`.
    pub fn new(phi: &PolyMap) -> Self {
        let mut terms = Vec::new();
        let mut factors = Vec::new();
        for (i, p) in phi.components().iter().enumerate() {
            for t in p.terms() {
                let start = factors.len();
                factors.extend(t.powers.iter().enumerate().filter(|(_, e)| **e > 0).map(|(k, e)| (k, *e)));
                terms.push((i, t.coef, start, factors.len()));
            }
        }
        let elementary =
            phi.elementary().iter().enumerate().flat_map(|(i, ts)| ts.iter().map(move |e| (i, e.clone()))).collect();
        Self { dim: phi.dim(), terms, factors, elementary }
    }

    /// Writes `phi(x)` into `out`.
    #[inline]
    pub fn eval_into(&self, x: &[f64], out: &mut [f64]) {
        out[..self.dim].iter_mut().for_each(|o| *o = 0.0);
        self.eval_add(x, out);
    }

    /// Adds `phi(x)` to `out` (the time loop's form: no zeroing pass, no temporary): the
    /// polynomial terms in order, then the elementary terms in order.
    #[inline]
    pub fn eval_add(&self, x: &[f64], out: &mut [f64]) {
        for &(i, coef, a, b) in &self.terms {
            let mut v = coef;
            for &(k, e) in &self.factors[a..b] {
                let xk = x[k];
                v *= match e {
                    1 => xk,
                    2 => xk * xk,
                    3 => xk * xk * xk,
                    _ => xk.powi(e as i32),
                };
            }
            out[i] += v;
        }
        for (i, e) in &self.elementary {
            out[*i] += e.eval(x);
        }
    }
}

/// The Jacobian of a [`PolyMap`]: exact polynomial entries plus the elementary terms.
#[derive(Clone, Debug, PartialEq)]
pub struct Jacobian {
    entries: Vec<Vec<Polynomial>>,
    elementary: Vec<Vec<Expr>>,
}

impl Jacobian {
    /// Dimension n of the n x n Jacobian.
    pub fn dim(&self) -> usize {
        self.entries.len()
    }

    /// Entry `(i, k)` of the polynomial part.
    pub fn entry(&self, i: usize, k: usize) -> &Polynomial {
        &self.entries[i][k]
    }

    /// True when every entry is a polynomial (no elementary terms).
    pub fn is_polynomial(&self) -> bool {
        self.elementary.iter().all(Vec::is_empty)
    }

    /// Writes the Jacobian at `x` into `out` (row-major, n*n).
    pub fn eval_into(&self, x: &[f64], out: &mut [f64]) {
        self.eval_smooth(x, out);
    }

    /// Writes the Jacobian at `x` into `out` and returns whether `x` is off every kink of the
    /// elementary terms (only then is `out` the derivative of `phi`; between kinks it always is).
    pub fn eval_smooth(&self, x: &[f64], out: &mut [f64]) -> bool {
        let n = self.dim();
        for i in 0..n {
            for k in 0..n {
                out[i * n + k] = self.entries[i][k].eval(x);
            }
        }
        let mut smooth = true;
        for (i, terms) in self.elementary.iter().enumerate() {
            for e in terms {
                smooth &= e.gradient(x, 1.0, &mut out[i * n..(i + 1) * n]).1;
            }
        }
        smooth
    }

    /// Highest degree of any polynomial entry (0 means the polynomial part is constant, 1 that
    /// it is affine); see [`Jacobian::is_polynomial`] for the rest.
    pub fn degree(&self) -> u32 {
        self.entries.iter().flatten().map(Polynomial::degree).max().unwrap_or(0)
    }

    /// Variables the Jacobian depends on.
    pub fn variables_used(&self) -> Vec<usize> {
        let n = self.dim();
        let mut used = vec![false; n];
        for p in self.entries.iter().flatten() {
            for k in p.variables_used() {
                used[k] = true;
            }
        }
        for k in self.elementary.iter().flatten().flat_map(|e| e.variables_used(n)) {
            used[k] = true;
        }
        (0..n).filter(|&k| used[k]).collect()
    }

    /// Rigorous enclosures of every entry over the box `x` (row-major); at kinks of the
    /// elementary terms they contain Clarke's generalised Jacobian.
    pub fn eval_interval(&self, x: &[Interval]) -> Vec<Interval> {
        let n = self.dim();
        let mut out: Vec<Interval> = self.entries.iter().flatten().map(|p| p.eval_interval(x)).collect();
        let mut g = vec![Interval::point(0.0); n];
        for (i, terms) in self.elementary.iter().enumerate() {
            for e in terms {
                e.gradient_interval(x, &mut g);
                for k in 0..n {
                    out[i * n + k] = out[i * n + k] + g[k];
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::parse::parse;
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (1..=n).map(|i| format!("x{i}")).collect()
    }

    #[test]
    fn compiled_map_evaluates_as_written() {
        // phi = (3 x1^2 x2 - x2^3 + 7, -0.5 x3^5 x1, 0): by hand at x = (2, -1, 0.5),
        // phi1 = 3*4*(-1) - (-1) + 7 = -4, phi2 = -0.5 * (1/32) * 2 = -1/32, phi3 = 0.
        let n = names(3);
        let phi = PolyMap::new(vec![
            parse("3*x1^2*x2 - x2^3 + 7", &n).unwrap(),
            parse("-0.5*x3^5*x1", &n).unwrap(),
            parse("0", &n).unwrap(),
        ]);
        let c = CompiledPolyMap::new(&phi);
        let x = [2.0, -1.0, 0.5];
        let mut out = [f64::NAN; 3];
        c.eval_into(&x, &mut out);
        assert_eq!(out, [-4.0, -1.0 / 32.0, 0.0]);
        let mut acc = [1.0, 2.0, 3.0];
        c.eval_add(&x, &mut acc);
        assert_eq!(acc, [-3.0, 2.0 - 1.0 / 32.0, 3.0]);
    }

    #[test]
    fn derivative_of_cubic_by_hand() {
        // p = 3 x1^2 x2 - x2^3 + 7  ->  dp/dx1 = 6 x1 x2,  dp/dx2 = 3 x1^2 - 3 x2^2
        let p = parse("3*x1^2*x2 - x2^3 + 7", &names(2)).unwrap();
        let d1 = p.derivative(0);
        let d2 = p.derivative(1);
        for &(a, b) in &[(1.0, 2.0), (-0.5, 3.0), (2.5, -1.25)] {
            assert_eq!(d1.eval(&[a, b]), 6.0 * a * b);
            assert!((d2.eval(&[a, b]) - (3.0 * a * a - 3.0 * b * b)).abs() < 1e-12);
        }
    }

    #[test]
    fn scaled_map_matches_definition() {
        // phi'(y) = S phi(S^-1 y) checked pointwise.
        let phi = PolyMap::new(vec![
            parse("x1*x2 - x3^2", &names(3)).unwrap(),
            parse("0", &names(3)).unwrap(),
            parse("-0.5*x2^2 + 2*x1", &names(3)).unwrap(),
        ]);
        let s = [1.0, 2.0, 0.01];
        let scaled = phi.scaled(&s);
        let y = [0.3, -1.7, 4.0];
        let x: Vec<f64> = y.iter().zip(&s).map(|(a, b)| a / b).collect();
        let mut fx = [0.0; 3];
        let mut fy = [0.0; 3];
        phi.eval_into(&x, &mut fx);
        scaled.eval_into(&y, &mut fy);
        for i in 0..3 {
            assert!((fy[i] - s[i] * fx[i]).abs() <= 1e-12 * (1.0 + fy[i].abs()), "component {i}");
        }
    }
}
