//! Property tests of the elementary functions in `phi` ([`chaosmask::poly::parse_elementary`],
//! [`chaosmask::poly::Expr`]; docs/method.md §13). The claims:
//!
//! - any string built from the grammar's tokens, function names (known, refused and unknown),
//!   commas and damage is parsed or refused with a column in `1..=len + 1`, never a panic, on a
//!   256 KiB stack and within the time limit; nested calls are bounded by [`MAX_DEPTH`];
//! - for random valid expressions with calls, the parsed component evaluates like the tree it
//!   was printed from (a direct evaluator in this file, the independent oracle), to 1e-9 of the
//!   tree's rounding scale;
//! - the interval enclosures are sound: at random points of a random box, the value and, off the
//!   kinks, the forward-mode gradient lie inside [`Expr::eval_interval`] and
//!   [`Expr::gradient_interval`]; and the forward-mode gradient agrees with central differences.
//!
//! Cases and seed as in tests/properties_phi.rs (`CHAOSMASK_PROPTEST_CASES`,
//! `CHAOSMASK_PROPTEST_SEED`, tests/common/props.rs).

use crate::common;

use chaosmask::numerics::interval::Interval;
use chaosmask::poly::{Expr as Parsed, MAX_DEPTH, ParseError, PolyMap, Polynomial, parse_elementary};
use common::props::{SMALL_STACK, TIME_LIMIT, config, on_stack, panic_message, show, xi};
use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::TestCaseError;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

/// Default cases of each property (about a second each in `cargo test --release`).
const CASES: u32 = 2048;

/// Parses `src` in `xi1, xi2, xi3`; checks a clean outcome and returns it.
fn check(src: &str) -> Result<Result<(Polynomial, Vec<Parsed>), ParseError>, TestCaseError> {
    let names = xi();
    let started = Instant::now();
    let outcome = match catch_unwind(AssertUnwindSafe(|| parse_elementary(src, &names))) {
        Ok(o) => o,
        Err(p) => {
            return Err(TestCaseError::fail(format!(
                "parse_elementary panicked ({}) on {}",
                panic_message(p.as_ref()),
                show(src.as_bytes())
            )));
        }
    };
    prop_assert!(started.elapsed() < TIME_LIMIT, "took {:?} on {}", started.elapsed(), show(src.as_bytes()));
    match &outcome {
        Ok((p, terms)) => {
            prop_assert!(p.terms().iter().all(|t| t.coef.is_finite()));
            // Evaluation and the enclosures run without panicking on the parsed terms.
            let x = [0.3, -1.1, 2.0];
            let bx = [Interval::new(-1.0, 1.0), Interval::new(-0.5, 2.0), Interval::new(0.0, 0.0)];
            for t in terms {
                let _ = t.eval(&x);
                let _ = t.eval_interval(&bx);
            }
        }
        Err(e) => prop_assert!(
            (1..=src.len() + 1).contains(&e.column),
            "column {} for {}: {e}",
            e.column,
            show(src.as_bytes())
        ),
    }
    Ok(outcome)
}

const TOKENS: &[&str] = &[
    "xi1",
    "xi2",
    "xi3",
    "1",
    "0",
    "2.5",
    "1e308",
    "+",
    "-",
    "*",
    "/",
    "^",
    "2",
    "(",
    ")",
    ",",
    " ",
    "abs(",
    "min(",
    "max(",
    "clip(",
    "tanh(",
    "sin(",
    "cos(",
    "exp(",
    "sqrt(",
    "log(",
    "tan(",
    "sinh(",
    "pow(",
    "abs",
    "exp",
    "clip(xi1,",
];

