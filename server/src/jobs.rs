//! Sizing jobs: a bounded queue, a fixed number of worker threads, one shared rayon pool for
//! the design evaluations, and the durable [`Store`].
//!
//! The store is the truth about every job; the in-memory [`Live`] entry of a queued or running
//! job carries what changes too often to write (progress for the event stream) and the cancel
//! flag. A job that was queued or running when the server stopped is queued again when it
//! starts (see [`Store::open`]).

use crate::error::ApiError;
use crate::optimize::{evaluation_pool, run_parallel, OptimizeReport};
use crate::optimize::{OptimizeRequest, PaperSizing};
use crate::store::{now_ms, rfc3339, JobRow, Recovery, Status, Store};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::optimize::Progress;
use std::collections::{HashMap, VecDeque};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tokio::sync::watch;
use utoipa::ToSchema;

/// How the job system is sized.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobsConfig {
    /// Jobs run at once. 0 runs nothing (tests use it to hold jobs in the queue).
    pub workers: usize,
    /// Jobs that may wait; one more is answered 429.
    pub queue: usize,
    /// Threads of the evaluation pool shared by the running jobs; 0 = one per core.
    pub eval_threads: usize,
}

impl Default for JobsConfig {
    /// One job at a time using every core, 16 waiting.
    fn default() -> Self {
        JobsConfig {
            workers: 1,
            queue: 16,
            eval_threads: 0,
        }
    }
}

/// `Retry-After` of a 429: about one default job's run time on two cores.
pub const RETRY_AFTER_S: u64 = 10;

/// Progress is written to the store at most this often (the event stream sees every step).
const PROGRESS_WRITE_INTERVAL: Duration = Duration::from_secs(1);

/// Evaluations done / planned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct JobProgress {
    /// Evaluations done.
    pub done: u64,
    /// Evaluations planned (the refinement may stop early, so `done` can end below it).
    pub total: u64,
}

/// A job's state as the event stream sends it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Snapshot {
    /// Status.
    pub status: Status,
    /// Progress.
    pub progress: JobProgress,
    /// Why it failed or was cancelled.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The in-memory side of a queued or running job.
#[derive(Debug)]
pub struct Live {
    cancel: AtomicBool,
    state: watch::Sender<Snapshot>,
}

impl Live {
    fn new(snapshot: Snapshot) -> Arc<Live> {
        Arc::new(Live {
            cancel: AtomicBool::new(false),
            state: watch::Sender::new(snapshot),
        })
    }

    fn update(&self, f: impl FnOnce(&mut Snapshot)) {
        self.state.send_modify(f);
    }
}

/// `202` answer of `POST /optimize`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobCreated {
    /// Job id.
    pub id: String,
    /// Always `queued`.
    pub status: Status,
    /// Evaluations planned.
    pub progress: JobProgress,
}

/// The optimum of a finished job, for listings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptimumSummary {
    /// Rated torque, N·m.
    pub rated_torque_nm: f64,
    /// Rated speed, rpm.
    pub rated_speed_rpm: f64,
    /// Rated power, kW.
    pub rated_power_kw: f64,
    /// Urban mpg.
    pub urban_mpg: f64,
    /// Gain over the conventional vehicle, %.
    pub urban_gain_pct: f64,
    /// All constraints met.
    pub feasible: bool,
    /// The baseline machine's urban mpg.
    pub baseline_urban_mpg: f64,
    /// The paper's Table 2 optimum.
    pub paper: Option<PaperSizing>,
}

impl OptimumSummary {
    fn of(report: &OptimizeReport) -> OptimumSummary {
        let o = &report.optimum;
        OptimumSummary {
            rated_torque_nm: o.evaluation.rated_torque_nm,
            rated_speed_rpm: o.evaluation.rated_speed_rpm,
            rated_power_kw: o.evaluation.rated_power_kw,
            urban_mpg: o.evaluation.urban_mpg,
            urban_gain_pct: o.urban_gain_pct,
            feasible: o.evaluation.feasible,
            baseline_urban_mpg: report.baseline.evaluation.urban_mpg,
            paper: report.paper,
        }
    }
}

