//! The one error type of `sim-core`.
//!
//! Every variant names what was wrong precisely enough for a user to fix it: a field path with
//! its value and the allowed range, or a line number of a file. The server maps these to HTTP
//! 4xx bodies and the command line prints them; nothing here captures a backtrace, so building
//! an error is cheap even where `RUST_BACKTRACE=1` is set.

use serde::Serialize;
use std::fmt;

/// Errors produced by `sim-core`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum SimError {
    /// A parameter is outside its physical or supported range.
    InvalidField {
        /// Dotted path of the field, e.g. `engine.idle_speed_rpm`.
        field: String,
        /// The offending value as text.
        value: String,
        /// The allowed range or set, e.g. `> 0` or `0.005..=0.03`.
        allowed: String,
    },
    /// A document could not be parsed (syntax, unknown key, wrong type).
    Parse {
        /// What was being parsed, e.g. `vehicle document`.
        what: String,
        /// 1-based line of the problem, when known.
        line: Option<usize>,
        /// Human-readable description.
        message: String,
    },
    /// An identifier (architecture, cycle, map) is not known.
    UnknownId {
        /// What kind of thing was looked up, e.g. `cycle`.
        kind: String,
        /// The identifier given.
        id: String,
        /// The identifiers that exist.
        known: Vec<String>,
    },
    /// The request is valid but this build of hevlab does not model it yet.
    Unsupported {
        /// What is not supported.
        what: String,
    },
}

impl SimError {
    /// Shorthand for [`SimError::InvalidField`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        SimError::InvalidField {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// The field path this error refers to, if it refers to one.
    pub fn field(&self) -> Option<&str> {
        match self {
            SimError::InvalidField { field, .. } => Some(field),
            _ => None,
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidField {
                field,
                value,
                allowed,
            } => {
                write!(
                    f,
                    "invalid value for `{field}`: {value} (allowed: {allowed})"
                )
            }
            SimError::Parse {
                what,
                line: Some(line),
                message,
            } => {
                write!(f, "cannot parse {what}: line {line}: {message}")
            }
            SimError::Parse {
                what,
                line: None,
                message,
            } => write!(f, "cannot parse {what}: {message}"),
            SimError::UnknownId { kind, id, known } => {
                write!(f, "unknown {kind} `{id}` (known: {})", known.join(", "))
            }
            SimError::Unsupported { what } => write!(f, "not supported yet: {what}"),
        }
    }
}

impl std::error::Error for SimError {}

/// Pushes an [`SimError::InvalidField`] for `{prefix}.{name}` (just `name` for an empty prefix)
/// unless `value` is finite and within `lo..=hi`. Used by every document's `validate`.
pub(crate) fn check_prefixed(
    errors: &mut Vec<SimError>,
    prefix: &str,
    name: &str,
    value: f64,
    lo: f64,
    hi: f64,
) {
    if !(value.is_finite() && value >= lo && value <= hi) {
        let field = if prefix.is_empty() {
            name.to_string()
        } else {
            format!("{prefix}.{name}")
        };
        errors.push(SimError::invalid(field, value, format!("{lo}..={hi}")));
    }
}

/// Result alias used throughout `sim-core`.
pub type Result<T> = std::result::Result<T, SimError>;
