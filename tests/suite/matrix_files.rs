//! Matrices from data files (`{ file = "A.npy" }`, `{ file = "C.csv" }`, docs/design-file.md,
//! "Matrices from files"): the shipped designs/b747-rossler-files.toml gives exactly the inline
//! reference design's numbers, its data files' hashes (computed here with sha2 on the bytes)
//! appear in `validate`, `validate --json`, `synth --json` and the report's provenance table;
//! C and Fortran order are read as NumPy means them; and every kind of bad data file is refused
//! with exit code 2 and a message naming the design file, the key, the data file and the
//! reason, never a panic.
//!
//! The `.npy` files here are written by [`npy`], from the format's specification (NumPy's
//! `numpy.lib.format`), independently of the reader.

use crate::common;

use chaosmask::design::{Design, DesignError, load};
use common::{REFERENCE, REFERENCE_PATH, replace_once};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");
const FILES_DESIGN: &str = "designs/b747-rossler-files.toml";

/// The data files of the shipped design: key path, path as written (relative to designs/).
const SHIPPED: [(&str, &str); 3] =
    [("plant.A", "data/b747-A.npy"), ("plant.B", "data/b747-B.npy"), ("plant.C", "data/b747-C.csv")];

fn sha256_hex(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

/// A `.npy` file (format version 1.0) with the header as NumPy writes it (padded with spaces
/// to a multiple of 64 bytes, ending in a newline) and `data` as little-endian float64.
fn npy(descr: &str, fortran: bool, shape: &str, data: &[f64]) -> Vec<u8> {
    let order = if fortran { "True" } else { "False" };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': {order}, 'shape': {shape}, }}");
    npy_with_header(&dict, data)
}

/// A `.npy` file (version 1.0) with the header dict `dict` as given.
fn npy_with_header(dict: &str, data: &[f64]) -> Vec<u8> {
    let mut header = dict.to_string();
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    for v in data {
        out.extend(v.to_le_bytes());
    }
    out
}

/// The reference design's inline `A = [...]` block.
fn inline_a() -> &'static str {
    let start = REFERENCE.find("A = [\n").unwrap();
    let end = start + REFERENCE[start..].find("\n]\n").unwrap() + 2;
    &REFERENCE[start..end]
}

/// The reference design's inline `Lambda = [...]` block.
const INLINE_LAMBDA: &str = "Lambda = [\n  [1.0, 0.0, 0.0],\n  [0.0, 2.0, 1.0],\n]";

/// The reference design's A, row-major.
const A: [f64; 16] = [
    -0.5717, 0.0, 1.005, -0.0006, 0.0, 0.0, 1.0, 0.0, -0.1049, 0.0, -0.6803, 0.0002, -4.6726, -9.7942, -0.1463, -0.0062,
];

/// A folder holding `design` (as `d.toml`) and `files` beside it.
fn folder(design: &str, files: &[(&str, &[u8])]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let path = dir.path().join("d.toml");
    std::fs::write(&path, design).unwrap();
    (dir, path)
}

/// The reference design with `A` read from `{ file = "<name>" }`.
fn with_a_file(name: &str) -> String {
    replace_once(REFERENCE, inline_a(), &format!("A = {{ file = \"{name}\" }}\n"))
}

fn validate(args: &[&str], path: &Path) -> Output {
    Command::new(BIN).arg("validate").args(args).arg(path).output().unwrap()
}

/// The design refuses to load with a [`DesignError::DataFile`] at `key` naming the data file
/// `data` (its file name) and every fragment of `reason`; `chaosmask validate` exits 2 with the
/// same message on stderr, nothing on stdout, and no panic.
#[track_caller]
fn assert_refused(path: &Path, key: &str, data: &str, reason: &[&str]) {
    let e = load(path).expect_err("the design must be refused");
    let msg = e.to_string();
    match &e {
        DesignError::DataFile { file, key: k, data: d, reason: r } => {
            assert_eq!(file, path, "{msg}");
            assert_eq!(k, key, "{msg}");
            assert_eq!(d.file_name().unwrap().to_string_lossy(), data, "{msg}");
            for frag in reason {
                assert!(r.contains(frag), "reason {r:?} lacks {frag:?}");
            }
        }
        other => panic!("expected a data-file error, got {other:?}"),
    }
    assert!(msg.starts_with(&format!("{}: {key}: data file ", path.display())), "{msg}");
    assert!(!msg.contains('\n'), "one line: {msg:?}");
    assert_exit_2(path, &msg);
}

