//! CSV reader for drive cycles: `time_s` plus `speed_kph` or `speed_mps`, optional `grade_pct`.
//!
//! Hand-written on purpose: the format is four numeric columns, and a CSV crate would add to the
//! WebAssembly bundle without removing any of the checks below, which must name the line.

use super::Cycle;
use crate::error::{Result, SimError};
use crate::units::kph_to_mps;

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
/// and must strictly increase; exactly one of `speed_kph` / `speed_mps` is required, every speed
/// finite and non-negative; `grade_pct` is optional, within ±60 %. Blank lines and lines starting
/// with `#` are ignored. At least two data rows are needed.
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
                    format!("time must increase: {t} s follows {prev} s"),
                ));
            }
        }
        let v = num(v_col, &names[v_col])?;
        if v < 0.0 {
            return Err(parse_err(
                line_no,
                format!("speed must not be negative: {v}"),
            ));
        }
        let g = match g_col {
            Some(c) => {
                let g = num(c, "grade_pct")?;
                if g.abs() > 60.0 {
                    return Err(parse_err(
                        line_no,
                        format!("grade_pct {g} is outside -60..=60"),
                    ));
                }
                g / 100.0
            }
            None => 0.0,
        };
        time_s.push(t);
        speed_mps.push(v * v_scale);
        grade.push(g);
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
    fn errors_name_the_line() {
        let cases = [
            ("", "line 1"),
            ("time_s,speed_kph\n", "at least 2"),
            ("time_s,speed_kph\n0,0\n0,1\n", "line 3"),
            ("time_s,speed_kph\n0,0\n1,-1\n", "line 3"),
            ("time_s,speed_kph\n0,0\n1,abc\n", "line 3"),
            ("time_s,speed_kph\n0,0\n\n1,1,1\n", "line 4"),
            ("time,speed\n0,0\n", "time_s"),
        ];
        for (text, needle) in cases {
            let err = parse_csv(text, "t").unwrap_err().to_string();
            assert!(err.contains(needle), "{text:?} -> {err}");
        }
    }
}
