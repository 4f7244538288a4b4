//! C code for both ends of the digital protocol (docs/method.md §12): a sensor module (the
//! mask's state, its step, `ybar = y + Lambda xi`) and a receiver module (the discrete
//! observer's step from `ybar` and `u`, its innovation and detector statistic). C99, `double`
//! only, no allocation, one header and one source file each, documented at the top with the
//! design's hash and its verification figures. The arithmetic is the simulator's
//! ([`crate::digital::sim`]), operation for operation, so that the two agree to rounding.

use crate::digital::DigitalDesign;
use crate::poly::expr::{POWI_C, c_literal, c_power};
use crate::poly::{Expr, PolyMap};
use crate::system::MaskModel;
use faer::Mat;
use std::fmt::Write;

/// One generated file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CFile {
    /// File name (no directory).
    pub name: String,
    /// Its text.
    pub text: String,
}

/// Why no C code was generated.
#[derive(Debug, thiserror::Error)]
pub enum FirmwareError {
    /// The design is not verified at its sample period: no code for an unproved design.
    #[error("not verified, so no code is written: {0}")]
    NotVerified(String),
    /// A number the code would hold is not finite (a C compiler would reject `inf`, and a
    /// device would compute garbage with it).
    #[error("the generated C would hold a non-finite number in {0}; no code is written")]
    NonFinite(String),
}

/// Both modules of a verified digital design, the sensor's then the receiver's, each number
/// in them a finite C literal: the design's numbers are checked by name, and the text once more
/// for any literal that is not finite (a constant folded to infinity inside `phi`, say).
pub fn generate(
    p: &Provenance<'_>,
    d: &DigitalDesign,
    mask: &MaskModel,
    sigma: &[f64],
) -> Result<Vec<CFile>, FirmwareError> {
    let Some(rx) = receiver(p, d, sigma).filter(|_| d.feasible) else {
        return Err(FirmwareError::NotVerified(crate::digital::describe::WhyNot(d).to_string()));
    };
    let sys = &d.model.system;
    let named: [(&str, &Mat<f64>); 6] = [
        ("PHI", &mask.phi_linear),
        ("LAMBDA", &mask.lambda),
        ("ABAR", &sys.a_bar),
        ("BBAR", &sys.b_bar),
        ("CBAR", &sys.c_bar),
        ("L", &d.gain.as_ref().expect("a receiver has a gain").l),
    ];
    for (name, m) in named {
        if let Some((i, j)) =
            (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| (i, j))).find(|&(i, j)| !m[(i, j)].is_finite())
        {
            return Err(FirmwareError::NonFinite(format!("{name}[{i}][{j}]")));
        }
    }
    for (name, v) in [("XI0", &mask.xi0[..]), ("SIGMA", sigma), ("H", &[d.sample_time][..])] {
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(FirmwareError::NonFinite(format!("{name}[{k}]")));
        }
    }
    let mut files = sensor(p, d, mask).to_vec();
    files.extend(rx);
    for f in &files {
        if let Some((k, _)) =
            f.text.lines().enumerate().find(|(_, l)| !l.trim_start().starts_with('*') && has_non_finite_literal(l))
        {
            return Err(FirmwareError::NonFinite(format!("{} line {}", f.name, k + 1)));
        }
    }
    Ok(files)
}

/// Whether a line of generated code holds a literal [`c_literal`] wrote for a non-finite value
/// (`infe0`, `-infe0`, `NaNe0`).
fn has_non_finite_literal(line: &str) -> bool {
    line.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.')).any(|w| w == "infe0" || w == "NaNe0")
}

/// What the files' headers say about the design.
pub struct Provenance<'a> {
    /// The design's name.
    pub name: &'a str,
    /// SHA-256 of the design file.
    pub sha256: &'a str,
}

fn matrix(out: &mut String, name: &str, m: &Mat<f64>) {
    let _ = writeln!(out, "static const double {name}[{}][{}] = {{", m.nrows().max(1), m.ncols().max(1));
    for i in 0..m.nrows() {
        let row: Vec<String> = (0..m.ncols()).map(|j| c_literal(m[(i, j)])).collect();
        let _ = writeln!(out, "    {{{}}},", if row.is_empty() { "0.0".into() } else { row.join(", ") });
    }
    if m.nrows() == 0 {
        let _ = writeln!(out, "    {{0.0}},");
    }
    let _ = writeln!(out, "}};");
}

