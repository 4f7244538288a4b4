//! Property tests of the `phi` expression parser ([`chaosmask::poly::parse`]), and the
//! deterministic tests of its length, depth, degree and term bounds. (Its expansion-work cap and
//! the worst-case design built on it are pinned in tests/input_limits.rs.)
//!
//! The claims:
//!
//! - the parser, given any string (token soup, arbitrary Unicode and lossy-decoded bytes,
//!   damaged valid expressions, huge and tiny numbers, expressions around the length bound, deep
//!   and random nesting), returns a polynomial with finite non-zero coefficients within the
//!   documented bounds ([`MAX_DEGREE`], [`MAX_TERMS`]), or a
//!   [`ParseError`] whose column lies in `1..=len + 1`; it never panics, and the nesting bound
//!   [`MAX_DEPTH`] keeps it within a 256 KiB stack; the length bound [`MAX_LENGTH`] and the
//!   depth bound are exact;
//! - for random valid expressions, the parsed polynomial evaluates like the expression tree it
//!   was printed from (an independent oracle), to 1e-9 relative to the sum of the absolute values
//!   of the tree's terms (`|p(x) - e(x)| <= 1e-9 * |e|(|x|)`).
//!
//! Case count: each property runs the number of cases in the environment variable
//! `CHAOSMASK_PROPTEST_CASES` when it is set, otherwise a default chosen so that each test takes
//! a few seconds at most in `cargo test --release` on two cores. For a long run:
//!
//! ```text
//! CHAOSMASK_PROPTEST_CASES=50000 cargo test --release --test properties_phi
//! ```
//!
//! Seed: the cases come from the fixed seed `SEED` (tests/common/props.rs), so a run of the test
//! suite (and CI) is reproducible; a failure found there fails again on every machine. To explore
//! other cases, set `CHAOSMASK_PROPTEST_SEED` to another integer, or to `random`:
//!
//! ```text
//! CHAOSMASK_PROPTEST_SEED=random CHAOSMASK_PROPTEST_CASES=50000 cargo test --release --test properties_phi
//! ```
//!
//! Failing cases are printed with their input and are not persisted to disk. The configuration
//! and the checks of one input shared with the other input tests are in tests/common/props.rs.

use crate::common;

use chaosmask::poly::{self, MAX_DEGREE, MAX_DEPTH, MAX_LENGTH, MAX_TERMS, ParseError, Polynomial};
use common::props::{SMALL_STACK, TIME_LIMIT, config, names, on_stack, panic_message, show, xi};
use proptest::prelude::*;
use proptest::sample::{Index, select};
use proptest::test_runner::TestCaseError;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

/// Default cases of each expression property; each then takes at most about 2 s in
/// `cargo test --release` on two busy cores (most take well under 1 s).
const PHI_CASES: u32 = 8192;

/// Parses `src` in the variables `xi1, xi2, xi3` and checks the outcome is a polynomial within
/// the bounds or a clean error with a column in `1..=len + 1`.
fn check_phi(src: &str) -> Result<Result<Polynomial, ParseError>, TestCaseError> {
    let names = xi();
    let started = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| poly::parse(src, &names)));
    let elapsed = started.elapsed();
    let outcome = match result {
        Ok(outcome) => outcome,
        Err(p) => {
            return Err(TestCaseError::fail(format!(
                "poly::parse panicked ({}) on {}",
                panic_message(p.as_ref()),
                show(src.as_bytes())
            )));
        }
    };
    prop_assert!(elapsed < TIME_LIMIT, "poly::parse took {elapsed:?} on {}", show(src.as_bytes()));
    match &outcome {
        Ok(p) => {
            prop_assert_eq!(p.nvars(), 3);
            prop_assert!(p.terms().iter().all(|t| t.coef.is_finite() && t.coef != 0.0), "bad coefficient in {p:?}");
            prop_assert!(p.degree() <= MAX_DEGREE);
            prop_assert!(p.terms().len() <= MAX_TERMS);
        }
        Err(e) => {
            prop_assert!(
                (1..=src.len() + 1).contains(&e.column),
                "column {} outside 1..={} for {}: {e}",
                e.column,
                src.len() + 1,
                show(src.as_bytes())
            );
            prop_assert!(!e.message.is_empty());
            prop_assert!(!e.message.contains('\n') && e.message.len() <= 500, "unclean message {:?}", e.message);
        }
    }
    Ok(outcome)
}

// ---------------------------------------------------------------------------------------------
// Phi expressions: properties.
// ---------------------------------------------------------------------------------------------

