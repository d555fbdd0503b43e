//! Named unit conversions used at the edges (documents, reports, plots).
//!
//! Inside `sim-core` every quantity is SI: m, s, kg, N, N·m, W, J, rad/s, and fuel in grams.
//! Field names carry the unit as a suffix (`speed_mps`, `torque_nm`, `power_w`).

/// Metres per second in one kilometre per hour.
pub const MPS_PER_KPH: f64 = 1.0 / 3.6;
/// Radians per second in one revolution per minute.
pub const RAD_PER_S_PER_RPM: f64 = std::f64::consts::PI / 30.0;
/// Metres in one international mile.
pub const M_PER_MILE: f64 = 1609.344;
/// Litres in one US liquid gallon.
pub const L_PER_US_GALLON: f64 = 3.785_411_784;
/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f64 = 9.806_65;

/// km/h to m/s.
#[inline]
pub fn kph_to_mps(kph: f64) -> f64 {
    kph * MPS_PER_KPH
}

/// m/s to km/h.
#[inline]
pub fn mps_to_kph(mps: f64) -> f64 {
    mps / MPS_PER_KPH
}

/// rpm to rad/s.
#[inline]
pub fn rpm_to_rad_per_s(rpm: f64) -> f64 {
    rpm * RAD_PER_S_PER_RPM
}

/// rad/s to rpm.
#[inline]
pub fn rad_per_s_to_rpm(rad_per_s: f64) -> f64 {
    rad_per_s / RAD_PER_S_PER_RPM
}

/// Miles per US gallon from a distance in metres and a fuel volume in litres.
pub fn mpg(distance_m: f64, fuel_l: f64) -> f64 {
    if fuel_l <= 0.0 {
        return f64::INFINITY;
    }
    (distance_m / M_PER_MILE) / (fuel_l / L_PER_US_GALLON)
}

/// Litres per 100 km from miles per US gallon.
pub fn mpg_to_l_per_100km(mpg: f64) -> f64 {
    100.0 * L_PER_US_GALLON / (mpg * M_PER_MILE / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips() {
        assert!((mps_to_kph(kph_to_mps(96.0)) - 96.0).abs() < 1e-12);
        assert!((rad_per_s_to_rpm(rpm_to_rad_per_s(5200.0)) - 5200.0).abs() < 1e-9);
    }

    #[test]
    fn paper_conversions() {
        // The paper quotes 22.2 mpg = 10.59 L/100 km and 28.2 mpg = 8.34 L/100 km.
        assert!((mpg_to_l_per_100km(22.2) - 10.59).abs() < 0.01);
        assert!((mpg_to_l_per_100km(28.2) - 8.34).abs() < 0.01);
    }
}
