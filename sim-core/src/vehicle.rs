//! The vehicle document: every parameter of a simulated vehicle, as JSON with unit-suffixed keys.
//!
//! Documents are validated once after loading ([`VehicleDoc::validate`]); unknown keys are
//! rejected. The presets hold the paper's vehicles. Every value the paper does not give is
//! chosen from a public source, written beside it; the conventional calibration is frozen here
//! and reused unchanged by the hybrids.

use crate::architectures::ArchId;
use crate::components::battery::BatteryDoc;
use crate::components::electric_machine::ElectricMachineDoc;
use crate::error::{Result, SimError};
use serde::{Deserialize, Serialize};

/// A complete vehicle description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleDoc {
    /// Free-text name.
    pub name: String,
    /// Powertrain architecture.
    pub architecture: ArchId,
    /// Test mass (curb mass plus test load), kg.
    pub mass_kg: f64,
    /// Frontal area, m².
    pub frontal_area_m2: f64,
    /// Aerodynamic drag coefficient, dimensionless.
    pub drag_coefficient: f64,
    /// Air density, kg/m³.
    pub air_density_kg_per_m3: f64,
    /// Tire rolling-resistance coefficient, dimensionless.
    pub rolling_resistance_coefficient: f64,
    /// Tire rolling radius, m.
    pub tire_rolling_radius_m: f64,
    /// Peak tire-road friction coefficient for the traction limit.
    pub tire_road_friction: f64,
    /// Wheelbase, m.
    pub wheelbase_m: f64,
    /// Height of the centre of gravity, m.
    pub cg_height_m: f64,
    /// Share of the static weight on the (driven) front axle, 0..1.
    pub front_weight_fraction: f64,
    /// Rotational inertia of all four wheels, tires, brakes and half shafts, kg·m².
    pub wheels_inertia_kg_m2: f64,
    /// Accessory load taken from the crankshaft (alternator-fed electrics, power steering), W.
    pub accessory_power_w: f64,
    /// Final drive.
    pub final_drive: FinalDriveDoc,
    /// Engine.
    pub engine: EngineDoc,
    /// Continuously variable transmission.
    pub cvt: CvtDoc,
    /// Torque converter (absent where a starting clutch replaces it).
    pub torque_converter: Option<TorqueConverterDoc>,
    /// FTP-75 bag 1 cold-start model.
    pub cold_start: ColdStartDoc,
    /// Hybrid components and energy management (absent for the conventional vehicle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hybrid: Option<HybridDoc>,
}

/// The electric side of a hybrid: machines, battery, coupling and energy management.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HybridDoc {
    /// The traction machine the optimizer sizes (ISG, or MG2 of an EVT).
    pub traction_machine: ElectricMachineDoc,
    /// The EVTs' second machine (MG1, on the sun gear); absent for single-machine hybrids.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<ElectricMachineDoc>,
    /// ISGs: machine speed over crankshaft speed (belt 1.60, crank 1.00); strong C-ISG:
    /// machine speed over CVT input speed (1.00).
    pub machine_ratio: f64,
    /// Efficiency of the machine's coupling (belt drive), 0..1.
    pub machine_coupling_efficiency: f64,
    /// Battery pack.
    pub battery: BatteryDoc,
    /// EVT gear sets (absent for the parallel hybrids).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evt: Option<EvtDoc>,
    /// Energy management.
    pub control: ControlDoc,
}

/// Planetary gear sets of an electric variable transmission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvtDoc {
    /// Ring over sun teeth of each planetary gear set used.
    pub ring_over_sun: Vec<f64>,
    /// Speed ratio from the traction machine (MG2) to the planetary output (one-mode EVT: 2.21).
    pub motor_reduction_ratio: f64,
    /// Mechanical efficiency of the gear train (mesh, spin and pump), 0..1.
    pub gear_efficiency: f64,
}