/// Tokens, valid and broken, for random expressions.
const TOKENS: &[&str] = &[
    "xi1",
    "xi2",
    "xi3",
    "xi4",
    "y",
    "e",
    "E",
    "sin",
    "(",
    ")",
    "(",
    ")",
    "+",
    "-",
    "*",
    "/",
    "^",
    "**",
    "0",
    "1",
    "2",
    "16",
    "17",
    "0.5",
    "1e308",
    "1e999",
    "1e-999",
    "5e-324",
    "1.2.3",
    ".",
    "1e",
    "1e+",
    " ",
    "\t",
    "\n",
    "é",
    "\u{0}",
    "\u{1F4A5}",
    "^-1",
    "^0.5",
    "^(2)",
    "^^",
    "//",
    ",",
    "=",
    "xi1^16",
    "(xi1+xi2+xi3)^16",
    "99999999999999999999999999",
    "-0",
    "0/0",
    "/0",
];

fn token_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(select(TOKENS), 0..48).prop_map(|t| t.concat())
}

/// An expression tree for the oracle property.
#[derive(Clone, Debug)]
enum Expr {
    Num(f64),
    Var(usize),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    Div(Box<Expr>, f64),
    Neg(Box<Expr>),
    Pow(Box<Expr>, u32),
}

fn expr_tree() -> impl Strategy<Value = Expr> {
    let num = prop_oneof![0.0f64..10.0, select(&[0.0, 1.0, 2.0, 0.5, 0.25, 1e-3, 3.0, 7.0][..])];
    let leaf = prop_oneof![num.prop_map(Expr::Num), (0usize..3).prop_map(Expr::Var)];
    leaf.prop_recursive(4, 40, 2, |inner| {
        let divisor = prop_oneof![0.1f64..10.0, select(&[1.0, 2.0, 4.0, 0.5, 3.0][..])];
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Add(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Sub(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Mul(Box::new(a), Box::new(b))),
            (inner.clone(), divisor).prop_map(|(a, c)| Expr::Div(Box::new(a), c)),
            inner.clone().prop_map(|a| Expr::Neg(Box::new(a))),
            (inner, 0u32..4).prop_map(|(a, e)| Expr::Pow(Box::new(a), e)),
        ]
    })
}

/// An upper bound on the degree of the polynomial an expression denotes.
fn degree_bound(e: &Expr) -> u32 {
    match e {
        Expr::Num(_) => 0,
        Expr::Var(_) => 1,
        Expr::Add(a, b) | Expr::Sub(a, b) => degree_bound(a).max(degree_bound(b)),
        Expr::Mul(a, b) => degree_bound(a) + degree_bound(b),
        Expr::Div(a, _) | Expr::Neg(a) => degree_bound(a),
        Expr::Pow(a, k) => degree_bound(a) * k,
    }
}

/// An upper bound on the degree of every intermediate polynomial the parser forms for `e`
/// (the parser refuses an intermediate degree above [`MAX_DEGREE`], so `(((xi1^3)^3)^2)^0` is
/// refused although it denotes 1; `a^k` peaks at `k deg a`).
fn peak_degree(e: &Expr) -> u32 {
    let own = degree_bound(e);
    match e {
        Expr::Num(_) | Expr::Var(_) => own,
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) => own.max(peak_degree(a)).max(peak_degree(b)),
        Expr::Div(a, _) | Expr::Neg(a) | Expr::Pow(a, _) => own.max(peak_degree(a)),
    }
}

fn eval(e: &Expr, x: &[f64]) -> f64 {
    match e {
        Expr::Num(v) => *v,
        Expr::Var(k) => x[*k],
        Expr::Add(a, b) => eval(a, x) + eval(b, x),
        Expr::Sub(a, b) => eval(a, x) - eval(b, x),
        Expr::Mul(a, b) => eval(a, x) * eval(b, x),
        Expr::Div(a, c) => eval(a, x) / c,
        Expr::Neg(a) => -eval(a, x),
        Expr::Pow(a, k) => eval(a, x).powi(*k as i32),
    }
}

/// The expression evaluated with every sign made positive: a bound on the sum of the absolute
/// values of the expanded terms, the scale of the rounding error of any evaluation order.
fn magnitude(e: &Expr, x: &[f64]) -> f64 {
    match e {
        Expr::Num(v) => v.abs(),
        Expr::Var(k) => x[*k].abs(),
        Expr::Add(a, b) | Expr::Sub(a, b) => magnitude(a, x) + magnitude(b, x),
        Expr::Mul(a, b) => magnitude(a, x) * magnitude(b, x),
        Expr::Div(a, c) => magnitude(a, x) / c.abs(),
        Expr::Neg(a) => magnitude(a, x),
        Expr::Pow(a, k) => magnitude(a, x).powi(*k as i32),
    }
}

