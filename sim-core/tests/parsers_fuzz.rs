//! Fuzzing the two parsers users feed directly, the vehicle document and the cycle CSV: random
//! bytes and random mutations of valid inputs give an error, never a panic, and whatever is
//! accepted is sound (a document validates and round-trips; a cycle keeps its invariants).
//!
//! Seeded and bounded: [`CASES`] cases per test with a fixed seed, so a run is repeatable and a
//! failure shows its input; each test counts the cases it ran.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use serde_json::{Map, Value};
use sim_core::cycles::{parse_csv, MAX_GRADE_PCT, MAX_SPEED_KPH, MAX_TIME_STEP_S};
use sim_core::presets::preset;
use sim_core::units::kph_to_mps;
use sim_core::{ArchId, SimError, VehicleDoc};
use std::cell::Cell;

/// Cases per test.
const CASES: u32 = 2000;

fn runner(seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases: CASES,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        // A failing input is printed; shrinking it is not worth minutes of a shared machine.
        max_shrink_iters: 64,
        ..Config::default()
    })
}

/// Runs `test` on [`CASES`] inputs and returns how many it saw.
fn run<S: Strategy>(
    seed: u64,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) -> u32
where
    S::Value: std::fmt::Debug,
{
    let count = Cell::new(0);
    let result = runner(seed).run(&strategy, |input| {
        count.set(count.get() + 1);
        test(input)
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    count.get()
}

// ---------------------------------------------------------------------------------------------
// Vehicle documents

/// What an accepted document must satisfy; what a refused one must say.
fn check_document(text: &str) -> Result<(), TestCaseError> {
    match VehicleDoc::from_json(text) {
        Ok(doc) => {
            prop_assert!(doc.validate().is_ok(), "accepted but invalid: {text}");
            let back = VehicleDoc::from_json(&doc.to_json());
            prop_assert_eq!(back.as_ref(), Ok(&doc), "does not round-trip");
        }
        Err(e) => {
            prop_assert!(!e.errors().is_empty());
            for problem in e.errors() {
                prop_assert!(!problem.to_string().is_empty());
                // A parse error without a line means the field tables and the types disagree
                // (the walk accepted what serde refused): a defect, not a user's mistake.
                prop_assert!(
                    !matches!(problem, SimError::Parse { line: None, .. }),
                    "tables and types disagree on {text}: {problem}"
                );
            }
        }
    }
    Ok(())
}

#[test]
fn random_bytes_are_not_a_vehicle_document() {
    let n = run(
        0x5eed_0001,
        proptest::collection::vec(any::<u8>(), 0..400),
        |bytes| check_document(&String::from_utf8_lossy(&bytes)),
    );
    assert_eq!(n, CASES);
}

/// Every path of a JSON value (object keys and array indices), the root excluded.
fn paths(v: &Value, at: &mut Vec<PathStep>, out: &mut Vec<Vec<PathStep>>) {
    match v {
        Value::Object(map) => {
            for (k, inner) in map {
                at.push(PathStep::Key(k.clone()));
                out.push(at.clone());
                paths(inner, at, out);
                at.pop();
            }
        }
        Value::Array(items) => {
            for (i, inner) in items.iter().enumerate() {
                at.push(PathStep::Index(i));
                out.push(at.clone());
                paths(inner, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

#[derive(Debug, Clone)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn slot<'a>(v: &'a mut Value, path: &[PathStep]) -> Option<&'a mut Value> {
    let mut at = v;
    for step in path {
        at = match (step, at) {
            (PathStep::Key(k), Value::Object(m)) => m.get_mut(k)?,
            (PathStep::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(at)
}

/// A replacement value: numbers at and beyond every edge, wrong types, nulls.
fn any_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<f64>()
            .prop_filter("JSON numbers are finite", |x| x.is_finite())
            .prop_map(Value::from),
        prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(1e-300),
            Just(-1.0),
            Just(1e300),
            Just(f64::MAX),
            Just(0.5),
            Just(1.0),
            Just(3.0),
        ]
        .prop_map(Value::from),
        (-1.0e4..1.0e5f64).prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        "[a-z_-]{0,12}".prop_map(Value::from),
        prop_oneof![
            Just("li-ion"),
            Just("nimh"),
            Just("induction"),
            Just("torque-only"),
            Just("two-mode-evt"),
            Just("conventional"),
            Just("FC_SI95")
        ]
        .prop_map(Value::from),
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        Just(Value::Array(vec![])),
        Just(Value::Array(vec![Value::from(2.0), Value::from(2.6)])),
        Just(Value::Object(Map::new())),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the value at the n-th path (modulo the number of paths).
    Replace(usize, Value),
    /// Remove the key (or array element) at the n-th path.
    Remove(usize),
    /// Add a key to the object at the n-th path (or the root).
    AddKey(usize, String, Value),
    /// Copy one subtree over another (a battery where an engine goes, ...).
    Transplant(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), any_value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        2 => any::<usize>().prop_map(Mutation::Remove),
        1 => (any::<usize>(), "[a-z_]{1,10}", any_value())
            .prop_map(|(i, k, v)| Mutation::AddKey(i, k, v)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Transplant(a, b)),
    ]
}

fn mutate(doc: &mut Value, m: &Mutation) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return;
    }
    let pick = |i: usize| all[i % all.len()].clone();
    match m {
        Mutation::Replace(i, v) => {
            if let Some(s) = slot(doc, &pick(*i)) {
                *s = v.clone();
            }
        }
        Mutation::Remove(i) => {
            let path = pick(*i);
            let (last, parent) = path.split_last().expect("paths are non-empty");
            match (slot(doc, parent), last) {
                (Some(Value::Object(m)), PathStep::Key(k)) => {
                    m.remove(k);
                }
                (Some(Value::Array(a)), PathStep::Index(i)) if *i < a.len() => {
                    a.remove(*i);
                }
                _ => {}
            }
        }
        Mutation::AddKey(i, k, v) => match slot(doc, &pick(*i)) {
            Some(Value::Object(m)) => {
                m.insert(k.clone(), v.clone());
            }
            _ => {
                if let Value::Object(m) = doc {
                    m.insert(k.clone(), v.clone());
                }
            }
        },
        Mutation::Transplant(from, to) => {
            let source = slot(doc, &pick(*from)).map(|v| v.clone());
            if let (Some(source), Some(target)) = (source, slot(doc, &pick(*to))) {
                *target = source;
            }
        }
    }
}

fn any_arch() -> impl Strategy<Value = ArchId> {
    (0..ArchId::ALL.len()).prop_map(|i| ArchId::ALL[i])
}

#[test]
fn mutated_presets_give_errors_or_sound_documents() {
    let accepted = Cell::new(0u32);
    let n = run(
        0x5eed_0002,
        (any_arch(), proptest::collection::vec(mutation(), 1..5)),
        |(arch, mutations)| {
            let mut v = serde_json::to_value(preset(arch).expect("preset")).expect("json");
            for m in &mutations {
                mutate(&mut v, m);
            }
            let text = v.to_string();
            if VehicleDoc::from_json(&text).is_ok() {
                accepted.set(accepted.get() + 1);
            }
            check_document(&text)
        },
    );
    assert_eq!(n, CASES);
    // The mutations must leave some documents valid (e.g. a value replaced by one in range),
    // or the "accepted documents are sound" half would test nothing.
    println!("mutated documents: {n} cases, {} accepted", accepted.get());
    assert!(accepted.get() > 20, "only {} accepted", accepted.get());
}

/// Byte-level damage to a valid document's text: truncation, deletion, insertion.
#[test]
fn damaged_preset_text_gives_errors_not_panics() {
    let n = run(
        0x5eed_0003,
        (
            any_arch(),
            any::<usize>(),
            0usize..40,
            proptest::collection::vec(any::<u8>(), 0..12),
        ),
        |(arch, at, cut, insert)| {
            let mut bytes = preset(arch).expect("preset").to_json().into_bytes();
            let at = at % (bytes.len() + 1);
            let end = (at + cut).min(bytes.len());
            bytes.splice(at..end, insert);
            check_document(&String::from_utf8_lossy(&bytes))
        },
    );
    assert_eq!(n, CASES);
}

// ---------------------------------------------------------------------------------------------
// Cycle CSV

/// What an accepted cycle must satisfy; a refused one must name a line of the file.
fn check_cycle(text: &str) -> Result<(), TestCaseError> {
    match parse_csv(text, "fuzz") {
        Ok(c) => {
            prop_assert!(c.len() >= 2);
            prop_assert_eq!(c.speed_mps.len(), c.len());
            prop_assert_eq!(c.grade.len(), c.len());
            for w in c.time_s.windows(2) {
                let dt = w[1] - w[0];
                prop_assert!(dt > 0.0 && dt <= MAX_TIME_STEP_S, "step {dt}");
            }
            for &v in &c.speed_mps {
                prop_assert!(v.is_finite() && (0.0..=kph_to_mps(MAX_SPEED_KPH)).contains(&v));
            }
            for &g in &c.grade {
                prop_assert!(g.is_finite() && g.abs() <= MAX_GRADE_PCT / 100.0);
            }
            prop_assert!(c.distance_m().is_finite());
        }
        Err(SimError::Parse {
            line: Some(line), ..
        }) => {
            let lines = text.lines().count().max(1);
            prop_assert!(line >= 1 && line <= lines, "line {line} of {lines}");
        }
        Err(other) => prop_assert!(false, "not a parse error with a line: {other}"),
    }
    Ok(())
}

#[test]
fn random_bytes_are_not_a_cycle() {
    let n = run(
        0x5eed_0004,
        proptest::collection::vec(any::<u8>(), 0..400),
        |bytes| check_cycle(&String::from_utf8_lossy(&bytes)),
    );
    assert_eq!(n, CASES);
}

/// Random text made of the CSV's own alphabet, which reaches past the header more often.
#[test]
fn random_csv_like_text_is_refused_or_sound() {
    let n = run(
        0x5eed_0005,
        (
            prop_oneof![
                Just("time_s,speed_kph"),
                Just("time_s,speed_mps,grade_pct"),
                Just("speed_kph,time_s"),
                Just("TIME_S , \"speed_kph\""),
            ],
            "[0-9.,eE+\\-\n#naifNI ]{0,300}",
        ),
        |(header, body)| check_cycle(&format!("{header}\n{body}")),
    );
    assert_eq!(n, CASES);
}

fn field_token() -> impl Strategy<Value = String> {
    prop_oneof![
        (-50.0..200.0f64).prop_map(|x| x.to_string()),
        any::<f64>().prop_map(|x| x.to_string()),
        prop_oneof![
            Just("nan"),
            Just("NaN"),
            Just("inf"),
            Just("-inf"),
            Just("-1"),
            Just(""),
            Just("1e308"),
            Just("1e999"),
            Just("abc"),
            Just("0x10"),
            Just("1,2"),
            Just("\"3\""),
        ]
        .prop_map(str::to_string),
    ]
}

#[derive(Debug, Clone)]
enum LineMutation {
    /// Replace field `f` of line `l` with a token.
    Field(usize, usize, String),
    /// Delete line `l`.
    Delete(usize),
    /// Duplicate line `l`.
    Duplicate(usize),
    /// Swap lines `a` and `b`.
    Swap(usize, usize),
    /// Insert a line of text before line `l`.
    Insert(usize, String),
}

fn line_mutation() -> impl Strategy<Value = LineMutation> {
    prop_oneof![
        4 => (any::<usize>(), any::<usize>(), field_token())
            .prop_map(|(l, f, t)| LineMutation::Field(l, f, t)),
        1 => any::<usize>().prop_map(LineMutation::Delete),
        1 => any::<usize>().prop_map(LineMutation::Duplicate),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineMutation::Swap(a, b)),
        1 => (any::<usize>(), prop_oneof![
            Just(String::new()),
            Just("# comment".to_string()),
            "[0-9,.\\-]{0,20}",
        ])
        .prop_map(|(l, s)| LineMutation::Insert(l, s)),
    ]
}

/// The first 60 s of FTP-75 with a grade column, as a valid base file.
fn base_cycle_csv() -> Vec<String> {
    let c = sim_core::Cycle::builtin("ftp75").expect("builtin");
    let mut lines = vec!["time_s,speed_kph,grade_pct".to_string()];
    for i in 0..60 {
        lines.push(format!(
            "{},{},{}",
            c.time_s[i],
            sim_core::units::mps_to_kph(c.speed_mps[i]),
            (i % 7) as f64 - 3.0
        ));
    }
    lines
}

#[test]
fn mutated_cycle_files_give_errors_or_sound_cycles() {
    let base = base_cycle_csv();
    assert!(parse_csv(&base.join("\n"), "base").is_ok());
    let accepted = Cell::new(0u32);
    let n = run(
        0x5eed_0006,
        proptest::collection::vec(line_mutation(), 1..4),
        |mutations| {
            let mut lines = base.clone();
            for m in &mutations {
                let n = lines.len().max(1);
                match m {
                    LineMutation::Field(l, f, t) => {
                        if let Some(line) = lines.get_mut(l % n) {
                            let mut fields: Vec<String> =
                                line.split(',').map(str::to_string).collect();
                            let k = f % fields.len();
                            fields[k] = t.clone();
                            *line = fields.join(",");
                        }
                    }
                    LineMutation::Delete(l) if !lines.is_empty() => {
                        lines.remove(l % n);
                    }
                    LineMutation::Duplicate(l) if !lines.is_empty() => {
                        let line = lines[l % n].clone();
                        lines.insert(l % n, line);
                    }
                    LineMutation::Swap(a, b) if !lines.is_empty() => lines.swap(a % n, b % n),
                    LineMutation::Insert(l, s) => lines.insert(l % (n + 1), s.clone()),
                    _ => {}
                }
            }
            let text = lines.join("\n");
            if parse_csv(&text, "fuzz").is_ok() {
                accepted.set(accepted.get() + 1);
            }
            check_cycle(&text)
        },
    );
    assert_eq!(n, CASES);
    println!("mutated cycles: {n} cases, {} accepted", accepted.get());
    assert!(accepted.get() > 20, "only {} accepted", accepted.get());
}
