//! Traction-motor sizing (the paper's section 4): maximize urban fuel economy over the traction
//! machine's rated torque and rated speed, subject to performance constraints (eqs. 11-13).
//!
//! `sim-core` has no threads: the caller supplies a batch evaluator (the server maps it over a
//! rayon pool, the browser runs it in a loop), and a progress callback that can cancel.
//! Methods: a full-factorial grid (the whole surface and its feasible region, the paper's
//! Fig. 5); an NSGA-II search of the urban mpg / 0-96 km/h trade-off ([`pareto`]); then local
//! refinement of the best feasible design with `argmin`'s Nelder-Mead on a penalized objective.
//! The optimum is the best feasible design any of them evaluated, and the Pareto front the
//! non-dominated set of all of them.
//!
//! ## The EVTs' second machine
//! The paper gives both EVTs "two electric machines (25.1 kW rated power, 14000 rpm rated
//! speed, and 90 N-m rated torque)" (sections 3.5, 3.6): one machine design used twice. By
//! default ([`SizingProblem::generator_follows_motor`]) a sized design therefore rescales MG1
//! by the same torque and speed factors as MG2. Holding MG1 at its baseline instead caps the
//! input split's low-speed power at MG1's 25 kW, and no one-mode design then reaches
//! 96 km/h in 9.9 s.

pub mod pareto;

pub use pareto::{non_dominated, ParetoSearch};

use crate::analysis::fuel_economy::{cycle_economy, URBAN_ADJUSTMENT};
use crate::analysis::performance::{performance, PerformanceReport};
use crate::analysis::validity::Validity;
use crate::architectures::ArchId;
use crate::cycles::Cycle;
use crate::error::{Result, SimError};
use crate::sim::Method;
use crate::vehicle::VehicleDoc;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// Which urban fuel economy to maximize.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// The paper's: mean over the initial SOC cases 0.52 / 0.60 / 0.69.
    #[default]
    MeanSoc,
    /// Charge-sustaining corrected (SAE J1711 linear correction).
    ChargeSustaining,
}

/// A bound on a performance figure.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bound {
    /// Lowest allowed value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Highest allowed value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

/// Performance constraints; `None` removes one. Defaults are the paper's eqs. 11-13.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    /// 0-96 km/h time, s (paper: ≤ 9.9).
    #[serde(default)]
    pub t_0_96_kph_s: Option<Bound>,
    /// 80.5-128.7 km/h time, s (paper: ≤ 10.4).
    #[serde(default)]
    pub t_80_129_kph_s: Option<Bound>,
    /// Top speed, km/h (paper: ≥ 178).
    #[serde(default)]
    pub top_speed_kph: Option<Bound>,
    /// Peak acceleration, m/s² (paper: ≥ 3.5).
    #[serde(default)]
    pub peak_accel_mps2: Option<Bound>,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            t_0_96_kph_s: Some(Bound {
                min: None,
                max: Some(9.9),
            }),
            t_80_129_kph_s: Some(Bound {
                min: None,
                max: Some(10.4),
            }),
            top_speed_kph: Some(Bound {
                min: Some(178.0),
                max: None,
            }),
            peak_accel_mps2: Some(Bound {
                min: Some(3.5),
                max: None,
            }),
        }
    }
}

/// How to search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SearchMethod {
    /// Full-factorial grid only.
    #[serde(rename = "grid")]
    Grid,
    /// Grid, then Nelder-Mead from the best feasible point.
    #[default]
    #[serde(rename = "grid+refine")]
    GridRefine,
}

/// A sizing problem.
#[derive(Debug, Clone, PartialEq)]
pub struct SizingProblem {
    /// The base vehicle (a hybrid), whose traction machine is resized.
    pub vehicle: VehicleDoc,
    /// Rated-torque range, N·m.
    pub torque_nm: [f64; 2],
    /// Rated-speed range, rpm.
    pub speed_rpm: [f64; 2],
    /// Grid points along torque and speed.
    pub grid: [usize; 2],
    /// Objective.
    pub objective: Objective,
    /// Constraints.
    pub constraints: Constraints,
    /// Added vehicle mass per kW of rated power above the baseline machine's, kg/kW (0 = off,
    /// as in the paper).
    pub mass_kg_per_kw: f64,
    /// Search method.
    pub method: SearchMethod,
    /// Simulation method.
    pub sim_method: Method,
    /// Largest number of Nelder-Mead iterations.
    pub refine_iterations: u64,
    /// Rescale the EVTs' MG1 with the traction machine (same torque and speed factors); no
    /// effect on single-machine hybrids. Default `true`: the paper's EVTs use one machine
    /// design twice.
    pub generator_follows_motor: bool,
    /// The NSGA-II search of the urban mpg / 0-96 km/h trade-off.
    pub pareto: ParetoSearch,
}

