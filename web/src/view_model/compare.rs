//! Comparisons: the paper's Table 1 computed live for all six architectures, and a pinned
//! design beside the current one.

use super::figures::{highway_economy, urban_economy, Economy};
use super::state::Config;
use super::units::{fixed, one_decimal};
use sim_core::analysis::compare::paper_table_1;
use sim_core::analysis::{performance, PerformanceReport};
use sim_core::presets::preset;
use sim_core::sim::Method;
use sim_core::ArchId;

/// The computed figures of one architecture's preset.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchFigures {
    /// Architecture.
    pub arch: ArchId,
    /// EPA figures.
    pub economy: Economy,
    /// 0-96 km/h, s.
    pub t_0_96_s: f64,
}

/// Computes one row of Table 1 (the preset vehicle, kinematic method).
pub fn compute_row(arch: ArchId) -> Result<ArchFigures, String> {
    let doc = preset(arch).map_err(|e| e.to_string())?;
    let urban = urban_economy(&doc, Method::Kinematic)?;
    let highway = highway_economy(&doc, Method::Kinematic)?;
    let perf = performance(&doc).map_err(|e| e.to_string())?;
    Ok(ArchFigures {
        arch,
        economy: Economy::new(&urban, &highway),
        t_0_96_s: perf.t_0_96_kph_s,
    })
}

/// One formatted cell pair: computed value (or `None` while it is being computed) and the
/// paper's.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Computed, formatted; `None` = still computing.
    pub value: Option<String>,
    /// Gain over the conventional vehicle, e.g. `+47 %`.
    pub gain: Option<String>,
    /// The paper's value.
    pub paper: String,
}

/// One row of the comparison table.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// Architecture id.
    pub id: &'static str,
    /// Name.
    pub name: &'static str,
    /// Urban, highway, composite mpg, 0-96 km/h s.
    pub cells: [Cell; 4],
}

/// The table from whatever has been computed so far (`computed[k]` for `ArchId::ALL[k]`).
pub fn table(computed: &[Option<ArchFigures>]) -> Vec<TableRow> {
    let base = computed.first().and_then(Option::as_ref);
    ArchId::ALL
        .iter()
        .enumerate()
        .map(|(k, &arch)| {
            let paper = paper_table_1(arch);
            let got = computed.get(k).and_then(Option::as_ref);
            let mpg_cell = |pick: fn(&Economy) -> f64, p: f64, base_p: f64| {
                let value = got.map(|g| pick(&g.economy));
                Cell {
                    value: value.map(one_decimal),
                    gain: match (value, base) {
                        (Some(v), Some(b)) if arch != ArchId::Conventional => {
                            Some(signed_pct(100.0 * (v / pick(&b.economy) - 1.0)))
                        }
                        _ => None,
                    },
                    paper: if arch == ArchId::Conventional {
                        one_decimal(p)
                    } else {
                        format!(
                            "{} ({})",
                            one_decimal(p),
                            signed_pct(100.0 * (p / base_p - 1.0))
                        )
                    },
                }
            };
            let base_paper = paper_table_1(ArchId::Conventional);
            TableRow {
                id: arch.as_str(),
                name: arch.name(),
                cells: [
                    mpg_cell(|e| e.urban_mpg, paper[0], base_paper[0]),
                    mpg_cell(|e| e.highway_mpg, paper[1], base_paper[1]),
                    mpg_cell(|e| e.composite_mpg, paper[2], base_paper[2]),
                    Cell {
                        value: got.map(|g| fixed(g.t_0_96_s, 1)),
                        gain: None,
                        paper: fixed(paper[3], 1),
                    },
                ],
            }
        })
        .collect()
}

/// `+12 %` / `−3 %`.
pub fn signed_pct(p: f64) -> String {
    if p >= 0.0 {
        format!("+{} %", fixed(p, 0))
    } else {
        format!("−{} %", fixed(-p, 0))
    }
}

/// A design kept for comparison with the next ones.
#[derive(Debug, Clone, PartialEq)]
pub struct Pinned {
    /// What it was, in words.
    pub label: String,
    /// The configuration (to restore it).
    pub config: Config,
    /// Its figures.
    pub figures: Snapshot,
}

/// The figures compared between the pinned and the current design.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// EPA figures, once computed.
    pub economy: Option<Economy>,
    /// Performance, once computed.
    pub performance: Option<PerformanceReport>,
    /// Unadjusted mpg of the single run.
    pub run_mpg: f64,
    /// Rated power of the traction machine, kW (0 for the conventional).
    pub rated_power_kw: f64,
}

