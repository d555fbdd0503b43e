//! Named, timed steps and the commands they run.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Why a task stopped: the step that failed and what went wrong.
#[derive(Debug)]
pub struct Failure {
    /// Name of the failing step, as printed in the progress lines.
    pub step: String,
    /// What went wrong, in words a user can act on.
    pub message: String,
}

/// Result of a step.
pub type Result<T> = std::result::Result<T, Failure>;

/// Records each step's name and duration for the final summary.
#[derive(Default)]
pub struct Steps {
    done: Vec<(String, Duration)>,
}

impl Steps {
    /// Runs `body` as the step `name`: prints a header, times it, records it.
    pub fn step<T>(&mut self, name: &str, body: impl FnOnce(&Ctx) -> Result<T>) -> Result<T> {
        println!("\n==> {name}");
        let started = Instant::now();
        let ctx = Ctx {
            step: name.to_string(),
        };
        let out = body(&ctx);
        let took = started.elapsed();
        match &out {
            Ok(_) => println!("<== {name}: ok ({:.1} s)", took.as_secs_f64()),
            Err(_) => println!("<== {name}: FAILED ({:.1} s)", took.as_secs_f64()),
        }
        self.done.push((name.to_string(), took));
        out
    }

    /// Prints the timing table.
    pub fn print_summary(&self, what: &str) {
        let total: Duration = self.done.iter().map(|(_, d)| *d).sum();
        println!("\nxtask {what}: step timings");
        for (name, took) in &self.done {
            println!("  {:>7.1} s  {name}", took.as_secs_f64());
        }
        println!("  {:>7.1} s  total", total.as_secs_f64());
    }
}

/// What a step's body knows about itself: enough to build a [`Failure`].
pub struct Ctx {
    step: String,
}

impl Ctx {
    /// A failure of this step.
    pub fn fail(&self, message: impl Into<String>) -> Failure {
        Failure {
            step: self.step.clone(),
            message: message.into(),
        }
    }

    /// Runs `cmd` with inherited output; a non-zero exit is a failure of this step.
    pub fn run(&self, cmd: &mut Command) -> Result<()> {
        let shown = show(cmd);
        println!("$ {shown}");
        let status = cmd
            .status()
            .map_err(|e| self.fail(format!("cannot start `{shown}`: {e}")))?;
        if status.success() {
            Ok(())
        } else {
            Err(self.fail(format!("`{shown}` exited with {status}")))
        }
    }
}

impl Ctx {
    /// Runs `cmd` like [`Ctx::run`], echoing its stdout line by line, and returns that stdout.
    pub fn run_capture(&self, cmd: &mut Command) -> Result<String> {
        use std::io::{BufRead, BufReader};
        let shown = show(cmd);
        println!("$ {shown}");
        let mut child = cmd
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| self.fail(format!("cannot start `{shown}`: {e}")))?;
        let mut out = String::new();
        if let Some(stdout) = child.stdout.take() {
            for line in BufReader::new(stdout).lines() {
                let line = line.map_err(|e| self.fail(format!("reading `{shown}`: {e}")))?;
                println!("{line}");
                out.push_str(&line);
                out.push('\n');
            }
        }
        let status = child
            .wait()
            .map_err(|e| self.fail(format!("waiting for `{shown}`: {e}")))?;
        if status.success() {
            Ok(out)
        } else {
            Err(self.fail(format!("`{shown}` exited with {status}")))
        }
    }
}

/// Runs `cmd` quietly and returns its trimmed stdout if it succeeded.
pub fn output_of(cmd: &mut Command) -> Option<String> {
    let out = cmd.stderr(Stdio::null()).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// A command line as text, for progress lines and messages.
fn show(cmd: &Command) -> String {
    let mut text = cmd.get_program().to_string_lossy().into_owned();
    for arg in cmd.get_args() {
        text.push(' ');
        text.push_str(&arg.to_string_lossy());
    }
    text
}

/// The `cargo` that runs this xtask (cargo sets `CARGO` for what it runs).
pub fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

/// Paths of the workspace.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The workspace root (the folder of the root `Cargo.toml`).
    pub root: PathBuf,
    /// Cargo's target folder (`CARGO_TARGET_DIR` or `<root>/target`).
    pub target: PathBuf,
}

impl Layout {
    /// The layout of the workspace this xtask belongs to.
    pub fn discover() -> Layout {
        let xtask_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let root = xtask_dir.parent().unwrap_or(xtask_dir).to_path_buf();
        let target = match std::env::var_os("CARGO_TARGET_DIR") {
            Some(dir) => root.join(dir),
            None => root.join("target"),
        };
        Layout { root, target }
    }

    /// The web bundle's output folder, served by `hevlab serve`.
    pub fn dist(&self) -> PathBuf {
        self.root.join("web").join("dist")
    }

    /// The `hevlab` binary of a cargo profile folder (`debug` or `release`).
    pub fn hevlab_bin(&self, profile_dir: &str) -> PathBuf {
        self.target
            .join(profile_dir)
            .join(format!("hevlab{}", std::env::consts::EXE_SUFFIX))
    }
}
