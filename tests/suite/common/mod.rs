//! Helpers shared by the integration tests (a test file that uses them says `mod common;`) and
//! by benches/scaling.rs and benches/limits.rs (`#[path = "../tests/suite/common/mod.rs"] mod common;`):
//!
//! - the reference design, designs/b747-rossler.toml: its text [`REFERENCE`], the loaded
//!   [`reference_design`] and its analysis unscaled and at beta = 100 ([`reference_coordinates`]),
//!   and its digital twin at a sample period ([`reference_digital`]);
//! - [`replace_once`] (and [`reference_with`]), the only way the tests edit design text: it
//!   panics when the pattern does not occur exactly once, so an edit can never silently leave
//!   the design unchanged;
//! - the seeded random-plant generator [`random_plant`] (one algorithm, parameterised by
//!   [`PlantSpec`]; each caller's spec is documented where it is built) and [`design_text`],
//!   which writes a design file around a plant with the paper's Rossler mask;
//! - [`props`]: the property-test configuration (fixed seed, `CHAOSMASK_PROPTEST_SEED`,
//!   `CHAOSMASK_PROPTEST_CASES`) and the checks shared by the property files.
//!
//! Nothing here may be test-only (`#[test]`, `#[cfg(test)]`): a bench compiles this file too.
//! Every item is `pub`, and a file that uses only some of them would warn about the rest, hence
//! the module-wide `dead_code` allowance.

#![allow(dead_code)]

pub mod props;

use chaosmask::analysis::{AnalysisSettings, CoordinateAnalysis, analyze};
use chaosmask::design::{Design, ScalingMode, load};
use chaosmask::scaling::Scaling;
use faer::Mat;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------
// The reference design.
// ---------------------------------------------------------------------------------------------

/// Where the reference design lives, relative to the package root (the working directory of
/// `cargo test` and `cargo bench`).
pub const REFERENCE_PATH: &str = "designs/b747-rossler.toml";

/// The text of the reference design.
pub const REFERENCE: &str = include_str!("../../../designs/b747-rossler.toml");

/// The reference design, loaded from [`REFERENCE_PATH`].
pub fn reference_design() -> Design {
    load(Path::new(REFERENCE_PATH)).unwrap_or_else(|e| panic!("the reference design does not load: {e}"))
}

/// The reference design analysed unscaled and with beta = 100 on xi3 in "mask" mode (computed
/// once per test binary).
pub fn reference_coordinates() -> &'static (CoordinateAnalysis, CoordinateAnalysis) {
    static CELL: OnceLock<(CoordinateAnalysis, CoordinateAnalysis)> = OnceLock::new();
    CELL.get_or_init(|| {
        let d = reference_design();
        let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
        let a = analyze(&d, Some(&sc), &AnalysisSettings::default()).unwrap();
        (a.unscaled.clone(), a.scaled.clone().expect("beta = 100 gives a scaled analysis"))
    })
}