/// A job as `GET /optimize` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobSummary {
    /// Job id.
    pub id: String,
    /// Architecture id.
    pub arch: String,
    /// Status.
    pub status: Status,
    /// Progress.
    pub progress: JobProgress,
    /// Submission time (RFC 3339).
    pub created_at: String,
    /// Start of the last attempt.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started_at: Option<String>,
    /// End.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finished_at: Option<String>,
    /// Times a worker started it (more than 1 after a server restart).
    pub attempts: i64,
    /// Why it failed or was cancelled.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The optimum, when done.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimum: Option<OptimumSummary>,
}

/// A job as `GET /optimize/{id}` answers it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobView {
    /// Everything the listing shows.
    #[serde(flatten)]
    pub summary: JobSummary,
    /// The request as submitted.
    #[schema(value_type = Object)]
    pub request: Value,
    /// When done: the report `hevlab optimize --json --full` prints (optimum, baseline, paper,
    /// binding constraints, simulations, elapsed time, the problem, and the whole surface,
    /// Pareto front and refinement path).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub result: Option<Value>,
}

/// What `DELETE /optimize/{id}` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelOutcome {
    /// The job was waiting and is now cancelled.
    Cancelled,
    /// The job is running; it stops within one design evaluation.
    Requested,
}

#[derive(Debug, Default)]
struct Queue {
    ids: VecDeque<String>,
}

/// The job system.
#[derive(Debug)]
pub struct Jobs {
    store: Store,
    config: JobsConfig,
    queue: Mutex<Queue>,
    wake: Condvar,
    live: Mutex<HashMap<String, Arc<Live>>>,
    pool: rayon::ThreadPool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Nothing held under these locks can be left half-changed by a panic.
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn db_error(e: rusqlite::Error) -> ApiError {
    ApiError::internal(format!("job store: {e}"))
}

impl Jobs {
    /// Opens the store in `data_dir`, queues the jobs the previous server left unfinished and
    /// starts the workers.
    pub fn start(data_dir: &Path, config: JobsConfig) -> Result<Arc<Jobs>, String> {
        let (store, recovery) = Store::open(data_dir)
            .map_err(|e| format!("cannot open the job store in {}: {e}", data_dir.display()))?;
        let Recovery {
            requeued,
            abandoned,
        } = recovery;
        for id in &abandoned {
            eprintln!("hevlab: job {id} was interrupted too often; marked failed");
        }
        let jobs = Arc::new(Jobs {
            store,
            config,
            queue: Mutex::new(Queue::default()),
            wake: Condvar::new(),
            live: Mutex::new(HashMap::new()),
            pool: evaluation_pool(config.eval_threads)?,
        });
        if !requeued.is_empty() {
            eprintln!(
                "hevlab: {} unfinished job(s) from the previous run queued again",
                requeued.len()
            );
        }
        for id in requeued {
            let total = jobs
                .store
                .get(&id, false)
                .ok()
                .flatten()
                .map_or(0, |r| r.total);
            jobs.track(&id, Status::Queued, total);
            // Recovered jobs are queued even beyond the queue's capacity: they were accepted.
            lock(&jobs.queue).ids.push_back(id);
        }
        for i in 0..config.workers {
            let jobs = Arc::clone(&jobs);
            std::thread::Builder::new()
                .name(format!("hevlab-job-{i}"))
                .spawn(move || jobs.work())
                .map_err(|e| format!("cannot start a job worker: {e}"))?;
        }
        Ok(jobs)
    }

    /// The configuration.
    pub fn config(&self) -> JobsConfig {
        self.config
    }

    fn track(&self, id: &str, status: Status, total: u64) -> Arc<Live> {
        let live = Live::new(Snapshot {
            status,
            progress: JobProgress { done: 0, total },
            error: None,
        });
        lock(&self.live).insert(id.to_string(), Arc::clone(&live));
        live
    }

    fn live(&self, id: &str) -> Option<Arc<Live>> {
        lock(&self.live).get(id).cloned()
    }