/// `chaosmask validate` exits 2 with `msg` on stderr and nothing on stdout.
#[track_caller]
fn assert_exit_2(path: &Path, msg: &str) {
    let out = validate(&[], path);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(out.stdout.is_empty(), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(stderr.contains(msg), "stderr {stderr:?} lacks {msg:?}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// A design refused with `A` read from a file `name` holding `bytes`.
#[track_caller]
fn refused_a(name: &str, bytes: &[u8], reason: &[&str]) {
    let (_dir, path) = folder(&with_a_file(name), &[(name, bytes)]);
    assert_refused(&path, "plant.A", name, reason);
}

// ---------------------------------------------------------------------------------------------
// The shipped design.
// ---------------------------------------------------------------------------------------------

#[test]
fn the_shipped_files_design_has_the_inline_designs_numbers_exactly() {
    let inline = load(Path::new(REFERENCE_PATH)).unwrap();
    let files = load(Path::new(FILES_DESIGN)).unwrap();
    let bits = |m: &faer::Mat<f64>| -> Vec<Vec<u64>> {
        (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)].to_bits()).collect()).collect()
    };
    assert_eq!(bits(&files.plant.a), bits(&inline.plant.a));
    assert_eq!(bits(&files.plant.b), bits(&inline.plant.b));
    assert_eq!(bits(&files.plant.c), bits(&inline.plant.c));
    // Everything else too: the two differ only in name, description and source.
    assert_eq!(files.name, "b747-rossler-files");
    let same = Design {
        name: inline.name.clone(),
        description: inline.description.clone(),
        source: inline.source.clone(),
        ..files.clone()
    };
    assert_eq!(same, inline);
    assert!(inline.source.data_files.is_empty());
    // Its provenance: each data file with the SHA-256 of its bytes.
    let mut got: Vec<(String, String, String)> = files
        .source
        .data_files
        .iter()
        .map(|f| (f.key.clone(), f.path.display().to_string(), f.sha256.clone()))
        .collect();
    got.sort();
    let want: Vec<(String, String, String)> = SHIPPED
        .iter()
        .map(|(k, p)| (k.to_string(), p.to_string(), sha256_hex(&std::fs::read(Path::new("designs").join(p)).unwrap())))
        .collect();
    assert_eq!(got, want);
}

#[test]
fn validate_shows_each_data_files_hash_in_text_and_json() {
    let out = validate(&[], Path::new(FILES_DESIGN));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    for (key, p) in SHIPPED {
        let hash = sha256_hex(&std::fs::read(Path::new("designs").join(p)).unwrap());
        let line = format!("  data file {key}: {p}, sha256: {hash}");
        assert!(stdout.lines().any(|l| l == line), "{stdout} lacks {line:?}");
    }
    let out = validate(&["--json"], Path::new(FILES_DESIGN));
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let listed = v["data_files"].as_array().unwrap();
    assert_eq!(listed.len(), SHIPPED.len(), "{v}");
    for (key, p) in SHIPPED {
        let hash = sha256_hex(&std::fs::read(Path::new("designs").join(p)).unwrap());
        let entry = listed.iter().find(|f| f["key"] == key).unwrap_or_else(|| panic!("{key} not in {v}"));
        assert_eq!((entry["path"].as_str(), entry["sha256"].as_str()), (Some(p), Some(hash.as_str())), "{v}");
    }
    // An inline design lists none.
    let out = validate(&["--json"], Path::new(REFERENCE_PATH));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["data_files"], serde_json::json!([]));
}

#[test]
fn synth_json_lists_the_data_files_beside_the_design_hash() {
    let out = Command::new(BIN).args(["synth", "--json", FILES_DESIGN]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let hash = sha256_hex(&std::fs::read(FILES_DESIGN).unwrap());
    assert_eq!(v["design_sha256"], hash.as_str());
    let listed = v["design_data_files"].as_array().unwrap();
    let a = sha256_hex(&std::fs::read("designs/data/b747-A.npy").unwrap());
    assert!(listed.iter().any(|f| f["key"] == "plant.A" && f["sha256"] == a.as_str()), "{listed:?}");
    assert_eq!(listed.len(), 3);
}

#[test]
fn the_reports_provenance_table_lists_each_data_file_with_its_hash() {
    // A copy without the [key] study (the slow part of a report), its data files beside it.
    let text = std::fs::read_to_string(FILES_DESIGN).unwrap();
    let text = replace_once(&text, common::reference_key_section(), "");
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("data")).unwrap();
    for (_, p) in SHIPPED {
        std::fs::copy(Path::new("designs").join(p), dir.path().join(p)).unwrap();
    }
    let design = dir.path().join("d.toml");
    std::fs::write(&design, text).unwrap();
    let out_dir = dir.path().join("report");
    let out = Command::new(BIN).arg("report").arg("-q").arg(&design).arg("-o").arg(&out_dir).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    let provenance = &md[md.find("## Provenance").unwrap()..];
    for (key, p) in SHIPPED {
        let hash = sha256_hex(&std::fs::read(Path::new("designs").join(p)).unwrap());
        let shown = p.replace('_', "\\_");
        let row = format!("| data file {key} | {shown}, SHA-256 `{hash}` |");
        assert!(provenance.contains(&row), "{provenance} lacks {row:?}");
    }
}

