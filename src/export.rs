//! Stage 6: gain export. A verified gain is written with everything the embedded estimator and
//! a reviewer need: `Lbar`, `P`, the scaling, the box, `ell`, the model in the observer's
//! coordinates, the verification numbers, and the design's name and hash. Formats: JSON, TOML
//! and a C header (static const double arrays and the polynomial `phi` as a function).

use crate::design::{Design, LmiForm, Objective};
use crate::lmi::LmiStatus;
use crate::numerics::linalg::mat_to_rows;
use crate::record::SynthReport;
use crate::summary::ScalingSummary;
use crate::text::c_comment;
use serde::Serialize;
use std::fmt::Write as _;

/// Version of the gain-file layout.
pub const FORMAT_VERSION: u32 = 1;

/// Output formats of `synth -o`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainFormat {
    /// JSON.
    Json,
    /// TOML.
    Toml,
    /// A C header.
    CHeader,
}

impl GainFormat {
    /// The format implied by a file extension (`.json`, `.toml`, `.h`).
    pub fn from_extension(path: &std::path::Path) -> Option<Self> {
        match path.extension()?.to_str()? {
            "json" => Some(Self::Json),
            "toml" => Some(Self::Toml),
            "h" => Some(Self::CHeader),
            _ => None,
        }
    }
}

/// The observer model in its own (scaled) coordinates.
#[derive(Clone, Debug, Serialize)]
pub struct ObserverModel {
    /// Mask state names.
    pub states: Vec<String>,
    /// `Abar` (n x n).
    pub a_bar: Vec<Vec<f64>>,
    /// `Bbar` (n x nu).
    pub b_bar: Vec<Vec<f64>>,
    /// `Cbar` (ny x n).
    pub c_bar: Vec<Vec<f64>>,
    /// `phi` in these coordinates, one expression per mask state.
    pub phi: Vec<String>,
    /// Half-widths of the box the observer clips `xihat` to.
    pub sigma: Vec<f64>,
    /// The sensor's mask must evaluate `phi` at `sat(xi)` to the same box (`[mask] saturate`),
    /// which makes ell a global Lipschitz constant of what it transmits.
    pub saturated_mask: bool,
    /// That box in the sensor's own coordinates: `sigma` in "mask" mode (the sensor runs the
    /// scaled mask), `sigma_i / S_i` in "coordinates" mode (it runs the design's mask).
    pub sensor_sigma: Vec<f64>,
}

/// The independent verification, as numbers.
#[derive(Clone, Debug, Serialize)]
pub struct Verification {
    /// Largest eigenvalue of the assembled LMI (must be < 0).
    pub max_eig_lmi: f64,
    /// Smallest eigenvalue of P (must be > 0).
    pub min_eig_p: f64,
    /// Rounding allowance on the LMI eigenvalues.
    pub tol_lmi: f64,
    /// Rounding allowance on the eigenvalues of P.
    pub tol_p: f64,
    /// Whether the check passed.
    pub passed: bool,
}

/// The gain file.
#[derive(Clone, Debug, Serialize)]
pub struct GainFile {
    /// Layout version.
    pub format_version: u32,
    /// Toolkit version that wrote the file.
    pub chaosmask_version: String,
    /// Design name.
    pub design: String,
    /// SHA-256 of the design file.
    pub design_sha256: String,
    /// Verdict (only "feasible" gains are written).
    pub status: LmiStatus,
    /// LMI form.
    pub form: LmiForm,
    /// Objective.
    pub objective: Objective,
    /// Certified decay rate.
    pub decay_rate: f64,
    /// Strictness margin.
    pub eps: f64,
    /// Certified Lipschitz bound used.
    pub ell: f64,
    /// The largest ell this gain's own LMI certifies (docs/method.md §2.8).
    pub ell_max: f64,
    /// `ell_max / ell`: this gain's margin (what `check`'s `min_margin` gates).
    pub margin: f64,
    /// The LMI's headroom in the design's form, the best over all gains (`ell_max / ell`).
    pub lmi_headroom: f64,
    /// The gain `Lbar` (n x ny).
    #[serde(rename = "L")]
    pub l: Vec<Vec<f64>>,
    /// `||Lbar||_2`.
    pub gain_norm: f64,
    /// The Lyapunov matrix `P`.
    #[serde(rename = "P")]
    pub p: Vec<Vec<f64>>,
    /// Observer poles `[re, im]`.
    pub observer_poles: Vec<[f64; 2]>,
    /// Verification numbers.
    pub verification: Verification,
    /// Scaling.
    pub scaling: ScalingSummary,
    /// The observer model.
    pub model: ObserverModel,
}

