//! Matrices read from data files (`A = { file = "A.npy" }`, `C = { file = "C.csv" }`): a
//! hand-written reader of NumPy's `.npy` format (float64 `<f8`, C or Fortran order, 2-D) and of
//! comma-separated rows of numbers, and the bounded read of a regular file that the design file
//! itself goes through too.
//!
//! A hostile data file gives a reason, never a panic, and bounded work: the file is refused
//! unless it is a regular file of at most [`MAX_DATA_FILE_BYTES`] bytes (checked before it is
//! read), a `.npy` header is at most [`MAX_NPY_HEADER`] bytes with nesting at most
//! [`MAX_NPY_NESTING`] deep, its shape is checked against the dimension limit before the data is
//! touched (every integer and the size overflow-checked), and the data must have exactly the
//! shape's length.

use crate::text::Number;
use sha2::{Digest, Sha256};
use std::path::{Component, Path, PathBuf};

/// Largest data file read, in bytes (64 MiB), refused before it is read. A matrix within the
/// dimension limit is far smaller (200 x 200 as `.npy` is 320 kB, as `np.savetxt`'s CSV 1 MB).
pub const MAX_DATA_FILE_BYTES: u64 = 64 << 20;

/// Largest `.npy` header accepted, in bytes (NumPy's own reader stops at 10 000 by default).
const MAX_NPY_HEADER: usize = 1 << 16;

/// Deepest nesting of tuples and lists accepted in a `.npy` header.
const MAX_NPY_NESTING: usize = 16;

/// Why a file was not read.
pub(super) enum Unread {
    /// The operating system's error (missing file, no permission, ...).
    Io(std::io::Error),
    /// Not a regular file; what it is instead ("a directory", "a FIFO", ...).
    NotRegular(&'static str),
    /// Larger than the cap: its length, or `None` when it grew past the cap while being read.
    TooLarge(Option<u64>),
}

/// The bytes of the regular file at `path`, at most `cap` of them. Anything else (a FIFO, a
/// device such as `/dev/zero`, a directory, a larger file) is refused before any of it is read;
/// the file is opened without blocking and checked again once open, so swapping the path for a
/// FIFO between the two checks cannot block it either, and it is read through the cap, so a file
/// that grows meanwhile is refused too.
pub(super) fn read_regular(path: &Path, cap: u64) -> Result<Vec<u8>, Unread> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    let regular = |meta: &std::fs::Metadata| -> Result<(), Unread> {
        if !meta.is_file() {
            return Err(Unread::NotRegular(file_kind(meta)));
        }
        if meta.len() > cap {
            return Err(Unread::TooLarge(Some(meta.len())));
        }
        Ok(())
    };
    regular(&std::fs::metadata(path).map_err(Unread::Io)?)?;
    let file = std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(path).map_err(Unread::Io)?;
    regular(&file.metadata().map_err(Unread::Io)?)?;
    let mut bytes = Vec::new();
    file.take(cap + 1).read_to_end(&mut bytes).map_err(Unread::Io)?;
    if bytes.len() as u64 > cap {
        return Err(Unread::TooLarge(None));
    }
    Ok(bytes)
}

/// What kind of file `meta` describes, for a message.
pub(super) fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// A matrix read from a data file, with the hash of the bytes it was parsed from.
pub(super) struct Loaded {
    /// The rows, all of the same non-zero length.
    pub(super) rows: Vec<Vec<f64>>,
    /// Hex SHA-256 of the file's bytes.
    pub(super) sha256: String,
}

/// The limits a data file's matrix is held to (the inline form's).
pub(super) struct Limits {
    /// Largest number of rows and of columns.
    pub(super) max_dim: usize,
    /// Largest magnitude of an entry.
    pub(super) max_entry: f64,
}

/// The data file `written` names, read from the design file's folder `dir`: a relative path
/// without `..` that resolves, symbolic links followed, to a path inside `dir`; or why it is
/// refused. A design file from a pull request can thus read only what the pull request holds,
/// never `/proc/self/environ` or a file elsewhere on the machine.
pub(super) fn contained(dir: &Path, written: &Path) -> Result<PathBuf, String> {
    const RULE: &str = "a data file is named relative to the design file's folder and stays inside it";
    if written.as_os_str().is_empty() {
        return Err(format!("an empty path: {RULE}"));
    }
    if written.has_root() {
        return Err(format!("an absolute path: {RULE}"));
    }
    if written.components().any(|c| matches!(c, Component::ParentDir | Component::Prefix(_))) {
        return Err(format!("the path has a '..' component: {RULE}"));
    }
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let root = std::fs::canonicalize(dir).map_err(|e| format!("cannot resolve the design file's folder: {e}"))?;
    let real = std::fs::canonicalize(root.join(written)).map_err(|e| format!("cannot read it: {e}"))?;
    if !real.starts_with(&root) {
        return Err(format!("it resolves outside the design file's folder (through a symbolic link): {RULE}"));
    }
    Ok(real)
}

