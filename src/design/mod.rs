//! The design file: a TOML description of the plant, the chaotic mask and every setting of the
//! pipeline, loaded into a validated [`Design`]. Every key is documented in
//! `docs/design-file.md`; unknown keys are errors.
//!
//! Any input, however malformed, gives a [`Design`] or a [`DesignError`] whose message starts
//! with the file name and, for a refused value, names the key path (`plant.A[2][3]`; keys that
//! are not plain TOML bare keys are quoted, e.g. `""`). The loader never panics and its stack,
//! memory and time are bounded by these limits:
//!
//! - the file: a regular file (never a FIFO or a device, which could block or never end) of at
//!   most [`MAX_FILE_BYTES`] bytes, refused before it is read;
//! - file structure: nesting of tables, arrays and dotted keys at most [`MAX_NESTING`] levels;
//! - matrices and vectors: at most [`MAX_MATRIX_DIM`] rows and columns (entries), each entry of
//!   magnitude at most [`MAX_ENTRY`], whether inline or read from a data file (`{ file = "..." }`,
//!   a regular `.npy` or `.csv` file of at most [`MAX_DATA_FILE_BYTES`] bytes, refused before it
//!   is read); the extended
//!   dimension `nxi + nx` at most [`MAX_STATES`], the mask's `nxi` at most [`MAX_MASK_STATES`]; mask state names at most [`MAX_NAME_LENGTH`]
//!   bytes;
//! - `phi` expressions: the bounds of [`crate::poly::parse`] (length [`crate::poly::MAX_LENGTH`],
//!   nesting [`crate::poly::MAX_DEPTH`], degree [`crate::poly::MAX_DEGREE`], terms
//!   [`crate::poly::MAX_TERMS`], and a cap on the expansion work), and all of them with their
//!   Jacobian at most [`MAX_PHI_WORK`] terms;
//! - attractor stage: at most [`MAX_BOX_TRAJECTORIES`] trajectories, `trajectories x transient +
//!   horizon` at most [`MAX_ATTRACTOR_SPAN`] s and at most [`MAX_ATTRACTOR_STEPS`] steps of the
//!   longest allowed step `max(horizon / 100, 1e-6)`;
//! - simulation: `t_end / dt` at most [`MAX_SIM_STEPS`] steps; a replay recording at most
//!   [`MAX_REPLAY_VALUES`] values; the Monte Carlo study's work at most [`MAX_MONTE_CARLO_WORK`];
//! - scaling: `beta`, `S` entries and the search bounds within `[1e-8, 1e8]`;
//! - every number finite (`nan`, `inf` are refused); `name` an identifier ([`is_design_name`]:
//!   1 to 64 of `[A-Za-z0-9._-]`, not only dots), state names ASCII identifiers; the description
//!   free text, escaped by every output that shows it ([`crate::text`]).

pub(crate) mod key;
mod load;
mod matrix_file;
mod model;
mod nesting;
mod protocol;
mod reader;

pub use load::{
    MAX_ATTRACTOR_SPAN, MAX_ATTRACTOR_STEPS, MAX_BOX_TRAJECTORIES, MAX_FILE_BYTES, MAX_MASK_STATES,
    MAX_MONTE_CARLO_WORK, MAX_NAME_LENGTH, MAX_NESTING, MAX_PHI_WORK, MAX_REPLAY_VALUES, MAX_SIM_STEPS, MAX_STATES,
    is_design_name, load, parse_design,
};
pub use matrix_file::MAX_DATA_FILE_BYTES;
pub use reader::{MAX_ENTRY, MAX_MATRIX_DIM};

pub use crate::attractor::settings::AttractorSettings;
pub use crate::lmi::settings::{LmiForm, LmiSettings, Objective};
pub use crate::sim::settings::SimulationSettings;
pub use model::{
    Attack, CheckSpec, DataFile, Design, DesignError, DigitalProtocol, Expectation, FdiSignal, Mask, Plant, Protocol,
    ScalingMode, ScalingSpec, SearchCoordinates, SearchObjective, SearchSpec, Source, sanitize_name,
};
