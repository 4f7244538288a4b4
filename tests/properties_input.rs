//! Property tests of everything the toolkit reads from a user: the design-file loader
//! ([`chaosmask::design::parse_design`]), the `phi` expression parser ([`chaosmask::poly::parse`])
//! and the sanitiser that turns a design's `name` into a path component
//! ([`chaosmask::design::sanitize_name`]).
//!
//! The claims:
//!
//! - the loader, given any bytes (the reference design truncated, with lines deleted, duplicated
//!   or swapped, numbers replaced by hostile values such as `1e308`, `-0.0`, `nan`, `1e999` or
//!   400-digit integers, values replaced by values of another type, random bytes inserted
//!   including invalid UTF-8, deep nesting, very long strings), returns a design or a
//!   [`DesignError`] whose message starts with `fuzz.toml: ` and, for a refused value, names a
//!   non-empty key path on one line; it never panics and never overflows the stack;
//! - the expression parser, given any string, returns a polynomial with finite coefficients
//!   within the documented bounds, or a [`ParseError`] whose column lies in `1..=len + 1`; it
//!   never panics, and the nesting bound [`MAX_DEPTH`] keeps it within a 256 KiB stack;
//! - for random valid expressions, the parsed polynomial evaluates like the expression tree it
//!   was printed from (an independent oracle), to 1e-9 relative to the sum of the absolute values
//!   of the tree's terms (`|p(x) - e(x)| <= 1e-9 * |e|(|x|)`);
//! - `sanitize_name` never yields a string with `/`, `\` or `..`, never an empty one, never more
//!   than 100 characters.
//!
//! Deterministic tests pin every limit: matrix dimensions ([`MAX_MATRIX_DIM`]), extended
//! dimension ([`MAX_STATES`]), file nesting ([`MAX_NESTING`]), attractor span and step count,
//! simulation step count, replay recording size, beta bounds, and the expression bounds
//! ([`MAX_LENGTH`], [`MAX_DEPTH`], [`MAX_DEGREE`], [`MAX_TERMS`], the expansion-work cap).
//!
//! Case count: each property runs the number of cases in the environment variable
//! `CHAOSMASK_PROPTEST_CASES` when it is set, otherwise a default chosen so that each test takes
//! a few seconds at most in `cargo test --release` on two cores. For a long run:
//!
//! ```text
//! CHAOSMASK_PROPTEST_CASES=50000 cargo test --release --test properties_input
//! ```
//!
//! Seed: the cases come from the fixed seed [`SEED`], so a run of the test suite (and CI) is
//! reproducible; a failure found there fails again on every machine. To explore other cases, set
//! `CHAOSMASK_PROPTEST_SEED` to another integer, or to `random`:
//!
//! ```text
//! CHAOSMASK_PROPTEST_SEED=random CHAOSMASK_PROPTEST_CASES=50000 cargo test --release --test properties_input
//! ```
//!
//! Failing cases are printed with their input and are not persisted to disk.

use chaosmask::design::{
    self, DesignError, MAX_ATTRACTOR_SPAN, MAX_ATTRACTOR_STEPS, MAX_MATRIX_DIM, MAX_NAME_LENGTH, MAX_NESTING,
    MAX_REPLAY_VALUES, MAX_SIM_STEPS, MAX_STATES, parse_design, sanitize_name,
};
use chaosmask::poly::{self, MAX_DEGREE, MAX_DEPTH, MAX_LENGTH, MAX_TERMS, ParseError, Polynomial};
use proptest::prelude::*;
use proptest::sample::{Index, select};
use proptest::test_runner::{RngSeed, TestCaseError};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};
use toml::Value;

const REFERENCE: &str = include_str!("../designs/b747-rossler.toml");

/// Stack of the threads that run the deep-nesting cases of the expression parser.
const SMALL_STACK: usize = 256 * 1024;

/// Stack of the threads that run hostile design files (half the default test-thread stack).
const DESIGN_STACK: usize = 1024 * 1024;

/// No single input may take this long (a blow-up takes seconds to minutes; a parse takes
/// milliseconds, so this only catches runaway work, even on a loaded machine).
const TIME_LIMIT: Duration = Duration::from_secs(5);

// Default case counts; each property then takes at most about 2 s in `cargo test --release` on
// two busy cores (most take well under 1 s).

/// Default cases of the text-mutation properties of design files.
const DESIGN_CASES: u32 = 1024;
/// Default cases of the structured-mutation, name and sanitiser properties.
const STRUCTURED_CASES: u32 = 768;
/// Default cases of each expression property.
const PHI_CASES: u32 = 8192;

/// The seed of every property unless `CHAOSMASK_PROPTEST_SEED` says otherwise.
const SEED: u64 = 0x00C4_A05A_5C00;

