//! The error of the writers and of other non-input failures (a directory that cannot be
//! created, a file that cannot be written, a table with columns of different lengths, a bad
//! `hilltop curves` parameter file). Its `Display` is the message alone; the cause, if any, is
//! its [`std::error::Error::source`], so `{:#}` of an `anyhow::Error` made from it reads
//! `message: cause`.

/// A failure with a message and an optional cause.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// A message alone.
    #[error("{0}")]
    Message(String),
    /// A message with its cause (an I/O or serialization error, or a nested [`OutputError`]).
    #[error("{message}")]
    Caused {
        /// What failed.
        message: String,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Another library's error, as it is (same message and cause).
    #[error(transparent)]
    Other(Box<dyn std::error::Error + Send + Sync>),
}

macro_rules! from_other {
    ($($t:ty),*) => {$(
        impl From<$t> for OutputError {
            fn from(e: $t) -> Self {
                OutputError::Other(Box::new(e))
            }
        }
    )*};
}
from_other!(
    std::io::Error,
    serde_json::Error,
    toml::ser::Error,
    hilltop_muscle::MuscleError
);

/// Results of the writers.
pub type Result<T, E = OutputError> = std::result::Result<T, E>;

/// Attaches a message to an error (or to a `None`), making an [`OutputError`].
pub trait Context<T> {
    /// With a fixed message.
    fn context<M: Into<String>>(self, message: M) -> Result<T>;
    /// With a message computed only on failure.
    fn with_context<F: FnOnce() -> String>(self, message: F) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context<M: Into<String>>(self, message: M) -> Result<T> {
        self.map_err(|e| OutputError::Caused {
            message: message.into(),
            source: Box::new(e),
        })
    }
    fn with_context<F: FnOnce() -> String>(self, message: F) -> Result<T> {
        self.map_err(|e| OutputError::Caused {
            message: message(),
            source: Box::new(e),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context<M: Into<String>>(self, message: M) -> Result<T> {
        self.ok_or_else(|| OutputError::Message(message.into()))
    }
    fn with_context<F: FnOnce() -> String>(self, message: F) -> Result<T> {
        self.ok_or_else(|| OutputError::Message(message()))
    }
}

/// `return Err(OutputError::Message(format!(...)))`.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::OutputError::Message(format!($($arg)*)))
    };
}
pub(crate) use bail;
