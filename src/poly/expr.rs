//! Elementary-function terms of the mask nonlinearity: `abs`, `min`, `max`, `clip`, `tanh`,
//! `sin`, `cos` and `exp` composed with polynomials (docs/method.md §13).
//!
//! A component of `phi` is a polynomial (kept exact, see [`super::Polynomial`]) plus a sum of
//! [`Expr`] terms, each of which contains at least one function call. Every term has
//!
//! - a value ([`Expr::eval`]), computed in a fixed order that the generated C code repeats
//!   operation for operation ([`Expr::to_c`]), so the two agree bit for bit;
//! - a gradient at a point ([`Expr::gradient`]) with a flag that says whether the point is
//!   off every kink (only then is the forward-mode gradient the derivative);
//! - a rigorous enclosure of its gradient over a box ([`Expr::gradient_interval`]): forward
//!   mode over intervals, with the generalised (Clarke) derivative at kinks, e.g. `[-1, 1]` for
//!   `abs` at 0. It contains Clarke's generalised gradient at every point of the box, which is
//!   what a Lipschitz bound needs.

use super::polynomial::Polynomial;
use crate::numerics::interval::Interval;
use std::fmt::{self, Write as _};

/// An elementary function a design may call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func {
    /// `abs(u)`.
    Abs,
    /// `min(u, v)`.
    Min,
    /// `max(u, v)`.
    Max,
    /// `clip(u, lo, hi) = min(max(u, lo), hi)` with constant `lo <= hi`.
    Clip,
    /// `tanh(u)`.
    Tanh,
    /// `sin(u)`.
    Sin,
    /// `cos(u)`.
    Cos,
    /// `exp(u)`.
    Exp,
}

impl Func {
    /// Every function a design may call.
    pub const ALL: [Self; 8] =
        [Self::Abs, Self::Min, Self::Max, Self::Clip, Self::Tanh, Self::Sin, Self::Cos, Self::Exp];

    /// Its name in an expression.
    pub fn name(self) -> &'static str {
        match self {
            Self::Abs => "abs",
            Self::Min => "min",
            Self::Max => "max",
            Self::Clip => "clip",
            Self::Tanh => "tanh",
            Self::Sin => "sin",
            Self::Cos => "cos",
            Self::Exp => "exp",
        }
    }

    /// The function called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Self::Min | Self::Max => 2,
            Self::Clip => 3,
            _ => 1,
        }
    }

    /// The C99 `<math.h>` function that computes it (`clip` is written with `fmin`/`fmax`).
    fn c_name(self) -> &'static str {
        match self {
            Self::Abs => "fabs",
            Self::Min => "fmin",
            Self::Max => "fmax",
            Self::Clip => "fmin",
            Self::Tanh => "tanh",
            Self::Sin => "sin",
            Self::Cos => "cos",
            Self::Exp => "exp",
        }
    }

    /// Its value (the order of operations is the one [`Expr::to_c`] writes).
    pub fn apply(self, a: &[f64]) -> f64 {
        match self {
            Self::Abs => a[0].abs(),
            Self::Min => a[0].min(a[1]),
            Self::Max => a[0].max(a[1]),
            Self::Clip => a[0].max(a[1]).min(a[2]),
            Self::Tanh => a[0].tanh(),
            Self::Sin => a[0].sin(),
            Self::Cos => a[0].cos(),
            Self::Exp => a[0].exp(),
        }
    }
}

/// Names a design may not call, each with the reason.
pub const REFUSED: [(&str, &str); 8] = [
    ("sqrt", "sqrt is not Lipschitz on a box that contains 0 (its derivative is unbounded there)"),
    ("log", "log is not defined at 0 and not Lipschitz near it"),
    ("ln", "ln is not defined at 0 and not Lipschitz near it"),
    ("log10", "log10 is not defined at 0 and not Lipschitz near it"),
    ("tan", "tan has poles at pi/2 + k pi and is not Lipschitz near them"),
    ("sign", "sign is discontinuous at 0, so it has no Lipschitz constant"),
    ("pow", "write integer powers with '^' (fractional powers are not Lipschitz at 0)"),
    ("inv", "1/x is not Lipschitz on a box that contains 0"),
];

