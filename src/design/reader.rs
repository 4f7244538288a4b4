//! A checked walk over a parsed TOML tree that knows the key path of every value, so each
//! error names the file, the key (`plant.C`, `attack[1].M`) and the reason. A matrix may be
//! written inline or as `{ file = "..." }` (read by [`super::matrix_file`]); every data file
//! read is recorded, with its hash, for the design's provenance.

use super::DesignError;
use super::matrix_file::{self, Limits};
use super::model::{DataFile, resolve_data_path};
use crate::text::Number;
use std::cell::RefCell;
use std::collections::BTreeSet;
use std::path::Path;
use toml::Value;

/// Largest accepted matrix dimension (rows or columns) anywhere in a design file: equal to the
/// extended dimension limit `MAX_STATES`, which no matrix of a valid design exceeds (checked
/// by tests/suite/input_limits.rs; the reader sits below the loader, so it cannot name it).
pub const MAX_MATRIX_DIM: usize = 200;

/// Largest accepted magnitude of a matrix or vector entry. The solvers' tolerances are
/// absolute, and beyond this the analysis loses its accuracy (an entry of 1e30 in `plant.A`
/// made the observability SVD fail, 1e15 sent `analyze` past 300 s); a model with larger
/// entries is rescaled (its units changed) before it is designed.
pub const MAX_ENTRY: f64 = 1e8;

/// A table being read; keys not consumed before [`Table::finish`] are reported as unknown.
pub(crate) struct Table<'a> {
    file: &'a Path,
    data: &'a DataFiles,
    path: String,
    table: &'a toml::Table,
    used: RefCell<BTreeSet<String>>,
}

/// One value with its key path.
pub(crate) struct Item<'a> {
    file: &'a Path,
    data: &'a DataFiles,
    pub(crate) path: String,
    value: &'a Value,
}

/// The data files read so far while loading one design file, in the order read.
pub(crate) type DataFiles = RefCell<Vec<DataFile>>;

/// Longest key shown as written in a key path; longer (and non-bare) keys are quoted and cut.
const MAX_SHOWN_KEY: usize = 64;

/// A key as it appears in a key path: bare when it is a short TOML bare key (`plant`, `x0`),
/// otherwise quoted with escapes (`""`, `"a.b"`) and shortened, so a path is never empty and
/// never spans lines.
fn key_segment(key: &str) -> String {
    let bare = key.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if bare && !key.is_empty() && key.len() <= MAX_SHOWN_KEY {
        return key.to_string();
    }
    let shown: String = key.chars().take(MAX_SHOWN_KEY / 2).collect();
    let cut = if shown.len() < key.len() { "..." } else { "" };
    format!("\"{}{cut}\"", shown.escape_debug())
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

impl<'a> Table<'a> {
    /// The root table of a file; every data file its matrices are read from is added to `data`.
    pub(crate) fn root(file: &'a Path, table: &'a toml::Table, data: &'a DataFiles) -> Self {
        Self { file, data, path: String::new(), table, used: RefCell::new(BTreeSet::new()) }
    }

    fn child_path(&self, key: &str) -> String {
        let key = key_segment(key);
        if self.path.is_empty() { key } else { format!("{}.{key}", self.path) }
    }

    /// An error at `key` of this table.
    pub(crate) fn err(&self, key: &str, reason: impl Into<String>) -> DesignError {
        DesignError::invalid(self.file, self.child_path(key), reason)
    }

    /// The value at `key`, if present.
    pub(crate) fn get(&self, key: &str) -> Option<Item<'a>> {
        self.used.borrow_mut().insert(key.to_string());
        self.table.get(key).map(|value| Item { file: self.file, data: self.data, path: self.child_path(key), value })
    }

    /// The value at `key`, or an error saying it is required.
    pub(crate) fn req(&self, key: &str, what: &str) -> Result<Item<'a>, DesignError> {
        self.get(key).ok_or_else(|| self.err(key, format!("missing (required: {what})")))
    }

    /// True when the key is present (marks it as known).
    pub(crate) fn has(&self, key: &str) -> bool {
        self.get(key).is_some()
    }

    /// A sub-table, if present.
    pub(crate) fn table(&self, key: &str) -> Result<Option<Table<'a>>, DesignError> {
        self.get(key).map(|i| i.as_table()).transpose()
    }

    /// Errors on the first key of this table that was never asked for.
    pub(crate) fn finish(&self, known: &[&str]) -> Result<(), DesignError> {
        let used = self.used.borrow();
        for key in self.table.keys() {
            if !used.contains(key) {
                let hint =
                    if known.is_empty() { String::new() } else { format!(" (known keys: {})", known.join(", ")) };
                return Err(self.err(key, format!("unknown key{hint}")));
            }
        }
        Ok(())
    }
}

