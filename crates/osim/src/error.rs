//! Errors of the importer. Every error about the file names the element (a path such as
//! `/OpenSimDocument/Model/BodySet/objects/Body[r_humerus]/mass`) and its line.

use thiserror::Error;

/// Where in the source file: element path and 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// Element path, with `[name]` for named elements.
    pub path: String,
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (line {}, column {})",
            self.path, self.line, self.column
        )
    }
}

/// Why an import failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OsimError {
    /// The file is not well-formed XML.
    #[error("not an XML file: {message} (line {line}, column {column})")]
    NotXml {
        /// The XML parser's message.
        message: String,
        /// 1-based line.
        line: u32,
        /// 1-based column.
        column: u32,
    },
    /// Well-formed XML, but not an OpenSim 4.x model.
    #[error("not an OpenSim 4.x model: {0}")]
    NotAModel(String),
    /// A required element or attribute is missing.
    #[error("{at}: missing {what}")]
    Missing {
        /// Where it was expected.
        at: Location,
        /// What is missing.
        what: String,
    },
    /// A value could not be read.
    #[error("{at}: `{found}` is not {expected}")]
    BadValue {
        /// The element.
        at: Location,
        /// The text found.
        found: String,
        /// What was expected.
        expected: String,
    },
    /// A reference (socket, coordinate name, body) names nothing in the model.
    #[error("{at}: `{reference}` names no {kind} of the model")]
    MissingReference {
        /// The referring element.
        at: Location,
        /// The reference as written.
        reference: String,
        /// What kind of component it should name.
        kind: String,
    },
    /// The model uses something the importer cannot represent (not droppable: e.g. a joint type).
    #[error("{at}: {message}")]
    Unsupported {
        /// The element.
        at: Location,
        /// What is unsupported and why.
        message: String,
    },
    /// `strict` is set and the import produced warnings.
    #[error("strict import: {} warning(s), the first: {}", .0.len(), .0.first().map(|w| w.to_string()).unwrap_or_default())]
    Strict(Vec<crate::Warning>),
    /// The settings are invalid.
    #[error("invalid import settings: {0}")]
    Settings(String),
    /// The planar model cannot be built (names the element or coordinate).
    #[error("cannot build the planar model: {0}")]
    Planar(String),
    /// The built description does not validate (a bug or an unusual source).
    #[error("imported model does not validate: {0}")]
    Model(#[from] hilltop_body::ModelError),
}