/// A polynomial inside an expression, with its exact partial derivatives.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// The polynomial.
    pub poly: Polynomial,
    grad: Vec<Polynomial>,
}

impl Leaf {
    /// The leaf `p` with its derivatives.
    pub fn new(poly: Polynomial) -> Self {
        let grad = (0..poly.nvars()).map(|k| poly.derivative(k)).collect();
        Self { poly, grad }
    }
}

/// An expression tree over the states that contains at least one elementary function.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A polynomial subexpression.
    Poly(Box<Leaf>),
    /// `c * e`.
    Scale(f64, Box<Expr>),
    /// `a + b`.
    Add(Box<Expr>, Box<Expr>),
    /// `a * b`.
    Mul(Box<Expr>, Box<Expr>),
    /// `e ^ n`.
    Powi(Box<Expr>, u32),
    /// A function call (for `clip`, the bounds are constant polynomials).
    Call(Func, Vec<Expr>),
}

/// The C99 helper that computes [`powi_binary`] operation for operation.
pub const POWI_C: &str = "static double cm_powi(double a, int b)\n{\n    double r = 1.0;\n    for (;;) {\n        if (b & 1) {\n            r *= a;\n        }\n        b /= 2;\n        if (b == 0) {\n            break;\n        }\n        a *= a;\n    }\n    return r;\n}\n";

/// `a^b` by binary powering, as `__powidf2` (Rust's `powi` at a run-time exponent) and the
/// generated C's `cm_powi` do it.
pub fn powi_binary(mut a: f64, mut b: u32) -> f64 {
    let mut r = 1.0;
    loop {
        if b & 1 == 1 {
            r *= a;
        }
        b /= 2;
        if b == 0 {
            return r;
        }
        a *= a;
    }
}

/// The value of a polynomial leaf, in the order the C code writes it: `0.0 + t1 + t2 + ...`,
/// each term `coef * f1 * f2 ...` with `x^2 = x*x`, `x^3 = x*x*x` and higher powers by
/// [`powi_binary`].
fn leaf_value(p: &Polynomial, x: &[f64]) -> f64 {
    let mut acc = 0.0;
    for t in p.terms() {
        let mut v = t.coef;
        for (k, &e) in t.powers.iter().enumerate().filter(|(_, e)| **e > 0) {
            let xk = x[k];
            v *= match e {
                1 => xk,
                2 => xk * xk,
                3 => xk * xk * xk,
                _ => powi_binary(xk, e),
            };
        }
        acc += v;
    }
    acc
}

/// `x[k]^e` in C as the time loops compute it: `x*x` and `x*x*x` for squares and cubes, the
/// binary powering `cm_powi` ([`POWI_C`]) above.
pub fn c_power(x: &str, k: usize, e: u32) -> String {
    match e {
        1 => format!("{x}[{k}]"),
        2 => format!("{x}[{k}] * {x}[{k}]"),
        3 => format!("{x}[{k}] * {x}[{k}] * {x}[{k}]"),
        _ => format!("cm_powi({x}[{k}], {e})"),
    }
}

/// A finite double as a C literal that reads back to the same bits (shortest round-trip digits
/// in exponent form, e.g. `3.342857142857143e0`).
pub fn c_literal(v: f64) -> String {
    let s = format!("{v:e}");
    if s.contains('e') { s } else { format!("{s}e0") }
}

impl Expr {
    /// The polynomial `p` as an expression.
    pub fn poly(p: Polynomial) -> Self {
        Self::Poly(Box::new(Leaf::new(p)))
    }

    /// `c * e`, folding a scale of a scale into one factor (`c * (d * e) = (c d) * e` up to
    /// rounding of the factor).
    pub fn scale(c: f64, e: Self) -> Self {
        match e {
            Self::Scale(d, inner) => Self::Scale(c * d, inner),
            e => Self::Scale(c, Box::new(e)),
        }
    }

