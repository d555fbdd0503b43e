//! The paper's Table 1 for the five hybrids with the frozen conventional calibration and only the
//! parameters the paper omits (EVT ring/sun 2.6, EVT mass 1738 kg). Tolerances are the issue's:
//! fuel economy ±8 %, 0-96 km/h ±10 %.
//!
//! Known gaps, asserted as such so that a change that closes them is noticed (see the closing
//! note of issue 3): the one-mode EVT's 0-96 km/h time (MG1's 25.1 kW caps the engine power
//! that an input split can pass at low speed), and the order of the two mild hybrids on the
//! mean-SOC metric (the 42 V / 55 A·h pack stores three times the energy at the SOC ceiling).

use sim_core::analysis::compare::paper_table_1;
use sim_core::analysis::{fuel_economy, performance};
use sim_core::presets::preset;
use sim_core::sim::{simulate, Method, SimOptions};
use sim_core::{ArchId, Cycle};

const HYBRIDS: [ArchId; 5] = [
    ArchId::BIsg,
    ArchId::MildCIsg,
    ArchId::StrongCIsg,
    ArchId::OneModeEvt,
    ArchId::TwoModeEvt,
];

fn within(name: &str, got: f64, paper: f64, tol: f64) {
    let err = got / paper - 1.0;
    assert!(
        err.abs() <= tol,
        "{name}: {got:.3} vs paper {paper} ({:+.1} %, allowed ±{:.0} %)",
        100.0 * err,
        100.0 * tol
    );
}

#[test]
fn fuel_economy_within_8_percent_of_table_1() {
    for arch in HYBRIDS {
        let fe = fuel_economy(&preset(arch).unwrap(), Method::Kinematic).unwrap();
        let p = paper_table_1(arch);
        within(&format!("{arch} urban"), fe.urban.mpg, p[0], 0.08);
        within(&format!("{arch} highway"), fe.highway.mpg, p[1], 0.08);
        within(&format!("{arch} composite"), fe.composite.mpg, p[2], 0.08);
        // Every hybrid beats the conventional vehicle in town.
        assert!(fe.urban.mpg > 22.2 * 1.05, "{arch}");
        assert_eq!(fe.urban.soc_runs.len(), 3);
    }
}

/// Table 1's 0-96 km/h times are sustained figures: the paper's mild hybrids accelerate as the
/// conventional vehicle scaled by their mass (10.2 and 10.1 s against 9.6 s), i.e. without the
/// battery propelling. They are compared with hevlab's sustained launch (from the SOC floor);
/// the rated figure (battery assisting, the constraints' rule) is faster, as a test below holds.
#[test]
fn zero_to_96_within_10_percent_except_the_one_mode_evt() {
    for arch in HYBRIDS {
        let report = performance(&preset(arch).unwrap()).unwrap();
        let t = report
            .sustained
            .expect("a hybrid reports its sustained launch")
            .t_0_96_kph_s;
        assert!(
            report.t_0_96_kph_s <= t,
            "{arch}: battery assist made the launch slower"
        );
        if arch == ArchId::OneModeEvt {
            // Known gap: 15.3 s against the paper's 12.4 s.
            assert!(
                t > 12.4 * 1.10,
                "one-mode EVT 0-96 {t:.2} s now within 10 %: update the test and the note"
            );
        } else {
            within(
                &format!("{arch} 0-96 km/h"),
                t,
                paper_table_1(arch)[3],
                0.10,
            );
        }
    }
}

#[test]
fn urban_order_matches_the_paper_for_the_strong_hybrids() {
    let urban = |a| {
        fuel_economy(&preset(a).unwrap(), Method::Kinematic)
            .unwrap()
            .urban
            .mpg
    };
    let (b, m, s, one, two) = (
        urban(ArchId::BIsg),
        urban(ArchId::MildCIsg),
        urban(ArchId::StrongCIsg),
        urban(ArchId::OneModeEvt),
        urban(ArchId::TwoModeEvt),
    );
    assert!(b.max(m) < s && s < one.min(two), "{b} {m} {s} {one} {two}");
    // Known gap: the paper has the one-mode EVT 2.5 % below the two-mode. With the 4 s minimum
    // engine-on time (hybrid::MIN_ENGINE_ON_S) the one-mode EVT's starts on FTP-75 fall from 182
    // to 113 (fuel 807 -> 773 g) and it edges past the two-mode (within 1 %).
    assert!(
        one > two && one < two * 1.01,
        "EVT order changed ({one} vs {two}): update the test and the note"
    );
    // Known gap: the paper has B-ISG < mild C-ISG.
    assert!(
        b > m,
        "mild hybrids now in the paper's order: update the test and the note"
    );
}

