//! A JSON extractor whose rejections are [`ApiError`]s, so malformed bodies get the same error
//! format as every other failure, and a wrong or unknown field is named by its path.

use crate::error::ApiError;
use axum::extract::{FromRequest, Request};
use serde::de::DeserializeOwned;
use serde_json::Value;

/// Like [`axum::Json`], but rejects with an [`ApiError`]: 400 malformed, 415 wrong content type,
/// 413 too large, 422 wrong shape (`invalid_body` with the field's path) or unknown key
/// (`unknown_field` with its path and the keys allowed there).
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        // Syntax, content type and size first (axum's rejections), then the shape, with paths.
        let axum::Json(value) = axum::Json::<Value>::from_request(req, state).await?;
        from_value(value).map(ApiJson)
    }
}

/// Decodes `value` as a `T`, naming the path of the first wrong or unknown field.
pub fn from_value<T: DeserializeOwned>(value: Value) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let message = e.inner().to_string();
        let path = if path == "." { String::new() } else { path };
        match unknown_field(&message) {
            Some((name, known)) => ApiError::UnknownField {
                scope: "request",
                // serde_path_to_error's path already ends with the unknown key.
                field: if path.is_empty() {
                    name
                } else if path == name || path.ends_with(&format!(".{name}")) {
                    path
                } else {
                    format!("{path}.{name}")
                },
                known,
            },
            None => ApiError::InvalidBody {
                message: if path.is_empty() {
                    message
                } else {
                    format!("{path}: {message}")
                },
                field: path,
            },
        }
    })
}

/// Reads serde's `unknown field `x`, expected one of `a`, `b`` message: the name and the
/// expected names.
fn unknown_field(message: &str) -> Option<(String, Vec<String>)> {
    let rest = message.strip_prefix("unknown field `")?;
    let (name, rest) = rest.split_once('`')?;
    let known = rest
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    Some((name.to_string(), known))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;
    use serde_json::json;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        min: Option<f64>,
        max: Option<f64>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        arch: String,
        #[serde(default)]
        bound: Option<Inner>,
    }

    #[test]
    fn unknown_nested_field_names_its_path_and_the_known_keys() {
        let Err(ApiError::UnknownField { field, known, .. }) =
            from_value::<Outer>(json!({"arch": "x", "bound": {"maxx": 1}}))
        else {
            panic!("expected an unknown-field error");
        };
        assert_eq!(field, "bound.maxx");
        assert_eq!(known, ["min", "max"]);
    }

    #[test]
    fn unknown_top_level_field_is_named() {
        let Err(ApiError::UnknownField { field, known, .. }) =
            from_value::<Outer>(json!({"arch": "x", "grdi": [2, 2]}))
        else {
            panic!("expected an unknown-field error");
        };
        assert_eq!(field, "grdi");
        assert_eq!(known, ["arch", "bound"]);
    }

    #[test]
    fn wrong_type_names_the_field() {
        let Err(ApiError::InvalidBody { field, message }) =
            from_value::<Outer>(json!({"arch": "x", "bound": {"min": "low"}}))
        else {
            panic!("expected an invalid-body error");
        };
        assert_eq!(field, "bound.min");
        assert!(message.starts_with("bound.min: invalid type"), "{message}");
    }
}
