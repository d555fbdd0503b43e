//! Prints the conventional vehicle's fuel economy and performance against the paper's values.
//! `cargo run --release -p sim-core --example report`

use sim_core::analysis::{fuel_economy, performance};
use sim_core::presets::conventional;
use sim_core::sim::Method;

fn main() -> Result<(), sim_core::SimError> {
    let doc = conventional();
    for method in [Method::Kinematic, Method::Dynamic] {
        let fe = fuel_economy(&doc, method)?;
        println!(
            "{:9} urban {:.2} (unadj {:.2}, paper 22.2)  highway {:.2} (unadj {:.2}, paper 28.2)  composite {:.2} (paper 24.6)  cold +{:.1}%  FTP trace err max {:.2} rms {:.3} km/h",
            method.as_str(),
            fe.urban.mpg,
            fe.urban.mpg_unadjusted,
            fe.highway.mpg,
            fe.highway.mpg_unadjusted,
            fe.composite.mpg,
            fe.urban.cold_start_penalty_pct,
            fe.urban.run.trace_error_max_kph,
            fe.urban.run.trace_error_rms_kph
        );
        let a = &fe.urban.run.energy_audit;
        println!("   FTP audit residual {:.4}%  {:?}", a.residual_pct, a);
    }
    let p = performance(&doc)?;
    println!(
        "top {:.1} (184.2)  peak {:.2} (3.81) at {:.2} s (1.8)  0-48 {:.2} (4.3)  0-96 {:.2} (9.6)  80-129 {:.2} (9.0)  grade {:.1} (20.8)",
        p.top_speed_kph, p.peak_accel_mps2, p.time_to_peak_accel_s, p.t_0_48_kph_s, p.t_0_96_kph_s, p.t_80_129_kph_s, p.gradeability_pct_at_88_kph
    );
    Ok(())
}
