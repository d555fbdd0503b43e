//! The JSON API under `/api`.

use crate::error::{ApiError, ErrorEnvelope};
use crate::extract::ApiJson;
use crate::overrides;
use axum::extract::Path;
use axum::Json;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::analysis::compare::{compare, CompareRow};
use sim_core::cycles::BUILTIN;
use sim_core::presets::preset;
use sim_core::sim::{simulate as run_simulation, Method, SimOptions};
use sim_core::{ArchId, Cycle, VehicleDoc};
use std::sync::OnceLock;
use utoipa::ToSchema;

/// `GET /api/health`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// Always `ok` while the server answers.
    pub status: String,
    /// The server's version.
    pub version: String,
}

/// `GET /api/health`: liveness and version.
#[utoipa::path(get, path = "/api/health", tag = "api", responses((status = 200, body = Health)))]
pub async fn health() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
    })
}

/// One entry of `GET /api/architectures`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Architecture {
    /// Id used in requests, e.g. `conventional`.
    pub id: String,
    /// Human-readable name.
    pub name: String,
    /// Whether this build can simulate it (has a preset vehicle).
    pub supported: bool,
}

/// `GET /api/architectures`: every architecture and whether it can be simulated yet.
#[utoipa::path(
    get,
    path = "/api/architectures",
    tag = "api",
    responses((status = 200, body = Vec<Architecture>))
)]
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
#[derive(Debug, Serialize, Deserialize, ToSchema)]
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
#[utoipa::path(get, path = "/api/cycles", tag = "api", responses((status = 200, body = Vec<CycleInfo>)))]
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
#[utoipa::path(
    get,
    path = "/api/presets/{arch}",
    tag = "api",
    params(("arch" = String, Path, description = "Architecture id, e.g. `strong-c-isg`")),
    responses(
        (status = 200, description = "The vehicle document (see `hevlab preset`)", body = Object),
        (status = 404, body = ErrorEnvelope),
    )
)]
pub async fn preset_doc(Path(arch): Path<String>) -> Result<Json<VehicleDoc>, ApiError> {
    Ok(Json(preset(ArchId::parse(&arch)?)?))
}

/// Body of `POST /api/simulate`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// Architecture id.
    #[schema(example = "conventional")]
    pub arch: String,
    /// Built-in cycle id.
    #[schema(example = "ftp75")]
    pub cycle: String,
    /// `kinematic` (default) or `dynamic`.
    #[serde(default)]
    #[schema(value_type = Option<crate::optimize::SimMethodSchema>)]
    pub method: Option<Method>,
    /// Partial overrides merged into the preset by field name.
    #[serde(default)]
    #[schema(value_type = Option<Object>, example = json!({"mass_kg": 1700}))]
    pub vehicle: Option<Value>,
    /// Whether to return the per-step trace (as `trace`, one array per channel).
    #[serde(default)]
    pub trace: bool,
}

/// `POST /api/simulate`: one run; answers the run summary, plus `trace` if asked for.
#[utoipa::path(
    post,
    path = "/api/simulate",
    tag = "api",
    request_body = SimulateRequest,
    responses(
        (status = 200, description = "Run summary (fuel, distance, trace error, energy audit), plus `trace`", body = Object),
        (status = 400, body = ErrorEnvelope),
        (status = 404, body = ErrorEnvelope),
        (status = 422, body = ErrorEnvelope),
    )
)]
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
    if let Value::Object(map) = &mut body {
        // The run's validity is in `validity`; `valid` repeats its verdict at the top so that a
        // client cannot miss it.
        map.insert("valid".into(), Value::Bool(result.summary.validity.valid));
        if let Some(trace) = &result.trace {
            map.insert(
                "trace".into(),
                serde_json::to_value(trace).map_err(ApiError::internal)?,
            );
        }
    }
    Ok(Json(body))
}

/// One row of `GET /api/compare` (the paper's Table 1, computed) with the paper's values.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CompareEntry {
    /// Architecture id.
    pub arch: String,
    /// Urban (FTP-75) label mpg, mean over the initial-SOC cases for hybrids.
    pub urban_mpg: f64,
    /// Gain over the conventional vehicle, %.
    pub urban_gain_pct: f64,
    /// Highway (HWFET) label mpg.
    pub highway_mpg: f64,
    /// Gain, %.
    pub highway_gain_pct: f64,
    /// Composite (55/45) label mpg.
    pub composite_mpg: f64,
    /// Gain, %.
    pub composite_gain_pct: f64,
    /// Urban mpg, charge-sustaining corrected.
    pub urban_mpg_charge_sustaining: f64,
    /// 0-96 km/h under the performance rule (battery assisting from the rated SOC), s.
    pub t_0_96_kph_s: f64,
    /// 0-96 km/h sustained (from the SOC floor), s; absent for the conventional vehicle.
    pub t_0_96_kph_s_sustained: Option<f64>,
    /// The paper's values.
    pub paper: PaperTable1,
    /// Every run and test behind the row is valid.
    pub valid: bool,
    /// Why not, one line each (empty when valid).
    pub violations: Vec<String>,
}

/// The paper's Table 1 row.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
pub struct PaperTable1 {
    /// Urban mpg.
    pub urban_mpg: f64,
    /// Highway mpg.
    pub highway_mpg: f64,
    /// Composite mpg.
    pub composite_mpg: f64,
    /// 0-96 km/h, s.
    pub t_0_96_kph_s: f64,
}

impl From<CompareRow> for CompareEntry {
    fn from(r: CompareRow) -> Self {
        CompareEntry {
            arch: r.arch.as_str().into(),
            urban_mpg: r.urban_mpg,
            urban_gain_pct: r.urban_gain_pct,
            highway_mpg: r.highway_mpg,
            highway_gain_pct: r.highway_gain_pct,
            composite_mpg: r.composite_mpg,
            composite_gain_pct: r.composite_gain_pct,
            urban_mpg_charge_sustaining: r.urban_mpg_charge_sustaining,
            t_0_96_kph_s: r.t_0_96_kph_s,
            t_0_96_kph_s_sustained: r.t_0_96_kph_s_sustained,
            valid: r.validity.valid,
            violations: r.validity.lines(),
            paper: PaperTable1 {
                urban_mpg: r.paper[0],
                highway_mpg: r.paper[1],
                composite_mpg: r.paper[2],
                t_0_96_kph_s: r.paper[3],
            },
        }
    }
}

/// The paper's Table 1 computed with the kinematic method, once per process.
pub fn compare_table() -> Result<&'static [CompareEntry], sim_core::SimError> {
    static TABLE: OnceLock<Vec<CompareEntry>> = OnceLock::new();
    if let Some(t) = TABLE.get() {
        return Ok(t);
    }
    let rows = compare(Method::Kinematic)?;
    Ok(TABLE.get_or_init(|| rows.into_iter().map(CompareEntry::from).collect()))
}

/// `GET /api/compare`: the paper's Table 1 computed (every architecture's urban, highway and
/// composite mpg, gains over the conventional vehicle, 0-96 km/h), beside the paper's values.
#[utoipa::path(
    get,
    path = "/api/compare",
    tag = "api",
    responses((status = 200, body = Vec<CompareEntry>))
)]
pub async fn compare_architectures() -> Result<Json<Vec<CompareEntry>>, ApiError> {
    // Computed once (about a second); later calls return the cached table.
    let table = tokio::task::spawn_blocking(compare_table)
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(table.to_vec()))
}