#[test]
fn no_report_replaces_a_folder_holding_a_data_file_even_with_force() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("data")).unwrap();
    let a = dir.path().join("data").join("A.npy");
    let bytes = npy("<f8", false, "(4, 4)", &A);
    std::fs::write(&a, &bytes).unwrap();
    let design = dir.path().join("d.toml");
    std::fs::write(&design, with_a_file("data/A.npy")).unwrap();
    let out = Command::new(BIN)
        .arg("report")
        .arg("-q")
        .arg("--force")
        .arg(&design)
        .arg("-o")
        .arg(dir.path().join("data"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("holds an input") && stderr.contains("A.npy"), "{stderr}");
    assert_eq!(std::fs::read(&a).unwrap(), bytes, "the data file is untouched");
}

// ---------------------------------------------------------------------------------------------
// Orders, forms and paths.
// ---------------------------------------------------------------------------------------------

/// The Lambda of a loaded design, row by row.
fn lambda(d: &Design) -> Vec<Vec<f64>> {
    let l = &d.mask.lambda;
    (0..l.nrows()).map(|i| (0..l.ncols()).map(|j| l[(i, j)]).collect()).collect()
}

/// The reference design with `Lambda` (2 x 3) from `name` holding `bytes`, loaded.
fn lambda_from(name: &str, bytes: &[u8]) -> Result<Design, DesignError> {
    let text = replace_once(REFERENCE, INLINE_LAMBDA, &format!("Lambda = {{ file = \"{name}\" }}"));
    let (_dir, path) = folder(&text, &[(name, bytes)]);
    load(&path)
}

#[test]
fn c_and_fortran_order_are_read_as_numpy_means_them() {
    // Lambda = [[1, 2, 3], [4, 5, 6]]: NumPy stores it as 1 2 3 4 5 6 in C order and as
    // 1 4 2 5 3 6 in Fortran order (column by column).
    let want = vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]];
    let c = lambda_from("L.npy", &npy("<f8", false, "(2, 3)", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])).unwrap();
    assert_eq!(lambda(&c), want);
    let f = lambda_from("L.npy", &npy("<f8", true, "(2, 3)", &[1.0, 4.0, 2.0, 5.0, 3.0, 6.0])).unwrap();
    assert_eq!(lambda(&f), want);
    // The order matters: the Fortran bytes read as C order are another matrix.
    let wrong = lambda_from("L.npy", &npy("<f8", false, "(2, 3)", &[1.0, 4.0, 2.0, 5.0, 3.0, 6.0])).unwrap();
    assert_eq!(lambda(&wrong), vec![vec![1.0, 4.0, 2.0], vec![5.0, 3.0, 6.0]]);
    // And the 3 x 2 transpose in Fortran order is refused for its shape, naming the file.
    let text = replace_once(REFERENCE, INLINE_LAMBDA, "Lambda = { file = \"L.npy\" }");
    let (_dir, path) = folder(&text, &[("L.npy", &npy("<f8", true, "(3, 2)", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))]);
    assert_refused(&path, "mask.Lambda", "L.npy", &["expected 2 x 3 (ny x nxi), found 3 x 2"]);
}

