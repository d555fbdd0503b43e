//! Dynamic (forward) stepper: the vehicle speed is a state integrated from the forces the
//! powertrain delivers; a driver PI controller with trace feed-forward works the pedals
//! (commands an acceleration, which the powertrain meets or limits) to follow the trace.

use super::Recorder;
use crate::architectures::conventional::StepDemand;
use crate::architectures::Powertrain;
use crate::cycles::Cycle;

/// Integration step, s (ten steps per second of a 1 Hz cycle).
pub const DT_S: f64 = 0.1;
/// Driver proportional gain on speed error, 1/s.
pub const KP_PER_S: f64 = 2.0;
/// Driver integral gain on speed error, 1/s².
pub const KI_PER_S2: f64 = 0.5;

pub(crate) fn run(vehicle: &Powertrain, cycle: &Cycle, cold: bool, rec: &mut Recorder) {
    let mut state = vehicle.initial_state();
    let m_eq = vehicle.chassis().equivalent_mass_kg();
    let t0 = cycle.time_s[0];
    let mut v = cycle.speed_mps[0];
    let mut integral = 0.0;
    for k in 0..cycle.len() - 1 {
        let (ta, tb) = (cycle.time_s[k], cycle.time_s[k + 1]);
        let (va, vb) = (cycle.speed_mps[k], cycle.speed_mps[k + 1]);
        let grade = 0.5 * (cycle.grade[k] + cycle.grade[k + 1]);
        let slope = (vb - va) / (tb - ta);
        let n = ((tb - ta) / DT_S).round().max(1.0) as usize;
        let dt = (tb - ta) / n as f64;
        for i in 0..n {
            let t = ta + i as f64 * dt;
            let target = va + slope * (t - ta);
            let err = target - v;
            integral += err * dt;
            let mut a = slope + KP_PER_S * err + KI_PER_S2 * integral;
            // Hold the car at rest when the trace does (driver on the brake).
            if target <= 0.0 && slope <= 0.0 {
                a = a.min(0.0);
                integral = integral.min(0.0);
            }
            if v + a * dt < 0.0 {
                a = -v / dt;
            }
            let demand = StepDemand {
                time_s: t + 0.5 * dt - t0,
                dt_s: dt,
                speed_mps: v + 0.5 * a * dt,
                accel_mps2: a,
                grade,
                cold_start: cold,
                engine_torque_fraction: 1.0,
            };
            let mut r = vehicle.step(&mut state, &demand);
            let mut a_done = a;
            if r.shortfall_n > 0.0 {
                // The powertrain is at its limit: the car accelerates as its delivered force
                // allows. The step is kept as solved (re-solving at the lower demand would move
                // the operating point, e.g. let the engine fall back to idle, and the car would
                // never get going); the undelivered force became neither kinetic energy nor was
                // it supplied, so both terms drop by its work.
                a_done = a - r.shortfall_n / m_eq;
                let undelivered_j = r.shortfall_n * demand.speed_mps * dt;
                r.energy.kinetic -= undelivered_j;
                r.energy.unmet -= undelivered_j;
                // What is unmet is the part of the trace's own need (road load and the schedule's
                // acceleration) the car could not deliver, not the driver's correction on top.
                r.shortfall_n = (m_eq * (slope.min(a) - a_done)).max(0.0);
                // Anti-windup: do not integrate while saturated.
                integral -= err * dt;
            }
            let v_next = (v + a_done * dt).max(0.0);
            let v_mid = 0.5 * (v + v_next);
            rec.step(
                demand.time_s,
                dt,
                target + 0.5 * slope * dt,
                v_mid,
                v_mid * dt,
                &r,
            );
            v = v_next;
        }
        rec.speed_error(v - vb);
    }
}
