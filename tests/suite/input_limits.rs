//! Deterministic tests of every limit on what the toolkit reads from a user, each pinned on both
//! sides: matrix dimensions ([`MAX_MATRIX_DIM`]), the extended dimension ([`MAX_STATES`]), state
//! names ([`MAX_NAME_LENGTH`]), the attractor's span and step count, the simulation's step
//! count, the replay recording's size, the beta bounds, file nesting ([`MAX_NESTING`]), key
//! quoting and the shortening of hostile strings in messages, the expression parser's
//! expansion-work cap, and the worst-case load time of a design. (The expression length, depth,
//! degree and term bounds are pinned in tests/properties_phi.rs, beside their properties; the
//! loader's properties are in tests/properties_design_text.rs.)
//!
//! Nothing here is random: `cargo test --release --test input_limits` reproduces every case.
//! Edits of the reference design go through `replace_once` (tests/common/mod.rs), so an edit
//! whose pattern is missing fails loudly instead of testing the unchanged design.

use crate::common;

use chaosmask::design::{
    DesignError, MAX_ATTRACTOR_SPAN, MAX_ATTRACTOR_STEPS, MAX_ENTRY, MAX_FILE_BYTES, MAX_MASK_STATES, MAX_MATRIX_DIM,
    MAX_MONTE_CARLO_WORK, MAX_NAME_LENGTH, MAX_NESTING, MAX_PHI_WORK, MAX_REPLAY_VALUES, MAX_SIM_STEPS, MAX_STATES,
    parse_design,
};
use chaosmask::poly::{self, MAX_DEPTH, MAX_LENGTH};
use common::props::{DESIGN_STACK, TIME_LIMIT, names, on_stack};
use common::{REFERENCE, reference_with, replace_once};
use std::path::Path;
use std::time::{Duration, Instant};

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

fn load(text: &str) -> Result<chaosmask::design::Design, DesignError> {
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
    let text = reference_with(
        "A = [\n  [-0.5717,  0.0,     1.005,  -0.0006],\n  [ 0.0,     0.0,     1.0,     0.0   ],\n  [-0.1049,  0.0,    -0.6803,  0.0002],\n  [-4.6726, -9.7942, -0.1463, -0.0062],\n]",
        &format!("A = {big}"),
    );
    assert_refused(&text, "plant.A", &[&format!("300 rows exceed the supported maximum of {MAX_MATRIX_DIM}")]);
    assert!(started.elapsed() < TIME_LIMIT);
    // One row of 300 entries, a vector of 300 entries, 257 states.
    let wide = matrix(2, 300, |_, _| 1.0);
    let text = reference_with("C = [\n  [1.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, 1.0, 1.0],\n]", &format!("C = {wide}"));
    assert_refused(
        &text,
        "plant.C",
        &[&format!("row 1 has 300 entries, more than the supported maximum of {MAX_MATRIX_DIM}")],
    );
    let long = format!("[{}]", vec!["0.0"; 300].join(", "));
    let msg = format!("300 entries exceed the supported maximum of {MAX_MATRIX_DIM}");
    assert_refused(&with_value("plant", "x0", &long), "plant.x0", &[&msg]);
    // The matrix limit is the extended-dimension limit: one is never reached before the other.
    assert_eq!(MAX_MATRIX_DIM, MAX_STATES);
}

