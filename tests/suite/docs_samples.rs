//! The command samples in README.md and docs/*.md are the real binary's output: every code
//! block whose first line is `$ chaosmask ...` is run (from the package root, with its output
//! files redirected to a temporary folder) and its output compared line by line, with wall-clock
//! timings masked. A stale sample fails the test suite.
//!
//! Text must match exactly; numbers match to a relative 2e-3. Some figures (a solver's
//! estimate, the min-gain search's ||L||) move between machines with OpenBLAS's kernel, by up to
//! 0.6 % (the min-gain ||L|| of b747-rossler-noisy: 1.9573 to 1.9690 over the Sandybridge,
//! Prescott, Haswell, Zen and SkylakeX kernels), within what tests/machine_independence.rs
//! allows but above what a staleness test should. So the samples are written and checked with
//! one kernel, [`KERNEL`], which every x86-64 machine with AVX2 runs (elsewhere the variable is
//! ignored); a changed message, a new line or a figure that moved by more than 2e-3 is then a
//! stale sample, on any such machine.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

/// The OpenBLAS kernel the samples are produced with: `OPENBLAS_CORETYPE=Haswell chaosmask ...`
/// regenerates a sample.
const KERNEL: &str = "Haswell";

/// One `$ chaosmask ...` block: the file and line it starts at, the command line, the output.
struct Sample {
    file: PathBuf,
    line: usize,
    command: String,
    output: Vec<String>,
}

fn samples(file: &Path) -> Vec<Sample> {
    let text = std::fs::read_to_string(file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        if lines[k].trim() == "```" && lines.get(k + 1).is_some_and(|l| l.starts_with("$ chaosmask ")) {
            let end = (k + 2..lines.len()).find(|&j| lines[j].trim() == "```").expect("a closed block");
            out.push(Sample {
                file: file.to_path_buf(),
                line: k + 2,
                command: lines[k + 1][2..].to_string(),
                output: lines[k + 2..end].iter().map(|l| l.to_string()).collect(),
            });
            k = end;
        }
        k += 1;
    }
    out
}

/// `line` with its wall-clock timings replaced by `T`: the stage time after "steps, ", the last
/// column of a `check` line, and the time of a beta search ("points in X s").
fn masked(line: &str) -> String {
    let mut s = line.to_string();
    let mask_after = |s: &mut String, marker: &str| {
        if let Some(i) = s.find(marker) {
            let start = i + marker.len();
            let len = s[start..].find(" s").unwrap_or(0);
            s.replace_range(start..start + len, "T");
        }
    };
    mask_after(&mut s, " steps, ");
    mask_after(&mut s, " points in ");
    if ["PASS ", "FAIL ", "INVALID "].iter().any(|p| s.starts_with(p))
        && let Some(body) = s.strip_suffix(" s")
        && let Some(i) = body.rfind(' ')
    {
        s = format!("{} T s", &body[..i]);
    }
    s
}

/// Runs a sample's command from the package root: globs expanded in byte order (as the shell
/// does in the C locale), an output file or folder of the command put in `tmp`, and `tmp`'s
/// path written back as the sample's own in the output.
fn run(sample: &Sample, tmp: &Path) -> Vec<String> {
    let mut args: Vec<String> = Vec::new();
    let words: Vec<&str> = sample.command.split_whitespace().skip(1).collect();
    let mut renames: Vec<(String, String)> = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let w = words[i];
        if (w == "-o" || w == "--output") && i + 1 < words.len() {
            let target = tmp.join(words[i + 1]);
            renames.push((target.display().to_string(), words[i + 1].to_string()));
            args.push(w.to_string());
            args.push(target.display().to_string());
            i += 2;
            continue;
        }
        if w.contains('*') {
            // One `*` in the file name: DIR/PREFIX*SUFFIX.
            let (dir, pattern) = w.rsplit_once('/').unwrap_or((".", w));
            let (prefix, suffix) = pattern.split_once('*').unwrap();
            let mut found: Vec<String> = std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix) && n.ends_with(suffix) && n.len() >= prefix.len() + suffix.len())
                .map(|n| format!("{dir}/{n}"))
                .collect();
            found.sort();
            args.extend(found);
        } else {
            args.push(w.to_string());
        }
        i += 1;
    }
    if words.first() == Some(&"report") && !words.contains(&"-o") {
        // The default folder is reports/<name>/, which the repository commits: write elsewhere.
        let target = tmp.join("report");
        renames.push((target.display().to_string(), "reports/b747-rossler".to_string()));
        args.push("-o".into());
        args.push(target.display().to_string());
    }
    let out = Command::new(BIN).args(&args).env("OPENBLAS_CORETYPE", KERNEL).output().unwrap();
    let mut text = String::from_utf8_lossy(&out.stdout).into_owned();
    text.push_str(&String::from_utf8_lossy(&out.stderr));
    for (from, to) in &renames {
        text = text.replace(from.as_str(), to);
    }
    text.trim_end_matches('\n').lines().map(masked).collect()
}