    /// Validates and queues a request. Blocking (the store).
    pub fn submit(&self, request: &OptimizeRequest) -> Result<JobCreated, ApiError> {
        let problem = request.problem()?;
        let total = problem.planned_evaluations() as u64;
        let text = serde_json::to_string(request).map_err(ApiError::internal)?;
        let id = uuid::Uuid::new_v4().simple().to_string();
        let mut queue = lock(&self.queue);
        if queue.ids.len() >= self.config.queue {
            return Err(ApiError::QueueFull {
                capacity: self.config.queue,
                retry_after_s: RETRY_AFTER_S,
            });
        }
        self.store
            .insert(
                &id,
                problem.vehicle.architecture.as_str(),
                &text,
                total,
                now_ms(),
            )
            .map_err(db_error)?;
        self.track(&id, Status::Queued, total);
        queue.ids.push_back(id.clone());
        drop(queue);
        self.wake.notify_one();
        Ok(JobCreated {
            id,
            status: Status::Queued,
            progress: JobProgress { done: 0, total },
        })
    }

    /// One job with its result; `None` if there is no such job. Blocking (the store).
    pub fn get(&self, id: &str) -> Result<Option<JobView>, ApiError> {
        let Some(row) = self.store.get(id, true).map_err(db_error)? else {
            return Ok(None);
        };
        let request = serde_json::from_str(&row.request).unwrap_or(Value::Null);
        let result = row
            .result
            .as_deref()
            .map(serde_json::from_str)
            .transpose()
            .map_err(ApiError::internal)?;
        Ok(Some(JobView {
            summary: self.summary(row)?,
            request,
            result,
        }))
    }

    /// The newest `limit` jobs, newest first. Blocking (the store).
    pub fn list(&self, limit: usize) -> Result<Vec<JobSummary>, ApiError> {
        self.store
            .list(limit)
            .map_err(db_error)?
            .into_iter()
            .map(|row| self.summary(row))
            .collect()
    }

    fn summary(&self, row: JobRow) -> Result<JobSummary, ApiError> {
        let mut status = row.status;
        let mut progress = JobProgress {
            done: row.done,
            total: row.total,
        };
        // The store's progress lags by up to a second; a live job's is current.
        if !status.is_final() {
            if let Some(live) = self.live(&row.id) {
                let snap = live.state.borrow();
                if !snap.status.is_final() {
                    status = snap.status;
                    progress = snap.progress;
                }
            }
        }
        let optimum = row
            .summary
            .as_deref()
            .map(serde_json::from_str)
            .transpose()
            .map_err(ApiError::internal)?;
        Ok(JobSummary {
            id: row.id,
            arch: row.arch,
            status,
            progress,
            created_at: rfc3339(row.created_ms),
            started_at: row.started_ms.map(rfc3339),
            finished_at: row.finished_ms.map(rfc3339),
            attempts: row.attempts,
            error: row.error,
            optimum,
        })
    }

    /// Cancels a queued or running job. Blocking (the store).
    pub fn cancel(&self, id: &str) -> Result<CancelOutcome, ApiError> {
        let mut queue = lock(&self.queue);
        if let Some(at) = queue.ids.iter().position(|q| q == id) {
            queue.ids.remove(at);
            drop(queue);
            self.store
                .finish_error(id, Status::Cancelled, "cancelled by request")
                .map_err(db_error)?;
            if let Some(live) = lock(&self.live).remove(id) {
                live.update(|s| {
                    s.status = Status::Cancelled;
                    s.error = Some("cancelled by request".into());
                });
            }
            return Ok(CancelOutcome::Cancelled);
        }
        drop(queue);
        if let Some(live) = self.live(id) {
            live.cancel.store(true, Ordering::Relaxed);
            return Ok(CancelOutcome::Requested);
        }
        match self.store.get(id, false).map_err(db_error)? {
            None => Err(ApiError::NotFound {
                what: "job",
                id: id.into(),
            }),
            Some(row) => Err(ApiError::Conflict(format!(
                "job {id} is already {}; only queued or running jobs can be cancelled",
                row.status.as_str()
            ))),
        }
    }

