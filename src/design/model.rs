//! The validated design: the types a design file is loaded into (see `super` for the format's
//! limits and errors).

use crate::attractor::settings::AttractorSettings;
use crate::lmi::settings::LmiSettings;
use crate::poly::PolyMap;
use crate::sim::settings::SimulationSettings;
use faer::Mat;
use std::path::{Path, PathBuf};

/// A design file that cannot be used, with the file, the key path and the reason.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {cause}", crate::text::path(file))]
    Io {
        /// The design file.
        file: PathBuf,
        /// The underlying error (in the message, so not a `source` that would print it twice).
        cause: std::io::Error,
    },
    /// The path is not a design file the toolkit reads: not a regular file (a FIFO, a device,
    /// a directory), or larger than [`super::MAX_FILE_BYTES`]. Refused before its contents are
    /// read, so such a path never blocks or exhausts memory.
    #[error("{}: {reason}", crate::text::path(file))]
    Refused {
        /// The design file.
        file: PathBuf,
        /// Why it is not read.
        reason: String,
    },
    /// The file is not valid UTF-8 or not valid TOML.
    #[error("{}: {message}", crate::text::path(file))]
    Syntax {
        /// The design file.
        file: PathBuf,
        /// 1-based line of the error, when known.
        line: Option<usize>,
        /// 1-based column of the error, when known.
        column: Option<usize>,
        /// What the parser said, with the location.
        message: String,
    },
    /// A key has a value the toolkit cannot use.
    #[error("{}: {key}: {reason}", crate::text::path(file))]
    Invalid {
        /// The design file.
        file: PathBuf,
        /// Dotted key path, e.g. `plant.C` or `attack[2].M`.
        key: String,
        /// Why the value is refused.
        reason: String,
    },
    /// A matrix written `{ file = "..." }` names a data file the toolkit cannot use: missing,
    /// unreadable, too large, not `.npy` or `.csv`, malformed, not float64, not 2-D, of the
    /// wrong shape or with a non-finite entry (docs/design-file.md, "Matrices from files").
    #[error("{}: {key}: data file {}: {reason}", crate::text::path(file), shown_path(data))]
    DataFile {
        /// The design file.
        file: PathBuf,
        /// Key path of the matrix, e.g. `plant.A`.
        key: String,
        /// The data file, resolved against the design file's folder.
        data: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// A data file's path for a message: control characters escaped, cut to 200 characters.
fn shown_path(p: &Path) -> String {
    let s = crate::text::path(p);
    let cut: String = s.chars().take(200).collect();
    if cut.len() < s.len() { format!("{cut}...") } else { cut }
}

impl DesignError {
    pub(crate) fn invalid(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid { file: file.to_path_buf(), key: key.into(), reason: reason.into() }
    }

    /// The key path of an [`DesignError::Invalid`] or [`DesignError::DataFile`] error.
    pub fn key(&self) -> Option<&str> {
        match self {
            Self::Invalid { key, .. } | Self::DataFile { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// Where a design came from: path and SHA-256 of the file's bytes, and of every data file
/// its matrices were read from.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// The path as given.
    pub path: PathBuf,
    /// Hex SHA-256 of the file contents.
    pub sha256: String,
    /// The data files read for `{ file = "..." }` matrices, in the order they were read; empty
    /// when every matrix is inline.
    pub data_files: Vec<DataFile>,
}

impl Source {
    /// The data files' paths resolved against the design file's folder: the files inside that
    /// folder that the design was read from.
    pub fn data_file_paths(&self) -> Vec<PathBuf> {
        self.data_files.iter().map(|f| resolve_data_path(&self.path, &f.path)).collect()
    }
}

/// A data file's path as written in the design file `design`, joined to its folder (the loader
/// refuses an absolute path, `..` and a path that resolves outside the folder).
pub(crate) fn resolve_data_path(design: &Path, written: &Path) -> PathBuf {
    design.parent().unwrap_or(Path::new("")).join(written)
}

/// A matrix read from a data file: its key path, the file as written and the file's hash.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DataFile {
    /// Key path of the matrix, e.g. `plant.A`.
    pub key: String,
    /// The path as written in the design file, relative to the design file's folder (never
    /// absolute, never with `..`, and resolving inside that folder).
    pub path: PathBuf,
    /// Hex SHA-256 of the data file's bytes, exactly the bytes the matrix was parsed from.
    pub sha256: String,
}

/// The physical plant `x' = A x + B u`, `y = C x`, with optional state feedback `u = -K xhat`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    /// `A` (nx x nx).
    pub a: Mat<f64>,
    /// `B` (nx x nu); nu = 0 when the design has no input.
    pub b: Mat<f64>,
    /// `C` (ny x nx).
    pub c: Mat<f64>,
    /// `K` (nu x nx); zero when not given.
    pub k: Mat<f64>,
    /// Initial plant state for simulation.
    pub x0: Vec<f64>,
}

impl Plant {
    /// Number of plant states.
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs (0 when B is absent).
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs.
    pub fn ny(&self) -> usize {
        self.c.nrows()
    }
}

/// The chaotic mask `xi' = Phi xi + phi(xi)`, `d = Lambda xi`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// State names, in order (used in `phi` expressions).
    pub states: Vec<String>,
    /// Linear part `Phi` (nxi x nxi).
    pub phi_linear: Mat<f64>,
    /// Polynomial part `phi`, exact.
    pub phi: PolyMap,
    /// The expressions as written, for reports.
    pub phi_source: Vec<String>,
    /// Output matrix `Lambda` (ny x nxi).
    pub lambda: Mat<f64>,
    /// Initial mask state.
    pub xi0: Vec<f64>,
    /// The sensor evaluates `phi` at `sat_sigma(xi)` (`[mask] saturate = true`): the transmitted
    /// mask is then globally Lipschitz with constant ell, and the observer's guarantee no
    /// longer rests on the box estimate (docs/method.md §10).
    pub saturate: bool,
}

impl Mask {
    /// Number of mask states.
    pub fn nxi(&self) -> usize {
        self.states.len()
    }
}

/// How the scaled mask's output matrix is obtained (docs/method.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ScalingMode {
    /// `Lambda' = Lambda`: the scaled system is a new mask (the paper's reading).
    Mask,
    /// `Lambda' = Lambda S^-1`: the transmitted signal is unchanged.
    Coordinates,
}

