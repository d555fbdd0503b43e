//! The energy audit closes: fuel energy = road work + every loss + kinetic change, within
//! 0.5 %, for every built-in cycle and both methods, and for perturbed vehicles.

use sim_core::cycles::BUILTIN;
use sim_core::presets::conventional;
use sim_core::sim::{simulate, Method, SimOptions};
use sim_core::Cycle;

#[test]
fn audit_closes_on_every_cycle_and_method() {
    let doc = conventional();
    for c in BUILTIN {
        let cycle = Cycle::builtin(c.id).unwrap();
        for method in [Method::Kinematic, Method::Dynamic] {
            let r = simulate(
                &doc,
                &cycle,
                &SimOptions {
                    method,
                    ..Default::default()
                },
            )
            .unwrap()
            .summary;
            let a = r.energy_audit;
            assert!(
                a.residual_pct.abs() < 0.5,
                "{} {:?}: residual {:.4} % {a:?}",
                c.id,
                method,
                a.residual_pct
            );
            // Every loss is a loss.
            for (name, v) in [
                ("engine", a.engine_loss_kj),
                ("converter", a.torque_converter_loss_kj),
                ("transmission", a.transmission_loss_kj),
                ("final drive", a.final_drive_loss_kj),
                ("brakes", a.brake_loss_kj),
                ("aero", a.aero_kj),
                ("rolling", a.rolling_kj),
            ] {
                assert!(v >= 0.0, "{} {name} loss {v}", c.id);
            }
            // Cycles start and end at rest: no net kinetic energy.
            assert!(
                a.kinetic_change_kj.abs() < 0.01 * a.fuel_kj,
                "{} kinetic {}",
                c.id,
                a.kinetic_change_kj
            );
        }
    }
}

#[test]
fn audit_closes_on_a_graded_custom_cycle() {
    let csv = "time_s,speed_kph,grade_pct\n0,0,0\n10,50,3\n60,50,6\n70,30,-4\n100,30,-4\n110,0,0\n";
    let cycle = sim_core::cycles::parse_csv(csv, "hill").unwrap();
    let r = simulate(&conventional(), &cycle, &SimOptions::default())
        .unwrap()
        .summary;
    assert!(
        r.energy_audit.residual_pct.abs() < 0.5,
        "{:?}",
        r.energy_audit
    );
    assert!(r.energy_audit.grade_kj.abs() > 1.0);
}

#[test]
fn heavier_vehicle_uses_more_fuel_and_less_drag_uses_less() {
    let ftp = Cycle::builtin("ftp75").unwrap();
    let run = |d: &sim_core::VehicleDoc| {
        simulate(d, &ftp, &SimOptions::default())
            .unwrap()
            .summary
            .fuel_g
    };
    let base = run(&conventional());
    let mut heavy = conventional();
    heavy.mass_kg += 150.0;
    let mut sleek = conventional();
    sleek.drag_coefficient *= 0.8;
    assert!(run(&heavy) > base);
    assert!(run(&sleek) < base);
}
