//! Spark-ignition engine: a steady-state fuel map scaled from the Saturn 1.9 L map to the
//! paper's 2.2 L ratings, a wide-open-throttle curve through the paper's two points,
//! closed-throttle (motoring) torque, idle and deceleration fuel cut-off.
//!
//! ## Scaling method
//! The paper's engine (102 kW at 5200 rpm, 198 N·m at 4400 rpm) has no public map. The base map
//! is ADVISOR's `FC_SI95` (Saturn 1.9 L DOHC I4, SAE 910676), scaled the standard ADVISOR way
//! (`fc_spd_scale`, `fc_trq_scale`): the fuel map keeps its shape in normalized speed
//! ω / ω_rated and torque T / T_max, with ω_rated the speed of rated power (6000 rpm base,
//! 5200 rpm target) and T_max the peak of the WOT curve (165.4 N·m base, 198 N·m target). Brake
//! specific fuel consumption at a normalized point is unchanged, so the fuel rate scales by
//! k_ω·k_T.
//!
//! One uniform scaling cannot place both rating points (the base WOT peaks near 2500 rpm, which
//! would land at 2170 rpm), so the WOT curve gets its own shape: below the torque peak, the
//! base curve's low-speed shape with speed normalized by its first torque peak (2500 rpm) mapped
//! onto 4400 rpm; between 4400 and 5200 rpm a straight line to the rated-power torque
//! (102 kW / 5200 rpm = 187.3 N·m); above, a straight line down to 90 % of rated power at the
//! maximum speed, so that power peaks at 5200 rpm.
//!
//! Below the map's lowest torque row the fuel rate follows the Willans line through the two
//! lowest rows (fuel rate is close to linear in torque at fixed speed), floored at zero.
//! Closed-throttle torque uses ADVISOR's correlation for its maps
//! `-(4.448/3.281)·V_d[L]·61.02/24·(9 (ω/ω_max)² + 14 ω/ω_max)` N·m.

use crate::interp::{Grid2, Table1};
use crate::units::rpm_to_rad_per_s;
use crate::vehicle::EngineDoc;
use serde::Deserialize;
use std::sync::OnceLock;

const SATURN_MAP_JSON: &str =
    include_str!("../../../assets/maps/engine_FC_SI95_saturn_1p9L_95kW.json");
/// Base map's speed of rated power (95 kW at 6000 rpm), rpm.
const BASE_RATED_SPEED_RPM: f64 = 6000.0;
/// Columns prepended below the map's lowest torque row (Willans extension).
const WILLANS_COLUMNS: usize = 3;
/// Base map's first WOT torque peak, rpm (165.4 N·m at 2500 rpm).
const BASE_TORQUE_PEAK_SPEED_RPM: f64 = 2500.0;

#[derive(Deserialize)]
struct Indexed {
    values: Vec<f64>,
}

#[derive(Deserialize)]
struct SaturnMap {
    speed_rpm: Vec<f64>,
    #[serde(rename = "torque_Nm")]
    torque_nm: Vec<f64>,
    fuel_rate_g_per_s_derived: Nested,
    #[serde(rename = "wot_torque_Nm")]
    wot_torque_nm: Indexed,
}

#[derive(Deserialize)]
struct Nested {
    values: Vec<Vec<f64>>,
}

fn base_map() -> &'static SaturnMap {
    static MAP: OnceLock<SaturnMap> = OnceLock::new();
    MAP.get_or_init(|| {
        // The asset is part of the source tree and checked by a test; failing here is a build defect.
        serde_json::from_str(SATURN_MAP_JSON).expect("embedded FC_SI95 map is valid JSON")
    })
}

/// Fastest change of engine speed the transmission imposes, rad/s² (2865 rpm/s): a CVT
/// kickdown takes the engine from cruise to rated speed in about 1-1.5 s, and a converter
/// launch flares the engine from idle to its stall speed in about as long. At this rate the
/// 2.2 L engine's inertia torque is 51 N·m of its 198. It binds only in short steps (the dynamic
/// method's 0.1 s): a 1 Hz kinematic step allows 2865 rpm of change.
pub const MAX_SPEED_RATE_RAD_PER_S2: f64 = 300.0;