/// Largest grid accepted, points per axis; the server, the command line and the web page use
/// this one value. 40 × 40 = 1600 designs is about a minute of both cores of the reference
/// machine, as long as one job should hold the pool.
pub const MAX_GRID: usize = 40;

/// Largest Nelder-Mead budget accepted, iterations (the server, the command line and the web
/// page use this one value).
pub const MAX_REFINE_ITERATIONS: u64 = 100;

/// Allowed vehicle mass added per kW of machine rating, kg/kW (the web page uses this one value).
pub const MASS_KG_PER_KW: crate::vehicle::Limit = crate::vehicle::Limit::new(0.0, 20.0);

impl SizingProblem {
    /// The default problem for an architecture's preset: bounds around its baseline machine
    /// (0.5-2.0× rated torque, 0.6-1.6× rated speed), 20 × 20 grid, the paper's constraints.
    pub fn around_baseline(vehicle: VehicleDoc) -> Result<SizingProblem> {
        let h = vehicle.hybrid.as_ref().ok_or_else(|| {
            SimError::invalid("arch", vehicle.architecture, "a hybrid architecture")
        })?;
        let t = h.traction_machine.rated_torque_nm;
        let n = h.traction_machine.rated_speed_rpm;
        Ok(SizingProblem {
            torque_nm: [(0.5 * t).round(), (2.0 * t).round()],
            speed_rpm: [
                (0.6 * n / 100.0).round() * 100.0,
                (1.6 * n / 100.0).round() * 100.0,
            ],
            grid: [20, 20],
            objective: Objective::MeanSoc,
            constraints: Constraints::default(),
            mass_kg_per_kw: 0.0,
            method: SearchMethod::GridRefine,
            sim_method: Method::Kinematic,
            refine_iterations: 25,
            generator_follows_motor: true,
            pareto: ParetoSearch::default(),
            vehicle,
        })
    }

