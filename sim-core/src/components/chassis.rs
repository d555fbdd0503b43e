//! Chassis and road load: aerodynamic drag, rolling resistance, grade, inertia, and the
//! front-axle traction limit with longitudinal weight transfer.

use crate::units::GRAVITY_MPS2;
use crate::vehicle::VehicleDoc;

/// Road-load and traction parameters of the vehicle body, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chassis {
    /// Test mass, kg.
    pub mass_kg: f64,
    /// ½·ρ·Cd·A, N/(m/s)².
    pub aero_coefficient: f64,
    /// Rolling-resistance coefficient.
    pub rolling_resistance_coefficient: f64,
    /// Tire rolling radius, m.
    pub wheel_radius_m: f64,
    /// Wheels' rotational inertia, kg·m².
    pub wheels_inertia_kg_m2: f64,
    /// Tire-road friction coefficient.
    pub friction: f64,
    /// Static share of weight on the driven (front) axle.
    pub front_weight_fraction: f64,
    /// CG height over wheelbase.
    pub cg_height_over_wheelbase: f64,
}

/// The road-load forces at one speed and grade, N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadLoad {
    /// Aerodynamic drag, N.
    pub aero_n: f64,
    /// Rolling resistance, N.
    pub rolling_n: f64,
    /// Grade force (weight component along the road), N.
    pub grade_n: f64,
}

impl RoadLoad {
    /// Sum of the three forces, N.
    #[inline]
    pub fn total_n(&self) -> f64 {
        self.aero_n + self.rolling_n + self.grade_n
    }
}

impl Chassis {
    /// Builds the chassis from a vehicle document.
    pub fn from_doc(doc: &VehicleDoc) -> Chassis {
        Chassis {
            mass_kg: doc.mass_kg,
            aero_coefficient: 0.5
                * doc.air_density_kg_per_m3
                * doc.drag_coefficient
                * doc.frontal_area_m2,
            rolling_resistance_coefficient: doc.rolling_resistance_coefficient,
            wheel_radius_m: doc.tire_rolling_radius_m,
            wheels_inertia_kg_m2: doc.wheels_inertia_kg_m2,
            friction: doc.tire_road_friction,
            front_weight_fraction: doc.front_weight_fraction,
            cg_height_over_wheelbase: doc.cg_height_m / doc.wheelbase_m,
        }
    }

    /// Mass plus the wheels' inertia reflected to the road, kg.
    #[inline]
    pub fn equivalent_mass_kg(&self) -> f64 {
        self.mass_kg + self.wheels_inertia_kg_m2 / (self.wheel_radius_m * self.wheel_radius_m)
    }

    /// Road load at speed `v` (m/s) on `grade` (rise over run). Rolling resistance acts only
    /// while the vehicle moves.
    #[inline]
    pub fn road_load(&self, v: f64, grade: f64) -> RoadLoad {
        let (sin, cos) = if grade == 0.0 {
            (0.0, 1.0)
        } else {
            let th = libm::atan(grade);
            (libm::sin(th), libm::cos(th))
        };
        let weight = self.mass_kg * GRAVITY_MPS2;
        RoadLoad {
            aero_n: self.aero_coefficient * v * v,
            rolling_n: if v > 0.0 {
                self.rolling_resistance_coefficient * weight * cos
            } else {
                0.0
            },
            grade_n: weight * sin,
        }
    }

    /// Highest tractive force the front tires transmit while the vehicle accelerates at `a`
    /// (m/s²) on `grade`: μ times the front normal load after weight transfer, N.
    #[inline]
    pub fn traction_limit_n(&self, a: f64, grade: f64) -> f64 {
        let th = libm::atan(grade);
        let weight = self.mass_kg * GRAVITY_MPS2;
        let front_normal = weight * libm::cos(th) * self.front_weight_fraction
            - self.mass_kg * (a + GRAVITY_MPS2 * libm::sin(th)) * self.cg_height_over_wheelbase;
        self.friction * front_normal.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::conventional;

    #[test]
    fn aero_force_at_top_speed_matches_hand_calculation() {
        let c = Chassis::from_doc(&conventional());
        // 0.5 * 1.2555 * 0.397 * 2.59 * (184.2/3.6)^2
        let v: f64 = 184.2 / 3.6;
        let expect = 0.5 * 1.2555 * 0.397 * 2.59 * v * v;
        assert!((c.road_load(v, 0.0).aero_n - expect).abs() < 1e-9);
    }

    #[test]
    fn weight_transfer_unloads_the_front_axle() {
        let c = Chassis::from_doc(&conventional());
        assert!(c.traction_limit_n(3.0, 0.0) < c.traction_limit_n(0.0, 0.0));
    }
}