    /// The state channel of a queued or running job (`None` once it is finished).
    pub fn subscribe(&self, id: &str) -> Option<watch::Receiver<Snapshot>> {
        self.live(id).map(|live| live.state.subscribe())
    }

    /// The stored state of a job as a snapshot. Blocking (the store).
    pub fn snapshot(&self, id: &str) -> Result<Option<Snapshot>, ApiError> {
        Ok(self
            .store
            .get(id, false)
            .map_err(db_error)?
            .map(|row| Snapshot {
                status: row.status,
                progress: JobProgress {
                    done: row.done,
                    total: row.total,
                },
                error: row.error,
            }))
    }

    /// A worker: takes the oldest queued job, runs it, repeats.
    fn work(&self) {
        loop {
            let id = {
                let mut queue = lock(&self.queue);
                loop {
                    if let Some(id) = queue.ids.pop_front() {
                        break id;
                    }
                    queue = self
                        .wake
                        .wait(queue)
                        .unwrap_or_else(|poisoned| poisoned.into_inner());
                }
            };
            let Some(live) = self.live(&id) else { continue };
            // A panic in a job must not take the worker with it.
            let outcome =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.run_job(&id, &live)));
            let (status, error) = match outcome {
                Ok(Ok(Some(status))) => (status, None),
                Ok(Ok(None)) => {
                    // No longer queued in the store: nothing to do.
                    lock(&self.live).remove(&id);
                    continue;
                }
                Ok(Err(_)) if live.cancel.load(Ordering::Relaxed) => {
                    (Status::Cancelled, Some("cancelled by request".to_string()))
                }
                Ok(Err(message)) => (Status::Failed, Some(message)),
                Err(_) => (
                    Status::Failed,
                    Some("the job panicked (a bug in hevlab)".to_string()),
                ),
            };
            if let Some(error) = &error {
                if let Err(e) = self.store.finish_error(&id, status, error) {
                    eprintln!("hevlab: job {id}: cannot record its end: {e}");
                }
            }
            live.update(|s| {
                s.status = status;
                s.error = error;
            });
            lock(&self.live).remove(&id);
        }
    }

    /// Runs one job; `Ok(Some(Done))` once its result is stored, `Err` with the reason.
    fn run_job(&self, id: &str, live: &Live) -> Result<Option<Status>, String> {
        let Some(text) = self.store.start(id).map_err(|e| e.to_string())? else {
            return Ok(None);
        };
        let request: OptimizeRequest =
            serde_json::from_str(&text).map_err(|e| format!("stored request: {e}"))?;
        let problem = request.problem().map_err(|e| e.body().message)?;
        live.update(|s| {
            s.status = Status::Running;
            s.progress.done = 0;
        });
        let started = Instant::now();
        let mut last_write = Instant::now();
        let mut on_progress = |p: Progress| {
            live.update(|s| {
                s.progress = JobProgress {
                    done: p.done as u64,
                    total: p.total as u64,
                }
            });
            if last_write.elapsed() >= PROGRESS_WRITE_INTERVAL {
                last_write = Instant::now();
                // Progress is advisory: a failed write only makes a listing lag.
                let _ = self.store.progress(id, p.done as u64, p.total as u64);
            }
            true
        };
        let result = run_parallel(&problem, &self.pool, &live.cancel, &mut on_progress)
            .map_err(|e| e.to_string())?;
        let report = OptimizeReport::new(&problem, result, started.elapsed().as_secs_f64(), true)
            .map_err(|e| e.to_string())?;
        let summary = OptimumSummary::of(&report);
        let done = live.state.borrow().progress.done;
        let result_text = serde_json::to_string(&report).map_err(|e| e.to_string())?;
        let summary_text = serde_json::to_string(&summary).map_err(|e| e.to_string())?;
        self.store
            .finish_done(id, done, &result_text, &summary_text)
            .map_err(|e| format!("cannot store the result: {e}"))?;
        live.update(|s| s.progress.total = done);
        Ok(Some(Status::Done))
    }
}
