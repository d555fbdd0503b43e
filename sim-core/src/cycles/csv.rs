//! CSV reader for drive cycles: `time_s` plus `speed_kph` or `speed_mps`, optional `grade_pct`.
//!
//! Hand-written on purpose: the format is four numeric columns, and a CSV crate would add to the
//! WebAssembly bundle without removing any of the checks below, which must name the line.

use super::Cycle;
use crate::error::{Result, SimError};
use crate::units::kph_to_mps;

/// Largest time step between two rows, s. The built-in cycles (EPA, WLTC, NEDC) are sampled
/// at 1 Hz; the kinematic stepper takes one backward step per row, so over a long step the
/// battery can run far out of the SOC window (a 10^6 s gap once drove the one-mode EVT 6944 km
/// on no fuel to SOC -3.2). One minute still admits hand-written cycles with knots every
/// 10-60 s (the browser test's commute has 30 s steps) and bounds one step's swing: the largest
/// pack power for 60 s is at most 0.24 of the presets' pack energy (28 kW from 300 V x 6.5 A·h).
/// Coarse steps still cost accuracy. Measured on one linear trace sampled at 1, 10 and 60 s
/// (kinematic): the one-mode EVT's fuel 265.7, 224.2 and 285.8 g, its lowest SOC 0.510, 0.500
/// and 0.491 (window floor 0.52). Sample at 1 Hz where the figures matter.
pub const MAX_TIME_STEP_S: f64 = 60.0;

/// Highest target speed accepted, km/h: above the top speed of every standard cycle (WLTC 3b
/// peaks at 131.3 km/h, US06 at 129.2) and of any vehicle the document's ranges describe, and
/// low enough that road-load powers (∝ v³) stay finite.
pub const MAX_SPEED_KPH: f64 = 300.0;

/// Largest road grade accepted, percent (either sign).
pub const MAX_GRADE_PCT: f64 = 60.0;

fn parse_err(line: usize, message: impl Into<String>) -> SimError {
    SimError::Parse {
        what: "drive cycle CSV".into(),
        line: Some(line),
        message: message.into(),
    }
}