/// A label for a configuration: architecture and machine rating.
pub fn label_of(config: &Config, rated_power_kw: f64) -> String {
    let mut s = config.arch.name().to_string();
    if config.arch != ArchId::Conventional {
        let t = config
            .param(super::params::Param::MotorTorque)
            .unwrap_or(0.0);
        let n = config
            .param(super::params::Param::MotorSpeed)
            .unwrap_or(0.0);
        s.push_str(&format!(
            ", {} N·m / {} rpm ({} kW)",
            fixed(t, 0),
            fixed(n, 0),
            fixed(rated_power_kw, 1)
        ));
    }
    let changed = config.overrides.len();
    if changed > 0 {
        s.push_str(&format!(
            ", {changed} change{} from the preset",
            if changed == 1 { "" } else { "s" }
        ));
    }
    s
}

/// One line of the pinned-versus-current table: label, pinned, current, change.
pub type PinLine = (&'static str, String, String, String);

/// The pinned design beside the current one.
pub fn pin_lines(pinned: &Snapshot, current: &Snapshot) -> Vec<PinLine> {
    let mut out = Vec::new();
    let mut line = |label, a: Option<f64>, b: Option<f64>, decimals, higher_better: bool| {
        let fmt = |v: Option<f64>| v.map_or("…".to_string(), |v| fixed(v, decimals));
        let delta = match (a, b) {
            (Some(a), Some(b)) if a.abs() > 1e-12 => {
                let d = 100.0 * (b / a - 1.0);
                let better = if higher_better { d > 0.05 } else { d < -0.05 };
                let worse = if higher_better { d < -0.05 } else { d > 0.05 };
                let mark = if better {
                    " better"
                } else if worse {
                    " worse"
                } else {
                    ""
                };
                format!("{}{mark}", signed_pct_1(d))
            }
            _ => String::new(),
        };
        out.push((label, fmt(a), fmt(b), delta));
    };
    let e = |s: &Snapshot, f: fn(&super::figures::Economy) -> f64| s.economy.as_ref().map(f);
    line(
        "Urban mpg",
        e(pinned, |x| x.urban_mpg),
        e(current, |x| x.urban_mpg),
        1,
        true,
    );
    line(
        "Highway mpg",
        e(pinned, |x| x.highway_mpg),
        e(current, |x| x.highway_mpg),
        1,
        true,
    );
    line(
        "Composite mpg",
        e(pinned, |x| x.composite_mpg),
        e(current, |x| x.composite_mpg),
        1,
        true,
    );
    line(
        "This cycle, mpg (unadj.)",
        Some(pinned.run_mpg),
        Some(current.run_mpg),
        1,
        true,
    );
    line(
        "0–96 km/h, s",
        pinned.performance.as_ref().map(|p| p.t_0_96_kph_s),
        current.performance.as_ref().map(|p| p.t_0_96_kph_s),
        2,
        false,
    );
    line(
        "Rated power, kW",
        Some(pinned.rated_power_kw),
        Some(current.rated_power_kw),
        1,
        false,
    );
    out
}

fn signed_pct_1(p: f64) -> String {
    if p >= 0.0 {
        format!("+{} %", fixed(p, 1))
    } else {
        format!("−{} %", fixed(-p, 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_fills_in_progressively_with_the_papers_values_beside() {
        let empty = table(&[const { None }; 6]);
        assert_eq!(empty.len(), 6);
        assert!(empty.iter().all(|r| r.cells[0].value.is_none()));
        assert_eq!(empty[3].cells[0].paper, "32.7 (+47 %)");
        let conv = compute_row(ArchId::Conventional).expect("conventional");
        let strong = compute_row(ArchId::StrongCIsg).expect("strong");
        let rows = table(&[Some(conv), None, None, Some(strong), None, None]);
        assert!(rows[0].cells[0].value.is_some() && rows[0].cells[0].gain.is_none());
        let gain = rows[3].cells[0].gain.as_deref().expect("a gain");
        assert!(gain.starts_with('+'), "{gain}");
        assert!(rows[1].cells[0].value.is_none());
    }

    #[test]
    fn pinned_and_current_are_compared_line_by_line() {
        let a = Snapshot {
            run_mpg: 30.0,
            rated_power_kw: 25.0,
            ..Default::default()
        };
        let b = Snapshot {
            run_mpg: 33.0,
            rated_power_kw: 25.0,
            ..Default::default()
        };
        let lines = pin_lines(&a, &b);
        let run = lines
            .iter()
            .find(|l| l.0.starts_with("This cycle"))
            .expect("line");
        assert_eq!(run.3, "+10.0 % better");
        let urban = &lines[0];
        assert_eq!(urban.1, "…");
        let mut c = Config::default();
        c.set_arch(ArchId::OneModeEvt);
        assert!(label_of(&c, 25.1).contains("One-mode") || label_of(&c, 25.1).contains("EVT"));
    }
}
