//! Untrusted text, escaped for each output it reaches. A design file comes from anyone (a CI
//! gate runs on pull requests), so its free text (the description, and any user value an error
//! message quotes, and the paths given on the command line) must not be able to forge what an
//! output says: no Markdown structure or HTML in the report, no XML markup or forbidden
//! characters in JUnit, no comment or string delimiters or non-ASCII in C, no control or
//! bidirectional characters on a terminal. Names are not escaped here: they are refused unless
//! they are identifiers (the design loader).

/// Whether `c` changes how text around it is shown: C0 and C1 controls, DEL, and the Unicode
/// format characters that reorder or hide text (bidirectional embeddings, overrides and
/// isolates, the marks, zero-width characters, the byte-order mark, the line and paragraph
/// separators, the interlinear annotations and the tag characters), and the noncharacters
/// (U+FDD0 to U+FDEF and the last two code points of each plane), which have no glyph.
pub fn is_hidden(c: char) -> bool {
    c.is_control()
        || (c as u32) & 0xFFFE == 0xFFFE
        || matches!(
            c,
            '\u{00AD}'
                | '\u{061C}'
                | '\u{180E}'
                | '\u{200B}'..='\u{200F}'
                | '\u{2028}'..='\u{202E}'
                | '\u{2060}'..='\u{206F}'
                | '\u{FDD0}'..='\u{FDEF}'
                | '\u{FEFF}'
                | '\u{FFF9}'..='\u{FFFB}'
                | '\u{E0000}'..='\u{E007F}'
        )
}

/// `s` with every hidden character ([`is_hidden`]) shown as a visible `\u{..}` escape (and
/// `\n`, `\t`, `\r` as themselves escaped): one line, nothing reordered, for a terminal or a
/// plain-text message.
pub fn visible(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            '\r' => o.push_str("\\r"),
            c if is_hidden(c) => o.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => o.push(c),
        }
    }
    o
}

/// A path as text for any output: [`visible`] of its lossy UTF-8 form.
pub fn path(p: &std::path::Path) -> String {
    visible(&p.to_string_lossy())
}

/// `s` as literal Markdown text inside one paragraph line: hidden characters made visible and
/// line breaks turned into spaces; every character that can start inline structure escaped with
/// a backslash (CommonMark gives a backslash before ASCII punctuation its literal meaning:
/// `` \ ` * _ [ ] < > & | ~ # ``, so no emphasis, code span, link, HTML, entity, table cell or
/// strikethrough can start); and what a line can begin with to become a block (`-`, `+`, `=`,
/// and the `.` or `)` after leading digits) escaped at its start.
pub fn markdown_inline(s: &str) -> String {
    let flat = visible(&s.replace(['\n', '\r'], " "));
    let mut o = String::with_capacity(flat.len() + 8);
    let digits = flat.chars().take_while(|c| c.is_ascii_digit()).count();
    for (i, c) in flat.chars().enumerate() {
        let block_start =
            (i == 0 && matches!(c, '-' | '+' | '=')) || (i == digits && digits > 0 && matches!(c, '.' | ')'));
        if block_start || matches!(c, '\\' | '`' | '*' | '_' | '[' | ']' | '<' | '>' | '&' | '|' | '~' | '#') {
            o.push('\\');
        }
        o.push(c);
    }
    o
}

/// A design name (already an identifier of `[A-Za-z0-9._-]`) in Markdown: the underscores
/// escaped, the only characters of a name that could start emphasis.
pub fn markdown_name(s: &str) -> String {
    s.replace('_', "\\_")
}

/// `s` as a literal Markdown block quote (every line starts with `> `, so a reader sees where
/// the quoted text begins and ends): each line trimmed (so no indentation turns into a code
/// block) and escaped as [`markdown_inline`] (so no line starts a heading, list, nested quote,
/// table or thematic break, and setext underlines are escaped too); an empty `> ` line
/// separates paragraphs, as blank lines do in the text itself. Empty for blank text.
pub fn markdown_quote(s: &str) -> String {
    let mut paragraphs: Vec<Vec<String>> = vec![Vec::new()];
    for line in s.lines() {
        let line = line.trim();
        if line.is_empty() {
            if paragraphs.last().is_some_and(|p| !p.is_empty()) {
                paragraphs.push(Vec::new());
            }
        } else {
            paragraphs.last_mut().expect("at least one").push(format!("> {}", markdown_inline(line)));
        }
    }
    paragraphs.retain(|p| !p.is_empty());
    paragraphs.iter().map(|p| p.join("\n")).collect::<Vec<_>>().join("\n>\n")
}

/// Whether XML 1.0 allows `c` in a document (`#x9 | #xA | #xD | [#x20-#xD7FF] |
/// [#xE000-#xFFFD] | [#x10000-#x10FFFF]`).
pub fn xml_allowed(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..='\u{10FFFF}')
}

