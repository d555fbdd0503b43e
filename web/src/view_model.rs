//! What the page shows, as plain data computed from `sim-core`, with no UI types, so it is
//! unit-tested natively and the components only bind it.

use sim_core::analysis::fuel_economy::{Composite, CycleEconomy};
use sim_core::analysis::{fuel_economy, FuelEconomyReport};
use sim_core::presets::preset;
use sim_core::sim::Method;
use sim_core::{ArchId, VehicleDoc};

/// One entry of the architecture picker.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchOption {
    /// Id, the `<option>` value.
    pub id: &'static str,
    /// Label shown.
    pub label: String,
    /// Whether it can be chosen (only simulated architectures can).
    pub enabled: bool,
}

/// The picker's entries: every architecture, the ones not simulated yet disabled.
pub fn arch_options() -> Vec<ArchOption> {
    ArchId::ALL
        .iter()
        .map(|&arch| {
            let enabled = arch == ArchId::Conventional;
            let label = if enabled {
                arch.name().to_string()
            } else {
                format!("{} (coming later)", arch.name())
            };
            ArchOption {
                id: arch.as_str(),
                label,
                enabled,
            }
        })
        .collect()
}

/// One row of the fuel-economy table, numbers already formatted.
#[derive(Debug, Clone, PartialEq)]
pub struct EconomyRow {
    /// Row label, e.g. `Urban (FTP-75)`.
    pub label: &'static str,
    /// Key for `data-testid` attributes: `urban`, `highway`, `composite`.
    pub key: &'static str,
    /// EPA-adjusted mpg (US gallons).
    pub mpg: String,
    /// Unadjusted (raw test) mpg; the composite has none.
    pub mpg_unadjusted: Option<String>,
    /// EPA-adjusted fuel consumption, L/100 km.
    pub l_per_100km: String,
    /// The paper's adjusted mpg for the conventional vehicle, for comparison.
    pub paper_mpg: Option<String>,
}

/// The fuel-economy result of one architecture, ready to show.
#[derive(Debug, Clone, PartialEq)]
pub struct EconomyView {
    /// Name of the simulated vehicle.
    pub vehicle_name: String,
    /// Urban, highway and composite rows, in that order.
    pub rows: Vec<EconomyRow>,
}

/// The paper's adjusted mpg for the conventional vehicle (Liao et al., table of results):
/// urban, highway, composite.
const PAPER_CONVENTIONAL_MPG: [f64; 3] = [22.2, 28.2, 24.6];

/// Runs the EPA fuel-economy tests (kinematic method) for `arch`'s preset vehicle. The error is
/// the message to show in place of the table.
pub fn economy(arch: ArchId) -> Result<EconomyView, String> {
    let doc = preset(arch).map_err(|e| e.to_string())?;
    economy_of(&doc)
}

/// Runs the EPA fuel-economy tests (kinematic method) for a vehicle document.
pub fn economy_of(doc: &VehicleDoc) -> Result<EconomyView, String> {
    let report = fuel_economy(doc, Method::Kinematic).map_err(|e| e.to_string())?;
    Ok(economy_view(
        &doc.name,
        &report,
        doc.architecture == ArchId::Conventional,
    ))
}

/// Formats a report; `with_paper` adds the paper's figures (known for the conventional only).
pub fn economy_view(
    vehicle_name: &str,
    report: &FuelEconomyReport,
    with_paper: bool,
) -> EconomyView {
    let paper = |i: usize| with_paper.then(|| one_decimal(PAPER_CONVENTIONAL_MPG[i]));
    let cycle_row = |label, key, c: &CycleEconomy, i| EconomyRow {
        label,
        key,
        mpg: one_decimal(c.mpg),
        mpg_unadjusted: Some(one_decimal(c.mpg_unadjusted)),
        l_per_100km: one_decimal(c.l_per_100km),
        paper_mpg: paper(i),
    };
    let composite = |c: &Composite| EconomyRow {
        label: "Composite (55/45)",
        key: "composite",
        mpg: one_decimal(c.mpg),
        mpg_unadjusted: None,
        l_per_100km: one_decimal(c.l_per_100km),
        paper_mpg: paper(2),
    };
    EconomyView {
        vehicle_name: vehicle_name.to_string(),
        rows: vec![
            cycle_row("Urban (FTP-75)", "urban", &report.urban, 0),
            cycle_row("Highway (HWFET)", "highway", &report.highway, 1),
            composite(&report.composite),
        ],
    }
}

/// `x` with one decimal, or `n/a` when it is not a finite number.
pub fn one_decimal(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.1}")
    } else {
        "n/a".into()
    }
}

/// A duration for people: `35 ms`, or `under 1 ms`.
pub fn duration_text(ms: f64) -> String {
    if ms >= 1.0 {
        format!("{ms:.0} ms")
    } else {
        "under 1 ms".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_conventional_can_be_picked() {
        let options = arch_options();
        assert_eq!(options.len(), ArchId::ALL.len());
        assert_eq!(
            options
                .iter()
                .filter(|o| o.enabled)
                .map(|o| o.id)
                .collect::<Vec<_>>(),
            ["conventional"]
        );
    }

    #[test]
    fn conventional_economy_is_plausible_and_formatted() {
        let view = economy(ArchId::Conventional).expect("the conventional vehicle simulates");
        let keys: Vec<_> = view.rows.iter().map(|r| r.key).collect();
        assert_eq!(keys, ["urban", "highway", "composite"]);
        for row in &view.rows {
            let mpg: f64 = row.mpg.parse().expect("mpg is a number");
            assert!((10.0..60.0).contains(&mpg), "{}: {mpg} mpg", row.label);
            assert_eq!(
                row.mpg.split('.').nth(1).map(str::len),
                Some(1),
                "{}",
                row.mpg
            );
        }
        assert_eq!(view.rows[0].paper_mpg.as_deref(), Some("22.2"));
    }

    #[test]
    fn an_invalid_vehicle_gives_a_message_not_a_panic() {
        let mut doc = preset(ArchId::Conventional).expect("preset");
        doc.mass_kg = -1.0;
        let message = economy_of(&doc).expect_err("invalid mass");
        assert!(message.contains("mass_kg"), "{message}");
    }

    #[test]
    fn non_finite_numbers_show_as_not_available() {
        assert_eq!(one_decimal(f64::NAN), "n/a");
        assert_eq!(one_decimal(24.64), "24.6");
    }

    #[test]
    fn durations_read_naturally() {
        assert_eq!(duration_text(35.4), "35 ms");
        assert_eq!(duration_text(0.0), "under 1 ms");
    }
}
