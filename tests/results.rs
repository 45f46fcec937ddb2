//! The stored results are what the code produces: the in-process paper
//! experiment gives `docs/results/inprocess.json` exactly (every IAE, ISE
//! and final gain to the last bit; only the wall time differs).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// `doc` without its `wall_time_s` (the one machine-dependent field).
fn without_wall_time(mut doc: Value) -> Value {
    if let Some(map) = doc.as_object_mut() {
        map.remove("wall_time_s");
    }
    doc
}

/// The paths at which `a` and `b` differ (at most `limit`).
fn differences(a: &Value, b: &Value, at: &str, out: &mut Vec<String>, limit: usize) {
    if out.len() >= limit {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys().filter(|k| !x.contains_key(*k))) {
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => differences(p, q, &format!("{at}.{k}"), out, limit),
                    _ => out.push(format!("{at}.{k}: only on one side")),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                differences(p, q, &format!("{at}[{i}]"), out, limit);
            }
        }
        _ if a != b => out.push(format!("{at}: {a} here, {b} stored")),
        _ => {}
    }
}

#[test]
fn the_in_process_experiment_gives_the_stored_results_exactly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("gimbal_results_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("inprocess.json");
    let out = Command::new(env!("CARGO_BIN_EXE_gimbal_experiment"))
        .args(["--transport", "inprocess", "--json"])
        .arg(&json)
        .output()
        .expect("gimbal_experiment runs");
    assert!(out.status.success(), "gimbal_experiment failed: {}", String::from_utf8_lossy(&out.stderr));
    let ours: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let stored: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("docs/results/inprocess.json")).unwrap()).unwrap();
    let mut diff = Vec::new();
    differences(&without_wall_time(ours), &without_wall_time(stored), "", &mut diff, 10);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        diff.is_empty(),
        "the in-process experiment no longer gives docs/results/inprocess.json:\n{}",
        diff.join("\n")
    );
}
