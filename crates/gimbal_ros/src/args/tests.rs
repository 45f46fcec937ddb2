use super::*;

const NODE: &str = "gimbal_controller";

fn parse(args: &[&str]) -> Result<CommandLine, ArgsError> {
    parse_command_line(args.iter().map(|s| (*s).to_owned()), NODE)
}

fn ros(args: &[&str]) -> RosArgs {
    let mut all = vec!["--ros-args"];
    all.extend_from_slice(args);
    match parse(&all) {
        Ok(cl) => cl.ros,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

fn error(args: &[&str]) -> ArgsError {
    let mut all = vec!["--ros-args"];
    all.extend_from_slice(args);
    match parse(&all) {
        Ok(cl) => panic!("expected an error, got {cl:?}"),
        Err(e) => e,
    }
}

#[test]
fn no_ros_args_keeps_everything() {
    let cl = parse(&["a", "-r", "--", "x:=y"]).unwrap_or_default();
    assert_eq!(cl.user_args, ["a", "-r", "--", "x:=y"]);
    assert_eq!(cl.ros, RosArgs::default());
}

#[test]
fn user_args_around_several_sections() {
    let cl = parse(&[
        "first",
        "--ros-args",
        "-p",
        "a:=1",
        "--",
        "middle",
        "--ros-args",
        "-p",
        "b:=2",
        "--ros-args",
        "-p",
        "c:=3",
    ])
    .unwrap_or_default();
    assert_eq!(cl.user_args, ["first", "middle"]);
    let names: Vec<&str> = cl.ros.params.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["a", "b", "c"]);
}

#[test]
fn remap_short_and_long() {
    let r = ros(&["-r", "imu:=/sensors/imu", "--remap", "effort:=cmd"]);
    assert_eq!(r.remaps, [("imu".to_owned(), "/sensors/imu".to_owned()), ("effort".to_owned(), "cmd".to_owned())]);
}

#[test]
fn node_targeted_remap_applies_only_to_that_node() {
    let r = ros(&["-r", "gimbal_controller:imu:=a", "-r", "gimbal_sim:imu:=b"]);
    assert_eq!(r.remaps, [("imu".to_owned(), "a".to_owned())]);
}

#[test]
fn node_targeted_remap_uses_the_remapped_name() {
    let r = ros(&["-r", "__node:=ctrl", "-r", "ctrl:imu:=a", "-r", "gimbal_controller:imu:=b"]);
    assert_eq!(r.remaps, [("imu".to_owned(), "a".to_owned())]);
}

#[test]
fn node_name_remap_and_alias() {
    assert_eq!(ros(&["-r", "__node:=ctrl"]).node_name.as_deref(), Some("ctrl"));
    assert_eq!(ros(&["-r", "__name:=ctrl"]).node_name.as_deref(), Some("ctrl"));
    // First match wins, as rcl.
    assert_eq!(ros(&["-r", "__node:=a", "-r", "__node:=b"]).node_name.as_deref(), Some("a"));
    // Targeted at another node: ignored.
    assert_eq!(ros(&["-r", "gimbal_sim:__node:=x"]).node_name, None);
    assert_eq!(ros(&["-r", "gimbal_controller:__node:=x"]).node_name.as_deref(), Some("x"));
}

#[test]
fn namespace_remap() {
    let r = ros(&["-r", "__ns:=/robot/left"]);
    assert_eq!(r.namespace.as_deref(), Some("/robot/left"));
    assert_eq!(r.node_fqn(NODE), "/robot/left/gimbal_controller");
    assert_eq!(ros(&["-r", "__ns:=/"]).namespace.as_deref(), Some("/"));
    assert_eq!(ros(&["-r", "__ns:=/"]).node_fqn(NODE), "/gimbal_controller");
}

#[test]
fn namespace_must_be_absolute_and_valid() {
    for bad in ["__ns:=robot", "__ns:=/robot/", "__ns:=/1robot", "__ns:=/a//b", "__ns:=/a-b"] {
        let e = error(&["-r", bad]);
        assert!(matches!(e, ArgsError::InvalidRemap { ref value, .. } if value == bad), "{e}");
    }
    let e = error(&["-r", "__ns:=robot"]);
    assert!(e.to_string().contains("__ns:=robot") && e.to_string().contains("absolute"));
}

#[test]
fn invalid_node_names_are_rejected() {
    for bad in ["__node:=1abc", "__node:=a-b", "__node:=a/b", "__node:=a__b", "__node:=~"] {
        let e = error(&["-r", bad]);
        assert!(matches!(e, ArgsError::InvalidRemap { .. }), "{bad}: {e}");
    }
}

#[test]
fn malformed_remaps_are_rejected() {
    for bad in
        ["imu", ":=x", "imu:=", "imu:=a b", "1imu:=x", "a/*:=b", "a:=b\\1", "imu/:=x", "bad-node:imu:=x", "n:=:=x"]
    {
        let e = error(&["-r", bad]);
        assert!(matches!(e, ArgsError::InvalidRemap { ref value, .. } if value == bad), "{bad}: {e}");
    }
    let e = error(&["-r", "imu"]);
    assert_eq!(e.to_string(), "invalid remap rule '-r imu': expected from:=to");
}

#[test]
fn params_typed_as_yaml() {
    let r = ros(&[
        "-p",
        "rate_hz:=500",
        "--param",
        "fsmc.c:=[10, 10.5, 10]",
        "-p",
        "controller:=pi",
        "-p",
        "use_sim_time:=true",
        "-p",
        "joints:=[a, b, c]",
    ]);
    assert_eq!(
        r.params,
        [
            ("rate_hz".to_owned(), ParamValue::Integer(500)),
            ("fsmc.c".to_owned(), ParamValue::DoubleArray(vec![10.0, 10.5, 10.0])),
            ("controller".to_owned(), ParamValue::String("pi".into())),
            ("use_sim_time".to_owned(), ParamValue::Bool(true)),
            ("joints".to_owned(), ParamValue::StringArray(vec!["a".into(), "b".into(), "c".into()])),
        ]
    );
}

#[test]
fn node_targeted_params() {
    let r = ros(&["-p", "gimbal_controller:a:=1", "-p", "gimbal_sim:b:=2"]);
    assert_eq!(r.params, [("a".to_owned(), ParamValue::Integer(1))]);
}

#[test]
fn malformed_params_are_rejected() {
    for bad in ["rate_hz", ":=1", "rate hz:=1", "a..b:=1", "a:b:c:=1", "x:={a: 1}", "x:=[]", "x:="] {
        let e = error(&["-p", bad]);
        assert!(matches!(e, ArgsError::InvalidParam { ref value, .. } if value == bad), "{bad}: {e}");
    }
}

#[test]
fn params_files_are_stored_in_order() {
    let r = ros(&["--params-file", "a.yaml", "--params-file", "/b.yaml"]);
    assert_eq!(r.params_files, [PathBuf::from("a.yaml"), PathBuf::from("/b.yaml")]);
}

#[test]
fn log_levels() {
    assert_eq!(ros(&["--log-level", "debug"]).log_level, Some(LevelFilter::Debug));
    assert_eq!(ros(&["--log-level", "INFO"]).log_level, Some(LevelFilter::Info));
    assert_eq!(ros(&["--log-level", "Warn"]).log_level, Some(LevelFilter::Warn));
    assert_eq!(ros(&["--log-level", "error"]).log_level, Some(LevelFilter::Error));
    assert_eq!(ros(&["--log-level", "FATAL"]).log_level, Some(LevelFilter::Error));
    assert_eq!(ros(&["--log-level", "info", "--log-level", "warn"]).log_level, Some(LevelFilter::Warn));
}

#[test]
fn named_logger_levels() {
    let r = ros(&["--log-level", "rustdds:=warn", "--log-level", "debug"]);
    assert_eq!(r.logger_levels, [("rustdds".to_owned(), LevelFilter::Warn)]);
    assert_eq!(r.log_level_for("rustdds"), Some(LevelFilter::Warn));
    assert_eq!(r.log_level_for("other"), Some(LevelFilter::Debug));
}

#[test]
fn bad_log_levels_are_rejected() {
    for bad in ["verbose", "", ":=debug", "x:=loud"] {
        let e = error(&["--log-level", bad]);
        assert!(matches!(e, ArgsError::InvalidLogLevel { ref value, .. } if value == bad), "{bad}: {e}");
    }
}

#[test]
fn logging_switches() {
    let r = ros(&["--disable-rosout-logs", "--disable-stdout-logs", "--disable-external-lib-logs"]);
    assert!(!r.rosout_logs && !r.stdout_logs && !r.external_lib_logs);
    let r = ros(&[
        "--disable-rosout-logs",
        "--enable-rosout-logs",
        "--disable-stdout-logs",
        "--enable-stdout-logs",
        "--enable-external-lib-logs",
    ]);
    assert!(r.rosout_logs && r.stdout_logs && r.external_lib_logs);
}

#[test]
fn other_accepted_flags() {
    let r = ros(&["--log-config-file", "log.conf", "--log-file-name", "ctl", "-e", "/gimbal"]);
    assert_eq!(r.log_config_file, Some(PathBuf::from("log.conf")));
    assert_eq!(r.log_file_name.as_deref(), Some("ctl"));
    assert_eq!(r.enclave.as_deref(), Some("/gimbal"));
    assert!(matches!(error(&["--enclave", "gimbal"]), ArgsError::InvalidValue { .. }));
}

#[test]
fn unknown_flag_is_rejected() {
    let e = error(&["--frobnicate"]);
    assert_eq!(e, ArgsError::UnknownArgument { arg: "--frobnicate".into() });
    // A user argument after the section without `--` is a ROS argument.
    assert!(matches!(error(&["-p", "a:=1", "--verbose"]), ArgsError::UnknownArgument { .. }));
}

#[test]
fn flag_without_value_is_rejected() {
    for flag in [
        "-r",
        "--remap",
        "-p",
        "--param",
        "--params-file",
        "--log-level",
        "--log-config-file",
        "--log-file-name",
        "-e",
        "--enclave",
    ] {
        assert_eq!(error(&[flag]), ArgsError::MissingValue { flag: flag.into() }, "{flag}");
    }
}

#[test]
fn invalid_default_node_name_is_rejected() {
    let e = parse_command_line(Vec::new(), "9node");
    assert!(matches!(e, Err(ArgsError::InvalidName { .. })));
}

#[test]
fn resolve_relative_private_and_absolute() {
    let r = RosArgs::default();
    let ok = |name: &str, ns: &str| r.resolve_name(name, NODE, ns).unwrap_or_default();
    assert_eq!(ok("imu", "/"), "/imu");
    assert_eq!(ok("imu", "/robot"), "/robot/imu");
    assert_eq!(ok("setpoint/rate", "/robot"), "/robot/setpoint/rate");
    assert_eq!(ok("~/state", "/"), "/gimbal_controller/state");
    assert_eq!(ok("~/state", "/robot"), "/robot/gimbal_controller/state");
    assert_eq!(ok("~", "/robot"), "/robot/gimbal_controller");
    assert_eq!(ok("/diagnostics", "/robot"), "/diagnostics");
    assert_eq!(ok("{node}/x", "/robot"), "/robot/gimbal_controller/x");
}

#[test]
fn resolve_rejects_invalid_names() {
    let r = RosArgs::default();
    for bad in ["", "a//b", "a/", "1imu", "a/1b", "a~", "~x", "a b", "{nope}/x", "{node"] {
        assert!(matches!(r.resolve_name(bad, NODE, "/"), Err(ArgsError::InvalidName { .. })), "{bad:?}");
    }
    assert!(r.resolve_name("imu", NODE, "robot").is_err());
    assert!(r.resolve_name("imu", "bad-node", "/").is_err());
}

#[test]
fn remap_matches_relative_rule_against_fqn() {
    let r = ros(&["-r", "__ns:=/robot", "-r", "imu:=/sensors/imu"]);
    let ns = r.namespace_or_root().to_owned();
    assert_eq!(r.resolve_name("imu", NODE, &ns).ok().as_deref(), Some("/sensors/imu"));
    // A relative name written differently but resolving the same matches.
    assert_eq!(r.resolve_name("/robot/imu", NODE, &ns).ok().as_deref(), Some("/sensors/imu"));
    assert_eq!(r.resolve_name("joint_states", NODE, &ns).ok().as_deref(), Some("/robot/joint_states"));
}

#[test]
fn remap_with_fully_qualified_from_and_relative_to() {
    let r = ros(&["-r", "/robot/effort_commands:=controller/commands"]);
    assert_eq!(r.resolve_name("effort_commands", NODE, "/robot").ok().as_deref(), Some("/robot/controller/commands"));
    // In another namespace the fully qualified rule does not match.
    assert_eq!(r.resolve_name("effort_commands", NODE, "/other").ok().as_deref(), Some("/other/effort_commands"));
}

#[test]
fn remap_private_names() {
    let r = ros(&["-r", "~/state:=/tuning/state", "-r", "~/enable:=~/on"]);
    assert_eq!(r.resolve_name("~/state", NODE, "/").ok().as_deref(), Some("/tuning/state"));
    assert_eq!(r.resolve_service_name("~/enable", NODE, "/r").ok().as_deref(), Some("/r/gimbal_controller/on"));
}

#[test]
fn remap_first_match_wins() {
    let r = ros(&["-r", "imu:=first", "-r", "imu:=second"]);
    assert_eq!(r.resolve_name("imu", NODE, "/").ok().as_deref(), Some("/first"));
}

#[test]
fn remap_topic_and_service_prefixes() {
    let r = ros(&["-r", "rostopic://x:=t", "-r", "rosservice://x:=s"]);
    assert_eq!(r.resolve_name("x", NODE, "/").ok().as_deref(), Some("/t"));
    assert_eq!(r.resolve_service_name("x", NODE, "/").ok().as_deref(), Some("/s"));
}

#[test]
fn load_parameter_overrides_cli_wins_over_file() {
    let dir = std::env::temp_dir().join(format!("gimbal_fsmc_args_{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let file = dir.join("p.yaml");
    let text = "/**:\n  ros__parameters: {a: 1, b: 1}\n\
                gimbal_controller:\n  ros__parameters: {a: 2}\n\
                gimbal_sim:\n  ros__parameters: {c: 3}\n";
    if let Err(e) = std::fs::write(&file, text) {
        panic!("cannot write {}: {e}", file.display());
    }
    let file_arg = file.to_string_lossy().into_owned();
    let r = ros(&["-p", "b:=5", "--params-file", &file_arg]);
    let set = match r.load_parameter_overrides(&r.node_fqn(NODE)) {
        Ok(set) => set,
        Err(e) => panic!("{e}"),
    };
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(set.get("a"), Some(&ParamValue::Integer(2)));
    assert_eq!(set.get("b"), Some(&ParamValue::Integer(5)));
    assert!(!set.contains("c"));
}

#[test]
fn load_parameter_overrides_reports_missing_file() {
    let r = ros(&["--params-file", "/nonexistent/x.yaml"]);
    assert!(matches!(r.load_parameter_overrides("/gimbal_controller"), Err(ParamFileError::Io { .. })));
}