fn vector(out: &mut String, name: &str, v: &[f64]) {
    let items: Vec<String> = v.iter().map(|x| c_literal(*x)).collect();
    let body = if items.is_empty() { "0.0".to_string() } else { items.join(", ") };
    let _ = writeln!(out, "static const double {name}[{}] = {{{body}}};", v.len().max(1));
}

/// `out[i] += term` for every term of `phi`, as `CompiledPolyMap::eval_add` does it.
fn phi_terms(out: &mut String, phi: &PolyMap, x: &str, dst: &str, indent: &str) {
    for (i, p) in phi.components().iter().enumerate() {
        for t in p.terms() {
            let _ = write!(out, "{indent}{{ double v = {};", c_literal(t.coef));
            for (k, &e) in t.powers.iter().enumerate().filter(|(_, e)| **e > 0) {
                let _ = write!(out, " v *= ({});", c_power(x, k, e));
            }
            let _ = writeln!(out, " {dst}[{i}] += v; }}");
        }
    }
    for (i, e) in phi.elementary_terms() {
        let _ = writeln!(out, "{indent}{dst}[{i}] += {};", e.to_c(x));
    }
}

/// Whether `phi` has a power above 3 (then the C code needs [`POWI`]).
fn needs_powi(phi: &PolyMap) -> bool {
    phi.components().iter().any(|p| p.terms().iter().any(|t| t.powers.iter().any(|&e| e > 3)))
        || phi.elementary().iter().flatten().any(Expr::needs_powi)
}

/// `__powidf2`'s binary powering, which Rust's `powi` calls for a run-time exponent.
const POWI: &str = POWI_C;

/// The `<math.h>` include a `phi` with elementary terms needs (`fabs`, `tanh`, ...).
fn math_h(phi: &PolyMap) -> &'static str {
    if phi.is_polynomial() { "" } else { "#include <math.h>\n" }
}

fn banner(p: &Provenance<'_>, d: &DigitalDesign, what: &str) -> String {
    let g = d.gain.as_ref();
    format!(
        "/* chaosmask: {what}\n * design {} (design file SHA-256 {})\n * digital protocol: h = {} s, sensor map = {} (observer coordinates)\n * verification: {}; Lipschitz bound of phi_h over the box {}; LMI margin {}; spectral radius of Abar_d - L Cbar {}\n * Generated code: C99, double only, no allocation. Do not edit; regenerate with `chaosmask export`.\n */\n",
        crate::text::visible(p.name),
        p.sha256,
        crate::text::Number(d.sample_time),
        match d.integrator {
            crate::poly::map::Integrator::Map => "the mask's own map".to_string(),
            i => format!("one {} step of the mask", i.name()),
        },
        if d.feasible {
            "verified (independent eigenvalue check of the LMI certificate passed)"
        } else {
            "NOT VERIFIED"
        },
        crate::text::Number(d.lipschitz.upper),
        crate::text::Number(d.margin.margin),
        g.map_or("n/a".into(), |g| crate::text::Number(g.spectral_radius).to_string()),
    )
}