/// The proptest configuration: `default_cases` unless `CHAOSMASK_PROPTEST_CASES` is set, and
/// the seed [`SEED`] unless `CHAOSMASK_PROPTEST_SEED` is set (`random` draws a fresh one).
fn config(default_cases: u32) -> ProptestConfig {
    let cases =
        std::env::var("CHAOSMASK_PROPTEST_CASES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(default_cases);
    let rng_seed = match std::env::var("CHAOSMASK_PROPTEST_SEED") {
        Ok(v) if v.trim() == "random" => RngSeed::Random,
        Ok(v) => RngSeed::Fixed(
            v.trim().parse().unwrap_or_else(|_| panic!("CHAOSMASK_PROPTEST_SEED={v:?} is not an integer or `random`")),
        ),
        Err(_) => RngSeed::Fixed(SEED),
    };
    ProptestConfig { failure_persistence: None, rng_seed, ..ProptestConfig::with_cases(cases) }
}

// ---------------------------------------------------------------------------------------------
// Checking one input.
// ---------------------------------------------------------------------------------------------

/// The input for a failure message (lossy UTF-8, escaped, cut when very long).
fn show(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    if text.chars().count() <= 8000 {
        format!("{text:?}")
    } else {
        let head: String = text.chars().take(8000).collect();
        format!("{head:?}... ({} bytes in all)", bytes.len())
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// A path component is safe: no separators, no `..`, not empty, not hidden, at most 100 chars.
fn assert_safe_component(s: &str) -> Result<(), TestCaseError> {
    prop_assert!(!s.is_empty(), "empty name");
    prop_assert!(!s.contains('/') && !s.contains('\\'), "separator in {s:?}");
    prop_assert!(!s.contains(".."), "'..' in {s:?}");
    prop_assert!(!s.starts_with('.'), "hidden or relative name {s:?}");
    prop_assert!(s.chars().count() <= 100, "{} chars in {s:?}", s.chars().count());
    prop_assert!(
        s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.'),
        "unexpected character in {s:?}"
    );
    Ok(())
}

/// Loads `bytes` as `fuzz.toml` and checks the outcome is a design or a clean error.
fn check_design(bytes: &[u8]) -> Result<Result<design::Design, DesignError>, TestCaseError> {
    let started = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| parse_design(bytes, Path::new("fuzz.toml"))));
    let elapsed = started.elapsed();
    let outcome = match result {
        Ok(outcome) => outcome,
        Err(p) => {
            return Err(TestCaseError::fail(format!(
                "parse_design panicked ({}) on input {}",
                panic_message(p.as_ref()),
                show(bytes)
            )));
        }
    };
    prop_assert!(elapsed < TIME_LIMIT, "parse_design took {elapsed:?} on input {}", show(bytes));
    match &outcome {
        Ok(d) => assert_safe_component(&d.file_stem())?,
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(
                msg.starts_with("fuzz.toml: "),
                "message {msg:?} does not start with the file name; input {}",
                show(bytes)
            );
            if let DesignError::Invalid { key, reason, .. } = e {
                prop_assert!(!key.is_empty(), "empty key path in {msg:?}; input {}", show(bytes));
                prop_assert_eq!(e.key(), Some(key.as_str()));
                prop_assert!(!reason.is_empty(), "empty reason in {msg:?}");
                prop_assert!(
                    !msg.contains('\n') && !msg.contains('\r'),
                    "message spans lines: {msg:?}; input {}",
                    show(bytes)
                );
                prop_assert!(msg.len() <= 2000, "message of {} bytes: {msg:?}", msg.len());
            }
        }
    }
    Ok(outcome)
}

/// Runs `f` on a thread with `stack` bytes of stack; a panic there is a test failure.
fn on_stack<T: Send + 'static>(
    stack: usize,
    f: impl FnOnce() -> Result<T, TestCaseError> + Send + 'static,
) -> Result<T, TestCaseError> {
    let handle = std::thread::Builder::new().stack_size(stack).spawn(f).expect("spawn a thread");
    match handle.join() {
        Ok(r) => r,
        Err(p) => Err(TestCaseError::fail(format!("thread panicked: {}", panic_message(p.as_ref())))),
    }
}

fn check_design_on_stack(bytes: Vec<u8>) -> Result<(), TestCaseError> {
    on_stack(DESIGN_STACK, move || check_design(&bytes).map(|_| ()))
}

fn xi() -> Vec<String> {
    vec!["xi1".into(), "xi2".into(), "xi3".into()]
}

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
// Design files: text mutations.
// ---------------------------------------------------------------------------------------------

/// Hostile replacements for a number (and a few values of other types).
const HOSTILE: &[&str] = &[
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1.8e308",
    "-0.0",
    "-0",
    "+0.0",
    "0",
    "0.0",
    "nan",
    "+nan",
    "-nan",
    "NaN",
    "inf",
    "+inf",
    "-inf",
    "Infinity",
    "1e999",
    "-1e999",
    "1e-999",
    "5e-324",
    "2.2250738585072014e-308",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "0x7fffffffffffffff",
    "0o777",
    "0b101",
    "1_000.5",
    "1__0",
    "01",
    ".5",
    "5.",
    "1e",
    "1e+",
    "--1",
    "1.2.3",
    "\"a string\"",
    "''",
    "\"\"\"multi\nline\"\"\"",
    "[]",
    "[1, 2, 3]",
    "[[1, 2], [3]]",
    "[\"a\", 1]",
    "{}",
    "{ a = 1 }",
    "true",
    "false",
    "1979-05-27T07:32:00Z",
    "07:32:00",
    "1979-05-27",
];

/// A hostile value, fixed or generated (long digit strings, deep nesting, long strings).
fn hostile_value() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => select(HOSTILE).prop_map(str::to_string),
        1 => (1usize..5000).prop_map(|n| "9".repeat(n)),
        1 => (1usize..5000).prop_map(|n| format!("0.{}1", "0".repeat(n))),
        1 => (1usize..5000).prop_map(|n| format!("1e{}", "9".repeat(n))),
        1 => (1usize..10_000).prop_map(|n| format!("{}1{}", "[".repeat(n), "]".repeat(n))),
        1 => (1usize..10_000).prop_map(|n| "[".repeat(n)),
        1 => (1usize..3000).prop_map(|n| format!("{}1{}", "{ a = ".repeat(n), " }".repeat(n))),
        1 => (1usize..200).prop_map(|n| {
            let key = vec!["a"; n].join(".");
            format!("{}1{}", format!("{{ {key} = ").repeat(n), " }".repeat(n))
        }),
        1 => (0usize..300_000).prop_map(|n| format!("\"{}\"", "x".repeat(n))),
        1 => (0usize..2000).prop_map(|n| format!("\"{}\"", "\\u0000\\\"\\n".repeat(n))),
    ]
}