impl ScalingMode {
    /// The key value used in design files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Mask => "mask",
            Self::Coordinates => "coordinates",
        }
    }
}

/// The coordinate scaling `xi' = S xi` a design asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum ScalingSpec {
    /// No scaling (`S = I`).
    None,
    /// A fixed diagonal `S`.
    Fixed {
        /// The diagonal of `S` (all positive).
        s: Vec<f64>,
        /// The meaning of the scaled output matrix.
        mode: ScalingMode,
    },
    /// `S = diag(1, .., 1/beta, .., 1)` with the given beta.
    Beta {
        /// 0-based mask coordinate that is divided by beta.
        coordinate: usize,
        /// The factor.
        beta: f64,
        /// The meaning of the scaled output matrix.
        mode: ScalingMode,
    },
    /// Search the scaling on a log scale (docs/method.md §4.1).
    Search(SearchSpec),
}

/// Which coordinates a scaling search varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SearchCoordinates {
    /// `S = diag(1, .., 1/beta, .., 1)`: one 0-based coordinate, the others at 1.
    One(usize),
    /// The full diagonal `S = diag(1/beta_1, .., 1/beta_n)`, by cyclic coordinate search: at
    /// most `sweeps` passes over the coordinates, each a one-coordinate search with the others
    /// held.
    All {
        /// The largest number of passes over the coordinates.
        sweeps: usize,
    },
}

/// What a scaling search optimises (docs/method.md §4.1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum SearchObjective {
    /// The largest verified Lipschitz margin of the design's form.
    Margin,
    /// The smallest exported gain `||L||` among the points whose verified margin is at least
    /// `target_margin`; the largest margin when no point reaches it.
    Gain {
        /// The verified margin a point needs to be chosen for its gain.
        target_margin: f64,
    },
}