/// A scaled engine model, SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    fuel_map: Grid2,
    wot: Table1,
    closed_throttle_coefficient: f64,
    /// Idle speed, rad/s.
    pub idle_speed: f64,
    /// Maximum speed, rad/s.
    pub max_speed: f64,
    /// Rated power, W.
    pub peak_power_w: f64,
    /// Speed of rated power, rad/s.
    pub peak_power_speed: f64,
    /// Rotating inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// Torque build-up time constant, s.
    pub torque_build_up_time_s: f64,
    /// Lowest speed for deceleration fuel cut-off, rad/s.
    pub fuel_cut_off_min_speed: f64,
}

impl Engine {
    /// Builds the scaled engine from its document.
    pub fn from_doc(doc: &EngineDoc) -> Engine {
        let base = base_map();
        let base_peak_torque = base
            .wot_torque_nm
            .values
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let k_speed = doc.peak_power_speed_rpm / BASE_RATED_SPEED_RPM;
        let k_torque = doc.peak_torque_nm / base_peak_torque;
        let speeds: Vec<f64> = base
            .speed_rpm
            .iter()
            .map(|&n| rpm_to_rad_per_s(n * k_speed))
            .collect();
        let torques: Vec<f64> = base.torque_nm.iter().map(|&t| t * k_torque).collect();
        // Below the lowest row the fuel rate follows the Willans line through the two lowest
        // rows: prepend WILLANS_COLUMNS columns on that line, so one bilinear lookup serves all
        // torques (the line is exact under bilinear interpolation; the zero floor is applied
        // after the lookup).
        let n_t = torques.len() + WILLANS_COLUMNS;
        let mut z = Vec::with_capacity(speeds.len() * n_t);
        for row in &base.fuel_rate_g_per_s_derived.values {
            let f0 = row[0] * k_speed * k_torque;
            let f1 = row[1] * k_speed * k_torque;
            for k in (1..=WILLANS_COLUMNS).rev() {
                z.push(f0 - (f1 - f0) * k as f64);
            }
            z.extend(row.iter().map(|f| f * k_speed * k_torque));
        }
        let step = torques[1] - torques[0];
        let fuel_map = Grid2::new(
            speeds[0],
            speeds[1] - speeds[0],
            speeds.len(),
            torques[0] - step * WILLANS_COLUMNS as f64,
            step,
            n_t,
            z,
        );

        // WOT curve (see module docs).
        let n_tq = doc.peak_torque_speed_rpm;
        let n_pw = doc.peak_power_speed_rpm;
        let n_max = doc.max_speed_rpm;
        let base_wot = Table1::new(base.speed_rpm.clone(), base.wot_torque_nm.values.clone());
        let base_at_peak = base_wot.eval(BASE_TORQUE_PEAK_SPEED_RPM);
        let mut wx = Vec::new();
        let mut wy = Vec::new();
        let n_lo = (doc.idle_speed_rpm * 0.8).min(n_tq * 0.2);
        for i in 0..=16 {
            let n = n_lo + (n_tq - n_lo) * i as f64 / 16.0;
            let shape = base_wot.eval(n / n_tq * BASE_TORQUE_PEAK_SPEED_RPM) / base_at_peak;
            wx.push(rpm_to_rad_per_s(n));
            wy.push(doc.peak_torque_nm * shape.min(1.0));
        }
        let t_rated = doc.peak_power_w / rpm_to_rad_per_s(n_pw);
        wx.push(rpm_to_rad_per_s(n_pw));
        wy.push(t_rated);
        if n_max > n_pw + 1.0 {
            wx.push(rpm_to_rad_per_s(n_max));
            wy.push(0.9 * doc.peak_power_w / rpm_to_rad_per_s(n_max));
        }
        Engine {
            fuel_map,
            wot: Table1::new(wx, wy),
            closed_throttle_coefficient: 4.448 / 3.281 * doc.displacement_l * 61.02 / 24.0,
            idle_speed: rpm_to_rad_per_s(doc.idle_speed_rpm),
            max_speed: rpm_to_rad_per_s(doc.max_speed_rpm),
            peak_power_w: doc.peak_power_w,
            peak_power_speed: rpm_to_rad_per_s(doc.peak_power_speed_rpm),
            inertia_kg_m2: doc.inertia_kg_m2,
            torque_build_up_time_s: doc.torque_build_up_time_s,
            fuel_cut_off_min_speed: rpm_to_rad_per_s(doc.fuel_cut_off_min_speed_rpm),
        }
    }

