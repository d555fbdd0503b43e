//! The paper's Table 1, computed: every architecture's urban, highway and composite mpg with
//! the gain over the conventional vehicle, and its 0-96 km/h time, beside the paper's values.

use crate::analysis::fuel_economy::fuel_economy;
use crate::analysis::performance::performance;
use crate::analysis::validity::Validity;
use crate::architectures::ArchId;
use crate::error::Result;
use crate::presets::preset;
use crate::sim::Method;
use serde::Serialize;

/// The paper's Table 1 row of an architecture: urban, highway, composite mpg, 0-96 km/h s.
pub fn paper_table_1(arch: ArchId) -> [f64; 4] {
    match arch {
        ArchId::Conventional => [22.2, 28.2, 24.6, 9.6],
        ArchId::BIsg => [24.3, 28.4, 26.0, 10.2],
        ArchId::MildCIsg => [25.0, 28.7, 26.6, 10.1],
        ArchId::StrongCIsg => [32.7, 28.9, 30.9, 9.9],
        ArchId::OneModeEvt => [35.4, 29.8, 32.7, 12.4],
        ArchId::TwoModeEvt => [36.3, 29.5, 32.9, 9.4],
    }
}

/// One computed row of Table 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareRow {
    /// Architecture.
    pub arch: ArchId,
    /// Urban (FTP-75) label mpg, mean over the initial-SOC cases for hybrids.
    pub urban_mpg: f64,
    /// Gain over the conventional vehicle, %.
    pub urban_gain_pct: f64,
    /// Highway (HWFET) label mpg.
    pub highway_mpg: f64,
    /// Gain, %.
    pub highway_gain_pct: f64,
    /// Composite label mpg.
    pub composite_mpg: f64,
    /// Gain, %.
    pub composite_gain_pct: f64,
    /// Urban mpg, charge-sustaining corrected.
    pub urban_mpg_charge_sustaining: f64,
    /// 0-96 km/h under the performance rule (battery assisting from the rated SOC), s.
    pub t_0_96_kph_s: f64,
    /// 0-96 km/h sustained (from the SOC floor), s; absent for the conventional vehicle.
    pub t_0_96_kph_s_sustained: Option<f64>,
    /// The paper's urban, highway, composite mpg and 0-96 km/h s.
    pub paper: [f64; 4],
    /// Validity of the fuel-economy runs and the performance tests behind the row.
    pub validity: Validity,
}

/// Computes Table 1 for every architecture.
pub fn compare(method: Method) -> Result<Vec<CompareRow>> {
    let mut rows: Vec<CompareRow> = Vec::with_capacity(ArchId::ALL.len());
    for arch in ArchId::ALL {
        let doc = preset(arch)?;
        let fe = fuel_economy(&doc, method)?;
        let perf = performance(&doc)?;
        let mut validity = Validity::ok();
        validity.absorb(&fe.validity, "");
        validity.absorb(&perf.validity, "performance");
        rows.push(CompareRow {
            arch,
            urban_mpg: fe.urban.mpg,
            urban_gain_pct: 0.0,
            highway_mpg: fe.highway.mpg,
            highway_gain_pct: 0.0,
            composite_mpg: fe.composite.mpg,
            composite_gain_pct: 0.0,
            urban_mpg_charge_sustaining: fe.urban.mpg_charge_sustaining,
            t_0_96_kph_s: perf.t_0_96_kph_s,
            t_0_96_kph_s_sustained: perf.sustained.map(|s| s.t_0_96_kph_s),
            paper: paper_table_1(arch),
            validity,
        });
    }
    let base = rows[0].clone();
    for r in &mut rows {
        r.urban_gain_pct = 100.0 * (r.urban_mpg / base.urban_mpg - 1.0);
        r.highway_gain_pct = 100.0 * (r.highway_mpg / base.highway_mpg - 1.0);
        r.composite_gain_pct = 100.0 * (r.composite_mpg / base.composite_mpg - 1.0);
    }
    Ok(rows)
}
