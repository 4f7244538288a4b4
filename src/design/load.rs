//! Reading a design file into a validated [`Design`].

use super::matrix_file::{Unread, read_regular};
use super::model::*;
use super::reader::{DataFiles, Item, Num, Table, shown};
use super::{AttractorSettings, LmiForm, LmiSettings, Objective, SimulationSettings};
use crate::numerics::linalg::mat_from_rows;
use crate::poly::{self, PolyMap, Polynomial};
use crate::sim::settings::Receiver;
use crate::text::Number;
use sha2::{Digest, Sha256};
use std::path::Path;

/// Largest supported extended dimension `n = nxi + nx` (benches/limits.rs runs every command
/// at it).
pub const MAX_STATES: usize = 200;
/// Largest number of terms of `phi` and its Jacobian together (each term counted once, and once
/// more per variable it involves). The attractor stage evaluates both at every step: a dense
/// cubic in 16 states (about 46 000) takes about 17 s per command with the default attractor
/// settings (benches/limits.rs), a quartic in 16 states (about 270 000) ran past 5 minutes.
pub const MAX_PHI_WORK: usize = 50_000;
/// Largest work of the Monte Carlo detection study, `runs x (2 + attacks) x t_end / dt x n^2`
/// (it runs when the design has sensor noise). The shipped noisy design's is 100 x 5 x 60 000 x
/// 49 = 1.5e9, and its `simulate` takes 24 s on this 2-core machine, so a study at the limit
/// takes about 3 minutes (less at large n, where a step costs less than `n^2` suggests).
pub const MAX_MONTE_CARLO_WORK: f64 = 1e10;
/// Largest supported number of mask states `nxi`. Chaotic masks have 3 to 6 states; the
/// attractor stage integrates the mask and its tangent dynamics with a dense `Phi`, and the
/// Lipschitz bound's branch and bound splits a box of `nxi` dimensions, so a 198-state mask ran
/// past 10 minutes in `synth` alone.
pub const MAX_MASK_STATES: usize = 16;
/// Largest number of fixed simulation steps `t_end / dt` accepted.
pub const MAX_SIM_STEPS: f64 = 2e7;
/// Largest attractor integration span `trajectories x transient + horizon` (s).
pub const MAX_ATTRACTOR_SPAN: f64 = 1e6;
/// Largest number of independent trajectories of the box estimate (`attractor.trajectories`).
pub const MAX_BOX_TRAJECTORIES: usize = 256;
/// Largest number of integrator steps the attractor stage may need at its longest allowed step
/// `max(horizon / 100, 1e-6)` s, i.e. the largest accepted `(transient + horizon) / h_max`.
pub const MAX_ATTRACTOR_STEPS: f64 = 2e7;
/// Largest replay recording, in stored values `ceil(duration / dt) * ny` per loop (two loops are
/// recorded, 8 bytes per value: 64 MB per simulation run at the limit).
pub const MAX_REPLAY_VALUES: f64 = 4e6;
/// Deepest accepted nesting of tables, arrays and dotted keys in a design file (a value at
/// `plant.A[i][j]` is at depth 4). Checked before the TOML parser runs, so that a small file of
/// deeply nested inline tables cannot overflow the stack.
pub const MAX_NESTING: usize = 32;
/// Longest accepted mask state name, in bytes.
pub const MAX_NAME_LENGTH: usize = 64;

const ROOT_KEYS: &[&str] = &[
    "name",
    "description",
    "plant",
    "mask",
    "attractor",
    "scaling",
    "lmi",
    "observer",
    "eavesdropper",
    "simulation",
    "attack",
    "check",
    "key",
    "protocol",
];

/// Largest design file read, in bytes (1 MiB). The largest design within every other limit
/// that the toolkit runs in bounded time is far smaller (a 200-state design with dense
/// matrices is about 0.4 MB), so a larger file is refused before it is read.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Reads, parses and validates the design file at `path`.
///
/// Only a regular file of at most [`MAX_FILE_BYTES`] bytes is read: anything else (a FIFO, a
/// device such as `/dev/zero`, a directory, a larger file) is refused with
/// [`DesignError::Refused`] before any of it is read, so a path never blocks the loader or
/// exhausts its memory. The file is opened without blocking and checked again once open, so
/// swapping the path for a FIFO between the two checks cannot block it either, and it is read
/// through a cap, so a file that grows meanwhile is refused too.
pub fn load(path: &Path) -> Result<Design, DesignError> {
    let bytes = read_capped(path)?;
    parse_design(&bytes, path)
}

/// The contents of the regular file at `path`, refused when not regular or above the cap.
fn read_capped(path: &Path) -> Result<Vec<u8>, DesignError> {
    let refuse = |reason: String| DesignError::Refused { file: path.to_path_buf(), reason };
    read_regular(path, MAX_FILE_BYTES).map_err(|e| match e {
        Unread::Io(cause) => DesignError::Io { file: path.to_path_buf(), cause },
        Unread::NotRegular(kind) => {
            refuse(format!("not a regular file ({kind}); a design file is read only from a regular file"))
        }
        Unread::TooLarge(len) => refuse(too_large(len)),
    })
}

