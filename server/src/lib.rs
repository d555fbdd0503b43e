//! hevlab's server: the HTTP application ([`app`]) and the command line ([`cli`]).
//!
//! The router is built here, apart from `main`, so tests drive it in-process with
//! `tower::ServiceExt::oneshot`.
#![warn(missing_docs)]

pub mod api;
pub mod cli;
pub mod error;
pub mod extract;
pub mod jobs;
pub mod jobs_api;
pub mod openapi;
pub mod optimize;
pub mod overrides;
pub mod store;
pub mod table;

use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use axum::response::Html;
use axum::routing::{get, post};
use axum::Router;
use jobs::{Jobs, JobsConfig};
use std::path::PathBuf;
use std::sync::Arc;
use tower_http::services::ServeDir;

/// Largest accepted request body. A vehicle document is about 2 KB; a custom drive cycle of a
/// few thousand rows fits easily.
pub const BODY_LIMIT_BYTES: usize = 1024 * 1024;

/// What the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// Folder of the built web bundle (`index.html`, `web.js`, `web_bg.wasm`).
    pub web_dir: PathBuf,
    /// Folder for server-side data: the job store (`jobs.sqlite3`).
    pub data_dir: PathBuf,
    /// The sizing jobs.
    pub jobs: Arc<Jobs>,
}

impl AppState {
    /// Creates `data_dir` if needed, opens the job store in it (queueing the jobs a previous
    /// server left unfinished) and starts the job workers.
    pub fn new(web_dir: PathBuf, data_dir: PathBuf, jobs: JobsConfig) -> Result<AppState, String> {
        std::fs::create_dir_all(&data_dir)
            .map_err(|e| format!("cannot create data dir {}: {e}", data_dir.display()))?;
        let jobs = Jobs::start(&data_dir, jobs)?;
        Ok(AppState {
            web_dir,
            data_dir,
            jobs,
        })
    }
}

/// The application: the JSON API under `/api`, the sizing jobs under `/optimize` (also
/// reachable as `/api/optimize`), and the web bundle for every other path.
///
/// When `web_dir` holds no `index.html`, every non-API path answers a short page saying how to
/// build the bundle.
pub fn app(state: AppState) -> Router {
    let optimize = || {
        Router::new()
            .route("/", post(jobs_api::submit).get(jobs_api::list))
            .route("/{id}", get(jobs_api::get_job).delete(jobs_api::cancel))
            .route("/{id}/events", get(jobs_api::events))
    };
    let api = Router::new()
        .route("/health", get(api::health))
        .route("/architectures", get(api::architectures))
        .route("/cycles", get(api::cycles))
        .route("/presets/{arch}", get(api::preset_doc))
        .route("/simulate", post(api::simulate))
        .route("/compare", get(api::compare_architectures))
        .route("/openapi.json", get(openapi::openapi_json))
        .route("/docs", get(openapi::docs_page))
        .nest("/optimize", optimize())
        .fallback(api_not_found);
    let router = Router::new()
        .nest("/api", api)
        .nest("/optimize", optimize())
        .with_state(state.clone());
    let router = if state.web_dir.join("index.html").is_file() {
        router.fallback_service(ServeDir::new(&state.web_dir))
    } else {
        router.fallback(missing_bundle)
    };
    router.layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
}

async fn api_not_found() -> error::ApiError {
    error::ApiError::Body {
        status: StatusCode::NOT_FOUND,
        kind: "not_found",
        message: "no such API endpoint".into(),
    }
}

async fn missing_bundle() -> (StatusCode, Html<&'static str>) {
    (StatusCode::NOT_FOUND, Html(MISSING_BUNDLE_PAGE))
}

const MISSING_BUNDLE_PAGE: &str = "<!doctype html>
<html lang=\"en\"><head><meta charset=\"utf-8\"><title>hevlab: web bundle not built</title></head>
<body style=\"font-family: sans-serif; max-width: 40em; margin: 4em auto\">
<h1>hevlab</h1>
<p>The server is running, but the web bundle has not been built.
Run <code>cargo xtask run</code> in the repository to build it and start the server with it.</p>
<p>The JSON API is available under <a href=\"/api/health\"><code>/api</code></a>.</p>
</body></html>
";