/// A tree for the oracle: the polynomial grammar plus the eight functions.
#[derive(Clone, Debug)]
enum Tree {
    Num(f64),
    Var(usize),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    Div(Box<Tree>, f64),
    Neg(Box<Tree>),
    Pow(Box<Tree>, u32),
    Call(&'static str, Vec<Tree>),
    Clip(Box<Tree>, f64, f64),
}

fn tree() -> impl Strategy<Value = Tree> {
    let num = prop_oneof![-3.0f64..3.0, select(&[0.0, 1.0, 2.0, 0.5, -1.0][..])];
    let leaf = prop_oneof![num.prop_map(Tree::Num), (0usize..3).prop_map(Tree::Var)];
    leaf.prop_recursive(4, 32, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Add(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Sub(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Mul(Box::new(a), Box::new(b))),
            (inner.clone(), 0.5f64..4.0).prop_map(|(a, c)| Tree::Div(Box::new(a), c)),
            inner.clone().prop_map(|a| Tree::Neg(Box::new(a))),
            (inner.clone(), 0u32..4).prop_map(|(a, e)| Tree::Pow(Box::new(a), e)),
            (select(&["abs", "tanh", "sin", "cos"][..]), inner.clone()).prop_map(|(f, a)| Tree::Call(f, vec![a])),
            inner.clone().prop_map(|a| Tree::Call("exp", vec![Tree::Mul(Box::new(Tree::Num(0.1)), Box::new(a))])),
            (select(&["min", "max"][..]), inner.clone(), inner.clone()).prop_map(|(f, a, b)| Tree::Call(f, vec![a, b])),
            (inner, -2.0f64..0.0, 0.0f64..2.0).prop_map(|(a, lo, hi)| Tree::Clip(Box::new(a), lo, hi)),
        ]
    })
}

/// The oracle: the tree evaluated directly.
fn eval(t: &Tree, x: &[f64]) -> f64 {
    match t {
        Tree::Num(v) => *v,
        Tree::Var(k) => x[*k],
        Tree::Add(a, b) => eval(a, x) + eval(b, x),
        Tree::Sub(a, b) => eval(a, x) - eval(b, x),
        Tree::Mul(a, b) => eval(a, x) * eval(b, x),
        Tree::Div(a, c) => eval(a, x) / c,
        Tree::Neg(a) => -eval(a, x),
        Tree::Pow(a, k) => eval(a, x).powi(*k as i32),
        Tree::Clip(a, lo, hi) => eval(a, x).clamp(*lo, *hi),
        Tree::Call(f, args) => {
            let v: Vec<f64> = args.iter().map(|a| eval(a, x)).collect();
            match *f {
                "abs" => v[0].abs(),
                "tanh" => v[0].tanh(),
                "sin" => v[0].sin(),
                "cos" => v[0].cos(),
                "exp" => v[0].exp(),
                "min" => v[0].min(v[1]),
                "max" => v[0].max(v[1]),
                other => unreachable!("{other}"),
            }
        }
    }
}

/// A scale for the rounding error of any evaluation order: the polynomial parts with every
/// sign made positive (as tests/properties_phi.rs), carried through each function by a bound
/// on its slope (1 for abs, min, max, clip, tanh, sin and cos; exp's value for exp).
fn scale(t: &Tree, x: &[f64]) -> f64 {
    match t {
        Tree::Num(v) => v.abs(),
        Tree::Var(k) => x[*k].abs(),
        Tree::Add(a, b) | Tree::Sub(a, b) => scale(a, x) + scale(b, x),
        Tree::Mul(a, b) => scale(a, x) * scale(b, x),
        Tree::Div(a, c) => scale(a, x) / c.abs(),
        Tree::Neg(a) => scale(a, x),
        Tree::Pow(a, k) => scale(a, x).powi(*k as i32),
        Tree::Clip(a, ..) => scale(a, x) + 2.0,
        Tree::Call(f, args) => {
            let s: f64 = args.iter().map(|a| scale(a, x)).sum();
            match *f {
                "exp" => eval(t, x).abs() * (1.0 + s),
                _ => 1.0 + s,
            }
        }
    }
}

