//! Argument parsing, dispatch and exit codes. Commands print what the library returns; they
//! never compute results themselves. Every write to stdout and stderr goes through [`out!`],
//! [`outln!`] and [`errln!`], which turn a failed write (a closed pipe, a full disk) into a
//! [`Failure`] with exit code [`EXIT_OUTPUT`] instead of a panic.

/// Writes formatted text to stdout, or returns a [`Failure`] (exit 3) from the enclosing function.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))?
    };
}

/// [`out!`] with a newline.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

/// Writes a formatted line to stderr, or returns a [`Failure`] (exit 3) from the enclosing
/// function.
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cli::write_stderr(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

mod adversary;
mod analyze;
mod check;
mod export;
mod interrupt;
mod progress;
mod report;
mod simulate;
mod synth;
mod validate;

use chaosmask::output::{WriteError, WriteErrorKind};
use clap::{Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit code for success.
pub const EXIT_OK: u8 = 0;
/// Exit code when a design fails its requirements or is infeasible.
pub const EXIT_FAILED: u8 = 1;
/// Exit code for unusable input (a design file that does not validate, a bad argument, an
/// output path chaosmask refuses to replace).
pub const EXIT_INPUT: u8 = 2;
/// Exit code when an output could not be written: a file, stdout or stderr (a closed pipe too).
pub const EXIT_OUTPUT: u8 = 3;

#[derive(Parser)]
#[command(
    name = "chaosmask",
    version,
    about = "Design and verify observers that remove a chaotic mask from transmitted sensor data"
)]
struct Cli {
    /// Keep wall-clock timings ("seconds", "solve_time") in --json output. Without it the JSON
    /// of the same input is byte-identical from run to run.
    #[arg(long, global = true)]
    timings: bool,
    /// No progress bar (there is none anyway when stderr is not a terminal or with --json).
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

static KEEP_TIMINGS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[derive(Subcommand)]
enum Command {
    /// Parse and validate design files and print a summary of each.
    Validate {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Print machine-readable JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Attractor box, certified Lipschitz bound and distance to unobservability, unscaled and
    /// scaled.
    Analyze {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Print machine-readable JSON on stdout.
        #[arg(long)]
        json: bool,
        /// Primary method for delta_jw (the other one always runs as a cross-check).
        #[arg(long, value_enum, default_value_t = MethodArg::Hamiltonian)]
        method: MethodArg,
        /// Width of the certified bracket on delta_jw.
        #[arg(long, default_value_t = 1e-6, value_parser = positive_f64)]
        tol: f64,
    },
    /// Analysis, LMI synthesis with independent verification, and gain export.
    Synth {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Write the verified gain to FILE (format from the extension: .json, .toml, .h).
        #[arg(short, long, value_name = "FILE")]
        output: Option<PathBuf>,
        /// Format of the gain file, overriding the extension.
        #[arg(long, value_enum)]
        format: Option<FormatArg>,
        /// Print machine-readable JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The CI gate: analysis and synthesis of each design against its [check] requirements.
    /// Exit code 0 when all pass, 1 when any fails, 2 when any file is invalid.
    Check {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = CheckFormatArg::Text)]
        format: CheckFormatArg,
        /// Print machine-readable JSON on stdout (the same as --format json).
        #[arg(long, conflicts_with = "format")]
        json: bool,
    },
    /// C code for the sensor and the receiver of a verified digital design.
    Export {
        /// The design file (TOML), with [protocol] kind = "digital".
        design: PathBuf,
        /// Output folder for chaosmask_sensor.[ch] and chaosmask_receiver.[ch].
        #[arg(long = "c", value_name = "DIR")]
        c: PathBuf,
        /// Replace DIR even when it holds files chaosmask did not write.
        #[arg(long)]
        force: bool,
        /// List the files written as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The whole pipeline and a design report (report.md, SVG figures, gains.json).
    Report {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Output folder (default: reports/<design name>/).
        #[arg(short, long, value_name = "DIR")]
        output: Option<PathBuf>,
        /// List the files written as JSON on stdout.
        #[arg(long)]
        json: bool,
        /// Replace DIR even when it holds files chaosmask did not write (never a file, the
        /// working directory, a folder holding it, a design file or its data files).
        #[arg(long)]
        force: bool,
    },
    /// The known-structure adversary: key sensitivity and a parameter-recovery attack on the
    /// mask's secret parameters (the design's [key] section; its defaults without one).
    Adversary {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Print machine-readable JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The verification simulator: attack-free loop, eavesdropping, replay, FDI and its
    /// visibility, and the detection study when the design has sensor noise.
    Simulate {
        /// Design files (TOML).
        #[arg(required = true)]
        designs: Vec<PathBuf>,
        /// Which scenarios to run.
        #[arg(long, value_enum, default_value_t = ScenarioArg::All)]
        scenario: ScenarioArg,
        /// Monte Carlo runs per set for the detection study (default: the design's).
        #[arg(long, value_parser = runs_arg)]
        runs: Option<usize>,
        /// Print machine-readable JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

/// `--format` values of `check`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum CheckFormatArg {
    /// One line per design and a summary.
    Text,
    /// JSON.
    Json,
    /// JUnit XML.
    Junit,
}

/// `--scenario` values.
#[derive(Clone, Copy, clap::ValueEnum)]
enum ScenarioArg {
    /// Every scenario the design lists (and the detection study when it has noise).
    All,
    /// The attack-free run.
    None,
    /// The eavesdropper (part of the attack-free run).
    Eavesdrop,
    /// The replay attack.
    Replay,
    /// The stealthy FDI attack and its visibility.
    Fdi,
}

impl From<ScenarioArg> for chaosmask::sim::Scenario {
    fn from(s: ScenarioArg) -> Self {
        match s {
            ScenarioArg::All => Self::All,
            ScenarioArg::None => Self::None,
            ScenarioArg::Eavesdrop => Self::Eavesdrop,
            ScenarioArg::Replay => Self::Replay,
            ScenarioArg::Fdi => Self::Fdi,
        }
    }
}

fn runs_arg(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if (10..=100_000).contains(&v) => Ok(v),
        _ => Err(format!("expected an integer between 10 and 100000, found '{s}'")),
    }
}

/// `--format` values of `synth`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum FormatArg {
    /// JSON.
    Json,
    /// TOML.
    Toml,
    /// C header.
    C,
}

impl From<FormatArg> for chaosmask::export::GainFormat {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Json => Self::Json,
            FormatArg::Toml => Self::Toml,
            FormatArg::C => Self::CHeader,
        }
    }
}

