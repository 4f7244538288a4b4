//! Serde helpers: matrices as arrays of rows, complex numbers as `[re, im]`.

use crate::numerics::linalg::mat_to_rows;
use faer::{Mat, c64};
use serde::{Serialize, Serializer};

/// Serialises a matrix as an array of rows.
pub fn mat<S: Serializer>(m: &Mat<f64>, s: S) -> Result<S::Ok, S::Error> {
    mat_to_rows(m.as_ref()).serialize(s)
}

/// Serialises an optional matrix as an array of rows or `null`.
pub fn opt_mat<S: Serializer>(m: &Option<Mat<f64>>, s: S) -> Result<S::Ok, S::Error> {
    m.as_ref().map(|m| mat_to_rows(m.as_ref())).serialize(s)
}

/// Serialises complex numbers as `[[re, im], ...]`.
pub fn complex_vec<S: Serializer>(v: &[c64], s: S) -> Result<S::Ok, S::Error> {
    v.iter().map(|z| [z.re, z.im]).collect::<Vec<_>>().serialize(s)
}

/// Keys that hold wall-clock timings.
pub const TIMING_KEYS: [&str; 2] = ["seconds", "solve_time"];

/// Removes every timing key ([`TIMING_KEYS`]) from a JSON tree, so that the same input gives
/// byte-identical output.
pub fn strip_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| !TIMING_KEYS.contains(&k.as_str()));
            map.values_mut().for_each(strip_timings);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(strip_timings),
        _ => {}
    }
}
