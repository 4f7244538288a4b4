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