    /// Value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            Self::Poly(l) => leaf_value(&l.poly, x),
            Self::Scale(c, e) => c * e.eval(x),
            Self::Add(a, b) => a.eval(x) + b.eval(x),
            Self::Mul(a, b) => a.eval(x) * b.eval(x),
            Self::Powi(e, n) => powi_binary(e.eval(x), *n),
            Self::Call(f, args) => {
                let mut v = [0.0; 3];
                for (vi, a) in v.iter_mut().zip(args) {
                    *vi = a.eval(x);
                }
                f.apply(&v)
            }
        }
    }

    /// Value and gradient at `x` (gradient added into `grad`, scaled by `w`). Returns the
    /// value and whether `x` is off every kink of the term (an `abs` at 0, a tie of `min` or
    /// `max`, `clip` at a bound); only then is the result the derivative.
    pub fn gradient(&self, x: &[f64], w: f64, grad: &mut [f64]) -> (f64, bool) {
        match self {
            Self::Poly(l) => {
                for (g, d) in grad.iter_mut().zip(&l.grad) {
                    if !d.is_zero() {
                        *g += w * d.eval(x);
                    }
                }
                (leaf_value(&l.poly, x), true)
            }
            Self::Scale(c, e) => {
                let (v, s) = e.gradient(x, w * c, grad);
                (c * v, s)
            }
            Self::Add(a, b) => {
                let (va, sa) = a.gradient(x, w, grad);
                let (vb, sb) = b.gradient(x, w, grad);
                (va + vb, sa && sb)
            }
            Self::Mul(a, b) => {
                let (va, vb) = (a.eval(x), b.eval(x));
                let (_, sa) = a.gradient(x, w * vb, grad);
                let (_, sb) = b.gradient(x, w * va, grad);
                (va * vb, sa && sb)
            }
            Self::Powi(e, n) => {
                let v = e.eval(x);
                let d = f64::from(*n) * powi_binary(v, n - 1);
                let (_, s) = e.gradient(x, w * d, grad);
                (powi_binary(v, *n), s)
            }
            Self::Call(f, args) => {
                let u = args[0].eval(x);
                let (d, kink) = match f {
                    Func::Abs => (if u >= 0.0 { 1.0 } else { -1.0 }, u == 0.0),
                    Func::Tanh => (1.0 - u.tanh() * u.tanh(), false),
                    Func::Sin => (u.cos(), false),
                    Func::Cos => (-u.sin(), false),
                    Func::Exp => (u.exp(), false),
                    Func::Min | Func::Max => {
                        let v = args[1].eval(x);
                        let first = if *f == Func::Min { u <= v } else { u >= v };
                        let (_, s) = args[if first { 0 } else { 1 }].gradient(x, w, grad);
                        return (f.apply(&[u, v]), s && u != v);
                    }
                    Func::Clip => {
                        let (lo, hi) = (args[1].eval(x), args[2].eval(x));
                        let inside = u > lo && u < hi;
                        let s = if inside { args[0].gradient(x, w, grad).1 } else { true };
                        return (f.apply(&[u, lo, hi]), s && u != lo && u != hi);
                    }
                };
                let (_, s) = args[0].gradient(x, w * d, grad);
                (f.apply(&[u]), s && !kink)
            }
        }
    }

    /// A rigorous enclosure of the value over the box `x`.
    pub fn eval_interval(&self, x: &[Interval]) -> Interval {
        let mut scratch = vec![Interval::point(0.0); x.len()];
        self.gradient_interval(x, &mut scratch)
    }

    /// Rigorous enclosures of the value and (written into `grad`, one per variable) of the
    /// gradient over the box `x`; at kinks the gradient enclosure contains Clarke's
    /// generalised gradient.
    pub fn gradient_interval(&self, x: &[Interval], grad: &mut [Interval]) -> Interval {
        let n = x.len();
        let zero = Interval::point(0.0);
        match self {
            Self::Poly(l) => {
                for (g, d) in grad.iter_mut().zip(&l.grad) {
                    *g = if d.is_zero() { zero } else { d.eval_interval(x) };
                }
                l.poly.eval_interval(x)
            }
            Self::Scale(c, e) => {
                let c = Interval::point(*c);
                let v = e.gradient_interval(x, grad);
                grad.iter_mut().for_each(|g| *g = c * *g);
                c * v
            }
            Self::Add(a, b) => {
                let mut gb = vec![zero; n];
                let v = a.gradient_interval(x, grad) + b.gradient_interval(x, &mut gb);
                grad.iter_mut().zip(&gb).for_each(|(g, h)| *g = *g + *h);
                v
            }
            Self::Mul(a, b) => {
                let mut gb = vec![zero; n];
                let (va, vb) = (a.gradient_interval(x, grad), b.gradient_interval(x, &mut gb));
                grad.iter_mut().zip(&gb).for_each(|(g, h)| *g = vb * *g + va * *h);
                va * vb
            }
            Self::Powi(e, k) => {
                let v = e.gradient_interval(x, grad);
                let d = Interval::point(f64::from(*k)) * v.powi(k - 1);
                grad.iter_mut().for_each(|g| *g = d * *g);
                v.powi(*k)
            }
            Self::Call(f, args) => {
                let u = args[0].gradient_interval(x, grad);
                let (value, d) = match f {
                    Func::Abs => {
                        let d = if u.lo > 0.0 {
                            Interval::point(1.0)
                        } else if u.hi < 0.0 {
                            Interval::point(-1.0)
                        } else {
                            Interval::new(-1.0, 1.0)
                        };
                        (u.abs(), d)
                    }
                    Func::Tanh => {
                        let t = u.tanh();
                        let d = Interval::point(1.0) - t.powi(2);
                        (t, Interval::new(d.lo.max(0.0), d.hi.min(1.0)))
                    }
                    Func::Sin => (u.sin(), u.cos()),
                    Func::Cos => (u.cos(), -u.sin()),
                    Func::Exp => {
                        let e = u.exp();
                        (e, e)
                    }
                    Func::Min | Func::Max => {
                        let mut gv = vec![zero; n];
                        let v = args[1].gradient_interval(x, &mut gv);
                        let (first_only, second_only, value) = if *f == Func::Min {
                            (u.hi < v.lo, v.hi < u.lo, u.min(v))
                        } else {
                            (u.lo > v.hi, v.lo > u.hi, u.max(v))
                        };
                        for (g, h) in grad.iter_mut().zip(&gv) {
                            *g = if first_only {
                                *g
                            } else if second_only {
                                *h
                            } else {
                                g.hull(*h)
                            };
                        }
                        return value;
                    }
                    Func::Clip => {
                        let mut scratch = vec![zero; n];
                        let lo = args[1].gradient_interval(x, &mut scratch);
                        let hi = args[2].gradient_interval(x, &mut scratch);
                        let value = u.max(lo).min(hi);
                        if u.hi < lo.lo || u.lo > hi.hi {
                            grad.iter_mut().for_each(|g| *g = zero);
                        } else if !(u.lo > lo.hi && u.hi < hi.lo) {
                            grad.iter_mut().for_each(|g| *g = g.hull(zero));
                        }
                        return value;
                    }
                };
                grad.iter_mut().for_each(|g| *g = d * *g);
                value
            }
        }
    }

    /// Variables the term depends on (sorted, 0-based).
    pub fn variables_used(&self, nvars: usize) -> Vec<usize> {
        let mut used = vec![false; nvars];
        self.mark(&mut used);
        (0..nvars).filter(|&k| used[k]).collect()
    }

    fn mark(&self, used: &mut [bool]) {
        match self {
            Self::Poly(l) => l.poly.variables_used().into_iter().for_each(|k| used[k] = true),
            Self::Scale(_, e) | Self::Powi(e, _) => e.mark(used),
            Self::Add(a, b) | Self::Mul(a, b) => {
                a.mark(used);
                b.mark(used);
            }
            Self::Call(_, args) => args.iter().for_each(|a| a.mark(used)),
        }
    }

    /// The term in scaled coordinates: `e'(y) = e(y_1 / s_1, .., y_n / s_n)`, exact on the
    /// polynomial coefficients.
    pub fn substitute_scaled(&self, s: &[f64]) -> Self {
        match self {
            Self::Poly(l) => Self::poly(l.poly.substitute_scaled(s)),
            Self::Scale(c, e) => Self::Scale(*c, Box::new(e.substitute_scaled(s))),
            Self::Add(a, b) => Self::Add(Box::new(a.substitute_scaled(s)), Box::new(b.substitute_scaled(s))),
            Self::Mul(a, b) => Self::Mul(Box::new(a.substitute_scaled(s)), Box::new(b.substitute_scaled(s))),
            Self::Powi(e, n) => Self::Powi(Box::new(e.substitute_scaled(s)), *n),
            Self::Call(f, args) => Self::Call(*f, args.iter().map(|a| a.substitute_scaled(s)).collect()),
        }
    }

    /// Whether the term (or a polynomial power inside it) needs the C helper `cm_powi`.
    pub fn needs_powi(&self) -> bool {
        match self {
            Self::Poly(l) => l.poly.terms().iter().any(|t| t.powers.iter().any(|&e| e > 3)),
            Self::Powi(..) => true,
            Self::Scale(_, e) => e.needs_powi(),
            Self::Add(a, b) | Self::Mul(a, b) => a.needs_powi() || b.needs_powi(),
            Self::Call(_, args) => args.iter().any(Expr::needs_powi),
        }
    }

    /// A C99 expression (with `<math.h>`) that computes [`Expr::eval`] operation for
    /// operation, reading the states from the array `x`.
    pub fn to_c(&self, x: &str) -> String {
        match self {
            Self::Poly(l) => {
                let mut acc = "0.0".to_string();
                for t in l.poly.terms() {
                    let mut v = c_literal(t.coef);
                    for (k, &e) in t.powers.iter().enumerate().filter(|(_, e)| **e > 0) {
                        v = format!("({v} * ({}))", c_power(x, k, e));
                    }
                    acc = format!("({acc} + {v})");
                }
                acc
            }
            Self::Scale(c, e) => format!("({} * {})", c_literal(*c), e.to_c(x)),
            Self::Add(a, b) => format!("({} + {})", a.to_c(x), b.to_c(x)),
            Self::Mul(a, b) => format!("({} * {})", a.to_c(x), b.to_c(x)),
            Self::Powi(e, n) => format!("cm_powi({}, {n})", e.to_c(x)),
            Self::Call(Func::Clip, args) => {
                format!("fmin(fmax({}, {}), {})", args[0].to_c(x), args[1].to_c(x), args[2].to_c(x))
            }
            Self::Call(f, args) => {
                let a: Vec<String> = args.iter().map(|a| a.to_c(x)).collect();
                format!("{}({})", f.c_name(), a.join(", "))
            }
        }
    }

    /// A displayable form with `names` for the variables, e.g. `-3*abs(x + 1)`.
    pub fn display<'a>(&'a self, names: &'a [String]) -> ExprDisplay<'a> {
        ExprDisplay { expr: self, names }
    }
}

