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
    /// Engine running (1) or stopped (0).
    pub engine_on: Vec<u8>,
    /// Battery state of charge at the end of the step (0 without a battery).
    pub soc: Vec<f64>,
    /// Battery terminal power, kW (positive = discharge).
    pub battery_power_kw: Vec<f64>,
    /// Traction machine speed, rpm.
    pub machine_speed_rpm: Vec<f64>,
    /// Traction machine torque, N·m.
    pub machine_torque_nm: Vec<f64>,
    /// Second machine (EVT MG1) speed, rpm.
    pub generator_speed_rpm: Vec<f64>,
    /// Second machine torque, N·m.
    pub generator_torque_nm: Vec<f64>,
    /// EVT mode (0 where not applicable).
    pub mode: Vec<u8>,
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
            engine_on: Vec::with_capacity(n),
            soc: v(),
            battery_power_kw: v(),
            machine_speed_rpm: v(),
            machine_torque_nm: v(),
            generator_speed_rpm: v(),
            generator_torque_nm: v(),
            mode: Vec::with_capacity(n),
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
        self.engine_on.push(u8::from(r.engine_on));
        self.soc.push(r.soc);
        self.battery_power_kw.push(r.battery_power_w / 1000.0);
        self.machine_speed_rpm
            .push(rad_per_s_to_rpm(r.machine_speed));
        self.machine_torque_nm.push(r.machine_torque);
        self.generator_speed_rpm
            .push(rad_per_s_to_rpm(r.generator_speed));
        self.generator_torque_nm.push(r.generator_torque);
        self.mode.push(r.mode);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// A 64-bit FNV-1a hash of the whole trace, as 16 lowercase hex digits.
    ///
    /// Every channel is hashed in declaration order: its name, its length, then each value's
    /// exact bit pattern (`f64::to_bits`, little-endian; `u8` channels as one byte), so any change
    /// of any value in any channel changes the digest, and the answer is the same on every
    /// target (native and wasm32). FNV-1a: Fowler, Noll, Vo, <http://www.isthe.com/chongo/tech/comp/fnv/>
    /// (offset basis 0xcbf29ce484222325, prime 0x100000001b3). Used by the golden regression
    /// tests (`sim-core/tests/golden.rs`).
    pub fn digest(&self) -> String {
        let mut h = Fnv1a::new();
        let f64_channels: [(&str, &[f64]); 16] = [
            ("time_s", &self.time_s),
            ("target_speed_kph", &self.target_speed_kph),
            ("speed_kph", &self.speed_kph),
            ("engine_speed_rpm", &self.engine_speed_rpm),
            ("engine_torque_nm", &self.engine_torque_nm),
            ("engine_power_kw", &self.engine_power_kw),
            ("fuel_rate_g_per_s", &self.fuel_rate_g_per_s),
            ("cvt_ratio", &self.cvt_ratio),
            ("wheel_power_kw", &self.wheel_power_kw),
            ("brake_power_kw", &self.brake_power_kw),
            ("soc", &self.soc),
            ("battery_power_kw", &self.battery_power_kw),
            ("machine_speed_rpm", &self.machine_speed_rpm),
            ("machine_torque_nm", &self.machine_torque_nm),
            ("generator_speed_rpm", &self.generator_speed_rpm),
            ("generator_torque_nm", &self.generator_torque_nm),
        ];
        for (name, values) in f64_channels {
            h.channel(name, values.len());
            for v in values {
                h.bytes(&v.to_bits().to_le_bytes());
            }
        }
        let u8_channels: [(&str, &[u8]); 3] = [
            ("lockup", &self.lockup),
            ("engine_on", &self.engine_on),
            ("mode", &self.mode),
        ];
        for (name, values) in u8_channels {
            h.channel(name, values.len());
            h.bytes(values);
        }
        format!("{:016x}", h.0)
    }

    /// The trace as CSV with a unit-suffixed header.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "time_s,target_speed_kph,speed_kph,engine_speed_rpm,engine_torque_nm,engine_power_kw,fuel_rate_g_per_s,cvt_ratio,lockup,wheel_power_kw,brake_power_kw,engine_on,soc,battery_power_kw,machine_speed_rpm,machine_torque_nm,generator_speed_rpm,generator_torque_nm,mode\n",
        );
        for i in 0..self.len() {
            let _ = writeln!(
                s,
                "{:.2},{:.3},{:.3},{:.1},{:.2},{:.3},{:.5},{:.4},{},{:.3},{:.3},{},{:.5},{:.3},{:.1},{:.2},{:.1},{:.2},{}",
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
                self.brake_power_kw[i],
                self.engine_on[i],
                self.soc[i],
                self.battery_power_kw[i],
                self.machine_speed_rpm[i],
                self.machine_torque_nm[i],
                self.generator_speed_rpm[i],
                self.generator_torque_nm[i],
                self.mode[i]
            );
        }
        s
    }
}

/// 64-bit FNV-1a state (see [`Trace::digest`]).
struct Fnv1a(u64);

impl Fnv1a {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn new() -> Fnv1a {
        Fnv1a(Fnv1a::OFFSET_BASIS)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(Fnv1a::PRIME);
        }
    }

    /// A channel's header: its name and length (as u64, the same on 32- and 64-bit targets).
    fn channel(&mut self, name: &str, len: usize) {
        self.bytes(name.as_bytes());
        self.bytes(&(len as u64).to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        // Test vectors of the FNV reference page: "" and "a".
        let mut h = Fnv1a::new();
        h.bytes(b"");
        assert_eq!(h.0, 0xcbf2_9ce4_8422_2325);
        h.bytes(b"a");
        assert_eq!(h.0, 0xaf63_dc4c_8601_ec8c);
        let mut h = Fnv1a::new();
        h.bytes(b"foobar");
        assert_eq!(h.0, 0x8594_4171_f739_67e8);
    }

    #[test]
    fn digest_sees_every_value() {
        let mut t = Trace::with_capacity(2);
        t.time_s = vec![0.5, 1.5];
        t.soc = vec![0.6, 0.6];
        t.mode = vec![1, 1];
        let d0 = t.digest();
        assert_eq!(d0.len(), 16);
        assert_eq!(d0, t.clone().digest());
        let mut u = t.clone();
        u.soc[1] = 0.6 + f64::EPSILON;
        assert_ne!(u.digest(), d0);
        let mut u = t.clone();
        u.mode[0] = 2;
        assert_ne!(u.digest(), d0);
        // Moving a value from one channel to another changes it too.
        let mut u = t.clone();
        u.soc.pop();
        u.battery_power_kw.push(0.6);
        assert_ne!(u.digest(), d0);
    }
}
