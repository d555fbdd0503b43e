//! The HTTP API, driven in-process through `app(state)` with `tower::ServiceExt::oneshot`.

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use serde_json::{json, Value};
use server::{app, AppState};
use tower::ServiceExt;

fn state() -> AppState {
    // A web dir without a bundle: non-API paths answer the help page.
    AppState {
        web_dir: "does-not-exist".into(),
        data_dir: std::env::temp_dir(),
    }
}

async fn send(request: Request<Body>) -> (StatusCode, Value) {
    let response = app(state())
        .oneshot(request)
        .await
        .expect("the router never fails");
    let status = response.status();
    let bytes = axum::body::to_bytes(response.into_body(), usize::MAX)
        .await
        .expect("body");
    let value = serde_json::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&bytes)));
    (status, value)
}

async fn get(uri: &str) -> (StatusCode, Value) {
    send(Request::get(uri).body(Body::empty()).expect("request")).await
}

async fn post_json(uri: &str, body: impl Into<Body>) -> (StatusCode, Value) {
    let request = Request::post(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.into())
        .expect("request");
    send(request).await
}

#[tokio::test]
async fn health_is_ok() {
    let (status, body) = get("/api/health").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(body["status"], "ok");
}

#[tokio::test]
async fn architectures_lists_all_six_with_conventional_supported() {
    let (status, body) = get("/api/architectures").await;
    assert_eq!(status, StatusCode::OK);
    let list = body.as_array().expect("an array");
    assert_eq!(list.len(), 6);
    assert_eq!(list[0]["id"], "conventional");
    assert_eq!(list[0]["supported"], true);
    assert!(list.iter().any(|a| a["id"] == "two-mode-evt"));
}

#[tokio::test]
async fn cycles_lists_the_seven_builtins() {
    let (status, body) = get("/api/cycles").await;
    assert_eq!(status, StatusCode::OK);
    let ids: Vec<&str> = body
        .as_array()
        .expect("an array")
        .iter()
        .filter_map(|c| c["id"].as_str())
        .collect();
    assert_eq!(
        ids,
        ["ftp75", "udds", "hwfet", "us06", "sc03", "wltc3b", "nedc"]
    );
    let ftp = &body[0];
    assert!(
        ftp["duration_s"].as_f64().is_some_and(|d| d > 1800.0),
        "{ftp}"
    );
    assert!(
        ftp["distance_km"].as_f64().is_some_and(|d| d > 17.0),
        "{ftp}"
    );
}

#[tokio::test]
async fn preset_of_conventional_is_the_vehicle_document() {
    let (status, body) = get("/api/presets/conventional").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(body["mass_kg"], 1588.0);
    assert_eq!(body["architecture"], "conventional");
}

