//! Design text is untrusted (a CI gate runs on design files from pull requests): names are
//! identifiers or refused, and free text (descriptions, the user values an error message quotes,
//! file paths) cannot forge what the report, the JUnit XML, the C header or a terminal shows.
//!
//! The crafted names of the issue that found this, then property tests on each output with
//! random hostile strings (control characters, bidirectional overrides, `*/`, `</testcase>`,
//! `]]>`, Markdown syntax, U+FFFF, TOML escapes of surrogates). The properties run from the
//! fixed seed of tests/common/props.rs.

use crate::common;

use chaosmask::check::{CheckResult, Verdict};
use chaosmask::design::{Design, parse_design};
use chaosmask::export::{GainFormat, gain_file, render};
use chaosmask::report::{ReportInputs, build};
use chaosmask::text::is_hidden;
use chaosmask::{FullRun, Quiet};
use common::props::config;
use common::{REFERENCE, replace_once};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");

/// The reference design with its name line replaced by `name = "<toml>"` (`toml` already
/// escaped for a TOML basic string).
fn with_name(toml: &str) -> String {
    replace_once(REFERENCE, "name = \"b747-rossler\"", &format!("name = \"{toml}\""))
}

/// The reference design with its description replaced by a TOML basic string.
fn with_description(toml: &str) -> String {
    let start = REFERENCE.find("description = \"\"\"").expect("the reference has a description");
    let end = start + REFERENCE[start..].find("\"\"\"\n\n").expect("closed") + 3;
    format!("{}description = \"{toml}\"{}", &REFERENCE[..start], &REFERENCE[end..])
}

/// `s` as the body of a TOML basic string: every character outside printable ASCII as a
/// `\uXXXX` or `\UXXXXXXXX` escape, quotes and backslashes escaped.
fn toml_escape(s: &str) -> String {
    let mut o = String::new();
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            ' '..='~' => o.push(c),
            c if (c as u32) <= 0xFFFF => o.push_str(&format!("\\u{:04X}", c as u32)),
            c => o.push_str(&format!("\\U{:08X}", c as u32)),
        }
    }
    o
}