/// The reason a file of `len` bytes (`None`: more than the cap, found while reading) is refused.
fn too_large(len: Option<u64>) -> String {
    let size = len.map_or_else(|| "it grew past that while being read".to_string(), |l| format!("{l} bytes"));
    format!("the file is larger than the supported maximum of {MAX_FILE_BYTES} bytes (1 MiB): {size}")
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let col = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
    (line, col)
}

/// Parses and validates design-file contents; `path` is used in messages and as the source.
pub fn parse_design(bytes: &[u8], path: &Path) -> Result<Design, DesignError> {
    let sha256 = format!("{:x}", Sha256::digest(bytes));
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let ok = std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or("");
        let (line, column) = line_col(ok, ok.len());
        DesignError::Syntax {
            file: path.to_path_buf(),
            line: Some(line),
            column: Some(column),
            message: format!("not valid UTF-8 at line {line}, column {column}"),
        }
    })?;
    if let Some(offset) = super::nesting::nesting_exceeded(text, MAX_NESTING) {
        let (line, column) = line_col(text, offset);
        return Err(DesignError::Syntax {
            file: path.to_path_buf(),
            line: Some(line),
            column: Some(column),
            message: format!(
                "nesting of tables, arrays and dotted keys deeper than {MAX_NESTING} levels at line {line}, column {column}"
            ),
        });
    }
    let root: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unzip();
        let msg = e.message().trim().to_string();
        let message = match (line, column) {
            (Some(l), Some(c)) => format!("malformed TOML at line {l}, column {c}: {msg}"),
            _ => format!("malformed TOML: {msg}"),
        };
        DesignError::Syntax { file: path.to_path_buf(), line, column, message }
    })?;
    let data = DataFiles::default();
    let t = Table::root(path, &root, &data);
    let mut design = build(&t, Source { path: path.to_path_buf(), sha256, data_files: Vec::new() })?;
    t.finish(ROOT_KEYS)?;
    design.source.data_files = data.take();
    Ok(design)
}

/// Whether `s` is a design name: 1 to [`MAX_NAME_LENGTH`] bytes of `[A-Za-z0-9._-]`, not only
/// dots. A name becomes a file name and appears in every output, so it is an identifier, never
/// free text.
pub fn is_design_name(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= MAX_NAME_LENGTH
        && s.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
        && !s.bytes().all(|b| b == b'.')
}

fn build(t: &Table<'_>, source: Source) -> Result<Design, DesignError> {
    let name = t.req("name", "the design's name")?.as_str()?.to_string();
    if !is_design_name(&name) {
        return Err(t.err(
            "name",
            format!(
                "'{}' is not a design name: 1 to {MAX_NAME_LENGTH} characters from A-Z a-z 0-9 . _ -, not only dots (the name becomes a file name and appears in every output)",
                shown(&name, 40)
            ),
        ));
    }
    let description = match t.get("description") {
        Some(i) => i.as_str()?.to_string(),
        None => String::new(),
    };
    let plant_t = t.table("plant")?.ok_or_else(|| t.err("plant", "missing (required: the plant's A, C)"))?;
    let plant = plant(&plant_t)?;
    let mask_t = t.table("mask")?.ok_or_else(|| t.err("mask", "missing (required: the chaotic mask)"))?;
    let mask = mask(&mask_t, plant.nx(), plant.ny())?;
    let n = mask.nxi() + plant.nx();

    let attractor = match t.table("attractor")? {
        Some(a) => attractor(&a)?,
        None => AttractorSettings::default(),
    };
    let scaling = match t.table("scaling")? {
        Some(s) => scaling(&s, &mask)?,
        None => ScalingSpec::None,
    };
    let lmi = match t.table("lmi")? {
        Some(l) => lmi(&l)?,
        None => LmiSettings::default(),
    };
    let observer_gain = match t.table("observer")? {
        Some(o) => {
            let l = o.req("L", "the extended gain to verify")?;
            let m = l.as_matrix_dims(n, plant.ny(), "nxi + nx x ny")?;
            o.finish(&["L"])?;
            Some(mat_from_rows(&m))
        }
        None => None,
    };
    let eavesdropper_gain = match t.table("eavesdropper")? {
        Some(e) => {
            let l = e.req("L", "the unprotected estimator's gain")?;
            let m = l.as_matrix_dims(plant.nx(), plant.ny(), "nx x ny")?;
            e.finish(&["L"])?;
            Some(mat_from_rows(&m))
        }
        None => None,
    };
    let simulation = match t.table("simulation")? {
        Some(s) => simulation(&s)?,
        None => SimulationSettings::default(),
    };
    let attacks = match t.get("attack") {
        Some(a) => attacks(&a, &plant, &simulation)?,
        None => Vec::new(),
    };
    monte_carlo_work(&source.path, &simulation, plant.nx() + mask.nxi(), attacks.len())?;
    let check = match t.table("check")? {
        Some(c) => check(&c)?,
        None => CheckSpec::default(),
    };
    let key = match t.table("key")? {
        Some(k) => super::key::key(&k, simulation.t_end, &mask)?,
        None => crate::key::settings::KeySettings::default(),
    };
    // A map mask (`[mask] map`) runs only as the digital protocol, in its own coordinates.
    let map_mask = mask_t.get("map").is_some();
    let protocol = match t.table("protocol")? {
        Some(p) => {
            super::protocol::protocol(&p, (plant.a.as_ref(), plant.b.as_ref()), map_mask, !mask.phi.is_polynomial())?
        }
        None => super::Protocol::Continuous,
    };
    if map_mask {
        if protocol.digital().is_none() {
            return Err(mask_t.err(
                "map",
                "a discrete map needs the digital protocol: [protocol] kind = \"digital\" with its sample_time",
            ));
        }
        if scaling != ScalingSpec::None {
            return Err(t.err(
                "scaling",
                "a map mask (mask.map) is designed in its own coordinates: [scaling] is not supported for it",
            ));
        }
    }
    Ok(Design {
        name,
        description,
        source,
        plant,
        mask,
        attractor,
        scaling,
        lmi,
        observer_gain,
        eavesdropper_gain,
        simulation,
        attacks,
        key,
        check,
        protocol,
    })
}