/// `f` of the reference design and its digital context: the design's scaled coordinates
/// (beta = 100), default digital settings, no given gain.
pub fn with_twin_context<R>(f: impl FnOnce(&Design, &chaosmask::digital::Context<'_>) -> R) -> R {
    let d = reference_design();
    let (_, scaled) = reference_coordinates();
    let settings = chaosmask::digital::settings::DigitalSettings::default();
    let cx = chaosmask::digital::Context {
        plant: &d.plant,
        mask: &scaled.mask,
        sigma: &scaled.attractor.sigma,
        span: (d.attractor.transient, d.attractor.horizon),
        lmi: &d.lmi,
        settings: &settings,
        gain: None,
        // The reference mask is shown chaotic (its analysis says so; tests/evidence_gates.rs).
        chaotic: true,
    };
    f(&d, &cx)
}

/// The twin's protocol at period `h` (RK4 map).
pub fn twin_protocol(h: f64) -> chaosmask::design::DigitalProtocol {
    chaosmask::design::DigitalProtocol {
        sample_time: h,
        integrator: chaosmask::poly::map::Integrator::Rk4,
        spectral_radius: 1.0,
    }
}

/// The reference design's digital twin at period `h` (RK4 map, the design's scaled coordinates,
/// default digital settings), with the design.
pub fn reference_digital(h: f64) -> (Design, chaosmask::digital::DigitalDesign) {
    let r = with_twin_context(|_, cx| chaosmask::digital::digital_design(cx, &twin_protocol(h)))
        .unwrap_or_else(|e| panic!("the digital twin at h = {h}: {e}"));
    (reference_design(), r)
}

/// The text of the shipped digital twin, designs/b747-rossler-digital.toml.
pub const DIGITAL_TWIN: &str = include_str!("../../../designs/b747-rossler-digital.toml");

/// The digital twin at h = 1 ms with its mask written as a map by hand: one explicit Euler step
/// at 1 ms (at 10 ms Euler's orbit escapes) of the twin's scaled mask (`S = diag(1, 1, 1/100)`, so `S Phi S^-1` has -100 at (1, 3)
/// and 0.005 at (3, 2), and `phi_3 = -0.005 xi2^2`), expanded on paper:
/// `xi+ = xi + h (S Phi S^-1 xi + phi(xi))`. No `[scaling]` (the map is in those coordinates).
pub fn euler_map_twin() -> Design {
    let mask = "[mask]\nstates = [\"xi1\", \"xi2\", \"xi3\"]\nmap = [\"xi1 - 0.001*xi2 - 0.1*xi3\", \"0.001*xi1 + xi2\", \"0.9995*xi3 + 0.000005*xi2 - 0.000005*xi2^2\"]\nLambda = [[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]]\nxi0 = [0.1, 0.3, 0.0]\n\n";
    let start = DIGITAL_TWIN.find("[mask]").expect("a [mask] section");
    let end = DIGITAL_TWIN.find("[attractor]").expect("an [attractor] section");
    let text = format!("{}{mask}{}", &DIGITAL_TWIN[..start], &DIGITAL_TWIN[end..]);
    let text = replace_once(&text, "[scaling]\nbeta = 100.0\ncoordinate = 3\nmode = \"mask\"\n", "");
    let text = replace_once(&text, "integrator = \"rk4\"\n", "");
    let text = replace_once(&text, "sample_time = 0.01\n", "sample_time = 0.001\n");
    chaosmask::design::parse_design(text.as_bytes(), Path::new("euler-map-twin.toml"))
        .unwrap_or_else(|e| panic!("the Euler-map twin does not load: {e}"))
}

// ---------------------------------------------------------------------------------------------
// Editing design text.
// ---------------------------------------------------------------------------------------------

/// `text` with `from` replaced by `to`; panics unless `from` occurs exactly once (overlapping
/// occurrences count), so that an edit never silently does nothing or changes the wrong place.
#[track_caller]
pub fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert!(!from.is_empty(), "replace_once: the pattern is empty");
    let Some(first) = text.find(from) else {
        panic!("replace_once: {from:?} does not occur in the text, so the edit would change nothing");
    };
    let again = text[first..].char_indices().skip(1).any(|(i, _)| text[first + i..].starts_with(from));
    assert!(!again, "replace_once: {from:?} occurs more than once in the text, so the edit is ambiguous");
    format!("{}{to}{}", &text[..first], &text[first + from.len()..])
}

/// The reference design's `[key]` section with its `[key.recovery]` (from `[key]` to the line
/// before `[check]`).
pub fn reference_key_section() -> &'static str {
    let start = REFERENCE.find("\n[key]\n").expect("the reference design has a [key] section") + 1;
    let end = start + REFERENCE[start..].find("\n[check]\n").expect("[check] follows [key]") + 1;
    &REFERENCE[start..end]
}

/// The reference design with its `[key]` section replaced by `key` (which may be empty: no
/// study).
pub fn reference_with_key(key: &str) -> String {
    replace_once(REFERENCE, reference_key_section(), key)
}

/// The reference design with `from` (which must occur exactly once) replaced by `to`.
#[track_caller]
pub fn reference_with(from: &str, to: &str) -> String {
    replace_once(REFERENCE, from, to)
}

// ---------------------------------------------------------------------------------------------
// Seeded random plants.
// ---------------------------------------------------------------------------------------------

/// The shift `s` of `A = R / a_div - s I`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shift {
    /// A given shift (which the caller may have drawn itself).
    Fixed(f64),
    /// `base + U(0, spread)`, drawn after `R`.
    Uniform { base: f64, spread: f64 },
}

/// The input matrix `B`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    /// No input (`nu = 0`).
    None,
    /// One input on the first state: `B = e1` (no draw).
    First,
    /// `nu` inputs, `B_ij ~ U(-1, 1)`.
    Random(usize),
}