fn render(t: &Tree, out: &mut String) {
    match t {
        Tree::Num(v) => out.push_str(&format!("({v})")),
        Tree::Var(k) => out.push_str(&format!("xi{}", k + 1)),
        Tree::Add(a, b) | Tree::Sub(a, b) | Tree::Mul(a, b) => {
            let op = match t {
                Tree::Add(..) => " + ",
                Tree::Sub(..) => " - ",
                _ => "*",
            };
            out.push('(');
            render(a, out);
            out.push_str(op);
            render(b, out);
            out.push(')');
        }
        Tree::Div(a, c) => {
            out.push('(');
            render(a, out);
            out.push_str(&format!(")/{c}"));
        }
        Tree::Neg(a) => {
            out.push_str("(-");
            render(a, out);
            out.push(')');
        }
        Tree::Pow(a, k) => {
            out.push('(');
            render(a, out);
            out.push_str(&format!(")^{k}"));
        }
        Tree::Clip(a, lo, hi) => {
            out.push_str("clip(");
            render(a, out);
            out.push_str(&format!(", {lo}, {hi})"));
        }
        Tree::Call(f, args) => {
            out.push_str(f);
            out.push('(');
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                render(a, out);
            }
            out.push(')');
        }
    }
}

fn printed(t: &Tree) -> String {
    let mut s = String::new();
    render(t, &mut s);
    s
}

/// The parsed component `poly + sum(terms)` as a one-component map's value at `x` (padded).
fn value(p: &Polynomial, terms: &[Parsed], x: &[f64]) -> f64 {
    p.eval(x) + terms.iter().map(|t| t.eval(x)).sum::<f64>()
}

