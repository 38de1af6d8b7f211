//! Error types. Every message names what was wrong and what was expected.

use thiserror::Error;

/// A model description that cannot be parsed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ParseError {
    /// TOML syntax or schema error, with 1-based line and column when known.
    #[error("model file, line {line}, column {column}: {message}")]
    Toml {
        /// 1-based line (0 if unknown).
        line: usize,
        /// 1-based column (0 if unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// The description could not be written as TOML.
    #[error("cannot write model as TOML: {0}")]
    Serialize(String),
}

impl ParseError {
    pub(crate) fn from_toml(text: &str, e: toml::de::Error) -> Self {
        let (line, column) = match e.span() {
            Some(span) => line_column(text, span.start),
            None => (0, 0),
        };
        ParseError::Toml {
            line,
            column,
            message: e.message().trim().to_string(),
        }
    }
}

/// 1-based line and column of byte offset `pos` in `text`.
pub(crate) fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(pos, |i| pos - i - 1) + 1;
    (line, column)
}

/// A model description that parses but does not describe a valid model.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A value out of its allowed range.
    #[error("{what}: found {found}, expected {expected}")]
    Invalid {
        /// Where (e.g. "body `thigh`: mass").
        what: String,
        /// The offending value.
        found: String,
        /// What is allowed.
        expected: String,
        /// The value's key path in the model file (`body[0].mass`: `[Key("body"), Index(0),
        /// Key("mass")]`), so readers can point at its line; empty when it is no entry of the
        /// file (e.g. the mass matrix).
        at: Vec<FieldStep>,
    },
    /// A name that refers to nothing.
    #[error("{context}: unknown {kind} `{name}` (known: {known})")]
    UnknownName {
        /// "body", "coordinate", ...
        kind: &'static str,
        /// The unknown name.
        name: String,
        /// Where it was used.
        context: String,
        /// The names that exist.
        known: String,
    },
    /// Two items with the same name.
    #[error("duplicate {kind} name `{name}`: names must be unique")]
    Duplicate {
        /// "body", "coordinate", ...
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A structural problem of the joint tree.
    #[error("joint tree: {0}")]
    Tree(String),
}

/// One step of a key path in a model file's TOML (a path has nothing else: keys and indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldStep {
    /// A table key (`body`, `mass`).
    Key(&'static str),
    /// An array index (the `0` of `body[0]`).
    Index(usize),
}

/// A checked value's name in messages and its key path in the file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Field {
    pub what: String,
    pub at: Vec<FieldStep>,
}

impl From<String> for Field {
    fn from(what: String) -> Self {
        Field {
            what,
            at: Vec::new(),
        }
    }
}

impl From<&str> for Field {
    fn from(what: &str) -> Self {
        what.to_string().into()
    }
}

impl ModelError {
    pub(crate) fn invalid(
        field: impl Into<Field>,
        found: impl Into<String>,
        expected: impl Into<String>,
    ) -> Self {
        let f = field.into();
        ModelError::Invalid {
            what: f.what,
            found: found.into(),
            expected: expected.into(),
            at: f.at,
        }
    }
}

/// Errors of the f64 simulation-side functions.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// An input slice has the wrong length.
    #[error("{what}: length {found}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The required length.
        expected: usize,
    },
    /// The mass matrix is not positive definite (a massless chain, or non-finite state).
    #[error(
        "mass matrix is not positive definite at this state (massless or inertia-free chain, or non-finite q); smallest diagonal entry {min_diagonal}"
    )]
    SingularMassMatrix {
        /// Smallest diagonal entry of M, for diagnosis.
        min_diagonal: f64,
    },
}

/// Errors of the polynomial path fitter.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum FitError {
    /// Bad settings or ranges.
    #[error("polynomial fit: {0}")]
    Invalid(String),
    /// The sampled geometry returned a non-finite length.
    #[error("polynomial fit: geometry returned non-finite length {value} at q = {at:?}")]
    NonFinite {
        /// The value.
        value: f64,
        /// Where.
        at: Vec<f64>,
    },
    /// The least-squares problem is rank deficient (too few samples for the degree).
    #[error(
        "polynomial fit: least-squares matrix is rank deficient ({samples} samples, {terms} terms); use more samples or a lower degree"
    )]
    RankDeficient {
        /// Number of samples.
        samples: usize,
        /// Number of polynomial terms.
        terms: usize,
    },
}

/// Errors of the .sto/.mot reader.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum StoError {
    /// Malformed file content.
    #[error("storage file, line {line}: {message}")]
    Parse {
        /// 1-based line.
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A requested column does not exist.
    #[error("storage file has no column `{0}`")]
    MissingColumn(String),
}

/// Parsing or validation failure of a model file.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LoadError {
    /// The TOML does not parse into a description.
    #[error(transparent)]
    Parse(#[from] ParseError),
    /// The description is not a valid model.
    #[error(transparent)]
    Model(#[from] ModelError),
}
