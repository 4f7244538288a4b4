//! Every class of bad design file is refused with a message that names the file, the key path
//! and the reason; the CLI exits with code 2 and writes nothing.

use crate::common;

use chaosmask::design::{DesignError, ScalingSpec, SearchCoordinates, SearchObjective, parse_design};
use common::{REFERENCE, reference_with};
use std::path::Path;
use std::process::Command;

fn error_of(text: &str) -> DesignError {
    parse_design(text.as_bytes(), Path::new("bad.toml")).expect_err("design must be refused")
}

/// Asserts the error names `key` and contains every fragment of `reason`.
fn assert_refused(text: &str, key: &str, reason: &[&str]) {
    let e = error_of(text);
    let msg = e.to_string();
    assert!(msg.starts_with("bad.toml: "), "message must name the file: {msg}");
    assert_eq!(e.key(), Some(key), "wrong key path in: {msg}");
    for r in reason {
        assert!(msg.contains(r), "message {msg:?} lacks {r:?}");
    }
}

#[test]
fn reference_design_is_valid() {
    let d = parse_design(REFERENCE.as_bytes(), Path::new("b747-rossler.toml")).unwrap();
    assert_eq!((d.plant.nx(), d.plant.nu(), d.plant.ny(), d.mask.nxi()), (4, 3, 2, 3));
    assert_eq!(d.attacks.len(), 3);
}

#[test]
fn malformed_toml_reports_line_and_column() {
    let text = reference_with("horizon = 2000.0", "horizon = = 2000.0");
    let e = error_of(&text);
    let line = REFERENCE.lines().position(|l| l.starts_with("horizon")).unwrap() + 1;
    match &e {
        DesignError::Syntax { line: Some(l), column: Some(_), message, .. } => {
            assert_eq!(*l, line);
            assert!(message.contains(&format!("line {line}")), "{message}");
        }
        other => panic!("expected a syntax error, got {other}"),
    }
}

#[test]
fn wrong_dimensions_name_the_expected_shape() {
    let text = reference_with("  [0.0, 0.0, 1.0, 1.0],\n]", "  [0.0, 0.0, 1.0],\n]");
    // Ragged first (row 2 shorter than row 1) ...
    assert_refused(&text, "plant.C", &["ragged rows", "row 2 has 3"]);
    // ... and a consistent but wrong width.
    let text = reference_with(
        "C = [\n  [1.0, 0.0, 0.0, 1.0],\n  [0.0, 0.0, 1.0, 1.0],\n]",
        "C = [\n  [1.0, 0.0, 0.0],\n  [0.0, 0.0, 1.0],\n]",
    );
    assert_refused(&text, "plant.C", &["expected 2 x 4 (ny x nx), found 2 x 3"]);
    let text = reference_with("  [0.0, 2.0, 1.0],\n]", "]");
    assert_refused(&text, "mask.Lambda", &["expected 2 x 3 (ny x nxi), found 1 x 3"]);
    let text = reference_with("xi0 = [0.1, 0.3, 0.0]", "xi0 = [0.1, 0.3]");
    assert_refused(&text, "mask.xi0", &["expected 3 entries (nxi), found 2"]);
}

#[test]
fn non_finite_numbers_are_refused_with_their_position() {
    let text = reference_with("[-0.5717,  0.0,     1.005,  -0.0006]", "[-0.5717,  nan,     1.005,  -0.0006]");
    assert_refused(&text, "plant.A[1][2]", &["not a finite number"]);
    let text = reference_with("horizon = 2000.0", "horizon = inf");
    assert_refused(&text, "attractor.horizon", &["not a finite number"]);
}

#[test]
fn string_where_a_matrix_belongs() {
    let text =
        reference_with("Lambda = [\n  [1.0, 0.0, 0.0],\n  [0.0, 2.0, 1.0],\n]", "Lambda = \"[[1,0,0],[0,2,1]]\"");
    assert_refused(&text, "mask.Lambda", &["expected a matrix", "found a string"]);
}

#[test]
fn empty_matrices_and_rows() {
    let text = reference_with("Lambda = [\n  [1.0, 0.0, 0.0],\n  [0.0, 2.0, 1.0],\n]", "Lambda = []");
    assert_refused(&text, "mask.Lambda", &["empty matrix"]);
    let text = reference_with("Lambda = [\n  [1.0, 0.0, 0.0],\n  [0.0, 2.0, 1.0],\n]", "Lambda = [[], []]");
    assert_refused(&text, "mask.Lambda", &["row 1 is empty"]);
}

