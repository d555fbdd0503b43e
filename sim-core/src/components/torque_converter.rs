//! Torque converter: capacity (K-factor) and torque-ratio curves against speed ratio, solved
//! quasi-statically, plus a lock-up clutch.
//!
//! Pump torque T_p = (ω_p / K(SR))², turbine torque T_t = TR(SR)·T_p, SR = ω_t / ω_p.
//! TR falls linearly from the stall ratio at SR = 0 to 1 at the coupling point and stays 1
//! above it; K rises towards coupling. The shape of K(SR)/K_stall is that of a typical
//! single-stage three-element converter (Kotwicki, "Dynamic models for torque converter
//! equipped vehicles", SAE 820393, fig. 3).

use crate::interp::Table1;
use crate::units::RAD_PER_S_PER_RPM;
use crate::vehicle::TorqueConverterDoc;

/// Speed-ratio breakpoints of the normalized capacity curve.
const K_SR: [f64; 11] = [0.0, 0.3, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98, 0.995];
/// K(SR) / K(0) at those breakpoints.
const K_SHAPE: [f64; 11] = [1.0, 1.0, 1.03, 1.07, 1.15, 1.3, 1.42, 1.7, 2.6, 4.5, 9.0];

/// Torque converter parameters, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueConverter {
    /// Stall capacity factor, (rad/s)/sqrt(N·m).
    pub stall_k: f64,
    /// Torque ratio at stall.
    pub stall_torque_ratio: f64,
    /// Speed ratio where the torque ratio reaches 1.
    pub coupling_speed_ratio: f64,
    /// Vehicle speed above which the lock-up clutch is closed, m/s.
    pub lockup_speed_mps: f64,
    /// Inverse of SR·K(SR)/sqrt(TR(SR)): speed ratio against ω_t / sqrt(T_t).
    inverse: Table1,
}

/// Highest speed ratio the inverse table covers (coupling region).
const SR_MAX: f64 = 0.99;

/// Operating point of the converter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConverterPoint {
    /// Pump (engine side) speed, rad/s.
    pub pump_speed: f64,
    /// Pump torque, N·m.
    pub pump_torque: f64,
    /// Turbine torque, N·m.
    pub turbine_torque: f64,
}

impl TorqueConverter {
    /// From the document.
    pub fn from_doc(doc: &TorqueConverterDoc) -> TorqueConverter {
        let mut tc = TorqueConverter {
            stall_k: doc.stall_k_factor_rpm_per_sqrt_nm * RAD_PER_S_PER_RPM,
            stall_torque_ratio: doc.stall_torque_ratio,
            coupling_speed_ratio: doc.coupling_speed_ratio,
            lockup_speed_mps: doc.lockup_speed_kph / 3.6,
            inverse: Table1::new(vec![0.0, 1.0], vec![0.0, 1.0]),
        };
        // g(SR) increases strictly, so its samples (g, SR) form the inverse table.
        let n = 200;
        let (gs, srs): (Vec<f64>, Vec<f64>) = (0..=n)
            .map(|i| {
                let sr = SR_MAX * i as f64 / n as f64;
                (sr * tc.k_factor(sr) / tc.torque_ratio(sr).sqrt(), sr)
            })
            .unzip();
        tc.inverse = Table1::new(gs, srs);
        tc
    }

    /// Capacity factor at speed ratio `sr`, (rad/s)/sqrt(N·m).
    #[inline]
    pub fn k_factor(&self, sr: f64) -> f64 {
        let sr = sr.clamp(0.0, K_SR[K_SR.len() - 1]);
        let mut i = 1;
        while K_SR[i] < sr {
            i += 1;
        }
        let f = (sr - K_SR[i - 1]) / (K_SR[i] - K_SR[i - 1]);
        self.stall_k * (K_SHAPE[i - 1] + f * (K_SHAPE[i] - K_SHAPE[i - 1]))
    }

    /// Torque ratio at speed ratio `sr`.
    #[inline]
    pub fn torque_ratio(&self, sr: f64) -> f64 {
        if sr >= self.coupling_speed_ratio {
            1.0
        } else {
            self.stall_torque_ratio
                - (self.stall_torque_ratio - 1.0) * sr.max(0.0) / self.coupling_speed_ratio
        }
    }

    /// Operating point with the pump at `pump_speed` and the turbine at `turbine_speed`.
    /// Above SR = 1 (turbine overrunning) the converter is taken to transmit no torque.
    #[inline]
    pub fn at_speeds(&self, pump_speed: f64, turbine_speed: f64) -> ConverterPoint {
        let sr = if pump_speed > 0.0 {
            turbine_speed / pump_speed
        } else {
            1.0
        };
        if sr >= 0.995 {
            return ConverterPoint {
                pump_speed,
                pump_torque: 0.0,
                turbine_torque: 0.0,
            };
        }
        let k = self.k_factor(sr);
        let tp = (pump_speed / k).powi(2);
        ConverterPoint {
            pump_speed,
            pump_torque: tp,
            turbine_torque: self.torque_ratio(sr) * tp,
        }
    }

    /// Pump speed and torque that deliver `turbine_torque` (> 0) at `turbine_speed` (≥ 0):
    /// SR from the inverse of SR·K(SR)/sqrt(TR(SR)) = ω_t / sqrt(T_t) (tabulated once, since
    /// the left side increases with SR), then T_p = T_t / TR and ω_p = K·sqrt(T_p).
    #[inline]
    pub fn for_turbine(&self, turbine_speed: f64, turbine_torque: f64) -> ConverterPoint {
        let sr = self.inverse.eval(turbine_speed / turbine_torque.sqrt());
        let tr = self.torque_ratio(sr);
        let tp = turbine_torque / tr;
        let wp = self.k_factor(sr) * tp.sqrt();
        ConverterPoint {
            pump_speed: wp.max(turbine_speed),
            pump_torque: tp,
            turbine_torque,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::conventional;

    fn tc() -> TorqueConverter {
        TorqueConverter::from_doc(conventional().torque_converter.as_ref().unwrap())
    }

    #[test]
    fn solving_for_the_turbine_inverts_the_speed_form() {
        let c = tc();
        for (wt, tt) in [(0.0, 50.0), (50.0, 120.0), (150.0, 80.0), (200.0, 300.0)] {
            let p = c.for_turbine(wt, tt);
            let back = c.at_speeds(p.pump_speed, wt);
            assert!(
                (back.turbine_torque - tt).abs() / tt < 1e-4,
                "{wt} {tt}: {p:?} {back:?}"
            );
        }
    }

    #[test]
    fn converter_never_creates_power() {
        let c = tc();
        for wp in [80.0, 150.0, 250.0] {
            for i in 0..20 {
                let wt = wp * i as f64 / 20.0;
                let p = c.at_speeds(wp, wt);
                assert!(p.turbine_torque * wt <= p.pump_torque * wp + 1e-9);
            }
        }
    }

    #[test]
    fn stall_speed_is_plausible() {
        // Stall at about 180 N·m of engine torque: 1800-2600 rpm for a 2 L-class car.
        let stall_rpm = tc().stall_k * 180f64.sqrt() * 30.0 / std::f64::consts::PI;
        assert!(stall_rpm > 1800.0 && stall_rpm < 2600.0, "{stall_rpm}");
    }
}
