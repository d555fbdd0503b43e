//! Golden figures: the paper's conventional vehicle (section 3.1, Table 1) with the frozen
//! calibration in `presets::conventional`. Tolerances are the issue's: fuel economy ±3 %,
//! performance ±8 %.
//!
//! Not asserted: time to peak acceleration (paper 1.8 s). The model's launch has two nearly
//! equal acceleration maxima (converter phase about 1.1 s, 3.6 m/s²; locked at the launch ratio
//! near peak torque about 4.6 s, 3.8 m/s²), so that figure flips between them; see the
//! closing note of issue 2.

use sim_core::analysis::{fuel_economy, performance};
use sim_core::presets::conventional;
use sim_core::sim::Method;

fn within(name: &str, got: f64, paper: f64, tol: f64) {
    let err = (got / paper - 1.0).abs();
    assert!(
        err <= tol,
        "{name}: {got:.3} vs paper {paper} ({:+.1} %, allowed ±{:.0} %)",
        100.0 * (got / paper - 1.0),
        100.0 * tol
    );
}

#[test]
fn fuel_economy_matches_table_1_within_3_percent() {
    let fe = fuel_economy(&conventional(), Method::Kinematic).unwrap();
    within("urban mpg", fe.urban.mpg, 22.2, 0.03);
    within("highway mpg", fe.highway.mpg, 28.2, 0.03);
    within("composite mpg", fe.composite.mpg, 24.6, 0.03);
    within("urban L/100 km", fe.urban.l_per_100km, 10.59, 0.03);
}

#[test]
fn dynamic_method_matches_table_1_and_the_kinematic_method() {
    let doc = conventional();
    let k = fuel_economy(&doc, Method::Kinematic).unwrap();
    let d = fuel_economy(&doc, Method::Dynamic).unwrap();
    within("dynamic urban mpg", d.urban.mpg, 22.2, 0.03);
    within("dynamic highway mpg", d.highway.mpg, 28.2, 0.03);
    within(
        "dynamic vs kinematic FTP-75 fuel",
        d.urban.fuel_g,
        k.urban.fuel_g,
        0.02,
    );
    within(
        "dynamic vs kinematic HWFET fuel",
        d.highway.fuel_g,
        k.highway.fuel_g,
        0.02,
    );
    // The driver follows the trace: EPA allows ±2 mph (3.2 km/h) around it.
    assert!(
        d.urban.run.trace_error_max_kph < 3.2,
        "{}",
        d.urban.run.trace_error_max_kph
    );
}

#[test]
fn performance_matches_section_3_1_within_8_percent() {
    let p = performance(&conventional()).unwrap();
    within("top speed", p.top_speed_kph, 184.2, 0.08);
    within("peak acceleration", p.peak_accel_mps2, 3.81, 0.08);
    within("0-48 km/h", p.t_0_48_kph_s, 4.3, 0.08);
    within("0-96 km/h", p.t_0_96_kph_s, 9.6, 0.08);
    within("80.5-128.7 km/h", p.t_80_129_kph_s, 9.0, 0.08);
    within(
        "gradeability at 88.5 km/h",
        p.gradeability_pct_at_88_kph,
        20.8,
        0.08,
    );
}

#[test]
fn cold_start_penalty_is_reported_and_in_the_published_band() {
    let fe = fuel_economy(&conventional(), Method::Kinematic).unwrap();
    let b = &fe.urban.run.phases;
    let bag1 = b[0].fuel_g / b[0].distance_km;
    let bag3 = b[2].fuel_g / b[2].distance_km;
    // Bags 1 and 3 drive the same trace; bag 1 starts cold: 8-15 % more fuel per km.
    let ratio = bag1 / bag3;
    assert!(ratio > 1.08 && ratio < 1.15, "bag 1 / bag 3 = {ratio}");
    assert!(fe.urban.cold_start_penalty_g > 0.0 && fe.highway.cold_start_penalty_g == 0.0);
}
