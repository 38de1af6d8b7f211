//! Diagnostics for problem files: every error names the file, line and column, the field (as a
//! key path such as `phase[0].duration`) and what was expected. Spans come from the TOML parser
//! (`toml::de::Error::span`) or are looked up afterwards by key path in the parsed document
//! ([`toml::de::DeTable`]), so semantic checks can point at the value they reject.

use std::fmt;
use std::ops::Range;

use toml::de::{DeTable, DeValue};

/// One step of a key path: a table key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// Table key.
    Key(String),
    /// Array index.
    Index(usize),
}

impl From<&str> for Seg {
    fn from(s: &str) -> Self {
        Seg::Key(s.to_string())
    }
}

impl From<String> for Seg {
    fn from(s: String) -> Self {
        Seg::Key(s)
    }
}

impl From<usize> for Seg {
    fn from(i: usize) -> Self {
        Seg::Index(i)
    }
}

/// A key path, e.g. `["phase", 0, "duration"]`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    /// The empty path (the whole document).
    pub fn root() -> Self {
        KeyPath(Vec::new())
    }
    /// This path extended by one segment.
    pub fn join(&self, s: impl Into<Seg>) -> KeyPath {
        let mut v = self.0.clone();
        v.push(s.into());
        KeyPath(v)
    }
}

/// `phase[0].bounds."*_a"`-style rendering (keys that are not bare TOML keys are quoted).
impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for s in &self.0 {
            match s {
                Seg::Key(k) => {
                    if !first {
                        f.write_str(".")?;
                    }
                    let bare = !k.is_empty()
                        && k.chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                    if bare {
                        f.write_str(k)?;
                    } else {
                        write!(f, "\"{}\"", k.replace('"', "\\\""))?;
                    }
                }
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
            first = false;
        }
        Ok(())
    }
}

/// Builds a [`KeyPath`] from segments: `key_key_path!["phase", 0, "duration"]`.
macro_rules! key_path {
    ($($s:expr),* $(,)?) => {
        $crate::diag::KeyPath(vec![$($crate::diag::Seg::from($s)),*])
    };
}
pub(crate) use key_path;

/// A located error in an input file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// The file as given (relative paths stay relative).
    pub file: String,
    /// 1-based line (0: unknown).
    pub line: usize,
    /// 1-based column in characters (0: unknown).
    pub column: usize,
    /// The field, as a key path (empty: the file as a whole).
    pub field: String,
    /// What is wrong and what was expected.
    pub message: String,
    /// The source line, for display.
    pub source_line: Option<String>,
}

impl Diagnostic {
    /// A diagnostic for a whole file (no position).
    pub fn file(file: &str, message: impl Into<String>) -> Self {
        Diagnostic {
            file: file.to_string(),
            line: 0,
            column: 0,
            field: String::new(),
            message: message.into(),
            source_line: None,
        }
    }

    /// Reads `path` as UTF-8 text; failures name the file and `what` it is (e.g. "the guess
    /// file"): "cannot read the guess file: no such file", "the guess file is not UTF-8 text".
    pub fn read_text(path: &std::path::Path, what: &str) -> Result<String, Diagnostic> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| {
            let why = match e.kind() {
                std::io::ErrorKind::NotFound => "no such file".to_string(),
                _ => e.to_string(),
            };
            Diagnostic::file(&name, format!("cannot read {what}: {why}"))
        })?;
        String::from_utf8(bytes)
            .map_err(|_| Diagnostic::file(&name, format!("{what} is not UTF-8 text")))
    }

    /// The first line: `file:line:column: field: message`.
    pub fn headline(&self) -> String {
        let mut s = self.file.clone();
        if self.line > 0 {
            s.push_str(&format!(":{}:{}", self.line, self.column));
        }
        s.push_str(": ");
        if !self.field.is_empty() {
            s.push_str(&format!("`{}`: ", self.field));
        }
        s.push_str(&self.message);
        s
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.headline())?;
        if let Some(src) = &self.source_line {
            let pad = format!("{}", self.line).len();
            write!(f, "\n{:pad$} |\n{} | {src}", "", self.line)?;
            if self.column > 0 {
                write!(f, "\n{:pad$} | {:>w$}", "", "^", w = self.column)?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}

/// 1-based line and column (in characters) of byte offset `pos` in `text`.
pub fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[start..pos].chars().count() + 1)
}

fn source_line(text: &str, line: usize) -> Option<String> {
    text.lines()
        .nth(line.checked_sub(1)?)
        .map(|l| l.trim_end().to_string())
}

/// A TOML source with its name, able to locate byte spans and key paths.
pub struct Source<'a> {
    /// File name for messages.
    pub name: &'a str,
    /// Full text.
    pub text: &'a str,
}

