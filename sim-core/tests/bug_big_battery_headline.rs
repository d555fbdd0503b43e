//! Bug: a two-mode EVT with a 333 A·h battery showed 601 mpg as its headline (40 mpg when
//! charge-corrected): the mean of the initial-SOC runs was driven by the battery, not the fuel.
//! Now that fuel economy is invalid (`not_charge_sustaining`), while the presets stay valid.

use sim_core::analysis::{fuel_economy, ViolationKind};
use sim_core::presets::two_mode_evt;
use sim_core::sim::Method;

#[test]
fn a_huge_battery_does_not_make_a_headline_mpg() {
    let mut doc = two_mode_evt();
    if let Some(h) = doc.hybrid.as_mut() {
        h.battery.capacity_ah = 333.0;
    }
    let fe = fuel_economy(&doc, Method::Kinematic).expect("fuel economy");
    assert!(
        fe.urban.mpg > 3.0 * fe.urban.mpg_charge_sustaining,
        "the case still shows"
    );
    assert!(!fe.validity.valid);
    assert!(fe
        .validity
        .violations
        .iter()
        .any(|v| v.kind == ViolationKind::NotChargeSustaining && v.context == "ftp75"));
}

#[test]
fn the_presets_battery_is_charge_sustaining_enough() {
    let fe = fuel_economy(&two_mode_evt(), Method::Kinematic).expect("fuel economy");
    assert!(!fe
        .validity
        .violations
        .iter()
        .any(|v| v.kind == ViolationKind::NotChargeSustaining));
}