    /// Checks ranges; errors name the field.
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        if self.vehicle.hybrid.is_none() {
            return Err(SimError::invalid(
                "arch",
                self.vehicle.architecture,
                "a hybrid architecture (the conventional vehicle has no motor to size)",
            ));
        }
        let range = |name: &str, r: [f64; 2], lo: f64, hi: f64| -> Result<()> {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] >= lo && r[1] <= hi && r[0] < r[1]) {
                return Err(SimError::invalid(
                    name,
                    format!("[{}, {}]", r[0], r[1]),
                    format!("[min, max] with {lo} <= min < max <= {hi}"),
                ));
            }
            Ok(())
        };
        // A sizing range stays within what a machine document accepts.
        use crate::components::electric_machine::ElectricMachineDoc as Machine;
        let (t, n) = (Machine::RATED_TORQUE_NM, Machine::RATED_SPEED_RPM);
        range("torque_nm", self.torque_nm, t.min, t.max)?;
        range("speed_rpm", self.speed_rpm, n.min, n.max)?;
        for (i, g) in self.grid.iter().enumerate() {
            if *g < 2 || *g > MAX_GRID {
                return Err(SimError::invalid(
                    format!("grid[{i}]"),
                    g,
                    format!("2..={MAX_GRID}"),
                ));
            }
        }
        if !MASS_KG_PER_KW.contains(self.mass_kg_per_kw) {
            return Err(SimError::invalid(
                "mass_kg_per_kw",
                self.mass_kg_per_kw,
                MASS_KG_PER_KW.to_string(),
            ));
        }
        self.pareto.validate()?;
        if self.refine_iterations > MAX_REFINE_ITERATIONS {
            return Err(SimError::invalid(
                "refine_iterations",
                self.refine_iterations,
                format!("0..={MAX_REFINE_ITERATIONS}"),
            ));
        }
        Ok(())
    }

    /// The vehicle with the traction machine resized (MG1 with it, if
    /// [`generator_follows_motor`](Self::generator_follows_motor)), and the mass scaled by the
    /// change of all machines' rated power, if asked.
    pub fn vehicle_for(&self, d: DesignPoint) -> Result<VehicleDoc> {
        let mut doc = self.vehicle.clone();
        let base_kw = all_machines_power_kw(&self.vehicle);
        let h = doc.hybrid.as_mut().ok_or_else(|| {
            SimError::invalid("arch", self.vehicle.architecture, "a hybrid architecture")
        })?;
        let torque_factor = d.rated_torque_nm / h.traction_machine.rated_torque_nm;
        let speed_factor = d.rated_speed_rpm / h.traction_machine.rated_speed_rpm;
        h.traction_machine.rated_torque_nm = d.rated_torque_nm;
        h.traction_machine.rated_speed_rpm = d.rated_speed_rpm;
        if self.generator_follows_motor {
            if let Some(g) = h.generator.as_mut() {
                g.rated_torque_nm *= torque_factor;
                g.rated_speed_rpm *= speed_factor;
            }
        }
        let new_kw = all_machines_power_kw(&doc);
        doc.mass_kg += self.mass_kg_per_kw * (new_kw - base_kw);
        doc.validate()?;
        Ok(doc)
    }

    /// Simulations a run plans: the baseline machine, the grid, the NSGA-II search and the
    /// refinement budget (the refinement may stop sooner).
    pub fn planned_evaluations(&self) -> usize {
        let refine = if self.method == SearchMethod::GridRefine {
            self.refine_iterations as usize * 3 + 3
        } else {
            0
        };
        1 + self.grid[0] * self.grid[1] + self.pareto.planned_evaluations() + refine
    }

    /// Every grid point, torque-major.
    pub fn grid_points(&self) -> Vec<DesignPoint> {
        let lerp =
            |r: [f64; 2], i: usize, n: usize| r[0] + (r[1] - r[0]) * i as f64 / (n - 1) as f64;
        let mut v = Vec::with_capacity(self.grid[0] * self.grid[1]);
        for i in 0..self.grid[0] {
            for j in 0..self.grid[1] {
                v.push(DesignPoint {
                    rated_torque_nm: lerp(self.torque_nm, i, self.grid[0]),
                    rated_speed_rpm: lerp(self.speed_rpm, j, self.grid[1]),
                });
            }
        }
        v
    }
}

/// Rated power of a document's traction machine, kW (0 without one).
pub fn rated_power_kw(doc: &VehicleDoc) -> f64 {
    doc.hybrid
        .as_ref()
        .map_or(0.0, |h| h.traction_machine.rated_power_w() / 1000.0)
}

/// Rated power of every machine of a document (traction machine and MG1), kW.
fn all_machines_power_kw(doc: &VehicleDoc) -> f64 {
    doc.hybrid.as_ref().map_or(0.0, |h| {
        std::iter::once(&h.traction_machine)
            .chain(h.generator.as_ref())
            .map(|m| m.rated_power_w() / 1000.0)
            .sum()
    })
}

/// A design: the traction machine's rating.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DesignPoint {
    /// Rated torque, N·m.
    pub rated_torque_nm: f64,
    /// Rated speed, rpm.
    pub rated_speed_rpm: f64,
}

/// A violated constraint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// Constraint name (the performance field).
    pub constraint: String,
    /// Value reached.
    pub value: f64,
    /// The bound it breaks.
    pub limit: f64,
}

impl Violation {
    /// How far past its bound, relative to the bound; `None` for a figure never reached (NaN).
    pub fn relative(&self) -> Option<f64> {
        Some(((self.value - self.limit) / self.limit).abs()).filter(|r| r.is_finite())
    }
}

