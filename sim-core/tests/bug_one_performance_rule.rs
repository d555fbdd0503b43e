//! Bug: one design, two accelerations. Explore and `hevlab performance` rated the hybrids at the
//! SOC floor (the strong C-ISG's 0-96 km/h stayed 10.38 s for any motor from 45 to 250 N·m), while
//! the optimizer rated the same baseline design at 8.06 s with the battery assisting. Now every
//! caller uses `performance()` on the document as it is, and a bigger motor is faster.

use sim_core::analysis::performance;
use sim_core::optimize::{evaluate, DesignPoint, SizingProblem};
use sim_core::presets::strong_c_isg;

fn with_motor(torque_nm: f64) -> sim_core::VehicleDoc {
    let mut doc = strong_c_isg();
    if let Some(h) = doc.hybrid.as_mut() {
        h.traction_machine.rated_torque_nm = torque_nm;
    }
    doc
}

#[test]
fn the_optimizer_and_performance_give_the_same_digits() {
    let doc = strong_c_isg();
    let p = SizingProblem::around_baseline(doc.clone()).expect("problem");
    let h = doc.hybrid.as_ref().expect("hybrid");
    let e = evaluate(
        &p,
        DesignPoint {
            rated_torque_nm: h.traction_machine.rated_torque_nm,
            rated_speed_rpm: h.traction_machine.rated_speed_rpm,
        },
    )
    .expect("evaluate");
    let direct = performance(&doc).expect("performance");
    assert_eq!(e.performance.t_0_96_kph_s, direct.t_0_96_kph_s);
    assert_eq!(e.performance.t_80_129_kph_s, direct.t_80_129_kph_s);
    assert_eq!(e.performance.top_speed_kph, direct.top_speed_kph);
}

#[test]
fn a_bigger_motor_accelerates_faster_and_the_sustained_figure_is_beside_it() {
    let small = performance(&with_motor(45.0)).expect("45 N·m");
    let big = performance(&with_motor(250.0)).expect("250 N·m");
    assert!(
        big.t_0_96_kph_s < small.t_0_96_kph_s - 0.5,
        "{} s vs {} s",
        big.t_0_96_kph_s,
        small.t_0_96_kph_s
    );
    let s = big
        .sustained
        .expect("a hybrid reports the sustained launch");
    assert!(s.t_0_96_kph_s > big.t_0_96_kph_s, "the floor is slower");
    assert!(big.validity.valid && small.validity.valid);
}
