//! Parser for polynomial expressions: numbers, variable names, `+ - * /`, `^` with a
//! non-negative integer exponent, parentheses and unary signs.
//!
//! Division is accepted only by a non-zero constant (`xi2^2/2`); anything that is not a
//! polynomial (a function call, a variable in a denominator, a fractional power) is an error
//! with the 1-based column where it starts. Input is bounded so that hostile strings cannot
//! exhaust the stack, memory or time: see [`MAX_LENGTH`], [`MAX_DEPTH`], [`MAX_DEGREE`],
//! [`MAX_TERMS`] and [`MAX_WORK`]. With these bounds the parser needs well under 64 KiB of stack
//! (it is tested on a 256 KiB thread), and the most expensive accepted expression takes about
//! 20 ms in 200 variables (release build).

use super::expr::{Expr, Func, REFUSED};
use super::polynomial::{Monomial, Polynomial};
use std::fmt;

/// Longest accepted expression, in bytes.
pub const MAX_LENGTH: usize = 4096;
/// Deepest accepted nesting of parentheses and unary signs.
pub const MAX_DEPTH: usize = 64;
/// Highest accepted total degree of the expanded polynomial at any intermediate step (and of any
/// exponent): `((xi1^9)^2)^0` is refused although it denotes 1.
pub const MAX_DEGREE: u32 = 16;
/// Largest accepted number of terms of the expanded polynomial (at any intermediate step).
pub const MAX_TERMS: usize = 4096;
/// Largest accepted expansion work per expression, in monomial operations (one per term
/// produced by a product, a sum or a scaling). Every polynomial of at most [`MAX_TERMS`] terms
/// and degree [`MAX_DEGREE`] written sensibly needs far less; the bound stops expressions that
/// repeat expensive steps (`(..)^7*1*1*1...`) from taking seconds each.
pub const MAX_WORK: usize = 1 << 15;

/// Why an expression is not an acceptable polynomial, and where (1-based byte column).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("column {column}: {message}")]
pub struct ParseError {
    /// 1-based column of the offending token (the length + 1 for "unexpected end").
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    Comma,
    End,
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Tok::Num(v) => write!(f, "number {v}"),
            Tok::Ident(s) => write!(f, "name '{s}'"),
            Tok::Plus => write!(f, "'+'"),
            Tok::Minus => write!(f, "'-'"),
            Tok::Star => write!(f, "'*'"),
            Tok::Slash => write!(f, "'/'"),
            Tok::Caret => write!(f, "'^'"),
            Tok::LParen => write!(f, "'('"),
            Tok::RParen => write!(f, "')'"),
            Tok::Comma => write!(f, "','"),
            Tok::End => write!(f, "end of expression"),
        }
    }
}

fn err(column: usize, message: impl Into<String>) -> ParseError {
    ParseError { column, message: message.into() }
}

/// Splits the input into tokens with their 1-based columns.
fn tokenize(src: &str) -> Result<Vec<(Tok, usize)>, ParseError> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let col = i + 1;
        let single = match c {
            b'+' => Some(Tok::Plus),
            b'-' => Some(Tok::Minus),
            b'/' => Some(Tok::Slash),
            b'^' => Some(Tok::Caret),
            b'(' => Some(Tok::LParen),
            b')' => Some(Tok::RParen),
            b',' => Some(Tok::Comma),
            b'*' if bytes.get(i + 1) == Some(&b'*') => {
                return Err(err(col, "'**' is not accepted; write powers with '^'"));
            }
            b'*' => Some(Tok::Star),
            _ => None,
        };
        if let Some(t) = single {
            out.push((t, col));
            i += 1;
            continue;
        }
        match c {
            b' ' | b'\t' => i += 1,
            b'0'..=b'9' | b'.' => {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                    i += 1;
                }
                if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                    let mut j = i + 1;
                    if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                        j += 1;
                    }
                    if j < bytes.len() && bytes[j].is_ascii_digit() {
                        while j < bytes.len() && bytes[j].is_ascii_digit() {
                            j += 1;
                        }
                        i = j;
                    }
                }
                let text = &src[start..i];
                let v: f64 = text.parse().map_err(|_| err(col, format!("malformed number '{}'", short(text))))?;
                if !v.is_finite() {
                    return Err(err(col, format!("number '{}' is not finite", short(text))));
                }
                out.push((Tok::Num(v), col));
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                out.push((Tok::Ident(src[start..i].to_string()), col));
            }
            _ => {
                let ch = src[i..].chars().next().unwrap_or('?');
                return Err(err(col, format!("unexpected character '{}'", ch.escape_debug())));
            }
        }
    }
    out.push((Tok::End, bytes.len() + 1));
    Ok(out)
}

