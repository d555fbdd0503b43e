//! The `hevlab` command line: reports from `sim-core` as tables or JSON, and `serve`.

use crate::{app, table, AppState};
use clap::{Args, Parser, Subcommand};
use serde::Serialize;
use sim_core::analysis::{fuel_economy, performance};
use sim_core::cycles::parse_csv;
use sim_core::presets::preset;
use sim_core::sim::{simulate, Method, SimOptions};
use sim_core::{ArchId, Cycle, SimError, VehicleDoc};
use std::fmt;
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// hevlab: hybrid-electric powertrain design. Simulates the vehicles of Liao et al. on standard
/// drive cycles.
#[derive(Debug, Parser)]
#[command(name = "hevlab", version)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// EPA fuel economy: urban (FTP-75), highway (HWFET) and the 55/45 composite.
    FuelEconomy {
        /// The vehicle.
        #[command(flatten)]
        vehicle: VehicleArgs,
        /// Simulation method.
        #[arg(long, default_value = "kinematic", value_name = "kinematic|dynamic")]
        method: Method,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Acceleration, top speed and gradeability at full pedal.
    Performance {
        /// The vehicle.
        #[command(flatten)]
        vehicle: VehicleArgs,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// One drive-cycle run: fuel, distance, trace error and the energy audit.
    Simulate(SimulateArgs),
    /// Print an architecture's preset vehicle document (edit a copy, pass it with `--vehicle`).
    Preset {
        /// Architecture id.
        #[arg(long, value_name = "ID")]
        arch: ArchId,
    },
    /// Serve the JSON API and the web app.
    Serve(ServeArgs),
}

/// Which vehicle: an architecture's preset, or a document from a file.
#[derive(Debug, Args)]
pub struct VehicleArgs {
    /// Architecture id: conventional, b-isg, mild-c-isg, strong-c-isg, one-mode-evt, two-mode-evt.
    #[arg(long, value_name = "ID", required_unless_present = "vehicle")]
    pub arch: Option<ArchId>,
    /// A complete vehicle document (JSON) to use instead of the preset.
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
}

/// Options of `hevlab simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The vehicle.
    #[command(flatten)]
    pub vehicle: VehicleArgs,
    /// Built-in cycle id: ftp75, udds, hwfet, us06, sc03, wltc3b, nedc.
    #[arg(
        long,
        value_name = "ID",
        required_unless_present = "cycle_file",
        conflicts_with = "cycle_file"
    )]
    pub cycle: Option<String>,
    /// A drive cycle CSV (`time_s` plus `speed_kph` or `speed_mps`, optional `grade_pct`).
    #[arg(long, value_name = "FILE")]
    pub cycle_file: Option<PathBuf>,
    /// Simulation method.
    #[arg(long, default_value = "kinematic", value_name = "kinematic|dynamic")]
    pub method: Method,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the per-step trace to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub trace_csv: Option<PathBuf>,
}

/// Options of `hevlab serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on (port 0 picks a free port; the address is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Folder for server data (created if missing).
    #[arg(long, default_value = ".hevlab-data")]
    pub data_dir: PathBuf,
    /// Folder of the built web bundle (`cargo xtask run` builds it).
    #[arg(long, env = "HEVLAB_WEB_DIR", default_value = "web/dist")]
    pub web_dir: PathBuf,
}

/// Why a command failed; printed as `error: ...` with exit status 1.
#[derive(Debug)]
pub enum CliError {
    /// A `sim-core` error about the inputs given on the command line.
    Sim(SimError),
    /// A `sim-core` error about the contents of a file.
    InFile {
        /// The file.
        path: PathBuf,
        /// What is wrong in it.
        error: SimError,
    },
    /// A file could not be read or written, or the server could not start.
    Io {
        /// What was being done, e.g. `cannot read`.
        action: String,
        /// The underlying error.
        error: std::io::Error,
    },
    /// Inputs that contradict each other.
    Usage(String),
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Sim(e) => write!(f, "{e}"),
            CliError::InFile { path, error } => write!(f, "{}: {error}", path.display()),
            CliError::Io { action, error } => write!(f, "{action}: {error}"),
            CliError::Usage(message) => f.write_str(message),
        }
    }
}

impl From<SimError> for CliError {
    fn from(e: SimError) -> Self {
        CliError::Sim(e)
    }
}