/// One evaluated design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Rated torque, N·m.
    pub rated_torque_nm: f64,
    /// Rated speed, rpm.
    pub rated_speed_rpm: f64,
    /// Rated power, kW.
    pub rated_power_kw: f64,
    /// Vehicle mass used, kg.
    pub mass_kg: f64,
    /// The EVTs' MG1 rating used, N·m and rpm (rescaled with the traction machine when
    /// [`SizingProblem::generator_follows_motor`]); absent for single-machine hybrids.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generator: Option<DesignPoint>,
    /// Urban label mpg, mean over the initial-SOC cases.
    pub urban_mpg: f64,
    /// Urban label mpg, charge-sustaining corrected.
    pub urban_mpg_charge_sustaining: f64,
    /// The objective's value, mpg.
    pub objective_mpg: f64,
    /// All constraints met and every result behind the figures valid.
    pub feasible: bool,
    /// The constraints broken; an invalid result adds one named [`INVALID_RESULT`].
    pub violations: Vec<Violation>,
    /// The performance figures (under [`crate::analysis::performance::PERFORMANCE_RULE`]).
    pub performance: PerformanceReport,
    /// Validity of the urban runs and the performance tests; an invalid design is infeasible.
    pub validity: Validity,
}

/// The constraint name of an invalid result in [`Evaluation::violations`]: its value is the
/// number of validity violations, its limit 0 (so it is always a full penalty).
pub const INVALID_RESULT: &str = "valid_result";

impl Evaluation {
    /// The design point.
    pub fn design(&self) -> DesignPoint {
        DesignPoint {
            rated_torque_nm: self.rated_torque_nm,
            rated_speed_rpm: self.rated_speed_rpm,
        }
    }
}

fn check(v: &mut Vec<Violation>, name: &str, value: f64, b: Option<Bound>) {
    if let Some(b) = b {
        if let Some(max) = b.max {
            if value.is_nan() || value > max {
                v.push(Violation {
                    constraint: name.into(),
                    value,
                    limit: max,
                });
            }
        }
        if let Some(min) = b.min {
            if value.is_nan() || value < min {
                v.push(Violation {
                    constraint: name.into(),
                    value,
                    limit: min,
                });
            }
        }
    }
}

/// Evaluates one design: urban fuel economy (FTP-75, three initial SOCs) and the performance
/// tests. Deterministic.
pub fn evaluate(problem: &SizingProblem, d: DesignPoint) -> Result<Evaluation> {
    let doc = problem.vehicle_for(d)?;
    let ftp = Cycle::builtin("ftp75")?;
    let urban = cycle_economy(&doc, &ftp, problem.sim_method, URBAN_ADJUSTMENT)?;
    let perf = performance(&doc)?;
    let c = &problem.constraints;
    let mut violations = Vec::new();
    check(
        &mut violations,
        "t_0_96_kph_s",
        perf.t_0_96_kph_s,
        c.t_0_96_kph_s,
    );
    check(
        &mut violations,
        "t_80_129_kph_s",
        perf.t_80_129_kph_s,
        c.t_80_129_kph_s,
    );
    check(
        &mut violations,
        "top_speed_kph",
        perf.top_speed_kph,
        c.top_speed_kph,
    );
    check(
        &mut violations,
        "peak_accel_mps2",
        perf.peak_accel_mps2,
        c.peak_accel_mps2,
    );
    let mut validity = Validity::ok();
    validity.absorb(&urban.validity, "");
    validity.absorb(&perf.validity, "performance");
    if !validity.valid {
        violations.push(Violation {
            constraint: INVALID_RESULT.into(),
            value: validity.violations.len() as f64,
            limit: 0.0,
        });
    }
    let objective_mpg = match problem.objective {
        Objective::MeanSoc => urban.mpg,
        Objective::ChargeSustaining => urban.mpg_charge_sustaining,
    };
    Ok(Evaluation {
        rated_torque_nm: d.rated_torque_nm,
        rated_speed_rpm: d.rated_speed_rpm,
        rated_power_kw: rated_power_kw(&doc),
        mass_kg: doc.mass_kg,
        generator: doc.hybrid.as_ref().and_then(|h| {
            h.generator.as_ref().map(|g| DesignPoint {
                rated_torque_nm: g.rated_torque_nm,
                rated_speed_rpm: g.rated_speed_rpm,
            })
        }),
        urban_mpg: urban.mpg,
        urban_mpg_charge_sustaining: urban.mpg_charge_sustaining,
        objective_mpg,
        feasible: violations.is_empty(),
        violations,
        performance: perf,
        validity,
    })
}