impl<'a> Item<'a> {
    /// An error at this item.
    pub(crate) fn err(&self, reason: impl Into<String>) -> DesignError {
        DesignError::invalid(self.file, self.path.clone(), reason)
    }

    /// An error at element `index` (0-based) of this item, shown 1-based as `key[i]`.
    pub(crate) fn err_at(&self, index: usize, reason: impl Into<String>) -> DesignError {
        DesignError::invalid(self.file, format!("{}[{}]", self.path, index + 1), reason)
    }

    pub(crate) fn as_table(&self) -> Result<Table<'a>, DesignError> {
        match self.value {
            Value::Table(t) => Ok(Table {
                file: self.file,
                data: self.data,
                path: self.path.clone(),
                table: t,
                used: RefCell::new(BTreeSet::new()),
            }),
            v => Err(self.err(format!("expected a table, found {}", type_name(v)))),
        }
    }

    /// An array of tables (`[[attack]]`), each with its path `key[i]`.
    pub(crate) fn as_table_array(&self) -> Result<Vec<Table<'a>>, DesignError> {
        let Value::Array(items) = self.value else {
            return Err(self.err(format!(
                "expected an array of tables ([[{}]]), found {}",
                self.path,
                type_name(self.value)
            )));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, v)| match v {
                Value::Table(t) => Ok(Table {
                    file: self.file,
                    data: self.data,
                    path: format!("{}[{}]", self.path, i + 1),
                    table: t,
                    used: RefCell::new(BTreeSet::new()),
                }),
                other => Err(self.err_at(i, format!("expected a table, found {}", type_name(other)))),
            })
            .collect()
    }

    pub(crate) fn as_str(&self) -> Result<&'a str, DesignError> {
        match self.value {
            Value::String(s) => Ok(s),
            v => Err(self.err(format!("expected a string, found {}", type_name(v)))),
        }
    }

    pub(crate) fn as_bool(&self) -> Result<bool, DesignError> {
        match self.value {
            Value::Boolean(b) => Ok(*b),
            v => Err(self.err(format!("expected true or false, found {}", type_name(v)))),
        }
    }

    /// A finite number (integers are accepted and converted).
    pub(crate) fn as_f64(&self) -> Result<f64, DesignError> {
        number(self.value).map_err(|r| self.err(r))
    }

    /// A finite number that is strictly positive.
    pub(crate) fn as_positive(&self) -> Result<f64, DesignError> {
        let v = self.as_f64()?;
        if v > 0.0 { Ok(v) } else { Err(self.err(format!("must be positive, found {v}", v = Number::of(v)))) }
    }

    /// A finite number that is zero or positive.
    pub(crate) fn as_non_negative(&self) -> Result<f64, DesignError> {
        let v = self.as_f64()?;
        if v >= 0.0 { Ok(v) } else { Err(self.err(format!("must not be negative, found {v}", v = Number::of(v)))) }
    }

    /// A number checked by `kind`.
    pub(crate) fn as_num(&self, kind: Num) -> Result<f64, DesignError> {
        match kind {
            Num::Positive => self.as_positive(),
            Num::NonNegative => self.as_non_negative(),
        }
    }

    /// A non-negative integer.
    pub(crate) fn as_usize(&self) -> Result<usize, DesignError> {
        match self.value {
            Value::Integer(i) if *i >= 0 => Ok(*i as usize),
            Value::Integer(i) => Err(self.err(format!("must not be negative, found {i}"))),
            v => Err(self.err(format!("expected an integer, found {}", type_name(v)))),
        }
    }

    /// An array of strings.
    pub(crate) fn as_string_array(&self) -> Result<Vec<String>, DesignError> {
        let Value::Array(items) = self.value else {
            return Err(self.err(format!("expected an array of strings, found {}", type_name(self.value))));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, v)| match v {
                Value::String(s) => Ok(s.clone()),
                other => Err(self.err_at(i, format!("expected a string, found {}", type_name(other)))),
            })
            .collect()
    }

    /// A non-empty vector of finite numbers.
    pub(crate) fn as_vector(&self) -> Result<Vec<f64>, DesignError> {
        let Value::Array(items) = self.value else {
            return Err(self.err(format!("expected an array of numbers, found {}", type_name(self.value))));
        };
        if items.is_empty() {
            return Err(self.err("empty array"));
        }
        if items.len() > MAX_MATRIX_DIM {
            return Err(self.err(format!("{} entries exceed the supported maximum of {MAX_MATRIX_DIM}", items.len())));
        }
        items.iter().enumerate().map(|(i, v)| entry(v).map_err(|r| self.err_at(i, r))).collect()
    }

    /// A vector of exactly `len` numbers; `what` names the expected length (e.g. "nx").
    pub(crate) fn as_vector_len(&self, len: usize, what: &str) -> Result<Vec<f64>, DesignError> {
        let v = self.as_vector()?;
        if v.len() != len {
            return Err(self.err(format!("expected {len} entries ({what}), found {}", v.len())));
        }
        Ok(v)
    }

    /// A non-empty rectangular matrix of finite numbers, written as an array of rows or read
    /// from a data file (`{ file = "path.npy" }` or `.csv`, relative to the design file's folder),
    /// which is then recorded with its hash.
    pub(crate) fn as_matrix(&self) -> Result<Vec<Vec<f64>>, DesignError> {
        let rows = match self.value {
            Value::Array(rows) => rows,
            Value::Table(t) => return self.matrix_file(t),
            v => {
                return Err(self.err(format!(
                    "expected a matrix (an array of rows, or {{ file = \"path.npy\" }} or .csv), found {}",
                    type_name(v)
                )));
            }
        };
        if rows.is_empty() {
            return Err(self.err("empty matrix"));
        }
        if rows.len() > MAX_MATRIX_DIM {
            return Err(self.err(format!("{} rows exceed the supported maximum of {MAX_MATRIX_DIM}", rows.len())));
        }
        let mut out = Vec::with_capacity(rows.len());
        let mut width = None;
        for (i, row) in rows.iter().enumerate() {
            let Value::Array(entries) = row else {
                return Err(self.err(format!(
                    "expected a matrix (an array of rows); row {} is {}",
                    i + 1,
                    type_name(row)
                )));
            };
            if entries.is_empty() {
                return Err(self.err(format!("row {} is empty", i + 1)));
            }
            if entries.len() > MAX_MATRIX_DIM {
                return Err(self.err(format!(
                    "row {} has {} entries, more than the supported maximum of {MAX_MATRIX_DIM}",
                    i + 1,
                    entries.len()
                )));
            }
            match width {
                None => width = Some(entries.len()),
                Some(w) if w != entries.len() => {
                    return Err(self.err(format!(
                        "ragged rows: row 1 has {w} entries, row {} has {}",
                        i + 1,
                        entries.len()
                    )));
                }
                _ => {}
            }
            let row: Result<Vec<f64>, _> = entries
                .iter()
                .enumerate()
                .map(|(j, v)| {
                    entry(v)
                        .map_err(|r| DesignError::invalid(self.file, format!("{}[{}][{}]", self.path, i + 1, j + 1), r))
                })
                .collect();
            out.push(row?);
        }
        Ok(out)
    }

    /// A matrix of the given shape; `shape` describes it for the message (e.g. "ny x nx").
    pub(crate) fn as_matrix_dims(&self, rows: usize, cols: usize, shape: &str) -> Result<Vec<Vec<f64>>, DesignError> {
        let m = self.as_matrix()?;
        self.check_dims(&m, rows, cols, shape)?;
        Ok(m)
    }

    /// `m` (this item's matrix) has the given shape, or an error saying which it has.
    pub(crate) fn check_dims(&self, m: &[Vec<f64>], rows: usize, cols: usize, shape: &str) -> Result<(), DesignError> {
        let (r, c) = (m.len(), m[0].len());
        if r != rows || c != cols {
            return Err(self.matrix_err(format!("expected {rows} x {cols} ({shape}), found {r} x {c}")));
        }
        Ok(())
    }

    /// An error about this item's matrix as a whole: a [`DesignError::DataFile`] naming the data
    /// file when the matrix was read from one, else an error at the key.
    pub(crate) fn matrix_err(&self, reason: impl Into<String>) -> DesignError {
        match self.value {
            Value::Table(t) => match t.get("file") {
                Some(Value::String(written)) => self.data_file_err(written, reason),
                _ => self.err(reason),
            },
            _ => self.err(reason),
        }
    }

    fn data_file_err(&self, written: &str, reason: impl Into<String>) -> DesignError {
        let data = resolve_data_path(self.file, Path::new(written));
        DesignError::DataFile { file: self.file.to_path_buf(), key: self.path.clone(), data, reason: reason.into() }
    }

    /// The matrix of `{ file = "..." }`, read and recorded.
    fn matrix_file(&self, t: &toml::Table) -> Result<Vec<Vec<f64>>, DesignError> {
        let written = match t.get("file") {
            Some(Value::String(s)) => s,
            Some(v) => {
                return Err(DesignError::invalid(
                    self.file,
                    format!("{}.file", self.path),
                    format!("expected a string (the data file's path), found {}", type_name(v)),
                ));
            }
            None => {
                return Err(self.err(
                    "expected a matrix: an array of rows, or a table { file = \"path.npy\" } (or .csv); this table has no key 'file'",
                ));
            }
        };
        if let Some(k) = t.keys().find(|k| *k != "file") {
            return Err(self.data_file_err(
                written,
                format!(
                    "unexpected key {} beside file (a matrix from a file is written {{ file = \"...\" }} alone)",
                    key_segment(k)
                ),
            ));
        }
        let dir = self.file.parent().unwrap_or(Path::new(""));
        let data = matrix_file::contained(dir, Path::new(written)).map_err(|r| self.data_file_err(written, r))?;
        let limits = Limits { max_dim: MAX_MATRIX_DIM, max_entry: MAX_ENTRY };
        let loaded =
            matrix_file::read(&data, Path::new(written), &limits).map_err(|r| self.data_file_err(written, r))?;
        let mut files = self.data.borrow_mut();
        files.retain(|f| f.key != self.path);
        files.push(DataFile { key: self.path.clone(), path: written.into(), sha256: loaded.sha256 });
        Ok(loaded.rows)
    }
}