#[test]
fn csv_cells_may_have_surrounding_whitespace_and_any_number_syntax() {
    let csv = b"  1, 2.0 ,3e0\r\n\t4 ,+5,  .6e1\n\n\n";
    let d = lambda_from("L.csv", csv).unwrap();
    assert_eq!(lambda(&d), vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
    // The extension is matched in any case; a version 2.0 header (u32 length) is read too.
    let mut v2 = npy("<f8", false, "(2, 3)", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let len = u16::from_le_bytes([v2[8], v2[9]]);
    v2[6] = 2;
    v2.splice(8..10, u32::from(len).to_le_bytes());
    assert_eq!(lambda(&lambda_from("L.NPY", &v2).unwrap()), vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
}

#[test]
fn every_matrix_key_takes_the_file_form() {
    // K (3 x 4), Phi (3 x 3), the eavesdropper's L (4 x 2) and an observer L (7 x 2).
    let k = "K = [\n  [ 0.0703, -0.2808, -0.3223, -0.0021],\n  [-3.4397, -7.2033, -0.1029,  0.3634],\n  [-0.5106, -1.1128, -0.0483,  0.0545],\n]";
    let phi = "Phi = [\n  [0.0, -1.0, -1.0],\n  [1.0,  0.0,  0.0],\n  [0.0,  0.5, -0.5],\n]";
    let eaves =
        "L = [\n  [-0.1860, -17.6414],\n  [-2.2246,   1.4233],\n  [-3.6838, -10.1427],\n  [ 6.3543,  25.9750],\n]";
    let mut text = replace_once(REFERENCE, k, "K = { file = \"K.csv\" }");
    text = replace_once(&text, phi, "Phi = { file = \"Phi.csv\" }");
    text = replace_once(&text, eaves, "L = { file = \"E.npy\" }");
    text = replace_once(&text, "[simulation]", "[observer]\nL = { file = \"O.csv\" }\n\n[simulation]");
    let k_csv = "0.0703,-0.2808,-0.3223,-0.0021\n-3.4397,-7.2033,-0.1029,0.3634\n-0.5106,-1.1128,-0.0483,0.0545\n";
    let phi_csv = "0,-1,-1\n1,0,0\n0,0.5,-0.5\n";
    let e = [-0.1860, -17.6414, -2.2246, 1.4233, -3.6838, -10.1427, 6.3543, 25.9750];
    let o_csv = "1,2\n3,4\n5,6\n7,8\n9,10\n11,12\n13,14\n";
    let (_dir, path) = folder(
        &text,
        &[
            ("K.csv", k_csv.as_bytes()),
            ("Phi.csv", phi_csv.as_bytes()),
            ("E.npy", &npy("<f8", false, "(4, 2)", &e)),
            ("O.csv", o_csv.as_bytes()),
        ],
    );
    let d = load(&path).unwrap();
    let inline = load(Path::new(REFERENCE_PATH)).unwrap();
    assert_eq!(d.plant.k, inline.plant.k);
    assert_eq!(d.mask.phi_linear, inline.mask.phi_linear);
    assert_eq!(d.eavesdropper_gain, inline.eavesdropper_gain);
    let o = d.observer_gain.unwrap();
    assert_eq!((o.nrows(), o.ncols(), o[(6, 1)], o[(2, 0)]), (7, 2, 14.0, 5.0));
    let mut keys: Vec<&str> = d.source.data_files.iter().map(|f| f.key.as_str()).collect();
    keys.sort();
    assert_eq!(keys, ["eavesdropper.L", "mask.Phi", "observer.L", "plant.K"]);
}

/// The rule every refusal below states.
const INSIDE: &str = "a data file is named relative to the design file's folder and stays inside it";

#[test]
fn an_absolute_path_or_a_dotdot_component_is_refused_before_anything_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("A.npy");
    std::fs::write(&a, npy("<f8", false, "(4, 4)", &A)).unwrap();
    // An absolute path to a valid file, with the design file elsewhere or beside it.
    let (_other, path) = folder(&with_a_file(a.to_str().unwrap()), &[]);
    assert_refused(&path, "plant.A", "A.npy", &["an absolute path", INSIDE]);
    let (_d, path) = folder(&with_a_file("/etc/passwd.csv"), &[]);
    assert_refused(&path, "plant.A", "passwd.csv", &["an absolute path", INSIDE]);
    // `..` anywhere, even when the path comes back inside the folder.
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let design = sub.join("d.toml");
    std::fs::write(&design, with_a_file("../A.npy")).unwrap();
    assert_refused(&design, "plant.A", "A.npy", &["'..' component", INSIDE]);
    std::fs::write(&design, with_a_file("x/../../sub/A.npy")).unwrap();
    assert_refused(&design, "plant.A", "A.npy", &["'..' component", INSIDE]);
}

#[test]
fn a_symbolic_link_out_of_the_folder_is_refused_and_one_inside_it_is_followed() {
    let outside = tempfile::tempdir().unwrap();
    std::fs::write(outside.path().join("A.npy"), npy("<f8", false, "(4, 4)", &A)).unwrap();
    // A link to a valid file elsewhere, and a linked folder elsewhere.
    let (dir, path) = folder(&with_a_file("A.npy"), &[]);
    std::os::unix::fs::symlink(outside.path().join("A.npy"), dir.path().join("A.npy")).unwrap();
    assert_refused(&path, "plant.A", "A.npy", &["resolves outside the design file's folder", INSIDE]);
    let (dir, path) = folder(&with_a_file("data/A.npy"), &[]);
    std::os::unix::fs::symlink(outside.path(), dir.path().join("data")).unwrap();
    assert_refused(&path, "plant.A", "A.npy", &["resolves outside the design file's folder", INSIDE]);
    // A link that stays inside the folder is read, and recorded as written.
    let bytes = npy("<f8", false, "(4, 4)", &A);
    let (dir, path) = folder(&with_a_file("link.npy"), &[("real.npy", &bytes)]);
    std::os::unix::fs::symlink("real.npy", dir.path().join("link.npy")).unwrap();
    let d = load(&path).unwrap();
    assert_eq!(d.plant.a, load(Path::new(REFERENCE_PATH)).unwrap().plant.a);
    assert_eq!(d.source.data_files[0].path, Path::new("link.npy"));
    assert_eq!(d.source.data_files[0].sha256, sha256_hex(&bytes));
}

/// The break-it case: a pull request adds `env.csv`, a link to the process's environment, and
/// a design that reads it; `check --format junit` must not print the CI's secrets.
#[test]
fn a_link_to_the_process_environment_never_reaches_the_junit_output() {
    let (dir, path) = folder(&with_a_file("env.csv"), &[]);
    std::os::unix::fs::symlink("/proc/self/environ", dir.path().join("env.csv")).unwrap();
    let secret = "chaosmask-test-token-0d5c3b1f";
    let out =
        Command::new(BIN).args(["check", "--format", "junit"]).arg(&path).env("MY_CI_TOKEN", secret).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(stdout.contains("resolves outside the design file&apos;s folder"), "{stdout}");
    for text in [&stdout, &stderr] {
        assert!(!text.contains(secret) && !text.contains("MY_CI_TOKEN"), "the environment leaked: {text}");
    }
    // A regular file of that text inside the folder is refused without quoting a cell.
    let env = format!("MY_CI_TOKEN={secret}\0SHELL=/bin/bash\n");
    let (_dir, path) = folder(&with_a_file("env.csv"), &[("env.csv", env.as_bytes())]);
    assert_refused(&path, "plant.A", "env.csv", &["row 1, column 1: text that is not a number"]);
    assert!(!load(&path).unwrap_err().to_string().contains(secret));
}

// ---------------------------------------------------------------------------------------------
// Refused files.
// ---------------------------------------------------------------------------------------------

#[test]
fn a_missing_or_unreadable_file_is_refused() {
    let (_dir, path) = folder(&with_a_file("absent.npy"), &[]);
    assert_refused(&path, "plant.A", "absent.npy", &["cannot read it", "No such file"]);
    // A directory, and a link to a device that never ends: refused before reading.
    let (dir, path) = folder(&with_a_file("sub.npy"), &[]);
    std::fs::create_dir(dir.path().join("sub.npy")).unwrap();
    assert_refused(&path, "plant.A", "sub.npy", &["not a regular file (a directory)"]);
    let (dir, path) = folder(&with_a_file("fifo.npy"), &[]);
    let fifo = std::ffi::CString::new(dir.path().join("fifo.npy").into_os_string().into_encoded_bytes()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0, "mkfifo");
    assert_refused(&path, "plant.A", "fifo.npy", &["not a regular file (a FIFO)"]);
    // A link to a device that never ends lies outside the folder.
    let (dir, path) = folder(&with_a_file("zero.npy"), &[]);
    std::os::unix::fs::symlink("/dev/zero", dir.path().join("zero.npy")).unwrap();
    assert_refused(&path, "plant.A", "zero.npy", &["resolves outside the design file's folder"]);
}

#[test]
fn a_file_over_64_mib_is_refused_before_it_is_read() {
    let (dir, path) = folder(&with_a_file("big.csv"), &[]);
    // Sparse: no disk space is used, and reading it would take 64 MiB of memory.
    let f = std::fs::File::create(dir.path().join("big.csv")).unwrap();
    f.set_len((64 << 20) + 1).unwrap();
    assert_refused(&path, "plant.A", "big.csv", &["larger than the supported maximum of 67108864 bytes", "67108865"]);
}

#[test]
fn only_npy_and_csv_extensions_are_read() {
    refused_a("A.txt", b"1,2\n", &["'.txt' is neither .npy nor .csv"]);
    refused_a("A", b"1,2\n", &["no extension"]);
}

#[test]
fn bad_magic_version_and_truncated_headers_are_refused() {
    refused_a("A.npy", b"1,2,3\n", &["not a .npy file", "magic"]);
    refused_a("A.npy", b"\x93NUM", &["not a .npy file"]);
    refused_a("A.npy", b"\x93NUMPY\x01", &["truncated", "version"]);
    refused_a("A.npy", b"\x93NUMPY\x04\x00\x10\x00", &["unsupported .npy format version 4.0"]);
    refused_a("A.npy", b"\x93NUMPY\x01\x00\x10", &["truncated", "header length"]);
    let good = npy("<f8", false, "(4, 4)", &A);
    refused_a("A.npy", &good[..40], &["truncated .npy file", "header should have 118 bytes"]);
    // A version 2.0 header length of 4 GiB is refused without being believed.
    refused_a("A.npy", b"\x93NUMPY\x02\x00\xff\xff\xff\xff{}", &["header of 4294967295 bytes"]);
}

#[test]
fn header_garbage_is_refused_with_what_is_wrong() {
    let bad = |dict: &str, reason: &[&str]| refused_a("A.npy", &npy_with_header(dict, &A), reason);
    bad("{'descr': '<f8', 'fortran_order': Fals, 'shape': (4, 4), }", &["malformed .npy header", "byte 35"]);
    bad("'descr': '<f8'", &["malformed .npy header", "expected '{'"]);
    bad("{'descr': '<f8', 'fortran_order': False, 'shape': (4, 4), } x", &["unexpected text after the dict"]);
    bad("{'descr': '<f8', 'fortran_order': False, 'shape': (4, 4), 'x': 1}", &["unexpected key 'x'"]);
    bad("{'descr': '<f8', 'fortran_order': False}", &["no 'shape'"]);
    bad("{'descr': '<f8', 'descr': '<f8', 'fortran_order': False, 'shape': (4, 4)}", &["'descr' is repeated"]);
    bad("{'descr': '<f8', 'fortran_order': 0, 'shape': (4, 4)}", &["'fortran_order' is not True or False"]);
    bad("{'descr': '<f8', 'fortran_order': False, 'shape': 16}", &["'shape' is not a tuple"]);
    bad("{'descr': '<f8, 'fortran_order': False, 'shape': (4, 4)}", &["malformed .npy header"]);
    // Deep nesting and integers past 64 bits are refused, not overflowed.
    let deep = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {}4{}}}", "(".repeat(100), ")".repeat(100));
    bad(&deep, &["nesting deeper than 16"]);
    bad(
        "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999999, 4)}",
        &["does not fit in 64 bits"],
    );
    // NumPy's own Python 2 long integers are read.
    let py2 = npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (4L, 4L), }", &A);
    let (_dir, path) = folder(&with_a_file("A.npy"), &[("A.npy", &py2)]);
    assert_eq!(load(&path).unwrap().plant.a, load(Path::new(REFERENCE_PATH)).unwrap().plant.a);
}