/// Every key the loader knows, and some it does not.
const KEYS: &[&str] = &[
    "name",
    "description",
    "plant",
    "mask",
    "attractor",
    "scaling",
    "lmi",
    "observer",
    "eavesdropper",
    "simulation",
    "attack",
    "check",
    "A",
    "B",
    "C",
    "K",
    "x0",
    "states",
    "Phi",
    "phi",
    "Lambda",
    "xi0",
    "transient",
    "horizon",
    "margin",
    "rtol",
    "atol",
    "divergence_bound",
    "S",
    "beta",
    "coordinate",
    "search",
    "mode",
    "beta_min",
    "beta_max",
    "points",
    "eps",
    "form",
    "objective",
    "decay_rate",
    "L",
    "t_end",
    "dt",
    "noise_std",
    "seed",
    "runs",
    "false_alarm",
    "threshold",
    "kind",
    "start",
    "duration",
    "input",
    "M",
    "direction",
    "signal",
    "omega",
    "min_margin",
    "max_gain_norm",
    "require_verified",
    "expect",
    "simulate",
    "colour",
    "\"\"",
    "\"a.b\"",
    "'lit'",
    "\"new\\nline\"",
    "a.b.c",
    "plant.A",
];

/// A line to insert: a header, a key with a hostile value, or printable noise.
fn inserted_line() -> impl Strategy<Value = String> {
    prop_oneof![
        select(
            &[
                "[plant]",
                "[mask]",
                "[[attack]]",
                "[attack]",
                "[scaling]",
                "[scaling.search]",
                "[simulation]",
                "[attractor]",
                "[check]",
                "[lmi]",
                "[observer]",
                "[eavesdropper]",
                "[\"\"]",
                "[[]]",
                "[",
                "]",
                "=",
                "\"\" = 1",
                "kind = \"fdi\"",
                "kind = \"replay\"",
                "M = 0.5",
                "mode = \"coordinates\"",
                "S = [1.0, 1.0, 1.0]",
                "search = { coordinate = 3, beta_min = 1.0, beta_max = 10.0 }",
                "L = [[1.0, 2.0]]",
                "phi = [\"xi1^17\", \"0\", \"0\"]",
                "states = [\"xi1\", \"xi2\", \"xi3\", \"xi4\"]",
            ][..]
        )
        .prop_map(str::to_string),
        (select(KEYS), hostile_value()).prop_map(|(k, v)| format!("{k} = {v}")),
        (1usize..500).prop_map(|n| format!("{} = 1", vec!["a"; n].join("."))),
        (1usize..500).prop_map(|n| format!("[{}]", vec!["a"; n].join("."))),
        (1usize..500).prop_map(|n| format!("[[{}]]", vec!["a"; n].join("."))),
        "[ -~]{0,60}",
    ]
}

/// Byte sequences to insert: invalid UTF-8 (lone continuation and lead bytes, a surrogate, an
/// over-long encoding, a code point above U+10FFFF), NUL, a BOM, and TOML's special characters.
const BYTES: &[&[u8]] = &[
    &[0xff],
    &[0xfe],
    &[0x80],
    &[0xc3],
    &[0xe2, 0x82],
    &[0xed, 0xa0, 0x80],
    &[0xf4, 0x90, 0x80, 0x80],
    &[0xc0, 0xaf],
    &[0x00],
    &[0xef, 0xbb, 0xbf],
    b"\r",
    b"\"",
    b"'",
    b"#",
    b"\\",
    b"[",
    b"{",
    b"=",
    b".",
];

/// Bytes to insert, random or from [`BYTES`].
fn inserted_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![prop::collection::vec(any::<u8>(), 1..8), select(BYTES).prop_map(<[u8]>::to_vec)]
}

#[derive(Clone, Debug)]
enum Edit {
    Truncate(Index),
    DeleteLine(Index),
    DuplicateLine(Index),
    SwapLines(Index, Index),
    ReplaceNumber(Index, String),
    InsertLine(Index, String),
    InsertBytes(Index, Vec<u8>),
    ReplaceByte(Index, u8),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        2 => any::<Index>().prop_map(Edit::Truncate),
        2 => any::<Index>().prop_map(Edit::DeleteLine),
        1 => any::<Index>().prop_map(Edit::DuplicateLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        6 => (any::<Index>(), hostile_value()).prop_map(|(i, v)| Edit::ReplaceNumber(i, v)),
        3 => (any::<Index>(), inserted_line()).prop_map(|(i, l)| Edit::InsertLine(i, l)),
        2 => (any::<Index>(), inserted_bytes()).prop_map(|(i, b)| Edit::InsertBytes(i, b)),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::ReplaceByte(i, b)),
    ]
}

