//! Helpers for hevlab's end-to-end tests: find the built artifacts, run `hevlab serve` on a free
//! port, talk HTTP/1.1 to it, and run headless Chromium.
//!
//! The tests need what `cargo xtask test` builds before it runs them: the `hevlab` binary
//! (`HEVLAB_BIN`, default `target/debug/hevlab`) and the web bundle (`HEVLAB_WEB_DIR`, default
//! `web/dist`). A missing piece is a test failure that says to run `cargo xtask test`; the only
//! way to skip is `HEVLAB_SKIP_BROWSER=1`.
#![warn(missing_docs)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Chromium as installed by Debian's `chromium` package.
pub const CHROMIUM: &str = "/usr/bin/chromium";

/// The workspace root (parent of this crate's folder).
pub fn workspace_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.parent().unwrap_or(here).to_path_buf()
}

/// Whether the user asked to skip the browser tests with `HEVLAB_SKIP_BROWSER=1`.
pub fn skip_browser() -> bool {
    let skip = std::env::var("HEVLAB_SKIP_BROWSER").is_ok_and(|v| v == "1");
    if skip {
        eprintln!("HEVLAB_SKIP_BROWSER=1: skipping the browser test");
    }
    skip
}

/// The `hevlab` binary: `HEVLAB_BIN` (relative to the workspace root), else
/// `<target>/debug/hevlab`. Panics with what to run
/// if it is missing.
pub fn hevlab_bin() -> PathBuf {
    let bin = match std::env::var_os("HEVLAB_BIN") {
        Some(path) => workspace_root().join(path),
        None => {
            let target = std::env::var_os("CARGO_TARGET_DIR")
                .map(|t| workspace_root().join(t))
                .unwrap_or_else(|| workspace_root().join("target"));
            target
                .join("debug")
                .join(format!("hevlab{}", std::env::consts::EXE_SUFFIX))
        }
    };
    assert!(
        bin.is_file(),
        "the hevlab binary {} is missing: run `cargo xtask test` (it builds the server before the tests), \
         or set HEVLAB_BIN, or skip with HEVLAB_SKIP_BROWSER=1",
        bin.display()
    );
    bin
}

/// The built web bundle: `HEVLAB_WEB_DIR` (relative to the workspace root), else `web/dist`. Panics with what to run if it has
/// no `web_bg.wasm`.
pub fn web_dir() -> PathBuf {
    let dir = std::env::var_os("HEVLAB_WEB_DIR")
        .map(|dir| workspace_root().join(dir))
        .unwrap_or_else(|| workspace_root().join("web").join("dist"));
    assert!(
        dir.join("web_bg.wasm").is_file() && dir.join("index.html").is_file(),
        "no web bundle in {}: run `cargo xtask test` (it builds the bundle before the tests), \
         or skip with HEVLAB_SKIP_BROWSER=1",
        dir.display()
    );
    dir
}