/// Reads the matrix in the `.npy` or `.csv` file at `path` (the format from the extension of
/// `written`, the name the design file gives it, in any case): a non-empty matrix of finite
/// entries within `limits`, or the reason it is not.
pub(super) fn read(path: &Path, written: &Path, limits: &Limits) -> Result<Loaded, String> {
    let ext = written.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    let npy = match ext.as_deref() {
        Some("npy") => true,
        Some("csv") => false,
        Some(other) => {
            return Err(format!(
                "the extension '.{}' is neither .npy nor .csv (the format is chosen by the extension)",
                cut(other, 20)
            ));
        }
        None => return Err("no extension: a data file is a .npy or a .csv file".into()),
    };
    let bytes = read_regular(path, MAX_DATA_FILE_BYTES).map_err(|e| match e {
        Unread::Io(cause) => format!("cannot read it: {cause}"),
        Unread::NotRegular(kind) => {
            format!("not a regular file ({kind}); a data file is read only from a regular file")
        }
        Unread::TooLarge(len) => format!(
            "larger than the supported maximum of {MAX_DATA_FILE_BYTES} bytes (64 MiB): {}",
            len.map_or_else(|| "it grew past that while being read".to_string(), |l| format!("{l} bytes"))
        ),
    })?;
    let sha256 = format!("{:x}", Sha256::digest(&bytes));
    let m = if npy { parse_npy(&bytes, limits.max_dim)? } else { parse_csv(&bytes, limits.max_dim)? };
    for (k, &x) in m.values.iter().enumerate() {
        let (i, j) = (k / m.cols + 1, k % m.cols + 1);
        if !x.is_finite() {
            return Err(format!("row {i}, column {j}: {x} is not a finite number", x = Number::of(x)));
        }
        if x.abs() > limits.max_entry {
            return Err(format!(
                "row {i}, column {j}: {x:e} exceeds the supported magnitude of a matrix entry, {:e}; rescale the model's units",
                limits.max_entry
            ));
        }
    }
    let rows = m.values.chunks(m.cols).map(<[f64]>::to_vec).collect();
    Ok(Loaded { rows, sha256 })
}

/// A parsed matrix: `rows x cols` entries in row-major order (not yet checked for finiteness).
struct Dense {
    cols: usize,
    values: Vec<f64>,
}

/// `s` for a message: control characters escaped, cut to `n` characters.
fn cut(s: &str, n: usize) -> String {
    let c: String = s.chars().take(n).collect();
    let more = if c.len() < s.len() { "..." } else { "" };
    format!("{}{more}", crate::text::visible(&c))
}