/// The mask has at most [`MAX_MASK_STATES`] states: that many load, one more is refused with
/// the key. Before: 198 mask states were accepted and `synth` ran past 10 minutes.
#[test]
fn mask_states_are_bounded() {
    let d = load(&design_of_size(4, MAX_MASK_STATES)).expect("MAX_MASK_STATES mask states are supported");
    assert_eq!(d.mask.nxi(), MAX_MASK_STATES);
    let msg = format!("{} mask states exceed the supported maximum of {MAX_MASK_STATES}", MAX_MASK_STATES + 1);
    assert_refused(&design_of_size(4, MAX_MASK_STATES + 1), "mask.states", &[&msg]);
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
        replace_once(
            &with_value("attractor", "transient", transient),
            "horizon = 2000.0",
            &format!("horizon = {horizon}"),
        )
    };
    assert_refused(&set("100.0", "2e6"), "attractor.horizon", &["exceeds the supported maximum of 1000000 s"]);
    assert_eq!(MAX_ATTRACTOR_SPAN, 1e6);
    // Each of the 16 trajectories runs its own transient: 16 x 7e4 + 1 s is past the span limit.
    assert_refused(&set("7e4", "1.0"), "attractor.horizon", &["trajectories x transient + horizon = 1120001 s"]);
    // Steps of at most horizon / 100: (16 x 6249.9375 + 1) / 0.01 = 1e7 steps is supported,
    // (16 x 31249.9375 + 1) / 0.01 = 5e7 is not.
    load(&set("6249.9375", "1.0")).expect("1e7 attractor steps are supported");
    assert_refused(
        &set("31249.9375", "1.0"),
        "attractor.horizon",
        &["needs at least 5.000e7 steps", "more than the supported maximum of 2e7"],
    );
    // A tiny horizon caps the step at 1e-6 s.
    // (16 x 100 + 1e-9) s at 1e-6 s a step is 1.6e9 steps.
    assert_refused(&set("100.0", "1e-9"), "attractor.horizon", &["needs at least 1.600e9 steps"]);
    assert_eq!(MAX_ATTRACTOR_STEPS, 2e7);
}

