//! `chaosmask report` regenerates the reference report into a temporary folder: every figure
//! exists and is well-formed SVG without NaN, and report.md and gains.json quote the library's
//! own numbers. The committed reports/b747-rossler/ must quote the same numbers (not stale).

use crate::common;

use chaosmask::analysis::AnalysisSettings;
use chaosmask::pipeline::full;
use chaosmask::report::fmt_num;
use chaosmask::sim::SimOptions;
use chaosmask::{FullRun, Quiet};
use sha2::{Digest, Sha256};
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

const FIGURES: [&str; 7] =
    ["attractor.svg", "distance.svg", "no_attack.svg", "eavesdrop.svg", "replay.svg", "fdi.svg", "visibility.svg"];

/// A minimal XML well-formedness check: balanced, properly nested elements with quoted
/// attributes, one root element named `svg`.
fn well_formed_svg(doc: &str) -> Result<(), String> {
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let mut rest = doc;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if let Some(body) = rest.strip_prefix("<?") {
            rest = &body[body.find("?>").ok_or("unterminated <?")? + 2..];
            continue;
        }
        if let Some(body) = rest.strip_prefix("<!--") {
            rest = &body[body.find("-->").ok_or("unterminated comment")? + 3..];
            continue;
        }
        let end = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or(format!("closing </{name}> without an opening tag"))?;
            if open != name.trim() {
                return Err(format!("</{name}> closes <{open}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name: String = tag.chars().take_while(|c| !c.is_whitespace()).collect();
        if name.is_empty() {
            return Err("empty tag name".into());
        }
        if tag.matches('"').count() % 2 != 0 {
            return Err(format!("unbalanced quotes in <{name}>"));
        }
        if stack.is_empty() {
            roots += 1;
            if name != "svg" {
                return Err(format!("root element is <{name}>"));
            }
        }
        if !self_closing {
            stack.push(name);
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed elements {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(())
}

fn reference() -> &'static FullRun {
    static CELL: OnceLock<FullRun> = OnceLock::new();
    CELL.get_or_init(|| {
        let d = common::reference_design();
        full(&d, &AnalysisSettings::default(), &SimOptions::default(), &mut Quiet).unwrap()
    })
}

/// How closely a committed report must quote a figure.
#[derive(Clone, Copy)]
enum Match {
    /// Exactly as the report formats it: the figure is the same on every machine.
    Exact,
    /// Within this relative tolerance. The decay-rate trade-off's margins come from interior-point
    /// solves whose last digits depend on the machine's BLAS kernels (measured: 6.94189 on one
    /// machine against 6.94192 on another, 4e-6 relative); 1e-4 is well above that spread and
    /// far below any change of the design.
    Within(f64),
}

/// The library's figures that report.md must quote, formatted as the report formats them.
fn expected_numbers() -> Vec<(String, f64, String, Match)> {
    let f = reference();
    let a = &f.synth.analysis;
    let s = &f.synth.synthesis;
    let g = s.gain().unwrap();
    let sim = f.sim.as_ref().unwrap();
    let fdi = sim.fdi.first().unwrap();
    let num = |what: &str, v: f64| (what.to_string(), v, fmt_num(v), Match::Exact);
    let precise = |what: &str, v: f64| (what.to_string(), v, chaosmask::report::fmt_precise(v), Match::Exact);
    let mut v = vec![
        num("sigma_2", a.attractor.sigma[1]),
        num("ell unscaled", a.unscaled.lipschitz.upper),
        num("ell scaled", a.scaled.as_ref().unwrap().lipschitz.upper),
        precise("delta lower", a.unscaled.unobservability.as_ref().unwrap().delta_jw.lower),
        precise("delta scaled upper", a.scaled.as_ref().unwrap().unobservability.as_ref().unwrap().delta_jw.upper),
        num("margin", s.margin().margin),
        num("ell_max", s.margin().ell_max_verified),
        num("||L||", g.norm),
        num("L[0][0]", g.l[(0, 0)]),
        num("max eig", s.outcome.checked_point().unwrap().max_eig_lmi),
        num("final error", sim.no_attack.final_error),
        num("eavesdrop masked", sim.eavesdrop.rms_masked),
        num("replay masked", sim.replay.first().unwrap().max_innovation_masked),
        num("fdi masked", fdi.max_dz_masked),
        num("visibility", fdi.visibility),
    ];
    for row in &f.tradeoff {
        v.push((
            format!("trade-off margin at alpha {}", row.alpha),
            row.margin,
            fmt_num(row.margin),
            Match::Within(1e-4),
        ));
    }
    v
}

/// Whether `md` quotes `value` as `m` asks.
fn quotes(md: &str, value: f64, formatted: &str, m: Match) -> bool {
    match m {
        Match::Exact => md.contains(formatted),
        Match::Within(tol) => md
            .split(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | 'e' | '+')))
            .filter_map(|t| t.parse::<f64>().ok())
            .any(|t| (t - value).abs() <= tol * value.abs()),
    }
}

#[test]
fn report_regenerates_with_valid_figures_and_the_librarys_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask"))
        .args(["report", "designs/b747-rossler.toml", "-q", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    for f in FIGURES {
        let svg = std::fs::read_to_string(dir.path().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        well_formed_svg(&svg).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(!svg.contains("NaN") && !svg.contains(">inf<"), "{f} has NaN or inf text");
        assert!(svg.matches("<text").count() > 10, "{f} has too few labels");
        assert!(svg.contains("<polyline") || svg.contains("<path"), "{f} draws nothing");
    }
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    for (what, value, num, m) in expected_numbers() {
        assert!(quotes(&md, value, &num, m), "report.md lacks {what} = {num}");
    }
    for f in FIGURES {
        assert!(md.contains(&format!("]({f})")), "report.md does not show {f}");
    }
    // gains.json carries exactly the library's gain.
    let gains: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("gains.json")).unwrap()).unwrap();
    let g = reference().synth.synthesis.gain().unwrap();
    for i in 0..g.l.nrows() {
        for j in 0..g.l.ncols() {
            assert_eq!(gains["L"][i][j].as_f64().unwrap(), g.l[(i, j)]);
        }
    }
    assert_eq!(gains["status"], "feasible");
    // The SHA-256 of the design file's bytes, worked out here (not just 64 hex digits).
    let sha = Sha256::digest(common::REFERENCE.as_bytes());
    let hex: String = sha.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(gains["design_sha256"], hex.as_str());
}

#[test]
fn committed_report_is_current() {
    let dir = Path::new("reports/b747-rossler");
    let md = std::fs::read_to_string(dir.join("report.md")).expect("reports/b747-rossler/report.md is committed");
    for (what, value, num, m) in expected_numbers() {
        assert!(
            quotes(&md, value, &num, m),
            "the committed report is stale: it lacks {what} = {num}; regenerate it with `cargo run --release -- report designs/b747-rossler.toml`"
        );
    }
    for f in FIGURES {
        well_formed_svg(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

#[test]
fn the_svg_checker_rejects_broken_documents() {
    assert!(well_formed_svg("<svg><g></svg>").is_err());
    assert!(well_formed_svg("<svg a=\"1></svg>").is_err());
    assert!(well_formed_svg("<svg/><svg/>").is_err());
    assert!(well_formed_svg("<?xml version=\"1.0\"?><svg><!-- x --><g/></svg>").is_ok());
}

#[test]
fn a_report_that_cannot_be_written_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("blocker");
    std::fs::write(&blocker, "a file where the report folder's parent should be").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask"))
        .args(["report", "designs/b747-rossler-unscaled.toml", "-q", "-o"])
        .arg(blocker.join("report"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "an output not written");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not written"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing but the blocker may exist");
}

#[test]
fn an_infeasible_design_gets_a_report_without_a_gain_file() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("r");
    std::fs::create_dir(&target).unwrap();
    // An earlier chaosmask report of a feasible design (its manifest lists its gain file).
    std::fs::write(target.join("gains.json"), "{\"stale\": true}").unwrap();
    let manifest = chaosmask::output::Manifest::new(&[("gains.json", b"{\"stale\": true}")]);
    std::fs::write(target.join(chaosmask::output::MANIFEST), manifest.to_bytes()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask"))
        .args(["report", "designs/b747-rossler-unscaled.toml", "-q", "-o"])
        .arg(&target)
        .output()
        .unwrap();
    // The report is written, and the command still exits 1: the design is infeasible.
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!target.join("gains.json").exists(), "a stale gain file survived beside an infeasible report");
    let md = std::fs::read_to_string(target.join("report.md")).unwrap();
    assert!(md.contains("Verdict (infeasible)") && md.contains("No simulation"), "{}", &md[..400.min(md.len())]);
}
