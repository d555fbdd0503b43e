//! Partial vehicle overrides: `{"mass_kg": 1700, "engine": {"peak_power_w": 110000}}` merged
//! into a preset by field name, then validated as a whole document.

use crate::error::ApiError;
use serde_json::{Map, Value};
use sim_core::VehicleDoc;

/// Merges `overrides` (a JSON object) into `base` and validates the result.
///
/// Objects merge key by key, recursively; any other value replaces the preset's. A key the
/// preset does not have is an [`ApiError::UnknownField`] naming its dotted path; an
/// out-of-range value is the validator's `invalid_field` error.
pub fn apply(base: &VehicleDoc, overrides: &Value) -> Result<VehicleDoc, ApiError> {
    let mut doc = serde_json::to_value(base).map_err(ApiError::internal)?;
    match (&mut doc, overrides) {
        (Value::Object(into), Value::Object(from)) => merge(into, from, "")?,
        (_, Value::Null) => return Ok(base.clone()),
        _ => {
            return Err(ApiError::Body {
                status: axum::http::StatusCode::UNPROCESSABLE_ENTITY,
                kind: "invalid_body",
                message: "`vehicle` must be an object of fields to override".into(),
            })
        }
    }
    Ok(VehicleDoc::from_json(&doc.to_string())?)
}

fn merge(
    into: &mut Map<String, Value>,
    from: &Map<String, Value>,
    prefix: &str,
) -> Result<(), ApiError> {
    for (key, value) in from {
        let path = format!("{prefix}{key}");
        match (into.get_mut(key), value) {
            (None, _) => {
                return Err(ApiError::UnknownField {
                    scope: "vehicle",
                    field: path,
                    known: into.keys().cloned().collect(),
                })
            }
            (Some(Value::Object(inner)), Value::Object(value)) => {
                merge(inner, value, &format!("{path}."))?
            }
            (Some(slot), value) => *slot = value.clone(),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;
    use sim_core::presets::preset;
    use sim_core::ArchId;

    fn base() -> VehicleDoc {
        preset(ArchId::Conventional).expect("the conventional preset exists")
    }

    #[test]
    fn nested_override_changes_only_that_field() {
        let doc = apply(
            &base(),
            &json!({"mass_kg": 1700.0, "final_drive": {"ratio": 4.5}}),
        )
        .expect("valid");
        assert_eq!(doc.mass_kg, 1700.0);
        assert_eq!(doc.final_drive.ratio, 4.5);
        assert_eq!(doc.final_drive.efficiency, base().final_drive.efficiency);
    }

    #[test]
    fn unknown_key_names_its_path() {
        let Err(ApiError::UnknownField { field, known, .. }) =
            apply(&base(), &json!({"engine": {"power_kw": 1}}))
        else {
            panic!("expected an unknown-field error");
        };
        assert_eq!(field, "engine.power_kw");
        assert!(known.iter().any(|k| k == "peak_power_w"), "{known:?}");
    }

    #[test]
    fn out_of_range_value_names_the_field() {
        let Err(ApiError::Sim(e)) = apply(&base(), &json!({"mass_kg": -1.0})) else {
            panic!("expected a validation error");
        };
        assert_eq!(e.field(), Some("mass_kg"));
    }
}
