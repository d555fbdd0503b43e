//! Invalid results are refused by the command line (exit 3, the reasons on stderr) unless
//! `--allow-invalid`, and flagged by the HTTP API (`valid: false` and the reasons).

use axum::body::Body;
use axum::http::{Request, StatusCode};
use serde_json::{json, Value};
use server::jobs::JobsConfig;
use server::{app, AppState};
use std::process::{Command, Output};
use tower::ServiceExt;

fn hevlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hevlab"))
        .args(args)
        .output()
        .expect("hevlab runs")
}

/// The one-mode EVT with a 1 N·m MG1: it cannot drive FTP-75 (demand unmet for minutes).
fn weak_mg1_file() -> std::path::PathBuf {
    let out = hevlab(&["preset", "--arch", "one-mode-evt"]);
    let mut doc: Value = serde_json::from_slice(&out.stdout).expect("preset JSON");
    doc["hybrid"]["generator"]["rated_torque_nm"] = json!(1.0);
    let path = std::env::temp_dir().join(format!("hevlab-validity-{}.json", std::process::id()));
    std::fs::write(&path, doc.to_string()).expect("write");
    path
}

#[test]
fn the_cli_refuses_an_invalid_run_and_prints_it_flagged_when_allowed() {
    let file = weak_mg1_file();
    let f = file.to_str().expect("utf-8 path");
    let refused = hevlab(&["simulate", "--vehicle", f, "--cycle", "ftp75", "--json"]);
    assert_eq!(refused.status.code(), Some(3));
    assert!(
        refused.stdout.is_empty(),
        "no figures printed for an invalid run"
    );
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("demand_unmet"), "{stderr}");
    assert!(stderr.contains("--allow-invalid"), "{stderr}");

    let allowed = hevlab(&[
        "simulate",
        "--vehicle",
        f,
        "--cycle",
        "ftp75",
        "--json",
        "--allow-invalid",
    ]);
    assert!(allowed.status.success());
    let v: Value = serde_json::from_slice(&allowed.stdout).expect("JSON");
    assert_eq!(v["validity"]["valid"], json!(false));
    assert!(v["validity"]["violations"][0]["kind"].is_string());

    let table = hevlab(&["fuel-economy", "--vehicle", f, "--allow-invalid"]);
    assert!(table.status.success());
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("INVALID"), "{text}");
    let _ = std::fs::remove_file(&file);
}

#[test]
fn a_valid_run_exits_zero() {
    let out = hevlab(&[
        "simulate",
        "--arch",
        "conventional",
        "--cycle",
        "hwfet",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["validity"]["valid"], json!(true));
}

#[tokio::test]
async fn the_api_answers_an_invalid_run_with_valid_false_and_the_reasons() {
    let dir = std::env::temp_dir().join(format!("hevlab-validity-http-{}", std::process::id()));
    let state = AppState::new(
        "does-not-exist".into(),
        dir.clone(),
        JobsConfig {
            workers: 0,
            queue: 1,
            eval_threads: 1,
        },
    )
    .expect("state");
    let body = json!({
        "arch": "one-mode-evt",
        "cycle": "ftp75",
        "vehicle": {"hybrid": {"generator": {"rated_torque_nm": 1.0}}}
    });
    let response = app(state)
        .oneshot(
            Request::post("/api/simulate")
                .header("content-type", "application/json")
                .body(Body::from(body.to_string()))
                .expect("request"),
        )
        .await
        .expect("router");
    assert_eq!(response.status(), StatusCode::OK);
    let bytes = axum::body::to_bytes(response.into_body(), 1 << 24)
        .await
        .expect("body");
    let v: Value = serde_json::from_slice(&bytes).expect("JSON");
    assert_eq!(v["valid"], json!(false));
    let reasons = v["validity"]["violations"].as_array().expect("violations");
    assert!(reasons.iter().any(|r| r["kind"] == "demand_unmet"));
    assert!(reasons.iter().all(|r| r["message"].is_string()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_performance_table_shows_the_rated_and_the_sustained_figures() {
    let out = hevlab(&["performance", "--arch", "strong-c-isg"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("rated (SOC 0.60)"), "{text}");
    assert!(text.contains("sustained (SOC 0.52)"), "{text}");
    let json: Value = serde_json::from_slice(
        &hevlab(&["performance", "--arch", "strong-c-isg", "--json"]).stdout,
    )
    .expect("JSON");
    // The table's 0-96 km/h is the report's, to its two decimals, in both columns.
    let line = text
        .lines()
        .find(|l| l.starts_with("0-96 km/h"))
        .expect("a 0-96 km/h row");
    let rated = format!("{:.2} s", json["t_0_96_kph_s"].as_f64().expect("rated"));
    let sustained = format!(
        "{:.2} s",
        json["sustained"]["t_0_96_kph_s"]
            .as_f64()
            .expect("sustained")
    );
    assert!(line.contains(&rated) && line.contains(&sustained), "{line}");
}
