//! The parameter tables as a user meets them, without DDS: the shipped
//! params files reach a node in a namespace, a file without the node's
//! section is reported, the compiled-in defaults are the product's, and
//! docs/parameters.md's tables are the tables (`--list-parameters`).
//!
//! docs/parameters.md out of date after a table change: `UPDATE_README=1 cargo test
//! --release --test params_cli` rewrites its tables.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use gimbal_core::control::{AdaptationLaw, ControllerConfig};
use gimbal_core::params::{self, Parameters};
use gimbal_plant::SimNodeParams;
use gimbal_ros::controller_node::ControllerNodeParams;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `bin --list-parameters --ros-args ARGS`: (status ok, stdout, stderr).
fn list(bin: &str, ros_args: &[&str]) -> (bool, String, String) {
    let out = Command::new(bin)
        .current_dir(root())
        .arg("--list-parameters")
        .arg("--ros-args")
        .args(ros_args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("the node binary runs");
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

/// The `default` cell of `name`'s row in a `--list-parameters` table.
fn listed(table: &str, name: &str) -> String {
    let row =
        table.lines().find(|l| l.starts_with(&format!("| `{name}` |"))).unwrap_or_else(|| panic!("{name} listed"));
    row.split(" | ").nth(2).expect("a default column").trim_matches('`').to_owned()
}

const CONTROLLER: &str = env!("CARGO_BIN_EXE_gimbal_controller");
const SIM: &str = env!("CARGO_BIN_EXE_gimbal_sim");

#[test]
fn a_namespaced_node_gets_its_parameters_from_the_shipped_files() {
    // realtime.yaml sets phi = 1 °/s for the controller (default 0.5 °/s)
    // (default 0.5 °/s); read it back in a namespace.
    let file = root().join("params/realtime.yaml");
    let file = file.to_str().expect("utf-8 path");
    let (ok, table, err) = list(CONTROLLER, &["-r", "__ns:=/gimbal", "--params-file", file]);
    assert!(ok, "{err}");
    assert!(!err.contains("no section"), "{err}");
    let phi: f64 = listed(&table, "fsmc.fuzzy_phi_rad_s").parse().expect("a double");
    assert!((phi - 1.0_f64.to_radians()).abs() < 1e-12, "phi {phi} from the file");
    // Every value the file gives the controller is in force.
    let set = params::load_ros_params_file(Path::new(file), "/gimbal/gimbal_controller").expect("loads");
    assert!(set.len() > 20, "{} values", set.len());
    let want = ControllerNodeParams::default().with(&set).expect("valid");
    for (name, _) in set.iter() {
        assert_eq!(
            listed(&table, name),
            want.get(name).expect("in the table").to_string().replace('|', "\\|"),
            "{name}"
        );
    }
    for file in ["params/default.yaml", "params/realtime.yaml"] {
        let path = root().join(file);
        for (bin, node, n) in [(CONTROLLER, "gimbal_controller", 20), (SIM, "gimbal_sim", 5)] {
            let (ok, _, err) = list(bin, &["-r", "__ns:=/a/b", "--params-file", path.to_str().expect("utf-8")]);
            assert!(ok && !err.contains("no section"), "{file} {node}: {err}");
            let deep = params::load_ros_params_file(&path, &format!("/a/b/{node}")).expect("loads");
            let top = params::load_ros_params_file(&path, &format!("/{node}")).expect("loads");
            assert!(
                deep.len() >= n && deep == top,
                "{file}: {node} gets {} values in /a/b, {} at /",
                deep.len(),
                top.len()
            );
        }
    }
}

#[test]
fn a_file_without_the_nodes_section_warns_naming_node_and_keys() {
    let dir = std::env::temp_dir().join(format!("params_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("other.yaml");
    std::fs::write(
        &file,
        "gimbal_controller:\n  ros__parameters:\n    rate_hz: 500.0\nsome_node:\n  ros__parameters:\n    x: 1\n",
    )
    .expect("written");
    let (ok, table, err) = list(CONTROLLER, &["-r", "__ns:=/gimbal", "--params-file", file.to_str().expect("utf-8")]);
    assert!(ok, "{err}");
    assert!(err.contains("no section for node /gimbal/gimbal_controller"), "{err}");
    assert!(err.contains("gimbal_controller, some_node"), "the keys found: {err}");
    assert_eq!(listed(&table, "rate_hz"), "1000.0", "nothing from the file applied");
    // At the root the same file matches: no warning, its value is in force.
    let (ok, table, err) = list(CONTROLLER, &["--params-file", file.to_str().expect("utf-8")]);
    assert!(ok && !err.contains("no section"), "{err}");
    assert_eq!(listed(&table, "rate_hz"), "500.0");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compiled_in_adaptation_is_bounded_and_the_experiment_keeps_the_papers() {
    assert_eq!(ControllerNodeParams::default().runtime.control.fsmc.adaptation, AdaptationLaw::Bounded);
    assert_eq!(ControllerConfig::default().fsmc.adaptation, AdaptationLaw::Paper);
    let (ok, table, err) = list(CONTROLLER, &[]);
    assert!(ok, "{err}");
    assert_eq!(listed(&table, "fsmc.adaptation"), "\"bounded\"");
    // The paper's law stays selectable.
    let (ok, table, err) = list(CONTROLLER, &["-p", "fsmc.adaptation:=paper"]);
    assert!(ok, "{err}");
    assert_eq!(listed(&table, "fsmc.adaptation"), "\"paper\"");
}

#[test]
fn list_parameters_refuses_a_bad_value_by_name() {
    let (ok, _, err) = list(CONTROLLER, &["-p", "fsmc.c:=[1.0, -1.0, 1.0]"]);
    assert!(!ok);
    assert!(err.contains("fsmc.c[1]") && err.contains("-1.0"), "{err}");
}

#[test]
fn readme_parameter_tables_are_the_tables() {
    let path = root().join("docs/parameters.md");
    let readme = std::fs::read_to_string(&path).expect("docs/parameters.md");
    let mut want = readme.clone();
    for (marker, table) in [
        ("gimbal_controller parameters", params::markdown(&ControllerNodeParams::default())),
        ("gimbal_sim parameters", params::markdown(&SimNodeParams::default())),
    ] {
        want = params::splice(&want, marker, &table)
            .unwrap_or_else(|| panic!("docs/parameters.md has the markers of {marker}"));
    }
    if want != readme && std::env::var_os("UPDATE_README").is_some() {
        std::fs::write(&path, &want).expect("docs/parameters.md written");
        return;
    }
    assert!(
        want == readme,
        "docs/parameters.md's parameter tables differ from the tables; regenerate: UPDATE_README=1 cargo test --release --test params_cli"
    );
    // And the binaries list the same tables.
    let (ok, table, _) = list(CONTROLLER, &[]);
    assert!(ok && readme.contains(&table));
    let (ok, table, _) = list(SIM, &[]);
    assert!(ok && readme.contains(&table));
}