#[tokio::test]
async fn simulate_conventional_ftp75_burns_fuel() {
    let (status, body) = post_json(
        "/api/simulate",
        r#"{"arch": "conventional", "cycle": "ftp75"}"#,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert!(body["fuel_g"].as_f64().is_some_and(|g| g > 0.0), "{body}");
    assert!(body["energy_audit"]["residual_pct"].is_number(), "{body}");
    assert!(body.get("trace").is_none(), "no trace unless asked for");
}

#[tokio::test]
async fn simulate_returns_the_trace_when_asked() {
    let request =
        json!({"arch": "conventional", "cycle": "hwfet", "method": "kinematic", "trace": true});
    let (status, body) = post_json("/api/simulate", request.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert!(
        body["trace"]["time_s"]
            .as_array()
            .is_some_and(|t| t.len() > 100),
        "{}",
        body["trace"]
    );
}

#[tokio::test]
async fn vehicle_overrides_change_the_result() {
    let light = json!({"arch": "conventional", "cycle": "udds", "vehicle": {"mass_kg": 1200.0}});
    let heavy = json!({"arch": "conventional", "cycle": "udds", "vehicle": {"mass_kg": 2200.0}});
    let (s1, light) = post_json("/api/simulate", light.to_string()).await;
    let (s2, heavy) = post_json("/api/simulate", heavy.to_string()).await;
    assert_eq!((s1, s2), (StatusCode::OK, StatusCode::OK));
    assert!(
        light["fuel_g"].as_f64() < heavy["fuel_g"].as_f64(),
        "{light} vs {heavy}"
    );
}

#[tokio::test]
async fn invalid_mass_is_422_naming_mass_kg() {
    let request = json!({"arch": "conventional", "cycle": "ftp75", "vehicle": {"mass_kg": -5}});
    let (status, body) = post_json("/api/simulate", request.to_string()).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    let error = &body["error"];
    assert_eq!(error["kind"], "invalid_field");
    assert_eq!(error["field"], "mass_kg");
    assert_eq!(error["value"], "-5");
    assert!(
        error["allowed"].as_str().is_some_and(|a| !a.is_empty()),
        "{error}"
    );
    assert!(
        error["message"]
            .as_str()
            .is_some_and(|m| m.contains("mass_kg")),
        "{error}"
    );
}

#[tokio::test]
async fn unknown_vehicle_field_is_422_naming_its_path() {
    let request =
        json!({"arch": "conventional", "cycle": "ftp75", "vehicle": {"engine": {"power_kw": 1}}});
    let (status, body) = post_json("/api/simulate", request.to_string()).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(body["error"]["kind"], "unknown_field");
    assert_eq!(body["error"]["field"], "engine.power_kw");
}

#[tokio::test]
async fn malformed_json_is_400_with_a_json_error() {
    let (status, body) = post_json("/api/simulate", r#"{"arch": "conventional", "#).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert_eq!(body["error"]["kind"], "malformed_json");
    assert!(body["error"]["message"].is_string());
}

#[tokio::test]
async fn wrong_shape_is_422() {
    let (status, body) = post_json(
        "/api/simulate",
        r#"{"arch": "conventional", "cycle": "ftp75", "method": "fast"}"#,
    )
    .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(body["error"]["kind"], "invalid_body");
}

#[tokio::test]
async fn missing_content_type_is_415() {
    let request = Request::post("/api/simulate")
        .body(Body::from("{}"))
        .expect("request");
    let (status, body) = send(request).await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert_eq!(body["error"]["kind"], "unsupported_media_type");
}

#[tokio::test]
async fn oversized_body_is_413() {
    let padding = "x".repeat(server::BODY_LIMIT_BYTES + 1);
    let body = format!(r#"{{"arch": "conventional", "cycle": "ftp75", "pad": "{padding}"}}"#);
    let (status, body) = post_json("/api/simulate", body).await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
    assert_eq!(body["error"]["kind"], "payload_too_large");
}

#[tokio::test]
async fn unknown_arch_is_404_listing_the_known_ones() {
    let (status, body) =
        post_json("/api/simulate", r#"{"arch": "series", "cycle": "ftp75"}"#).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(body["error"]["kind"], "unknown_id");
    assert_eq!(body["error"]["value"], "series");
    assert!(body["error"]["known"]
        .as_array()
        .is_some_and(|k| k.iter().any(|id| id == "conventional")));
    let (status, _) = get("/api/presets/series").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn unknown_cycle_is_404() {
    let (status, body) = post_json(
        "/api/simulate",
        r#"{"arch": "conventional", "cycle": "ftp76"}"#,
    )
    .await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(body["error"]["value"], "ftp76");
}

#[tokio::test]
async fn unknown_api_path_is_a_json_404() {
    let (status, body) = get("/api/nope").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(body["error"]["kind"], "not_found");
}

#[tokio::test]
async fn without_a_bundle_the_page_says_how_to_build_it() {
    let response = app(state())
        .oneshot(Request::get("/").body(Body::empty()).expect("request"))
        .await
        .expect("response");
    let bytes = axum::body::to_bytes(response.into_body(), usize::MAX)
        .await
        .expect("body");
    assert!(String::from_utf8_lossy(&bytes).contains("cargo xtask run"));
}

#[tokio::test]
async fn serves_over_a_real_socket() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let server = tokio::spawn(async move { axum::serve(listener, app(state())).await });
    let mut stream = tokio::net::TcpStream::connect(addr).await.expect("connect");
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    stream
        .write_all(b"GET /api/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        .await
        .expect("write");
    let mut text = String::new();
    stream.read_to_string(&mut text).await.expect("read");
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    assert!(text.contains("\"ok\""), "{text}");
    server.abort();
}