#[test]
fn every_command_sample_in_the_docs_is_current() {
    let mut files = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir("docs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    let all: Vec<Sample> = files.iter().flat_map(|f| samples(f)).collect();
    assert!(all.len() >= 7, "the README shows at least seven commands, found {}", all.len());
    let mut stale = Vec::new();
    for s in &all {
        let tmp = tempfile::tempdir().unwrap();
        let got = run(s, tmp.path());
        let want: Vec<String> = s.output.iter().map(|l| masked(l)).collect();
        let same = got.len() == want.len() && got.iter().zip(&want).all(|(a, b)| same_line(a, b));
        if !same {
            let first = got.iter().zip(&want).position(|(a, b)| !same_line(a, b)).unwrap_or(got.len().min(want.len()));
            stale.push(format!(
                "{}:{}: `{}` line {}:\n  doc: {:?}\n  now: {:?}",
                s.file.display(),
                s.line,
                s.command,
                first + 1,
                want.get(first),
                got.get(first)
            ));
        }
    }
    assert!(stale.is_empty(), "stale samples (regenerate them from the binary):\n{}", stale.join("\n"));
}

/// Relative tolerance on the numbers of a sample (see the module documentation).
const NUMBER_TOLERANCE: f64 = 2e-3;

/// A line cut into text and the numbers standing alone in it (not part of a word such as
/// `b747` or `xi2`).
fn pieces(line: &str) -> Vec<Result<f64, String>> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut text = String::new();
    let mut i = 0;
    while i < b.len() {
        let free = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.');
        let starts = b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if free && starts {
            let mut j = i + 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            if j + 1 < b.len() && b[j] == b'.' && b[j + 1].is_ascii_digit() {
                j += 1;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
            }
            if j < b.len() && b[j] == b'e' {
                let mut k = j + 1;
                if k < b.len() && (b[k] == b'-' || b[k] == b'+') {
                    k += 1;
                }
                if k < b.len() && b[k].is_ascii_digit() {
                    while k < b.len() && b[k].is_ascii_digit() {
                        k += 1;
                    }
                    j = k;
                }
            }
            // A number glued to a following letter (a hash, a unit like "2x") stays text.
            if j == b.len() || !(b[j].is_ascii_alphabetic() || b[j] == b'_') {
                out.push(Err(std::mem::take(&mut text)));
                out.push(Ok(line[i..j].parse().expect("a number")));
                i = j;
                continue;
            }
            text.push_str(&line[i..j]);
            i = j;
            continue;
        }
        text.push(b[i] as char);
        i += 1;
    }
    out.push(Err(text));
    out
}

/// Same text, and the same numbers to [`NUMBER_TOLERANCE`].
fn same_line(a: &str, b: &str) -> bool {
    let (pa, pb) = (pieces(a), pieces(b));
    pa.len() == pb.len()
        && pa.iter().zip(&pb).all(|(x, y)| match (x, y) {
            (Err(s), Err(t)) => s == t,
            (Ok(u), Ok(v)) => u == v || (u - v).abs() <= NUMBER_TOLERANCE * u.abs().max(v.abs()),
            _ => false,
        })
}

#[test]
fn lines_compare_text_exactly_and_numbers_to_the_tolerance() {
    assert!(same_line("margin 7.1622 ||L|| 109.8560", "margin 7.1630 ||L|| 109.8500"));
    assert!(!same_line("margin 7.1622", "margin 7.2622"));
    assert!(!same_line("margin 7.1622 (exposed)", "margin 7.1622 (stealthy)"));
    assert!(same_line("b747-rossler: eig = -0.6294-0.3170j", "b747-rossler: eig = -0.6295-0.3170j"));
    assert!(!same_line("b747-rossler", "b748-rossler"));
    assert!(!same_line("sha256: 3fc38f", "sha256: 3fc39f"));
    assert!(same_line("x = 1.250e-4", "x = 1.251e-4") && !same_line("x = 1e-4", "x = 1e-5"));
}

#[test]
fn the_mask_hides_only_timings() {
    assert_eq!(
        masked("  attractor box: sigma = [1.7]  (33188 steps, 0.010 s; first-half vs whole change 0.798 %)"),
        "  attractor box: sigma = [1.7]  (33188 steps, T s; first-half vs whole change 0.798 %)"
    );
    assert_eq!(
        masked("PASS     b747-rossler    lmi feasible   margin 7.1622       ||L|| 109.8560     0.06 s"),
        "PASS     b747-rossler    lmi feasible   margin 7.1622       ||L|| 109.8560     T s"
    );
    let kept = "  no attack: ||xbar - xhat|| from 1.0512 to 5.812e-4; below 1e-3 of its start after 10.939 s";
    assert_eq!(masked(kept), kept);
}
