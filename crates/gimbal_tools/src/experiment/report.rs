//! Tables 1 and 2 side by side with the paper's figures, and the JSON shape
//! of docs/design.md.

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::experiment::metrics::{Metrics, RunResult};
use gimbal_core::Axis;
use gimbal_core::control::ControllerKind;

/// The paper's Table 1: tracking (IAE, ISE) for (PI, MIMO FSMC).
#[must_use]
pub fn paper_tracking(axis: Axis) -> [Metrics; 2] {
    let m = |iae, ise| Metrics { iae, ise };
    match axis {
        Axis::Azimuth => [m(0.04946, 0.0004632), m(0.03487, 0.000_038_71)],
        Axis::Pitch => [m(0.08912, 0.0007954), m(0.02613, 0.000_028_71)],
        Axis::Roll => [m(0.02391, 0.0001934), m(0.01886, 0.000_084_5)],
    }
}

/// The paper's Table 2: coupling (IAE, ISE) into `into` while `tracking`
/// tracks, for (PI, MIMO FSMC). `None` on the diagonal.
#[must_use]
pub fn paper_coupling(tracking: Axis, into: Axis) -> Option<[Metrics; 2]> {
    let m = |iae, ise| Metrics { iae, ise };
    match (tracking, into) {
        (Axis::Azimuth, Axis::Pitch) => Some([m(0.09745, 0.0058), m(0.03165, 0.00069)]),
        (Axis::Azimuth, Axis::Roll) => Some([m(0.04237, 0.00021), m(0.00683, 0.000_083_2)]),
        (Axis::Pitch, Axis::Azimuth) => Some([m(0.07382, 0.0043), m(0.02509, 0.00072)]),
        (Axis::Pitch, Axis::Roll) => Some([m(0.02093, 0.00013), m(0.00482, 0.000_031_7)]),
        (Axis::Roll, Axis::Azimuth) => Some([m(0.03845, 0.00018), m(0.00541, 0.000_061_3)]),
        (Axis::Roll, Axis::Pitch) => Some([m(0.04121, 0.00022), m(0.00692, 0.000_085_4)]),
        _ => None,
    }
}

/// One comparable entry: ours (PI, FSMC) and the paper's (PI, FSMC).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// Tracking axis of the experiment.
    pub experiment: Axis,
    /// `None` for tracking, `Some(axis)` for coupling into that axis.
    pub coupling_into: Option<Axis>,
    /// Our PI figure.
    pub pi: Metrics,
    /// Our FSMC figure.
    pub fsmc: Metrics,
    /// The paper's (PI, MIMO).
    pub paper: [Metrics; 2],
}

/// All entries of Tables 1 and 2 for which both runs have the experiment.
#[must_use]
pub fn entries(pi: &RunResult, fsmc: &RunResult) -> Vec<Entry> {
    let mut out = Vec::new();
    for axis in Axis::ALL {
        let (Some(p), Some(f)) =
            (pi.experiments.iter().find(|e| e.axis == axis), fsmc.experiments.iter().find(|e| e.axis == axis))
        else {
            continue;
        };
        out.push(Entry {
            experiment: axis,
            coupling_into: None,
            pi: p.tracking,
            fsmc: f.tracking,
            paper: paper_tracking(axis),
        });
        for k in 0..2 {
            let into = p.coupling[k].0;
            if let Some(paper) = paper_coupling(axis, into) {
                out.push(Entry {
                    experiment: axis,
                    coupling_into: Some(into),
                    pi: p.coupling[k].1,
                    fsmc: f.coupling[k].1,
                    paper,
                });
            }
        }
    }
    out
}

fn ratio(a: f64, b: f64) -> f64 {
    if b == 0.0 { f64::NAN } else { a / b }
}