#[test]
fn a_dtype_other_than_float64_is_refused_by_name() {
    let bytes = |descr: &str| npy(descr, false, "(4, 4)", &A);
    refused_a("A.npy", &bytes("<f4"), &["dtype '<f4' (float32) is not float64 ('<f8')"]);
    refused_a("A.npy", &bytes("<i8"), &["dtype '<i8' (int64) is not float64"]);
    refused_a("A.npy", &bytes(">f8"), &["dtype '>f8' (big-endian float64) is not float64"]);
    refused_a("A.npy", &bytes("<c16"), &["(complex128)"]);
    refused_a("A.npy", &bytes("|O"), &["(Python objects)"]);
    let structured = npy_with_header("{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (4, 4), }", &A);
    refused_a("A.npy", &structured, &["a structured dtype"]);
}

#[test]
fn a_shape_that_is_not_2d_empty_or_too_large_is_refused() {
    refused_a("A.npy", &npy("<f8", false, "(16,)", &A), &["not 2-D: shape (16,) has 1 dimensions", "reshape"]);
    refused_a("A.npy", &npy("<f8", false, "(2, 2, 4)", &A), &["not 2-D: shape (2, 2, 4) has 3 dimensions"]);
    refused_a("A.npy", &npy("<f8", false, "()", &A[..1]), &["not 2-D: shape ()"]);
    refused_a("A.npy", &npy("<f8", false, "(0, 4)", &[]), &["empty matrix (shape 0 x 4)"]);
    // Over the dimension limit, and a shape whose size overflows 64 bits: refused from the
    // header, before the data is looked at.
    let limit = &["more than the supported maximum of 200 rows or columns"];
    refused_a("A.npy", &npy("<f8", false, "(201, 1)", &A), limit);
    refused_a("A.npy", &npy("<f8", false, "(4294967296, 4294967296)", &A), limit);
    // A shape the limit allows but the data does not fill, or overfills.
    refused_a("A.npy", &npy("<f8", false, "(4, 4)", &A[..15]), &["truncated data", "needs 128 bytes", "has 120"]);
    let mut extra = npy("<f8", false, "(4, 4)", &A);
    extra.push(0);
    refused_a("A.npy", &extra, &["extra data at the end", "has 129"]);
    // A well-formed file of the wrong shape for its key.
    refused_a("A.npy", &npy("<f8", false, "(4, 3)", &A[..12]), &["expected a square matrix (nx x nx), found 4 x 3"]);
}