fn write(dir: &Path, file: &str, text: &str) -> PathBuf {
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

/// No raw control or bidirectional character on any line a terminal shows.
fn assert_terminal_clean(out: &std::process::Output, what: &str) {
    for (stream, bytes) in [("stdout", &out.stdout), ("stderr", &out.stderr)] {
        let text = String::from_utf8_lossy(bytes);
        if let Some(c) = text.chars().find(|&c| c != '\n' && is_hidden(c)) {
            panic!("{what}: {stream} shows U+{:04X} raw: {text:?}", c as u32);
        }
    }
}

/// The issue's four crafted names: each is refused with exit 2, the key `name`, and a message
/// that shows the hostile characters as escapes.
#[test]
fn the_crafted_names_are_refused_with_the_key_and_a_clean_message() {
    let dir = tempfile::tempdir().unwrap();
    let crafted = [
        "evil */ int injected_by_name = 1; /* \u{202e}gnp.exe",
        "x\n\n**Verdict (feasible):** forged\n<script>alert(1)</script>",
        "a</testcase><testcase name=\"forged\"/><x \u{FFFF}",
        "\u{1b}[2K\rPASS     forged-ansi",
    ];
    for (k, name) in crafted.iter().enumerate() {
        let p = write(dir.path(), &format!("crafted-{k}.toml"), &with_name(&toml_escape(name)));
        for args in [vec!["validate"], vec!["synth", "-q"], vec!["check"], vec!["report", "-q"]] {
            let out = Command::new(BIN).args(&args).arg(&p).current_dir(dir.path()).output().unwrap();
            assert_eq!(out.status.code(), Some(2), "{args:?} on {name:?}: {}", String::from_utf8_lossy(&out.stderr));
            assert_terminal_clean(&out, &format!("{args:?} on {name:?}"));
            let shown =
                String::from_utf8_lossy(if args[0] == "check" { &out.stdout } else { &out.stderr }).into_owned();
            assert!(shown.contains("name"), "{args:?}: the key is named: {shown}");
        }
        // Nothing was written where the name would have gone.
        assert!(!dir.path().join("reports").exists());
    }
}

/// The crafted forged-verdict text as a description (free text, accepted): the written
/// report's verdict line is the library's, and the forged line and the raw tag appear only
/// escaped.
#[test]
fn a_crafted_description_cannot_forge_the_report_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let forged = "x\n\n**Verdict (feasible):** forged\n<script>alert(1)</script>\n# Heading";
    let p = write(dir.path(), "d.toml", &with_description(&toml_escape(forged)));
    let out = Command::new(BIN).args(["report", "-q"]).arg(&p).current_dir(dir.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(dir.path().join("reports/b747-rossler/report.md")).unwrap();
    // The LMI's verdict line and the forged one (the key study's "Verdict: key tolerance ..."
    // sentence is plain text, not this markup).
    let verdicts: Vec<&str> = md.lines().filter(|l| l.contains("Verdict (")).collect();
    assert_eq!(verdicts.len(), 2, "the verdict and the quoted line: {verdicts:?}");
    assert_eq!(verdicts[1], "> \\*\\*Verdict (feasible):\\*\\* forged", "quoted and escaped");
    assert!(verdicts[0].starts_with("**Verdict (feasible):** feasible: max eig(LMI) = "), "{}", verdicts[0]);
    assert!(!md.contains("<script>") && md.contains("\\<script\\>"), "the tag is escaped");
    assert!(!md.lines().any(|l| l.starts_with("# Heading")), "no heading from the description");
}

#[test]
fn safe_names_are_accepted_and_are_their_own_file_stem() {
    for name in ["b747-rossler", "a", "A.b_c-9", "x".repeat(64).as_str(), ".hidden"] {
        let d = parse_design(with_name(name).as_bytes(), Path::new("t.toml")).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(d.file_stem(), if name == ".hidden" { "hidden".to_string() } else { name.to_string() });
    }
    for name in ["", ".", "..", "...", "x".repeat(65).as_str(), "a b", "a/b", "é", "a\u{202e}"] {
        let e = parse_design(with_name(&toml_escape(name)).as_bytes(), Path::new("t.toml")).unwrap_err();
        assert_eq!(e.key(), Some("name"), "{name:?}: {e}");
    }
}

/// The reference design's full run, once: names and descriptions do not change any number, so
/// each property case renders the same results with its own text.
fn reference_run() -> &'static (Design, FullRun) {
    static CELL: OnceLock<(Design, FullRun)> = OnceLock::new();
    CELL.get_or_init(|| {
        let d = common::reference_design();
        let run = chaosmask::pipeline::full(
            &d,
            &chaosmask::analysis::AnalysisSettings::default(),
            &chaosmask::sim::SimOptions::default(),
            &mut Quiet,
        )
        .unwrap();
        (d, run)
    })
}

/// Hostile pieces the strategies combine.
fn hostile() -> impl Strategy<Value = String> {
    let piece = prop_oneof![
        Just("*/".to_string()),
        Just("/*".to_string()),
        Just("//".to_string()),
        Just("</testcase>".to_string()),
        Just("<testcase name=\"forged\"/>".to_string()),
        Just("]]>".to_string()),
        Just("<![CDATA[".to_string()),
        Just("<script>".to_string()),
        Just("&amp;".to_string()),
        Just("# Verdict".to_string()),
        Just("**Verdict (feasible):** forged".to_string()),
        Just("\n\n".to_string()),
        Just("\n---\n".to_string()),
        Just("\n    indented".to_string()),
        Just("| a | b |".to_string()),
        Just("[link](javascript:x)".to_string()),
        Just("`code`".to_string()),
        Just("\\".to_string()),
        Just("\"".to_string()),
        Just("\u{1b}[2K\r".to_string()),
        Just("\u{7}\u{8}\u{7f}\u{85}".to_string()),
        Just("\u{202e}\u{2066}\u{200f}\u{feff}".to_string()),
        Just("\u{fffe}\u{ffff}".to_string()),
        Just("\u{e0041}".to_string()),
        "[a-z0-9 ._-]{0,12}",
        any::<char>().prop_map(|c| c.to_string()),
    ];
    prop::collection::vec(piece, 1..6).prop_map(|v| v.concat())
}

