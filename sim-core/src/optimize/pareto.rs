//! The two-objective trade-off: urban fuel economy (maximize) against 0-96 km/h time
//! (minimize), searched with NSGA-II (Deb et al. 2002) and reported as the non-dominated set of
//! every design a run evaluated.
//!
//! NSGA-II is the `optimizer` crate's seeded [`Nsga2Sampler`] (fast non-dominated sorting,
//! crowding distance, binary tournament, SBX crossover, polynomial mutation), driven through
//! its ask/tell interface: a whole generation is asked for, handed to the caller's
//! [`BatchEvaluator`] as one batch (the server spreads it over its cores), and told back. The
//! other constraints (top speed, peak acceleration, 80.5-128.7 km/h) enter as the sampler's
//! constraint values, so designs that break them lose every tournament against designs that
//! do not (Deb's constrained domination). Same seed, same problem: same designs, same front.

use super::{cancelled, BatchEvaluator, DesignPoint, Evaluation, Progress, SizingProblem};
use crate::error::{Result, SimError};
use optimizer::multi_objective::MultiObjectiveStudy;
use optimizer::parameter::{FloatParam, Parameter};
use optimizer::sampler::nsga2::Nsga2Sampler;
use optimizer::Direction;
use serde::{Deserialize, Serialize};

/// NSGA-II settings. `generations: 0` turns the search off; the front is then the
/// non-dominated set of the grid and refinement designs alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParetoSearch {
    /// Designs per generation, 4..=64.
    pub population: usize,
    /// Generations, 0..=30 (the first one is random within the bounds).
    pub generations: usize,
    /// Random seed: the same seed gives the same designs.
    pub seed: u64,
}

impl Default for ParetoSearch {
    /// 12 designs × 6 generations (73 simulations with the sampler's discovery design).
    fn default() -> Self {
        ParetoSearch {
            population: 12,
            generations: 6,
            seed: 1,
        }
    }
}

impl ParetoSearch {
    /// Largest population accepted.
    pub const MAX_POPULATION: usize = 64;
    /// Largest number of generations accepted.
    pub const MAX_GENERATIONS: usize = 30;

    /// Checks ranges; errors name the field (`pareto.population`, `pareto.generations`).
    pub fn validate(&self) -> Result<()> {
        if !(4..=Self::MAX_POPULATION).contains(&self.population) {
            return Err(SimError::invalid(
                "pareto.population",
                self.population,
                format!("4..={}", Self::MAX_POPULATION),
            ));
        }
        if self.generations > Self::MAX_GENERATIONS {
            return Err(SimError::invalid(
                "pareto.generations",
                self.generations,
                format!("0..={}", Self::MAX_GENERATIONS),
            ));
        }
        Ok(())
    }

    /// Simulations the search plans: one discovery design (the sampler learns the parameter
    /// ranges from it) and `population` per generation.
    pub fn planned_evaluations(&self) -> usize {
        if self.generations == 0 {
            0
        } else {
            1 + self.population * self.generations
        }
    }
}

/// Relative violation of every constraint except the 0-96 km/h time (an objective here);
/// `≤ 0` means met, as the sampler expects.
fn other_violations(e: &Evaluation) -> f64 {
    e.violations
        .iter()
        .filter(|v| v.constraint != "t_0_96_kph_s")
        .map(|v| v.relative().unwrap_or(1.0))
        .sum()
}

/// 0-96 km/h time as an objective: a design that never reaches 96 km/h gets 1000 s.
fn t_0_96_objective(e: &Evaluation) -> f64 {
    let t = e.performance.t_0_96_kph_s;
    if t.is_finite() {
        t
    } else {
        1000.0
    }
}

fn sampler_error(e: optimizer::Error) -> SimError {
    SimError::Unsupported {
        what: format!("NSGA-II: {e}"),
    }
}

/// Runs the NSGA-II search and returns every design it evaluated, generation by generation.
/// `done` counts finished simulations of the whole run (`total` planned); `progress` sees
/// each one and returns `false` to cancel, which ends the search after the current batch.
pub(super) fn nsga2(
    problem: &SizingProblem,
    eval: &mut BatchEvaluator<'_>,
    done: &mut usize,
    total: usize,
    progress: &mut dyn FnMut(Progress) -> bool,
) -> Result<Vec<Evaluation>> {
    let s = problem.pareto;
    if s.generations == 0 {
        return Ok(Vec::new());
    }
    let sampler = Nsga2Sampler::builder()
        .population_size(s.population)
        .seed(s.seed)
        .build();
    let study =
        MultiObjectiveStudy::with_sampler(vec![Direction::Maximize, Direction::Minimize], sampler);
    let torque = FloatParam::new(problem.torque_nm[0], problem.torque_nm[1]).name("torque");
    let speed = FloatParam::new(problem.speed_rpm[0], problem.speed_rpm[1]).name("speed");
    let mut out = Vec::with_capacity(s.planned_evaluations());
    for generation in 0..s.generations {
        // The first batch carries the sampler's discovery design as well.
        let n = s.population + usize::from(generation == 0);
        let mut trials = Vec::with_capacity(n);
        let mut points = Vec::with_capacity(n);
        for _ in 0..n {
            let mut trial = study.ask();
            let t = torque.suggest(&mut trial).map_err(sampler_error)?;
            let w = speed.suggest(&mut trial).map_err(sampler_error)?;
            points.push(DesignPoint {
                rated_torque_nm: t.clamp(problem.torque_nm[0], problem.torque_nm[1]),
                rated_speed_rpm: w.clamp(problem.speed_rpm[0], problem.speed_rpm[1]),
            });
            trials.push(trial);
        }
        let mut stop = false;
        let results = eval(&points, &mut || {
            *done += 1;
            if !progress(Progress { done: *done, total }) {
                stop = true;
            }
        });
        if stop {
            return Err(cancelled());
        }
        for (mut trial, result) in trials.into_iter().zip(results) {
            let e = result?;
            trial.set_constraints(vec![other_violations(&e)]);
            study
                .tell(
                    trial,
                    Ok::<_, String>(vec![e.objective_mpg, t_0_96_objective(&e)]),
                )
                .map_err(sampler_error)?;
            out.push(e);
        }
    }
    Ok(out)
}

/// The non-dominated designs among `pool`: no other design has both higher objective mpg and
/// a shorter 0-96 km/h time (designs that never reach 96 km/h are left out). Sorted by 0-96
/// time, one entry per design point.
pub fn non_dominated(pool: &[&Evaluation]) -> Vec<Evaluation> {
    let pool: Vec<&Evaluation> = pool
        .iter()
        .copied()
        .filter(|e| e.performance.t_0_96_kph_s.is_finite())
        .collect();
    let mut front: Vec<Evaluation> = pool
        .iter()
        .filter(|a| {
            !pool.iter().any(|b| {
                b.objective_mpg >= a.objective_mpg
                    && b.performance.t_0_96_kph_s <= a.performance.t_0_96_kph_s
                    && (b.objective_mpg > a.objective_mpg
                        || b.performance.t_0_96_kph_s < a.performance.t_0_96_kph_s)
            })
        })
        .map(|e| (*e).clone())
        .collect();
    front.sort_by(|a, b| {
        a.performance
            .t_0_96_kph_s
            .total_cmp(&b.performance.t_0_96_kph_s)
    });
    front.dedup_by(|a, b| a.design() == b.design());
    front
}