#[test]
fn a_non_finite_or_huge_entry_is_refused_with_its_row_and_column() {
    let mut a = A;
    a[6] = f64::NAN; // row 2, column 3
    refused_a("A.npy", &npy("<f8", false, "(4, 4)", &a), &["row 2, column 3: NaN is not a finite number"]);
    let mut f = A;
    f[6] = f64::INFINITY; // in Fortran order, index 6 is row 3, column 2
    refused_a("A.npy", &npy("<f8", true, "(4, 4)", &f), &["row 3, column 2: inf is not a finite number"]);
    refused_a("A.csv", b"1,2,3,4\n1,2,3,4\n1,2,3,-inf\n1,2,3,4\n", &["row 3, column 4: -inf is not a finite number"]);
    refused_a("A.csv", b"1,2,3,4\n1,nan,3,4\n1,2,3,4\n1,2,3,4\n", &["row 2, column 2: NaN is not a finite number"]);
    refused_a(
        "A.csv",
        b"1,2,3,4\n1,2,3,4\n1,2,3,4\n1,2,1e9,4\n",
        &["row 4, column 3: 1e9 exceeds the supported magnitude"],
    );
}

#[test]
fn csv_errors_name_the_row_and_column() {
    refused_a("A.csv", b"1,2,3,4\n1,2,3\n", &["ragged rows: row 1 has 4 entries, row 2 has 3"]);
    refused_a("A.csv", b"1,2,3,4\n1,2,abc,4\n", &["row 2, column 3: text that is not a number"]);
    refused_a("A.csv", b"1,2,3,4\n1,2,,4\n", &["row 2, column 3: an empty cell"]);
    refused_a("A.csv", b"1 2 3 4\n", &["row 1, column 1: text that is not a number", "separated by commas"]);
    // A number too large for a double is named as such (it parses to inf), not as "inf".
    refused_a("A.csv", b"1,2,3,4\n1,2,1e309,4\n", &["row 2, column 3: a number beyond the range of a double"]);
    refused_a("A.csv", b"1,2,3,4\n1,2,-1e400,4\n", &["row 2, column 3: a number beyond the range of a double"]);
    refused_a("A.csv", b"1,2,3,4\n\n1,2,3,4\n", &["line 2 is blank"]);
    refused_a("A.csv", b"", &["empty: no rows"]);
    refused_a("A.csv", b"\xff\xfe1,2\n", &["not UTF-8"]);
    let tall = "1\n".repeat(201);
    refused_a("A.csv", tall.as_bytes(), &["more than the supported maximum of 200 rows"]);
    let wide = format!("{}1\n", "1,".repeat(300));
    refused_a("A.csv", wide.as_bytes(), &["row 1 has more than the supported maximum of 200 entries"]);
    // A cell's text is never quoted, a control character included.
    let (_dir, path) = folder(&with_a_file("A.csv"), &[("A.csv", b"1,2,3,4\n1,2,\x1b[31mSECRET,4\n")]);
    assert_refused(&path, "plant.A", "A.csv", &["row 2, column 3: text that is not a number"]);
    let msg = load(&path).unwrap_err().to_string();
    assert!(!msg.contains("SECRET") && !msg.contains("31m"), "{msg}");
}

