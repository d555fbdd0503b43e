//! Bug: an EVT with a 1 N·m MG1 reported 65.8 mpg with 868 s of unmet demand, as if valid.
//! Now the run and its fuel economy are invalid, with `demand_unmet` stretches as the reason.

use sim_core::analysis::{fuel_economy, ViolationKind};
use sim_core::presets::one_mode_evt;
use sim_core::sim::{simulate, Method, SimOptions};
use sim_core::Cycle;

#[test]
fn a_one_newton_metre_mg1_cannot_drive_ftp75_and_says_so() {
    let mut doc = one_mode_evt();
    if let Some(g) = doc.hybrid.as_mut().and_then(|h| h.generator.as_mut()) {
        g.rated_torque_nm = 1.0;
    }
    let ftp = Cycle::builtin("ftp75").expect("cycle");
    let run = simulate(&doc, &ftp, &SimOptions::default()).expect("run");
    let s = &run.summary;
    assert!(
        s.time_demand_unmet_s > 100.0,
        "{} s unmet",
        s.time_demand_unmet_s
    );
    assert!(!s.validity.valid);
    assert!(s
        .validity
        .violations
        .iter()
        .any(|v| v.kind == ViolationKind::DemandUnmet && v.duration_s.unwrap_or(0.0) >= 2.0));
    let fe = fuel_economy(&doc, Method::Kinematic).expect("fuel economy");
    assert!(
        !fe.validity.valid,
        "an mpg from runs that could not drive the cycle"
    );
    assert!(
        fe.validity.violations.iter().all(|v| !v.context.is_empty()),
        "each reason names its run"
    );
}
