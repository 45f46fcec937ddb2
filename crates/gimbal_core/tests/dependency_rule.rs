//! The layering the workspace promises, read off `cargo tree`: the core
//! never gains middleware, async runtimes, plotting, recording or command
//! line crates (with or without its `std` feature), and each crate of the
//! workspace depends only on the crates below it.

use std::process::Command;

/// What the core must never depend on, directly or through another crate.
const FORBIDDEN_IN_CORE: [&str; 7] = ["ros2-client", "rustdds", "tokio", "plotters", "mcap", "clap", "mio"];

/// Each workspace crate and the workspace crates it may depend on.
const LAYERS: [(&str, &[&str]); 5] = [
    ("gimbal_core", &[]),
    ("gimbal_plant", &["gimbal_core"]),
    ("gimbal_runtime", &["gimbal_core"]),
    ("gimbal_ros", &["gimbal_core", "gimbal_plant", "gimbal_runtime"]),
    ("gimbal_tools", &["gimbal_core", "gimbal_plant", "gimbal_runtime", "gimbal_ros"]),
];

/// The names of the packages in `package`'s normal dependency tree.
fn tree(package: &str, extra: &[&str]) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["tree", "--offline", "-e", "normal", "--prefix", "none", "--format", "{p}", "-p", package])
        .args(extra)
        .output()
        .unwrap_or_else(|e| panic!("cargo tree -p {package}: {e}"));
    assert!(out.status.success(), "cargo tree -p {package} failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let mut names: Vec<String> = text.lines().filter_map(|l| l.split_whitespace().next()).map(str::to_owned).collect();
    names.sort();
    names.dedup();
    names
}

#[test]
fn the_core_has_no_middleware_runtime_plotting_recording_or_cli_dependency() {
    for features in [&[][..], &["--no-default-features"][..]] {
        let deps = tree("gimbal_core", features);
        assert!(deps.iter().any(|d| d == "nalgebra"), "cargo tree gave {deps:?}");
        let bad: Vec<&String> = deps.iter().filter(|d| FORBIDDEN_IN_CORE.contains(&d.as_str())).collect();
        assert!(bad.is_empty(), "gimbal_core {features:?} depends on {bad:?}: the core must stay free of them");
    }
}

#[test]
fn every_crate_depends_only_on_the_crates_below_it() {
    for (package, allowed) in LAYERS {
        let deps = tree(package, &[]);
        let upward: Vec<&String> = deps
            .iter()
            .filter(|d| d.starts_with("gimbal_") && d.as_str() != package && !allowed.contains(&d.as_str()))
            .collect();
        assert!(upward.is_empty(), "{package} depends on {upward:?}; it may depend on {allowed:?} only");
    }
}