    /// Wide-open-throttle torque at speed `w` (rad/s), N·m; zero above the maximum speed.
    #[inline]
    pub fn max_torque(&self, w: f64) -> f64 {
        if w > self.max_speed * 1.0001 {
            0.0
        } else {
            self.wot.eval(w)
        }
    }

    /// Closed-throttle (motoring) torque at speed `w`, N·m (negative).
    #[inline]
    pub fn closed_throttle_torque(&self, w: f64) -> f64 {
        let r = w / self.max_speed;
        -self.closed_throttle_coefficient * (9.0 * r * r + 14.0 * r)
    }

    /// Steady-state fuel rate (g/s) at speed `w` (rad/s) and brake torque `t` (N·m), fuel on.
    #[inline]
    pub fn fuel_rate(&self, w: f64, t: f64) -> f64 {
        self.fuel_map.eval(w, t).max(0.0)
    }

    /// Brake thermal efficiency at (`w`, `t`), 0..1.
    pub fn efficiency(&self, w: f64, t: f64) -> f64 {
        let f = self.fuel_rate(w, t);
        if f <= 0.0 || t <= 0.0 {
            0.0
        } else {
            w * t / (f * crate::fuel::GASOLINE_LHV_J_PER_G)
        }
    }

    /// The WOT curve's breakpoints: (rad/s, N·m).
    pub fn wot_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.wot
            .xs()
            .iter()
            .copied()
            .zip(self.wot.ys().iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::conventional;
    use crate::units::rpm_to_rad_per_s as rpm;

    #[test]
    fn wot_passes_through_the_papers_two_points() {
        let e = Engine::from_doc(&conventional().engine);
        assert!((e.max_torque(rpm(4400.0)) - 198.0).abs() < 1e-6);
        assert!((e.max_torque(rpm(5200.0)) * rpm(5200.0) - 102_000.0).abs() < 1.0);
        // Rated power is the peak of the power curve and 198 N·m the peak of the torque curve.
        for n in (800..6300).step_by(50) {
            let w = rpm(n as f64);
            assert!(e.max_torque(w) * w <= 102_000.0 + 1e-6, "{n} rpm");
            assert!(e.max_torque(w) <= 198.0 + 1e-9, "{n} rpm");
        }
    }

    #[test]
    fn best_efficiency_is_the_base_maps() {
        // Scaling keeps BSFC: the best point is the base map's 34-35 % (244.8 g/kWh at LHV 42.6).
        let e = Engine::from_doc(&conventional().engine);
        let mut best: f64 = 0.0;
        for n in (1000..5200).step_by(100) {
            for t in (20..198).step_by(2) {
                if (t as f64) <= e.max_torque(rpm(n as f64)) {
                    best = best.max(e.efficiency(rpm(n as f64), t as f64));
                }
            }
        }
        assert!(best > 0.33 && best < 0.36, "best efficiency {best}");
    }

    #[test]
    fn fuel_rate_rises_with_torque_and_motoring_torque_is_negative() {
        let e = Engine::from_doc(&conventional().engine);
        let w = rpm(2000.0);
        let mut last = -1.0;
        for t in [0.0, 10.0, 30.0, 60.0, 120.0, 180.0] {
            let f = e.fuel_rate(w, t);
            assert!(f > last, "fuel at {t} N·m");
            last = f;
        }
        assert!(e.closed_throttle_torque(w) < -10.0 && e.closed_throttle_torque(w) > -60.0);
        // Idle fuel of a warm 2.2 L engine: 0.1-0.3 g/s.
        let idle = e.fuel_rate(e.idle_speed, 10.0);
        assert!(idle > 0.1 && idle < 0.3, "idle fuel {idle} g/s");
    }
}