/// A scaling search: the coordinates, the range of beta, the grid and the objective.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchSpec {
    /// The coordinates varied.
    pub coordinates: SearchCoordinates,
    /// Lower end of the search.
    pub beta_min: f64,
    /// Upper end of the search.
    pub beta_max: f64,
    /// Number of points of the coarse log grid (per coordinate).
    pub points: usize,
    /// What is optimised.
    pub objective: SearchObjective,
    /// The meaning of the scaled output matrix.
    pub mode: ScalingMode,
}

/// The shape of the stealthy FDI signal `phi_a` (norm never above M).
#[derive(Clone, Debug, PartialEq)]
pub enum FdiSignal {
    /// `phi_a(t) = M d sin(omega (t - start))`.
    Sine {
        /// Angular frequency (rad/s).
        omega: f64,
    },
    /// `phi_a(t) = M d`.
    Constant,
}

/// One attack scenario.
#[derive(Clone, Debug, PartialEq)]
pub enum Attack {
    /// The eavesdropper runs its estimator on the transmitted signal for the whole run.
    Eavesdrop,
    /// Record `[start - duration, start)`, replay over `[start, start + duration)` while
    /// `input` is added to the plant input.
    Replay {
        /// Replay start (s).
        start: f64,
        /// Length of recording and replay (s).
        duration: f64,
        /// Harmful input added to `u` during the replay (nu entries).
        input: Vec<f64>,
    },
    /// Stealthy false-data injection designed against the unprotected estimator.
    Fdi {
        /// Attack start (s).
        start: f64,
        /// Attack length (s); to the end of the run when absent.
        duration: Option<f64>,
        /// Stealth bound M on `||phi_a||`.
        m: f64,
        /// Unit direction `d` of `phi_a` (ny entries).
        direction: Vec<f64>,
        /// Time shape of `phi_a`.
        signal: FdiSignal,
    },
}

/// What `chaosmask check` requires of a design.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckSpec {
    /// Smallest acceptable Lipschitz margin `ell_max / ell` (verified lower bound).
    pub min_margin: Option<f64>,
    /// Largest acceptable `||Lbar||_2`.
    pub max_gain_norm: Option<f64>,
    /// Largest acceptable `cond(P)` of the certificate.
    pub max_cond_p: Option<f64>,
    /// Largest acceptable `|lambda_max| dt`, the fastest observer pole times the simulation step.
    pub max_pole_step: Option<f64>,
    /// Fail when the beta search chose the end of its range.
    pub beta_inside_range: bool,
    /// Require the independent eigenvalue check to pass (default true).
    pub require_verified: bool,
    /// The outcome the design is kept to show.
    pub expect: Expectation,
    /// Also run the simulation scenarios in `check`.
    pub simulate: bool,
    /// With `simulate`, the attack-free estimation error must end below this fraction of its
    /// initial value (default 1e-2).
    pub simulated_decay: f64,
    /// Largest acceptable key tolerance of the known-structure study (a minimum key
    /// sensitivity; runs the study, docs/method.md §11).
    pub max_key_tolerance: Option<f64>,
    /// Digital protocol: the largest verified sample period must be at least this (s).
    pub min_h_max: Option<f64>,
    /// The recovery attack must fail within its budget (runs the study).
    pub recovery_fails: bool,
}

impl Default for CheckSpec {
    fn default() -> Self {
        Self {
            min_margin: None,
            max_gain_norm: None,
            max_cond_p: None,
            max_pole_step: None,
            beta_inside_range: false,
            require_verified: true,
            max_key_tolerance: None,
            min_h_max: None,
            recovery_fails: false,
            expect: Expectation::Feasible,
            simulate: false,
            simulated_decay: 1e-2,
        }
    }
}

/// The outcome a design is expected to have.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Expectation {
    /// A verified gain must be found.
    Feasible,
    /// The design is kept on purpose to show a failure: no gain may be found.
    Infeasible,
}

