//! A byte-level pre-scan of TOML text that bounds its nesting before the TOML parser runs (the
//! parser recurses, so a small file of deeply nested inline tables could overflow the stack).

/// Where a byte-level scan of TOML text first finds a value nested deeper than `limit` (tables,
/// arrays, inline tables and dotted-key segments each count one level; a `[[a.b]]` header counts
/// two per segment, since every segment may be an array of tables). The scan follows TOML's
/// strings and comments, so it never counts what is inside them; on malformed text it may count
/// too much or too little, which is harmless because the TOML parser then reports the error.
pub(super) fn nesting_exceeded(text: &str, limit: usize) -> Option<usize> {
    #[derive(Clone, Copy, PartialEq)]
    enum Ctx {
        /// Reading a key (line start at top level, or after `{` / `,` in an inline table).
        Key,
        /// Reading a `[table]` or `[[array]]` header.
        Header,
        /// Reading or after a value.
        Value,
    }
    /// An open array or inline table and the depth of the value it is.
    #[derive(Clone, Copy)]
    enum Open {
        Array(usize),
        Inline(usize),
    }
    let b = text.as_bytes();
    let mut stack: Vec<Open> = Vec::new();
    let mut ctx = Ctx::Key;
    let mut base = 0; // depth of the current [table]
    let mut segments = 1; // segments of the key being read
    let mut value_depth = 0; // depth of the value being read
    let mut header_array = false;
    let container = |stack: &[Open], base: usize| match stack.last() {
        Some(Open::Inline(d)) => *d,
        Some(Open::Array(d)) => *d + 1,
        None => base,
    };
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        match c {
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' | b'\'' => {
                i = skip_string(b, i);
                continue;
            }
            b'\n' if stack.is_empty() => {
                ctx = Ctx::Key;
                segments = 1;
            }
            _ => {}
        }
        match ctx {
            Ctx::Key => match c {
                b'.' => {
                    segments += 1;
                    if container(&stack, base) + segments > limit {
                        return Some(i);
                    }
                }
                b'=' => {
                    value_depth = container(&stack, base) + segments;
                    if value_depth > limit {
                        return Some(i);
                    }
                    ctx = Ctx::Value;
                }
                b'[' if stack.is_empty() => {
                    header_array = b.get(i + 1) == Some(&b'[');
                    if header_array {
                        i += 1;
                    }
                    ctx = Ctx::Header;
                    segments = 1;
                }
                b'}' => {
                    stack.pop();
                    value_depth = container(&stack, base);
                    ctx = Ctx::Value;
                }
                _ => {}
            },
            Ctx::Header => match c {
                b'.' => {
                    segments += 1;
                    if 2 * segments > limit {
                        return Some(i);
                    }
                }
                b']' => {
                    base = 2 * segments;
                    if base > limit {
                        return Some(i);
                    }
                    if header_array && b.get(i + 1) == Some(&b']') {
                        i += 1;
                    }
                    ctx = Ctx::Value;
                }
                _ => {}
            },
            Ctx::Value => match c {
                b'[' => {
                    stack.push(Open::Array(value_depth));
                    value_depth += 1;
                    if value_depth > limit {
                        return Some(i);
                    }
                }
                b'{' => {
                    stack.push(Open::Inline(value_depth));
                    ctx = Ctx::Key;
                    segments = 1;
                }
                b',' => match stack.last() {
                    Some(Open::Array(d)) => value_depth = d + 1,
                    Some(Open::Inline(_)) => {
                        ctx = Ctx::Key;
                        segments = 1;
                    }
                    None => {}
                },
                b']' | b'}' => {
                    stack.pop();
                    value_depth = container(&stack, base);
                }
                _ => {}
            },
        }
        i += 1;
    }
    None
}

/// The offset just after the TOML string (basic, literal, or either multi-line form) that
/// starts at `start`. A single-line string also ends at a line break, where TOML refuses it.
fn skip_string(b: &[u8], start: usize) -> usize {
    let q = b[start];
    let basic = q == b'"';
    if b.get(start + 1) == Some(&q) && b.get(start + 2) == Some(&q) {
        // Multi-line: ends at the first run of three or more (at most five) quotes.
        let mut i = start + 3;
        while i < b.len() {
            if basic && b[i] == b'\\' {
                i += 2;
                continue;
            }
            if b[i] == q && b.get(i + 1) == Some(&q) && b.get(i + 2) == Some(&q) {
                let mut end = i + 3;
                while end < b.len() && end < i + 5 && b[end] == q {
                    end += 1;
                }
                return end;
            }
            i += 1;
        }
        return b.len();
    }
    let mut i = start + 1;
    while i < b.len() {
        match b[i] {
            b'\\' if basic => i += 2,
            b'\n' => return i,
            c if c == q => return i + 1,
            _ => i += 1,
        }
    }
    b.len()
}