/// Parses the command line, runs it, and maps failures to a message and exit status 1.
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Runs one parsed command.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::FuelEconomy {
            vehicle,
            method,
            json,
        } => {
            let doc = load_vehicle(&vehicle)?;
            let report = fuel_economy(&doc, method)?;
            let title = format!(
                "Fuel economy of {} ({} method, EPA-adjusted mpg in US gallons)",
                doc.name,
                method.as_str()
            );
            emit_report(&report, json, &title)
        }
        Command::Performance { vehicle, json } => {
            let doc = load_vehicle(&vehicle)?;
            let report = performance(&doc)?;
            emit_report(&report, json, &format!("Performance of {}", doc.name))
        }
        Command::Simulate(args) => run_simulate(&args),
        Command::Preset { arch } => {
            emit(&preset(arch)?.to_json());
            Ok(())
        }
        Command::Serve(args) => serve(args),
    }
}

fn run_simulate(args: &SimulateArgs) -> Result<(), CliError> {
    let doc = load_vehicle(&args.vehicle)?;
    let cycle = match (&args.cycle_file, &args.cycle) {
        (Some(path), _) => {
            let id = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "custom".into());
            parse_csv(&read(path)?, &id).map_err(|error| CliError::InFile {
                path: path.clone(),
                error,
            })?
        }
        (None, Some(id)) => Cycle::builtin(id)?,
        (None, None) => {
            return Err(CliError::Usage(
                "give --cycle ID or --cycle-file FILE".into(),
            ))
        }
    };
    let options = SimOptions {
        method: args.method,
        record_trace: args.trace_csv.is_some(),
        ..SimOptions::default()
    };
    let result = simulate(&doc, &cycle, &options)?;
    if let Some(path) = &args.trace_csv {
        let trace = result
            .trace
            .as_ref()
            .ok_or_else(|| CliError::Usage("the simulation recorded no trace".into()))?;
        std::fs::write(path, trace.to_csv()).map_err(|error| CliError::Io {
            action: format!("cannot write {}", path.display()),
            error,
        })?;
    }
    let title = format!(
        "{} on {} ({} method)",
        doc.name,
        cycle.name,
        args.method.as_str()
    );
    emit_report(&result.summary, args.json, &title)
}

/// The vehicle the arguments name; `--arch` and a file's `architecture` must agree.
fn load_vehicle(args: &VehicleArgs) -> Result<VehicleDoc, CliError> {
    let Some(path) = &args.vehicle else {
        let arch = args
            .arch
            .ok_or_else(|| CliError::Usage("give --arch ID or --vehicle FILE".into()))?;
        return Ok(preset(arch)?);
    };
    let doc = VehicleDoc::from_json(&read(path)?).map_err(|error| CliError::InFile {
        path: path.clone(),
        error,
    })?;
    match args.arch {
        Some(arch) if arch != doc.architecture => Err(CliError::Usage(format!(
            "{} describes a `{}` vehicle but --arch is `{arch}`",
            path.display(),
            doc.architecture
        ))),
        _ => Ok(doc),
    }
}

fn read(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|error| CliError::Io {
        action: format!("cannot read {}", path.display()),
        error,
    })
}

/// Prints a report as pretty JSON or as a titled table.
fn emit_report(report: &impl Serialize, json: bool, title: &str) -> Result<(), CliError> {
    // Reports are plain structs of numbers and strings: serializing them cannot fail.
    let value = serde_json::to_value(report).unwrap_or_default();
    if json {
        emit(&serde_json::to_string_pretty(&value).unwrap_or_default());
    } else {
        emit(format!("{title}\n\n{}", table::render(&value)).trim_end());
    }
    Ok(())
}

/// Writes a line to stdout; a closed pipe (`hevlab ... | head`) is not an error.
fn emit(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{text}");
}

fn serve(args: ServeArgs) -> Result<(), CliError> {
    std::fs::create_dir_all(&args.data_dir).map_err(|error| CliError::Io {
        action: format!("cannot create data dir {}", args.data_dir.display()),
        error,
    })?;
    if !args.web_dir.join("index.html").is_file() {
        eprintln!(
            "warning: no web bundle in {} (run `cargo xtask run`); serving the API and a help page",
            args.web_dir.display()
        );
    }
    let runtime = tokio::runtime::Runtime::new().map_err(|error| CliError::Io {
        action: "cannot start the async runtime".into(),
        error,
    })?;
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .map_err(|error| CliError::Io {
                action: format!("cannot listen on {}", args.addr),
                error,
            })?;
        let local = listener.local_addr().map_err(|error| CliError::Io {
            action: "no local address".into(),
            error,
        })?;
        emit(&format!("hevlab listening on http://{local}/"));
        let state = AppState {
            web_dir: args.web_dir,
            data_dir: args.data_dir,
        };
        axum::serve(listener, app(state))
            .with_graceful_shutdown(async {
                // If the signal handler cannot be installed, run until killed.
                if tokio::signal::ctrl_c().await.is_err() {
                    std::future::pending::<()>().await;
                }
            })
            .await
            .map_err(|error| CliError::Io {
                action: "server failed".into(),
                error,
            })
    })
}
