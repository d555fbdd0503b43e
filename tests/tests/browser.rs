//! End to end: the real `hevlab serve` binary serves the web bundle; headless Chromium loads
//! it, the wasm runs `sim-core` in the browser and the page shows the conventional vehicle's
//! urban fuel economy.
//!
//! Needs what `cargo xtask test` builds first (the binary and `web/dist`) and Chromium; a
//! missing piece fails the test with a message saying so. `HEVLAB_SKIP_BROWSER=1` skips it.

use hevlab_tests::{
    chromium, hevlab_bin, http_get, skip_browser, text_of_testid, web_dir, workspace_root, Server,
};
use std::process::Command;
use std::time::Duration;

const CHROMIUM_TIMEOUT: Duration = Duration::from_secs(90);

#[test]
fn home_page_shows_urban_mpg_computed_in_the_browser() {
    if skip_browser() {
        return;
    }
    let server = Server::start(&hevlab_bin(), &web_dir());
    let url = format!("{}/", server.url);

    // Virtual time lets the page load and run its wasm before the DOM is dumped.
    let dom = chromium(
        &url,
        &["--virtual-time-budget=15000", "--dump-dom"],
        CHROMIUM_TIMEOUT,
    );
    let urban = text_of_testid(&dom, "urban-mpg")
        .unwrap_or_else(|| panic!("no data-testid=\"urban-mpg\" in the page; DOM:\n{dom}"));
    let mpg: f64 = urban
        .parse()
        .unwrap_or_else(|_| panic!("urban-mpg holds `{urban}`, not a number"));
    assert!(
        (10.0..=60.0).contains(&mpg),
        "urban mpg {mpg} is outside 10..=60"
    );
    // The browser (sim-core in wasm) and the server (sim-core native) must agree.
    let native = native_urban_mpg();
    assert!(
        (mpg - native).abs() <= 0.051,
        "browser shows {mpg} mpg, the native CLI computes {native:.3} mpg"
    );
    assert!(
        dom.contains("data-testid=\"arch\""),
        "the architecture picker is missing"
    );
    assert!(
        text_of_testid(&dom, "error").is_none(),
        "the page shows an error:\n{dom}"
    );

    let artifacts = workspace_root().join("tests").join("artifacts");
    std::fs::create_dir_all(&artifacts)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", artifacts.display()));
    let shot = artifacts.join("home.png");
    let _ = std::fs::remove_file(&shot);
    chromium(
        &url,
        &[
            "--virtual-time-budget=15000",
            "--window-size=1280,720",
            &format!("--screenshot={}", shot.display()),
        ],
        CHROMIUM_TIMEOUT,
    );
    assert!(
        shot.is_file(),
        "chromium wrote no screenshot to {}",
        shot.display()
    );
}

/// The page's run (FTP-75, kinematic, the preset) and `hevlab simulate` give the same trace,
/// bit for bit: their digests (FNV-1a over every channel) are equal.
#[test]
fn the_browsers_run_has_the_servers_trace_digest() {
    if skip_browser() {
        return;
    }
    let server = Server::start(&hevlab_bin(), &web_dir());
    for arch in [
        "conventional",
        "strong-c-isg",
        "one-mode-evt",
        "two-mode-evt",
    ] {
        let url = format!("{}/?arch={arch}", server.url);
        let dom = chromium(
            &url,
            &["--virtual-time-budget=15000", "--dump-dom"],
            CHROMIUM_TIMEOUT,
        );
        let browser = text_of_testid(&dom, "run-digest")
            .unwrap_or_else(|| panic!("{arch}: no data-testid=\"run-digest\"; DOM:\n{dom}"));
        let out = Command::new(hevlab_bin())
            .args(["simulate", "--arch", arch, "--cycle", "ftp75", "--json"])
            .output()
            .expect("hevlab runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let native: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
        assert_eq!(
            native["trace_digest"].as_str(),
            Some(browser.as_str()),
            "{arch}: the browser's FTP-75 trace differs from the server's"
        );
    }
}

/// `hevlab fuel-economy --arch conventional --json`'s `urban.mpg`.
fn native_urban_mpg() -> f64 {
    native_report("conventional")["urban"]["mpg"]
        .as_f64()
        .expect("urban.mpg")
}

/// `hevlab fuel-economy --arch ARCH --json`.
fn native_report(arch: &str) -> serde_json::Value {
    let out = Command::new(hevlab_bin())
        .args(["fuel-economy", "--arch", arch, "--json"])
        .output()
        .expect("hevlab runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON report")
}

/// The `data-value` attribute (every digit) of the element with `data-testid="{id}"`.
fn exact_value_of_testid(dom: &str, id: &str) -> Option<String> {
    let marker = format!("data-testid=\"{id}\"");
    let at = dom.find(&marker)?;
    let start = dom[..at].rfind('<')?;
    let end = at + dom[at..].find('>')?;
    let value = dom[start..end].split("data-value=\"").nth(1)?;
    Some(value[..value.find('"')?].to_string())
}

/// The same inputs give the same numbers in the browser (sim-core compiled to WebAssembly) and
/// on the server (native): a hybrid's urban, highway and composite mpg agree to the last digit
/// the JSON carries.
#[test]
fn a_hybrids_mpg_in_the_browser_equals_the_servers_to_the_last_digit() {
    if skip_browser() {
        return;
    }
    let server = Server::start(&hevlab_bin(), &web_dir());
    for arch in ["strong-c-isg", "two-mode-evt"] {
        let url = format!("{}/?arch={arch}", server.url);
        let dom = chromium(
            &url,
            &["--virtual-time-budget=30000", "--dump-dom"],
            CHROMIUM_TIMEOUT,
        );
        let native = native_report(arch);
        for key in ["urban", "highway", "composite"] {
            let browser = exact_value_of_testid(&dom, &format!("{key}-mpg")).unwrap_or_else(|| {
                panic!("{arch}: no data-value on data-testid=\"{key}-mpg\"; DOM:\n{dom}")
            });
            let server_json = native[key]["mpg"].to_string();
            assert_eq!(
                browser, server_json,
                "{arch} {key}: the browser computes {browser} mpg, the server {server_json}"
            );
        }
    }
}

#[test]
fn the_bundle_is_served_with_wasm_content_type() {
    if skip_browser() {
        return;
    }
    let server = Server::start(&hevlab_bin(), &web_dir());
    let wasm = http_get(&server.addr, "/web_bg.wasm").expect("GET /web_bg.wasm");
    assert_eq!(wasm.status, 200);
    assert_eq!(wasm.header("content-type"), Some("application/wasm"));
    let page = http_get(&server.addr, "/").expect("GET /");
    assert_eq!(page.status, 200);
    assert!(
        page.body.contains("./web.js"),
        "index.html does not load web.js:\n{}",
        page.body
    );
}