/// A validated design: every dimension consistent, every number finite, every setting in range.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// Short name (also the default report folder; sanitised for paths).
    pub name: String,
    /// Free text, including where the numbers come from.
    pub description: String,
    /// Where the design was read from.
    pub source: Source,
    /// The plant.
    pub plant: Plant,
    /// The mask.
    pub mask: Mask,
    /// Attractor-box settings.
    pub attractor: AttractorSettings,
    /// Coordinate scaling.
    pub scaling: ScalingSpec,
    /// LMI settings.
    pub lmi: LmiSettings,
    /// A given extended gain to verify instead of synthesising (n x ny).
    pub observer_gain: Option<Mat<f64>>,
    /// The unprotected estimator's (and eavesdropper's) gain (nx x ny).
    pub eavesdropper_gain: Option<Mat<f64>>,
    /// Simulator settings.
    pub simulation: SimulationSettings,
    /// Attack scenarios.
    pub attacks: Vec<Attack>,
    /// CI requirements.
    pub check: CheckSpec,
    /// The known-structure adversary's settings (`[key]`; the study runs when it is present).
    pub key: crate::key::settings::KeySettings,
    /// Continuous or digital (`[protocol]`, continuous by default).
    pub protocol: Protocol,
}

impl Design {
    /// Names of the extended state `xbar = col(xi, x)`: the mask's states, then `x1 .. xnx`.
    pub fn extended_state_names(&self) -> Vec<String> {
        let plant = (1..=self.plant.nx()).map(|i| format!("x{i}"));
        self.mask.states.iter().cloned().chain(plant).collect()
    }

    /// Dimension of the extended state `n = nxi + nx`.
    pub fn n(&self) -> usize {
        self.mask.nxi() + self.plant.nx()
    }

    /// An input error unless the design uses the continuous protocol: `what` (a command) does
    /// not run the digital protocol yet, and running its continuous design instead would
    /// answer a question the design did not ask.
    pub fn require_continuous(&self, what: &str) -> Result<(), DesignError> {
        match self.protocol {
            Protocol::Continuous => Ok(()),
            Protocol::Digital(_) => Err(DesignError::invalid(
                &self.source.path,
                "protocol.kind",
                format!(
                    "\"digital\": {what} does not run the digital protocol yet (the library's digital::digital_design does; docs/design-file.md)"
                ),
            )),
        }
    }

    /// The design name made safe for use as one path component: only ASCII letters, digits,
    /// `-`, `_` and `.` survive, never `..` or an empty name.
    pub fn file_stem(&self) -> String {
        sanitize_name(&self.name)
    }
}

/// Maps any string to a safe single path component (see [`Design::file_stem`]).
pub fn sanitize_name(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' { c } else { '_' })
        .collect();
    while s.contains("..") {
        s = s.replace("..", "_");
    }
    let s = s.trim_matches('.').to_string();
    if s.is_empty() { "design".to_string() } else { s.chars().take(100).collect() }
}

/// Which protocol the design uses.
#[derive(Clone, Debug, PartialEq)]
pub enum Protocol {
    /// Continuous time: the mask is the ODE, the receiver a continuous observer.
    Continuous,
    /// Digital: the mask is a map at period `sample_time`, the receiver updates per packet.
    Digital(DigitalProtocol),
}

/// The digital protocol's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct DigitalProtocol {
    /// Sample period `h` (s), positive, with `exp(A h)` finite.
    pub sample_time: f64,
    /// The one-step integrator whose step is the sensor's map.
    pub integrator: crate::poly::map::Integrator,
    /// The bound `rho` in (0, 1] on the error dynamics' spectral radius the LMI builds in
    /// (`[protocol] spectral_radius`, default 1: stability; below 1, a decay per sample).
    pub spectral_radius: f64,
}

impl Protocol {
    /// The digital settings, for a digital design.
    pub fn digital(&self) -> Option<&DigitalProtocol> {
        match self {
            Self::Continuous => None,
            Self::Digital(d) => Some(d),
        }
    }
}