impl Source<'_> {
    /// A diagnostic at byte span `span` (or the whole file when `None`).
    pub fn at_span(
        &self,
        span: Option<Range<usize>>,
        field: &KeyPath,
        message: impl Into<String>,
    ) -> Diagnostic {
        let (line, column) = match &span {
            Some(s) => line_column(self.text, s.start),
            None => (0, 0),
        };
        Diagnostic {
            file: self.name.to_string(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
            source_line: (line > 0).then(|| source_line(self.text, line)).flatten(),
        }
    }

    /// A diagnostic at the value of `path` (or, if the file does not contain it, at the nearest
    /// enclosing key that it does contain).
    pub fn at_path(&self, path: &KeyPath, message: impl Into<String>) -> Diagnostic {
        let span = span_of_path(self.text, path, false);
        self.at_span(span, path, message)
    }

    /// A diagnostic at the *key* of `path` (for unknown names used as keys).
    pub fn at_key(&self, path: &KeyPath, message: impl Into<String>) -> Diagnostic {
        let span = span_of_path(self.text, path, true);
        self.at_span(span, path, message)
    }

    /// Converts a TOML deserialization error: position from its span, field from the key path
    /// at that span, and for unknown keys or variants a "did you mean" suggestion.
    pub fn from_toml_error(&self, e: &toml::de::Error) -> Diagnostic {
        let span = e.span();
        let field = span
            .clone()
            .map(|s| path_at_span(self.text, s))
            .unwrap_or_default();
        let mut message = improve_serde_message(e.message().trim());
        if message == "duplicate key"
            && let Some(key) = span.as_ref().and_then(|s| self.text.get(s.clone()))
        {
            message = format!("duplicate key `{}`: each key may be set once", key.trim());
        }
        self.at_span(span, &field, message)
    }
}

