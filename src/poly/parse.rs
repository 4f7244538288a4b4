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
    fn expr(&mut self) -> Result<Polynomial, ParseError> {
        let first = self.term()?;
        let mut pending: Option<Vec<Monomial>> = None;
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
            self.charge(rhs.terms().len(), col)?;
            let terms = pending.get_or_insert_with(|| first.terms().to_vec());
            terms.extend(rhs.terms().iter().map(|t| Monomial { coef: sign * t.coef, powers: t.powers.clone() }));
            if terms.len() > 4 * MAX_TERMS {
                let merged = self.merge(std::mem::take(terms), col)?;
                *terms = merged.terms().to_vec();
            }
            last_col = col;
        }
        match pending {
            None => Ok(first),
            Some(terms) => self.merge(terms, last_col),
        }
    }

    /// The canonical sum of `terms`, checked against the limits.
    fn merge(&mut self, terms: Vec<Monomial>, col: usize) -> Result<Polynomial, ParseError> {
        self.charge(terms.len(), col)?;
        let p = Polynomial::from_terms(self.nvars(), terms);
        self.check_size(&p, col)?;
        Ok(p)
    }

    // term := unary (('*' | '/') unary)*
    fn term(&mut self) -> Result<Polynomial, ParseError> {
        let mut acc = self.unary()?;
        loop {
            let col = self.col();
            match self.peek() {
                Tok::Star => {
                    self.bump();
                    let rhs = self.unary()?;
                    self.check_product(&acc, &rhs, col)?;
                    acc = acc.mul(&rhs);
                }
                Tok::Slash => {
                    self.bump();
                    let rhs_col = self.col();
                    let rhs = self.unary()?;
                    match rhs.as_constant() {
                        Some(c) if c != 0.0 => {
                            self.charge(acc.terms().len(), col)?;
                            acc = acc.scale(1.0 / c);
                        }
                        Some(_) => return Err(err(rhs_col, "division by zero")),
                        None => {
                            return Err(err(
                                rhs_col,
                                "not a polynomial: division by an expression that contains a state",
                            ));
                        }
                    }
                }
                Tok::Num(_) | Tok::Ident(_) | Tok::LParen => {
                    return Err(err(col, "missing operator (write products with '*')"));
                }
                _ => return Ok(acc),
            }
            self.check_size(&acc, col)?;
        }
    }

    // unary := ('-' | '+') unary | power
    fn unary(&mut self) -> Result<Polynomial, ParseError> {
        match self.peek() {
            Tok::Minus => {
                self.enter()?;
                let (_, col) = self.bump();
                let p = self.unary()?;
                self.charge(p.terms().len(), col)?;
                self.depth -= 1;
                Ok(p.scale(-1.0))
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
    fn power(&mut self) -> Result<Polynomial, ParseError> {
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
                return Err(err(col, format!("not a polynomial: exponent {v} is not a non-negative integer")));
            }
            Tok::Minus => return Err(err(col, "not a polynomial: negative exponent")),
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
        if base.degree().saturating_mul(e) > MAX_DEGREE {
            return Err(err(caret_col, format!("degree exceeds the limit of {MAX_DEGREE}")));
        }
        let mut acc = Polynomial::constant(self.nvars(), 1.0);
        for _ in 0..e {
            self.check_product(&acc, &base, caret_col)?;
            acc = acc.mul(&base);
            self.check_size(&acc, caret_col)?;
        }
        Ok(acc)
    }

    // atom := number | name | '(' expr ')'
    fn atom(&mut self) -> Result<Polynomial, ParseError> {
        let (tok, col) = self.bump();
        match tok {
            Tok::Num(v) => Ok(Polynomial::constant(self.nvars(), v)),
            Tok::Ident(name) => {
                if *self.peek() == Tok::LParen {
                    return Err(err(col, format!("not a polynomial: function call '{name}(...)'")));
                }
                match self.names.iter().position(|n| *n == name) {
                    Some(k) => Ok(Polynomial::variable(self.nvars(), k)),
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

/// Parses `src` into a canonical polynomial in the variables `names` (in that order).
pub fn parse(src: &str, names: &[String]) -> Result<Polynomial, ParseError> {
    if src.len() > MAX_LENGTH {
        return Err(err(MAX_LENGTH + 1, format!("expression longer than {MAX_LENGTH} bytes")));
    }
    if src.trim().is_empty() {
        return Err(err(1, "empty expression (write 0 for a zero component)"));
    }
    let toks = tokenize(src)?;
    let mut p = Parser { toks, pos: 0, names, depth: 0, work: 0 };
    let poly = p.expr()?;
    match p.peek() {
        Tok::End => Ok(poly),
        Tok::RParen => Err(err(p.col(), "unmatched ')'")),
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
