//! The figures of a bench run, their targets, the table and the JSON.

use std::fmt::Write as _;

use serde_json::{Map, Value, json};

use crate::bench::Phase;

#[derive(Debug, Clone, Copy)]
pub(crate) enum Target {
    AtMost(f64),
    AtLeast(f64),
    Below(f64),
    Within {
        center: f64,
        tol: f64,
    },
    Zero,
    /// Informational: no target.
    Info,
}

impl Target {
    pub(crate) fn met(self, v: f64) -> Option<bool> {
        Some(match self {
            Target::AtMost(t) => v <= t,
            Target::AtLeast(t) => v >= t,
            Target::Below(t) => v < t,
            Target::Within { center, tol } => (v - center).abs() <= tol,
            Target::Zero => v == 0.0,
            Target::Info => return None,
        })
    }

    pub(crate) fn describe(self, unit: &str) -> String {
        let u = display_unit(unit);
        match self {
            Target::AtMost(t) => format!("<= {} {u}", fmt_num(t)),
            Target::AtLeast(t) => format!(">= {} {u}", fmt_num(t)),
            Target::Below(t) => format!("< {} {u}", fmt_num(t)),
            Target::Within { center, tol } => format!("{} +/- {} {u}", fmt_num(center), fmt_num(tol)),
            Target::Zero => "0".into(),
            Target::Info => "-".into(),
        }
    }
}

pub(crate) fn display_unit(unit: &str) -> &str {
    match unit {
        "us" => "µs",
        "count" => "",
        u => u,
    }
}

pub(crate) fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (v.fract() == 0.0 && a < 1e9) || a >= 1000.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

#[derive(Clone)]
pub(crate) struct Figure {
    pub(crate) phase: Phase,
    pub(crate) name: String,
    pub(crate) label: String,
    pub(crate) unit: &'static str,
    pub(crate) target: Target,
    pub(crate) value: Option<f64>,
    pub(crate) detail: String,
    pub(crate) extra: Map<String, Value>,
}

#[derive(Default)]
pub(crate) struct Report {
    pub(crate) figures: Vec<Figure>,
    pub(crate) errors: Vec<(Phase, String)>,
    pub(crate) notes: Vec<String>,
}

impl Report {
    /// Declares a figure (not measured until `set`).
    pub(crate) fn declare(&mut self, phase: Phase, name: &str, label: &str, unit: &'static str, target: Target) {
        self.figures.push(Figure {
            phase,
            name: name.into(),
            label: label.into(),
            unit,
            target,
            value: None,
            detail: String::new(),
            extra: Map::new(),
        });
    }

    pub(crate) fn set(&mut self, name: &str, value: f64, detail: String, extra: Map<String, Value>) {
        if let Some(f) = self.figures.iter_mut().find(|f| f.name == name) {
            f.value = Some(value);
            f.detail = detail;
            f.extra = extra;
        } else {
            eprintln!("gimbal_bench: internal: figure {name} not declared");
        }
    }

    /// Replaces a figure's target (one that depends on a same-run baseline).
    pub(crate) fn set_target(&mut self, name: &str, target: Target) {
        if let Some(f) = self.figures.iter_mut().find(|f| f.name == name) {
            f.target = target;
        }
    }

    pub(crate) fn value(&self, name: &str) -> Option<f64> {
        self.figures.iter().find(|f| f.name == name).and_then(|f| f.value)
    }

    pub(crate) fn table(&self, phases: &[Phase]) -> String {
        let mut s = String::new();
        for &ph in phases {
            let _ = writeln!(s, "\n{}", ph.title());
            let _ = writeln!(s, "  {:<44} {:>12}  {:<16} {:<9} detail", "figure", "value", "target", "result");
            for f in self.figures.iter().filter(|f| f.phase == ph) {
                let (value, result) = match f.value {
                    Some(v) => (
                        format!("{} {}", fmt_num(v), display_unit(f.unit)),
                        match f.target.met(v) {
                            Some(true) => "met",
                            Some(false) => "NOT MET",
                            None => "(info)",
                        },
                    ),
                    None => ("-".into(), "NOT MEASURED"),
                };
                let _ = writeln!(
                    s,
                    "  {:<44} {:>12}  {:<16} {:<9} {}",
                    f.label,
                    value.trim_end(),
                    f.target.describe(f.unit),
                    result,
                    f.detail
                );
            }
            for (_, e) in self.errors.iter().filter(|(p, _)| *p == ph) {
                let _ = writeln!(s, "  ERROR: {}", e.trim_end().replace('\n', "\n  "));
            }
        }
        s
    }

    pub(crate) fn json(&self, meta: Value) -> Value {
        let entry = |f: &Figure| {
            let mut m = Map::new();
            m.insert("name".into(), json!(f.name));
            m.insert("value".into(), f.value.filter(|v| v.is_finite()).map_or(Value::Null, |v| json!(v)));
            m.insert("unit".into(), json!(f.unit));
            m.insert("target".into(), json!(f.target.describe(f.unit).replace('µ', "u")));
            m.insert("label".into(), json!(f.label));
            m.insert("phase".into(), json!(format!("{:?}", f.phase).to_lowercase()));
            m.insert("detail".into(), json!(f.detail));
            for (k, v) in &f.extra {
                m.insert(k.clone(), v.clone());
            }
            m
        };
        let mut figures = Vec::new();
        let mut info = Vec::new();
        for f in &self.figures {
            let mut m = entry(f);
            match f.target {
                Target::Info => info.push(Value::Object(m)),
                t => {
                    let met = f.value.and_then(|v| t.met(v)).unwrap_or(false);
                    m.insert("met".into(), json!(met));
                    if f.value.is_none() {
                        m.insert("measured".into(), json!(false));
                    }
                    figures.push(Value::Object(m));
                }
            }
        }
        json!({
            "figures": figures,
            "info": info,
            "errors": self.errors.iter().map(|(p, e)| json!({"phase": format!("{p:?}").to_lowercase(), "error": e})).collect::<Vec<_>>(),
            "notes": self.notes,
            "meta": meta,
        })
    }

    pub(crate) fn missed(&self) -> usize {
        self.figures.iter().filter(|f| f.value.and_then(|v| f.target.met(v)) == Some(false)).count()
    }
}

pub(crate) fn extra(pairs: &[(&str, Value)]) -> Map<String, Value> {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect()
}

/// Nearest-rank percentile of sorted data.
pub(crate) fn pct(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let r = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[r - 1]
}

pub(crate) fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}