/// Progress of a sizing run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Progress {
    /// Evaluations done.
    pub done: usize,
    /// Evaluations planned (the grid plus the refinement budget).
    pub total: usize,
}

/// The outcome of a sizing run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingResult {
    /// Architecture.
    pub arch: ArchId,
    /// The best feasible design (the best design overall if none is feasible).
    pub optimum: Evaluation,
    /// Urban mpg gain of the optimum over the conventional vehicle, % (when given).
    pub optimum_urban_gain_pct: Option<f64>,
    /// The architecture's own baseline machine.
    pub baseline: Evaluation,
    /// Constraints within 2 % of their bound at the optimum.
    pub binding_constraints: Vec<String>,
    /// Simulated designs (grid, baseline and refinement).
    pub simulations: usize,
    /// The grid surface, torque-major (`grid[0]` rows of `grid[1]`).
    pub surface: Vec<Evaluation>,
    /// Grid shape.
    pub grid: [usize; 2],
    /// Non-dominated designs: urban mpg (max) against 0-96 km/h time (min).
    pub pareto: Vec<Evaluation>,
    /// Designs the NSGA-II search evaluated, generation by generation.
    pub nsga2: Vec<Evaluation>,
    /// Designs the refinement visited, in order.
    pub refine_path: Vec<Evaluation>,
    /// Why the refinement stopped early, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refine_note: Option<String>,
}

/// Evaluates a batch of designs; `on_done` is called once per finished design. The server
/// implements it with a thread pool, the browser with a loop.
pub type BatchEvaluator<'a> =
    dyn FnMut(&[DesignPoint], &mut dyn FnMut()) -> Vec<Result<Evaluation>> + 'a;

/// Sequential batch evaluator (browser, tests).
pub fn sequential(
    problem: &SizingProblem,
) -> impl FnMut(&[DesignPoint], &mut dyn FnMut()) -> Vec<Result<Evaluation>> + '_ {
    move |pts: &[DesignPoint], done: &mut dyn FnMut()| {
        pts.iter()
            .map(|&p| {
                let r = evaluate(problem, p);
                done();
                r
            })
            .collect()
    }
}

/// Error returned when the progress callback asks to stop.
pub fn cancelled() -> SimError {
    SimError::Unsupported {
        what: "the run was cancelled".into(),
    }
}

/// Penalized cost for the refinement: −mpg plus 2 mpg per unit of relative violation; outside
/// the bounds, a steep wall.
fn penalized(e: &Evaluation) -> f64 {
    let mut cost = if e.objective_mpg.is_finite() {
        -e.objective_mpg
    } else {
        0.0
    };
    for v in &e.violations {
        // A figure never reached (e.g. 96 km/h within the test time) is NaN: a full penalty.
        cost += 2.0 + 50.0 * v.relative().map_or(2.0, |r| r.min(2.0));
    }
    cost
}

struct RefineProblem<'a, 'b> {
    problem: &'a SizingProblem,
    eval: RefCell<&'a mut BatchEvaluator<'b>>,
    progress: RefCell<&'a mut dyn FnMut(Progress) -> bool>,
    path: &'a RefCell<Vec<Evaluation>>,
    done: RefCell<usize>,
    total: usize,
}

impl CostFunction for RefineProblem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        // Normalized coordinates in [0, 1]² map onto the bounds; outside is a wall.
        let (x, y) = (p[0], p[1]);
        if !(0.0..=1.0).contains(&x) || !(0.0..=1.0).contains(&y) {
            return Ok(1e3
                + 100.0 * (x.clamp(-10.0, 10.0) - 0.5).abs()
                + 100.0 * (y.clamp(-10.0, 10.0) - 0.5).abs());
        }
        let pr = self.problem;
        let d = DesignPoint {
            rated_torque_nm: pr.torque_nm[0] + x * (pr.torque_nm[1] - pr.torque_nm[0]),
            rated_speed_rpm: pr.speed_rpm[0] + y * (pr.speed_rpm[1] - pr.speed_rpm[0]),
        };
        let mut out = (self.eval.borrow_mut())(&[d], &mut || {});
        let e = out
            .pop()
            .unwrap_or_else(|| Err(cancelled()))
            .map_err(|e| argmin::core::Error::msg(e.to_string()))?;
        let c = penalized(&e);
        self.path.borrow_mut().push(e);
        let mut done = self.done.borrow_mut();
        *done += 1;
        if !(self.progress.borrow_mut())(Progress {
            done: *done,
            total: self.total,
        }) {
            return Err(argmin::core::Error::msg("cancelled"));
        }
        Ok(c)
    }
}

