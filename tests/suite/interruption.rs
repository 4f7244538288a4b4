//! SIGINT and SIGTERM during a long `simulate`, `report` or `check` stop the process within a
//! second with exit code 130 or 143 and leave every output as it was; SIGKILL leaves the old
//! report in place, and what a kill during the folder write would leave (a temporary folder
//! beside it) is removed by the next report.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_chaosmask");
/// How long the command runs before the signal: well inside its work (each runs for 20 s or more).
const RUN_BEFORE_SIGNAL: Duration = Duration::from_millis(1500);
/// The promise: stopped within a second of the signal.
const STOP_WITHIN: Duration = Duration::from_secs(1);

/// A design whose simulation takes about half a minute: the reference design over 1800 s.
fn long_design(dir: &Path) -> PathBuf {
    let text = common::replace_once(common::REFERENCE, "t_end = 60.0", "t_end = 1800.0");
    let text = common::replace_once(&text, "min_margin = 1.0", "min_margin = 1.0\nsimulate = true");
    let path = dir.join("long.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn spawn(args: &[&std::ffi::OsStr], cwd: &Path) -> Child {
    Command::new(BIN).args(args).current_dir(cwd).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

/// Sends `sig` after [`RUN_BEFORE_SIGNAL`]; returns the exit code, the time from the signal to
/// the exit, and stderr.
fn interrupt(mut child: Child, sig: libc::c_int) -> (Option<i32>, Duration, String) {
    std::thread::sleep(RUN_BEFORE_SIGNAL);
    assert!(child.try_wait().unwrap().is_none(), "the command ended before the signal");
    let sent = Instant::now();
    // SAFETY: kill(2) on the child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, sig) }, 0);
    let out = child.wait_with_output().unwrap();
    (out.status.code(), sent.elapsed(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Every file under `dir` (names starting with a dot included) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect()
}

/// The names in `dir` other than `keep`.
fn others(dir: &Path, keep: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    v.sort();
    v
}

#[test]
fn sigint_and_sigterm_stop_simulate_and_check_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let design = long_design(dir.path());
    for (cmd, sig, code) in
        [("simulate", libc::SIGINT, 130), ("check", libc::SIGTERM, 143), ("simulate", libc::SIGTERM, 143)]
    {
        let child = spawn(&[cmd.as_ref(), design.as_os_str()], dir.path());
        let (got, took, err) = interrupt(child, sig);
        assert_eq!(got, Some(code), "{cmd}: {err}");
        assert!(took < STOP_WITHIN, "{cmd}: stopped {took:?} after the signal");
        assert!(err.contains("stopped by SIG"), "{cmd}: {err}");
    }
    assert_eq!(others(dir.path(), &[]), ["long.toml"], "nothing written beside the design");
}

#[test]
fn an_interrupted_report_leaves_the_old_report_folder_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let design = long_design(dir.path());
    let reference = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/b747-rossler.toml");
    let out =
        Command::new(BIN).args(["report", "-q", "-o", "R"]).arg(&reference).current_dir(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let before = snapshot(&dir.path().join("R"));
    assert!(before.contains_key(".chaosmask-report") && before.len() > 5, "{:?}", before.keys());
    for (sig, code) in [(libc::SIGINT, Some(130)), (libc::SIGTERM, Some(143)), (libc::SIGKILL, None)] {
        let child = spawn(&["report".as_ref(), "-o".as_ref(), "R".as_ref(), design.as_os_str()], dir.path());
        let (got, took, err) = interrupt(child, sig);
        assert_eq!(got, code, "signal {sig}: {err}");
        assert!(took < STOP_WITHIN, "signal {sig}: stopped {took:?} after it");
        assert_eq!(snapshot(&dir.path().join("R")), before, "signal {sig}: the old report changed");
        assert_eq!(others(dir.path(), &["R", "long.toml"]), Vec::<String>::new(), "signal {sig}: left beside R");
    }
    // What a SIGKILL during the folder write leaves: the temporary sibling with a partly written
    // file and no manifest yet (it is written last). The next report removes it and replaces R.
    let tmp = dir.path().join(".R.chaosmask-tmp-Ab12Cd");
    std::fs::create_dir(&tmp).unwrap();
    std::fs::write(tmp.join("report.md"), b"# half a rep").unwrap();
    let out =
        Command::new(BIN).args(["report", "-q", "-o", "R"]).arg(&reference).current_dir(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!tmp.exists(), "the killed write's temporary is still there");
    assert_eq!(others(dir.path(), &["R", "long.toml"]), Vec::<String>::new());
    assert_eq!(snapshot(&dir.path().join("R")).keys().collect::<Vec<_>>(), before.keys().collect::<Vec<_>>());
}