/// Byte ranges of the numbers in `text` (not parts of names such as `xi2` or `b747`).
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        let prev_is_word = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_' || text[i - 1] == b'.');
        let starts =
            c.is_ascii_digit() || ((c == b'-' || c == b'+') && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && !prev_is_word {
            let mut j = i + 1;
            while j < text.len() && (text[j].is_ascii_digit() || b".eE+-_".contains(&text[j])) {
                j += 1;
            }
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

fn apply(text: &mut Vec<u8>, edit: &Edit) {
    let lines = |t: &[u8]| -> Vec<Vec<u8>> { t.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect() };
    let join = |ls: Vec<Vec<u8>>| -> Vec<u8> { ls.join(&b'\n') };
    match edit {
        Edit::Truncate(i) => {
            let at = i.index(text.len() + 1);
            text.truncate(at);
        }
        Edit::DeleteLine(i) => {
            let mut ls = lines(text);
            let k = i.index(ls.len());
            ls.remove(k);
            *text = join(ls);
        }
        Edit::DuplicateLine(i) => {
            let mut ls = lines(text);
            let k = i.index(ls.len());
            let l = ls[k].clone();
            ls.insert(k, l);
            *text = join(ls);
        }
        Edit::SwapLines(a, b) => {
            let mut ls = lines(text);
            let (a, b) = (a.index(ls.len()), b.index(ls.len()));
            ls.swap(a, b);
            *text = join(ls);
        }
        Edit::ReplaceNumber(i, v) => {
            let spans = number_spans(text);
            if !spans.is_empty() {
                let (s, e) = spans[i.index(spans.len())];
                text.splice(s..e, v.bytes());
            }
        }
        Edit::InsertLine(i, l) => {
            let mut ls = lines(text);
            let k = i.index(ls.len() + 1);
            ls.insert(k, l.as_bytes().to_vec());
            *text = join(ls);
        }
        Edit::InsertBytes(i, b) => {
            let at = i.index(text.len() + 1);
            text.splice(at..at, b.iter().copied());
        }
        Edit::ReplaceByte(i, b) => {
            if !text.is_empty() {
                let at = i.index(text.len());
                text[at] = *b;
            }
        }
    }
}

proptest! {
    #![proptest_config(config(DESIGN_CASES))]

    /// Text-level mutations of the reference design: always a design or a clean error.
    #[test]
    fn mutated_design_text_is_loaded_or_refused_cleanly(edits in prop::collection::vec(edit(), 1..4)) {
        let mut text = REFERENCE.as_bytes().to_vec();
        for e in &edits {
            apply(&mut text, e);
        }
        check_design_on_stack(text)?;
    }

    /// Each number of the reference design replaced by each kind of hostile value.
    #[test]
    fn hostile_number_is_loaded_or_refused_cleanly(which in any::<Index>(), v in hostile_value()) {
        let spans = number_spans(REFERENCE.as_bytes());
        let (s, e) = spans[which.index(spans.len())];
        let mut text = REFERENCE.as_bytes().to_vec();
        text.splice(s..e, v.bytes());
        check_design_on_stack(text)?;
    }

    /// Arbitrary bytes: never a panic.
    #[test]
    fn arbitrary_bytes_are_refused_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check_design_on_stack(bytes)?;
    }
}

// ---------------------------------------------------------------------------------------------
// Design files: structured mutations (a value replaced by a value of any type).
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Idx(usize),
}

/// Every path to a value in `v` (tables and arrays included).
fn value_paths(v: &Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                prefix.push(Seg::Key(k.clone()));
                out.push(prefix.clone());
                value_paths(child, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                prefix.push(Seg::Idx(i));
                out.push(prefix.clone());
                value_paths(child, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn value_at<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    let mut cur = v;
    for seg in path {
        cur = match (seg, cur) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Idx(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn key_name() -> impl Strategy<Value = String> {
    prop_oneof![select(KEYS).prop_map(|k| k.trim_matches(|c| c == '"' || c == '\'').to_string()), "\\PC{0,12}",]
}

fn leaf_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<i64>().prop_map(Value::Integer),
        select(&[0i64, 1, -1, 2, 3, 13, 200, 201, 256, 257, 100_000, i64::MAX, i64::MIN][..]).prop_map(Value::Integer),
        any::<f64>().prop_map(Value::Float),
        select(
            &[
                1e308,
                -1e308,
                f64::MAX,
                -0.0,
                0.0,
                f64::NAN,
                -f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                5e-324,
                f64::MIN_POSITIVE,
                1e-14,
                1e-15,
                1e8,
                1e9,
                1e-8,
                1e-9,
                0.5,
                10.0,
                1e6,
                2e7,
            ][..]
        )
        .prop_map(Value::Float),
        "\\PC{0,20}".prop_map(Value::String),
        select(
            &[
                "",
                " ",
                "mask",
                "coordinates",
                "paper",
                "structured",
                "feasibility",
                "min-gain",
                "eavesdrop",
                "replay",
                "fdi",
                "sine",
                "constant",
                "feasible",
                "infeasible",
                "xi1",
                "0",
                "-0.5*xi2^2",
                "xi1^17",
                "xi1*(",
                "1e999*xi1",
                "../../etc/passwd",
                "/abs",
                "..",
                "a\\b",
                "\u{0}",
                "line\nbreak",
            ][..]
        )
        .prop_map(|s| Value::String(s.to_string())),
        (0usize..100_000).prop_map(|n| Value::String("x".repeat(n))),
        any::<bool>().prop_map(Value::Boolean),
    ]
}

/// A matrix-shaped value (array of rows of numbers), possibly ragged.
fn matrix_value() -> impl Strategy<Value = Value> {
    (1usize..7, 0usize..7, any::<bool>(), prop::collection::vec(-10.0f64..10.0, 49)).prop_map(
        |(rows, cols, ragged, vals)| {
            let rows: Vec<Value> = (0..rows)
                .map(|i| {
                    let c = if ragged && i == 1 { cols + 1 } else { cols };
                    Value::Array((0..c).map(|j| Value::Float(vals[(i * 7 + j) % 49])).collect())
                })
                .collect();
            Value::Array(rows)
        },
    )
}

fn any_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        3 => leaf_value(),
        1 => matrix_value(),
        1 => leaf_value().prop_recursive(4, 48, 6, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
                prop::collection::btree_map(key_name(), inner, 0..4)
                    .prop_map(|m| Value::Table(m.into_iter().collect())),
            ]
        }),
    ]
}