/// The sign constraint on a scalar setting.
#[derive(Clone, Copy)]
pub(crate) enum Num {
    /// Strictly positive.
    Positive,
    /// Zero or positive.
    NonNegative,
}

impl Table<'_> {
    /// The number at `key` checked by `kind`, or `default` when absent.
    pub(crate) fn num_or(&self, key: &str, kind: Num, default: f64) -> Result<f64, DesignError> {
        match self.get(key) {
            Some(i) => i.as_num(kind),
            None => Ok(default),
        }
    }

    /// The count at `key` within `range`, or `default` when absent.
    pub(crate) fn count_or(
        &self,
        key: &str,
        default: usize,
        range: std::ops::RangeInclusive<usize>,
    ) -> Result<usize, DesignError> {
        match self.get(key) {
            Some(i) => {
                let v = i.as_usize()?;
                if range.contains(&v) {
                    Ok(v)
                } else {
                    Err(i.err(format!("must be between {} and {}, found {v}", range.start(), range.end())))
                }
            }
            None => Ok(default),
        }
    }
}

/// A matrix or vector entry: a finite number of magnitude at most [`MAX_ENTRY`].
fn entry(v: &Value) -> Result<f64, String> {
    let x = number(v)?;
    if x.abs() > MAX_ENTRY {
        return Err(format!(
            "{x:e} exceeds the supported magnitude of a matrix or vector entry, {MAX_ENTRY:e}; rescale the model's units"
        ));
    }
    Ok(x)
}

fn number(v: &Value) -> Result<f64, String> {
    match v {
        Value::Float(f) if f.is_finite() => Ok(*f),
        Value::Float(f) => Err(format!("{f} is not a finite number", f = Number::of(f))),
        Value::Integer(i) => Ok(*i as f64),
        other => Err(format!("expected a number, found {}", type_name(other))),
    }
}

/// `s` for an error message: cut to `n` characters and with control characters escaped, so a
/// message stays one short line whatever the file contains.
pub(crate) fn shown(s: &str, n: usize) -> String {
    let cut: String = s.chars().take(n).collect();
    let more = if cut.len() < s.len() { "..." } else { "" };
    format!("{}{more}", crate::text::visible(&cut))
}