/// The paper's "lowest total system loss" strategy (eqs. 4-9) and the SOC window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlDoc {
    /// w_e, weight of the engine loss.
    pub weight_engine: f64,
    /// w_m, weight of the machine losses.
    pub weight_machine: f64,
    /// w_t, weight of the transmission loss.
    pub weight_transmission: f64,
    /// w_b, weight of the battery I²R loss.
    pub weight_battery: f64,
    /// w_c1 on urban cycles (paper: 1.70).
    pub weight_recharge_base_urban: f64,
    /// w_c1 on the highway cycle (paper: 1.97).
    pub weight_recharge_base_highway: f64,
    /// w_c2, slope of the recharge weight with (SOC - target SOC) (paper: -3.0).
    pub weight_recharge_slope: f64,
    /// Lower SOC limit (paper eq. 15: 0.52).
    pub soc_min: f64,
    /// Upper SOC limit (paper eq. 14: 0.68).
    pub soc_max: f64,
    /// The "final SOC" of eq. 4 the strategy steers to.
    pub soc_target: f64,
    /// Initial SOC of a single run.
    pub soc_initial: f64,
    /// Mild hybrids (with a converter): the lock-up clutch stays closed in deceleration down to
    /// this speed while the engine spins, so the crank machine can regenerate, km/h.
    pub coast_lockup_speed_kph: f64,
    /// SOC at which the full-pedal tests run. The presets use the SOC floor (0.52): there the
    /// strategy may not propel from the battery, which is the sustained worst case and what the
    /// paper's mild-hybrid figures show (its B-ISG and C-ISG accelerate as the conventional
    /// vehicle scaled by mass). Raise it (e.g. to 0.60) to rate performance with battery assist.
    pub performance_soc: f64,
}

/// Final drive (differential) parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalDriveDoc {
    /// Ratio, input speed over output speed.
    pub ratio: f64,
    /// Mechanical efficiency, 0..1.
    pub efficiency: f64,
}

/// Engine parameters: a base fuel map scaled to the ratings given here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineDoc {
    /// Id of the base fuel map (only `FC_SI95`, the Saturn 1.9 L map, ships).
    pub base_map: String,
    /// Displacement, L (used by the closed-throttle torque correlation).
    pub displacement_l: f64,
    /// Rated (peak) power, W.
    pub peak_power_w: f64,
    /// Speed of rated power, rpm.
    pub peak_power_speed_rpm: f64,
    /// Peak torque, N·m.
    pub peak_torque_nm: f64,
    /// Speed of peak torque, rpm.
    pub peak_torque_speed_rpm: f64,
    /// Idle speed, rpm.
    pub idle_speed_rpm: f64,
    /// Maximum (governed) speed, rpm.
    pub max_speed_rpm: f64,
    /// Rotating inertia of crank, flywheel and converter pump, kg·m².
    pub inertia_kg_m2: f64,
    /// First-order time constant of torque build-up after a throttle step, s.
    pub torque_build_up_time_s: f64,
    /// Below this speed fuel cut-off in deceleration ends and the engine idles, rpm.
    pub fuel_cut_off_min_speed_rpm: f64,
}

/// CVT parameters: ratio range, ratio schedule and losses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CvtDoc {
    /// Lowest (overdrive) ratio, input over output speed.
    pub min_ratio: f64,
    /// Highest (launch) ratio.
    pub max_ratio: f64,
    /// Engine-speed floor of the ratio schedule at zero load, rpm.
    pub schedule_floor_rpm: f64,
    /// How fast the floor rises with demanded engine power, rpm per kW.
    pub schedule_floor_rise_rpm_per_kw: f64,
    /// Speed-independent part of the spin and pump loss, N·m at the input shaft.
    pub spin_loss_torque_nm: f64,
    /// Speed-proportional part of the spin and pump loss, N·m per 1000 rpm of input speed.
    pub spin_loss_torque_nm_per_krpm: f64,
    /// Load-dependent belt/variator loss as a fraction of the transmitted input torque.
    pub belt_loss_fraction: f64,
}

