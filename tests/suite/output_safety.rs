//! Outputs (issue 23): chaosmask writes only what it owns, never renames over a device, a FIFO or
//! a link, uses unpredictable temporaries, swaps report folders atomically (also concurrently),
//! refuses colliding folders, writes its files before printing about them, and ends a failed
//! or closed stdout with exit code 3 instead of a panic.
//!
//! The binary under test is `CHAOSMASK_BIN` when set (used to check that these tests fail
//! against a build from before the change), else this package's binary.

use chaosmask::output::{FolderOptions, MANIFEST, Manifest, Swap, recover_folder, write_folder};
use chaosmask::report::figures::Figure;
use chaosmask::report::{Report, write};
use std::fs;
use std::os::unix::fs::{FileTypeExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// Reports in 0.2 s (infeasible: report.md and two figures, then exit 1, the verdict).
const QUICK: &str = "b747-rossler-unscaled.toml";
/// The reference design (feasible: a gain file to write).
const FEASIBLE: &str = "b747-rossler.toml";

fn bin() -> PathBuf {
    std::env::var_os("CHAOSMASK_BIN").map_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_chaosmask")), PathBuf::from)
}

fn design(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("designs").join(file)
}

/// Runs the binary in `cwd`, stdout and stderr captured.
fn run(cwd: &Path, args: &[&std::ffi::OsStr]) -> Output {
    Command::new(bin()).args(args).current_dir(cwd).output().unwrap()
}

fn os(s: &str) -> &std::ffi::OsStr {
    s.as_ref()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    v.sort();
    v
}

fn sorted(v: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = v.iter().map(|s| s.to_string()).collect();
    v.sort();
    v
}

fn assert_no_panic(out: &Output) {
    let err = stderr(out);
    assert!(!err.contains("panicked"), "a panic: {err}");
    assert_ne!(out.status.code(), Some(101), "a panic exit: {err}");
}

/// The issue's reproduction: a report into the working directory, which holds the design and a
/// file of the user's. Before: exit 0, both gone.
#[test]
fn a_report_into_the_working_directory_keeps_its_files() {
    let w = tempfile::tempdir().unwrap();
    fs::copy(design(QUICK), w.path().join(QUICK)).unwrap();
    fs::write(w.path().join("keep.txt"), "keep\n").unwrap();
    for force in [false, true] {
        let mut args = vec![os("report"), os("-q"), os(QUICK), os("-o"), w.path().as_os_str()];
        if force {
            args.push(os("--force"));
        }
        let out = run(w.path(), &args);
        assert_eq!(out.status.code(), Some(2), "--force {force}: {}", stderr(&out));
        assert!(stderr(&out).contains(&w.path().display().to_string()), "the path is named: {}", stderr(&out));
        assert!(stderr(&out).contains("working directory"), "the reason: {}", stderr(&out));
        assert_eq!(names(w.path()), sorted(&[QUICK, "keep.txt"]));
        assert_eq!(fs::read_to_string(w.path().join("keep.txt")).unwrap(), "keep\n");
        assert_eq!(fs::read(w.path().join(QUICK)).unwrap(), fs::read(design(QUICK)).unwrap());
    }
    // The root folder holds the working directory too.
    let out = run(w.path(), &[os("report"), os("-q"), os(QUICK), os("-o"), os("/"), os("--force")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

/// A non-empty folder that is not a chaosmask report is refused (exit 2, naming the folder, the
/// reason and --force); --force replaces it. Before: replaced silently.
#[test]
fn a_folder_that_is_not_a_report_is_replaced_only_with_force() {
    let t = tempfile::tempdir().unwrap();
    let out_dir = t.path().join("out");
    fs::create_dir(&out_dir).unwrap();
    fs::write(out_dir.join("keep.txt"), "keep\n").unwrap();
    let d = design(QUICK);
    let out = run(t.path(), &[os("report"), os("-q"), d.as_os_str(), os("-o"), os("out")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("out: not written") && err.contains("not a chaosmask output"), "{err}");
    assert!(err.contains("keep.txt") && err.contains("--force"), "{err}");
    assert_eq!(names(&out_dir), ["keep.txt"]);
    assert_eq!(fs::read_to_string(out_dir.join("keep.txt")).unwrap(), "keep\n");

    // --force never replaces a folder that holds the design.
    fs::copy(&d, out_dir.join("x.toml")).unwrap();
    let out = run(t.path(), &[os("report"), os("-q"), os("out/x.toml"), os("-o"), os("out"), os("--force")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("it is or holds an input"), "{}", stderr(&out));
    fs::remove_file(out_dir.join("x.toml")).unwrap();

    let out = run(t.path(), &[os("report"), os("-q"), d.as_os_str(), os("-o"), os("out"), os("--force")]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(names(&out_dir), sorted(&[MANIFEST, "attractor.svg", "distance.svg", "report.md"]));
    assert_eq!(names(t.path()), ["out"], "no leftover beside the folder");
}

/// `-o FILE` for an existing regular file is refused, with or without --force, and the file is
/// untouched. Before: exit 0, the file hidden as `.notes.txt.old-PID` and then deleted.
#[test]
fn an_existing_file_is_never_turned_into_a_report_folder() {
    let t = tempfile::tempdir().unwrap();
    fs::write(t.path().join("notes.txt"), "my notes\n").unwrap();
    let d = design(QUICK);
    for force in [&[][..], &[os("--force")][..]] {
        let mut args = vec![os("report"), os("-q"), d.as_os_str(), os("-o"), os("notes.txt")];
        args.extend_from_slice(force);
        let out = run(t.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(
            stderr(&out).contains("notes.txt: not written: it is a regular file, not a folder"),
            "{}",
            stderr(&out)
        );
        assert_eq!(names(t.path()), ["notes.txt"]);
        assert_eq!(fs::read_to_string(t.path().join("notes.txt")).unwrap(), "my notes\n");
    }
}

/// A report replaces its own earlier report (feasible, then infeasible: the stale gains.json
/// goes), and the folder holds exactly what its manifest lists; a file the user added to a
/// report makes it not ours without --force.
#[test]
fn a_report_replaces_its_own_previous_report_only() {
    let t = tempfile::tempdir().unwrap();
    let r = t.path().join("r");
    let out = run(t.path(), &[os("report"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), os("r")]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(r.join("gains.json").is_file());
    let out = run(t.path(), &[os("report"), os("-q"), design(QUICK).as_os_str(), os("-o"), os("r")]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let m = Manifest::read(&r).expect("the report has a manifest");
    assert_eq!(
        sorted(&m.files.iter().map(|e| e.name.as_str()).collect::<Vec<_>>()),
        sorted(&["attractor.svg", "distance.svg", "report.md"])
    );
    assert_eq!(m.version, env!("CARGO_PKG_VERSION"));
    assert_eq!(names(&r), sorted(&[MANIFEST, "attractor.svg", "distance.svg", "report.md"]), "no stale gains.json");
    assert_eq!(names(t.path()), ["r"], "no leftover beside the folder");

    fs::write(r.join("review.md"), "my review\n").unwrap();
    let out = run(t.path(), &[os("report"), os("-q"), design(QUICK).as_os_str(), os("-o"), os("r")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("review.md"), "{}", stderr(&out));
    assert_eq!(fs::read_to_string(r.join("review.md")).unwrap(), "my review\n");
}

/// Two designs whose folders coincide are refused before any work. Before: exit 0, the second
/// report silently replaced the first.
#[test]
fn colliding_report_folders_are_refused_before_any_work() {
    let t = tempfile::tempdir().unwrap();
    for sub in ["a", "b"] {
        fs::create_dir(t.path().join(sub)).unwrap();
        fs::copy(design(QUICK), t.path().join(sub).join("x.toml")).unwrap();
    }
    let out = run(t.path(), &[os("report"), os("-q"), os("a/x.toml"), os("b/x.toml")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("reports/b747-rossler-unscaled"), "the folder is named: {err}");
    assert!(err.contains("a/x.toml") && err.contains("b/x.toml"), "both designs are named: {err}");
    assert_eq!(names(t.path()), ["a", "b"], "nothing was written");
}

/// `synth -o FIFO` writes through the FIFO (its reader gets the gain file). Before: the FIFO was
/// renamed over, and its reader got nothing.
#[test]
fn synth_writes_through_a_fifo() {
    let t = tempfile::tempdir().unwrap();
    let fifo = t.path().join("gain.json");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    // The read end is open before the child starts, so its open for writing does not block, and
    // reading after it exits cannot hang (no writer left: end of file).
    let mut reader = fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(&fifo).unwrap();
    let out = run(t.path(), &[os("synth"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), fifo.as_os_str()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO is still a FIFO");
    let mut text = String::new();
    std::io::Read::read_to_string(&mut reader, &mut text).unwrap();
    let gain: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text:?}"));
    assert_eq!(gain["status"], "feasible");
    assert_eq!(names(t.path()), ["gain.json"], "no temporary left");
}

/// `synth -o DEVICE` writes into the character device and leaves it a device. As root (which
/// may rename over /dev/null) the device is a private null device made with mknod, so a failing
/// build cannot break the machine's /dev/null. Before: replaced by a regular file as root,
/// exit 1 (permission denied on /dev) otherwise.
#[test]
fn synth_to_a_character_device_keeps_the_device() {
    let t = tempfile::tempdir().unwrap();
    // SAFETY: geteuid has no preconditions.
    let dev = if unsafe { libc::geteuid() } == 0 {
        let p = t.path().join("null");
        let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a NUL-terminated path; (1, 3) is the null device.
        assert_eq!(unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) }, 0);
        p
    } else {
        PathBuf::from("/dev/null")
    };
    let out = run(
        t.path(),
        &[os("synth"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), dev.as_os_str(), os("--format"), os("json")],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let m = fs::symlink_metadata(&dev).unwrap();
    assert!(m.file_type().is_char_device(), "{} is still a character device", dev.display());
    assert_eq!(m.rdev(), libc::makedev(1, 3));
}

/// Through a link to a regular file: the target is replaced (keeping its mode), the link stays.
/// Before: the link itself was replaced by a regular file.
#[test]
fn synth_through_a_link_replaces_the_target_and_keeps_the_link() {
    let t = tempfile::tempdir().unwrap();
    fs::create_dir(t.path().join("sub")).unwrap();
    let target = t.path().join("sub/target.json");
    fs::write(&target, "old").unwrap();
    fs::set_permissions(&target, fs::Permissions::from_mode(0o640)).unwrap();
    std::os::unix::fs::symlink("sub/target.json", t.path().join("link.json")).unwrap();
    let out = run(t.path(), &[os("synth"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), os("link.json")]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(fs::read_link(t.path().join("link.json")).unwrap(), Path::new("sub/target.json"), "the link stays");
    let gain: serde_json::Value = serde_json::from_str(&fs::read_to_string(&target).unwrap()).unwrap();
    assert_eq!(gain["status"], "feasible");
    assert_eq!(fs::metadata(&target).unwrap().permissions().mode() & 0o777, 0o640, "the mode stays");
    assert_eq!(names(&t.path().join("sub")), ["target.json"], "no temporary left");
}

/// Through a link to /proc/self/fd/1 (a pipe here): the gain goes to stdout, first, and the link
/// stays. Before: the link was replaced and stdout got only the summary.
#[test]
fn synth_through_a_link_to_stdout_writes_to_stdout() {
    let t = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink("/proc/self/fd/1", t.path().join("out.json")).unwrap();
    let out = run(t.path(), &[os("synth"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), os("out.json")]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let first = serde_json::Deserializer::from_str(&text).into_iter::<serde_json::Value>().next();
    let gain = first.and_then(Result::ok).unwrap_or_else(|| panic!("stdout does not start with the gain file: {text}"));
    assert_eq!(gain["status"], "feasible");
    assert!(text.contains("b747-rossler: feasible"), "then the summary: {text}");
    assert_eq!(fs::read_link(t.path().join("out.json")).unwrap(), Path::new("/proc/self/fd/1"));
}

/// The old temporary name `.gain.h.tmp-PID` is predictable: links planted under it for the next
/// 2000 process ids pointed `File::create` at a victim file. With random `O_EXCL` temporaries
/// the victim is untouched and the folder holds only the links and gain.h. What this proves:
/// no file outside the output path changes through such links and nothing else is left behind;
/// that the old build failed it depends on its process id falling in the planted range (it did
/// when checked, see MERGE-NOTES.md). The random name itself is the tempfile crate's.
#[test]
fn planted_links_at_predictable_temporary_names_change_nothing() {
    let t = tempfile::tempdir().unwrap();
    let (out_dir, victim) = (t.path().join("out"), t.path().join("victim.txt"));
    fs::create_dir(&out_dir).unwrap();
    fs::write(&victim, "victim\n").unwrap();
    let last: u32 = fs::read_to_string("/proc/sys/kernel/ns_last_pid").map_or(0, |s| s.trim().parse().unwrap_or(0));
    let max: u32 =
        fs::read_to_string("/proc/sys/kernel/pid_max").map_or(4_194_304, |s| s.trim().parse().unwrap_or(4_194_304));
    let mut planted = vec!["gain.h".to_string()];
    for k in 1..=2000 {
        let pid = (last + k) % max;
        let name = format!(".gain.h.tmp-{pid}");
        std::os::unix::fs::symlink(&victim, out_dir.join(&name)).unwrap();
        planted.push(name);
    }
    planted.sort();
    let out = run(t.path(), &[os("synth"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), os("out/gain.h")]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(fs::read_to_string(&victim).unwrap() == "victim\n", "the victim was written through a planted link");
    let gain = out_dir.join("gain.h");
    assert!(fs::symlink_metadata(&gain).unwrap().file_type().is_file(), "gain.h is a regular file, not a link");
    assert!(fs::read_to_string(&gain).unwrap().contains("static const"), "gain.h is the header");
    assert_eq!(names(&out_dir), planted);
}

/// stdout is a pipe whose read end is already closed: gain.h is written first, complete, and
/// the exit code is 3 with a message, no panic. Before: killed by SIGPIPE after printing the
/// verdict and before writing gain.h.
#[test]
fn a_closed_stdout_still_gets_the_file_written_and_exits_3() {
    let t = tempfile::tempdir().unwrap();
    let mut fds = [0; 2];
    // SAFETY: a two-element array for the two descriptors.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: both descriptors were just created and are owned here.
    let (read_end, write_end) = unsafe {
        use std::os::fd::FromRawFd;
        (std::os::fd::OwnedFd::from_raw_fd(fds[0]), std::os::fd::OwnedFd::from_raw_fd(fds[1]))
    };
    drop(read_end);
    let out = Command::new(bin())
        .args([os("synth"), os("-q"), design(FEASIBLE).as_os_str(), os("-o"), os("gain.h")])
        .current_dir(t.path())
        .stdout(Stdio::from(write_end))
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert_no_panic(&out);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("stdout"), "{}", stderr(&out));
    let h = fs::read_to_string(t.path().join("gain.h")).expect("gain.h is written");
    assert!(h.trim_end().ends_with("#endif /* CHAOSMASK_B747_ROSSLER_H */"), "gain.h is complete");
}

/// stdout on a full disk (/dev/full): exit 3 without a panic, for a command's output and for
/// --help. Before: "failed printing to stdout", exit 101; --help exit 0.
#[test]
fn a_full_stdout_exits_3_without_a_panic() {
    let d = design(FEASIBLE);
    for args in [vec![os("check"), d.as_os_str(), os("--format"), os("junit")], vec![os("--help")]] {
        let full = fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let out = Command::new(bin()).args(&args).stdout(full).stderr(Stdio::piped()).output().unwrap();
        assert_no_panic(&out);
        assert_eq!(out.status.code(), Some(3), "{args:?}: {}", stderr(&out));
    }
}

/// A report into a folder that cannot be written: exit 3 (an output not written), naming the
/// path; nothing is left. As a user, a read-only folder; as root (which ignores permissions), a
/// folder under /proc, where nobody can create one. Before: exit 1 (the "infeasible" code).
#[test]
fn a_report_into_a_read_only_folder_exits_3() {
    let t = tempfile::tempdir().unwrap();
    let ro = t.path().join("ro");
    fs::create_dir(&ro).unwrap();
    fs::set_permissions(&ro, fs::Permissions::from_mode(0o555)).unwrap();
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let target = if root { PathBuf::from("/proc/chaosmask-report") } else { ro.join("r") };
    let out = run(t.path(), &[os("report"), os("-q"), design(QUICK).as_os_str(), os("-o"), target.as_os_str()]);
    fs::set_permissions(&ro, fs::Permissions::from_mode(0o755)).unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let named = format!("{}: not written", target.display());
    assert!(stderr(&out).contains(&named), "{}", stderr(&out));
    assert!(names(&ro).is_empty());
    assert!(!target.exists());
}

/// A small report for the library-level tests.
fn tiny(k: usize) -> Report {
    let fig = Figure { file: "attractor.svg".into(), caption: "a".into(), svg: format!("<svg><!-- {k} --></svg>") };
    Report { markdown: format!("# writer {k}\n"), figures: vec![fig], gains_json: Some(format!("{{\"k\": {k}}}")) }
}

/// Eight threads write the same report folder at once, with each swap: every write succeeds
/// (none fails with "No such file or directory"), and one complete folder remains with nothing
/// beside it. Each thread opens its own descriptor for the lock, so they exclude each other as
/// processes would.
#[test]
fn concurrent_report_writes_all_succeed_and_leave_one_folder() {
    for swap in [Swap::Exchange, Swap::TwoStep] {
        let t = tempfile::tempdir().unwrap();
        let dir = t.path().join("r");
        let opts = FolderOptions { swap, ..FolderOptions::default() };
        write(&tiny(99), &dir, &opts).unwrap();
        let barrier = std::sync::Barrier::new(8);
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..8)
                .map(|k| {
                    let (dir, opts, barrier) = (&dir, &opts, &barrier);
                    s.spawn(move || {
                        barrier.wait();
                        write(&tiny(k), dir, opts)
                    })
                })
                .collect();
            for h in handles {
                h.join().unwrap().unwrap_or_else(|e| panic!("{swap:?}: {e}"));
            }
        });
        assert_eq!(names(t.path()), ["r"], "{swap:?}: one folder, no leftovers");
        assert_eq!(names(&dir), sorted(&[MANIFEST, "attractor.svg", "gains.json", "report.md"]));
        // One writer's files, all of them.
        let md = fs::read_to_string(dir.join("report.md")).unwrap();
        let k: usize = md.trim().strip_prefix("# writer ").unwrap().parse().unwrap();
        assert!(k < 8, "{swap:?}: an old report survived");
        assert_eq!(fs::read_to_string(dir.join("gains.json")).unwrap(), format!("{{\"k\": {k}}}"));
        assert_eq!(fs::read_to_string(dir.join("attractor.svg")).unwrap(), format!("<svg><!-- {k} --></svg>"));
    }
}

/// Eight `report` processes into one folder at once: all exit 0 and one folder remains with
/// nothing beside it. Before: runs failed now and then ("No such file or directory") or left
/// `.r.old-PID` folders.
#[test]
fn concurrent_report_processes_all_succeed() {
    let t = tempfile::tempdir().unwrap();
    let d = design(QUICK);
    for _round in 0..2 {
        let children: Vec<_> = (0..8)
            .map(|_| {
                Command::new(bin())
                    .args([os("report"), os("-q"), d.as_os_str(), os("-o"), os("r")])
                    .current_dir(t.path())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let out = c.wait_with_output().unwrap();
            assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        }
        assert_eq!(names(t.path()), ["r"], "one folder, no leftovers");
    }
}

/// The state a kill between the two renames of the two-step swap leaves (the target missing,
/// the old report at `.r.chaosmask-old-*`), with a killed write's temporary beside it and a
/// folder of the user's that only looks like ours: recovery puts the old report back, removes
/// the temporary, and leaves the user's folder alone; the next write then succeeds.
#[test]
fn an_interrupted_swap_is_repaired_by_the_next_write() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("r");
    let plant = |name: &str, files: &[(&str, &str)], manifest: bool| {
        let p = t.path().join(name);
        fs::create_dir(&p).unwrap();
        for (n, text) in files {
            fs::write(p.join(n), text).unwrap();
        }
        if manifest {
            let listed: Vec<(&str, &[u8])> = files.iter().map(|(n, text)| (*n, text.as_bytes())).collect();
            fs::write(p.join(MANIFEST), Manifest::new(&listed).to_bytes()).unwrap();
        }
    };
    plant(".r.chaosmask-old-AbC123", &[("report.md", "old report\n")], true);
    // A killed write: its files, no manifest yet (it is written last).
    plant(".r.chaosmask-tmp-Xyz789", &[("report.md", "half")], false);
    plant(".r.chaosmask-tmp-mine", &[("notes", "mine\n")], false);
    // A folder that only looks like a finished temporary: its file is not what the manifest says.
    plant(".r.chaosmask-tmp-forged", &[("report.md", "listed\n")], true);
    fs::write(t.path().join(".r.chaosmask-tmp-forged/report.md"), "mine too\n").unwrap();
    recover_folder(&dir).unwrap();
    assert_eq!(fs::read_to_string(dir.join("report.md")).unwrap(), "old report\n", "the old report is back");
    assert_eq!(names(t.path()), sorted(&[".r.chaosmask-tmp-forged", ".r.chaosmask-tmp-mine", "r"]));
    let files: &[(&str, &[u8])] = &[("report.md", b"new report\n")];
    write_folder(&dir, files, &FolderOptions::default()).unwrap();
    assert_eq!(fs::read_to_string(dir.join("report.md")).unwrap(), "new report\n");
    assert_eq!(names(t.path()), sorted(&[".r.chaosmask-tmp-forged", ".r.chaosmask-tmp-mine", "r"]));
    assert_eq!(fs::read_to_string(t.path().join(".r.chaosmask-tmp-mine/notes")).unwrap(), "mine\n");
    assert_eq!(fs::read_to_string(t.path().join(".r.chaosmask-tmp-forged/report.md")).unwrap(), "mine too\n");
}

/// The break-it case (issue 42): a folder of the user's firmware with a hand-written manifest
/// that lists `main.c` and the folder `src`. Before: `export` exited 0 and deleted both. Now
/// each forged claim is refused with exit 2 and the reason, and nothing is touched: a name
/// chaosmask never writes, a folder, a listed file whose hash is right but whose name is not
/// chaosmask's, a manifest of the old format without hashes.
#[test]
fn a_forged_manifest_never_lets_export_delete_what_it_did_not_write() {
    let digital = design("b747-rossler-digital.toml");
    let t = tempfile::tempdir().unwrap();
    let fw = t.path().join("fw");
    let setup = |manifest: &str| {
        let _ = fs::remove_dir_all(&fw);
        fs::create_dir_all(fw.join("src")).unwrap();
        fs::write(fw.join("main.c"), "int main(void) { return 0; }\n").unwrap();
        fs::write(fw.join("src/driver.c"), "/* driver */\n").unwrap();
        fs::write(fw.join(MANIFEST), manifest).unwrap();
    };
    let main_hash = {
        use sha2::Digest;
        format!("{:x}", sha2::Sha256::digest(b"int main(void) { return 0; }\n"))
    };
    let cases = [
        (r#"{"written_by":"chaosmask","version":"0.1.0","files":["main.c","src"]}"#.to_string(), "no manifest"),
        (
            format!(
                r#"{{"written_by":"chaosmask","version":"0.1.0","files":[{{"name":"main.c","sha256":"{main_hash}"}},{{"name":"src","sha256":"00"}}]}}"#
            ),
            "'main.c' (listed in the manifest, but chaosmask writes no file of that name)",
        ),
    ];
    for (manifest, reason) in cases {
        setup(&manifest);
        let out = run(t.path(), &[os("export"), os("-q"), digital.as_os_str(), os("--c"), os("fw")]);
        assert_no_panic(&out);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains(reason) && stderr(&out).contains("--force"), "{}", stderr(&out));
        assert_eq!(fs::read_to_string(fw.join("main.c")).unwrap(), "int main(void) { return 0; }\n");
        assert_eq!(fs::read_to_string(fw.join("src/driver.c")).unwrap(), "/* driver */\n");
        assert_eq!(names(t.path()), ["fw"], "nothing left beside it");
    }
    // A name chaosmask writes, but listed over a folder of the user's.
    let _ = fs::remove_dir_all(&fw);
    fs::create_dir_all(fw.join("chaosmask_sensor.c")).unwrap();
    fs::write(fw.join("chaosmask_sensor.c/mine.c"), "mine\n").unwrap();
    fs::write(
        fw.join(MANIFEST),
        r#"{"written_by":"chaosmask","version":"0.1.0","files":[{"name":"chaosmask_sensor.c","sha256":"00"}]}"#,
    )
    .unwrap();
    let out = run(t.path(), &[os("export"), os("-q"), digital.as_os_str(), os("--c"), os("fw")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("not a regular file"), "{}", stderr(&out));
    assert_eq!(fs::read_to_string(fw.join("chaosmask_sensor.c/mine.c")).unwrap(), "mine\n");
}

/// A file of an earlier export that the user edited is no longer chaosmask's: refused without
/// --force (its hash changed), replaced with it; an unedited export is replaced without it.
#[test]
fn an_edited_export_is_replaced_only_with_force() {
    let digital = design("b747-rossler-digital.toml");
    let t = tempfile::tempdir().unwrap();
    let export = |force: bool| {
        let mut args = vec![os("export"), os("-q"), digital.as_os_str(), os("--c"), os("fw")];
        if force {
            args.push(os("--force"));
        }
        run(t.path(), &args)
    };
    assert_eq!(export(false).status.code(), Some(0));
    let fresh = fs::read(t.path().join("fw/chaosmask_sensor.c")).unwrap();
    let again = export(false);
    assert_eq!(again.status.code(), Some(0), "an unedited export is chaosmask's: {}", stderr(&again));
    let mut edited = fresh.clone();
    edited.extend_from_slice(b"/* tuned by hand */\n");
    fs::write(t.path().join("fw/chaosmask_sensor.c"), &edited).unwrap();
    let out = export(false);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("'chaosmask_sensor.c' (listed in the manifest, but changed since chaosmask wrote it)")
    );
    assert_eq!(fs::read(t.path().join("fw/chaosmask_sensor.c")).unwrap(), edited, "the edit survives");
    assert_eq!(export(true).status.code(), Some(0));
    assert_eq!(fs::read(t.path().join("fw/chaosmask_sensor.c")).unwrap(), fresh);
    assert_eq!(names(t.path()), ["fw"]);
}

/// The manifest names only files chaosmask writes: the library refuses to write any other name
/// into an output folder, so a manifest of its own can never list one.
#[test]
fn write_folder_writes_only_the_names_of_chaosmasks_outputs() {
    let t = tempfile::tempdir().unwrap();
    for name in ["main.c", "notes.txt", "replay-02.svg", "x.svg", "report.md.bak"] {
        let files: &[(&str, &[u8])] = &[(name, b"x")];
        let e = write_folder(&t.path().join("r"), files, &FolderOptions::default()).unwrap_err();
        assert!(e.to_string().contains("not a distinct file name of chaosmask's outputs"), "{name}: {e}");
    }
    for name in ["report.md", "replay-2.svg", "fdi-10.svg", "chaosmask_receiver.h", "gains.json"] {
        assert!(chaosmask::output::is_output_name(name), "{name}");
    }
    assert!(names(t.path()).is_empty(), "nothing written");
}
