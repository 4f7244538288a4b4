//! The design file's `[key]` section: which mask parameters are secret, the key-sensitivity
//! sweep and the recovery attack (docs/design-file.md, docs/method.md §11).

use super::DesignError;
use super::reader::{Num, Table, shown};
use crate::key::settings::{KeySettings, Method, RecoverySettings, Secret};
use crate::poly::{Monomial, PolyMap};
use crate::text::Number;
use faer::Mat;

/// Where a mask parameter sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Loc {
    /// Entry `(i, j)` of `Phi`.
    Phi(usize, usize),
    /// Entry `(i, j)` of `Lambda`.
    Lambda(usize, usize),
    /// Coefficient of term `k` of `phi_i`'s polynomial part.
    Coef(usize, usize),
}

/// One parameter of a mask, as a key names it: `Phi(1,3)`, `Lambda(2,2)`, `phi(3):xi2^2`
/// (1-based), its group (`Phi`, `Lambda` or `phi`), its value and its place.
pub(crate) struct Parameter {
    pub(crate) name: String,
    pub(crate) group: &'static str,
    pub(crate) value: f64,
    pub(crate) loc: Loc,
}

fn monomial_name(t: &Monomial, states: &[String]) -> String {
    let parts: Vec<String> = t
        .powers
        .iter()
        .zip(states)
        .filter(|(p, _)| **p > 0)
        .map(|(p, s)| if *p == 1 { s.clone() } else { format!("{s}^{p}") })
        .collect();
    if parts.is_empty() { "1".into() } else { parts.join("*") }
}

/// The parameters of the mask `(Phi, Lambda, phi)` with state names `states`: every non-zero
/// entry of `Phi` and `Lambda`, every term of `phi`'s polynomial part, in that order. The one
/// list both the loader (which checks `[key] secret` against it) and the adversary read.
pub(crate) fn mask_parameters(
    phi_linear: &Mat<f64>,
    lambda: &Mat<f64>,
    phi: &PolyMap,
    states: &[String],
) -> Vec<Parameter> {
    let mut all = Vec::new();
    let n = phi_linear.nrows();
    for i in 0..n {
        for j in 0..n {
            let value = phi_linear[(i, j)];
            if value != 0.0 {
                all.push(Parameter {
                    name: format!("Phi({},{})", i + 1, j + 1),
                    group: "Phi",
                    value,
                    loc: Loc::Phi(i, j),
                });
            }
        }
    }
    for i in 0..lambda.nrows() {
        for j in 0..lambda.ncols() {
            let value = lambda[(i, j)];
            if value != 0.0 {
                let name = format!("Lambda({},{})", i + 1, j + 1);
                all.push(Parameter { name, group: "Lambda", value, loc: Loc::Lambda(i, j) });
            }
        }
    }
    for (i, p) in phi.components().iter().enumerate() {
        for (k, t) in p.terms().iter().enumerate() {
            let name = format!("phi({}):{}", i + 1, monomial_name(t, states));
            all.push(Parameter { name, group: "phi", value: t.coef, loc: Loc::Coef(i, k) });
        }
    }
    all
}

/// `[key] secret` checked against the mask's parameters: every name must be one of them or a
/// group (`Phi`, `Lambda`, `phi`); else the error at `key.secret` (or its entry) lists them.
fn check_secret(t: &Table<'_>, secret: &Secret, mask: &super::Mask) -> Result<(), DesignError> {
    let Secret::Named(names) = secret else { return Ok(()) };
    if names.is_empty() {
        return Err(t.err("secret", "an empty list: name at least one parameter of the mask, or \"all\""));
    }
    let all = mask_parameters(&mask.phi_linear, &mask.lambda, &mask.phi, &mask.states);
    let Some((i, bad)) = names.iter().enumerate().find(|(_, n)| !all.iter().any(|p| &p.name == *n || p.group == *n))
    else {
        return Ok(());
    };
    let known: Vec<&str> = all.iter().map(|p| p.name.as_str()).collect();
    let reason = format!(
        "\"{}\" is not a parameter of the mask: its parameters are {} (or a group: \"Phi\", \"Lambda\", \"phi\"; or \"all\")",
        shown(bad, 40),
        known.join(", ")
    );
    let item = t.get("secret").expect("a named secret was read from key.secret");
    Err(if item.as_str().is_ok() { item.err(reason) } else { item.err_at(i, reason) })
}