#[test]
fn unknown_keys_at_every_level() {
    assert_refused(
        &reference_with("name = \"b747-rossler\"", "name = \"b747-rossler\"\ncolour = 3"),
        "colour",
        &["unknown key"],
    );
    assert_refused(&reference_with("[attractor]\n", "[attractor]\nmargn = 1\n"), "attractor.margn", &["unknown key"]);
    assert_refused(
        &reference_with("[mask]\n", "[mask]\nsaturate = \"yes\"\n"),
        "mask.saturate",
        &["expected true or false, found a string"],
    );
    assert_refused(
        &reference_with("[attractor]\n", "[attractor]\ntrajectories = 0\n"),
        "attractor.trajectories",
        &["outside 1 to 256"],
    );
    assert_refused(
        &reference_with("start = 30.0\nM = 0.5", "start = 30.0\nM = 0.5\nm = 1"),
        "attack[3].m",
        &["unknown key"],
    );
}

#[test]
fn unknown_state_name_and_phi_syntax_error_give_the_column() {
    let text = reference_with("\"-0.5*xi2^2\"", "\"-0.5*xi4^2\"");
    assert_refused(&text, "mask.phi[3]", &["column 6", "unknown state name 'xi4'"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"-0.5**xi2\"");
    assert_refused(&text, "mask.phi[3]", &["column 5", "'**'"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"-0.5*sqrt(xi2)\"");
    assert_refused(&text, "mask.phi[3]", &["column 6", "'sqrt' is not accepted", "not Lipschitz"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"-0.5*sinh(xi2)\"");
    assert_refused(
        &text,
        "mask.phi[3]",
        &["column 6", "unknown function 'sinh'", "abs, min, max, clip, tanh, sin, cos, exp"],
    );
    let text = reference_with("\"-0.5*xi2^2\"", "\"-0.5*tanh(xi2, xi1)\"");
    assert_refused(&text, "mask.phi[3]", &["column 6", "tanh() takes 1 argument, found 2"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"clip(xi2, 1, -1)\"");
    assert_refused(&text, "mask.phi[3]", &["column 1", "lo <= hi"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"clip(xi2, xi1, 1)\"");
    assert_refused(&text, "mask.phi[3]", &["column 1", "constant bounds"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"xi2/tanh(xi1)\"");
    assert_refused(&text, "mask.phi[3]", &["column 5", "divide by constants only"]);
    let text = reference_with("\"-0.5*xi2^2\"", "\"log(xi1)\"");
    assert_refused(&text, "mask.phi[3]", &["column 1", "'log' is not accepted"]);
}

#[test]
fn duplicate_state_names() {
    let text = reference_with("states = [\"xi1\", \"xi2\", \"xi3\"]", "states = [\"xi1\", \"xi2\", \"xi1\"]");
    assert_refused(&text, "mask.states[3]", &["duplicate state name 'xi1'"]);
}

#[test]
fn time_steps_must_be_positive_and_fit_the_run() {
    assert_refused(&reference_with("dt = 1e-3", "dt = 0.0"), "simulation.dt", &["must be positive"]);
    assert_refused(&reference_with("dt = 1e-3", "dt = -1e-3"), "simulation.dt", &["must be positive"]);
    assert_refused(&reference_with("dt = 1e-3", "dt = 100.0"), "simulation.dt", &["larger than t_end"]);
    assert_refused(&reference_with("horizon = 2000.0", "horizon = 0"), "attractor.horizon", &["must be positive"]);
}

#[test]
fn beta_bounds_out_of_order() {
    let text = reference_with(
        "beta = 100.0\ncoordinate = 3",
        "search = { coordinate = 3, beta_min = 1000.0, beta_max = 10.0 }",
    );
    assert_refused(&text, "scaling.search.beta_max", &["out of order"]);
}

#[test]
fn scaling_search_keys_are_checked_with_their_paths() {
    let with = |search: &str| reference_with("beta = 100.0\ncoordinate = 3", &format!("search = {{ {search} }}"));
    let range = "beta_min = 0.1, beta_max = 10.0";
    assert_refused(&with(&format!("coordinate = \"diag\", {range}")), "scaling.search.coordinate", &["\"all\""]);
    assert_refused(&with(&format!("coordinate = 4, {range}")), "scaling.search.coordinate", &["between 1 and 3"]);
    assert_refused(&with(&format!("coordinate = 2, {range}, sweeps = 2")), "scaling.search.sweeps", &["\"all\""]);
    assert_refused(
        &with(&format!("coordinate = \"all\", {range}, sweeps = 0")),
        "scaling.search.sweeps",
        &["between 1 and 10"],
    );
    assert_refused(
        &with(&format!("coordinate = \"all\", {range}, sweeps = 11")),
        "scaling.search.sweeps",
        &["between 1 and 10"],
    );
    assert_refused(
        &with(&format!("coordinate = 2, {range}, objective = \"speed\"")),
        "scaling.search.objective",
        &["\"margin\" or \"gain\""],
    );
    assert_refused(
        &with(&format!("coordinate = 2, {range}, target_margin = 3")),
        "scaling.search.target_margin",
        &["objective = \"gain\""],
    );
    assert_refused(
        &with(&format!("coordinate = 2, {range}, objective = \"gain\", target_margin = 0.5")),
        "scaling.search.target_margin",
        &["at least 1"],
    );
    // What is accepted, with its defaults.
    let ok = |text: &str| parse_design(text.as_bytes(), Path::new("ok.toml")).unwrap().scaling;
    match ok(&with(&format!("coordinate = \"all\", {range}, objective = \"gain\""))) {
        ScalingSpec::Search(s) => {
            assert_eq!(s.coordinates, SearchCoordinates::All { sweeps: 3 });
            assert_eq!(s.objective, SearchObjective::Gain { target_margin: 2.0 });
            assert_eq!((s.beta_min, s.beta_max, s.points), (0.1, 10.0, 13));
        }
        other => panic!("{other:?}"),
    }
    match ok(&with(&format!("coordinate = 2, {range}"))) {
        ScalingSpec::Search(s) => {
            assert_eq!((s.coordinates, s.objective), (SearchCoordinates::One(1), SearchObjective::Margin))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn scaling_needs_an_explicit_mode() {
    assert_refused(&reference_with("mode = \"mask\"\n", ""), "scaling.mode", &["required"]);
}

#[test]
fn cli_exits_2_on_a_bad_design() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, reference_with("dt = 1e-3", "dt = 0.0")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_chaosmask")).arg("validate").arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("simulation.dt") && stderr.contains("bad.toml"), "{stderr}");
    assert!(out.stdout.is_empty());
}

#[test]
fn replace_once_refuses_a_missing_repeated_or_overlapping_pattern() {
    // The guard every design edit in the tests goes through: an edit that would change nothing
    // or an unintended place must fail, not test the unchanged reference design.
    assert_eq!(common::replace_once("a = 1\nb = 2\n", "b = 2", "b = 3"), "a = 1\nb = 3\n");
    for (text, from) in [("a = 1\n", "b = 2"), ("x = 1\nx = 1\n", "x = 1"), ("aaa", "aa"), ("abc", "")] {
        let refused = std::panic::catch_unwind(|| common::replace_once(text, from, "z")).is_err();
        assert!(refused, "{from:?} in {text:?} was accepted");
    }
}

#[test]
fn the_key_section_is_checked_with_its_key_paths() {
    let with = |k: &str| common::reference_with_key(&format!("[key]\n{k}\n"));
    assert_refused(&with("prior = 1.5"), "key.prior", &["must be below 1"]);
    assert_refused(&with("tolerance = 0.0"), "key.tolerance", &["positive"]);
    assert_refused(&with("deltas = 1"), "key.deltas", &["between 2 and 200"]);
    assert_refused(&with("colour = 1"), "key.colour", &[]);
    assert_refused(&with("[key.recovery]\nwindow = 100.0"), "key.recovery.window", &["longer than the simulated run"]);
    assert_refused(&with("[key.recovery]\nstarts = 0"), "key.recovery.starts", &["between 1 and 1024"]);
    assert_refused(
        &with("[key.recovery]\nmethod = \"bfgs\""),
        "key.recovery.method",
        &["\"nelder-mead\" or \"lbfgs\""],
    );
}

/// A secret the mask does not have is refused by `adversary` with exit 2, the file, the key
/// path and the known names.
#[test]
fn an_unknown_secret_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("k.toml");
    std::fs::write(&p, common::reference_with_key("[key]\nsecret = [\"Phi(9,9)\"]\n")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_chaosmask")).arg("adversary").arg(&p).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("k.toml") && err.contains("key.secret") && err.contains("Phi(9,9)") && err.contains("Lambda(2,3)"),
        "{err}"
    );
}

/// `[protocol]`: a digital design needs a positive sample time whose sampled plant is finite and
/// a known integrator; the commands that do not run the digital protocol yet (`simulate`)
/// refuse it with exit 2 naming `protocol.kind`, and `validate` accepts it.
#[test]
fn the_protocol_section_is_checked_with_its_key_paths() {
    let with = |p: &str| format!("{REFERENCE}\n[protocol]\n{p}\n");
    assert_refused(&with("kind = \"digital\""), "protocol.sample_time", &["missing"]);
    assert_refused(&with("kind = \"digital\"\nsample_time = 0.0"), "protocol.sample_time", &["positive"]);
    assert_refused(&with("kind = \"digital\"\nsample_time = -0.01"), "protocol.sample_time", &["positive"]);
    assert_refused(&with("kind = \"digital\"\nsample_time = 1e308"), "protocol.sample_time", &["not finite"]);
    assert_refused(
        &with("kind = \"digital\"\nsample_time = 0.01\nintegrator = \"rk45\""),
        "protocol.integrator",
        &["\"rk4\", \"heun\", \"euler\"", "rk45"],
    );
    assert_refused(&with("kind = \"sampled\""), "protocol.kind", &["\"continuous\" or \"digital\""]);
    for bad in ["1.5", "0.0", "-0.5"] {
        let text = with(&format!("kind = \"digital\"\nsample_time = 0.01\nspectral_radius = {bad}"));
        assert_refused(&text, "protocol.spectral_radius", &[]);
    }
    assert_refused(&with("kind = \"continuous\"\nsample_time = 0.01"), "protocol.sample_time", &[]);
    let d = parse_design(with("kind = \"digital\"\nsample_time = 0.01").as_bytes(), Path::new("d.toml")).unwrap();
    assert!(d.protocol.digital().is_some_and(|p| p.sample_time == 0.01));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("digital.toml");
    std::fs::write(&p, with("kind = \"digital\"\nsample_time = 0.01")).unwrap();
    let bin = env!("CARGO_BIN_EXE_chaosmask");
    let out = std::process::Command::new(bin).arg("simulate").arg(&p).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("digital.toml") && err.contains("protocol.kind") && err.contains("not run the digital"),
        "{err}"
    );
    let out = std::process::Command::new(bin).arg("validate").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `[mask] map`: a discrete map is one expression per state, never beside `Phi`/`phi`, runs
/// only as the digital protocol, has no integrator and no `[scaling]`.
#[test]
fn a_map_mask_is_checked_with_its_key_paths() {
    let henon = include_str!("../../designs/b747-henon-digital.toml");
    let edit = |from: &str, to: &str| common::replace_once(henon, from, to);
    let map = "map = [\"1 - 1.4*x^2 + y\", \"0.3*x\"]\n";
    assert_refused(&edit(map, &format!("{map}Phi = [[0.0, 1.0], [0.3, 0.0]]\n")), "mask.Phi", &["not both"]);
    assert_refused(&edit(map, "map = [\"1 - 1.4*x^2 + y\"]\n"), "mask.map", &["expected 2 expressions"]);
    assert_refused(&edit(map, "map = [\"1 - 1.4*x^2 + y\", \"sqrt(x)\"]\n"), "mask.map[2]", &["sqrt"]);
    assert_refused(
        &edit("kind = \"digital\"\nsample_time = 0.01\n", "kind = \"continuous\"\n"),
        "mask.map",
        &["digital protocol"],
    );
    assert_refused(
        &edit("[protocol]\nkind = \"digital\"\nsample_time = 0.01\n", ""),
        "mask.map",
        &["digital protocol"],
    );
    assert_refused(
        &edit("sample_time = 0.01\n", "sample_time = 0.01\nintegrator = \"rk4\"\n"),
        "protocol.integrator",
        &["no integrator"],
    );
    assert_refused(
        &format!("{henon}\n[scaling]\nbeta = 10.0\ncoordinate = 1\nmode = \"mask\"\n"),
        "scaling",
        &["own coordinates"],
    );
    let d = parse_design(henon.as_bytes(), Path::new("h.toml")).unwrap();
    // The split of the map: degree one into Phi, the rest (the constant and the square) into phi.
    assert_eq!(
        [d.mask.phi_linear[(0, 0)], d.mask.phi_linear[(0, 1)], d.mask.phi_linear[(1, 0)], d.mask.phi_linear[(1, 1)]],
        [0.0, 1.0, 0.3, 0.0]
    );
    assert_eq!(d.mask.phi.components()[0].eval(&[2.0, 5.0]), 1.0 - 1.4 * 4.0);
    assert!(d.mask.phi.components()[1].terms().is_empty());
}

/// A mask state named like a plant state (`x1` .. `xnx`, the names of the extended state's
/// plant part) is refused: before, `validate` printed "x3: -0.70711, x3: 0.70711" for an
/// unobservable direction (issue 42). A name that only looks alike (`x5` beside four plant
/// states, `x01`, `X3`) is another name and is accepted.
#[test]
fn a_mask_state_with_a_plant_states_name_is_refused() {
    let with_states = |a: &str, b: &str| {
        let t =
            reference_with("states = [\"xi1\", \"xi2\", \"xi3\"]", &format!("states = [\"xi1\", \"{a}\", \"xi3\"]"));
        common::replace_once(&t, "-0.5*xi2^2", &format!("-0.5*{b}^2"))
    };
    assert_refused(&with_states("x3", "x3"), "mask.states[2]", &["'x3' is the name of plant state 3", "x1 .. x4"]);
    assert_refused(&with_states("x1", "x1"), "mask.states[2]", &["plant state 1"]);
    for ok in ["x5", "x01", "X3", "x"] {
        parse_design(with_states(ok, ok).as_bytes(), Path::new("ok.toml")).unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}