#[test]
fn simulation_step_count_is_bounded() {
    let set = |t_end: &str, dt: &str| {
        replace_once(&with_value("simulation", "t_end", t_end), "dt = 1e-3", &format!("dt = {dt}"))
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
    let text = replace_once(
        &with_value("simulation", "t_end", "1e4"),
        "start = 40.0\nduration = 10.0",
        "start = 6000.0\nduration = 5000.0",
    );
    assert_refused(&text, "attack[2].duration", &["1.000e7 stored values", "more than the supported maximum of 4e6"]);
    let text = replace_once(
        &with_value("simulation", "t_end", "1e4"),
        "start = 40.0\nduration = 10.0",
        "start = 6000.0\nduration = 1000.0",
    );
    load(&text).expect("2e6 recorded values are supported");
    assert_eq!(MAX_REPLAY_VALUES, 4e6);
}

#[test]
fn beta_bounds_are_enforced() {
    let beta = |v: &str| reference_with("beta = 100.0", &format!("beta = {v}"));
    load(&beta("1e8")).expect("beta = 1e8 is supported");
    load(&beta("1e-8")).expect("beta = 1e-8 is supported");
    assert_refused(&beta("1e9"), "scaling.beta", &["outside the supported range [1e-8, 1e8]"]);
    assert_refused(&beta("1e-9"), "scaling.beta", &["outside the supported range"]);
    assert_refused(&beta("0.0"), "scaling.beta", &["must be positive"]);
    assert_refused(&beta("-0.0"), "scaling.beta", &["must be positive"]);
    assert_refused(&beta("nan"), "scaling.beta", &["not a finite number"]);
    assert_refused(&beta("1e308"), "scaling.beta", &["outside the supported range"]);
    let search = |lo: &str, hi: &str, points: &str| {
        reference_with(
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
        &reference_with("min_margin = 1.0", "min_margin = 1.0\n\"a.b\\nc\" = 1"),
        "check.\"a.b\\nc\"",
        &["unknown key"],
    );
    let long = "k".repeat(1000);
    let e = load(&reference_with("min_margin = 1.0", &format!("min_margin = 1.0\n{long} = 1"))).unwrap_err();
    // The 1000-byte key is cut to 32 characters; the rest is the list of the 12 known keys.
    assert!(e.to_string().len() < 300 && !e.to_string().contains(&"k".repeat(40)), "{e}");
}

#[test]
fn hostile_strings_are_shortened_in_messages() {
    let text = reference_with("mode = \"mask\"", &format!("mode = \"{}\\n\"", "m".repeat(100_000)));
    let e = load(&text).unwrap_err();
    let msg = e.to_string();
    assert_eq!(e.key(), Some("scaling.mode"));
    assert!(msg.len() < 300 && !msg.contains('\n'), "{msg}");
    let text = reference_with("\"-0.5*xi2^2\"", "\"-0.5*xi2^2\\n+ y\"");
    let msg = load(&text).unwrap_err().to_string();
    assert!(!msg.contains('\n') && msg.contains("unexpected character '\\n'"), "{msg}");
}

/// `(a1 + .. + a8)^7` (3432 terms, 24024 monomial products) followed by this many `*1` (3432
/// operations each) is close to the expansion-work cap of 32768 operations and still accepted.
const EXPENSIVE_TAIL: usize = 2;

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

/// Matrix and vector entries are bounded in magnitude by [`MAX_ENTRY`], with the entry's key
/// path; the bound itself loads. Before: 1e308 in `plant.A` exited 1 with "SVD did not
/// converge" and no key (validate printed it as an error and analyze failed the same way).
#[test]
fn entry_magnitudes_are_bounded_with_the_key_path() {
    let row = "[-0.5717,  0.0,     1.005,  -0.0006]";
    for v in ["1e308", "-1e30", "100000000.5"] {
        let text = reference_with(row, &format!("[{v},  0.0,     1.005,  -0.0006]"));
        assert_refused(&text, "plant.A[1][1]", &["exceeds the supported magnitude", "1e8", "rescale"]);
    }
    let d = load(&reference_with(row, "[-1e8,  0.0,     1.005,  -0.0006]")).expect("1e8 is supported");
    assert_eq!(d.plant.a[(0, 0)], -MAX_ENTRY);
    assert_refused(&with_value("mask", "xi0", "[1e9, 0.0, 0.0]"), "mask.xi0[1]", &["exceeds the supported magnitude"]);
}

/// The binary on 1e308: exit 2 naming the file and the key, for every command.
#[test]
fn a_huge_entry_is_an_input_error_for_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.toml");
    let row = "[-0.5717,  0.0,     1.005,  -0.0006]";
    std::fs::write(&path, reference_with(row, "[-1e308,  0.0,     1.005,  -0.0006]")).unwrap();
    for cmd in ["validate", "analyze", "synth", "simulate", "check"] {
        let out =
            std::process::Command::new(env!("CARGO_BIN_EXE_chaosmask")).args([cmd, "-q"]).arg(&path).output().unwrap();
        // `check` reports an invalid file on its result line (stdout), the others on stderr.
        let err = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
        assert!(err.contains("huge.toml") && err.contains("plant.A[1][1]"), "{cmd}: {err}");
    }
}

/// Only a regular file of at most [`MAX_FILE_BYTES`] is read, refused before reading: a FIFO
/// (which blocked forever), `/dev/zero` (which grew to 8 GB), a folder, and a file one byte over
/// the cap; a file at the cap is read (and then refused for its content, not its size). Each
/// ends within the time limit with exit 2 and the reason.
#[test]
fn only_bounded_regular_files_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("design.fifo");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path that outlives the call.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let at_cap = dir.path().join("at-cap.toml");
    std::fs::write(&at_cap, vec![b'#'; MAX_FILE_BYTES as usize]).unwrap();
    let over = dir.path().join("over.toml");
    std::fs::write(&over, vec![b'#'; MAX_FILE_BYTES as usize + 1]).unwrap();
    let cases: [(&Path, &str); 5] = [
        (&fifo, "not a regular file (a FIFO)"),
        (Path::new("/dev/zero"), "not a regular file (a character device)"),
        (dir.path(), "not a regular file (a directory)"),
        (&over, &format!("larger than the supported maximum of {MAX_FILE_BYTES} bytes")),
        (&at_cap, "name: missing"),
    ];
    for (path, reason) in cases {
        let started = Instant::now();
        let out =
            std::process::Command::new(env!("CARGO_BIN_EXE_chaosmask")).args(["validate"]).arg(path).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {err}", path.display());
        assert!(err.contains(&path.display().to_string()) && err.contains(reason), "{}: {err}", path.display());
        assert!(started.elapsed() < TIME_LIMIT, "{}: {:?}", path.display(), started.elapsed());
    }
}