/// Torque converter parameters (K-factor and torque-ratio curves, lock-up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueConverterDoc {
    /// Capacity factor at stall, rpm / sqrt(N·m) of pump torque.
    pub stall_k_factor_rpm_per_sqrt_nm: f64,
    /// Torque ratio at stall.
    pub stall_torque_ratio: f64,
    /// Speed ratio at the coupling point (torque ratio reaches 1).
    pub coupling_speed_ratio: f64,
    /// Vehicle speed above which the lock-up clutch is closed, km/h.
    pub lockup_speed_kph: f64,
}

/// Cold-start fuel penalty: fuel rate multiplied by `1 + penalty·exp(-t/τ)` from key-on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColdStartDoc {
    /// Extra fuel fraction at key-on (0.3 = 30 % more fuel at t = 0).
    pub initial_fuel_penalty_fraction: f64,
    /// Warm-up time constant τ, s.
    pub warm_up_time_constant_s: f64,
}

fn check(errors: &mut Vec<SimError>, field: &str, value: f64, lo: f64, hi: f64) {
    if !(value.is_finite() && value >= lo && value <= hi) {
        errors.push(SimError::invalid(field, value, format!("{lo}..={hi}")));
    }
}

impl VehicleDoc {
    /// Parses and validates a JSON document. Unknown keys, wrong types and out-of-range values
    /// are errors that name the field.
    pub fn from_json(text: &str) -> Result<VehicleDoc> {
        let doc: VehicleDoc = serde_json::from_str(text).map_err(|e| SimError::Parse {
            what: "vehicle document".into(),
            line: Some(e.line()),
            message: e.to_string(),
        })?;
        doc.validate()?;
        Ok(doc)
    }