/// The shape check shared by both formats: non-empty and within `max_dim`.
fn check_shape(rows: usize, cols: usize, max_dim: usize) -> Result<(), String> {
    if rows == 0 || cols == 0 {
        return Err(format!("empty matrix (shape {rows} x {cols})"));
    }
    if rows > max_dim || cols > max_dim {
        return Err(format!("shape {rows} x {cols}: more than the supported maximum of {max_dim} rows or columns"));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// .npy
// ---------------------------------------------------------------------------------------------

/// The `.npy` magic string.
const NPY_MAGIC: &[u8] = b"\x93NUMPY";

/// A value of the Python literal subset a `.npy` header is written in.
#[derive(Debug)]
enum Py {
    Str(String),
    Int(u64),
    Bool(bool),
    None,
    /// A tuple or a list.
    Seq(Vec<Py>),
}

/// A `.npy` file: magic, version (1.0, 2.0 or 3.0), header length (u16 for 1.0, u32 after,
/// little-endian), a Python dict literal with `descr`, `fortran_order` and `shape`, the data.
fn parse_npy(bytes: &[u8], max_dim: usize) -> Result<Dense, String> {
    if bytes.len() < NPY_MAGIC.len() || &bytes[..NPY_MAGIC.len()] != NPY_MAGIC {
        return Err("not a .npy file: it does not start with the magic string \\x93NUMPY".into());
    }
    let (Some(&major), Some(&minor)) = (bytes.get(6), bytes.get(7)) else {
        return Err("truncated .npy file: it ends inside the version".into());
    };
    let len_bytes = match (major, minor) {
        (1, 0) => 2,
        (2, 0) | (3, 0) => 4,
        _ => {
            return Err(format!("unsupported .npy format version {major}.{minor} (1.0, 2.0 and 3.0 are read)"));
        }
    };
    let Some(len_field) = bytes.get(8..8 + len_bytes) else {
        return Err("truncated .npy file: it ends inside the header length".into());
    };
    let header_len = len_field.iter().rev().fold(0usize, |acc, &b| (acc << 8) | b as usize);
    if header_len > MAX_NPY_HEADER {
        return Err(format!(
            "a .npy header of {header_len} bytes, more than the supported maximum of {MAX_NPY_HEADER}"
        ));
    }
    let start = 8 + len_bytes;
    let Some(header) = bytes.get(start..start + header_len) else {
        return Err(format!(
            "truncated .npy file: the header should have {header_len} bytes, the file has {} after the length",
            bytes.len() - start.min(bytes.len())
        ));
    };
    let (descr, fortran, shape) = header_fields(header)?;
    if descr != "<f8" {
        return Err(format!(
            "dtype '{}' ({}) is not float64 ('<f8'); save np.asarray(M, dtype=np.float64)",
            cut(&descr, 40),
            dtype_name(&descr)
        ));
    }
    let (rows, cols) = match shape.as_slice() {
        [r, c] => (*r, *c),
        _ => {
            let shown = match shape.as_slice() {
                [] => "()".to_string(),
                [n] => format!("({n},)"),
                s => format!("({})", s.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")),
            };
            let hint = if shape.len() == 1 {
                "; save a 2-D array: np.atleast_2d(v) for a row, v.reshape(-1, 1) for a column"
            } else {
                ""
            };
            return Err(format!("not 2-D: shape {shown} has {} dimensions{hint}", shape.len()));
        }
    };
    let dim = |d: u64| usize::try_from(d).unwrap_or(usize::MAX);
    let (rows, cols) = (dim(rows), dim(cols));
    check_shape(rows, cols, max_dim)?;
    let need = rows.checked_mul(cols).and_then(|n| n.checked_mul(8)).ok_or("the shape's size overflows")?;
    let data = &bytes[start + header_len..];
    if data.len() != need {
        let what = if data.len() < need { "truncated data" } else { "extra data at the end" };
        return Err(format!(
            "{what}: shape {rows} x {cols} of float64 needs {need} bytes after the header, the file has {}",
            data.len()
        ));
    }
    let flat: Vec<f64> =
        data.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("chunks of 8 bytes"))).collect();
    let values = if fortran { (0..rows * cols).map(|k| flat[(k % cols) * rows + k / cols]).collect() } else { flat };
    Ok(Dense { cols, values })
}

/// A readable name for a NumPy dtype string (`<f4` is float32, `>f8` big-endian float64).
fn dtype_name(descr: &str) -> String {
    let (order, rest) = match descr.as_bytes().first() {
        Some(b'<') => ("", &descr[1..]),
        Some(b'>') => ("big-endian ", &descr[1..]),
        Some(b'|' | b'=') => ("", &descr[1..]),
        _ => ("", descr),
    };
    let mut chars = rest.chars();
    let kind = chars.next();
    let size: Option<u32> = chars.as_str().parse().ok().filter(|&s: &u32| s > 0 && s <= 64);
    let base = match (kind, size) {
        (Some('f'), Some(s)) => format!("float{}", s * 8),
        (Some('i'), Some(s)) => format!("int{}", s * 8),
        (Some('u'), Some(s)) => format!("uint{}", s * 8),
        (Some('c'), Some(s)) => format!("complex{}", s * 8),
        (Some('b'), _) => "bool".into(),
        (Some('O'), _) => "Python objects".into(),
        (Some('U'), _) => "unicode strings".into(),
        (Some('S'), _) => "byte strings".into(),
        (Some('M'), _) => "datetime64".into(),
        (Some('m'), _) => "timedelta64".into(),
        (Some('V'), _) => "raw bytes".into(),
        _ => "unknown".into(),
    };
    format!("{order}{base}")
}

/// The `descr`, `fortran_order` and `shape` of a `.npy` header; any other key, a missing one,
/// a repeated one or a value of the wrong type is an error.
fn header_fields(header: &[u8]) -> Result<(String, bool, Vec<u64>), String> {
    let mut p = HeaderParser { s: header, at: 0 };
    let entries = p.dict()?;
    p.skip_space();
    if p.at < header.len() {
        return Err(format!("malformed .npy header: unexpected text after the dict at byte {}", p.at + 1));
    }
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    for (key, value) in entries {
        let slot_taken = match key.as_str() {
            "descr" => {
                let d = match value {
                    Py::Str(s) => s,
                    Py::Seq(_) => return Err("a structured dtype (a record of fields) is not float64 ('<f8')".into()),
                    _ => return Err("malformed .npy header: 'descr' is not a string".into()),
                };
                descr.replace(d).is_some()
            }
            "fortran_order" => match value {
                Py::Bool(b) => fortran.replace(b).is_some(),
                _ => return Err("malformed .npy header: 'fortran_order' is not True or False".into()),
            },
            "shape" => {
                let Py::Seq(dims) = value else {
                    return Err("malformed .npy header: 'shape' is not a tuple".into());
                };
                let dims = dims
                    .into_iter()
                    .map(|d| match d {
                        Py::Int(n) => Ok(n),
                        _ => Err("malformed .npy header: 'shape' holds something other than integers".to_string()),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                shape.replace(dims).is_some()
            }
            other => return Err(format!("malformed .npy header: unexpected key '{}'", cut(other, 40))),
        };
        if slot_taken {
            return Err(format!("malformed .npy header: the key '{}' is repeated", cut(&key, 40)));
        }
    }
    match (descr, fortran, shape) {
        (Some(d), Some(f), Some(s)) => Ok((d, f, s)),
        (d, f, _) => {
            let missing = if d.is_none() {
                "descr"
            } else if f.is_none() {
                "fortran_order"
            } else {
                "shape"
            };
            Err(format!("malformed .npy header: no '{missing}'"))
        }
    }
}

/// A recursive-descent reader of the Python literal subset of a `.npy` header.
struct HeaderParser<'a> {
    s: &'a [u8],
    at: usize,
}

impl HeaderParser<'_> {
    fn skip_space(&mut self) {
        while self.s.get(self.at).is_some_and(|b| b.is_ascii_whitespace()) {
            self.at += 1;
        }
    }

    fn error(&self, what: &str) -> String {
        match self.s.get(self.at) {
            Some(&b) => format!(
                "malformed .npy header: {what} at byte {}, found '{}'",
                self.at + 1,
                cut(&String::from_utf8_lossy(&[b]), 4)
            ),
            None => format!("malformed .npy header: {what}, found the end of the header"),
        }
    }

    /// Consumes `b` after optional whitespace, or says what was expected.
    fn expect(&mut self, b: u8) -> Result<(), String> {
        self.skip_space();
        if self.s.get(self.at) == Some(&b) {
            self.at += 1;
            Ok(())
        } else {
            Err(self.error(&format!("expected '{}'", b as char)))
        }
    }

    /// `true` (and consumed) when the next non-space byte is `b`.
    fn eat(&mut self, b: u8) -> bool {
        self.skip_space();
        let hit = self.s.get(self.at) == Some(&b);
        if hit {
            self.at += 1;
        }
        hit
    }

    /// `{ 'key': value, ... }` with an optional trailing comma.
    fn dict(&mut self) -> Result<Vec<(String, Py)>, String> {
        self.expect(b'{')?;
        let mut out = Vec::new();
        loop {
            if self.eat(b'}') {
                return Ok(out);
            }
            self.skip_space();
            let Py::Str(key) = self.value(0)? else {
                return Err("malformed .npy header: a key of the dict is not a string".into());
            };
            self.expect(b':')?;
            let value = self.value(0)?;
            out.push((key, value));
            if !self.eat(b',') {
                self.expect(b'}')?;
                return Ok(out);
            }
        }
    }

    /// One value: a string, a non-negative integer, `True`, `False`, `None`, a tuple or a list.
    fn value(&mut self, depth: usize) -> Result<Py, String> {
        if depth > MAX_NPY_NESTING {
            return Err(format!("malformed .npy header: nesting deeper than {MAX_NPY_NESTING} levels"));
        }
        self.skip_space();
        match self.s.get(self.at).copied() {
            Some(q @ (b'\'' | b'"')) => {
                self.at += 1;
                let begin = self.at;
                while let Some(&b) = self.s.get(self.at) {
                    if b == q {
                        let text = String::from_utf8_lossy(&self.s[begin..self.at]).into_owned();
                        self.at += 1;
                        return Ok(Py::Str(text));
                    }
                    self.at += if b == b'\\' { 2 } else { 1 };
                }
                Err("malformed .npy header: a string is not closed".into())
            }
            Some(b'0'..=b'9') => {
                let mut n: u64 = 0;
                while let Some(d) = self.s.get(self.at).filter(|b| b.is_ascii_digit()) {
                    n = n
                        .checked_mul(10)
                        .and_then(|n| n.checked_add(u64::from(d - b'0')))
                        .ok_or("malformed .npy header: an integer does not fit in 64 bits")?;
                    self.at += 1;
                }
                // Python 2's long integers (`(3L, 4L)`).
                if self.s.get(self.at) == Some(&b'L') {
                    self.at += 1;
                }
                Ok(Py::Int(n))
            }
            Some(open @ (b'(' | b'[')) => {
                let close = if open == b'(' { b')' } else { b']' };
                self.at += 1;
                let mut items = Vec::new();
                loop {
                    if self.eat(close) {
                        return Ok(Py::Seq(items));
                    }
                    items.push(self.value(depth + 1)?);
                    if !self.eat(b',') {
                        self.expect(close)?;
                        return Ok(Py::Seq(items));
                    }
                }
            }
            _ => {
                for (word, v) in [("True", Py::Bool(true)), ("False", Py::Bool(false)), ("None", Py::None)] {
                    if self.s[self.at..].starts_with(word.as_bytes()) {
                        self.at += word.len();
                        return Ok(v);
                    }
                }
                Err(self.error("expected a string, an integer, True, False, None, a tuple or a list"))
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// .csv
// ---------------------------------------------------------------------------------------------

/// Comma-separated rows of numbers, UTF-8 (a leading byte-order mark is skipped), each cell a
/// number with optional surrounding whitespace; no header. Trailing blank lines are ignored, any
/// other blank line is an error, so row `i` is always line `i`. Read line by line: a hostile file
/// costs at most its length in time and the dimension limit in memory.
fn parse_csv(bytes: &[u8], max_dim: usize) -> Result<Dense, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        format!("not UTF-8 text (invalid byte at offset {}): a .csv data file is text", e.valid_up_to())
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut values = Vec::new();
    let (mut rows, mut width) = (0, 0);
    let mut blank = None;
    for (k, line) in text.split('\n').enumerate() {
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.trim().is_empty() {
            blank.get_or_insert(k + 1);
            continue;
        }
        if let Some(b) = blank {
            return Err(format!("line {b} is blank (only blank lines at the end are ignored)"));
        }
        rows += 1;
        if rows > max_dim {
            return Err(format!("more than the supported maximum of {max_dim} rows"));
        }
        let cells: Vec<&str> = line.split(',').take(max_dim + 1).collect();
        if cells.len() > max_dim {
            return Err(format!("row {rows} has more than the supported maximum of {max_dim} entries"));
        }
        if rows == 1 {
            width = cells.len();
        } else if cells.len() != width {
            return Err(format!("ragged rows: row 1 has {width} entries, row {rows} has {}", cells.len()));
        }
        for (c, cell) in cells.iter().enumerate() {
            let t = cell.trim();
            // The cell's text is never quoted: a message may reach a CI log.
            let v: f64 = t.parse().map_err(|_| {
                let what = if t.is_empty() { "an empty cell" } else { "text that is not a number" };
                format!("row {rows}, column {}: {what} (cells are numbers separated by commas)", c + 1)
            })?;
            if v.is_infinite() && !t.to_ascii_lowercase().contains("inf") {
                return Err(format!(
                    "row {rows}, column {}: a number beyond the range of a double (magnitude above {:e})",
                    c + 1,
                    f64::MAX
                ));
            }
            values.push(v);
        }
    }
    if rows == 0 {
        return Err("empty: no rows".into());
    }
    check_shape(rows, width, max_dim)?;
    Ok(Dense { cols: width, values })
}