/// Rewrites serde's standard messages into the project's wording and adds suggestions for
/// unknown keys and variants.
pub fn improve_serde_message(message: &str) -> String {
    for (prefix, what) in [
        ("unknown field `", "unknown key"),
        ("unknown variant `", "unknown value"),
    ] {
        if let Some(rest) = message.strip_prefix(prefix)
            && let Some((name, tail)) = rest.split_once('`')
        {
            let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
            let mut out = format!("{what} `{name}`");
            if let Some(s) = suggest(name, expected.iter().copied()) {
                out.push_str(&format!("; did you mean `{s}`?"));
            }
            if expected.is_empty() {
                out.push_str("; this table takes no keys");
            } else {
                out.push_str(&format!(
                    " (expected one of: {})",
                    expected
                        .iter()
                        .map(|e| format!("`{e}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            return out;
        }
    }
    if let Some(rest) = message.strip_prefix("invalid type: ")
        && let Some((found, expected)) = rest.rsplit_once(", expected ")
    {
        return format!("expected {}, found {found}", plain_type(expected));
    }
    if let Some(rest) = message.strip_prefix("invalid value: ")
        && let Some((found, expected)) = rest.rsplit_once(", expected ")
    {
        return format!("expected {}, found {found}", plain_type(expected));
    }
    if let Some(rest) = message.strip_prefix("missing field `")
        && let Some((name, _)) = rest.split_once('`')
    {
        return format!("missing required key `{name}`");
    }
    message.to_string()
}

/// serde's Rust type names in words.
fn plain_type(t: &str) -> &str {
    match t {
        "f64" | "f32" => "a number",
        "i64" | "i32" | "u64" | "u32" | "usize" | "u8" | "u16" | "i8" | "i16" => "an integer",
        "a boolean" | "bool" => "`true` or `false`",
        other => other,
    }
}

/// Levenshtein distance (in characters).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The closest candidate to `name` if it is close enough to be a plausible typo (edit distance
/// at most a third of the longer length, at least 1; case-insensitive matches always count).
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let (ln, lc) = (name.to_ascii_lowercase(), c.to_ascii_lowercase());
        let prefix = ln.len().min(lc.len()) >= 3 && (ln.starts_with(&lc) || lc.starts_with(&ln));
        let d = if c.eq_ignore_ascii_case(name) {
            0
        } else if prefix {
            1
        } else {
            edit_distance(&name.to_ascii_lowercase(), &c.to_ascii_lowercase()).max(1)
        };
        let limit = (name.chars().count().max(c.chars().count()) / 3).max(1);
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

fn contains(a: &Range<usize>, b: &Range<usize>) -> bool {
    a.start <= b.start && b.end <= a.end
}

fn overlaps(a: &Range<usize>, b: &Range<usize>) -> bool {
    if b.is_empty() {
        return a.start <= b.start && b.start <= a.end;
    }
    a.start < b.end && b.start < a.end
}

/// Collects `(depth, span, path)` of every key and value in the document.
fn collect(v: &DeValue<'_>, prefix: &mut Vec<Seg>, out: &mut Vec<(Range<usize>, Vec<Seg>)>) {
    match v {
        DeValue::Table(t) => {
            for (k, val) in t.iter() {
                prefix.push(Seg::Key(k.get_ref().to_string()));
                out.push((k.span(), prefix.clone()));
                out.push((val.span(), prefix.clone()));
                collect(val.get_ref(), prefix, out);
                prefix.pop();
            }
        }
        DeValue::Array(a) => {
            for (i, val) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                out.push((val.span(), prefix.clone()));
                collect(val.get_ref(), prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// The key path an error span refers to: the deepest key or value containing the span; if
/// none does, the deepest one that overlaps it without lying inside it (e.g. a table header
/// for "missing key" errors); else the document.
pub fn path_at_span(text: &str, err: Range<usize>) -> KeyPath {
    if err.is_empty() {
        // serde reports keys missing from the document itself at 0..0
        return KeyPath::root();
    }
    let Ok(doc) = DeTable::parse(text) else {
        return KeyPath::root();
    };
    let root = DeValue::Table(doc.into_inner());
    let mut nodes = Vec::new();
    collect(&root, &mut Vec::new(), &mut nodes);
    let pick = |ok: &dyn Fn(&Range<usize>) -> bool| {
        nodes
            .iter()
            .filter(|(s, _)| ok(s))
            .max_by(|a, b| a.1.len().cmp(&b.1.len()).then(b.0.len().cmp(&a.0.len())))
            .map(|(_, p)| p.clone())
    };
    let hit =
        pick(&|s| contains(s, &err)).or_else(|| pick(&|s| overlaps(s, &err) && !contains(&err, s)));
    KeyPath(hit.unwrap_or_default())
}

/// The span of the value (or key) at `path`, or of the deepest existing ancestor.
pub fn span_of_path(text: &str, path: &KeyPath, key: bool) -> Option<Range<usize>> {
    let doc = DeTable::parse(text).ok()?;
    let root = DeValue::Table(doc.into_inner());
    let mut cur: Option<(Range<usize>, Range<usize>)> = None;
    let mut value = &root;
    for seg in &path.0 {
        let next = match (seg, value) {
            (Seg::Key(k), DeValue::Table(t)) => t
                .iter()
                .find(|(kk, _)| kk.get_ref().as_ref() == k.as_str())
                .map(|(kk, v)| (kk.span(), v)),
            (Seg::Index(i), DeValue::Array(a)) => a.get(*i).map(|v| (v.span(), v)),
            _ => None,
        };
        let Some((kspan, v)) = next else { break };
        cur = Some((kspan, v.span()));
        value = v.get_ref();
    }
    cur.map(|(k, v)| if key { k } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_and_suggestions() {
        assert_eq!(edit_distance("duratoin", "duration"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(
            suggest("duratoin", ["name", "duration", "bounds"]),
            Some("duration")
        );
        assert_eq!(suggest("xyz", ["name", "duration"]), None);
        assert_eq!(suggest("Q", ["q", "qd"]), Some("q"));
        assert_eq!(
            suggest("max_iterations", ["tol", "max_iter"]),
            Some("max_iter")
        );
    }

    #[test]
    fn paths_and_positions() {
        let text = "name = \"x\"\n\n[[phase]]\nduration = 1.0\n[phase.bounds]\n\"*_a\" = [0, 1]\n";
        let p = path_at_span(text, 33..36);
        assert_eq!(p.to_string(), "phase[0].duration");
        let s = span_of_path(text, &key_path!["phase", 0, "bounds", "*_a"], false).unwrap();
        assert_eq!(&text[s.clone()], "[0, 1]");
        assert_eq!(line_column(text, s.start), (6, 9));
        assert_eq!(
            key_path!["phase", 0, "bounds", "*_a"].to_string(),
            "phase[0].bounds.\"*_a\""
        );
        // a missing key falls back to its deepest ancestor
        let s = span_of_path(text, &key_path!["phase", 0, "nope"], false).unwrap();
        assert_eq!(&text[s], "[[phase]]");
    }

    #[test]
    fn serde_messages() {
        assert_eq!(
            improve_serde_message("unknown field `duratoin`, expected `duration` or `bounds`"),
            "unknown key `duratoin`; did you mean `duration`? (expected one of: `duration`, `bounds`)"
        );
        assert_eq!(
            improve_serde_message("missing field `model`"),
            "missing required key `model`"
        );
    }
}