/// `s` as XML character data or an attribute value: `& < > " '` escaped, characters XML 1.0
/// forbids replaced by U+FFFD, and the other hidden characters ([`is_hidden`]) by U+FFFD too.
pub fn xml(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' | '\t' => o.push(c),
            c if !xml_allowed(c) || is_hidden(c) => o.push('\u{FFFD}'),
            c => o.push(c),
        }
    }
    o
}

/// `s` inside a C block comment: printable ASCII only (everything else as a visible `\u{..}`
/// escape, line breaks as `\n`), `*/` and `/*` broken up so the comment can neither close nor
/// nest, and no backslash at the end (which could splice the next line).
pub fn c_comment(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            ' '..='~' => o.push(c),
            '\n' => o.push_str("\\n"),
            c => o.push_str(&format!("\\u{{{:x}}}", c as u32)),
        }
    }
    let mut o = o.replace("*/", "* /").replace("/*", "/ *");
    if o.ends_with('\\') {
        o.push(' ');
    }
    o
}

/// The one number format of the outputs (the tests use it to find library values in the text):
/// 6 significant digits in `[1, 1e5)`, 5 decimals in `[1e-3, 1)`, scientific with 6 significant
/// digits outside `[1e-3, 1e5)`.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        return "n/a".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.5e}")
    } else {
        let digits = 5usize.saturating_sub(a.log10().floor() as usize);
        format!("{v:.digits$}")
    }
}

/// An `f64` for an output line, in a bounded form: as `f64` prints itself (with the precision
/// a format asks for, `{:.4}`) when it is zero, not finite or of magnitude in `[1e-4, 1e9)`, and
/// in scientific notation outside that range (the precision then counts the mantissa's
/// decimals), so that no number prints as hundreds of digits (`sample_time = 1e-300`, a margin
/// of 2e11). Width, alignment and `+` are honoured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl Number {
    /// The number `v` (by value or by reference).
    pub fn of(v: impl std::borrow::Borrow<f64>) -> Self {
        Self(*v.borrow())
    }
}

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let plain = !v.is_finite() || v == 0.0 || (1e-4..1e9).contains(&v.abs());
        let body = match (plain, f.precision()) {
            (true, Some(p)) => format!("{v:.p$}"),
            (true, None) => format!("{v}"),
            (false, Some(p)) => format!("{v:.p$e}"),
            (false, None) => format!("{v:e}"),
        };
        let body = if f.sign_plus() && !body.starts_with('-') { format!("+{body}") } else { body };
        let Some(width) = f.width().filter(|&w| w > body.chars().count()) else { return f.write_str(&body) };
        let pad = width - body.chars().count();
        let fill = f.fill().to_string();
        let (left, right) = match f.align() {
            Some(std::fmt::Alignment::Left) => (0, pad),
            Some(std::fmt::Alignment::Center) => (pad / 2, pad - pad / 2),
            Some(std::fmt::Alignment::Right) | None => (pad, 0),
        };
        write!(f, "{}{body}{}", fill.repeat(left), fill.repeat(right))
    }
}

/// An eigenvalue `[re, im]` as `lambda = re` or `lambda = re +- |im|j` (one of a conjugate pair
/// stands for both), in the [`num`] format.
pub fn eigenvalue(z: [f64; 2]) -> String {
    if z[1] == 0.0 {
        format!("lambda = {}", num(z[0]))
    } else {
        format!("lambda = {} +- {}j", num(z[0]), num(z[1].abs()))
    }
}

