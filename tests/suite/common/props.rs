//! What the property tests of user input share (tests/properties_design_text.rs,
//! tests/properties_phi.rs) and what the deterministic limit tests (tests/input_limits.rs) reuse:
//! the proptest configuration, the check of one design file, running on a small stack, and the
//! text of a panic.
//!
//! Case count: each property runs the number of cases in the environment variable
//! `CHAOSMASK_PROPTEST_CASES` when it is set, otherwise a default chosen so that each test takes
//! a few seconds at most in `cargo test --release` on two cores.
//!
//! Seed: the cases come from the fixed seed [`SEED`], so a run of the test suite (and CI) is
//! reproducible; a failure found there fails again on every machine. `CHAOSMASK_PROPTEST_SEED`
//! set to another integer explores other cases, set to `random` draws a fresh seed. Failing
//! cases are printed with their input and are not persisted to disk.

use chaosmask::design::{self, DesignError, parse_design};
use proptest::prelude::*;
use proptest::test_runner::{RngSeed, TestCaseError};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

/// Stack of the threads that run the deep-nesting cases of the expression parser.
pub const SMALL_STACK: usize = 256 * 1024;

/// Stack of the threads that run hostile design files (half the default test-thread stack).
pub const DESIGN_STACK: usize = 1024 * 1024;

/// No single input may take this long (a blow-up takes seconds to minutes; a parse takes
/// milliseconds, so this only catches runaway work, even on a loaded machine).
pub const TIME_LIMIT: Duration = Duration::from_secs(5);

/// The seed of every property unless `CHAOSMASK_PROPTEST_SEED` says otherwise.
pub const SEED: u64 = 0x00C4_A05A_5C00;

/// `CHAOSMASK_PROPTEST_CASES` if it is set (to a number), else `default_cases`. The random-system
/// properties of tests/robustness.rs read it too.
pub fn cases(default_cases: u32) -> u32 {
    std::env::var("CHAOSMASK_PROPTEST_CASES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(default_cases)
}

/// The proptest configuration: [`cases`]`(default_cases)` cases, and the seed [`SEED`] unless
/// `CHAOSMASK_PROPTEST_SEED` is set (`random` draws a fresh one).
pub fn config(default_cases: u32) -> ProptestConfig {
    let rng_seed = match std::env::var("CHAOSMASK_PROPTEST_SEED") {
        Ok(v) if v.trim() == "random" => RngSeed::Random,
        Ok(v) => RngSeed::Fixed(
            v.trim().parse().unwrap_or_else(|_| panic!("CHAOSMASK_PROPTEST_SEED={v:?} is not an integer or `random`")),
        ),
        Err(_) => RngSeed::Fixed(SEED),
    };
    ProptestConfig { failure_persistence: None, rng_seed, ..ProptestConfig::with_cases(cases(default_cases)) }
}

/// The input for a failure message (lossy UTF-8, escaped, cut when very long).
pub fn show(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    if text.chars().count() <= 8000 {
        format!("{text:?}")
    } else {
        let head: String = text.chars().take(8000).collect();
        format!("{head:?}... ({} bytes in all)", bytes.len())
    }
}

/// The message of a panic payload.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// A path component is safe: no separators, no `..`, not empty, not hidden, at most 100 chars.
pub fn assert_safe_component(s: &str) -> Result<(), TestCaseError> {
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
pub fn check_design(bytes: &[u8]) -> Result<Result<design::Design, DesignError>, TestCaseError> {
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
pub fn on_stack<T: Send + 'static>(
    stack: usize,
    f: impl FnOnce() -> Result<T, TestCaseError> + Send + 'static,
) -> Result<T, TestCaseError> {
    let handle = std::thread::Builder::new().stack_size(stack).spawn(f).expect("spawn a thread");
    match handle.join() {
        Ok(r) => r,
        Err(p) => Err(TestCaseError::fail(format!("thread panicked: {}", panic_message(p.as_ref())))),
    }
}

/// [`check_design`] on a thread with a [`DESIGN_STACK`] stack.
pub fn check_design_on_stack(bytes: Vec<u8>) -> Result<(), TestCaseError> {
    on_stack(DESIGN_STACK, move || check_design(&bytes).map(|_| ()))
}

/// The state names `xi1, xi2, xi3` of the reference mask.
pub fn xi() -> Vec<String> {
    vec!["xi1".into(), "xi2".into(), "xi3".into()]
}

/// The variable names `a1, .., an`.
pub fn names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("a{i}")).collect()
}