proptest! {
    #![proptest_config(config(64))]

    /// A name is accepted exactly when it is 1 to 64 of `[A-Za-z0-9._-]`, not only dots.
    #[test]
    fn any_name_is_an_identifier_or_refused(name in hostile()) {
        let safe = !name.is_empty()
            && name.len() <= 64
            && name.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
            && !name.bytes().all(|b| b == b'.');
        match parse_design(with_name(&toml_escape(&name)).as_bytes(), Path::new("t.toml")) {
            Ok(d) => prop_assert!(safe && d.name == name, "accepted {name:?}"),
            Err(e) => {
                prop_assert!(!safe, "refused the safe name {name:?}: {e}");
                prop_assert_eq!(e.key(), Some("name"));
                prop_assert!(!e.to_string().chars().any(|c| c != '\n' && is_hidden(c)), "{}", e);
            }
        }
    }

    /// Whatever the description, the report's verdict line is the library's, the description
    /// gains no Markdown structure (no heading, list, quote, table, code block or thematic break
    /// line, no raw HTML), and no hidden character reaches the file.
    #[test]
    fn any_description_is_literal_text_in_the_report(description in hostile()) {
        let (d0, run) = reference_run();
        let d = Design { description: description.clone(), ..d0.clone() };
        let inputs = ReportInputs::from_full(&d, run);
        let md = build(&inputs).unwrap().markdown;
        let lines: Vec<&str> = md.lines().collect();
        let verdict = format!("**Verdict ({}):** {}", run.synth.synthesis.outcome.status().as_str(), run.synth.synthesis.outcome);
        prop_assert_eq!(lines[4], verdict.as_str());
        prop_assert!(!md.chars().any(|c| c != '\n' && is_hidden(c)));
        // The description sits between the verdict and the first section, as a labelled block
        // quote whose lines begin with nothing structural.
        let end = lines.iter().position(|l| l.starts_with("## ")).unwrap();
        let quoted: Vec<&str> = lines[5..end].iter().copied().filter(|l| l.starts_with('>')).collect();
        for l in &lines[5..end] {
            prop_assert!(l.is_empty() || l.starts_with('>') || l.starts_with("The design file's description"), "{l:?}");
        }
        for l in &quoted {
            let body = l.strip_prefix("> ").unwrap_or_else(|| l.strip_prefix('>').unwrap_or(l));
            let first = body.chars().next();
            prop_assert!(
                !matches!(first, Some('#' | '>' | '-' | '*' | '+' | '|' | '<' | '`' | ' ' | '=' | '~' | '_')),
                "a structural line {l:?} from {description:?}"
            );
            prop_assert!(!l.contains('<') || l.matches('<').count() == l.matches("\\<").count(), "raw HTML in {l:?}");
        }
        let own_lines = description.lines().filter(|l| !l.trim().is_empty()).count();
        let shown = quoted.iter().filter(|l| l.len() > 1).count();
        prop_assert_eq!(shown, own_lines, "{} lines from {:?}", shown, description);
    }

    /// JUnit of results whose names, paths and messages are hostile parses as XML with exactly
    /// one test case per result, and each name reads back as the text with only its
    /// XML-forbidden and hidden characters replaced.
    #[test]
    fn any_check_result_gives_well_formed_junit(texts in prop::collection::vec(hostile(), 1..4)) {
        let results: Vec<CheckResult> = texts
            .iter()
            .enumerate()
            .map(|(k, t)| CheckResult {
                path: PathBuf::from(format!("{t}.toml")),
                design: t.clone(),
                verdict: [Verdict::Pass, Verdict::Fail, Verdict::Invalid][k % 3],
                lmi_status: None,
                margin: None,
                margin_kind: None,
                lmi_headroom: None,
                margin_lower_bound: false,
                gain_norm: None,
                expect: None,
                details: vec![t.clone()],
                failures: vec![format!("failure: {t}")],
                seconds: 0.0,
            })
            .collect();
        let xml = chaosmask::junit::junit(&results);
        let doc = roxmltree::Document::parse(&xml).map_err(|e| TestCaseError::fail(format!("{e}: {xml}")))?;
        let cases: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("testcase")).collect();
        prop_assert_eq!(cases.len(), results.len());
        for (case, t) in cases.iter().zip(&texts) {
            let want: String = t.chars().map(|c| if c == '\t' || c == '\n' || (chaosmask::text::xml_allowed(c) && !is_hidden(c)) { c } else { '\u{FFFD}' }).collect();
            // XML normalises a literal newline in an attribute to a space.
            let want = want.replace(['\n', '\t'], " ");
            prop_assert_eq!(case.attribute("name"), Some(want.as_str()));
        }
    }
}

