//! Polynomials in canonical form.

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

#[cfg(test)]
mod tests {
    use super::super::parse::parse;

    fn names(n: usize) -> Vec<String> {
        (1..=n).map(|i| format!("x{i}")).collect()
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
}