#[test]
fn the_file_form_takes_only_the_file_key() {
    let a = npy("<f8", false, "(4, 4)", &A);
    let text = replace_once(REFERENCE, inline_a(), "A = { file = \"A.npy\", order = \"F\" }\n");
    let (_dir, path) = folder(&text, &[("A.npy", &a)]);
    assert_refused(&path, "plant.A", "A.npy", &["unexpected key order beside file"]);
    // Without `file`, or with a `file` that is not a string: an error at the key.
    for (value, key, reason) in [
        ("{ path = \"A.npy\" }", "plant.A", "this table has no key 'file'"),
        ("{ file = 3 }", "plant.A.file", "expected a string (the data file's path), found an integer"),
    ] {
        let (_dir, path) = folder(&replace_once(REFERENCE, inline_a(), &format!("A = {value}\n")), &[]);
        let e = load(&path).unwrap_err();
        assert!(matches!(e, DesignError::Invalid { .. }), "{e:?}");
        assert_eq!(e.key(), Some(key));
        let msg = e.to_string();
        assert!(msg.contains(reason), "{msg}");
        assert_exit_2(&path, &msg);
    }
}

// ---------------------------------------------------------------------------------------------
// Hostile files, at random.
// ---------------------------------------------------------------------------------------------

/// Loads the reference design with `A` from `name` holding `bytes`: a design (whose A is then
/// a 4 x 4 matrix of finite numbers) or a one-line error naming the design file and `plant.A`,
/// never a panic.
fn load_hostile(name: &str, bytes: &[u8]) -> Result<(), proptest::test_runner::TestCaseError> {
    use proptest::prop_assert;
    let (_dir, path) = folder(&with_a_file(name), &[(name, bytes)]);
    let outcome = std::panic::catch_unwind(|| load(&path));
    prop_assert!(outcome.is_ok(), "load panicked on {}", common::props::show(bytes));
    match outcome.unwrap() {
        Ok(d) => prop_assert!(d.plant.nx() == 4 && (0..16).all(|k| d.plant.a[(k / 4, k % 4)].is_finite())),
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.starts_with(&format!("{}: plant.A", path.display())), "{msg}");
            prop_assert!(!msg.contains('\n') && msg.len() <= 2000, "{msg:?}");
        }
    }
    Ok(())
}