fn prec(e: &Expr) -> u8 {
    match e {
        Expr::Add(..) | Expr::Sub(..) => 1,
        Expr::Mul(..) | Expr::Div(..) => 2,
        Expr::Neg(_) => 3,
        Expr::Pow(..) => 4,
        Expr::Num(_) | Expr::Var(_) => 5,
    }
}

fn number(v: f64, exp_form: bool) -> String {
    if exp_form { format!("{v:e}") } else { format!("{v}") }
}

/// Prints `e` in the parser's syntax, parenthesised where precedence requires.
fn render(e: &Expr, min_prec: u8, spaced: bool, out: &mut String) {
    let paren = prec(e) < min_prec;
    if paren {
        out.push('(');
    }
    let op = |out: &mut String, o: &str| {
        if spaced {
            out.push(' ');
            out.push_str(o);
            out.push(' ');
        } else {
            out.push_str(o);
        }
    };
    match e {
        Expr::Num(v) => out.push_str(&number(*v, v.to_bits() % 2 == 1)),
        Expr::Var(k) => out.push_str(&format!("xi{}", k + 1)),
        Expr::Add(a, b) => {
            render(a, 1, spaced, out);
            op(out, "+");
            render(b, 2, spaced, out);
        }
        Expr::Sub(a, b) => {
            render(a, 1, spaced, out);
            op(out, "-");
            render(b, 2, spaced, out);
        }
        Expr::Mul(a, b) => {
            render(a, 2, spaced, out);
            op(out, "*");
            render(b, 3, spaced, out);
        }
        Expr::Div(a, c) => {
            render(a, 2, spaced, out);
            op(out, "/");
            out.push_str(&number(*c, false));
        }
        Expr::Neg(a) => {
            out.push('-');
            render(a, 3, spaced, out);
        }
        Expr::Pow(a, k) => {
            render(a, 5, spaced, out);
            out.push('^');
            out.push_str(&k.to_string());
        }
    }
    if paren {
        out.push(')');
    }
}

fn printed(e: &Expr, spaced: bool) -> String {
    let mut s = String::new();
    render(e, 0, spaced, &mut s);
    s
}

/// Character-level damage to a valid expression.
#[derive(Clone, Debug)]
enum Damage {
    Delete(Index),
    Insert(Index, &'static str),
    Duplicate(Index, Index),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        any::<Index>().prop_map(Damage::Delete),
        (any::<Index>(), select(TOKENS)).prop_map(|(i, t)| Damage::Insert(i, t)),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Damage::Duplicate(a, b)),
    ]
}

fn apply_damage(s: &str, d: &Damage) -> String {
    let mut chars: Vec<char> = s.chars().collect();
    match d {
        Damage::Delete(i) => {
            if !chars.is_empty() {
                chars.remove(i.index(chars.len()));
            }
        }
        Damage::Insert(i, t) => {
            let at = i.index(chars.len() + 1);
            chars.splice(at..at, t.chars());
        }
        Damage::Duplicate(a, b) => {
            if !chars.is_empty() {
                let (a, b) = (a.index(chars.len()), b.index(chars.len()));
                let (lo, hi) = (a.min(b), a.max(b) + 1);
                let piece: Vec<char> = chars[lo..hi].to_vec();
                chars.splice(hi..hi, piece);
            }
        }
    }
    chars.into_iter().collect()
}

/// Shapes of deeply nested expressions, with the nesting level the parser counts.
#[derive(Clone, Copy, Debug)]
enum Nest {
    Parens,
    Minus,
    Plus,
    MinusParens,
    PowParens,
    Unclosed,
}

fn nested(shape: Nest, d: usize) -> (String, usize, bool) {
    match shape {
        Nest::Parens => (format!("{}xi1{}", "(".repeat(d), ")".repeat(d)), d, true),
        Nest::Minus => (format!("{}xi1", "-".repeat(d)), d, true),
        Nest::Plus => (format!("{}xi2", "+".repeat(d)), d, true),
        Nest::MinusParens => (format!("{}xi3{}", "-(".repeat(d), ")".repeat(d)), 2 * d, true),
        Nest::PowParens => (format!("{}xi1{}", "(".repeat(d), ")^1".repeat(d)), d, true),
        Nest::Unclosed => (format!("{}xi1", "(".repeat(d)), d, d == 0),
    }
}

