//! The flight profile (`--hold --scenario flight`, in process): holding the
//! payload level for 60 s while the base rocks, turns at 60 °/s and flies a
//! 0.3 g coordinated turn, with and without the feed-forwards. Both
//! feed-forwards (the identified friction and the frame motion from a frame
//! IMU) at most halve the payload-rate RMS on every axis, for the FSMC and
//! PI; with the frame model's inertias 30 % off they still do better than
//! without.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::Command;

/// Payload-rate RMS per axis (x, y, z), °/s, per controller ("fsmc", "pi").
fn hold(feedforward: &str, frame_model_scale: f64) -> Vec<(String, [f64; 3])> {
    let dir = common::scratch("flight");
    let json = dir.join(format!("{feedforward}_{frame_model_scale}.json"));
    let friction = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results/friction_identified.yaml");
    let out = Command::new(common::bin("gimbal_experiment"))
        .args(["--transport", "inprocess", "--hold", "--scenario", "flight", "--duration", "60"])
        .args(["--kinematics", "jacobian", "--yaw-mode", "lock", "--feedforward", feedforward])
        .args(["--frame-model-scale", &frame_model_scale.to_string()])
        .arg("--params")
        .arg(&friction)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    v["hold"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| {
            assert_eq!(h["diverged"], false, "{feedforward}: {h}");
            let r = h["rate_rms_dps"].as_array().unwrap();
            (h["controller"].as_str().unwrap().to_owned(), std::array::from_fn(|i| r[i].as_f64().unwrap()))
        })
        .collect()
}

#[test]
fn both_feedforwards_at_least_halve_the_flight_profile_s_payload_rate_on_every_axis() {
    let off = hold("off", 1.0);
    let runs = [("friction", 1.0), ("frame", 1.0), ("both", 1.0), ("both", 0.7), ("both", 1.3)];
    let with: Vec<_> = runs.iter().map(|(ff, k)| hold(ff, *k)).collect();
    for (ci, (kind, base)) in off.iter().enumerate() {
        eprintln!("{kind} off: {base:.4?} °/s");
        for ((ff, k), w) in runs.iter().zip(&with) {
            let (wk, r) = &w[ci];
            assert_eq!(wk, kind);
            let ratio: [f64; 3] = std::array::from_fn(|i| r[i] / base[i]);
            eprintln!("{kind} {ff} (frame model x{k}): {r:.4?} °/s, {ratio:.2?} of off");
            if *ff == "both" {
                let limit = if *k == 1.0 { 0.5 } else { 1.0 };
                assert!(ratio.iter().all(|x| *x <= limit), "{kind} {ff} x{k}: {ratio:?} of off (limit {limit})");
            }
        }
    }
    // Without feed-forward the FSMC holds better than PI on every axis.
    let (fsmc, pi) = (&off[0].1, &off[1].1);
    assert!((0..3).all(|i| fsmc[i] < pi[i]), "fsmc {fsmc:?} pi {pi:?}");
}