/// The two tables as text: ours and the paper's, with the FSMC/PI ratios.
#[must_use]
pub fn format_tables(pi: &RunResult, fsmc: &RunResult) -> String {
    let all = entries(pi, fsmc);
    let mut s = String::new();
    let header = format!(
        "{:<27} {:<4} {:>11} {:>11} {:>8} | {:>11} {:>11} {:>8}\n",
        "", "", "PI", "FSMC", "FSMC/PI", "paper PI", "paper MIMO", "MIMO/PI"
    );
    let rule = format!("{}\n", "-".repeat(header.trim_end().chars().count()));
    for (title, tracking) in [
        ("Table 1. Tracking error (IAE in °/s·s, ISE in (°/s)²·s)", true),
        ("Table 2. Coupling interference (IAE in °/s·s, ISE in (°/s)²·s)", false),
    ] {
        let _ = writeln!(s, "{title}");
        s.push_str(&header);
        s.push_str(&rule);
        for e in all.iter().filter(|e| e.coupling_into.is_none() == tracking) {
            let label = match e.coupling_into {
                None => format!("{} tracking", e.experiment),
                Some(into) => format!("{} trk → {} coupl.", e.experiment, into),
            };
            for (name, ours_pi, ours_f, pp, pf) in [
                ("IAE", e.pi.iae, e.fsmc.iae, e.paper[0].iae, e.paper[1].iae),
                ("ISE", e.pi.ise, e.fsmc.ise, e.paper[0].ise, e.paper[1].ise),
            ] {
                let _ = writeln!(
                    s,
                    "{:<27} {:<4} {:>11.5e} {:>11.5e} {:>8.3} | {:>11.5e} {:>11.5e} {:>8.3}",
                    if name == "IAE" { label.as_str() } else { "" },
                    name,
                    ours_pi,
                    ours_f,
                    ratio(ours_f, ours_pi),
                    pp,
                    pf,
                    ratio(pf, pp)
                );
            }
        }
        s.push('\n');
    }
    let wins = all.iter().map(|e| u32::from(e.fsmc.iae < e.pi.iae) + u32::from(e.fsmc.ise < e.pi.ise)).sum::<u32>();
    let _ = writeln!(s, "FSMC below PI on {wins} of {} (IAE, ISE) entries.", 2 * all.len());
    s
}

/// Final adaptive gains of each FSMC experiment, as text.
#[must_use]
pub fn format_final_gains(run: &RunResult) -> String {
    let mut s = String::new();
    if run.controller != ControllerKind::Fsmc {
        return s;
    }
    let _ = writeln!(s, "Final FSMC adaptive gains (joint order azimuth, roll, pitch; f row-major):");
    for e in &run.experiments {
        let f = &e.final_f;
        let _ = writeln!(
            s,
            "  {:<8} sigma = [{:.4e}, {:.4e}, {:.4e}]  f = [[{:.4e}, {:.4e}, {:.4e}], [{:.4e}, {:.4e}, {:.4e}], [{:.4e}, {:.4e}, {:.4e}]]",
            e.axis,
            e.final_sigma[0],
            e.final_sigma[1],
            e.final_sigma[2],
            f[0],
            f[1],
            f[2],
            f[3],
            f[4],
            f[5],
            f[6],
            f[7],
            f[8]
        );
    }
    s
}

fn metrics_json(m: &Metrics) -> Value {
    json!({"iae": m.iae, "ise": m.ise})
}

/// One run in the docs/design.md JSON shape, plus `final_f`, `final_sigma`,
/// `tracking_iae_windows` and `saturated_steps` per experiment.
#[must_use]
pub fn run_json(run: &RunResult) -> Value {
    let mut experiments = serde_json::Map::new();
    for e in &run.experiments {
        let mut coupling = serde_json::Map::new();
        for (axis, m) in &e.coupling {
            coupling.insert(axis.as_str().into(), metrics_json(m));
        }
        experiments.insert(
            e.axis.as_str().into(),
            json!({
                "tracking": metrics_json(&e.tracking),
                "coupling": coupling,
                "final_f": e.final_f,
                "final_sigma": e.final_sigma,
                "tracking_iae_windows": e.tracking_iae_windows,
                "saturated_steps": e.saturated_steps,
            }),
        );
    }
    json!({
        "controller": run.controller.as_str(),
        "transport": run.transport,
        "duration_s": run.duration_s,
        "experiments": experiments,
    })
}

/// The whole results document: `{"runs": [...]}` plus the paper's figures
/// and, when both controllers ran, the per-entry comparison.
#[must_use]
pub fn results_json(runs: &[RunResult], extra: Value) -> Value {
    let mut doc = json!({"runs": runs.iter().map(run_json).collect::<Vec<_>>()});
    let pi = runs.iter().find(|r| r.controller == ControllerKind::Pi);
    let fsmc = runs.iter().find(|r| r.controller == ControllerKind::Fsmc);
    if let (Some(pi), Some(fsmc)) = (pi, fsmc) {
        let cmp: Vec<Value> = entries(pi, fsmc)
            .iter()
            .map(|e| {
                json!({
                    "experiment": e.experiment.as_str(),
                    "coupling_into": e.coupling_into.map(Axis::as_str),
                    "pi": metrics_json(&e.pi), "fsmc": metrics_json(&e.fsmc),
                    "ratio": {"iae": ratio(e.fsmc.iae, e.pi.iae), "ise": ratio(e.fsmc.ise, e.pi.ise)},
                    "paper": {"pi": metrics_json(&e.paper[0]), "fsmc": metrics_json(&e.paper[1]),
                              "ratio": {"iae": ratio(e.paper[1].iae, e.paper[0].iae), "ise": ratio(e.paper[1].ise, e.paper[0].ise)}},
                })
            })
            .collect();
        doc["comparison"] = Value::Array(cmp);
    }
    if let (Value::Object(d), Value::Object(x)) = (&mut doc, extra) {
        d.extend(x);
    }
    doc
}