/// Why no gain file can be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("no gain file: the design is {status}, not feasible")]
pub struct NotFeasible {
    /// The verdict.
    pub status: &'static str,
}

/// The gain file of a feasible synthesis.
pub fn gain_file(design: &Design, report: &SynthReport) -> Result<GainFile, NotFeasible> {
    let syn = &report.synthesis;
    let out = &syn.outcome;
    let Some((cert, gain)) = out.feasible().filter(|_| report.evidence_gap().is_none()) else {
        return Err(NotFeasible { status: report.status().as_str() });
    };
    let coords = report.analysis.design_coordinates();
    let sys = &coords.system;
    Ok(GainFile {
        format_version: FORMAT_VERSION,
        chaosmask_version: env!("CARGO_PKG_VERSION").to_string(),
        design: design.name.clone(),
        design_sha256: design.source.sha256.clone(),
        status: out.status(),
        form: syn.form,
        objective: syn.objective,
        decay_rate: syn.decay_rate,
        eps: syn.eps,
        ell: syn.ell,
        ell_max: syn.gain_margin.as_ref().unwrap_or(syn.margin()).ell_max_verified,
        margin: syn.gain_margin.as_ref().unwrap_or(syn.margin()).margin,
        lmi_headroom: syn.margin().margin,
        l: mat_to_rows(gain.l.as_ref()),
        gain_norm: gain.norm,
        p: mat_to_rows(cert.p.as_ref()),
        observer_poles: gain.poles.iter().map(|z| [z.re, z.im]).collect(),
        verification: Verification {
            max_eig_lmi: cert.max_eig_lmi,
            min_eig_p: cert.min_eig_p,
            tol_lmi: cert.tol_lmi,
            tol_p: cert.tol_p,
            passed: cert.passed,
        },
        scaling: ScalingSummary::from(&coords.scaling),
        model: ObserverModel {
            states: design.mask.states.clone(),
            a_bar: mat_to_rows(sys.a_bar.as_ref()),
            b_bar: mat_to_rows(sys.b_bar.as_ref()),
            c_bar: mat_to_rows(sys.c_bar.as_ref()),
            phi: (0..coords.mask.phi.dim()).map(|i| coords.mask.phi.component_text(i, &design.mask.states)).collect(),
            sigma: coords.attractor.sigma.clone(),
            saturated_mask: design.mask.saturate,
            sensor_sigma: match coords.scaling.mode {
                crate::design::ScalingMode::Mask => coords.attractor.sigma.clone(),
                crate::design::ScalingMode::Coordinates => {
                    coords.attractor.sigma.iter().zip(&coords.scaling.s).map(|(a, s)| a / s).collect()
                }
            },
        },
    })
}

/// Renders the gain file in a format.
pub fn render(file: &GainFile, design: &Design, report: &SynthReport, format: GainFormat) -> String {
    match format {
        GainFormat::Json => serde_json::to_string_pretty(file).expect("serialisable") + "\n",
        GainFormat::Toml => toml::to_string(file).expect("serialisable"),
        GainFormat::CHeader => c_header(file, design, report),
    }
}

fn c_ident(name: &str) -> String {
    let s: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect();
    if s.starts_with(|c: char| c.is_ascii_digit()) { format!("D_{s}") } else { s }
}

/// A C `double` literal in a bounded form: 18 significant digits in scientific notation (the
/// value round-trips), at most 25 characters; a non-finite value as a constant expression
/// (Annex F), which no verified gain holds but which must still compile.
pub fn c_double(v: f64) -> String {
    if v.is_nan() {
        "(0.0 / 0.0)".into()
    } else if v.is_infinite() {
        if v > 0.0 { "(1.0 / 0.0)".into() } else { "(-1.0 / 0.0)".into() }
    } else {
        format!("{v:.17e}")
    }
}

/// A number in a C comment: the outputs' one bounded format ([`crate::text::num`]).
fn c_note(v: f64) -> String {
    crate::text::num(v)
}

fn c_array(out: &mut String, name: &str, rows: &[Vec<f64>]) {
    let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
    if r == 0 || c == 0 {
        let _ = writeln!(out, "/* {name}: empty ({r} x {c}) */\n");
        return;
    }
    let _ = writeln!(out, "static const double {name}[{r}][{c}] = {{");
    for row in rows {
        let cells: Vec<String> = row.iter().map(|&v| c_double(v)).collect();
        let _ = writeln!(out, "    {{{}}},", cells.join(", "));
    }
    let _ = writeln!(out, "}};\n");
}