/// A mask of `nxi` states whose every component is `1 - 1e-3 (xi1 + .. + xink)^degree`.
fn dense_mask(nxi: usize, degree: u32) -> String {
    let names: Vec<String> = (1..=nxi).map(|i| format!("s{i}")).collect();
    let sum = names.join("+");
    let text = design_of_size(4, nxi);
    let phi: Vec<String> = (0..nxi).map(|_| format!("\"1-1e-3*({sum})^{degree}\"")).collect();
    let start = text.find("phi = [").expect("the design has phi");
    let end = start + text[start..].find('\n').expect("one line");
    format!("{}phi = [{}]{}", &text[..start], phi.join(", "), &text[end..])
}

/// `phi` with its Jacobian has at most [`MAX_PHI_WORK`] terms. A dense cubic in 16 states
/// counts, per component, 1 (the constant) + 16 * 2 (`s_i^3`) + 240 * 3 (`s_i^2 s_j`) +
/// 560 * 4 (`s_i s_j s_k`) = 2993, so 47888 in all: it loads. The quartic has C(19, 4) = 3876
/// terms per component and is refused with the key. Before: the quartic loaded and `synth`
/// ran past 5 minutes.
#[test]
fn the_total_work_of_phi_is_bounded() {
    assert_eq!(1 + 16 * 2 + 240 * 3 + 560 * 4, 2993);
    const { assert!(16 * 2993 <= MAX_PHI_WORK) };
    let d = load(&dense_mask(16, 3)).expect("a dense cubic in 16 states is within the limit");
    assert_eq!(d.mask.phi.components()[0].terms().len(), 1 + 816);
    let msg = format!("more than the supported maximum of {MAX_PHI_WORK}");
    assert_refused(&dense_mask(16, 4), "mask.phi", &[&msg, "derivatives"]);
}

/// The Monte Carlo detection study's work `runs x (2 + attacks) x t_end / dt x n^2` is bounded
/// by [`MAX_MONTE_CARLO_WORK`] at load time, with the key `simulation.runs`. The shipped noisy
/// design (100 runs, 3 attacks, 60 000 steps, n = 7) is 100 * 5 * 60000 * 49 = 1.47e9 and
/// loads; at 100 000 runs (1.47e12, within the runs bound) it is refused; without sensor noise
/// there is no study, and the same runs load. Before: accepted, and the study would run for
/// hours.
#[test]
fn the_monte_carlo_work_is_bounded() {
    let noisy = std::fs::read_to_string("designs/b747-rossler-noisy.toml").unwrap();
    let d = load(&noisy).expect("the shipped noisy design loads");
    let work = d.simulation.runs * (2 + d.attacks.len()) * (d.simulation.t_end / d.simulation.dt).round() as usize * 49;
    assert_eq!(work, 100 * 5 * 60_000 * 49);
    assert!((work as f64) < MAX_MONTE_CARLO_WORK);
    let many = replace_once(&noisy, "runs = 100\n", "runs = 100000\n");
    assert_refused(
        &many,
        "simulation.runs",
        &["detection study", "500000 runs", "exceeds the supported maximum of 1e10"],
    );
    let quiet = replace_once(&many, "noise_std = 0.05\n", "noise_std = 0.0\n");
    assert!(load(&quiet).is_ok());
}