/// Parses a drive cycle from CSV text. `id` names the result.
///
/// Rules: a header line naming the columns (any order, case-insensitive); `time_s` is required
/// and must strictly increase by at most [`MAX_TIME_STEP_S`] per row; exactly one of
/// `speed_kph` / `speed_mps` is required, every speed finite, non-negative and at most
/// [`MAX_SPEED_KPH`]; `grade_pct` is optional, within ±[`MAX_GRADE_PCT`]. Blank lines and lines
/// starting with `#` are ignored. At least two data rows are needed. Errors name the line.
pub fn parse_csv(text: &str, id: &str) -> Result<Cycle> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or_else(|| {
        parse_err(
            1,
            "the file is empty: expected a header such as `time_s,speed_kph`",
        )
    })?;
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_matches('"').to_ascii_lowercase())
        .collect();
    let col = |name: &str| names.iter().position(|n| n == name);
    let t_col = col("time_s").ok_or_else(|| {
        parse_err(
            header_line,
            format!("no `time_s` column in header `{header}`"),
        )
    })?;
    let (v_col, v_scale) = match (col("speed_kph"), col("speed_mps")) {
        (Some(c), None) => (c, kph_to_mps(1.0)),
        (None, Some(c)) => (c, 1.0),
        (Some(_), Some(_)) => {
            return Err(parse_err(
                header_line,
                "both `speed_kph` and `speed_mps` given: keep one",
            ))
        }
        (None, None) => {
            return Err(parse_err(
                header_line,
                format!("no `speed_kph` or `speed_mps` column in header `{header}`"),
            ))
        }
    };
    let g_col = col("grade_pct");

    let mut time_s = Vec::new();
    let mut speed_mps = Vec::new();
    let mut grade = Vec::new();
    let mut prev_line = header_line;
    for (line_no, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(parse_err(
                line_no,
                format!("expected {} fields, found {}", names.len(), fields.len()),
            ));
        }
        let num = |c: usize, name: &str| -> Result<f64> {
            let v: f64 = fields[c].parse().map_err(|_| {
                parse_err(
                    line_no,
                    format!("`{name}` is not a number: `{}`", fields[c]),
                )
            })?;
            if !v.is_finite() {
                return Err(parse_err(
                    line_no,
                    format!("`{name}` is not finite: `{}`", fields[c]),
                ));
            }
            Ok(v)
        };
        let t = num(t_col, "time_s")?;
        if let Some(&prev) = time_s.last() {
            if t <= prev {
                return Err(parse_err(
                    line_no,
                    format!("time must increase: {t} s follows {prev} s (line {prev_line})"),
                ));
            }
            if t - prev > MAX_TIME_STEP_S {
                return Err(parse_err(
                    line_no,
                    format!(
                        "time step of {} s from {prev} s (line {prev_line}) to {t} s is over \
                         the {MAX_TIME_STEP_S} s limit",
                        t - prev
                    ),
                ));
            }
        }
        let v = num(v_col, &names[v_col])?;
        if v < 0.0 {
            return Err(parse_err(
                line_no,
                format!("`{}` must not be negative: {v}", names[v_col]),
            ));
        }
        if v * v_scale > kph_to_mps(MAX_SPEED_KPH) {
            return Err(parse_err(
                line_no,
                format!(
                    "`{}` {v} is over the {MAX_SPEED_KPH} km/h limit",
                    names[v_col]
                ),
            ));
        }
        let g = match g_col {
            Some(c) => {
                let g = num(c, "grade_pct")?;
                if g.abs() > MAX_GRADE_PCT {
                    return Err(parse_err(
                        line_no,
                        format!("grade_pct {g} is outside -{MAX_GRADE_PCT}..={MAX_GRADE_PCT}"),
                    ));
                }
                g / 100.0
            }
            None => 0.0,
        };
        time_s.push(t);
        speed_mps.push(v * v_scale);
        grade.push(g);
        prev_line = line_no;
    }
    if time_s.len() < 2 {
        return Err(parse_err(
            header_line,
            format!("need at least 2 data rows, found {}", time_s.len()),
        ));
    }
    Ok(Cycle {
        id: id.into(),
        name: id.into(),
        time_s,
        speed_mps,
        grade,
        phases: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_kph_and_grade() {
        let c = parse_csv("time_s,speed_kph,grade_pct\n0,0,0\n1,3.6,2\n2,7.2,2\n", "t").unwrap();
        assert_eq!(c.len(), 3);
        assert!((c.speed_mps[2] - 2.0).abs() < 1e-12);
        assert!((c.grade[1] - 0.02).abs() < 1e-12);
    }

    #[test]
    fn reads_mps_any_column_order() {
        let c = parse_csv("speed_mps,time_s\n0,0\n1,1\n", "t").unwrap();
        assert_eq!(c.speed_mps, vec![0.0, 1.0]);
    }

    #[test]
    fn a_one_minute_step_is_accepted_and_a_longer_one_refused() {
        assert!(parse_csv("time_s,speed_kph\n0,0\n60,0\n", "t").is_ok());
        let err = parse_csv("time_s,speed_kph\n0,0\n1,20\n1000001,20\n", "t")
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "cannot parse drive cycle CSV: line 4: time step of 1000000 s from 1 s (line 3) \
             to 1000001 s is over the 60 s limit"
        );
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            ("", "line 1"),
            ("time_s,speed_kph\n", "at least 2"),
            ("time_s,speed_kph\n0,0\n0,1\n", "line 3"),
            ("time_s,speed_kph\n0,0\n1,-1\n", "line 3"),
            ("time_s,speed_kph\n0,0\n1,abc\n", "line 3"),
            ("time_s,speed_kph\n0,0\n\n1,1,1\n", "line 4"),
            ("time,speed\n0,0\n", "time_s"),
            (
                "time_s,speed_kph\n0,0\n1,nan\n",
                "line 3: `speed_kph` is not finite",
            ),
            (
                "time_s,speed_kph\n0,0\n1,inf\n",
                "line 3: `speed_kph` is not finite",
            ),
            (
                "time_s,speed_kph\n0,0\n1,-1\n",
                "line 3: `speed_kph` must not be negative: -1",
            ),
            (
                "time_s,speed_mps\n0,0\n1,100\n",
                "line 3: `speed_mps` 100 is over",
            ),
            (
                "time_s,speed_kph\n0,0\n1,5\n1,6\n",
                "line 4: time must increase: 1 s follows 1 s (line 3)",
            ),
            (
                "time_s,speed_kph\n0,0\n# gap\n61,0\n",
                "line 4: time step of 61 s from 0 s (line 2)",
            ),
        ];
        for (text, needle) in cases {
            let err = parse_csv(text, "t").unwrap_err().to_string();
            assert!(err.contains(needle), "{text:?} -> {err}");
        }
    }
}