/// The sensor module: `chaosmask_sensor.h` and `chaosmask_sensor.c`.
pub fn sensor(p: &Provenance<'_>, d: &DigitalDesign, mask: &MaskModel) -> [CFile; 2] {
    let (nxi, ny) = (mask.nxi(), mask.lambda.nrows());
    let top = banner(p, d, "sensor module (the chaotic mask)");
    let h = format!(
        "{top}#ifndef CHAOSMASK_SENSOR_H\n#define CHAOSMASK_SENSOR_H\n\n#define CM_SENSOR_NXI {nxi}\n#define CM_SENSOR_NY {ny}\n\n/* The mask's state. */\ntypedef struct {{\n    double xi[CM_SENSOR_NXI];\n}} cm_sensor;\n\n/* Starts the mask at the design's xi0. */\nvoid cm_sensor_init(cm_sensor *s);\n\n/* One sample: ybar = y + Lambda xi (CM_SENSOR_NY values each), then xi <- F_h(xi). */\nvoid cm_sensor_transmit(cm_sensor *s, const double *y, double *ybar);\n\n#endif\n"
    );
    let mut c = format!(
        "{top}#include \"chaosmask_sensor.h\"\n{}\n#define H {}\n",
        math_h(&mask.phi),
        c_literal(d.sample_time)
    );
    matrix(&mut c, "PHI", &mask.phi_linear);
    matrix(&mut c, "LAMBDA", &mask.lambda);
    vector(&mut c, "XI0", &mask.xi0);
    c.push('\n');
    if needs_powi(&mask.phi) {
        c.push_str(POWI);
    }
    c.push_str("\n/* Phi x + phi(x). */\nstatic void field(const double x[CM_SENSOR_NXI], double out[CM_SENSOR_NXI])\n{\n    int i, j;\n    for (i = 0; i < CM_SENSOR_NXI; i++) {\n        double acc = 0.0;\n        for (j = 0; j < CM_SENSOR_NXI; j++) {\n            acc = acc + PHI[i][j] * x[j];\n        }\n        out[i] = acc;\n    }\n");
    phi_terms(&mut c, &mask.phi, "x", "out", "    ");
    c.push_str("}\n\nvoid cm_sensor_init(cm_sensor *s)\n{\n    int i;\n    for (i = 0; i < CM_SENSOR_NXI; i++) {\n        s->xi[i] = XI0[i];\n    }\n}\n\n");
    let step = match d.integrator {
        crate::poly::map::Integrator::Rk4 => {
            "    double k1[CM_SENSOR_NXI], k2[CM_SENSOR_NXI], k3[CM_SENSOR_NXI], k4[CM_SENSOR_NXI], t[CM_SENSOR_NXI];\n    const double h6 = H / 6.0;\n    field(s->xi, k1);\n    for (i = 0; i < CM_SENSOR_NXI; i++) t[i] = s->xi[i] + 0.5 * H * k1[i];\n    field(t, k2);\n    for (i = 0; i < CM_SENSOR_NXI; i++) t[i] = s->xi[i] + 0.5 * H * k2[i];\n    field(t, k3);\n    for (i = 0; i < CM_SENSOR_NXI; i++) t[i] = s->xi[i] + H * k3[i];\n    field(t, k4);\n    for (i = 0; i < CM_SENSOR_NXI; i++) s->xi[i] = s->xi[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);\n"
        }
        crate::poly::map::Integrator::Heun => {
            "    double k1[CM_SENSOR_NXI], k2[CM_SENSOR_NXI], t[CM_SENSOR_NXI];\n    field(s->xi, k1);\n    for (i = 0; i < CM_SENSOR_NXI; i++) t[i] = s->xi[i] + H * k1[i];\n    field(t, k2);\n    for (i = 0; i < CM_SENSOR_NXI; i++) s->xi[i] = s->xi[i] + 0.5 * H * (k1[i] + k2[i]);\n"
        }
        crate::poly::map::Integrator::Euler => {
            "    double k1[CM_SENSOR_NXI];\n    field(s->xi, k1);\n    for (i = 0; i < CM_SENSOR_NXI; i++) s->xi[i] = s->xi[i] + H * k1[i];\n"
        }
        crate::poly::map::Integrator::Map => {
            "    double k1[CM_SENSOR_NXI];\n    field(s->xi, k1);\n    for (i = 0; i < CM_SENSOR_NXI; i++) s->xi[i] = k1[i];\n"
        }
    };
    let _ = write!(
        c,
        "void cm_sensor_transmit(cm_sensor *s, const double *y, double *ybar)\n{{\n    int i, j;\n    for (i = 0; i < CM_SENSOR_NY; i++) {{\n        double acc = 0.0;\n        for (j = 0; j < CM_SENSOR_NXI; j++) {{\n            acc = acc + LAMBDA[i][j] * s->xi[j];\n        }}\n        ybar[i] = y[i] + acc;\n    }}\n    {{\n{step}    }}\n}}\n"
    );
    [CFile { name: "chaosmask_sensor.h".into(), text: h }, CFile { name: "chaosmask_sensor.c".into(), text: c }]
}