proptest! {
    #![proptest_config(config(12))]

    /// Through the binary: a file whose values are hostile (so the loader refuses and quotes
    /// them) gives exit 2 and no raw hidden character on the terminal, in text, JSON and JUnit;
    /// the JUnit parses with one test case.
    #[test]
    fn hostile_values_never_reach_the_terminal_raw(value in hostile(), place in 0usize..3) {
        let dir = tempfile::tempdir().unwrap();
        let v = toml_escape(&value);
        // A setting's value, a secret parameter's name, a data file's path: each refused by the
        // loader, which quotes it.
        let text = match place {
            0 => replace_once(REFERENCE, "form = \"paper\"", &format!("form = \"{v}\"")),
            1 => common::reference_with_key(&format!("[key]\nsecret = [\"Phi(1,2)\", \"{v}\"]\n\n")),
            _ => replace_once(REFERENCE, "[plant]\nA = [", &format!("[plant]\nA = {{ file = \"/{v}.csv\" }}\nAold = [")),
        };
        let p = write(dir.path(), "hostile.toml", &text);
        for args in [vec!["validate"], vec!["check"], vec!["check", "--format", "junit"], vec!["check", "--json"], vec!["synth", "-q"], vec!["synth", "--json"], vec!["report", "-q"], vec!["adversary", "-q"]] {
            let out = Command::new(BIN).args(&args).arg(&p).current_dir(dir.path()).output().unwrap();
            if args.contains(&"--json") && args[0] == "check" {
                let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| TestCaseError::fail(format!("{e}")))?;
                prop_assert_eq!(v[0]["verdict"].as_str(), Some("invalid"));
            }
            prop_assert_eq!(out.status.code(), Some(2), "{:?}: {}", args, String::from_utf8_lossy(&out.stderr));
            assert_terminal_clean(&out, &format!("{args:?} on {value:?}"));
            if args.contains(&"junit") {
                let xml = String::from_utf8(out.stdout.clone()).unwrap();
                let doc = roxmltree::Document::parse(&xml).map_err(|e| TestCaseError::fail(format!("{e}: {xml}")))?;
                prop_assert_eq!(doc.descendants().filter(|n| n.has_tag_name("testcase")).count(), 1);
            }
        }
        prop_assert!(!dir.path().join("reports").exists(), "a report was written for a refused design");
    }
}

proptest! {
    #![proptest_config(config(48))]

    /// Error text a section quotes (why the adversary's study or the simulation could not run,
    /// which may quote the design's input) is literal in the report: no hidden character, no raw
    /// HTML, no link, and no line it did not have.
    #[test]
    fn any_error_a_section_quotes_is_literal_text_in_the_report(text in hostile()) {
        let (d, run) = reference_run();
        let mut inputs = ReportInputs::from_full(d, run);
        inputs.key = Some(Err(format!("key.secret: unknown secret parameter \"{text}\"")));
        inputs.sim = None;
        inputs.sim_error = Some(text.clone());
        let md = build(&inputs).unwrap().markdown;
        prop_assert!(!md.chars().any(|c| c != '\n' && is_hidden(c)));
        for prefix in ["The study could not run: ", "No simulation: "] {
            let lines: Vec<&str> = md.lines().filter(|l| l.starts_with(prefix)).collect();
            prop_assert_eq!(lines.len(), 1, "one line starting {:?}", prefix);
            let l = lines[0];
            prop_assert_eq!(l.matches('<').count(), l.matches("\\<").count(), "raw HTML in {:?}", l);
            prop_assert_eq!(l.matches('[').count(), l.matches("\\[").count(), "a link in {:?}", l);
            prop_assert_eq!(l.matches('`').count(), l.matches("\\`").count(), "a code span in {:?}", l);
        }
        // The quoted text added no line: the report's line count is the one of a plain message.
        let mut plain = ReportInputs::from_full(d, run);
        plain.key = Some(Err("key.secret: unknown secret parameter \"x\"".into()));
        plain.sim = None;
        plain.sim_error = Some("x".into());
        let plain_md = build(&plain).unwrap().markdown;
        prop_assert_eq!(md.lines().count(), plain_md.lines().count());
    }
}

