//! Prints every architecture's fuel economy and performance against the paper's Table 1.
//! `cargo run --release -p sim-core --example report [ARCH]`

use sim_core::analysis::compare::paper_table_1;
use sim_core::analysis::{fuel_economy, performance};
use sim_core::presets::preset;
use sim_core::sim::Method;
use sim_core::ArchId;

fn main() -> Result<(), sim_core::SimError> {
    let only: Option<String> = std::env::args().nth(1);
    for arch in ArchId::ALL {
        if only.as_deref().is_some_and(|a| a != arch.as_str()) {
            continue;
        }
        let doc = preset(arch)?;
        let fe = fuel_economy(&doc, Method::Kinematic)?;
        let p = performance(&doc)?;
        let paper = paper_table_1(arch);
        let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        println!(
            "{:13} urban {:5.1} ({:+5.1}%) CS {:5.1}  hwy {:5.1} ({:+5.1}%)  comp {:5.1} ({:+5.1}%)  0-96 {:5.2} s ({:+5.1}%) | top {:.1} a {:.2}@{:.2} 0-48 {:.2} 80-129 {:.2} grade {:.1}",
            arch.as_str(), fe.urban.mpg, pct(fe.urban.mpg, paper[0]), fe.urban.mpg_charge_sustaining,
            fe.highway.mpg, pct(fe.highway.mpg, paper[1]), fe.composite.mpg, pct(fe.composite.mpg, paper[2]),
            p.t_0_96_kph_s, pct(p.t_0_96_kph_s, paper[3]), p.top_speed_kph, p.peak_accel_mps2, p.time_to_peak_accel_s,
            p.t_0_48_kph_s, p.t_80_129_kph_s, p.gradeability_pct_at_88_kph
        );
        for r in &fe.urban.soc_runs {
            println!("    FTP soc {:.2} -> {:.3}  mpg {:.2}  batt {:+.0} kJ ({:+.2}% of fuel)  starts {}", r.soc_start, r.soc_end, r.mpg, r.battery_net_kj, r.battery_net_pct_of_fuel, r.engine_starts);
        }
        let a = &fe.urban.run.energy_audit;
        println!("    FTP audit residual {:.4}%  engine-on {:.0} s  machine loss {:.0} kJ  battery loss {:.0} kJ  brakes {:.0} kJ", a.residual_pct, fe.urban.run.time_engine_on_s, a.machine_loss_kj, a.battery_loss_kj, a.brake_loss_kj);
    }
    Ok(())
}