/// Formats an [`Expr`] with the given variable names.
pub struct ExprDisplay<'a> {
    expr: &'a Expr,
    names: &'a [String],
}

impl fmt::Display for ExprDisplay<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = String::new();
        write_expr(&mut s, self.expr, self.names);
        f.write_str(&s)
    }
}

fn write_expr(out: &mut String, e: &Expr, names: &[String]) {
    match e {
        Expr::Poly(l) => {
            let text = l.poly.display(names).to_string();
            if l.poly.terms().len() > 1 {
                let _ = write!(out, "({text})");
            } else {
                out.push_str(&text);
            }
        }
        Expr::Scale(c, inner) => {
            if *c == -1.0 {
                out.push('-');
            } else {
                let _ = write!(out, "{c}*");
            }
            write_expr(out, inner, names);
        }
        Expr::Add(a, b) => {
            out.push('(');
            write_expr(out, a, names);
            out.push_str(" + ");
            write_expr(out, b, names);
            out.push(')');
        }
        Expr::Mul(a, b) => {
            write_expr(out, a, names);
            out.push('*');
            write_expr(out, b, names);
        }
        Expr::Powi(inner, n) => {
            out.push('(');
            write_expr(out, inner, names);
            let _ = write!(out, ")^{n}");
        }
        Expr::Call(func, args) => {
            let _ = write!(out, "{}(", func.name());
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                match a {
                    Expr::Poly(l) => {
                        let _ = write!(out, "{}", l.poly.display(names));
                    }
                    a => write_expr(out, a, names),
                }
            }
            out.push(')');
        }
    }
}