/// What [`random_plant`] draws. Every entry comes from one seeded ChaCha8 stream, in this order:
/// `R` (nx x nx, row by row), the shift (if [`Shift::Uniform`]), `B` (if [`Input::Random`], row by
/// row), `C` (ny x nx, row by row), `K` (nu x nx, row by row, if `k_div` is set); then
///
/// `A = R / a_div - shift I`, `C = C0 / c_div`, `K = K0 / k_div`, all entries of `R`, `B`, `C0`,
/// `K0` i.i.d. `U(-1, 1)`.
///
/// A draw is kept when `(A, C)` is observable (PBH: `sigma_min([lambda I - A; C]) > 1e-8 (1 +
/// ||A||_F)` at every eigenvalue of `A`) and, if `stable`, `A` is Hurwitz (and so is `A - B K`
/// with a `K`); otherwise the next draw from the same stream is tried.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSpec {
    pub nx: usize,
    pub ny: usize,
    pub a_div: f64,
    pub shift: Shift,
    pub b: Input,
    pub c_div: f64,
    /// Draw `K` (needs an input) with entries `U(-1, 1) / k_div`.
    pub k_div: Option<f64>,
    /// Require `A` (and `A - B K`) Hurwitz.
    pub stable: bool,
}

impl PlantSpec {
    /// `nx` states, 2 outputs (the Rossler mask's `Lambda` has two rows), no input, `A = R - I`,
    /// `C = C0`, stable.
    pub fn new(nx: usize) -> Self {
        PlantSpec {
            nx,
            ny: 2,
            a_div: 1.0,
            shift: Shift::Fixed(1.0),
            b: Input::None,
            c_div: 1.0,
            k_div: None,
            stable: true,
        }
    }

    /// The scaling study's plants (benches/scaling.rs, seed `seed ^ nx`): `A = R / sqrt(nx) -
    /// (1.6 + U(0, 0.2)) I` (the circular law puts `R / sqrt(nx)`'s spectrum within a radius
    /// of about `1 / sqrt 3`, so `A` is Hurwitz with room to spare at every size), one random
    /// input, `C` dense.
    pub fn scaling_study(nx: usize) -> Self {
        PlantSpec {
            a_div: (nx as f64).sqrt(),
            shift: Shift::Uniform { base: 1.6, spread: 0.2 },
            b: Input::Random(1),
            ..PlantSpec::new(nx)
        }
    }
}

/// A plant `x' = A x + B u`, `y = C x`, `u = -K xhat`, as rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    pub a: Vec<Vec<f64>>,
    pub b: Option<Vec<Vec<f64>>>,
    pub c: Vec<Vec<f64>>,
    pub k: Option<Vec<Vec<f64>>>,
}

/// `rows` as a faer matrix (`cols` columns, for an empty list of rows).
pub fn mat(rows: &[Vec<f64>], cols: usize) -> Mat<f64> {
    Mat::from_fn(rows.len(), cols, |i, j| rows[i][j])
}

impl Plant {
    pub fn nx(&self) -> usize {
        self.a.len()
    }

    pub fn a_mat(&self) -> Mat<f64> {
        mat(&self.a, self.nx())
    }

    pub fn c_mat(&self) -> Mat<f64> {
        mat(&self.c, self.nx())
    }

    /// `A - B K` (`A` without a `K`).
    pub fn closed_loop(&self) -> Mat<f64> {
        match (&self.b, &self.k) {
            (Some(b), Some(k)) => {
                let nu = b.first().map_or(0, Vec::len);
                &self.a_mat() - mat(b, nu) * mat(k, self.nx())
            }
            _ => self.a_mat(),
        }
    }
}

/// Largest real part of the eigenvalues of `m`.
pub fn spectral_abscissa(m: &Mat<f64>) -> f64 {
    m.eigenvalues().expect("eigenvalues of a random plant").iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
}

/// The PBH test of `(A, C)` at every eigenvalue of `A`, through the real embedding
/// `[[Re M, -Im M], [Im M, Re M]]` of `M = [lambda I - A; C]` (same singular values, each twice).
pub fn observable(a: &Mat<f64>, c: &Mat<f64>) -> bool {
    let (n, p) = (a.nrows(), c.nrows());
    let norm_a = a.norm_l2();
    let tol = 1e-8 * (1.0 + norm_a);
    a.eigenvalues().expect("eigenvalues of a random plant").iter().filter(|z| z.im >= 0.0).all(|z| {
        let re = |i: usize, j: usize| {
            if i >= n {
                c[(i - n, j)]
            } else if i == j {
                z.re - a[(i, j)]
            } else {
                -a[(i, j)]
            }
        };
        let im = |i: usize, j: usize| if i < n && i == j { z.im } else { 0.0 };
        let m = n + p;
        let e = Mat::from_fn(2 * m, 2 * n, |i, j| match (i < m, j < n) {
            (true, true) => re(i, j),
            (true, false) => -im(i, j - n),
            (false, true) => im(i - m, j),
            (false, false) => re(i - m, j - n),
        });
        let s = e.singular_values().expect("SVD of a PBH matrix");
        s.last().is_some_and(|&smin| smin > tol)
    })
}

