//! `gimbal_experiment --isolation` over ROS 2 in lockstep against the real
//! node pair gives the in-process figures (DDS kept on this machine, see
//! tests/nodes.rs).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::fs;
use std::path::Path;
use std::time::Duration;

use common::{Proc, params_file, run, scratch};

fn rows(path: &Path) -> Vec<(String, f64)> {
    let doc: serde_json::Value = serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap();
    let mut out: Vec<(String, f64)> = doc["isolation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let key = format!(
                "{}/{}/{:.4}",
                r["controller"].as_str().unwrap(),
                r["axis"].as_str().unwrap(),
                r["freq_hz"].as_f64().unwrap()
            );
            (key, r["isolation_db"].as_f64().unwrap())
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

#[test]
fn isolation_over_ros_lockstep_equals_in_process() {
    let domain = 71;
    let dir = scratch("isolation");
    let p = params_file("default.yaml");
    let _sim = Proc::start(
        "gimbal_sim",
        &["--ros-args", "--params-file", &p, "-p", "autostart:=false"],
        domain,
        dir.join("sim.log"),
    );
    let _ctl = Proc::start(
        "gimbal_controller",
        &["--ros-args", "--params-file", &p, "-p", "trigger:=sample"],
        domain,
        dir.join("ctl.log"),
    );
    let (ros_json, inp_json) = (dir.join("ros.json"), dir.join("inp.json"));
    // Two frequencies, 2 s simulated each: seconds, not minutes.
    let common = ["--isolation", "--isolation-points", "2", "--isolation-range-hz", "5,20", "--params", p.as_str()];
    let mut args = vec!["--transport", "ros", "--json", ros_json.to_str().unwrap()];
    args.extend(common);
    let (code, out, err) = run("gimbal_experiment", &args, domain, Duration::from_secs(120));
    assert_eq!(code, Some(0), "ros run failed:\n{out}\n{err}");
    let mut args = vec!["--transport", "inprocess", "--json", inp_json.to_str().unwrap()];
    args.extend(common);
    let (code, out_inp, err) = run("gimbal_experiment", &args, domain, Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    assert!(out_inp.contains("FSMC") && out_inp.contains("PI"), "{out_inp}");
    let (a, b) = (rows(&ros_json), rows(&inp_json));
    assert_eq!(a.len(), 2 * 2 * 3, "two controllers, two frequencies, three axes");
    assert_eq!(a.len(), b.len());
    for ((name, x), (name_b, y)) in a.iter().zip(&b) {
        assert_eq!(name, name_b);
        assert!(x.is_finite() && *x < -10.0, "{name}: {x} dB");
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{name}: ros {x} dB vs in-process {y} dB");
    }
}
