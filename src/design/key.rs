//! The design file's `[key]` section: which mask parameters are secret, the key-sensitivity
//! sweep and the recovery attack (docs/design-file.md, docs/method.md §11).

use super::DesignError;
use super::reader::{Num, Table, shown};
use crate::key::settings::{KeySettings, Method, RecoverySettings, Secret};

/// Longest recovery budget accepted per start (evaluations), and most starts.
const MAX_EVALUATIONS: usize = 1_000_000;
const MAX_STARTS: usize = 1024;

/// `[key]`, its ranges checked; `t_end` bounds the intercepted window.
pub(super) fn key(t: &Table<'_>, t_end: f64) -> Result<KeySettings, DesignError> {
    let d = KeySettings::default();
    let secret = match t.get("secret") {
        Some(i) => match i.as_str() {
            Ok("all") => Secret::All,
            Ok(other) => Secret::Named(vec![other.to_string()]),
            Err(_) => Secret::Named(i.as_string_array()?),
        },
        None => Secret::All,
    };
    let prior = t.num_or("prior", Num::Positive, d.prior)?;
    if prior >= 1.0 {
        return Err(t.err("prior", format!("must be below 1 (a relative half-width), found {prior}")));
    }
    let tolerance_fraction = t.num_or("tolerance", Num::Positive, d.tolerance_fraction)?;
    if tolerance_fraction >= 1.0 {
        return Err(t.err(
            "tolerance",
            format!("must be below 1 (a fraction of the receiver's estimate's RMS), found {tolerance_fraction}"),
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
                    format!("{window} s is longer than the simulated run (simulation.t_end = {t_end} s)"),
                ));
            }
            let starts = r.count_or("starts", dr.starts, 1..=MAX_STARTS)?;
            let evaluations = r.count_or("evaluations", dr.evaluations, 1..=MAX_EVALUATIONS)?;
            let burn_in = r.num_or("burn_in", Num::NonNegative, dr.burn_in)?;
            if burn_in >= 0.9 {
                return Err(r.err("burn_in", format!("must be below 0.9 (a fraction of the window), found {burn_in}")));
            }
            let forget = r.num_or("forget", Num::Positive, dr.forget)?;
            if forget >= 1.0 {
                return Err(r.err("forget", format!("must be below 1 (a decay factor), found {forget}")));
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