/// `--method` values.
#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    /// Hamiltonian level sets (Byers, Boyd-Balakrishnan).
    Hamiltonian,
    /// Piyavskii-Shubert branch and bound.
    Bnb,
}

impl From<MethodArg> for chaosmask::unobservability::Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Hamiltonian => Self::Hamiltonian,
            MethodArg::Bnb => Self::BranchAndBound,
        }
    }
}

fn positive_f64(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("expected a positive number, found '{s}'")),
    }
}

/// Formats a vector as `[a, b, c]` with `digits` decimals.
pub fn fmt_vec(v: &[f64], digits: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.digits$}")).collect();
    format!("[{}]", parts.join(", "))
}

/// An error that decides the exit code: input errors exit 2, outputs not written 3, everything
/// else 1.
pub struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl Failure {
    /// Unusable input (exit 2).
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self { code: EXIT_INPUT, error: error.into() }
    }
    /// A failed computation or requirement (exit 1).
    pub fn failed(error: impl Into<anyhow::Error>) -> Self {
        Self { code: EXIT_FAILED, error: error.into() }
    }
    /// A stream that could not be written (exit 3): `what` is "stdout" or "stderr".
    pub fn stream(what: &str, error: std::io::Error) -> Self {
        Self { code: EXIT_OUTPUT, error: anyhow::anyhow!("{what}: not written: {error}") }
    }
    /// An output file or folder not written: a refused target is unusable input (exit 2, with
    /// the way out for a folder that is not ours), a failed write exit 3.
    pub fn write(error: WriteError) -> Self {
        match &error.kind {
            WriteErrorKind::NotOurs { .. } => {
                Self::input(anyhow::anyhow!("{error}; choose a new or empty folder, or pass --force to replace it"))
            }
            _ if error.is_refusal() => Self::input(error),
            _ => Self { code: EXIT_OUTPUT, error: error.into() },
        }
    }
}

/// A stage's error that knows whether the design's input is what is wrong.
pub trait StageError: std::error::Error + Send + Sync + 'static {
    /// Whether the design's input is what is wrong (exit 2).
    fn is_input(&self) -> bool;
}

impl StageError for chaosmask::analysis::AnalysisError {
    fn is_input(&self) -> bool {
        chaosmask::analysis::AnalysisError::is_input(self)
    }
}

impl StageError for chaosmask::pipeline::DigitalPipelineError {
    fn is_input(&self) -> bool {
        chaosmask::pipeline::DigitalPipelineError::is_input(self)
    }
}

impl Failure {
    /// A stage's error on the design file `path`: input errors exit 2 with the message alone
    /// (it starts with the key path), the same for every command; anything else exits 1 with
    /// `what` ("synthesis failed") before it.
    pub fn stage(path: &std::path::Path, what: &str, e: impl StageError) -> Self {
        let file = chaosmask::text::path(path);
        if e.is_input() {
            Self::input(anyhow::anyhow!("{file}: {e}"))
        } else {
            Self::failed(anyhow::Error::new(e).context(format!("{file}: {what}")))
        }
    }
}

