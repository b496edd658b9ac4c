//! The one error type of the core. No Python here: `py.rs` maps each variant onto the
//! Python hierarchy rooted at `refexp.RefexpError`.

/// What went wrong, with a message that names the offending input.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// The scene or a call argument is malformed (shapes, NaN, negative sizes, target, labels).
    #[error("{0}")]
    Input(String),
    /// A weights file is corrupt, of another format or version, or inconsistent.
    #[error("{0}")]
    Model(String),
    /// A scene file (JSON) does not follow the documented schema.
    #[error("{0}")]
    Scene(String),
}

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Shorthand for an [`Error::Input`] with a formatted message.
macro_rules! input_err {
    ($($arg:tt)*) => { $crate::error::Error::Input(format!($($arg)*)) };
}

/// Shorthand for an [`Error::Model`] with a formatted message.
macro_rules! model_err {
    ($($arg:tt)*) => { $crate::error::Error::Model(format!($($arg)*)) };
}

pub(crate) use input_err;
pub(crate) use model_err;