#[derive(Clone, Debug)]
enum Change {
    Replace(Index, Value),
    Remove(Index),
    Insert(Index, String, Value),
}

fn change() -> impl Strategy<Value = Change> {
    prop_oneof![
        4 => (any::<Index>(), any_value()).prop_map(|(i, v)| Change::Replace(i, v)),
        1 => any::<Index>().prop_map(Change::Remove),
        1 => (any::<Index>(), key_name(), any_value()).prop_map(|(i, k, v)| Change::Insert(i, k, v)),
    ]
}

fn reference_value() -> Value {
    Value::Table(REFERENCE.parse::<toml::Table>().expect("the reference design is TOML"))
}

fn apply_change(doc: &mut Value, c: &Change) {
    let mut paths = Vec::new();
    value_paths(doc, &mut Vec::new(), &mut paths);
    match c {
        Change::Replace(i, v) => {
            let path = &paths[i.index(paths.len())];
            if let Some(slot) = value_at(doc, path) {
                *slot = v.clone();
            }
        }
        Change::Remove(i) => {
            let path = &paths[i.index(paths.len())];
            let (last, parent) = path.split_last().expect("paths are not empty");
            match (value_at(doc, parent), last) {
                (Some(Value::Table(t)), Seg::Key(k)) => {
                    t.remove(k);
                }
                (Some(Value::Array(a)), Seg::Idx(i)) => {
                    a.remove(*i);
                }
                _ => {}
            }
        }
        Change::Insert(i, k, v) => {
            // Into a table on the path (or the root).
            let mut tables: Vec<Vec<Seg>> = vec![Vec::new()];
            tables.extend(paths.into_iter().filter(|p| {
                let mut d = doc.clone();
                matches!(value_at(&mut d, p), Some(Value::Table(_)))
            }));
            let path = &tables[i.index(tables.len())];
            if let Some(Value::Table(t)) = value_at(doc, path) {
                t.insert(k.clone(), v.clone());
            }
        }
    }
}

#[test]
fn reference_design_round_trips_through_the_toml_serialiser() {
    // The structured property below relies on this: an unchanged document still loads.
    let Value::Table(t) = reference_value() else { unreachable!() };
    let text = toml::to_string(&t).unwrap();
    let d = parse_design(text.as_bytes(), Path::new("fuzz.toml")).unwrap();
    assert_eq!(d.attacks.len(), 3);
}

proptest! {
    #![proptest_config(config(STRUCTURED_CASES))]

    /// A value anywhere in the reference design replaced by a value of any type (or removed, or
    /// an extra key inserted): always a design or a clean error naming the key path.
    #[test]
    fn design_with_values_of_any_type_is_loaded_or_refused_cleanly(
        changes in prop::collection::vec(change(), 1..4)
    ) {
        let mut doc = reference_value();
        for c in &changes {
            apply_change(&mut doc, c);
        }
        let Value::Table(t) = doc else { unreachable!() };
        // The serialiser refuses a few shapes (e.g. some mixed arrays); those are not inputs.
        let Ok(text) = toml::to_string(&t) else { return Ok(()) };
        check_design_on_stack(text.into_bytes())?;
    }

    /// A random `name`: accepted exactly when it is non-blank and at most 200 bytes, and the
    /// file stem derived from it is always a safe path component.
    #[test]
    fn any_design_name_gives_a_safe_file_stem(name in prop_oneof![
        "\\PC{0,60}",
        any::<String>(),
        prop::collection::vec(select(&["../", "/", "\\", "..", ".", "", "é", "日本", "a", "-", " ", "\t", "C:", "~"][..]), 0..80)
            .prop_map(|v| v.concat()),
    ]) {
        let line = format!("name = {}", Value::String(name.clone()));
        let text = REFERENCE.replacen("name = \"b747-rossler\"", &line, 1);
        match check_design(text.as_bytes())? {
            Ok(d) => {
                prop_assert!(!name.trim().is_empty() && name.len() <= 200);
                prop_assert_eq!(&d.name, &name);
                assert_safe_component(&d.file_stem())?;
            }
            Err(e) => {
                prop_assert_eq!(e.key(), Some("name"), "{}", e);
                prop_assert!(name.trim().is_empty() || name.len() > 200);
            }
        }
    }

    /// `sanitize_name` on any string gives a safe path component.
    #[test]
    fn sanitized_names_are_safe_path_components(name in prop_oneof![
        any::<String>(),
        "\\PC{0,300}",
        prop::collection::vec(
            select(&["../", "/", "\\", "..", ".", "", "é", "日本", "a", "Z", "9", "-", "_", "\0", "C:", " ", "~", "\n", "%2e%2e", "..."][..]),
            0..120,
        )
        .prop_map(|v| v.concat()),
    ]) {
        assert_safe_component(&sanitize_name(&name))?;
    }
}

// ---------------------------------------------------------------------------------------------
// Phi expressions.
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
// Deterministic tests of every limit.
// ---------------------------------------------------------------------------------------------

/// The reference design with `from` (which must occur exactly once) replaced by `to`.
fn mutate(from: &str, to: &str) -> String {
    assert_eq!(REFERENCE.matches(from).count(), 1, "pattern {from:?} must be unique");
    REFERENCE.replace(from, to)
}