proptest! {
    #![proptest_config(config(CASES))]

    /// Token sequences with calls, commas and refused or unknown names.
    #[test]
    fn elementary_token_soup_is_parsed_or_refused_cleanly(t in prop::collection::vec(select(TOKENS), 0..40)) {
        let src = t.concat();
        on_stack(SMALL_STACK, move || check(&src).map(|_| ()))?;
    }

    /// Random valid expressions evaluate like the tree they were printed from.
    #[test]
    fn elementary_expressions_evaluate_like_their_tree(
        t in tree(),
        x in prop::collection::vec(-2.0f64..2.0, 3),
    ) {
        let src = printed(&t);
        let outcome = check(&src)?;
        let Ok((p, terms)) = outcome else {
            // Only the documented limits may refuse a valid tree (degree or size of an expansion).
            let e = outcome.unwrap_err();
            prop_assert!(e.message.contains("degree") || e.message.contains("terms") || e.message.contains("expensive"), "{src}: {e}");
            return Ok(());
        };
        let (want, got) = (eval(&t, &x), value(&p, &terms, &x));
        if want.is_finite() && want.abs() < 1e100 {
            let tol = 1e-9 * (1.0 + scale(&t, &x));
            prop_assert!((want - got).abs() <= tol, "{src} at {x:?}: tree {want}, parsed {got}, tol {tol}");
        }
    }

    /// The enclosures contain the values and the smooth gradients at random points of a box,
    /// and the gradient matches central differences where the term is smooth.
    #[test]
    fn elementary_enclosures_are_sound(
        t in tree(),
        lo in prop::collection::vec(-2.0f64..1.0, 3),
        width in prop::collection::vec(0.0f64..1.5, 3),
        u in prop::collection::vec(prop::collection::vec(0.0f64..1.0, 3), 8),
    ) {
        let Ok((_, terms)) = check(&printed(&t))? else { return Ok(()) };
        let bx: Vec<Interval> = lo.iter().zip(&width).map(|(&a, &w)| Interval::new(a, a + w)).collect();
        for term in &terms {
            let mut g_box = vec![Interval::point(0.0); 3];
            let v_box = term.gradient_interval(&bx, &mut g_box);
            for ui in &u {
                let x: Vec<f64> = bx.iter().zip(ui).map(|(b, &s)| b.lo + s * (b.hi - b.lo)).collect();
                let x: Vec<f64> = x.iter().zip(&bx).map(|(v, b)| v.clamp(b.lo, b.hi)).collect();
                let v = term.eval(&x);
                if !v.is_finite() || v.abs() > 1e12 {
                    continue;
                }
                prop_assert!(v_box.lo <= v && v <= v_box.hi, "value {v} outside {v_box:?} at {x:?}");
                let mut g = [0.0; 3];
                let (_, smooth) = term.gradient(&x, 1.0, &mut g);
                if !smooth {
                    continue;
                }
                for k in 0..3 {
                    prop_assert!(g_box[k].lo <= g[k] && g[k] <= g_box[k].hi, "d/dx{} = {} outside {:?} at {x:?}", k + 1, g[k], g_box[k]);
                    // Central differences where the step stays clear of kinks (checked by
                    // smoothness at both ends) and the values are moderate.
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[k] += h;
                    xm[k] -= h;
                    let mut scratch = [0.0; 3];
                    let (vp, sp) = term.gradient(&xp, 1.0, &mut scratch);
                    let (vm, sm) = term.gradient(&xm, 1.0, &mut scratch);
                    if sp && sm && vp.abs() < 1e6 && vm.abs() < 1e6 && g[k].abs() < 1e6 {
                        let fd = (vp - vm) / (2.0 * h);
                        // A kink between xm and xp would show as a jump larger than this.
                        if (fd - g[k]).abs() > 1e-3 * (1.0 + g[k].abs()) {
                            // Only acceptable if a kink lies inside the step: the one-sided
                            // gradients at the two ends then differ.
                            let (mut gp, mut gm) = ([0.0; 3], [0.0; 3]);
                            term.gradient(&xp, 1.0, &mut gp);
                            term.gradient(&xm, 1.0, &mut gm);
                            prop_assert!((gp[k] - gm[k]).abs() > 1e-3 * (1.0 + g[k].abs()), "{} d/dx{}: {} vs central {fd}", printed(&t), k + 1, g[k]);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn nested_calls_are_bounded_by_the_depth_limit() {
    let deep = format!("{}xi1{}", "abs(".repeat(MAX_DEPTH + 1), ")".repeat(MAX_DEPTH + 1));
    let handle =
        std::thread::Builder::new().stack_size(SMALL_STACK).spawn(move || parse_elementary(&deep, &xi()).map(|_| ()));
    let e = handle.unwrap().join().expect("no panic on a 256 KiB stack").unwrap_err().message;
    assert!(e.contains("nesting"), "{e}");
    let ok = format!("{}xi1{}", "tanh(".repeat(MAX_DEPTH / 2), ")".repeat(MAX_DEPTH / 2));
    let (p, terms) = parse_elementary(&ok, &xi()).unwrap();
    assert!(p.is_zero() && terms.len() == 1);
    // The value by hand: tanh applied 32 times to 0.5.
    let want = (0..MAX_DEPTH / 2).fold(0.5f64, |v, _| v.tanh());
    assert_eq!(terms[0].eval(&[0.5, 0.0, 0.0]), want);
}

#[test]
fn a_map_of_elementary_terms_evaluates_componentwise() {
    // phi = (abs(xi1) - 2 xi2, clip(xi3, -1, 1) * xi1, exp(0) + sin(xi2)) at (-3, 0.5, 4):
    // (3 - 1, 1 * -3, 1 + sin 0.5) by hand.
    let names = xi();
    let (p, t): (Vec<_>, Vec<_>) = ["abs(xi1) - 2*xi2", "clip(xi3, -1, 1)*xi1", "exp(0) + sin(xi2)"]
        .iter()
        .map(|s| parse_elementary(s, &names).unwrap())
        .unzip();
    // exp(0) folds to the constant 1 at parse time, into the polynomial part.
    assert_eq!(p[2].as_constant(), Some(1.0));
    assert_eq!(t[2].len(), 1);
    let phi = PolyMap::with_elementary(p, t);
    let mut out = [0.0; 3];
    phi.eval_into(&[-3.0, 0.5, 4.0], &mut out);
    assert_eq!(out, [2.0, -3.0, 1.0 + 0.5f64.sin()]);
    assert_eq!(phi.active_inputs(), vec![0, 1, 2]);
}