/// A unit direction `[re, im]` per state as the states it lives on, `name: weight`, largest
/// first (weights below 1e-6 left out; a complex weight as `re+imj`).
pub fn direction(v: &[[f64; 2]], names: &[String]) -> String {
    let mut parts: Vec<(f64, String)> = v
        .iter()
        .enumerate()
        .filter(|(_, z)| z[0].hypot(z[1]) >= 1e-6)
        .map(|(i, z)| {
            let name = names.get(i).cloned().unwrap_or_else(|| format!("state {}", i + 1));
            let w = if z[1].abs() < 1e-12 {
                num(z[0])
            } else {
                format!("{}{}{}j", num(z[0]), if z[1] < 0.0 { "-" } else { "+" }, num(z[1].abs()))
            };
            (z[0].hypot(z[1]), format!("{name}: {w}"))
        })
        .collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    parts.into_iter().map(|(_, p)| p).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_is_plain_inside_its_range_and_scientific_outside() {
        assert_eq!(format!("{:.4}", Number(1.23456789)), "1.2346");
        assert_eq!(format!("{}", Number(0.01)), "0.01");
        assert_eq!(format!("{:.4}", Number(0.0)), "0.0000");
        assert_eq!(format!("{}", Number(1e-300)), "1e-300");
        assert_eq!(format!("{:.4}", Number(204308281397.2584)), "2.0431e11");
        assert_eq!(format!("{:.4}", Number(-2.5e-5)), "-2.5000e-5");
        assert_eq!(format!("{:.2}", Number(f64::INFINITY)), "inf");
        assert_eq!(format!("{:.2}", Number(f64::NAN)), "NaN");
        assert_eq!(format!("{:+.1}", Number(2.0)), "+2.0");
        assert_eq!(format!("{:>8.2}|{:<8.2}|", Number(1.5), Number(1e12)), "    1.50|1.00e12 |");
        // The range's ends: 1e-4 and just below 1e9 are plain, 1e9 is not.
        assert_eq!(format!("{}", Number(1e-4)), "0.0001");
        assert_eq!(format!("{:.1}", Number(999_999_999.0)), "999999999.0");
        assert_eq!(format!("{}", Number(1e9)), "1e9");
        // Never long: the widest finite double prints in at most a few dozen characters.
        for v in [f64::MAX, f64::MIN_POSITIVE, 5e-324, -1.2345678901234567e-300] {
            assert!(format!("{}", Number(v)).len() <= 26 && format!("{:.6}", Number(v)).len() <= 14, "{v}");
        }
    }

    #[test]
    fn an_eigenvalue_and_a_direction_read_as_written() {
        assert_eq!(eigenvalue([-2.5, 0.0]), "lambda = -2.50000");
        assert_eq!(eigenvalue([-1.0, -3.0]), "lambda = -1.00000 +- 3.00000j");
        let names = ["x".to_string(), "y".to_string(), "z".to_string()];
        assert_eq!(direction(&[[0.0, 0.0], [0.6, 0.0], [-0.8, 0.0]], &names), "z: -0.80000, y: 0.60000");
        assert_eq!(direction(&[[1e-9, 0.0], [0.0, 0.5]], &names), "y: 0+0.50000j");
        assert_eq!(direction(&[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], &names), "state 4: 1.00000");
    }

    #[test]
    fn the_number_format_is_bounded_for_every_double() {
        assert_eq!(num(1e300), "1.00000e300");
        assert_eq!(num(-1.2345678e-300), "-1.23457e-300");
        assert_eq!(num(12345.678), "12345.7");
        assert_eq!(num(99999.9), "99999.9");
        assert_eq!(num(123456.0), "1.23456e5");
        assert_eq!(num(0.000999), "9.99000e-4");
        assert_eq!(num(0.5), "0.50000");
        assert_eq!((num(0.0), num(f64::INFINITY), num(f64::NAN)), ("0".into(), "inf".into(), "n/a".into()));
        // At most 13 characters whatever the double (sign, 6 digits, point, e, sign, 3 digits).
        let extremes = [f64::MAX, f64::MIN, f64::MIN_POSITIVE, -f64::MIN_POSITIVE / 3.0, 1e5, 1e-3, -99999.95];
        for v in extremes {
            assert!(num(v).len() <= 13, "{v}: {}", num(v));
        }
    }

    #[test]
    fn each_output_gets_its_own_escape() {
        let evil = "evil */ int x = 1; /* \u{202e}gnp.exe\n# Verdict <script>&\u{1b}[2K\u{ffff}";
        let t = visible(evil);
        assert!(!t.chars().any(is_hidden) && t.contains("\\u{202e}") && t.contains("\\u{1b}") && !t.contains('\n'));
        let c = c_comment(evil);
        assert!(c.is_ascii() && !c.contains("*/") && !c.contains("/*"), "{c}");
        let x = xml(evil);
        assert!(
            !x.contains('<') && !x.contains('\u{ffff}') && !x.contains('\u{1b}') && x.contains("&lt;script&gt;&amp;")
        );
        let m = markdown_quote(evil);
        assert!(m.lines().all(|l| l.starts_with("> ")) && !m.contains(" <script") && m.contains("\\<script\\>"), "{m}");
        assert!(!m.chars().any(|c| c != '\n' && is_hidden(c)), "{m}");
        assert_eq!(markdown_quote("  a\n\n\n  b\n"), "> a\n>\n> b");
        assert_eq!(markdown_quote(" \n\t\n"), "");
        assert_eq!(markdown_inline("*x*, (y)."), "\\*x\\*, (y).");
        assert_eq!(markdown_inline("- a"), "\\- a");
        assert_eq!(markdown_inline("12. b"), "12\\. b");
        assert_eq!(markdown_name("a_b-c.d"), "a\\_b-c.d");
        assert!(c_comment("ends in \\").ends_with("\\ "));
    }
}