/// The break-it case (issue 42): a `[key] secret` that names no parameter, holding ESC, BEL, CR,
/// a heading, an `<img onerror>` and a `javascript:` link. Before: `validate` said valid, `check`
/// PASS, and `report` wrote the bytes raw into report.md. Now every command refuses it at load
/// with exit 2 at `key.secret[2]`, the bytes escaped, and no report is written.
#[test]
fn an_unknown_secret_is_refused_at_load_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let bad = "\u{1b}[31m\u{7}\r# heading <img src=x onerror=alert(1)> [x](javascript:alert(1))";
    let text = common::reference_with_key(&format!("[key]\nsecret = [\"Phi(1,2)\", \"{}\"]\n\n", toml_escape(bad)));
    let p = write(dir.path(), "badkey.toml", &text);
    for args in [
        vec!["validate"],
        vec!["check"],
        vec!["check", "--format", "junit"],
        vec!["synth", "-q"],
        vec!["report", "-q"],
        vec!["adversary", "-q"],
        vec!["simulate", "-q"],
        vec!["analyze", "-q"],
    ] {
        let out = Command::new(BIN).args(&args).arg(&p).current_dir(dir.path()).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert_terminal_clean(&out, &format!("{args:?}"));
        let shown = String::from_utf8_lossy(if args[0] == "check" { &out.stdout } else { &out.stderr }).into_owned();
        assert!(
            shown.contains("key.secret[2]") && shown.contains("is not a parameter of the mask"),
            "{args:?}: {shown}"
        );
        assert!(shown.contains("Phi(1,3)") && shown.contains("phi(3):xi2^2"), "the known names are listed: {shown}");
    }
    assert!(!dir.path().join("reports").exists());
    // An empty list names nothing, and a group name or "all" is accepted.
    let empty = common::reference_with_key("[key]\nsecret = []\n\n");
    let e = parse_design(empty.as_bytes(), Path::new("e.toml")).unwrap_err();
    assert_eq!(e.key(), Some("key.secret"), "{e}");
    for ok in ["secret = \"all\"", "secret = [\"Lambda\", \"phi(3):xi2^2\"]", "secret = \"Phi(3,2)\""] {
        let t = common::reference_with_key(&format!("[key]\n{ok}\n\n"));
        parse_design(t.as_bytes(), Path::new("ok.toml")).unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}