/// Runs a sizing problem. `conventional_urban_mpg`, when given, yields the gain figure.
pub fn run(
    problem: &SizingProblem,
    eval: &mut BatchEvaluator<'_>,
    progress: &mut dyn FnMut(Progress) -> bool,
    conventional_urban_mpg: Option<f64>,
) -> Result<SizingResult> {
    problem.validate()?;
    let pts = problem.grid_points();
    let total = problem.planned_evaluations();
    let mut done = 0usize;
    let mut cancel = false;
    // Baseline machine first, then the grid.
    let base_point = {
        let h =
            problem.vehicle.hybrid.as_ref().ok_or_else(|| {
                SimError::invalid("arch", problem.vehicle.architecture, "a hybrid")
            })?;
        DesignPoint {
            rated_torque_nm: h.traction_machine.rated_torque_nm,
            rated_speed_rpm: h.traction_machine.rated_speed_rpm,
        }
    };
    let mut all = Vec::with_capacity(pts.len() + 1);
    all.push(base_point);
    all.extend_from_slice(&pts);
    let results = eval(&all, &mut || {
        done += 1;
        if !progress(Progress { done, total }) {
            cancel = true;
        }
    });
    if cancel {
        return Err(cancelled());
    }
    let mut results = results.into_iter().collect::<Result<Vec<_>>>()?;
    let baseline = results.remove(0);
    let surface = results;
    let better = |a: &Evaluation, b: &Evaluation| {
        (a.feasible, a.objective_mpg) > (b.feasible, b.objective_mpg)
    };
    let mut optimum = surface.iter().fold(baseline.clone(), |best, e| {
        if better(e, &best) {
            e.clone()
        } else {
            best
        }
    });
    let nsga2 = pareto::nsga2(problem, eval, &mut done, total, progress)?;
    for e in &nsga2 {
        if better(e, &optimum) {
            optimum = e.clone();
        }
    }
    let mut refine_path = Vec::new();
    let mut refine_note: Option<String> = None;
    let mut simulations = surface.len() + 1 + nsga2.len();
    if problem.method == SearchMethod::GridRefine && problem.refine_iterations > 0 {
        let nx = (optimum.rated_torque_nm - problem.torque_nm[0])
            / (problem.torque_nm[1] - problem.torque_nm[0]);
        let ny = (optimum.rated_speed_rpm - problem.speed_rpm[0])
            / (problem.speed_rpm[1] - problem.speed_rpm[0]);
        let hx = 0.5 / (problem.grid[0] - 1) as f64;
        let hy = 0.5 / (problem.grid[1] - 1) as f64;
        let start = vec![nx.clamp(0.0, 1.0), ny.clamp(0.0, 1.0)];
        let simplex = vec![
            start.clone(),
            vec![(start[0] + hx).min(1.0), start[1]],
            vec![start[0], (start[1] + hy).min(1.0)],
        ];
        let path = RefCell::new(Vec::new());
        let rp = RefineProblem {
            problem,
            eval: RefCell::new(eval),
            progress: RefCell::new(&mut *progress),
            path: &path,
            done: RefCell::new(done),
            total,
        };
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-4)
            .map_err(|e| SimError::Unsupported {
                what: format!("refinement: {e}"),
            })?;
        let outcome = Executor::new(rp, solver)
            .configure(|s| s.max_iters(problem.refine_iterations))
            .run();
        if let Err(e) = outcome {
            if e.to_string().contains("cancelled") {
                return Err(cancelled());
            }
            // A solver failure keeps every design evaluated so far; the note says why.
            refine_note = Some(format!("refinement stopped early: {e}"));
        }
        refine_path = path.into_inner();
        simulations += refine_path.len();
        for e in &refine_path {
            if better(e, &optimum) {
                optimum = e.clone();
            }
        }
    }
    let pool: Vec<&Evaluation> = surface
        .iter()
        .chain(&nsga2)
        .chain(&refine_path)
        .chain(std::iter::once(&baseline))
        .collect();
    let pareto = non_dominated(&pool);
    let binding = binding_constraints(problem, &optimum);
    Ok(SizingResult {
        arch: problem.vehicle.architecture,
        optimum_urban_gain_pct: conventional_urban_mpg
            .map(|c| 100.0 * (optimum.urban_mpg / c - 1.0)),
        optimum,
        baseline,
        binding_constraints: binding,
        simulations,
        surface,
        grid: problem.grid,
        pareto,
        nsga2,
        refine_path,
        refine_note,
    })
}

