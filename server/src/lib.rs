//! hevlab's server: the HTTP application ([`app`]) and the command line ([`cli`]).
//!
//! The router is built here, apart from `main`, so tests drive it in-process with
//! `tower::ServiceExt::oneshot`.
#![warn(missing_docs)]

pub mod api;
pub mod cli;
pub mod error;
pub mod extract;
pub mod overrides;
pub mod table;

use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use axum::response::Html;
use axum::routing::{get, post};
use axum::Router;
use std::path::PathBuf;
use tower_http::services::ServeDir;

/// Largest accepted request body. A vehicle document is about 2 KB; a custom drive cycle of a
/// few thousand rows fits easily.
pub const BODY_LIMIT_BYTES: usize = 1024 * 1024;

/// What the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// Folder of the built web bundle (`index.html`, `web.js`, `web_bg.wasm`).
    pub web_dir: PathBuf,
    /// Folder for server-side data (the job store, later). Created by `hevlab serve`.
    pub data_dir: PathBuf,
}

/// The application: the JSON API under `/api` and the web bundle for every other path.
///
/// When `web_dir` holds no `index.html`, every non-API path answers a short page saying how to
/// build the bundle.
pub fn app(state: AppState) -> Router {
    let api = Router::new()
        .route("/health", get(api::health))
        .route("/architectures", get(api::architectures))
        .route("/cycles", get(api::cycles))
        .route("/presets/{arch}", get(api::preset_doc))
        .route("/simulate", post(api::simulate))
        .fallback(api_not_found);
    let router = Router::new().nest("/api", api);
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
