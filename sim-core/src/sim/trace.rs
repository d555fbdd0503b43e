//! Per-step trace of a run, structure-of-arrays, in display units (km/h, rpm, kW).

use crate::architectures::conventional::StepResult;
use crate::units::{mps_to_kph, rad_per_s_to_rpm};
use serde::Serialize;
use std::fmt::Write;

/// One array per quantity; entry `i` is step `i` (values at the step's mid-time).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Trace {
    /// Mid-step time since start, s.
    pub time_s: Vec<f64>,
    /// Target speed, km/h.
    pub target_speed_kph: Vec<f64>,
    /// Achieved speed, km/h.
    pub speed_kph: Vec<f64>,
    /// Engine speed, rpm.
    pub engine_speed_rpm: Vec<f64>,
    /// Engine brake torque, N·m.
    pub engine_torque_nm: Vec<f64>,
    /// Engine brake power, kW.
    pub engine_power_kw: Vec<f64>,
    /// Fuel rate, g/s.
    pub fuel_rate_g_per_s: Vec<f64>,
    /// CVT ratio.
    pub cvt_ratio: Vec<f64>,
    /// Converter locked (1) or open (0).
    pub lockup: Vec<u8>,
    /// Power delivered to the wheels by the powertrain, kW.
    pub wheel_power_kw: Vec<f64>,
    /// Friction brake power, kW.
    pub brake_power_kw: Vec<f64>,
}

impl Trace {
    pub(crate) fn with_capacity(n: usize) -> Trace {
        let v = || Vec::with_capacity(n);
        Trace {
            time_s: v(),
            target_speed_kph: v(),
            speed_kph: v(),
            engine_speed_rpm: v(),
            engine_torque_nm: v(),
            engine_power_kw: v(),
            fuel_rate_g_per_s: v(),
            cvt_ratio: v(),
            lockup: Vec::with_capacity(n),
            wheel_power_kw: v(),
            brake_power_kw: v(),
        }
    }

    pub(crate) fn push(&mut self, t: f64, target_mps: f64, speed_mps: f64, r: &StepResult) {
        self.time_s.push(t);
        self.target_speed_kph.push(mps_to_kph(target_mps));
        self.speed_kph.push(mps_to_kph(speed_mps));
        self.engine_speed_rpm.push(rad_per_s_to_rpm(r.engine_speed));
        self.engine_torque_nm.push(r.engine_torque);
        self.engine_power_kw
            .push(r.engine_speed * r.engine_torque / 1000.0);
        self.fuel_rate_g_per_s.push(r.fuel_rate_g_per_s);
        self.cvt_ratio.push(r.ratio);
        self.lockup.push(u8::from(r.locked));
        self.wheel_power_kw.push(r.wheel_power_w / 1000.0);
        self.brake_power_kw.push(r.brake_power_w / 1000.0);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The trace as CSV with a unit-suffixed header.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "time_s,target_speed_kph,speed_kph,engine_speed_rpm,engine_torque_nm,engine_power_kw,fuel_rate_g_per_s,cvt_ratio,lockup,wheel_power_kw,brake_power_kw\n",
        );
        for i in 0..self.len() {
            let _ = writeln!(
                s,
                "{:.2},{:.3},{:.3},{:.1},{:.2},{:.3},{:.5},{:.4},{},{:.3},{:.3}",
                self.time_s[i],
                self.target_speed_kph[i],
                self.speed_kph[i],
                self.engine_speed_rpm[i],
                self.engine_torque_nm[i],
                self.engine_power_kw[i],
                self.fuel_rate_g_per_s[i],
                self.cvt_ratio[i],
                self.lockup[i],
                self.wheel_power_kw[i],
                self.brake_power_kw[i]
            );
        }
        s
    }
}
