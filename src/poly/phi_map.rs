//! The mask nonlinearity as a map: per component a polynomial plus elementary-function terms,
//! its Jacobian and its compiled evaluation for time loops.

use super::expr::Expr;
use super::polynomial::Polynomial;
use crate::numerics::interval::Interval;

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

    /// Every elementary-function term with its component, in component order.
    pub fn elementary_terms(&self) -> impl Iterator<Item = (usize, &Expr)> {
        self.elementary.iter().enumerate().flat_map(|(i, ts)| ts.iter().map(move |e| (i, e)))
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
        let elementary = phi.elementary_terms().map(|(i, e)| (i, e.clone())).collect();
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
