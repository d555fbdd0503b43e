//! The battery window is a hard limit (hevlab issue 9, item 2): no input document moves the SOC
//! outside [soc_min, soc_max] at any step. Before the fix the B-ISG with 3000 W of accessories
//! ended FTP-75 at SOC 0.07 (window 0.52-0.68), at 5000 W at 0.04, and a strong C-ISG with
//! `hybrid.machine_ratio` 0.3 at 0.32: accessories, engine starts and the "nothing feasible"
//! fallback drained the battery, and a step starting just above the floor could cross it.
//! What cannot be held (an accessory load beyond the machine's generating power) is reported
//! as unmet instead.

use sim_core::presets::preset;
use sim_core::sim::{simulate, Method, RunSummary, SimOptions};
use sim_core::{ArchId, Cycle, VehicleDoc};

/// Runs `doc` on `cycle` and asserts the SOC stays in the window at every step.
fn run_in_window(doc: &VehicleDoc, cycle: &str, method: Method, case: &str) -> RunSummary {
    let control = &doc.hybrid.as_ref().expect("a hybrid").control;
    let (lo, hi) = (control.soc_min, control.soc_max);
    let c = Cycle::builtin(cycle).expect("built-in cycle");
    let r = simulate(
        doc,
        &c,
        &SimOptions {
            method,
            record_trace: true,
            ..Default::default()
        },
    )
    .expect("valid run");
    let trace = r.trace.expect("trace recorded");
    for (t, soc) in trace.time_s.iter().zip(&trace.soc) {
        assert!(
            *soc >= lo - 1e-9 && *soc <= hi + 1e-9,
            "{case} {cycle} {method:?}: SOC {soc:.5} at {t:.1} s outside [{lo}, {hi}]"
        );
    }
    let a = &r.summary.energy_audit;
    assert!(
        a.residual_pct.abs() < 0.5,
        "{case} {cycle} {method:?}: audit residual {:.3} %",
        a.residual_pct
    );
    r.summary
}

fn with_accessories(arch: ArchId, watts: f64) -> VehicleDoc {
    let mut d = preset(arch).expect("preset");
    d.accessory_power_w = watts;
    d
}

#[test]
fn b_isg_with_3000_w_of_accessories_holds_the_floor_and_the_trace() {
    let doc = with_accessories(ArchId::BIsg, 3000.0);
    for method in [Method::Kinematic, Method::Dynamic] {
        let s = run_in_window(&doc, "ftp75", method, "b-isg 3000 W");
        // The engine and machine can carry 3 kW: nothing is shed, and the trace is held (the
        // dynamic driver may saturate for a moment, a few N short, without losing the trace).
        assert!(s.energy_audit.unmet_demand_kj < 1.0, "{method:?}");
        assert!(s.validity.valid, "{method:?}: {:?}", s.validity);
        if method == Method::Kinematic {
            assert!(s.time_demand_unmet_s < 1.0, "{method:?}: {s:?}");
        } else {
            assert!(s.trace_error_max_kph < 1.0, "{method:?}: {s:?}");
        }
    }
}

#[test]
fn b_isg_with_5000_w_reports_what_its_machine_cannot_generate() {
    // The 70 N·m belt machine (base speed 546 rpm) generates about 4 kW at most: 5 kW of
    // accessories cannot be held at the floor. The shortfall is reported, not taken from the
    // battery, and the car still follows the trace.
    let doc = with_accessories(ArchId::BIsg, 5000.0);
    let s = run_in_window(&doc, "ftp75", Method::Kinematic, "b-isg 5000 W");
    assert!(s.time_demand_unmet_s > 100.0, "{s:?}");
    assert!(s.energy_audit.unmet_demand_kj > 100.0);
    assert!(s.energy_audit.unmet_demand_kj < s.energy_audit.accessory_kj);
    assert!((s.distance_km - 17.77).abs() < 0.05);
}

#[test]
fn strong_c_isg_with_a_slow_machine_holds_the_window() {
    let mut doc = preset(ArchId::StrongCIsg).expect("preset");
    doc.hybrid.as_mut().expect("hybrid").machine_ratio = 0.3;
    run_in_window(&doc, "ftp75", Method::Kinematic, "strong machine_ratio 0.3");
    run_in_window(&doc, "us06", Method::Kinematic, "strong machine_ratio 0.3");
}

#[test]
fn extreme_accessory_and_battery_documents_hold_the_window() {
    for arch in ArchId::ALL
        .into_iter()
        .filter(|a| *a != ArchId::Conventional)
    {
        // The largest accessory load the document allows.
        let doc = with_accessories(arch, 5000.0);
        run_in_window(&doc, "ftp75", Method::Kinematic, &format!("{arch} 5000 W"));
        // A tiny pack: 0.5 A·h, starting at the floor.
        let mut doc = with_accessories(arch, 1500.0);
        let h = doc.hybrid.as_mut().expect("hybrid");
        h.battery.capacity_ah = 0.5;
        h.control.soc_initial = h.control.soc_min;
        run_in_window(&doc, "us06", Method::Kinematic, &format!("{arch} 0.5 Ah"));
        // A narrow window, starting at its ceiling.
        let mut doc = preset(arch).expect("preset");
        let c = &mut doc.hybrid.as_mut().expect("hybrid").control;
        c.soc_max = c.soc_min + 0.01;
        c.soc_target = c.soc_min + 0.005;
        c.soc_initial = c.soc_max;
        c.performance_soc = c.soc_min;
        run_in_window(&doc, "hwfet", Method::Kinematic, &format!("{arch} narrow"));
    }
}