fn binding_constraints(problem: &SizingProblem, e: &Evaluation) -> Vec<String> {
    let c = &problem.constraints;
    let p = &e.performance;
    let mut out = Vec::new();
    for (name, value, bound) in [
        ("t_0_96_kph_s", p.t_0_96_kph_s, c.t_0_96_kph_s),
        ("t_80_129_kph_s", p.t_80_129_kph_s, c.t_80_129_kph_s),
        ("top_speed_kph", p.top_speed_kph, c.top_speed_kph),
        ("peak_accel_mps2", p.peak_accel_mps2, c.peak_accel_mps2),
    ] {
        if let Some(b) = bound {
            let near = |lim: f64| (value - lim).abs() <= 0.02 * lim.abs();
            if b.max.is_some_and(near) || b.min.is_some_and(near) {
                out.push(name.to_string());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::b_isg;

    #[test]
    fn grid_spans_the_bounds() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.grid = [3, 4];
        let g = p.grid_points();
        assert_eq!(g.len(), 12);
        assert_eq!(g[0].rated_torque_nm, p.torque_nm[0]);
        assert_eq!(g[11].rated_speed_rpm, p.speed_rpm[1]);
    }

    #[test]
    fn bad_problems_name_the_field() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.grid = [1, 500];
        assert_eq!(p.validate().unwrap_err().field(), Some("grid[0]"));
        p.grid = [5, 5];
        p.torque_nm = [0.0, 10.0];
        assert_eq!(p.validate().unwrap_err().field(), Some("torque_nm"));
        assert!(SizingProblem::around_baseline(crate::presets::conventional()).is_err());
    }

    #[test]
    fn small_run_improves_on_or_matches_the_baseline_and_is_deterministic() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.grid = [3, 3];
        p.refine_iterations = 4;
        let run_once = || {
            let mut eval = sequential(&p);
            run(&p, &mut eval, &mut |_| true, Some(22.2)).unwrap()
        };
        let a = run_once();
        let b = run_once();
        assert_eq!(a.optimum, b.optimum);
        assert!(a.optimum.objective_mpg >= a.baseline.objective_mpg || !a.baseline.feasible);
        assert_eq!(a.surface.len(), 9);
        assert!(!a.pareto.is_empty());
        assert!(a.simulations >= 10);
    }

    #[test]
    fn nsga2_is_deterministic_for_a_seed_and_its_front_is_non_dominated() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.grid = [2, 2];
        p.method = SearchMethod::Grid;
        p.pareto = ParetoSearch {
            population: 4,
            generations: 2,
            seed: 7,
        };
        assert_eq!(p.planned_evaluations(), 1 + 4 + 9);
        let run_with = |p: &SizingProblem| {
            let mut eval = sequential(p);
            run(p, &mut eval, &mut |_| true, None).unwrap()
        };
        let a = run_with(&p);
        let b = run_with(&p);
        assert_eq!(a.nsga2, b.nsga2);
        assert_eq!(a.nsga2.len(), 9);
        assert_eq!(a.simulations, 1 + 4 + 9);
        for e in &a.nsga2 {
            assert!((p.torque_nm[0]..=p.torque_nm[1]).contains(&e.rated_torque_nm));
            assert!((p.speed_rpm[0]..=p.speed_rpm[1]).contains(&e.rated_speed_rpm));
        }
        p.pareto.seed = 8;
        let c = run_with(&p);
        assert_ne!(a.nsga2, c.nsga2, "another seed samples other designs");
        let all: Vec<&Evaluation> = a.surface.iter().chain(&a.nsga2).collect();
        assert!(!a.pareto.is_empty());
        for f in &a.pareto {
            assert!(!all.iter().any(|e| e.objective_mpg > f.objective_mpg
                && e.performance.t_0_96_kph_s < f.performance.t_0_96_kph_s));
        }
        assert!(a.optimum.objective_mpg >= a.baseline.objective_mpg || !a.baseline.feasible);
    }

    #[test]
    fn the_evt_generator_follows_the_motor_unless_told_not_to() {
        let mut p = SizingProblem::around_baseline(crate::presets::one_mode_evt()).unwrap();
        let base = p.vehicle.hybrid.clone().unwrap();
        let d = DesignPoint {
            rated_torque_nm: 2.0 * base.traction_machine.rated_torque_nm,
            rated_speed_rpm: 1.5 * base.traction_machine.rated_speed_rpm,
        };
        let gen = |p: &SizingProblem| p.vehicle_for(d).unwrap().hybrid.unwrap().generator.unwrap();
        let g0 = base.generator.clone().unwrap();
        let g = gen(&p);
        assert_eq!(g.rated_torque_nm, 2.0 * g0.rated_torque_nm);
        assert_eq!(g.rated_speed_rpm, 1.5 * g0.rated_speed_rpm);
        p.generator_follows_motor = false;
        assert_eq!(gen(&p), g0);
        // Mass scaling counts both machines: 3x the power of each at 1 kg/kW.
        p.generator_follows_motor = true;
        p.mass_kg_per_kw = 1.0;
        let added = p.vehicle_for(d).unwrap().mass_kg - p.vehicle.mass_kg;
        let both = 2.0 * rated_power_kw(&p.vehicle) * (3.0 - 1.0);
        assert!((added - both).abs() < 1e-9, "{added} vs {both}");
    }

    #[test]
    fn a_one_mode_evt_meets_the_constraints_only_with_mg1_sized_along() {
        // The largest design of the default bounds (2x torque, 1.6x speed).
        let mut p = SizingProblem::around_baseline(crate::presets::one_mode_evt()).unwrap();
        let d = DesignPoint {
            rated_torque_nm: p.torque_nm[1],
            rated_speed_rpm: p.speed_rpm[1],
        };
        let along = evaluate(&p, d).unwrap();
        assert!(along.feasible, "{:?}", along.violations);
        assert_eq!(along.generator, Some(d), "the baseline MG1 equals MG2");
        p.generator_follows_motor = false;
        let fixed = evaluate(&p, d).unwrap();
        assert!(!fixed.feasible);
        assert!(fixed
            .violations
            .iter()
            .any(|v| v.constraint == "t_0_96_kph_s" && v.value > 10.5));
    }

    #[test]
    fn bad_pareto_settings_name_the_field() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.pareto.population = 2;
        assert_eq!(p.validate().unwrap_err().field(), Some("pareto.population"));
        p.pareto.population = 8;
        p.pareto.generations = 99;
        assert_eq!(
            p.validate().unwrap_err().field(),
            Some("pareto.generations")
        );
    }

    #[test]
    fn cancelling_during_the_nsga2_search_stops_the_run() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.grid = [2, 2];
        p.pareto.population = 4;
        p.pareto.generations = 3;
        let mut eval = sequential(&p);
        let mut last = 0;
        let err = run(
            &p,
            &mut eval,
            &mut |pr| {
                last = pr.done;
                pr.done < 7
            },
            None,
        )
        .unwrap_err();
        assert!(err.to_string().contains("cancelled"));
        // Stopped within the first NSGA-II batch (designs 6..=10), not at the end of the search.
        assert!((7..=10).contains(&last), "{last}");
    }

    #[test]
    fn cancelling_stops_the_run() {
        let mut p = SizingProblem::around_baseline(b_isg()).unwrap();
        p.grid = [3, 3];
        let mut eval = sequential(&p);
        let err = run(&p, &mut eval, &mut |pr| pr.done < 2, None).unwrap_err();
        assert!(err.to_string().contains("cancelled"));
    }
}
