//! EPA fuel economy as the paper computes it: urban = FTP-75 (cold start, bags weighted 43/57),
//! highway = HWFET; label adjustment ×0.9 urban and ×0.78 highway (paper eqs. 2-3); composite
//! the 55/45 harmonic mean of the adjusted values (eq. 1). US gallons of gasoline, with the
//! density and heating value in [`crate::fuel`].

use crate::architectures::ArchId;
use crate::cycles::Cycle;
use crate::error::{Result, SimError};
use crate::fuel::gasoline_litres;
use crate::sim::{simulate, Method, RunSummary, SimOptions};
use crate::units::{mpg_to_l_per_100km, L_PER_US_GALLON, M_PER_MILE};
use crate::vehicle::VehicleDoc;
use serde::Serialize;

/// Label adjustment of the urban result (paper eq. 2).
pub const URBAN_ADJUSTMENT: f64 = 0.9;
/// Label adjustment of the highway result (paper eq. 3).
pub const HIGHWAY_ADJUSTMENT: f64 = 0.78;
/// Urban share of the composite (paper eq. 1).
pub const COMPOSITE_URBAN_WEIGHT: f64 = 0.55;
/// FTP-75 weighting of the cold-start phase pair (bags 1+2), 40 CFR 600.113.
pub const FTP_COLD_WEIGHT: f64 = 0.43;

/// Fuel economy on one cycle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleEconomy {
    /// Cycle id.
    pub cycle: String,
    /// Label (adjusted) fuel economy, mpg.
    pub mpg: f64,
    /// Simulated (unadjusted, for FTP-75 bag-weighted) fuel economy, mpg.
    pub mpg_unadjusted: f64,
    /// Label fuel consumption, L/100 km.
    pub l_per_100km: f64,
    /// Unadjusted fuel consumption, L/100 km.
    pub l_per_100km_unadjusted: f64,
    /// Fuel used on the cycle, g.
    pub fuel_g: f64,
    /// Distance, km.
    pub distance_km: f64,
    /// Extra fuel of the cold start, g (0 on hot cycles).
    pub cold_start_penalty_g: f64,
    /// How much the cold start raises the (weighted) fuel consumption, %.
    pub cold_start_penalty_pct: f64,
    /// The run behind these figures.
    pub run: RunSummary,
}

/// Composite (combined) fuel economy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Composite {
    /// Label composite, mpg.
    pub mpg: f64,
    /// Label composite, L/100 km.
    pub l_per_100km: f64,
}

/// Urban, highway and composite fuel economy of a vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FuelEconomyReport {
    /// Architecture.
    pub arch: ArchId,
    /// Method.
    pub method: Method,
    /// FTP-75.
    pub urban: CycleEconomy,
    /// HWFET.
    pub highway: CycleEconomy,
    /// 55/45 harmonic mean of the adjusted values.
    pub composite: Composite,
}

fn gallons(g: f64) -> f64 {
    gasoline_litres(g) / L_PER_US_GALLON
}

/// FTP-75 weighted mpg from bag fuels (g) and distances (km):
/// 1 / (0.43 (F1+F2)/(D1+D2) + 0.57 (F3+F2)/(D3+D2)).
pub fn ftp_weighted_mpg(fuel_g: [f64; 3], distance_km: [f64; 3]) -> f64 {
    let mi = |km: f64| km * 1000.0 / M_PER_MILE;
    let cold = gallons(fuel_g[0] + fuel_g[1]) / mi(distance_km[0] + distance_km[1]);
    let hot = gallons(fuel_g[2] + fuel_g[1]) / mi(distance_km[2] + distance_km[1]);
    1.0 / (FTP_COLD_WEIGHT * cold + (1.0 - FTP_COLD_WEIGHT) * hot)
}

/// Harmonic 55/45 composite of adjusted urban and highway mpg.
pub fn composite_mpg(urban: f64, highway: f64) -> f64 {
    1.0 / (COMPOSITE_URBAN_WEIGHT / urban + (1.0 - COMPOSITE_URBAN_WEIGHT) / highway)
}

fn economy(run: RunSummary, unadjusted: f64, factor: f64, cold_pct: f64) -> CycleEconomy {
    let mpg = unadjusted * factor;
    CycleEconomy {
        cycle: run.cycle.clone(),
        mpg,
        mpg_unadjusted: unadjusted,
        l_per_100km: mpg_to_l_per_100km(mpg),
        l_per_100km_unadjusted: mpg_to_l_per_100km(unadjusted),
        fuel_g: run.fuel_g,
        distance_km: run.distance_km,
        cold_start_penalty_g: run.cold_start_extra_fuel_g,
        cold_start_penalty_pct: cold_pct,
        run,
    }
}

/// Computes urban, highway and composite fuel economy.
pub fn fuel_economy(doc: &VehicleDoc, method: Method) -> Result<FuelEconomyReport> {
    let opts = SimOptions {
        method,
        record_trace: false,
        cold_start: None,
    };
    let ftp = simulate(doc, &Cycle::builtin("ftp75")?, &opts)?.summary;
    let hwy = simulate(doc, &Cycle::builtin("hwfet")?, &opts)?.summary;
    if ftp.phases.len() != 3 {
        return Err(SimError::Unsupported {
            what: "FTP-75 without three bags".into(),
        });
    }
    let fuels = [
        ftp.phases[0].fuel_g,
        ftp.phases[1].fuel_g,
        ftp.phases[2].fuel_g,
    ];
    let dists = [
        ftp.phases[0].distance_km,
        ftp.phases[1].distance_km,
        ftp.phases[2].distance_km,
    ];
    let urban_u = ftp_weighted_mpg(fuels, dists);
    let warm_u = ftp_weighted_mpg(
        [fuels[0] - ftp.cold_start_extra_fuel_g, fuels[1], fuels[2]],
        dists,
    );
    let cold_pct = 100.0 * (warm_u / urban_u - 1.0);
    let hwy_u = hwy.mpg_unadjusted;
    let urban = economy(ftp, urban_u, URBAN_ADJUSTMENT, cold_pct);
    let highway = economy(hwy, hwy_u, HIGHWAY_ADJUSTMENT, 0.0);
    let comp = composite_mpg(urban.mpg, highway.mpg);
    Ok(FuelEconomyReport {
        arch: doc.architecture,
        method,
        composite: Composite {
            mpg: comp,
            l_per_100km: mpg_to_l_per_100km(comp),
        },
        urban,
        highway,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn papers_composite_follows_from_its_urban_and_highway() {
        // Table 1, conventional: 22.2 / 28.2 -> 24.6; strong C-ISG 32.7 / 28.9 -> 30.9.
        assert!((composite_mpg(22.2, 28.2) - 24.6).abs() < 0.06);
        assert!((composite_mpg(32.7, 28.9) - 30.9).abs() < 0.06);
    }

    #[test]
    fn equal_bags_weight_to_the_plain_ratio() {
        // Same fuel per km in every bag: the weighted figure is the plain one.
        let mpg = ftp_weighted_mpg([100.0, 200.0, 100.0], [5.0, 10.0, 5.0]);
        let plain = (20.0 * 1000.0 / M_PER_MILE) / gallons(400.0);
        assert!((mpg - plain).abs() < 1e-9);
    }
}