/// Draws a plant as `spec` says (see [`PlantSpec`] for the algorithm and the acceptance test).
pub fn random_plant(rng: &mut ChaCha8Rng, spec: &PlantSpec) -> Plant {
    let (nx, ny) = (spec.nx, spec.ny);
    assert!(nx > 0 && ny > 0, "a plant needs states and outputs: {spec:?}");
    let nu = match spec.b {
        Input::None => 0,
        Input::First => 1,
        Input::Random(nu) => nu,
    };
    assert!(spec.k_div.is_none() || nu > 0, "K needs an input: {spec:?}");
    for _ in 0..1000 {
        let r: Vec<Vec<f64>> =
            (0..nx).map(|_| (0..nx).map(|_| rng.random_range(-1.0..1.0) / spec.a_div).collect()).collect();
        let shift = match spec.shift {
            Shift::Fixed(s) => s,
            Shift::Uniform { base, spread } => base + rng.random_range(0.0..spread),
        };
        let a: Vec<Vec<f64>> =
            (0..nx).map(|i| (0..nx).map(|j| r[i][j] - if i == j { shift } else { 0.0 }).collect()).collect();
        let b = match spec.b {
            Input::None => None,
            Input::First => Some((0..nx).map(|i| vec![if i == 0 { 1.0 } else { 0.0 }]).collect()),
            Input::Random(nu) => {
                Some((0..nx).map(|_| (0..nu).map(|_| rng.random_range(-1.0..1.0)).collect()).collect())
            }
        };
        let c: Vec<Vec<f64>> =
            (0..ny).map(|_| (0..nx).map(|_| rng.random_range(-1.0..1.0) / spec.c_div).collect()).collect();
        let k = spec
            .k_div
            .map(|div| (0..nu).map(|_| (0..nx).map(|_| rng.random_range(-1.0..1.0) / div).collect()).collect());
        let plant = Plant { a, b, c, k };
        let a_mat = plant.a_mat();
        let stable = !spec.stable || (spectral_abscissa(&a_mat) < 0.0 && spectral_abscissa(&plant.closed_loop()) < 0.0);
        if stable && observable(&a_mat, &plant.c_mat()) {
            return plant;
        }
    }
    panic!("no stable, observable plant in 1000 draws of {spec:?}");
}

/// The paper's Rossler prototype-4 mask (a = b = 0.5, `Lambda = [[1, 0, 0], [0, 2, 1]]`), as in
/// the reference design.
pub const ROSSLER_MASK: &str = r#"[mask]
states = ["xi1", "xi2", "xi3"]
Phi = [[0.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.5, -0.5]]
phi = ["0", "0", "-0.5*xi2^2"]
Lambda = [[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]]
xi0 = [0.1, 0.3, 0.0]
"#;

/// A matrix in TOML, every entry in the shortest exponent form that reads back exactly.
pub fn toml_matrix(rows: &[Vec<f64>]) -> String {
    let rows: Vec<String> = rows
        .iter()
        .map(|row| format!("[{}]", row.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(", ")))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// A design file: `name`, the plant, the [`ROSSLER_MASK`], with a `beta` the `[scaling]` block
/// `beta = .., coordinate = 3, mode = "mask"`, then `extra` verbatim (whole TOML tables).
pub fn design_text(name: &str, plant: &Plant, beta: Option<f64>, extra: &str) -> String {
    assert_eq!(plant.c.len(), 2, "the Rossler mask's Lambda has 2 rows, so the plant needs ny = 2");
    let mut s = format!("name = \"{name}\"\n[plant]\nA = {}\n", toml_matrix(&plant.a));
    if let Some(b) = &plant.b {
        s.push_str(&format!("B = {}\n", toml_matrix(b)));
    }
    s.push_str(&format!("C = {}\n", toml_matrix(&plant.c)));
    if let Some(k) = &plant.k {
        s.push_str(&format!("K = {}\n", toml_matrix(k)));
    }
    s.push_str(ROSSLER_MASK);
    if let Some(beta) = beta {
        s.push_str(&format!("[scaling]\nbeta = {beta}\ncoordinate = 3\nmode = \"mask\"\n"));
    }
    s.push_str(extra);
    s
}