/// Longest recovery budget accepted per start (evaluations), and most starts.
const MAX_EVALUATIONS: usize = 1_000_000;
const MAX_STARTS: usize = 1024;

/// `[key]`, its ranges checked and its secret names checked against `mask`; `t_end` bounds the
/// intercepted window.
pub(super) fn key(t: &Table<'_>, t_end: f64, mask: &super::Mask) -> Result<KeySettings, DesignError> {
    let d = KeySettings::default();
    let secret = match t.get("secret") {
        Some(i) => match i.as_str() {
            Ok("all") => Secret::All,
            Ok(other) => Secret::Named(vec![other.to_string()]),
            Err(_) => Secret::Named(i.as_string_array()?),
        },
        None => Secret::All,
    };
    check_secret(t, &secret, mask)?;
    let prior = t.num_or("prior", Num::Positive, d.prior)?;
    if prior >= 1.0 {
        return Err(t.err(
            "prior",
            format!("must be below 1 (a relative half-width), found {prior}", prior = Number::of(prior)),
        ));
    }
    let tolerance_fraction = t.num_or("tolerance", Num::Positive, d.tolerance_fraction)?;
    if tolerance_fraction >= 1.0 {
        return Err(t.err(
            "tolerance",
            format!(
                "must be below 1 (a fraction of the receiver's estimate's RMS), found {tolerance_fraction}",
                tolerance_fraction = Number::of(tolerance_fraction)
            ),
        ));
    }
    let deltas = t.count_or("deltas", d.deltas, 2..=200)?;
    let directions = t.count_or("directions", d.directions, 0..=64)?;
    let seed = t.count_or("seed", d.seed as usize, 0..=usize::MAX)? as u64;
    let recovery = match t.table("recovery")? {
        Some(r) => {
            let dr = RecoverySettings::default();
            let window = r.num_or("window", Num::Positive, dr.window)?;
            if window > t_end {
                return Err(r.err(
                    "window",
                    format!(
                        "{window} s is longer than the simulated run (simulation.t_end = {t_end} s)",
                        window = Number::of(window),
                        t_end = Number::of(t_end)
                    ),
                ));
            }
            let starts = r.count_or("starts", dr.starts, 1..=MAX_STARTS)?;
            let evaluations = r.count_or("evaluations", dr.evaluations, 1..=MAX_EVALUATIONS)?;
            let burn_in = r.num_or("burn_in", Num::NonNegative, dr.burn_in)?;
            if burn_in >= 0.9 {
                return Err(r.err(
                    "burn_in",
                    format!(
                        "must be below 0.9 (a fraction of the window), found {burn_in}",
                        burn_in = Number::of(burn_in)
                    ),
                ));
            }
            let forget = r.num_or("forget", Num::Positive, dr.forget)?;
            if forget >= 1.0 {
                return Err(r.err(
                    "forget",
                    format!("must be below 1 (a decay factor), found {forget}", forget = Number::of(forget)),
                ));
            }
            let method = match r.get("method") {
                Some(i) => match i.as_str()? {
                    "nelder-mead" => Method::NelderMead,
                    "lbfgs" => Method::Lbfgs,
                    other => {
                        return Err(
                            i.err(format!("expected \"nelder-mead\" or \"lbfgs\", found \"{}\"", shown(other, 40)))
                        );
                    }
                },
                None => dr.method,
            };
            r.finish(&["window", "starts", "evaluations", "burn_in", "forget", "method"])?;
            RecoverySettings { window, starts, evaluations, burn_in, forget, method, ..dr }
        }
        None => RecoverySettings { window: d.recovery.window.min(t_end), ..d.recovery },
    };
    t.finish(&["secret", "prior", "tolerance", "deltas", "directions", "seed", "recovery"])?;
    Ok(KeySettings { enabled: true, secret, prior, tolerance_fraction, deltas, directions, seed, recovery, ..d })
}