/// The receiver module: `chaosmask_receiver.h` and `chaosmask_receiver.c`; `None` without a
/// verified gain.
pub fn receiver(p: &Provenance<'_>, d: &DigitalDesign, sigma: &[f64]) -> Option<[CFile; 2]> {
    let g = d.gain.as_ref()?;
    let sys = &d.model.system;
    let (n, nxi, ny, nu) = (sys.n(), sys.nxi, sys.ny(), sys.b_bar.ncols());
    let top = banner(p, d, "receiver module (the discrete Lipschitz observer)");
    let h = format!(
        "{top}#ifndef CHAOSMASK_RECEIVER_H\n#define CHAOSMASK_RECEIVER_H\n\n#define CM_RECEIVER_N {n}\n#define CM_RECEIVER_NXI {nxi}\n#define CM_RECEIVER_NX {}\n#define CM_RECEIVER_NY {ny}\n#define CM_RECEIVER_NU {nu}\n\n/* The extended estimate zhat = (xihat, xhat). */\ntypedef struct {{\n    double z[CM_RECEIVER_N];\n}} cm_receiver;\n\n/* Starts the estimate at zero. */\nvoid cm_receiver_init(cm_receiver *r);\n\n/* One packet (ybar: CM_RECEIVER_NY values, u: CM_RECEIVER_NU): writes the plant estimate xhat\n * (CM_RECEIVER_NX, before the update) and the innovation (CM_RECEIVER_NY) r = ybar - Cbar zhat, updates zhat <- Abar_d zhat + Bbar_d u + G phi_h(sat xihat) + L r, and\n * returns the detector statistic r'r (the chi-square statistic of a noise-free design). */\ndouble cm_receiver_step(cm_receiver *r, const double *ybar, const double *u, double *xhat, double *innovation);\n\n#endif\n",
        n - nxi
    );
    let mut c = format!("{top}#include \"chaosmask_receiver.h\"\n{}\n", math_h(&d.model.map.phi));
    matrix(&mut c, "ABAR", &sys.a_bar);
    matrix(&mut c, "BBAR", &sys.b_bar);
    matrix(&mut c, "CBAR", &sys.c_bar);
    matrix(&mut c, "L", &g.l);
    vector(&mut c, "SIGMA", sigma);
    c.push('\n');
    if needs_powi(&d.model.map.phi) {
        c.push_str(POWI);
    }
    c.push_str("\nvoid cm_receiver_init(cm_receiver *r)\n{\n    int i;\n    for (i = 0; i < CM_RECEIVER_N; i++) {\n        r->z[i] = 0.0;\n    }\n}\n\n");
    c.push_str("double cm_receiver_step(cm_receiver *r, const double *ybar, const double *u, double *xhat, double *innovation)\n{\n    double sat[CM_RECEIVER_NXI], phi[CM_RECEIVER_NXI], next[CM_RECEIVER_N], stat = 0.0;\n    int i, j;\n    for (i = 0; i < CM_RECEIVER_NX; i++) {\n        xhat[i] = r->z[CM_RECEIVER_NXI + i];\n    }\n    for (i = 0; i < CM_RECEIVER_NY; i++) {\n        double acc = 0.0;\n        for (j = 0; j < CM_RECEIVER_N; j++) {\n            acc = acc + CBAR[i][j] * r->z[j];\n        }\n        innovation[i] = ybar[i] - acc;\n        stat = stat + innovation[i] * innovation[i];\n    }\n    for (i = 0; i < CM_RECEIVER_NXI; i++) {\n        double v = r->z[i];\n        sat[i] = v < -SIGMA[i] ? -SIGMA[i] : (v > SIGMA[i] ? SIGMA[i] : v);\n        phi[i] = 0.0;\n    }\n");
    phi_terms(&mut c, &d.model.map.phi, "sat", "phi", "    ");
    if d.model.map.phi.components().iter().all(|p| p.terms().is_empty())
        && d.model.map.phi.elementary_terms().next().is_none()
    {
        // phi_h is zero: the clipped estimate is not read (and -Wunused-but-set-variable says so).
        c.push_str("    (void)sat;\n");
    }
    c.push_str("    for (i = 0; i < CM_RECEIVER_N; i++) {\n        double acc = 0.0;\n        for (j = 0; j < CM_RECEIVER_N; j++) {\n            acc = acc + ABAR[i][j] * r->z[j];\n        }\n        for (j = 0; j < CM_RECEIVER_NU; j++) {\n            acc = acc + BBAR[i][j] * u[j];\n        }\n        for (j = 0; j < CM_RECEIVER_NY; j++) {\n            acc = acc + L[i][j] * innovation[j];\n        }\n        if (i < CM_RECEIVER_NXI) {\n            acc += phi[i];\n        }\n        next[i] = acc;\n    }\n    for (i = 0; i < CM_RECEIVER_N; i++) {\n        r->z[i] = next[i];\n    }\n    return stat;\n}\n");
    Some([
        CFile { name: "chaosmask_receiver.h".into(), text: h },
        CFile { name: "chaosmask_receiver.c".into(), text: c },
    ])
}