proptest::proptest! {
    #![proptest_config(common::props::config(256))]

    /// A valid `.npy` file with bytes overwritten and its end cut anywhere.
    #[test]
    fn a_corrupted_npy_file_is_read_or_refused_cleanly(
        edits in proptest::collection::vec((0usize..256, proptest::num::u8::ANY), 0..8),
        cut in proptest::option::of(0usize..256),
    ) {
        let mut bytes = npy("<f8", false, "(4, 4)", &A);
        for (at, b) in edits {
            let n = bytes.len();
            bytes[at % n] = b;
        }
        if let Some(c) = cut {
            bytes.truncate(c);
        }
        load_hostile("A.npy", &bytes)?;
    }

    /// A header dict made of the tokens a real one uses, in any order.
    #[test]
    fn a_garbled_npy_header_is_read_or_refused_cleanly(
        tokens in proptest::collection::vec(
            proptest::sample::select(vec![
                "{", "}", "(", ")", "[", "]", ",", ":", " ", "'", "\"", "\\", "'descr'", "'<f8'", "'<f4'",
                "'fortran_order'", "'shape'", "True", "False", "None", "4", "16", "0", "4L",
                "99999999999999999999", "\n",
            ]),
            0..40,
        ),
    ) {
        load_hostile("A.npy", &npy_with_header(&tokens.concat(), &A))?;
    }

    /// CSV text made of numbers, separators and junk.
    #[test]
    fn garbled_csv_text_is_read_or_refused_cleanly(
        tokens in proptest::collection::vec(
            proptest::sample::select(vec![
                "1", "-0.5", "1e308", "1e309", "nan", "inf", ",", ",", "\n", "\r\n", " ", "\t", "x", "\u{feff}",
                "\u{1b}", "\"", "1,2,3,4\n",
            ]),
            0..60,
        ),
    ) {
        load_hostile("A.csv", tokens.concat().as_bytes())?;
    }
}