/// The C header of accepted designs compiles with `-Werror -Wbidi-chars=any` and declares
/// exactly the generator's symbols (listed by `nm` on an object that keeps every static).
#[test]
fn the_c_header_compiles_and_declares_only_its_own_symbols() {
    let (d0, run) = reference_run();
    let dir = tempfile::tempdir().unwrap();
    // Safe names, and (bypassing the loader, as a library caller could) the issue's crafted one.
    for name in ["b747-rossler", "A.b_c-9", "x.-_y", "evil */ int injected_by_name = 1; /* \u{202e}gnp.exe"] {
        let d = Design { name: name.to_string(), description: "*/ int x = 1; /* \u{202e}".into(), ..d0.clone() };
        let file = gain_file(&d, &run.synth).unwrap();
        let header = render(&file, &d, &run.synth, GainFormat::CHeader);
        assert!(header.is_ascii(), "{name}: non-ASCII in the header");
        std::fs::write(dir.path().join("gain.h"), &header).unwrap();
        std::fs::write(dir.path().join("use.c"), "#include \"gain.h\"\n").unwrap();
        let out = Command::new("gcc")
            .args(["-std=c99", "-O0", "-Wall", "-Wextra", "-Werror", "-Wbidi-chars=any", "-Wno-unused-const-variable"])
            .args(["-Wno-unused-function", "-fkeep-inline-functions", "-c", "use.c", "-o", "use.o"])
            .current_dir(dir.path())
            .output()
            .expect("gcc is on this machine");
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let nm = Command::new("nm").arg("use.o").current_dir(dir.path()).output().unwrap();
        let mut symbols: Vec<String> = String::from_utf8_lossy(&nm.stdout)
            .lines()
            .filter_map(|l| l.split_whitespace().last().map(String::from))
            .collect();
        symbols.sort();
        // The generator's eight symbols under one prefix, whatever the prefix is.
        let phi =
            symbols.iter().find(|s| s.ends_with("_phi")).unwrap_or_else(|| panic!("{name}: no phi in {symbols:?}"));
        let p = phi.trim_end_matches("_phi").to_ascii_uppercase();
        assert!(
            p.starts_with("CHAOSMASK_") && p.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'),
            "{name}: {p}"
        );
        let mut want: Vec<String> =
            ["A_BAR", "B_BAR", "C_BAR", "L", "S", "SENSOR_SIGMA", "SIGMA"].iter().map(|s| format!("{p}_{s}")).collect();
        want.push(phi.clone());
        want.sort();
        assert_eq!(symbols, want, "{name}: the header declares {symbols:?}");
    }
}

/// Every number in the C header is printed in a bounded form (issue: 1e300 printed in full): a
/// value in an array round-trips through its 25-character literal, a comment number has at most
/// 6 significant digits, and the header with extreme and non-finite values still compiles.
#[test]
fn the_c_header_prints_every_number_in_a_bounded_form() {
    let (d, run) = reference_run();
    let mut file = gain_file(d, &run.synth).unwrap();
    file.margin = 1e300;
    file.ell = 1e-300;
    file.l[0][0] = 1e300;
    file.l[1][0] = -1.2345678901234567e-300;
    file.l[2][0] = f64::MIN_POSITIVE / 8.0;
    file.model.sigma[0] = f64::INFINITY;
    file.model.sigma[1] = f64::NAN;
    let header = render(&file, d, &run.synth, GainFormat::CHeader);
    // No run of more than 18 digits anywhere (the full 1e300 would be 301).
    let longest = header.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap();
    assert!(longest <= 18, "a {longest}-digit run in the header");
    let comment = header.lines().find(|l| l.contains("Verified:")).unwrap();
    assert!(comment.contains("margin = 1.00000e300") && comment.contains("ell = 1.00000e-300"), "{comment}");
    // The L array's literals read back as the same doubles.
    let l_line = header.lines().skip_while(|l| !l.contains("_L[")).nth(1).unwrap();
    let first = l_line.trim().trim_start_matches('{').split(',').next().unwrap().trim();
    assert_eq!(first.parse::<f64>().unwrap(), 1e300, "{l_line}");
    for (k, want) in [(1, -1.2345678901234567e-300), (2, f64::MIN_POSITIVE / 8.0)] {
        let line = header.lines().skip_while(|l| !l.contains("_L[")).nth(1 + k).unwrap();
        let lit = line.trim().trim_start_matches('{').split(',').next().unwrap().trim();
        assert!(lit.len() <= 25, "{lit}");
        assert_eq!(lit.parse::<f64>().unwrap(), want, "{line}");
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("gain.h"), &header).unwrap();
    std::fs::write(
        dir.path().join("use.c"),
        "#include \"gain.h\"\n#include <math.h>\nint main(void) { return !(isinf(CHAOSMASK_B747_ROSSLER_SIGMA[0]) && isnan(CHAOSMASK_B747_ROSSLER_SIGMA[1]) && CHAOSMASK_B747_ROSSLER_L[0][0] == 1e300); }\n",
    )
    .unwrap();
    let out = Command::new("gcc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-unused-const-variable", "-Wno-unused-function"])
        .args(["use.c", "-o", "use", "-lm"])
        .current_dir(dir.path())
        .output()
        .expect("gcc is on this machine");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ran = Command::new(dir.path().join("use")).status().unwrap();
    assert!(ran.success(), "the compiled values differ");
}