fn plant(t: &Table<'_>) -> Result<Plant, DesignError> {
    let a_item = t.req("A", "the state matrix, nx x nx")?;
    let a = a_item.as_matrix()?;
    let nx = a.len();
    if a[0].len() != nx {
        return Err(a_item.matrix_err(format!("expected a square matrix (nx x nx), found {} x {}", nx, a[0].len())));
    }
    // C and B are read once (a data file is read and recorded once), then their shape checked.
    let c_item = t.req("C", "the output matrix, ny x nx")?;
    let c = c_item.as_matrix()?;
    c_item.check_dims(&c, c.len(), nx, "ny x nx")?;
    let b = match t.get("B") {
        Some(i) => {
            let m = i.as_matrix()?;
            i.check_dims(&m, nx, m[0].len(), "nx x nu")?;
            mat_from_rows(&m)
        }
        None => faer::Mat::zeros(nx, 0),
    };
    let nu = b.ncols();
    let k = match t.get("K") {
        Some(i) if nu == 0 => {
            return Err(i.err("a feedback gain needs plant.B (the plant has no input)"));
        }
        Some(i) => mat_from_rows(&i.as_matrix_dims(nu, nx, "nu x nx")?),
        None => faer::Mat::zeros(nu, nx),
    };
    let x0 = match t.get("x0") {
        Some(i) => i.as_vector_len(nx, "nx")?,
        None => vec![0.0; nx],
    };
    t.finish(&["A", "B", "C", "K", "x0"])?;
    Ok(Plant { a: mat_from_rows(&a), b, c: mat_from_rows(&c), k, x0 })
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn mask(t: &Table<'_>, nx: usize, ny: usize) -> Result<Mask, DesignError> {
    let states_item = t.req("states", "the mask's state names, e.g. [\"xi1\", \"xi2\", \"xi3\"]")?;
    let states = states_item.as_string_array()?;
    if states.is_empty() {
        return Err(states_item.err("empty array: the mask needs at least one state"));
    }
    if states.len() > MAX_MASK_STATES {
        return Err(
            states_item.err(format!("{} mask states exceed the supported maximum of {MAX_MASK_STATES}", states.len()))
        );
    }
    // Checked before the phi expressions are parsed, so no work is spent on a design that
    // cannot be used.
    if states.len() + nx > MAX_STATES {
        return Err(states_item.err(format!(
            "nxi + nx = {} + {nx} = {} exceeds the supported maximum of {MAX_STATES}",
            states.len(),
            states.len() + nx
        )));
    }
    for (i, s) in states.iter().enumerate() {
        if !is_identifier(s) {
            return Err(states_item.err_at(
                i,
                format!("'{}' is not a name (letters, digits, '_', not starting with a digit)", shown(s, 40)),
            ));
        }
        if s.len() > MAX_NAME_LENGTH {
            return Err(
                states_item.err_at(i, format!("'{}' is longer than {MAX_NAME_LENGTH} characters", shown(s, 40)))
            );
        }
        if let Some(j) = states[..i].iter().position(|p| p == s) {
            return Err(states_item.err_at(i, format!("duplicate state name '{s}' (also entry {})", j + 1)));
        }
        // The extended state is (xi, x) with the plant's states named x1 .. xnx.
        if let Some(k) = s.strip_prefix('x').and_then(|k| k.parse::<usize>().ok()).filter(|k| (1..=nx).contains(k))
            && s == &format!("x{k}")
        {
            return Err(states_item.err_at(
                i,
                format!(
                    "'{s}' is the name of plant state {k} (the plant's states are x1 .. x{nx}); rename the mask state"
                ),
            ));
        }
    }
    let nxi = states.len();
    // A flow (Phi and phi) or a discrete map (map), never both.
    let (phi_lin, phi, phi_source) = match t.get("map") {
        Some(map_item) => {
            if let Some(k) = ["Phi", "phi"].into_iter().find(|k| t.get(k).is_some()) {
                return Err(t.err(
                    k,
                    "a mask is either a flow (Phi and phi) or a discrete map (map), not both; this one has map",
                ));
            }
            let (map, source) = expressions(&map_item, &states)?;
            let split = poly::map::split_map(&map);
            let a = (0..nxi).map(|i| (0..nxi).map(|j| split.a[(i, j)]).collect()).collect();
            (a, split.phi, source)
        }
        None => {
            let phi_lin = t.req("Phi", "the linear part, nxi x nxi (or map, for a discrete map)")?.as_matrix_dims(
                nxi,
                nxi,
                "nxi x nxi",
            )?;
            let phi_item = t.req("phi", "one expression per state")?;
            let (phi, source) = expressions(&phi_item, &states)?;
            (phi_lin, phi, source)
        }
    };
    let lambda = t.req("Lambda", "the mask's output matrix, ny x nxi")?.as_matrix_dims(ny, nxi, "ny x nxi")?;
    let xi0 = t.req("xi0", "the mask's initial state")?.as_vector_len(nxi, "nxi")?;
    let saturate = match t.get("saturate") {
        Some(i) => i.as_bool()?,
        None => false,
    };
    t.finish(&["states", "Phi", "phi", "map", "Lambda", "xi0", "saturate"])?;
    Ok(Mask {
        states,
        phi_linear: mat_from_rows(&phi_lin),
        phi,
        phi_source,
        lambda: mat_from_rows(&lambda),
        xi0,
        saturate,
    })
}

/// One polynomial expression per state (`phi` or `map`), parsed, with the sources as written.
fn expressions(item: &Item<'_>, states: &[String]) -> Result<(PolyMap, Vec<String>), DesignError> {
    let source = item.as_string_array()?;
    if source.len() != states.len() {
        return Err(item.err(format!("expected {} expressions (one per state), found {}", states.len(), source.len())));
    }
    let parsed = source
        .iter()
        .enumerate()
        .map(|(i, src)| {
            poly::parse_elementary(src, states).map_err(|e| item.err_at(i, format!("in \"{}\": {e}", shown(src, 80))))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (components, elementary): (Vec<Polynomial>, Vec<Vec<poly::Expr>>) = parsed.into_iter().unzip();
    let phi = PolyMap::with_elementary(components, elementary);
    let work = phi_work(&phi);
    if work > MAX_PHI_WORK {
        return Err(item.err(format!(
            "the expressions and their derivatives have {work} terms in all, more than the supported maximum of {MAX_PHI_WORK} (every integrator step of the attractor stage evaluates them)"
        )));
    }
    Ok((phi, source))
}

/// The terms of `phi` and of its Jacobian, counted from the expanded expressions: each term
/// is evaluated once for `phi` and once per variable it involves for the Jacobian; an
/// elementary term counts its length as parsed, once per variable it involves.
fn phi_work(phi: &PolyMap) -> usize {
    let n = phi.dim();
    let poly: usize =
        phi.components().iter().flat_map(|c| c.terms()).map(|m| 1 + m.powers.iter().filter(|&&p| p > 0).count()).sum();
    let elementary: usize = phi
        .elementary()
        .iter()
        .flatten()
        .map(|e| e.display(&vec![String::new(); n]).to_string().len() * (1 + e.variables_used(n).len()))
        .sum();
    poly + elementary
}

fn attractor(t: &Table<'_>) -> Result<AttractorSettings, DesignError> {
    let d = AttractorSettings::default();
    let s = AttractorSettings {
        transient: t.num_or("transient", Num::NonNegative, d.transient)?,
        horizon: t.num_or("horizon", Num::Positive, d.horizon)?,
        margin: t.get("margin").map(|i| i.as_num(Num::NonNegative)).transpose()?,
        trajectories: match t.get("trajectories") {
            Some(i) => i.as_usize()?,
            None => d.trajectories,
        },
        exceedance: t.num_or("exceedance", Num::Positive, d.exceedance)?,
        rtol: t.num_or("rtol", Num::Positive, d.rtol)?,
        atol: t.num_or("atol", Num::Positive, d.atol)?,
        divergence_bound: t.num_or("divergence_bound", Num::Positive, d.divergence_bound)?,
        ..d
    };
    if !(1..=MAX_BOX_TRAJECTORIES).contains(&s.trajectories) {
        return Err(t.err("trajectories", format!("{} is outside 1 to {MAX_BOX_TRAJECTORIES}", s.trajectories)));
    }
    if !(1e-3..0.5).contains(&s.exceedance) {
        return Err(t.err(
            "exceedance",
            format!(
                "{} is outside [1e-3, 0.5): a probability (1e-3 = one coordinate in a thousand exceeds the estimate); a smaller one needs more simulation than a command should spend, and [mask] saturate = true gives a certified box instead",
                Number::of(s.exceedance)
            ),
        ));
    }
    let span = s.total_span();
    if span > MAX_ATTRACTOR_SPAN {
        return Err(t.err(
            "horizon",
            format!(
                "trajectories x transient + horizon = {span} s exceeds the supported maximum of {MAX_ATTRACTOR_SPAN} s",
                span = Number::of(span),
                MAX_ATTRACTOR_SPAN = Number::of(MAX_ATTRACTOR_SPAN)
            ),
        ));
    }
    // The integrator's step is capped at AttractorSettings::max_step (attractor/settings.rs), so this many
    // steps are needed at the very least, whatever the tolerances.
    let h_max = s.max_step();
    if span / h_max > MAX_ATTRACTOR_STEPS {
        return Err(t.err("horizon", format!(
            "trajectories x transient + horizon = {span} s needs at least {:.3e} steps of at most {h_max:e} s (horizon / 100), more than the supported maximum of {MAX_ATTRACTOR_STEPS:.0e}; lengthen the horizon or shorten the transient",
            span / h_max, span = Number::of(span)
        )));
    }
    if s.rtol < 1e-14 || s.atol < 1e-14 {
        let key = if s.rtol < 1e-14 { "rtol" } else { "atol" };
        return Err(t.err(key, "below 1e-14: unreachable in double precision"));
    }
    if let Some(m) = s.margin.filter(|&m| m > 10.0) {
        return Err(t.err(
            "margin",
            format!(
                "{m} means inflating the box {}-fold; margin is relative (0.05 = 5 %)",
                Number::of(1.0 + m),
                m = Number::of(m)
            ),
        ));
    }
    t.finish(&["transient", "horizon", "margin", "trajectories", "exceedance", "rtol", "atol", "divergence_bound"])?;
    Ok(s)
}

fn coordinate(item: &Item<'_>, nxi: usize) -> Result<usize, DesignError> {
    let c = item.as_usize()?;
    if c == 0 || c > nxi {
        return Err(item.err(format!("must be a mask state index between 1 and {nxi}, found {c}")));
    }
    Ok(c - 1)
}

const BETA_LIMIT: f64 = 1e8;

fn scaling(t: &Table<'_>, mask: &Mask) -> Result<ScalingSpec, DesignError> {
    let nxi = mask.nxi();
    let given: Vec<&str> = ["S", "beta", "search"].into_iter().filter(|k| t.has(k)).collect();
    if given.len() > 1 {
        return Err(t.err(given[1], format!("give only one of S, beta or search (found {})", given.join(" and "))));
    }
    let mode = match t.get("mode") {
        Some(i) => match i.as_str()? {
            "mask" => Some(ScalingMode::Mask),
            "coordinates" => Some(ScalingMode::Coordinates),
            other => {
                return Err(i.err(format!("expected \"mask\" or \"coordinates\", found \"{}\"", shown(other, 40))));
            }
        },
        None => None,
    };
    let need_mode = || {
        mode.ok_or_else(|| {
            t.err("mode", "required with a scaling: \"mask\" (Lambda kept, the scaled system is a new mask) or \"coordinates\" (Lambda S^-1, the transmitted signal is unchanged)")
        })
    };
    let spec = if let Some(i) = t.get("S") {
        let s = i.as_vector_len(nxi, "nxi")?;
        if let Some(k) = s.iter().position(|&v| v <= 0.0) {
            return Err(i.err_at(k, format!("scaling entries must be positive, found {}", Number::of(s[k]))));
        }
        if let Some(k) = s.iter().position(|&v| !(1.0 / BETA_LIMIT..=BETA_LIMIT).contains(&v)) {
            return Err(i.err_at(k, format!("{} is outside the supported range [1e-8, 1e8]", Number::of(s[k]))));
        }
        ScalingSpec::Fixed { s, mode: need_mode()? }
    } else if let Some(i) = t.get("beta") {
        let beta = i.as_positive()?;
        if !(1.0 / BETA_LIMIT..=BETA_LIMIT).contains(&beta) {
            return Err(i.err(format!("{beta} is outside the supported range [1e-8, 1e8]", beta = Number::of(beta))));
        }
        let c = t.req("coordinate", "the mask state (1-based) divided by beta")?;
        ScalingSpec::Beta { coordinate: coordinate(&c, nxi)?, beta, mode: need_mode()? }
    } else if let Some(i) = t.get("search") {
        ScalingSpec::Search(search(&i.as_table()?, nxi, need_mode()?)?)
    } else {
        if let Some(i) = t.get("coordinate") {
            return Err(i.err("coordinate needs beta (or use search = { coordinate, beta_min, beta_max })"));
        }
        ScalingSpec::None
    };
    if let (ScalingSpec::Fixed { .. } | ScalingSpec::Search { .. }, Some(i)) = (&spec, t.get("coordinate")) {
        return Err(i.err("coordinate belongs with beta (for search it goes inside search = { .. })"));
    }
    t.finish(&["S", "beta", "coordinate", "search", "mode"])?;
    Ok(spec)
}

/// Default of `[scaling] search.target_margin` (docs/method.md §4.1).
pub const DEFAULT_TARGET_MARGIN: f64 = 2.0;
/// Default of `[scaling] search.sweeps`.
pub const DEFAULT_SWEEPS: usize = 3;
/// The largest `[scaling] search.sweeps`.
pub const MAX_SWEEPS: usize = 10;

/// `[scaling] search = { .. }`.
fn search(s: &Table<'_>, nxi: usize, mode: ScalingMode) -> Result<SearchSpec, DesignError> {
    let c = s.req("coordinate", "the mask state (1-based) divided by beta, or \"all\" for the full diagonal")?;
    let all = matches!(c.as_str(), Ok("all"));
    let lo_item = s.req("beta_min", "the lower end of the beta search")?;
    let beta_min = lo_item.as_positive()?;
    let hi_item = s.req("beta_max", "the upper end of the beta search")?;
    let beta_max = hi_item.as_positive()?;
    if beta_min >= beta_max {
        return Err(hi_item.err(format!(
            "beta bounds out of order: beta_max = {beta_max} must exceed beta_min = {beta_min}",
            beta_max = Number::of(beta_max),
            beta_min = Number::of(beta_min)
        )));
    }
    if beta_min < 1.0 / BETA_LIMIT || beta_max > BETA_LIMIT {
        return Err(hi_item.err("beta bounds must lie in [1e-8, 1e8]"));
    }
    let points = s.count_or("points", 13, 3..=200)?;
    let coordinates = if all {
        let sweeps = s.count_or("sweeps", DEFAULT_SWEEPS, 1..=MAX_SWEEPS)?;
        SearchCoordinates::All { sweeps }
    } else {
        if let Some(i) = s.get("sweeps") {
            return Err(i.err("sweeps belongs with coordinate = \"all\" (the full-diagonal search)"));
        }
        let index = match c.as_str() {
            Ok(other) => {
                return Err(
                    c.err(format!("expected a mask state index (1-based) or \"all\", found \"{}\"", shown(other, 40)))
                );
            }
            Err(_) => coordinate(&c, nxi)?,
        };
        SearchCoordinates::One(index)
    };
    let objective = match s.get("objective") {
        None => None,
        Some(i) => match i.as_str()? {
            "margin" => Some(false),
            "gain" => Some(true),
            other => {
                return Err(i.err(format!("expected \"margin\" or \"gain\", found \"{}\"", shown(other, 40))));
            }
        },
    };
    let objective = match (objective, s.get("target_margin")) {
        (Some(true), t) => {
            let target_margin = match t {
                Some(i) => {
                    let v = i.as_positive()?;
                    if v < 1.0 {
                        return Err(i.err(format!(
                            "must be at least 1 (a margin below 1 is infeasible), found {v}",
                            v = Number::of(v)
                        )));
                    }
                    v
                }
                None => DEFAULT_TARGET_MARGIN,
            };
            SearchObjective::Gain { target_margin }
        }
        (_, Some(i)) => return Err(i.err("target_margin belongs with objective = \"gain\"")),
        (_, None) => SearchObjective::Margin,
    };
    s.finish(&["coordinate", "beta_min", "beta_max", "points", "sweeps", "objective", "target_margin"])?;
    Ok(SearchSpec { coordinates, beta_min, beta_max, points, objective, mode })
}

fn lmi(t: &Table<'_>) -> Result<LmiSettings, DesignError> {
    let d = LmiSettings::default();
    let eps = t.num_or("eps", Num::Positive, d.eps)?;
    if eps > 1.0 {
        return Err(t.err(
            "eps",
            format!("{eps} is larger than 1; eps is a small strictness margin (default 1e-6)", eps = Number::of(eps)),
        ));
    }
    let form = match t.get("form") {
        Some(i) => match i.as_str()? {
            "paper" => LmiForm::Paper,
            "structured" => LmiForm::Structured,
            other => {
                return Err(i.err(format!("expected \"paper\" or \"structured\", found \"{}\"", shown(other, 40))));
            }
        },
        None => d.form,
    };
    let objective = match t.get("objective") {
        Some(i) => match i.as_str()? {
            "feasibility" => Objective::Feasibility,
            "min-gain" => Objective::MinGain,
            other => {
                return Err(i.err(format!("expected \"feasibility\" or \"min-gain\", found \"{}\"", shown(other, 40))));
            }
        },
        None => d.objective,
    };
    let decay_rate = t.num_or("decay_rate", Num::NonNegative, d.decay_rate)?;
    t.finish(&["eps", "form", "objective", "decay_rate"])?;
    Ok(LmiSettings { eps, form, objective, decay_rate, ..d })
}

/// Refuses a Monte Carlo detection study (run when `noise_std > 0`) above
/// [`MAX_MONTE_CARLO_WORK`]: `runs x (2 + attacks)` runs of `t_end / dt` steps of an
/// `n`-state loop, each step costing about `n^2`.
fn monte_carlo_work(file: &Path, s: &SimulationSettings, n: usize, attacks: usize) -> Result<(), DesignError> {
    if s.noise_std == 0.0 {
        return Ok(());
    }
    let runs = s.runs * (2 + attacks);
    let work = runs as f64 * (s.t_end / s.dt).ceil() * (n * n) as f64;
    if work > MAX_MONTE_CARLO_WORK {
        return Err(DesignError::invalid(
            file,
            "simulation.runs",
            format!(
                "the detection study's work, {runs} runs (runs x (2 + {attacks} attacks)) x t_end / dt = {:.0} steps x n^2 = {} = {work:.3e}, exceeds the supported maximum of {MAX_MONTE_CARLO_WORK:.0e}; lower runs or t_end, or raise dt",
                Number::of((s.t_end / s.dt).ceil()),
                n * n
            ),
        ));
    }
    Ok(())
}

fn simulation(t: &Table<'_>) -> Result<SimulationSettings, DesignError> {
    let d = SimulationSettings::default();
    let t_end = t.num_or("t_end", Num::Positive, d.t_end)?;
    let dt = t.num_or("dt", Num::Positive, d.dt)?;
    if dt > t_end {
        return Err(t.err(
            "dt",
            format!("dt = {dt} s is larger than t_end = {t_end} s", dt = Number::of(dt), t_end = Number::of(t_end)),
        ));
    }
    if t_end / dt > MAX_SIM_STEPS {
        return Err(t.err(
            "dt",
            format!("t_end / dt = {:.3e} steps exceeds the supported maximum of {MAX_SIM_STEPS:.0e}", t_end / dt),
        ));
    }
    let noise_std = t.num_or("noise_std", Num::NonNegative, d.noise_std)?;
    let seed = match t.get("seed") {
        Some(i) => i.as_usize()? as u64,
        None => d.seed,
    };
    let runs = t.count_or("runs", d.runs, 10..=100_000)?;
    let false_alarm = t.num_or("false_alarm", Num::Positive, d.false_alarm)?;
    if false_alarm >= 0.5 {
        return Err(t.err(
            "false_alarm",
            format!("{false_alarm} is not a small probability (use e.g. 0.01)", false_alarm = Number::of(false_alarm)),
        ));
    }
    let threshold = t.num_or("threshold", Num::Positive, d.threshold)?;
    let receiver = match t.get("receiver") {
        Some(i) => match i.as_str()? {
            "exact" => Receiver::Exact,
            "hold" => Receiver::Hold,
            other => {
                return Err(i.err(format!("expected \"exact\" or \"hold\", found \"{}\"", shown(other, 40))));
            }
        },
        None => d.receiver,
    };
    t.finish(&["t_end", "dt", "receiver", "noise_std", "seed", "runs", "false_alarm", "threshold"])?;
    Ok(SimulationSettings { t_end, dt, receiver, noise_std, seed, runs, false_alarm, threshold, ..d })
}

fn attacks(item: &Item<'_>, plant: &Plant, sim: &SimulationSettings) -> Result<Vec<Attack>, DesignError> {
    let mut out = Vec::new();
    for a in item.as_table_array()? {
        let kind_item = a.req("kind", "\"eavesdrop\", \"replay\" or \"fdi\"")?;
        let kind = kind_item.as_str()?;
        let start_in_run = |a: &Table<'_>, default: f64| -> Result<f64, DesignError> {
            let start = a.num_or("start", Num::NonNegative, default)?;
            if start >= sim.t_end {
                return Err(a.err(
                    "start",
                    format!(
                        "{start} s is not before the end of the run (simulation.t_end = {} s)",
                        Number::of(sim.t_end),
                        start = Number::of(start)
                    ),
                ));
            }
            Ok(start)
        };
        let attack = match kind {
            "eavesdrop" => {
                a.finish(&["kind"])?;
                Attack::Eavesdrop
            }
            "replay" => {
                let start = start_in_run(&a, 40.0)?;
                let duration = a.num_or("duration", Num::Positive, 10.0)?;
                if duration > start {
                    return Err(a.err("duration", format!("the recording [start - duration, start) would begin before t = 0 (start = {start} s, duration = {duration} s)", start = Number::of(start), duration = Number::of(duration))));
                }
                let values = (duration / sim.dt).ceil() * plant.ny() as f64;
                if values > MAX_REPLAY_VALUES {
                    return Err(a.err("duration", format!(
                        "recording {duration} s at dt = {} s of {} outputs means {values:.3e} stored values, more than the supported maximum of {MAX_REPLAY_VALUES:.0e}",
                        Number::of(sim.dt),
                        plant.ny(), duration = Number::of(duration)
                    )));
                }
                let input = match a.get("input") {
                    Some(i) if plant.nu() == 0 => {
                        return Err(i.err("the plant has no input (plant.B is absent)"));
                    }
                    Some(i) => i.as_vector_len(plant.nu(), "nu")?,
                    None => {
                        let mut v = vec![0.0; plant.nu()];
                        if let Some(first) = v.first_mut() {
                            *first = 1.0;
                        }
                        v
                    }
                };
                a.finish(&["kind", "start", "duration", "input"])?;
                Attack::Replay { start, duration, input }
            }
            "fdi" => {
                let start = start_in_run(&a, 30.0)?;
                let duration = a.get("duration").map(|i| i.as_positive()).transpose()?;
                let m = a.req("M", "the stealth bound on ||phi_a||")?.as_positive()?;
                let direction = match a.get("direction") {
                    Some(i) => {
                        let d = i.as_vector_len(plant.ny(), "ny")?;
                        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                        if norm == 0.0 {
                            return Err(i.err("the direction must not be zero"));
                        }
                        d.iter().map(|v| v / norm).collect()
                    }
                    None => vec![1.0 / (plant.ny() as f64).sqrt(); plant.ny()],
                };
                let signal = match a.get("signal") {
                    Some(i) => match i.as_str()? {
                        "sine" => FdiSignal::Sine { omega: a.num_or("omega", Num::Positive, 0.5)? },
                        "constant" => FdiSignal::Constant,
                        other => {
                            return Err(
                                i.err(format!("expected \"sine\" or \"constant\", found \"{}\"", shown(other, 40)))
                            );
                        }
                    },
                    None => FdiSignal::Sine { omega: a.num_or("omega", Num::Positive, 0.5)? },
                };
                if matches!(signal, FdiSignal::Constant) && a.has("omega") {
                    return Err(a.err("omega", "a constant signal has no frequency"));
                }
                a.finish(&["kind", "start", "duration", "M", "direction", "signal", "omega"])?;
                Attack::Fdi { start, duration, m, direction, signal }
            }
            other => {
                return Err(kind_item
                    .err(format!("expected \"eavesdrop\", \"replay\" or \"fdi\", found \"{}\"", shown(other, 40))));
            }
        };
        out.push(attack);
    }
    Ok(out)
}

fn check(t: &Table<'_>) -> Result<CheckSpec, DesignError> {
    let d = CheckSpec::default();
    let min_margin = t.get("min_margin").map(|i| i.as_positive()).transpose()?;
    let max_gain_norm = t.get("max_gain_norm").map(|i| i.as_positive()).transpose()?;
    let require_verified = match t.get("require_verified") {
        Some(i) => i.as_bool()?,
        None => d.require_verified,
    };
    let expect = match t.get("expect") {
        Some(i) => match i.as_str()? {
            "feasible" => Expectation::Feasible,
            "infeasible" => Expectation::Infeasible,
            other => {
                return Err(i.err(format!("expected \"feasible\" or \"infeasible\", found \"{}\"", shown(other, 40))));
            }
        },
        None => d.expect,
    };
    let simulate = match t.get("simulate") {
        Some(i) => i.as_bool()?,
        None => d.simulate,
    };
    let max_cond_p = t.get("max_cond_p").map(|i| i.as_positive()).transpose()?;
    let max_pole_step = t.get("max_pole_step").map(|i| i.as_positive()).transpose()?;
    let beta_inside_range = match t.get("beta_inside_range") {
        Some(i) => i.as_bool()?,
        None => false,
    };
    let max_key_tolerance = t.get("max_key_tolerance").map(|i| i.as_positive()).transpose()?;
    let min_h_max = t.get("min_h_max").map(|i| i.as_positive()).transpose()?;
    let recovery_fails = match t.get("recovery_fails") {
        Some(i) => i.as_bool()?,
        None => false,
    };
    t.finish(&[
        "min_margin",
        "max_gain_norm",
        "max_cond_p",
        "max_pole_step",
        "beta_inside_range",
        "require_verified",
        "expect",
        "simulate",
        "max_key_tolerance",
        "recovery_fails",
        "min_h_max",
    ])?;
    Ok(CheckSpec {
        min_margin,
        max_gain_norm,
        max_cond_p,
        max_pole_step,
        beta_inside_range,
        require_verified,
        expect,
        simulate,
        max_key_tolerance,
        min_h_max,
        recovery_fails,
        ..CheckSpec::default()
    })
}
