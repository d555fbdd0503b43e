//! The `hevlab` command line, run as a process.

use serde_json::Value;
use std::process::{Command, Output};

fn hevlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hevlab"))
        .args(args)
        .output()
        .expect("hevlab runs")
}

fn stdout_json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

fn stderr_of_failure(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "expected a failure; stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    stderr
}

fn temp_file(name: &str, contents: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("hevlab-cli-{}-{name}", std::process::id()));
    std::fs::write(&path, contents).expect("write temp file");
    path
}

#[test]
fn fuel_economy_json_has_every_figure() {
    let report = stdout_json(&hevlab(&[
        "fuel-economy",
        "--arch",
        "conventional",
        "--json",
    ]));
    for key in [
        "urban.mpg",
        "urban.mpg_unadjusted",
        "urban.l_per_100km",
        "highway.mpg",
        "highway.mpg_unadjusted",
        "highway.l_per_100km",
        "composite.mpg",
        "composite.l_per_100km",
    ] {
        let (group, field) = key.split_once('.').expect("dotted");
        let value = report[group][field]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} missing in {report}"));
        assert!(value > 0.0, "{key} = {value}");
    }
}

#[test]
fn fuel_economy_table_has_units() {
    let out = hevlab(&["fuel-economy", "--arch", "conventional"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.lines()
            .any(|l| l.starts_with("urban.mpg ") && l.ends_with(" mpg")),
        "{text}"
    );
    assert!(text.contains("L/100 km"), "{text}");
}

#[test]
fn simulate_writes_a_trace_csv() {
    let trace = std::env::temp_dir().join(format!("hevlab-cli-{}-trace.csv", std::process::id()));
    let trace_arg = trace.to_string_lossy().into_owned();
    let summary = stdout_json(&hevlab(&[
        "simulate",
        "--arch",
        "conventional",
        "--cycle",
        "hwfet",
        "--json",
        "--trace-csv",
        &trace_arg,
    ]));
    assert!(
        summary["fuel_g"].as_f64().is_some_and(|g| g > 0.0),
        "{summary}"
    );
    assert!(
        summary["energy_audit"]["residual_pct"].is_number(),
        "{summary}"
    );
    let csv = std::fs::read_to_string(&trace).expect("trace written");
    assert!(csv.lines().count() > 100, "short trace");
    let _ = std::fs::remove_file(trace);
}

#[test]
fn simulate_reads_a_cycle_file() {
    let cycle = temp_file("cycle.csv", "time_s,speed_kph\n0,0\n10,36\n20,36\n30,0\n");
    let summary = stdout_json(&hevlab(&[
        "simulate",
        "--arch",
        "conventional",
        "--cycle-file",
        &cycle.to_string_lossy(),
        "--json",
    ]));
    assert!(
        summary["distance_km"].as_f64().is_some_and(|d| d > 0.1),
        "{summary}"
    );
    let _ = std::fs::remove_file(cycle);
}

#[test]
fn preset_output_is_a_vehicle_file_the_cli_accepts() {
    let out = hevlab(&["preset", "--arch", "conventional"]);
    assert!(out.status.success());
    let path = temp_file("vehicle.json", &String::from_utf8_lossy(&out.stdout));
    let report = stdout_json(&hevlab(&[
        "performance",
        "--vehicle",
        &path.to_string_lossy(),
        "--json",
    ]));
    assert!(
        report["top_speed_kph"].as_f64().is_some_and(|v| v > 100.0),
        "{report}"
    );
    let _ = std::fs::remove_file(path);
}

#[test]
fn unknown_arch_fails_and_lists_the_known_ones() {
    let stderr = stderr_of_failure(&hevlab(&["fuel-economy", "--arch", "series"]));
    assert!(
        stderr.contains("series") && stderr.contains("conventional"),
        "{stderr}"
    );
}

#[test]
fn unknown_cycle_fails_cleanly() {
    let stderr = stderr_of_failure(&hevlab(&[
        "simulate",
        "--arch",
        "conventional",
        "--cycle",
        "ftp76",
    ]));
    assert!(
        stderr.contains("ftp76") && stderr.contains("ftp75"),
        "{stderr}"
    );
}

#[test]
fn missing_vehicle_file_fails_naming_it() {
    let stderr = stderr_of_failure(&hevlab(&[
        "performance",
        "--vehicle",
        "/nonexistent/vehicle.json",
    ]));
    assert!(stderr.contains("/nonexistent/vehicle.json"), "{stderr}");
}

#[test]
fn invalid_vehicle_fails_naming_the_field() {
    let out = hevlab(&["preset", "--arch", "conventional"]);
    let mut doc: Value = serde_json::from_slice(&out.stdout).expect("preset is JSON");
    doc["mass_kg"] = Value::from(-5.0);
    let path = temp_file("bad-vehicle.json", &doc.to_string());
    let stderr = stderr_of_failure(&hevlab(&[
        "fuel-economy",
        "--vehicle",
        &path.to_string_lossy(),
    ]));
    assert!(stderr.contains("mass_kg"), "{stderr}");
    let _ = std::fs::remove_file(path);
}

#[test]
fn bad_cycle_file_fails_naming_the_line() {
    let cycle = temp_file("bad-cycle.csv", "time_s,speed_kph\n0,0\n1,-5\n");
    let stderr = stderr_of_failure(&hevlab(&[
        "simulate",
        "--arch",
        "conventional",
        "--cycle-file",
        &cycle.to_string_lossy(),
    ]));
    assert!(stderr.contains("line 3"), "{stderr}");
    let _ = std::fs::remove_file(cycle);
}

#[test]
fn unknown_method_fails() {
    let stderr = stderr_of_failure(&hevlab(&[
        "fuel-economy",
        "--arch",
        "conventional",
        "--method",
        "fast",
    ]));
    assert!(stderr.contains("fast"), "{stderr}");
}