    /// Serializes to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every field against its allowed range; returns the first problem found.
    pub fn validate(&self) -> Result<()> {
        match self.validation_errors().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every out-of-range field, in document order.
    pub fn validation_errors(&self) -> Vec<SimError> {
        let mut e = Vec::new();
        let c = &mut e;
        check(c, "mass_kg", self.mass_kg, 300.0, 10000.0);
        check(c, "frontal_area_m2", self.frontal_area_m2, 0.5, 10.0);
        check(c, "drag_coefficient", self.drag_coefficient, 0.1, 1.5);
        check(
            c,
            "air_density_kg_per_m3",
            self.air_density_kg_per_m3,
            0.5,
            1.5,
        );
        check(
            c,
            "rolling_resistance_coefficient",
            self.rolling_resistance_coefficient,
            0.003,
            0.05,
        );
        check(
            c,
            "tire_rolling_radius_m",
            self.tire_rolling_radius_m,
            0.15,
            0.6,
        );
        check(c, "tire_road_friction", self.tire_road_friction, 0.1, 1.5);
        check(c, "wheelbase_m", self.wheelbase_m, 1.5, 5.0);
        check(c, "cg_height_m", self.cg_height_m, 0.2, 1.5);
        check(
            c,
            "front_weight_fraction",
            self.front_weight_fraction,
            0.3,
            0.8,
        );
        check(
            c,
            "wheels_inertia_kg_m2",
            self.wheels_inertia_kg_m2,
            0.0,
            20.0,
        );
        check(c, "accessory_power_w", self.accessory_power_w, 0.0, 5000.0);
        check(c, "final_drive.ratio", self.final_drive.ratio, 1.0, 10.0);
        check(
            c,
            "final_drive.efficiency",
            self.final_drive.efficiency,
            0.8,
            1.0,
        );
        let en = &self.engine;
        if en.base_map != "FC_SI95" {
            c.push(SimError::invalid(
                "engine.base_map",
                &en.base_map,
                "FC_SI95",
            ));
        }
        check(c, "engine.displacement_l", en.displacement_l, 0.5, 8.0);
        check(c, "engine.peak_power_w", en.peak_power_w, 10e3, 400e3);
        check(c, "engine.peak_torque_nm", en.peak_torque_nm, 30.0, 800.0);
        check(
            c,
            "engine.peak_torque_speed_rpm",
            en.peak_torque_speed_rpm,
            1000.0,
            7000.0,
        );
        check(
            c,
            "engine.peak_power_speed_rpm",
            en.peak_power_speed_rpm,
            en.peak_torque_speed_rpm + 100.0,
            8000.0,
        );
        check(c, "engine.idle_speed_rpm", en.idle_speed_rpm, 400.0, 1500.0);
        check(
            c,
            "engine.max_speed_rpm",
            en.max_speed_rpm,
            en.peak_power_speed_rpm,
            9000.0,
        );
        check(c, "engine.inertia_kg_m2", en.inertia_kg_m2, 0.0, 2.0);
        check(
            c,
            "engine.torque_build_up_time_s",
            en.torque_build_up_time_s,
            0.0,
            3.0,
        );
        check(
            c,
            "engine.fuel_cut_off_min_speed_rpm",
            en.fuel_cut_off_min_speed_rpm,
            en.idle_speed_rpm,
            3000.0,
        );
        let t_peak_power =
            en.peak_power_w / crate::units::rpm_to_rad_per_s(en.peak_power_speed_rpm);
        if t_peak_power > en.peak_torque_nm {
            c.push(SimError::invalid(
                "engine.peak_power_w",
                en.peak_power_w,
                format!(
                    "at most peak_torque_nm x peak_power_speed = {:.0} W",
                    en.peak_torque_nm * crate::units::rpm_to_rad_per_s(en.peak_power_speed_rpm)
                ),
            ));
        }
        let cv = &self.cvt;
        check(c, "cvt.min_ratio", cv.min_ratio, 0.2, 2.0);
        check(
            c,
            "cvt.max_ratio",
            cv.max_ratio,
            cv.min_ratio.max(0.2) + 0.01,
            6.0,
        );
        check(
            c,
            "cvt.schedule_floor_rpm",
            cv.schedule_floor_rpm,
            en.idle_speed_rpm,
            en.peak_power_speed_rpm,
        );
        check(
            c,
            "cvt.schedule_floor_rise_rpm_per_kw",
            cv.schedule_floor_rise_rpm_per_kw,
            0.0,
            500.0,
        );
        check(
            c,
            "cvt.spin_loss_torque_nm",
            cv.spin_loss_torque_nm,
            0.0,
            30.0,
        );
        check(
            c,
            "cvt.spin_loss_torque_nm_per_krpm",
            cv.spin_loss_torque_nm_per_krpm,
            0.0,
            10.0,
        );
        check(c, "cvt.belt_loss_fraction", cv.belt_loss_fraction, 0.0, 0.3);
        if let Some(tc) = &self.torque_converter {
            check(
                c,
                "torque_converter.stall_k_factor_rpm_per_sqrt_nm",
                tc.stall_k_factor_rpm_per_sqrt_nm,
                50.0,
                400.0,
            );
            check(
                c,
                "torque_converter.stall_torque_ratio",
                tc.stall_torque_ratio,
                1.0,
                3.5,
            );
            check(
                c,
                "torque_converter.coupling_speed_ratio",
                tc.coupling_speed_ratio,
                0.5,
                0.95,
            );
            check(
                c,
                "torque_converter.lockup_speed_kph",
                tc.lockup_speed_kph,
                0.0,
                120.0,
            );
        }
        check(
            c,
            "cold_start.initial_fuel_penalty_fraction",
            self.cold_start.initial_fuel_penalty_fraction,
            0.0,
            2.0,
        );
        check(
            c,
            "cold_start.warm_up_time_constant_s",
            self.cold_start.warm_up_time_constant_s,
            1.0,
            2000.0,
        );
        let needs_hybrid = self.architecture != ArchId::Conventional;
        match (&self.hybrid, needs_hybrid) {
            (None, true) => c.push(SimError::invalid(
                "hybrid",
                "null",
                format!("a hybrid section for architecture `{}`", self.architecture),
            )),
            (Some(_), false) => c.push(SimError::invalid(
                "hybrid",
                "present",
                "absent for the conventional architecture",
            )),
            _ => {}
        }
        if let Some(h) = &self.hybrid {
            c.extend(h.traction_machine.validate("hybrid.traction_machine"));
            if let Some(g) = &h.generator {
                c.extend(g.validate("hybrid.generator"));
            }
            c.extend(h.battery.validate("hybrid.battery"));
            check(c, "hybrid.machine_ratio", h.machine_ratio, 0.2, 5.0);
            check(
                c,
                "hybrid.machine_coupling_efficiency",
                h.machine_coupling_efficiency,
                0.5,
                1.0,
            );
            let evt_arch = self.architecture.is_evt();
            match (&h.evt, evt_arch) {
                (None, true) => c.push(SimError::invalid(
                    "hybrid.evt",
                    "null",
                    "gear sets for an EVT",
                )),
                (Some(_), false) => c.push(SimError::invalid(
                    "hybrid.evt",
                    "present",
                    "absent for a parallel hybrid",
                )),
                (Some(evt), true) => {
                    let need = if self.architecture == ArchId::OneModeEvt {
                        1
                    } else {
                        2
                    };
                    if evt.ring_over_sun.len() != need {
                        c.push(SimError::invalid(
                            "hybrid.evt.ring_over_sun",
                            format!("{} gear sets", evt.ring_over_sun.len()),
                            format!("exactly {need}"),
                        ));
                    }
                    for (i, r) in evt.ring_over_sun.iter().enumerate() {
                        check(c, &format!("hybrid.evt.ring_over_sun[{i}]"), *r, 1.2, 5.0);
                    }
                    check(
                        c,
                        "hybrid.evt.motor_reduction_ratio",
                        evt.motor_reduction_ratio,
                        0.2,
                        10.0,
                    );
                    check(
                        c,
                        "hybrid.evt.gear_efficiency",
                        evt.gear_efficiency,
                        0.8,
                        1.0,
                    );
                    if h.generator.is_none() {
                        c.push(SimError::invalid(
                            "hybrid.generator",
                            "null",
                            "a second machine (MG1) for an EVT",
                        ));
                    }
                }
                (None, false) => {}
            }
            if !evt_arch && h.generator.is_some() {
                c.push(SimError::invalid(
                    "hybrid.generator",
                    "present",
                    "absent for a single-machine hybrid",
                ));
            }
            let k = &h.control;
            for (name, v) in [
                ("weight_engine", k.weight_engine),
                ("weight_machine", k.weight_machine),
                ("weight_transmission", k.weight_transmission),
                ("weight_battery", k.weight_battery),
                ("weight_recharge_base_urban", k.weight_recharge_base_urban),
                (
                    "weight_recharge_base_highway",
                    k.weight_recharge_base_highway,
                ),
            ] {
                check(c, &format!("hybrid.control.{name}"), v, 0.0, 10.0);
            }
            check(
                c,
                "hybrid.control.weight_recharge_slope",
                k.weight_recharge_slope,
                -50.0,
                50.0,
            );
            check(c, "hybrid.control.soc_min", k.soc_min, 0.05, 0.95);
            check(
                c,
                "hybrid.control.soc_max",
                k.soc_max,
                k.soc_min + 0.01,
                0.98,
            );
            check(
                c,
                "hybrid.control.soc_target",
                k.soc_target,
                k.soc_min,
                k.soc_max,
            );
            check(c, "hybrid.control.soc_initial", k.soc_initial, 0.05, 0.98);
            check(
                c,
                "hybrid.control.coast_lockup_speed_kph",
                k.coast_lockup_speed_kph,
                0.0,
                120.0,
            );
            check(
                c,
                "hybrid.control.performance_soc",
                k.performance_soc,
                k.soc_min,
                k.soc_max,
            );
        }
        e
    }
}