fn c_vector(out: &mut String, name: &str, v: &[f64]) {
    let cells: Vec<String> = v.iter().map(|&x| c_double(x)).collect();
    let _ = writeln!(out, "static const double {name}[{}] = {{{}}};\n", v.len(), cells.join(", "));
}

fn c_header(file: &GainFile, design: &Design, report: &SynthReport) -> String {
    let p = c_ident(&format!("CHAOSMASK_{}", design.file_stem()));
    let coords = report.analysis.design_coordinates();
    let (n, ny, nu, nxi) = (file.l.len(), file.l[0].len(), design.plant.nu(), design.mask.nxi());
    let mut o = String::new();
    let _ = writeln!(
        o,
        "/* Generated by chaosmask {} from design \"{}\" (sha256 {}).",
        c_comment(&file.chaosmask_version),
        c_comment(&file.design),
        c_comment(&file.design_sha256)
    );
    let _ = writeln!(
        o,
        " * Extended observer in the scaled coordinates xi' = S xi (mode \"{}\"):",
        file.scaling.mode.as_str()
    );
    let _ = writeln!(o, " *   xhat' = A_BAR xhat + B_BAR u + G(sat(xihat)) + L (ybar - C_BAR xhat),");
    let _ = writeln!(o, " *   G = (phi, 0), sat clips xihat_i to [-SIGMA_i, SIGMA_i].");
    let _ = writeln!(
        o,
        " * Verified: max eig(LMI) = {}, min eig(P) = {}, {} form, ell = {}; this gain's margin = {}",
        c_note(file.verification.max_eig_lmi),
        c_note(file.verification.min_eig_p),
        file.form.as_str(),
        c_note(file.ell),
        c_note(file.margin)
    );
    let _ = writeln!(
        o,
        " * (it tolerates ell < {}), the LMI's headroom over all gains = {}. */",
        c_note(file.ell_max),
        c_note(file.lmi_headroom)
    );
    let _ = writeln!(o, "#ifndef {p}_H\n#define {p}_H\n");
    let _ = writeln!(o, "#define {p}_N {n}\n#define {p}_NXI {nxi}\n#define {p}_NY {ny}\n#define {p}_NU {nu}\n");
    c_array(&mut o, &format!("{p}_L"), &file.l);
    c_array(&mut o, &format!("{p}_A_BAR"), &file.model.a_bar);
    c_array(&mut o, &format!("{p}_B_BAR"), &file.model.b_bar);
    c_array(&mut o, &format!("{p}_C_BAR"), &file.model.c_bar);
    c_vector(&mut o, &format!("{p}_SIGMA"), &file.model.sigma);
    let _ = writeln!(
        o,
        "/* 1: the sensor evaluates phi at sat(xi), each xi_i clipped to [-SENSOR_SIGMA_i, SENSOR_SIGMA_i]\n * in the sensor's own coordinates (guarantee certified by construction); 0: at xi (the guarantee\n * holds while xi stays in the estimated box). */\n#define {p}_SATURATED_MASK {}\n",
        u8::from(file.model.saturated_mask)
    );
    c_vector(&mut o, &format!("{p}_SENSOR_SIGMA"), &file.model.sensor_sigma);
    c_vector(&mut o, &format!("{p}_S"), &file.scaling.s);
    let _ = writeln!(o, "/* phi in the observer's coordinates; xi points to {nxi} values, out receives {nxi}. */");
    let fname = format!("{}_phi", p.to_ascii_lowercase());
    let elementary = coords.mask.phi.elementary().iter().flatten();
    if elementary.clone().next().is_some() {
        let _ = writeln!(o, "#include <math.h>\n");
        if elementary.clone().any(crate::poly::Expr::needs_powi) {
            let _ = writeln!(o, "{}", crate::poly::expr::POWI_C.replace("static double", "static inline double"));
        }
    }
    let _ = writeln!(o, "static inline void {fname}(const double *xi, double *out) {{");
    for (i, comp) in coords.mask.phi.components().iter().enumerate() {
        let mut terms = Vec::new();
        for t in comp.terms() {
            let mut f = vec![c_double(t.coef)];
            for (k, &e) in t.powers.iter().enumerate() {
                for _ in 0..e {
                    f.push(format!("xi[{k}]"));
                }
            }
            terms.push(f.join(" * "));
        }
        terms.extend(coords.mask.phi.elementary()[i].iter().map(|e| e.to_c("xi")));
        let expr = if terms.is_empty() { "0.0".to_string() } else { terms.join(" + ") };
        let _ = writeln!(o, "    out[{i}] = {expr};");
    }
    let _ = writeln!(o, "}}\n\n#endif /* {p}_H */");
    o
}
