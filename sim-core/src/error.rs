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
    /// A document lacks a required field.
    MissingField {
        /// Dotted path of the field, e.g. `hybrid.battery.capacity_ah`.
        field: String,
        /// What the field must hold, e.g. `a number in 0.5..=500`.
        expected: String,
    },
    /// A document has a key its schema does not know.
    UnknownField {
        /// Dotted path of the key, e.g. `engine.power_kw`.
        field: String,
        /// The keys allowed at that level.
        known: Vec<String>,
    },
    /// Several problems of one document, in document order (never fewer than two; a single
    /// problem is reported as itself).
    Document {
        /// What was checked, e.g. `vehicle document`.
        what: String,
        /// Every problem found.
        errors: Vec<SimError>,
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

    /// The field path this error refers to, if it refers to one (for a
    /// [`SimError::Document`], the first problem's).
    pub fn field(&self) -> Option<&str> {
        match self {
            SimError::InvalidField { field, .. }
            | SimError::MissingField { field, .. }
            | SimError::UnknownField { field, .. } => Some(field),
            SimError::Document { errors, .. } => errors.first().and_then(SimError::field),
            _ => None,
        }
    }

    /// Every problem this error stands for: a [`SimError::Document`]'s list, otherwise itself.
    pub fn errors(&self) -> &[SimError] {
        match self {
            SimError::Document { errors, .. } => errors,
            other => std::slice::from_ref(other),
        }
    }

    /// The problems of a document as one error: `None` for none, the problem itself for one, a
    /// [`SimError::Document`] for more (nested lists are flattened).
    pub fn from_errors(what: impl Into<String>, errors: Vec<SimError>) -> Option<SimError> {
        let mut flat = Vec::with_capacity(errors.len());
        for e in errors {
            match e {
                SimError::Document { errors, .. } => flat.extend(errors),
                other => flat.push(other),
            }
        }
        match flat.len() {
            0 => None,
            1 => flat.pop(),
            _ => Some(SimError::Document {
                what: what.into(),
                errors: flat,
            }),
        }
    }
}

/// A number as text without binary-rounding noise: rounded to 12 significant digits, then
/// printed in the shortest form that reads back the same (`0.2 + 0.01` prints `0.21`, not
/// `0.21000000000000002`). For bounds computed from other fields; values given by a user print
/// as given.
pub fn fmt_number(x: f64) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    // `-0` reads as a surprise in a range; the bound means 0.
    if rounded == 0.0 {
        return "0".into();
    }
    rounded.to_string()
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
            SimError::MissingField { field, expected } => {
                write!(f, "missing field `{field}` (expected {expected})")
            }
            SimError::UnknownField { field, known } => {
                write!(f, "unknown field `{field}` (known: {})", known.join(", "))
            }
            SimError::Document { what, errors } => {
                write!(f, "{what}: {} problems", errors.len())?;
                for e in errors {
                    write!(f, "\n  - {e}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for SimError {}

/// Result alias used throughout `sim-core`.
pub type Result<T> = std::result::Result<T, SimError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_without_binary_noise() {
        assert_eq!(fmt_number(0.2 + 0.01), "0.21");
        assert_eq!(fmt_number(0.52 + 0.01), "0.53");
        assert_eq!(fmt_number(10e3), "10000");
        assert_eq!(fmt_number(-50.0), "-50");
        assert_eq!(fmt_number(0.003), "0.003");
        assert_eq!(fmt_number(1.0 / 3.0), "0.333333333333");
        assert_eq!(fmt_number(-0.0), "0");
    }

    #[test]
    fn one_problem_is_itself_and_several_are_a_list_in_order() {
        let a = SimError::invalid("mass_kg", -5, "300..=10000");
        let b = SimError::MissingField {
            field: "hybrid.battery.capacity_ah".into(),
            expected: "a number".into(),
        };
        assert_eq!(SimError::from_errors("doc", vec![]), None);
        assert_eq!(
            SimError::from_errors("doc", vec![a.clone()]),
            Some(a.clone())
        );
        let both = SimError::from_errors("doc", vec![a.clone(), b.clone()]).unwrap();
        assert_eq!(both.errors(), [a.clone(), b.clone()]);
        assert_eq!(both.field(), Some("mass_kg"));
        assert_eq!(
            both.to_string(),
            "doc: 2 problems\n  - invalid value for `mass_kg`: -5 (allowed: 300..=10000)\n  \
             - missing field `hybrid.battery.capacity_ah` (expected a number)"
        );
        let nested = SimError::from_errors("doc", vec![both, a.clone()]).unwrap();
        assert_eq!(nested.errors().len(), 3);
    }
}
