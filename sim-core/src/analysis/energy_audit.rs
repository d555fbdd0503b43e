//! The energy audit of one run: where every joule of fuel (and battery) energy went.
//!
//! Each term is accumulated independently in the stepper from its own forces, torques and
//! speeds; the residual `sources - sinks` is then a real check of the bookkeeping.

use serde::Serialize;

/// Energy terms of one run, kJ. Sources: fuel and net battery discharge. Sinks: road work,
/// losses and the change of stored kinetic energy.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct EnergyAudit {
    /// Fuel chemical energy (lower heating value), kJ.
    pub fuel_kj: f64,
    /// Net energy taken from the battery (negative when it ended fuller), kJ.
    pub battery_kj: f64,
    /// Work against aerodynamic drag, kJ.
    pub aero_kj: f64,
    /// Work against rolling resistance, kJ.
    pub rolling_kj: f64,
    /// Work against grade (potential energy gained), kJ.
    pub grade_kj: f64,
    /// Change of kinetic energy of the vehicle, wheels and engine (end minus start), kJ.
    pub kinetic_change_kj: f64,
    /// Engine loss: fuel energy minus crankshaft work, kJ.
    pub engine_loss_kj: f64,
    /// Torque converter slip loss, kJ.
    pub torque_converter_loss_kj: f64,
    /// CVT spin, pump and belt loss, kJ.
    pub transmission_loss_kj: f64,
    /// Final drive loss, kJ.
    pub final_drive_loss_kj: f64,
    /// Friction brake dissipation, kJ.
    pub brake_loss_kj: f64,
    /// Accessory consumption, kJ.
    pub accessory_kj: f64,
    /// Electric machine losses, kJ.
    pub machine_loss_kj: f64,
    /// Battery internal (I²R) loss, kJ.
    pub battery_loss_kj: f64,
    /// Traction work the trace asked for and the powertrain could not deliver (kinematic
    /// method only; it follows the trace regardless), kJ. Counted with the sources.
    pub unmet_demand_kj: f64,
    /// Sources minus sinks, kJ.
    pub residual_kj: f64,
    /// Residual as a percentage of the sources.
    pub residual_pct: f64,
}

impl EnergyAudit {
    /// Sum of the sinks, kJ.
    pub fn sinks_kj(&self) -> f64 {
        self.aero_kj
            + self.rolling_kj
            + self.grade_kj
            + self.kinetic_change_kj
            + self.engine_loss_kj
            + self.torque_converter_loss_kj
            + self.transmission_loss_kj
            + self.final_drive_loss_kj
            + self.brake_loss_kj
            + self.accessory_kj
            + self.machine_loss_kj
            + self.battery_loss_kj
    }

    /// Fills in the residual from the terms.
    pub fn close(mut self) -> EnergyAudit {
        let sources = self.fuel_kj + self.battery_kj + self.unmet_demand_kj;
        self.residual_kj = sources - self.sinks_kj();
        self.residual_pct = if sources.abs() > 1e-9 {
            100.0 * self.residual_kj / sources
        } else {
            0.0
        };
        self
    }

    /// Converts every term from J to kJ (the stepper accumulates in J).
    pub(crate) fn from_joules(j: EnergyAudit) -> EnergyAudit {
        let k = 1e-3;
        EnergyAudit {
            fuel_kj: j.fuel_kj * k,
            battery_kj: j.battery_kj * k,
            aero_kj: j.aero_kj * k,
            rolling_kj: j.rolling_kj * k,
            grade_kj: j.grade_kj * k,
            kinetic_change_kj: j.kinetic_change_kj * k,
            engine_loss_kj: j.engine_loss_kj * k,
            torque_converter_loss_kj: j.torque_converter_loss_kj * k,
            transmission_loss_kj: j.transmission_loss_kj * k,
            final_drive_loss_kj: j.final_drive_loss_kj * k,
            brake_loss_kj: j.brake_loss_kj * k,
            accessory_kj: j.accessory_kj * k,
            machine_loss_kj: j.machine_loss_kj * k,
            battery_loss_kj: j.battery_loss_kj * k,
            unmet_demand_kj: j.unmet_demand_kj * k,
            residual_kj: 0.0,
            residual_pct: 0.0,
        }
        .close()
    }
}