/// A fresh, empty temporary folder (removed by the caller or left for the OS to clean).
pub fn fresh_temp_dir(label: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!("hevlab-{label}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir
}

/// A running `hevlab serve`, stopped when dropped.
pub struct Server {
    child: Child,
    /// Base URL, e.g. `http://127.0.0.1:40123`.
    pub url: String,
    /// `host:port` the server listens on.
    pub addr: String,
    data_dir: PathBuf,
}

impl Server {
    /// Starts `bin serve` on a free port with `web_dir`, and waits until `/api/health` answers.
    pub fn start(bin: &Path, web_dir: &Path) -> Server {
        let data_dir = fresh_temp_dir("data");
        let mut child = Command::new(bin)
            .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
            .arg(&data_dir)
            .arg("--web-dir")
            .arg(web_dir)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
        let stdout = child.stdout.take().expect("stdout is piped");
        let mut lines = BufReader::new(stdout).lines();
        // The server prints `hevlab listening on http://127.0.0.1:PORT/` once it has bound.
        let url = loop {
            match lines.next() {
                Some(Ok(line)) => {
                    if let Some(url) = line.split("listening on ").nth(1) {
                        break url.trim().trim_end_matches('/').to_string();
                    }
                }
                _ => {
                    let status = child.wait();
                    panic!("hevlab serve exited before listening: {status:?}");
                }
            }
        };
        // Keep draining stdout so the server never blocks on a full pipe.
        std::thread::spawn(move || lines.for_each(drop));
        let addr = url.trim_start_matches("http://").to_string();
        let server = Server {
            child,
            url,
            addr,
            data_dir,
        };
        server.wait_healthy(Duration::from_secs(30));
        server
    }

    fn wait_healthy(&self, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        loop {
            match http_get(&self.addr, "/api/health") {
                Ok(resp) if resp.status == 200 && resp.body.contains("\"ok\"") => return,
                other if Instant::now() > deadline => {
                    panic!("/api/health did not answer ok in {timeout:?}: {other:?}")
                }
                _ => std::thread::sleep(Duration::from_millis(100)),
            }
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.data_dir);
    }
}

/// A plain HTTP response.
#[derive(Debug)]
pub struct Response {
    /// Status code.
    pub status: u16,
    /// Header lines, lower-cased names: `content-type: application/wasm`.
    pub headers: Vec<String>,
    /// Body as text (lossy).
    pub body: String,
}

impl Response {
    /// The value of header `name` (lower case), if present.
    pub fn header(&self, name: &str) -> Option<&str> {
        let prefix = format!("{name}:");
        self.headers
            .iter()
            .find_map(|h| h.strip_prefix(&prefix).map(str::trim))
    }
}

/// `GET path` over HTTP/1.1 with `Connection: close`.
pub fn http_get(addr: &str, path: &str) -> std::io::Result<Response> {
    let mut stream = TcpStream::connect(addr)?;
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )?;
    let mut raw = Vec::new();
    stream.read_to_end(&mut raw)?;
    let text = String::from_utf8_lossy(&raw);
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    let mut head_lines = head.lines();
    let status = head_lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let headers = head_lines
        .map(|l| match l.split_once(':') {
            Some((name, value)) => format!("{}:{value}", name.to_ascii_lowercase()),
            None => l.to_string(),
        })
        .collect();
    Ok(Response {
        status,
        headers,
        body: body.to_string(),
    })
}

/// Runs headless Chromium on `url` with extra `args` (e.g. `--dump-dom`) and a fresh profile;
/// returns its stdout. Panics (with stderr) if it fails or takes longer than `timeout`.
pub fn chromium(url: &str, args: &[&str], timeout: Duration) -> String {
    assert!(
        Path::new(CHROMIUM).is_file(),
        "{CHROMIUM} is missing: run `cargo xtask test` (it installs Chromium), or skip with HEVLAB_SKIP_BROWSER=1"
    );
    let profile = fresh_temp_dir("chromium");
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {CHROMIUM}: {e}"));
    let mut stdout = child.stdout.take().expect("stdout is piped");
    let mut stderr = child.stderr.take().expect("stderr is piped");
    let out_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        s
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let deadline = Instant::now() + timeout;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(100)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
        }
    };
    let out = out_reader.join().unwrap_or_default();
    let err = err_reader.join().unwrap_or_default();
    let _ = std::fs::remove_dir_all(&profile);
    match status {
        Some(s) if s.success() => out,
        Some(s) => panic!("chromium exited with {s}; stderr:\n{err}"),
        None => panic!("chromium took longer than {timeout:?}; stderr:\n{err}"),
    }
}

/// The text inside the first element with `data-testid="{id}"` in a DOM dump, tags stripped.
pub fn text_of_testid(dom: &str, id: &str) -> Option<String> {
    let marker = format!("data-testid=\"{id}\"");
    let after = &dom[dom.find(&marker)? + marker.len()..];
    let inner = &after[after.find('>')? + 1..];
    let end = inner.find("</")?;
    let mut text = String::new();
    let mut in_tag = false;
    for c in inner[..end].chars() {
        match c {
            '<' => in_tag = true,
            '>' => in_tag = false,
            c if !in_tag => text.push(c),
            _ => {}
        }
    }
    Some(text.trim().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_text_of_a_test_id() {
        let dom = r#"<td><span data-testid="urban-mpg">22.4</span> mpg</td>"#;
        assert_eq!(text_of_testid(dom, "urban-mpg").as_deref(), Some("22.4"));
        assert_eq!(text_of_testid(dom, "highway-mpg"), None);
    }
}