proptest! {
    #![proptest_config(config(PHI_CASES))]

    /// Random token sequences, valid and broken.
    #[test]
    fn phi_token_soup_is_parsed_or_refused_cleanly(src in token_soup()) {
        let _ = check_phi(&src)?;
    }

    /// Arbitrary strings (any Unicode, control characters, lossy-decoded random bytes).
    #[test]
    fn phi_arbitrary_strings_are_parsed_or_refused_cleanly(src in prop_oneof![
        any::<String>(),
        "\\PC{0,80}",
        prop::collection::vec(any::<u8>(), 0..120).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        let _ = check_phi(&src)?;
    }

    /// Valid expressions with a few characters deleted, inserted or duplicated.
    #[test]
    fn phi_damaged_expressions_are_parsed_or_refused_cleanly(
        e in expr_tree(),
        spaced in any::<bool>(),
        damages in prop::collection::vec(damage(), 1..4),
    ) {
        let mut src = printed(&e, spaced);
        for d in &damages {
            src = apply_damage(&src, d);
        }
        let _ = check_phi(&src)?;
    }

    /// Huge and tiny numbers as coefficients and exponents: never a non-finite coefficient.
    #[test]
    fn phi_huge_numbers_are_parsed_or_refused_cleanly(
        a in select(&["1e308", "1.7976931348623157e308", "1e309", "1e-308", "5e-324", "1e-999", "0", "2", "1e154"][..]),
        b in select(&["1e308", "5e-324", "1e-320", "0.0", "3", "1e160"][..]),
        e in select(&["0", "1", "2", "16", "17", "1e1", "2.0", "99999999999999999999", "1e999", "18446744073709551616", "4294967297"][..]),
        digits in 1usize..2000,
        template in 0usize..9,
    ) {
        let long = "9".repeat(digits);
        let src = match template {
            0 => format!("{a}*xi1^{e}"),
            1 => format!("({a}*xi1 + {b})^{e}"),
            2 => format!("{a}*{b}*xi2"),
            3 => format!("{a}/{b}*xi3"),
            4 => format!("xi1/{b} - {a}*xi1"),
            5 => format!("{long}*xi1 + {long}"),
            6 => format!("0.{long}*xi2^{e}"),
            7 => format!("{a}^{e} + xi1"),
            _ => format!("({a}*xi1 - {a}*xi1 + {b})*{a}"),
        };
        let _ = check_phi(&src)?;
    }

    /// Expressions around and far beyond the length bound: the bound is exact.
    #[test]
    fn phi_length_bound_is_exact(n in prop_oneof![MAX_LENGTH - 64..=MAX_LENGTH + 64, MAX_LENGTH + 1..200_000], kind in 0usize..4) {
        let src = match kind {
            0 => format!("xi1{}", " ".repeat(n - 3)),
            1 => {
                let mut s = "1".to_string();
                while s.len() + 2 <= n {
                    s.push_str("+1");
                }
                s.push_str(&" ".repeat(n - s.len()));
                s
            }
            2 => "x".repeat(n),
            _ => "(".repeat(n),
        };
        prop_assert_eq!(src.len(), n);
        let outcome = check_phi(&src)?;
        if n > MAX_LENGTH {
            let e = outcome.expect_err("over-long expressions are refused");
            prop_assert_eq!(e.column, MAX_LENGTH + 1);
            prop_assert!(e.message.contains("longer than"), "{}", e);
        } else if kind < 2 {
            prop_assert!(outcome.is_ok(), "{:?}", outcome);
        }
    }

    /// Deep nesting (up to thousands of levels) on a 256 KiB stack: the depth bound is exact and
    /// the parser never overflows the stack.
    #[test]
    fn phi_deep_nesting_never_overflows_a_small_stack(
        shape in select(&[Nest::Parens, Nest::Minus, Nest::Plus, Nest::MinusParens, Nest::PowParens, Nest::Unclosed][..]),
        d in prop_oneof![0usize..=2 * MAX_DEPTH, 0usize..6000],
    ) {
        let (src, levels, valid) = nested(shape, d);
        on_stack(SMALL_STACK, move || {
            let outcome = check_phi(&src)?;
            if src.len() > MAX_LENGTH {
                let e = outcome.expect_err("over-long");
                prop_assert!(e.message.contains("longer than"), "{}", e);
            } else if levels > MAX_DEPTH {
                let e = outcome.expect_err("too deep");
                prop_assert!(e.message.contains("nesting deeper than"), "{}", e);
            } else if valid {
                prop_assert!(outcome.is_ok(), "{:?} for {:?}", outcome, src);
            } else {
                prop_assert!(outcome.is_err());
            }
            Ok(())
        })?;
    }

    /// Random mixtures of parentheses and signs on a 256 KiB stack.
    #[test]
    fn phi_random_nesting_never_overflows_a_small_stack(
        opens in prop::collection::vec(0u8..3, 0..3000),
        closes in 0usize..3000,
    ) {
        let mut src: String = opens.iter().map(|o| match o { 0 => '(', 1 => '-', _ => '+' }).collect();
        src.push_str("xi1");
        src.push_str(&")".repeat(closes));
        on_stack(SMALL_STACK, move || check_phi(&src).map(|_| ()))?;
    }

    /// The oracle: a valid random expression parses, and its polynomial evaluates like the
    /// expression tree at random points.
    #[test]
    fn phi_parsed_polynomial_matches_the_expression_tree(
        e in expr_tree().prop_filter("degree at most 8 at every step", |e| peak_degree(e) <= 8),
        spaced in any::<bool>(),
        points in prop::collection::vec(prop::collection::vec(-3.0f64..3.0, 3), 1..5),
    ) {
        let src = printed(&e, spaced);
        prop_assume!(src.len() <= MAX_LENGTH);
        let p = match check_phi(&src)? {
            Ok(p) => p,
            Err(err) => return Err(TestCaseError::fail(format!("valid expression {src:?} refused: {err}"))),
        };
        prop_assert!(p.degree() <= degree_bound(&e), "degree {} > bound {} for {src:?}", p.degree(), degree_bound(&e));
        for x in &points {
            let want = eval(&e, x);
            let scale = magnitude(&e, x);
            let got = p.eval(x);
            prop_assert!(
                (got - want).abs() <= 1e-9 * scale + 1e-300,
                "{src:?} at {x:?}: polynomial {got}, tree {want} (scale {scale})"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Phi expressions: the bounds, deterministically.
// ---------------------------------------------------------------------------------------------

fn parse3(src: &str) -> Result<Polynomial, ParseError> {
    poly::parse(src, &xi())
}

#[test]
fn expression_length_depth_and_degree_bounds_are_exact() {
    let at_limit = format!("xi1{}", " ".repeat(MAX_LENGTH - 3));
    assert!(parse3(&at_limit).is_ok());
    let e = parse3(&format!("{at_limit} ")).unwrap_err();
    assert_eq!(e.column, MAX_LENGTH + 1);
    let deep = |d: usize| format!("{}xi1{}", "(".repeat(d), ")".repeat(d));
    assert!(parse3(&deep(MAX_DEPTH)).is_ok());
    assert!(parse3(&deep(MAX_DEPTH + 1)).unwrap_err().message.contains("nesting deeper than 64"));
    assert!(parse3(&format!("{}xi1", "-".repeat(MAX_DEPTH))).is_ok());
    assert!(parse3(&format!("{}xi1", "-".repeat(MAX_DEPTH + 1))).is_err());
    assert_eq!(parse3("xi1^16").unwrap().degree(), MAX_DEGREE);
    assert!(parse3("xi1^17").unwrap_err().message.contains("exceeds the limit of 16"));
    assert!(parse3("(xi1^4)^5").unwrap_err().message.contains("degree exceeds"));
    assert!(parse3("xi1^8*xi2^9").unwrap_err().message.contains("degree exceeds"));
    // The limit holds at every step: degree 16 on the way to 1 is accepted, 18 is not.
    let one = parse3("((xi1^4)^4)^0").unwrap();
    assert_eq!((one.degree(), one.eval(&[3.0, 0.0, 0.0])), (0, 1.0));
    let e = parse3("(((xi1^3)^3)^2)^0").unwrap_err();
    assert!(e.message.contains("degree exceeds") && e.column == 13, "{e}");
    assert!(parse3("xi1^99999999999999999999").unwrap_err().message.contains("exceeds the limit"));
    assert!(parse3("1e308*1e308*xi1").unwrap_err().message.contains("overflows"));
    assert!(parse3("xi1/1e-320").unwrap_err().message.contains("overflows"));
    assert!(parse3("1e308*xi1 + 1e308*xi1").unwrap_err().message.contains("overflows"));
}

#[test]
fn expression_term_count_is_bounded() {
    // (a1 + .. + a8 + 1)^8 has C(16, 8) = 12870 terms.
    let src = format!("({} + 1)^8", names(8).join(" + "));
    let e = poly::parse(&src, &names(8)).unwrap_err();
    assert!(e.message.contains(&format!("more than {MAX_TERMS} terms")), "{e}");
    // (a1 + .. + a8)^7 has C(14, 7) = 3432 terms and is accepted.
    let p = poly::parse(&format!("({})^7", names(8).join("+")), &names(8)).unwrap();
    assert_eq!(p.terms().len(), 3432);
}