#[test]
fn energy_audit_closes_with_torque_only_loss_scaling() {
    use sim_core::components::electric_machine::LossScaling;
    for arch in [ArchId::StrongCIsg, ArchId::OneModeEvt, ArchId::TwoModeEvt] {
        let mut doc = preset(arch).unwrap();
        let h = doc.hybrid.as_mut().unwrap();
        h.traction_machine.loss_scaling = LossScaling::TorqueOnly;
        if let Some(g) = h.generator.as_mut() {
            g.loss_scaling = LossScaling::TorqueOnly;
        }
        let r = simulate(
            &doc,
            &Cycle::builtin("ftp75").unwrap(),
            &SimOptions::default(),
        )
        .unwrap()
        .summary;
        let a = r.energy_audit;
        assert!(a.residual_pct.abs() < 0.5, "{arch}: {a:?}");
        assert!(a.machine_loss_kj > 0.0, "{arch}: {a:?}");
    }
}

#[test]
fn energy_audit_closes_for_every_architecture_cycle_and_soc() {
    for arch in ArchId::ALL {
        let doc = preset(arch).unwrap();
        for cycle in ["ftp75", "hwfet", "us06"] {
            let c = Cycle::builtin(cycle).unwrap();
            for soc in [0.52, 0.69] {
                for method in [Method::Kinematic, Method::Dynamic] {
                    let r = simulate(
                        &doc,
                        &c,
                        &SimOptions {
                            method,
                            soc_initial: Some(soc),
                            ..Default::default()
                        },
                    )
                    .unwrap()
                    .summary;
                    let a = r.energy_audit;
                    assert!(
                        a.residual_pct.abs() < 0.5,
                        "{arch} {cycle} soc {soc} {method:?}: residual {:.3} % {a:?}",
                        a.residual_pct
                    );
                    for v in [
                        a.machine_loss_kj,
                        a.battery_loss_kj,
                        a.engine_loss_kj,
                        a.brake_loss_kj,
                        a.transmission_loss_kj,
                    ] {
                        assert!(v >= -1e-6, "{arch} {cycle}: negative loss {a:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn soc_stays_in_the_window_and_hybrids_stop_the_engine() {
    let ftp = Cycle::builtin("ftp75").unwrap();
    for arch in [
        ArchId::BIsg,
        ArchId::MildCIsg,
        ArchId::StrongCIsg,
        ArchId::OneModeEvt,
        ArchId::TwoModeEvt,
    ] {
        let r = simulate(
            &preset(arch).unwrap(),
            &ftp,
            &SimOptions {
                record_trace: true,
                ..Default::default()
            },
        )
        .unwrap();
        let t = r.trace.unwrap();
        let (lo, hi) = t
            .soc
            .iter()
            .fold((1.0f64, 0.0f64), |(lo, hi), &s| (lo.min(s), hi.max(s)));
        // The window is 0.52-0.68; accessories may draw a little below the floor at rest.
        assert!(lo > 0.50 && hi < 0.70, "{arch}: SOC {lo:.3}..{hi:.3}");
        assert!(
            r.summary.engine_starts > 5,
            "{arch}: {} starts",
            r.summary.engine_starts
        );
        assert!(r.summary.time_engine_on_s < 0.9 * 1874.0, "{arch}");
    }
}

#[test]
fn a_bigger_motor_never_makes_the_strong_hybrid_slower() {
    let mut last = f64::INFINITY;
    for torque in [60.0, 90.0, 130.0, 180.0] {
        let mut doc = preset(ArchId::TwoModeEvt).unwrap();
        doc.hybrid
            .as_mut()
            .unwrap()
            .traction_machine
            .rated_torque_nm = torque;
        let t = performance(&doc).unwrap().t_0_96_kph_s;
        assert!(t <= last + 0.05, "{torque} N·m: {t} s after {last} s");
        last = t;
    }
}

/// Regression: with a small machine the strong C-ISG's engine torque was limited to a few fixed
/// candidate points the machine could not balance, so it took 20 s to 96 km/h and never reached
/// 128.7 km/h. The engine torque is now chosen within the interval the machine can balance.
#[test]
fn small_machine_strong_c_isg_still_accelerates_on_the_engine() {
    let mut doc = preset(ArchId::StrongCIsg).unwrap();
    let m = &mut doc.hybrid.as_mut().unwrap().traction_machine;
    m.rated_torque_nm = 40.0;
    m.rated_speed_rpm = 8000.0;
    let p = performance(&doc).unwrap();
    assert!(p.t_0_96_kph_s < 11.5, "{p:?}");
    assert!(
        p.t_80_129_kph_s.is_finite() && p.gradeability_pct_at_88_kph > 15.0,
        "{p:?}"
    );
}
