//! `chaosmask check DESIGN... [--format text|json|junit]`: the CI gate.

use super::progress::Bar;
use super::{Failure, print_json};
use chaosmask::check::{CheckResult, Verdict, check_all, exit_code};
use chaosmask::junit::junit;
use chaosmask::text::Number;
use std::path::PathBuf;

/// Output formats of `check`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// One line per design and a summary.
    Text,
    /// JSON on stdout.
    Json,
    /// JUnit XML on stdout.
    Junit,
}

fn line(r: &CheckResult) -> String {
    let v = match r.verdict {
        Verdict::Pass => "PASS",
        Verdict::Fail => "FAIL",
        Verdict::Invalid => "INVALID",
    };
    let at_least = if r.margin_lower_bound { ">=" } else { "" };
    let margin = r.margin.map_or("-".into(), |m| format!("{at_least}{m:.4}", m = Number::of(m)));
    let gain = r.gain_norm.map_or("-".into(), |g| format!("{g:.4}", g = Number::of(g)));
    let status = r.lmi_status.map_or("-", |s| s.as_str());
    let design = chaosmask::text::visible(&r.design);
    let kind = if r.margin_kind == Some(chaosmask::check::MarginKind::Gain) { "gain" } else { "lmi" };
    format!(
        "{v:<8} {design:<32} lmi {status:<10} {kind:<4} margin {margin:<12} ||L|| {gain:<12} {:.2} s",
        Number::of(r.seconds)
    )
}

/// Checks the designs; the exit code is 0 (all pass), 1 (a failure) or 2 (an invalid file).
pub fn run(paths: &[PathBuf], format: Format, quiet: bool) -> Result<u8, Failure> {
    let threads = chaosmask::parallel::available_threads();
    let bar = Bar::counter(quiet, "check", paths.len() as u64);
    let results = check_all(paths, threads, &|r: &CheckResult| bar.done_one(&r.design));
    bar.finish();
    match format {
        Format::Text => {
            for r in &results {
                outln!("{}", line(r));
                for f in &r.failures {
                    outln!("         - {}", chaosmask::text::visible(f));
                }
            }
            let count = |v: Verdict| results.iter().filter(|r| r.verdict == v).count();
            outln!(
                "{} designs: {} passed, {} failed, {} invalid",
                results.len(),
                count(Verdict::Pass),
                count(Verdict::Fail),
                count(Verdict::Invalid)
            );
        }
        Format::Json => print_json(&results)?,
        Format::Junit => out!("{}", junit(&results)),
    }
    Ok(exit_code(&results))
}
