//! The JSON API under `/api`.

use crate::error::ApiError;
use crate::extract::ApiJson;
use crate::overrides;
use axum::extract::Path;
use axum::Json;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::cycles::BUILTIN;
use sim_core::presets::preset;
use sim_core::sim::{simulate as run_simulation, Method, SimOptions};
use sim_core::{ArchId, Cycle, VehicleDoc};

/// `GET /api/health`.
#[derive(Debug, Serialize, Deserialize)]
pub struct Health {
    /// Always `ok` while the server answers.
    pub status: String,
    /// The server's version.
    pub version: String,
}

/// `GET /api/health`: liveness and version.
pub async fn health() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
    })
}

/// One entry of `GET /api/architectures`.
#[derive(Debug, Serialize, Deserialize)]
pub struct Architecture {
    /// Id used in requests, e.g. `conventional`.
    pub id: String,
    /// Human-readable name.
    pub name: String,
    /// Whether this build can simulate it (has a preset vehicle).
    pub supported: bool,
}

/// `GET /api/architectures`: every architecture and whether it can be simulated yet.
pub async fn architectures() -> Json<Vec<Architecture>> {
    Json(
        ArchId::ALL
            .iter()
            .map(|a| Architecture {
                id: a.as_str().into(),
                name: a.name().into(),
                supported: preset(*a).is_ok(),
            })
            .collect(),
    )
}

/// One entry of `GET /api/cycles`.
#[derive(Debug, Serialize, Deserialize)]
pub struct CycleInfo {
    /// Id used in requests, e.g. `ftp75`.
    pub id: String,
    /// Human-readable name.
    pub name: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Distance, km.
    pub distance_km: f64,
}

/// `GET /api/cycles`: the built-in drive cycles.
pub async fn cycles() -> Result<Json<Vec<CycleInfo>>, ApiError> {
    let mut out = Vec::with_capacity(BUILTIN.len());
    for builtin in &BUILTIN {
        // A built-in cycle that fails to load is a bug in the build, not the client's fault.
        let cycle = Cycle::builtin(builtin.id).map_err(ApiError::internal)?;
        out.push(CycleInfo {
            id: builtin.id.into(),
            name: builtin.name.into(),
            duration_s: cycle.duration_s(),
            distance_km: cycle.distance_m() / 1000.0,
        });
    }
    Ok(Json(out))
}

/// `GET /api/presets/{arch}`: the preset vehicle document of an architecture.
pub async fn preset_doc(Path(arch): Path<String>) -> Result<Json<VehicleDoc>, ApiError> {
    Ok(Json(preset(ArchId::parse(&arch)?)?))
}

/// Body of `POST /api/simulate`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// Architecture id.
    pub arch: String,
    /// Built-in cycle id.
    pub cycle: String,
    /// `kinematic` (default) or `dynamic`.
    #[serde(default)]
    pub method: Option<Method>,
    /// Partial overrides merged into the preset by field name.
    #[serde(default)]
    pub vehicle: Option<Value>,
    /// Whether to return the per-step trace (as `trace`, one array per channel).
    #[serde(default)]
    pub trace: bool,
}

/// `POST /api/simulate`: one run; answers the run summary, plus `trace` if asked for.
pub async fn simulate(ApiJson(request): ApiJson<SimulateRequest>) -> Result<Json<Value>, ApiError> {
    let arch = ArchId::parse(&request.arch)?;
    let cycle = Cycle::builtin(&request.cycle)?;
    let base = preset(arch)?;
    let vehicle = match &request.vehicle {
        Some(changes) => overrides::apply(&base, changes)?,
        None => base,
    };
    let defaults = SimOptions::default();
    let options = SimOptions {
        method: request.method.unwrap_or(defaults.method),
        record_trace: request.trace,
        ..defaults
    };
    // A run is CPU-bound for milliseconds to seconds: keep it off the async workers.
    let result = tokio::task::spawn_blocking(move || run_simulation(&vehicle, &cycle, &options))
        .await
        .map_err(ApiError::internal)??;
    let mut body = serde_json::to_value(&result.summary).map_err(ApiError::internal)?;
    if let (Some(trace), Value::Object(map)) = (&result.trace, &mut body) {
        map.insert(
            "trace".into(),
            serde_json::to_value(trace).map_err(ApiError::internal)?,
        );
    }
    Ok(Json(body))
}
