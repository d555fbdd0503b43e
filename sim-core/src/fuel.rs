//! Fuel properties used to turn grams of fuel into volumes and energies.

/// Gasoline density, g/L: the value of the ADVISOR fuel map the engine model scales
/// (`assets/maps/engine_FC_SI95_saturn_1p9L_95kW.json`), within EPA certification-fuel range.
pub const GASOLINE_DENSITY_G_PER_L: f64 = 749.0;
/// Gasoline lower heating value, J/g: the map's value (42.6 MJ/kg).
pub const GASOLINE_LHV_J_PER_G: f64 = 42_600.0;

/// Litres of gasoline in `grams`.
pub fn gasoline_litres(grams: f64) -> f64 {
    grams / GASOLINE_DENSITY_G_PER_L
}

/// Chemical energy (lower heating value) of `grams` of gasoline, J.
pub fn gasoline_energy_j(grams: f64) -> f64 {
    grams * GASOLINE_LHV_J_PER_G
}