struct Parser<'a> {
    toks: Vec<(Tok, usize)>,
    pos: usize,
    names: &'a [String],
    depth: usize,
    work: usize,
    first_call: Option<(usize, Func)>,
}

impl Parser<'_> {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos].0
    }

    fn col(&self) -> usize {
        self.toks[self.pos].1
    }

    fn bump(&mut self) -> (Tok, usize) {
        let t = self.toks[self.pos].clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }

    fn nvars(&self) -> usize {
        self.names.len()
    }

    fn check_size(&self, p: &Polynomial, col: usize) -> Result<(), ParseError> {
        if p.terms().len() > MAX_TERMS {
            return Err(err(col, format!("expansion has more than {MAX_TERMS} terms")));
        }
        if p.degree() > MAX_DEGREE {
            return Err(err(col, format!("degree exceeds the limit of {MAX_DEGREE}")));
        }
        if p.terms().iter().any(|t| !t.coef.is_finite()) {
            return Err(err(col, "a coefficient overflows to infinity"));
        }
        Ok(())
    }

    /// Counts `ops` monomial operations against [`MAX_WORK`].
    fn charge(&mut self, ops: usize, col: usize) -> Result<(), ParseError> {
        self.work = self.work.saturating_add(ops);
        if self.work > MAX_WORK {
            return Err(err(
                col,
                format!("expression too expensive to expand (more than {MAX_WORK} monomial operations)"),
            ));
        }
        Ok(())
    }

    /// Refuses a product of `a` and `b` whose expansion would exceed the limits, before it is formed.
    fn check_product(&mut self, a: &Polynomial, b: &Polynomial, col: usize) -> Result<(), ParseError> {
        let pairs = a.terms().len().saturating_mul(b.terms().len());
        if pairs > MAX_TERMS * 4 {
            return Err(err(col, format!("expansion has more than {MAX_TERMS} terms")));
        }
        if a.degree() + b.degree() > MAX_DEGREE {
            return Err(err(col, format!("degree exceeds the limit of {MAX_DEGREE}")));
        }
        self.charge(pairs, col)
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(err(self.col(), format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        Ok(())
    }

    // expr := term (('+' | '-') term)*
    //
    // The terms of a sum are collected and merged once at the end (or whenever the collection
    // grows past 4 * MAX_TERMS), so a long sum written out by hand costs linear, not quadratic, work.
    fn expr(&mut self) -> Result<Val, ParseError> {
        let first = self.term()?;
        let mut pending: Option<Vec<Monomial>> = None;
        let mut calls = first.terms;
        let first = first.poly;
        let mut last_col = self.col();
        loop {
            let col = self.col();
            let sign = match self.peek() {
                Tok::Plus => 1.0,
                Tok::Minus => -1.0,
                _ => break,
            };
            self.bump();
            let rhs = self.term()?;
            self.charge(rhs.poly.terms().len() + rhs.terms.len(), col)?;
            calls.extend(rhs.terms.into_iter().map(|e| if sign < 0.0 { Expr::scale(-1.0, e) } else { e }));
            let terms = pending.get_or_insert_with(|| first.terms().to_vec());
            terms.extend(rhs.poly.terms().iter().map(|t| Monomial { coef: sign * t.coef, powers: t.powers.clone() }));
            if terms.len() > 4 * MAX_TERMS {
                let merged = self.merge(std::mem::take(terms), col)?;
                *terms = merged.terms().to_vec();
            }
            last_col = col;
        }
        let poly = match pending {
            None => first,
            Some(terms) => self.merge(terms, last_col)?,
        };
        Ok(Val { poly, terms: calls })
    }

    /// The canonical sum of `terms`, checked against the limits.
    fn merge(&mut self, terms: Vec<Monomial>, col: usize) -> Result<Polynomial, ParseError> {
        self.charge(terms.len(), col)?;
        let p = Polynomial::from_terms(self.nvars(), terms);
        self.check_size(&p, col)?;
        Ok(p)
    }

    /// `v` as one expression tree (its polynomial part a leaf), charged against the work bound.
    fn tree(&mut self, v: Val, col: usize) -> Result<Expr, ParseError> {
        self.charge(v.poly.terms().len() * (1 + self.nvars()), col)?;
        let Val { poly, terms } = v;
        let mut acc = if terms.is_empty() || !poly.is_zero() { Some(Expr::poly(poly)) } else { None };
        for t in terms {
            acc = Some(match acc {
                None => t,
                Some(a) => Expr::Add(Box::new(a), Box::new(t)),
            });
        }
        Ok(acc.expect("a leaf or a term"))
    }

    /// `v * c` for a constant `c`.
    fn scaled(&mut self, v: Val, c: f64, col: usize) -> Result<Val, ParseError> {
        self.charge(v.poly.terms().len() + v.terms.len(), col)?;
        if c == 0.0 {
            return Ok(Val::poly(Polynomial::zero(self.nvars())));
        }
        let terms = v.terms.into_iter().map(|e| Expr::scale(c, e)).collect();
        Ok(Val { poly: v.poly.scale(c), terms })
    }

    // term := unary (('*' | '/') unary)*
    fn term(&mut self) -> Result<Val, ParseError> {
        let mut acc = self.unary()?;
        loop {
            let col = self.col();
            match self.peek() {
                Tok::Star => {
                    self.bump();
                    let rhs = self.unary()?;
                    acc = match (acc.constant(), rhs.constant()) {
                        (_, Some(c)) if !acc.is_poly() => self.scaled(acc, c, col)?,
                        (Some(c), _) if !rhs.is_poly() => self.scaled(rhs, c, col)?,
                        _ if acc.is_poly() && rhs.is_poly() => {
                            self.check_product(&acc.poly, &rhs.poly, col)?;
                            Val::poly(acc.poly.mul(&rhs.poly))
                        }
                        _ => {
                            let (a, b) = (self.tree(acc, col)?, self.tree(rhs, col)?);
                            Val::call(self.nvars(), Expr::Mul(Box::new(a), Box::new(b)))
                        }
                    };
                }
                Tok::Slash => {
                    self.bump();
                    let rhs_col = self.col();
                    let rhs = self.unary()?;
                    match rhs.constant() {
                        Some(c) if c != 0.0 => acc = self.scaled(acc, 1.0 / c, col)?,
                        Some(_) => return Err(err(rhs_col, "division by zero")),
                        None => {
                            return Err(err(
                                rhs_col,
                                "division by an expression that contains a state is not accepted (1/x is not Lipschitz on a box that contains its pole); divide by constants only",
                            ));
                        }
                    }
                }
                Tok::Num(_) | Tok::Ident(_) | Tok::LParen => {
                    return Err(err(col, "missing operator (write products with '*')"));
                }
                _ => return Ok(acc),
            }
            self.check_size(&acc.poly, col)?;
        }
    }

    // unary := ('-' | '+') unary | power
    fn unary(&mut self) -> Result<Val, ParseError> {
        match self.peek() {
            Tok::Minus => {
                self.enter()?;
                let (_, col) = self.bump();
                let p = self.unary()?;
                let p = self.scaled(p, -1.0, col)?;
                self.depth -= 1;
                Ok(p)
            }
            Tok::Plus => {
                self.enter()?;
                self.bump();
                let p = self.unary()?;
                self.depth -= 1;
                Ok(p)
            }
            _ => self.power(),
        }
    }

    // power := atom ('^' unsigned-integer)?
    fn power(&mut self) -> Result<Val, ParseError> {
        let base = self.atom()?;
        if *self.peek() != Tok::Caret {
            return Ok(base);
        }
        let caret_col = self.col();
        self.bump();
        let (tok, col) = self.bump();
        let e = match tok {
            Tok::Num(v) if v.fract() == 0.0 && v >= 0.0 => v,
            Tok::Num(v) => {
                return Err(err(
                    col,
                    format!("exponent {v} is not a non-negative integer (fractional powers are not Lipschitz at 0)"),
                ));
            }
            Tok::Minus => return Err(err(col, "negative exponents are not accepted (1/x is not Lipschitz near 0)")),
            Tok::LParen => {
                return Err(err(col, "the exponent must be a plain non-negative integer"));
            }
            other => {
                return Err(err(col, format!("expected an integer exponent after '^', found {other}")));
            }
        };
        if *self.peek() == Tok::Caret {
            return Err(err(self.col(), "chained '^' is ambiguous; use parentheses"));
        }
        if e > f64::from(MAX_DEGREE) {
            return Err(err(col, format!("exponent {e} exceeds the limit of {MAX_DEGREE}")));
        }
        let e = e as u32;
        if !base.is_poly() {
            return Ok(match e {
                0 => Val::poly(Polynomial::constant(self.nvars(), 1.0)),
                1 => base,
                _ => {
                    let b = self.tree(base, caret_col)?;
                    Val::call(self.nvars(), Expr::Powi(Box::new(b), e))
                }
            });
        }
        let base = base.poly;
        if base.degree().saturating_mul(e) > MAX_DEGREE {
            return Err(err(caret_col, format!("degree exceeds the limit of {MAX_DEGREE}")));
        }
        let mut acc = Polynomial::constant(self.nvars(), 1.0);
        for _ in 0..e {
            self.check_product(&acc, &base, caret_col)?;
            acc = acc.mul(&base);
            self.check_size(&acc, caret_col)?;
        }
        Ok(Val::poly(acc))
    }

    // atom := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
    fn atom(&mut self) -> Result<Val, ParseError> {
        let (tok, col) = self.bump();
        match tok {
            Tok::Num(v) => Ok(Val::poly(Polynomial::constant(self.nvars(), v))),
            Tok::Ident(name) => {
                if *self.peek() == Tok::LParen {
                    return self.call(&name, col);
                }
                match self.names.iter().position(|n| *n == name) {
                    Some(k) => Ok(Val::poly(Polynomial::variable(self.nvars(), k))),
                    None => Err(err(
                        col,
                        format!("unknown state name '{}' (states are {})", short(&name), state_list(self.names)),
                    )),
                }
            }
            Tok::LParen => {
                self.enter()?;
                let inner = self.expr()?;
                let (close, ccol) = self.bump();
                if close != Tok::RParen {
                    return Err(err(ccol, format!("expected ')' to close the '(' at column {col}, found {close}")));
                }
                self.depth -= 1;
                Ok(inner)
            }
            other => Err(err(col, format!("expected a number, a state name or '(', found {other}"))),
        }
    }

    /// A call of `name` whose name starts at `col` (the '(' is next).
    fn call(&mut self, name: &str, col: usize) -> Result<Val, ParseError> {
        if let Some((_, why)) = REFUSED.iter().find(|(n, _)| *n == name) {
            return Err(err(col, format!("'{name}' is not accepted: {why}")));
        }
        let Some(func) = Func::from_name(name) else {
            let known: Vec<&str> = Func::ALL.iter().map(|f| f.name()).collect();
            return Err(err(
                col,
                format!("unknown function '{}' (the functions are {})", short(name), known.join(", ")),
            ));
        };
        self.first_call.get_or_insert((col, func));
        self.enter()?;
        let open = self.col();
        self.bump();
        let mut args = Vec::new();
        loop {
            args.push((self.expr()?, self.col()));
            let (t, tcol) = self.bump();
            match t {
                Tok::Comma => continue,
                Tok::RParen => break,
                other => {
                    return Err(err(
                        tcol,
                        format!("expected ',' or ')' to close the '(' at column {open}, found {other}"),
                    ));
                }
            }
        }
        self.depth -= 1;
        if args.len() != func.arity() {
            return Err(err(
                col,
                format!(
                    "{}() takes {} argument{}, found {}",
                    func.name(),
                    func.arity(),
                    if func.arity() == 1 { "" } else { "s" },
                    args.len()
                ),
            ));
        }
        if func == Func::Clip {
            match (args[1].0.constant(), args[2].0.constant()) {
                (Some(lo), Some(hi)) if lo <= hi => {}
                (Some(lo), Some(hi)) => {
                    return Err(err(col, format!("clip(x, lo, hi) needs lo <= hi, found lo = {lo}, hi = {hi}")));
                }
                _ => return Err(err(col, "clip(x, lo, hi) needs constant bounds lo and hi")),
            }
        }
        // Constant arguments fold to a constant.
        let consts: Option<Vec<f64>> = args.iter().map(|(a, _)| a.constant()).collect();
        if let Some(c) = consts {
            let v = func.apply(&c);
            if !v.is_finite() {
                return Err(err(col, format!("{}() of constants is not finite", func.name())));
            }
            return Ok(Val::poly(Polynomial::constant(self.nvars(), v)));
        }
        let mut trees = Vec::with_capacity(args.len());
        for (a, acol) in args {
            trees.push(self.tree(a, acol)?);
        }
        Ok(Val::call(self.nvars(), Expr::Call(func, trees)))
    }
}

/// A parsed value: a polynomial plus a sum of terms that contain function calls.
struct Val {
    poly: Polynomial,
    terms: Vec<Expr>,
}

impl Val {
    fn poly(poly: Polynomial) -> Self {
        Self { poly, terms: Vec::new() }
    }

    fn call(nvars: usize, e: Expr) -> Self {
        Self { poly: Polynomial::zero(nvars), terms: vec![e] }
    }

    fn is_poly(&self) -> bool {
        self.terms.is_empty()
    }

    fn constant(&self) -> Option<f64> {
        if self.is_poly() { self.poly.as_constant() } else { None }
    }
}

/// `s` cut to 40 characters for a message.
fn short(s: &str) -> String {
    if s.chars().count() <= 40 { s.to_string() } else { format!("{}...", s.chars().take(40).collect::<String>()) }
}

/// The state names for a message: all of them when there are few, else the first ones.
fn state_list(names: &[String]) -> String {
    const SHOWN: usize = 8;
    let list: Vec<String> = names.iter().take(SHOWN).map(|n| short(n)).collect();
    if names.len() > SHOWN { format!("{}, ... ({} in all)", list.join(", "), names.len()) } else { list.join(", ") }
}

/// Parses `src` into a canonical polynomial in the variables `names` (in that order); a
/// function call is refused ("not a polynomial").
pub fn parse(src: &str, names: &[String]) -> Result<Polynomial, ParseError> {
    let (poly, terms, first_call) = parse_inner(src, names)?;
    match first_call {
        Some((col, f)) if !terms.is_empty() => {
            Err(err(col, format!("not a polynomial: function call '{}(...)'", f.name())))
        }
        _ => Ok(poly),
    }
}

/// Parses `src` into a polynomial part (exact, canonical) and the terms that call elementary
/// functions ([`Func`]), so that `value = poly + sum(terms)`.
pub fn parse_elementary(src: &str, names: &[String]) -> Result<(Polynomial, Vec<Expr>), ParseError> {
    let (poly, terms, _) = parse_inner(src, names)?;
    Ok((poly, terms))
}

type Parsed = (Polynomial, Vec<Expr>, Option<(usize, Func)>);

fn parse_inner(src: &str, names: &[String]) -> Result<Parsed, ParseError> {
    if src.len() > MAX_LENGTH {
        return Err(err(MAX_LENGTH + 1, format!("expression longer than {MAX_LENGTH} bytes")));
    }
    if src.trim().is_empty() {
        return Err(err(1, "empty expression (write 0 for a zero component)"));
    }
    let toks = tokenize(src)?;
    let mut p = Parser { toks, pos: 0, names, depth: 0, work: 0, first_call: None };
    let v = p.expr()?;
    match p.peek() {
        Tok::End => Ok((v.poly, v.terms, p.first_call)),
        Tok::RParen => Err(err(p.col(), "unmatched ')'")),
        Tok::Comma => Err(err(p.col(), "',' outside a function call")),
        other => Err(err(p.col(), format!("unexpected {other}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xi() -> Vec<String> {
        vec!["xi1".into(), "xi2".into(), "xi3".into()]
    }

    #[test]
    fn rossler_term() {
        let p = parse("-0.5*xi2^2", &xi()).unwrap();
        assert_eq!(p.terms().len(), 1);
        assert_eq!(p.terms()[0].coef, -0.5);
        assert_eq!(p.terms()[0].powers, vec![0, 2, 0]);
    }

    #[test]
    fn unary_minus_binds_looser_than_power() {
        let p = parse("-xi1^2", &xi()).unwrap();
        assert_eq!(p.eval(&[3.0, 0.0, 0.0]), -9.0);
    }

    #[test]
    fn expansion_of_square() {
        // (xi1 + 2 xi2)^2 = xi1^2 + 4 xi1 xi2 + 4 xi2^2
        let p = parse("(xi1 + 2*xi2)^2", &xi()).unwrap();
        assert_eq!(p.terms().len(), 3);
        assert_eq!(p.eval(&[1.0, 1.0, 0.0]), 9.0);
    }

    #[test]
    fn errors_have_columns() {
        assert_eq!(parse("xi1 * * xi2", &xi()).unwrap_err().column, 7);
        assert_eq!(parse("sin(xi1)", &xi()).unwrap_err().column, 1);
        assert_eq!(parse("xi1 + y", &xi()).unwrap_err().column, 7);
        assert_eq!(parse("xi1^0.5", &xi()).unwrap_err().column, 5);
        assert_eq!(parse("1/xi1", &xi()).unwrap_err().column, 3);
        assert_eq!(parse("(xi1", &xi()).unwrap_err().column, 5);
    }

    #[test]
    fn depth_is_bounded() {
        let deep = format!("{}xi1{}", "(".repeat(200), ")".repeat(200));
        let e = parse(&deep, &xi()).unwrap_err();
        assert!(e.message.contains("nesting"), "{e}");
        let minus = format!("{}xi1", "-".repeat(500));
        assert!(parse(&minus, &xi()).unwrap_err().message.contains("nesting"));
    }
}
