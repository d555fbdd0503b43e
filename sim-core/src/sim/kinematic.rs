//! Kinematic (backward) stepper: each step's speed and acceleration come straight from the
//! trace; the powertrain reports what it costs.

use super::Recorder;
use crate::architectures::conventional::StepDemand;
use crate::architectures::Powertrain;
use crate::cycles::Cycle;

pub(crate) fn run(vehicle: &Powertrain, cycle: &Cycle, cold: bool, rec: &mut Recorder) {
    let mut state = vehicle.initial_state();
    let t0 = cycle.time_s[0];
    for k in 0..cycle.len() - 1 {
        let dt = cycle.time_s[k + 1] - cycle.time_s[k];
        let (v0, v1) = (cycle.speed_mps[k], cycle.speed_mps[k + 1]);
        let demand = StepDemand {
            time_s: 0.5 * (cycle.time_s[k] + cycle.time_s[k + 1]) - t0,
            dt_s: dt,
            speed_mps: 0.5 * (v0 + v1),
            accel_mps2: (v1 - v0) / dt,
            grade: 0.5 * (cycle.grade[k] + cycle.grade[k + 1]),
            cold_start: cold,
            engine_torque_fraction: 1.0,
        };
        let r = vehicle.step(&mut state, &demand);
        rec.step(
            demand.time_s,
            dt,
            demand.speed_mps,
            demand.speed_mps,
            demand.speed_mps * dt,
            &r,
        );
        rec.speed_error(0.0);
    }
}
