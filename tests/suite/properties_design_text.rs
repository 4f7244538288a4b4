//! Property tests of the design-file loader ([`chaosmask::design::parse_design`]) and of the
//! sanitiser that turns a design's `name` into a path component
//! ([`chaosmask::design::sanitize_name`]). The expression parser has its own properties in
//! tests/properties_phi.rs, and every limit on the input its deterministic test in
//! tests/input_limits.rs.
//!
//! The claims:
//!
//! - the loader, given any bytes (the reference design truncated, with lines deleted, duplicated
//!   or swapped, numbers replaced by hostile values such as `1e308`, `-0.0`, `nan`, `1e999` or
//!   400-digit integers, values replaced by values of another type, random bytes inserted
//!   including invalid UTF-8, deep nesting, very long strings), returns a design or a
//!   [`DesignError`](chaosmask::design::DesignError) whose message starts with `fuzz.toml: `
//!   and, for a refused value, names a non-empty key path on one line; it never panics and
//!   never overflows the stack;
//! - a random `name` is accepted exactly when it is non-blank and at most 200 bytes, and the file
//!   stem derived from it is a safe path component;
//! - `sanitize_name` never yields a string with `/`, `\` or `..`, never an empty one, never more
//!   than 100 characters.
//!
//! Case count: each property runs the number of cases in the environment variable
//! `CHAOSMASK_PROPTEST_CASES` when it is set, otherwise a default chosen so that each test takes
//! a few seconds at most in `cargo test --release` on two cores. For a long run:
//!
//! ```text
//! CHAOSMASK_PROPTEST_CASES=50000 cargo test --release --test properties_design_text
//! ```
//!
//! Seed: the cases come from the fixed seed `SEED` (tests/common/props.rs), so a run of the test
//! suite (and CI) is reproducible; a failure found there fails again on every machine. To explore
//! other cases, set `CHAOSMASK_PROPTEST_SEED` to another integer, or to `random`:
//!
//! ```text
//! CHAOSMASK_PROPTEST_SEED=random CHAOSMASK_PROPTEST_CASES=50000 cargo test --release --test properties_design_text
//! ```
//!
//! Failing cases are printed with their input and are not persisted to disk. The configuration
//! and the checks of one input shared with the other input tests are in tests/common/props.rs.

use crate::common;

use chaosmask::design::{parse_design, sanitize_name};
use common::props::{assert_safe_component, check_design, check_design_on_stack, config};
use common::{REFERENCE, replace_once};
use proptest::prelude::*;
use proptest::sample::{Index, select};
use std::path::Path;
use toml::Value;

// Default case counts; each property then takes at most about 2 s in `cargo test --release` on
// two busy cores (most take well under 1 s).

/// Default cases of the text-mutation properties of design files.
const DESIGN_CASES: u32 = 1024;
/// Default cases of the structured-mutation, name and sanitiser properties.
const STRUCTURED_CASES: u32 = 768;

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

    /// A random `name`: accepted exactly when it is 1 to 64 bytes of `[A-Za-z0-9._-]` and not
    /// only dots (docs/design-file.md), and the file stem derived from it is always a safe path
    /// component.
    #[test]
    fn any_design_name_gives_a_safe_file_stem(name in prop_oneof![
        "\\PC{0,60}",
        any::<String>(),
        prop::collection::vec(select(&["../", "/", "\\", "..", ".", "", "é", "日本", "a", "-", "_", "Z9", " ", "\t", "C:", "~"][..]), 0..80)
            .prop_map(|v| v.concat()),
    ]) {
        let line = format!("name = {}", Value::String(name.clone()));
        let text = replace_once(REFERENCE, "name = \"b747-rossler\"", &line);
        let identifier = (1..=64).contains(&name.len())
            && name.bytes().all(|b| b.is_ascii_alphanumeric() || b"._-".contains(&b))
            && name.bytes().any(|b| b != b'.');
        match check_design(text.as_bytes())? {
            Ok(d) => {
                prop_assert!(identifier, "accepted {:?}", name);
                prop_assert_eq!(&d.name, &name);
                assert_safe_component(&d.file_stem())?;
            }
            Err(e) => {
                prop_assert_eq!(e.key(), Some("name"), "{}", e);
                prop_assert!(!identifier, "refused {:?}", name);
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