/// Writes to stdout; a failure is a [`Failure`] with exit code 3 (used by [`out!`]).
pub fn write_stdout(args: std::fmt::Arguments<'_>) -> Result<(), Failure> {
    std::io::stdout().lock().write_fmt(args).map_err(|e| Failure::stream("stdout", e))
}

/// Writes to stderr; a failure is a [`Failure`] with exit code 3 (used by [`errln!`]).
pub fn write_stderr(args: std::fmt::Arguments<'_>) -> Result<(), Failure> {
    std::io::stderr().lock().write_fmt(args).map_err(|e| Failure::stream("stderr", e))
}

/// Parses the command line, runs the command and maps the outcome to an exit code.
pub fn run() -> ExitCode {
    interrupt::install();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // --help and --version go to stdout: one that cannot be written exits 3. A usage error
            // goes to stderr, and when that fails nothing else can be done.
            let printed = e.print().and_then(|()| std::io::stdout().flush());
            let code = match (e.use_stderr(), printed) {
                (true, _) => EXIT_INPUT,
                (false, Ok(())) => EXIT_OK,
                (false, Err(_)) => EXIT_OUTPUT,
            };
            return ExitCode::from(code);
        }
    };
    KEEP_TIMINGS.store(cli.timings, std::sync::atomic::Ordering::Relaxed);
    let quiet = cli.quiet;
    let result = match cli.command {
        Command::Validate { designs, json } => validate::run(&designs, json),
        Command::Analyze { designs, json, method, tol } => {
            analyze::run(&designs, &analyze::Options { json, method: method.into(), tol, quiet })
        }
        Command::Synth { designs, output, format, json } => {
            synth::run(&designs, &synth::Options { output, format: format.map(Into::into), json, quiet })
        }
        Command::Check { designs, format, json } => check::run(
            &designs,
            match format {
                _ if json => check::Format::Json,
                CheckFormatArg::Text => check::Format::Text,
                CheckFormatArg::Json => check::Format::Json,
                CheckFormatArg::Junit => check::Format::Junit,
            },
            quiet,
        ),
        Command::Report { designs, output, json, force } => {
            report::run(&designs, &report::Options { output, quiet, json, force })
        }
        Command::Adversary { designs, json } => adversary::run(&designs, json, quiet),
        Command::Export { design, c, force, json } => export::run(&design, &c, force, json, quiet),
        Command::Simulate { designs, scenario, runs, json } => {
            simulate::run(&designs, &simulate::Options { scenario: scenario.into(), runs, json, quiet })
        }
    };
    // What is still buffered for stdout is part of the output: flushed here, where a failure
    // can still set the exit code.
    let result = result.and_then(|code| match std::io::stdout().flush() {
        Ok(()) => Ok(code),
        Err(e) => Err(Failure::stream("stdout", e)),
    });
    match result {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            // One line, every hidden character made visible: the chain quotes paths and values
            // from the command line and the design file. When stderr itself cannot be written
            // there is nobody left to tell; the exit code still says it.
            let line = format!("error: {}\n", chaosmask::text::visible(&format!("{:#}", f.error)));
            let _ = std::io::stderr().lock().write_all(line.as_bytes());
            ExitCode::from(f.code)
        }
    }
}

/// Loads a design, mapping its error to an input failure.
pub fn load_any_design(path: &std::path::Path) -> Result<chaosmask::design::Design, Failure> {
    chaosmask::design::load(path).map_err(Failure::input)
}

/// Loads a design for a command that runs the continuous protocol only: a digital design is an
/// input failure naming `protocol.kind`.
pub fn load_design(path: &std::path::Path) -> Result<chaosmask::design::Design, Failure> {
    let d = load_any_design(path)?;
    d.require_continuous("this command").map_err(Failure::input)?;
    Ok(d)
}

/// Prints the results of the designs on the command line as JSON: the object itself for one
/// design, an array for several.
pub fn print_json_results<T: serde::Serialize>(items: &[T]) -> Result<(), Failure> {
    match items {
        [one] => print_json(one),
        many => print_json(&many),
    }
}

/// Prints a value as pretty JSON on stdout.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<(), Failure> {
    let mut v = serde_json::to_value(value).map_err(Failure::failed)?;
    if !KEEP_TIMINGS.load(std::sync::atomic::Ordering::Relaxed) {
        chaosmask::serialize::strip_timings(&mut v);
    }
    let s = serde_json::to_string_pretty(&v).map_err(Failure::failed)?;
    outln!("{s}");
    Ok(())
}