/// The reference design with the value of `key` in `[section]` (one line) replaced by `value`.
fn with_value(section: &str, key: &str, value: &str) -> String {
    let mut out = String::new();
    let mut current = String::new();
    let mut done = false;
    for line in REFERENCE.lines() {
        if line.starts_with('[') {
            current = line.trim_matches(|c| c == '[' || c == ']').to_string();
        }
        if !done && current == section && line.split('=').next().map(str::trim) == Some(key) {
            out.push_str(&format!("{key} = {value}\n"));
            done = true;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(done, "{section}.{key} not found");
    out
}

fn load(text: &str) -> Result<design::Design, DesignError> {
    parse_design(text.as_bytes(), Path::new("limits.toml"))
}

#[track_caller]
fn assert_refused(text: &str, key: &str, fragments: &[&str]) {
    let e = load(text).expect_err("the design must be refused");
    let msg = e.to_string();
    assert!(msg.starts_with("limits.toml: "), "{msg}");
    assert_eq!(e.key(), Some(key), "wrong key path in: {msg}");
    for f in fragments {
        assert!(msg.contains(f), "message {msg:?} lacks {f:?}");
    }
}

#[track_caller]
fn assert_syntax(text: &str, fragments: &[&str]) {
    match load(text) {
        Err(DesignError::Syntax { message, line: Some(_), column: Some(_), .. }) => {
            for f in fragments {
                assert!(message.contains(f), "message {message:?} lacks {f:?}");
            }
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

fn matrix(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> String {
    let rows: Vec<String> = (0..rows)
        .map(|i| {
            let row: Vec<String> = (0..cols).map(|j| format!("{:?}", f(i, j))).collect();
            format!("[{}]", row.join(", "))
        })
        .collect();
    format!("[\n{}\n]", rows.join(",\n"))
}

/// A minimal valid design with `nx` plant states, 2 outputs and `nxi` mask states.
fn design_of_size(nx: usize, nxi: usize) -> String {
    let a = matrix(nx, nx, |i, j| if i == j { -1.0 } else { 0.0 });
    let c = matrix(2, nx, |i, j| if i == j % 2 { 1.0 } else { 0.0 });
    let states: Vec<String> = (1..=nxi).map(|i| format!("\"s{i}\"")).collect();
    let phi_lin = matrix(nxi, nxi, |i, j| if i == j { -0.5 } else { 0.0 });
    let phi: Vec<String> =
        (0..nxi).map(|i| if i == 0 { "\"-0.5*s1^2\"".to_string() } else { "\"0\"".to_string() }).collect();
    let lambda = matrix(2, nxi, |i, j| if i == j % 2 { 1.0 } else { 0.0 });
    let xi0 = format!("[{}]", vec!["0.1"; nxi].join(", "));
    format!(
        "name = \"size\"\n[plant]\nA = {a}\nC = {c}\n[mask]\nstates = [{}]\nPhi = {phi_lin}\nphi = [{}]\nLambda = {lambda}\nxi0 = {xi0}\n",
        states.join(", "),
        phi.join(", ")
    )
}

#[test]
fn largest_supported_dimensions_load_and_one_more_is_refused() {
    let started = Instant::now();
    let d = load(&design_of_size(MAX_STATES - 3, 3)).expect("n = MAX_STATES is supported");
    assert_eq!(d.n(), MAX_STATES);
    assert_refused(
        &design_of_size(MAX_STATES - 2, 3),
        "mask.states",
        &["nxi + nx = 3 + 198 = 201 exceeds the supported maximum of 200"],
    );
    assert!(started.elapsed() < TIME_LIMIT);
}

#[test]
fn matrix_of_300_by_300_is_refused() {
    let big = matrix(300, 300, |_, _| 0.0);
    let started = Instant::now();
    let text = mutate(
        "A = [\n  [-0.5717,  0.0,     1.005,  -0.0006],\n  [ 0.0,     0.0,     1.0,     0.0   ],\n  [-0.1049,  0.0,    -0.6803,  0.0002],\n  [-4.6726, -9.7942, -0.1463, -0.0062],\n]",
        &format!("A = {big}"),
    );
    assert_refused(&text, "plant.A", &["300 rows exceed the supported maximum of 256"]);
    assert!(started.elapsed() < TIME_LIMIT);
    // One row of 300 entries, a vector of 300 entries, 257 states.
    let wide = matrix(2, 300, |_, _| 1.0);
    let text = mutate("C = [\n  [1.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, 1.0, 1.0],\n]", &format!("C = {wide}"));
    assert_refused(&text, "plant.C", &["row 1 has 300 entries, more than the supported maximum of 256"]);
    let long = format!("[{}]", vec!["0.0"; 300].join(", "));
    assert_refused(&with_value("plant", "x0", &long), "plant.x0", &["300 entries exceed the supported maximum of 256"]);
    let states: Vec<String> = (1..=MAX_MATRIX_DIM + 1).map(|i| format!("\"s{i}\"")).collect();
    let text = with_value("mask", "states", &format!("[{}]", states.join(", ")));
    assert_refused(&text, "mask.states", &["more than 256 states"]);
}

#[test]
fn long_state_names_are_refused() {
    let name = "s".repeat(MAX_NAME_LENGTH + 1);
    let text = with_value("mask", "states", &format!("[\"xi1\", \"xi2\", \"{name}\"]"));
    assert_refused(&text, "mask.states[3]", &["longer than 64 characters"]);
}

#[test]
fn attractor_span_and_step_count_are_bounded() {
    let set = |transient: &str, horizon: &str| {
        with_value("attractor", "transient", transient).replacen("horizon = 2000.0", &format!("horizon = {horizon}"), 1)
    };
    assert_refused(&set("100.0", "2e6"), "attractor.horizon", &["exceeds the supported maximum of 1000000 s"]);
    assert_eq!(MAX_ATTRACTOR_SPAN, 1e6);
    // Steps of at most horizon / 100: 1e5 / 0.01 = 1e7 steps is supported, 5e7 is not.
    load(&set("1e5", "1.0")).expect("1e7 attractor steps are supported");
    assert_refused(
        &set("5e5", "1.0"),
        "attractor.horizon",
        &["needs at least 5.000e7 steps", "more than the supported maximum of 2e7"],
    );
    // A tiny horizon caps the step at 1e-6 s.
    assert_refused(&set("100.0", "1e-9"), "attractor.horizon", &["needs at least 1.000e8 steps"]);
    assert_eq!(MAX_ATTRACTOR_STEPS, 2e7);
}

#[test]
fn simulation_step_count_is_bounded() {
    let set = |t_end: &str, dt: &str| {
        with_value("simulation", "t_end", t_end).replacen("dt = 1e-3", &format!("dt = {dt}"), 1)
    };
    // 19531.25 / 2^-10 is exactly 2e7.
    load(&set("19531.25", "0.0009765625")).expect("exactly MAX_SIM_STEPS steps are supported");
    assert_refused(&set("1e5", "1e-3"), "simulation.dt", &["1.000e8 steps exceeds the supported maximum of 2e7"]);
    assert_refused(&set("60.0", "5e-324"), "simulation.dt", &["exceeds the supported maximum"]);
    assert_eq!(MAX_SIM_STEPS, 2e7);
}

#[test]
fn replay_recording_is_bounded() {
    // 1e7 steps of simulation are fine, but recording 5000 s at dt = 1e-3 of 2 outputs is 1e7 values.
    let text = with_value("simulation", "t_end", "1e4").replacen(
        "start = 40.0\nduration = 10.0",
        "start = 6000.0\nduration = 5000.0",
        1,
    );
    assert_refused(&text, "attack[2].duration", &["1.000e7 stored values", "more than the supported maximum of 4e6"]);
    let text = with_value("simulation", "t_end", "1e4").replacen(
        "start = 40.0\nduration = 10.0",
        "start = 6000.0\nduration = 1000.0",
        1,
    );
    load(&text).expect("2e6 recorded values are supported");
    assert_eq!(MAX_REPLAY_VALUES, 4e6);
}

#[test]
fn beta_bounds_are_enforced() {
    let beta = |v: &str| mutate("beta = 100.0", &format!("beta = {v}"));
    load(&beta("1e8")).expect("beta = 1e8 is supported");
    load(&beta("1e-8")).expect("beta = 1e-8 is supported");
    assert_refused(&beta("1e9"), "scaling.beta", &["outside the supported range [1e-8, 1e8]"]);
    assert_refused(&beta("1e-9"), "scaling.beta", &["outside the supported range"]);
    assert_refused(&beta("0.0"), "scaling.beta", &["must be positive"]);
    assert_refused(&beta("-0.0"), "scaling.beta", &["must be positive"]);
    assert_refused(&beta("nan"), "scaling.beta", &["not a finite number"]);
    assert_refused(&beta("1e308"), "scaling.beta", &["outside the supported range"]);
    let search = |lo: &str, hi: &str, points: &str| {
        mutate(
            "beta = 100.0\ncoordinate = 3",
            &format!("search = {{ coordinate = 3, beta_min = {lo}, beta_max = {hi}{points} }}"),
        )
    };
    load(&search("1e-8", "1e8", "")).expect("the widest search is supported");
    assert_refused(&search("1e-9", "10.0", ""), "scaling.search.beta_max", &["must lie in [1e-8, 1e8]"]);
    assert_refused(&search("1.0", "1e9", ""), "scaling.search.beta_max", &["must lie in [1e-8, 1e8]"]);
    assert_refused(&search("10.0", "1.0", ""), "scaling.search.beta_max", &["out of order"]);
    assert_refused(&search("1.0", "10.0", ", points = 2"), "scaling.search.points", &["between 3 and 200"]);
    assert_refused(&search("1.0", "10.0", ", points = 201"), "scaling.search.points", &["between 3 and 200"]);
}

#[test]
fn file_nesting_is_bounded_before_the_toml_parser_runs() {
    // 78 inline tables each behind a 78-segment dotted key (6084 levels in a 12 KB file)
    // overflowed even an 8 MiB stack in the TOML parser before the bound existed.
    let key = vec!["a"; 78].join(".");
    let mut v = String::from("1");
    for _ in 0..78 {
        v = format!("{{ {key} = {v} }}");
    }
    let cases = vec![
        format!("{REFERENCE}\nzz = {v}\n"),
        format!("{REFERENCE}\nzz = {}1{}\n", "[".repeat(100_000), "]".repeat(100_000)),
        format!("{REFERENCE}\nzz = {}1{}\n", "{ a = ".repeat(5000), " }".repeat(5000)),
        format!("{REFERENCE}\n[{}]\n", vec!["a"; 5000].join(".")),
        format!("{REFERENCE}\n{} = 1\n", vec!["a"; 5000].join(".")),
        format!("{REFERENCE}\n[[{}]]\n", vec!["a"; 20].join(".")),
    ];
    for text in cases {
        let outcome = on_stack(DESIGN_STACK, move || {
            let started = Instant::now();
            let r = load(&text);
            assert!(started.elapsed() < TIME_LIMIT);
            Ok(r.map(|_| ()).map_err(|e| e.to_string()))
        })
        .unwrap();
        let msg = outcome.expect_err("too deep");
        assert!(msg.starts_with("limits.toml: "), "{msg}");
        assert!(msg.contains(&format!("deeper than {MAX_NESTING} levels")), "{msg}");
    }
    // Strings and comments do not count, and moderate nesting is left to the key checks.
    let text = format!(
        "{REFERENCE}\n# {}\n[check.\"{}\"]\nzz = {}1{}\n",
        "[{".repeat(1000),
        "[".repeat(1000),
        "[".repeat(10),
        "]".repeat(10)
    );
    assert_refused(&text, &format!("check.\"{}...\"", "[".repeat(32)), &["unknown key"]);
    assert_syntax(&format!("{REFERENCE}\nzz = {}\n", "{ a = ".repeat(40)), &["deeper than 32 levels", "line "]);
}

#[test]
fn keys_that_are_not_bare_are_quoted_in_the_key_path() {
    assert_refused(&format!("\"\" = 1\n{REFERENCE}"), "\"\"", &["limits.toml: \"\": unknown key"]);
    assert_refused(
        &mutate("min_margin = 1.0", "min_margin = 1.0\n\"a.b\\nc\" = 1"),
        "check.\"a.b\\nc\"",
        &["unknown key"],
    );
    let long = "k".repeat(1000);
    let e = load(&mutate("min_margin = 1.0", &format!("min_margin = 1.0\n{long} = 1"))).unwrap_err();
    assert!(e.to_string().len() < 200, "{e}");
}

#[test]
fn hostile_strings_are_shortened_in_messages() {
    let text = mutate("mode = \"mask\"", &format!("mode = \"{}\\n\"", "m".repeat(100_000)));
    let e = load(&text).unwrap_err();
    let msg = e.to_string();
    assert_eq!(e.key(), Some("scaling.mode"));
    assert!(msg.len() < 300 && !msg.contains('\n'), "{msg}");
    let text = mutate("\"-0.5*xi2^2\"", "\"-0.5*xi2^2\\n+ y\"");
    let msg = load(&text).unwrap_err().to_string();
    assert!(!msg.contains('\n') && msg.contains("unexpected character '\\n'"), "{msg}");
}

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

/// `(a1 + .. + a8)^7` (3432 terms, 24024 monomial products) followed by this many `*1` (3432
/// operations each) is close to the expansion-work cap of 32768 operations and still accepted.
const EXPENSIVE_TAIL: usize = 2;

fn names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("a{i}")).collect()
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

#[test]
fn expensive_expansions_are_refused_quickly() {
    let n64 = names(64);
    let sum = n64.join("+");
    let cases = [
        // A power of a 2080-term product: 4.3 million monomial products before the bound existed
        // (about 6 s and 1 GB).
        format!("(({sum})*({sum}))^2"),
        // A 3432-term polynomial multiplied by 1 (or divided, or negated) again and again: about
        // 2 s before the work bound.
        format!("(a1+a2+a3+a4+a5+a6+a7+a8)^7{}", "*1".repeat(1900)),
        format!("(a1+a2+a3+a4+a5+a6+a7+a8)^7{}", "/1".repeat(1900)),
        format!("{}(a1+a2+a3+a4+a5+a6+a7+a8)^7", "-".repeat(MAX_DEPTH - 1)),
        format!("(a1+a2+a3+a4+a5+a6+a7+a8)^7{}", "*1".repeat(EXPENSIVE_TAIL + 1)),
    ];
    for src in &cases {
        assert!(src.len() <= MAX_LENGTH);
        let started = Instant::now();
        let e = poly::parse(src, &n64).unwrap_err();
        let elapsed = started.elapsed();
        assert!(elapsed < Duration::from_secs(1), "{elapsed:?} for {:?}: {e}", &src[..60]);
        assert!(e.message.contains("terms") || e.message.contains("too expensive"), "{e}");
    }
    // Sums cost linear work, and the most expensive accepted expressions are still fast.
    let accepted = [
        format!("(a1+a2+a3+a4+a5+a6+a7+a8)^7{}", "+1".repeat(1900)),
        format!("{}(a1+a2+a3+a4+a5+a6+a7+a8)^7", "-".repeat(EXPENSIVE_TAIL)),
        format!("(a1+a2+a3+a4+a5+a6+a7+a8)^7{}", "*1".repeat(EXPENSIVE_TAIL)),
    ];
    for src in &accepted {
        let started = Instant::now();
        let p = poly::parse(src, &n64).unwrap();
        let elapsed = started.elapsed();
        assert!(elapsed < Duration::from_secs(1), "{elapsed:?} for {:?}", &src[..60]);
        assert!(p.terms().len() >= 3432);
    }
    // A long sum written out by hand is accepted.
    let mut terms = Vec::new();
    for i in 1..=28 {
        for j in i..=28 {
            terms.push(format!("a{i}*a{j}"));
        }
    }
    let src = terms.join("+");
    assert!(src.len() <= MAX_LENGTH, "{}", src.len());
    let p = poly::parse(&src, &n64).unwrap();
    assert_eq!(p.terms().len(), terms.len());
}

#[test]
fn worst_case_design_load_time_is_bounded() {
    // 199 mask states each with the most expensive accepted kind of expression.
    let nxi = MAX_STATES - 1;
    let mut text = design_of_size(1, nxi);
    let expensive = format!("\"(s1+s2+s3+s4+s5+s6+s7+s8)^7{}\"", "*1".repeat(EXPENSIVE_TAIL));
    let phi: Vec<String> = (0..nxi).map(|_| expensive.clone()).collect();
    let start = text.find("phi = [").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    text.replace_range(start..end, &format!("phi = [{}]", phi.join(", ")));
    let started = Instant::now();
    let outcome = load(&text);
    let elapsed = started.elapsed();
    eprintln!("worst-case design: {:?} in {elapsed:?}", outcome.as_ref().map(|_| ()).map_err(|e| e.to_string()));
    assert!(elapsed < Duration::from_secs(60), "{elapsed:?}");
}
