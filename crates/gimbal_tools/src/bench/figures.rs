//! Every figure the bench reports, declared with its phase, unit and target,
//! and the figures derived from two phases of one run.

use super::realtime::{self, is_1khz, rt_name};
use super::report::{Report, Target, fmt_num};
use super::{Phase, Setup};

pub(crate) fn declare_all(rep: &mut Report, s: &Setup) {
    use Phase::*;
    use Target::*;
    rep.declare(Compute, "fsmc_step_ns", "FSMC step (median)", "ns", AtMost(100.0));
    rep.declare(Compute, "pi_step_ns", "PI step (median)", "ns", AtMost(20.0));
    rep.declare(Compute, "rk4_substep_ns", "plant RK4 substep in a period (median)", "ns", AtMost(300.0));
    rep.declare(Compute, "rk4_substep_fresh_ns", "plant RK4 substep, sin/cos afresh (median)", "ns", Info);
    rep.declare(Compute, "compute_reference_ns", "machine speed: 1000 dependent mul-adds (median)", "ns", Info);
    rep.declare(Sim, "sim_speed_x", "paper experiment, x real time", "x", AtLeast(300.0));
    rep.declare(Lockstep, "lockstep_steps_per_s", "lockstep control steps/s", "steps/s", AtLeast(5000.0));
    rep.declare(Lockstep, "lockstep_demo_wall_s", "full demo (10 s, both) wall time", "s", Info);
    for &rate in &s.cli.rt_rates {
        let tag = rt_name(rate);
        let hz = format!("{} kHz", fmt_num(rate / 1000.0));
        let period = 1e6 / rate;
        // These two targets are replaced by ones relative to the bare timer
        // thread of the same window once it is measured.
        rep.declare(
            Realtime,
            &format!("{tag}_period_p99_us"),
            &format!("{hz}: loop period p99"),
            "us",
            Within { center: period, tol: 50.0 },
        );
        rep.declare(Realtime, &format!("{tag}_deadline_misses"), &format!("{hz}: deadline misses"), "count", Zero);
        rep.declare(
            Realtime,
            &realtime::bare_name(&tag, "period_p99_us"),
            &format!("{hz}: bare timer thread period p99"),
            "us",
            Info,
        );
        rep.declare(
            Realtime,
            &realtime::bare_name(&tag, "misses"),
            &format!("{hz}: bare timer thread misses"),
            "count",
            Info,
        );
        rep.declare(Realtime, &format!("{tag}_cpu_controller_pct"), &format!("{hz}: controller CPU"), "%", Info);
        rep.declare(
            Realtime,
            &format!("{tag}_switches_per_step_controller"),
            &format!("{hz}: controller context switches/step"),
            "count",
            Info,
        );
        rep.declare(Realtime, &format!("{tag}_cpu_sim_pct"), &format!("{hz}: simulator CPU"), "%", Info);
        rep.declare(Realtime, &format!("{tag}_rss_controller_mib"), &format!("{hz}: controller RSS"), "MiB", Info);
        rep.declare(Realtime, &format!("{tag}_rss_sim_mib"), &format!("{hz}: simulator RSS"), "MiB", Info);
    }
    // The CPU and switch targets at 1 kHz: on the configuration real time
    // runs (`trigger: sample`, launch_scripts/realtime.sh), measured after
    // the timer runs.
    if s.cli.rt_rates.iter().any(|&r| is_1khz(r)) {
        rep.declare(
            Realtime,
            "rt_1000hz_sample_cpu_controller_pct",
            "1 kHz, trigger sample: controller CPU",
            "%",
            Below(10.0),
        );
        rep.declare(
            Realtime,
            "rt_1000hz_sample_switches_per_step_controller",
            "1 kHz, trigger sample: switches/step",
            "count",
            AtMost(3.0),
        );
    }
    for (phase, prefix, who) in [
        (Latency, "latency_ours", "ours"),
        (Relay, "latency_rclpy", "rclpy relay"),
        (Latency, "latency_rs_relay", "minimal relay"),
    ] {
        rep.declare(phase, &format!("{prefix}_p50_us"), &format!("IMU -> effort p50 ({who})"), "us", Info);
        rep.declare(phase, &format!("{prefix}_p99_us"), &format!("IMU -> effort p99 ({who})"), "us", Info);
        rep.declare(phase, &format!("{prefix}_max_us"), &format!("IMU -> effort max ({who})"), "us", Info);
        rep.declare(phase, &format!("{prefix}_cpu_pct"), &format!("CPU of the peer ({who})"), "%", Info);
        // Ours: target 1.5x the minimal relay's, set once both are measured.
        rep.declare(
            phase,
            &format!("{prefix}_switches_per_sample"),
            &format!("switches per sample ({who})"),
            "count",
            Info,
        );
    }
    rep.declare(
        Latency,
        "lockstep_floor_steps_per_s",
        "lockstep floor: minimal relay round trips/s, back to back",
        "steps/s",
        Info,
    );
    rep.declare(
        Relay,
        "lockstep_traffic_floor_steps_per_s",
        "lockstep traffic floor: its messages, minimal stand-ins",
        "steps/s",
        Info,
    );
    rep.declare(Relay, "lockstep_over_floor", "lockstep steps/s over the floor", "x", Info);
    rep.declare(Relay, "lockstep_over_traffic_floor", "lockstep steps/s over the traffic floor", "x", Info);
    rep.declare(Latency, "pingpong_ours_steps_per_s", "gimbal_controller round trips/s, back to back", "steps/s", Info);
    rep.declare(Relay, "latency_ratio_rclpy_over_ours", "p50 ratio rclpy / ours", "x", AtLeast(2.0));
    rep.declare(Relay, "latency_ratio_rclpy_over_relay", "p50 ratio rclpy / minimal relay (floor)", "x", Info);
    for (prefix, who) in [
        ("latency_native_ping_ours", "gimbal_controller"),
        ("latency_native_ping_rs_relay", "minimal relay"),
        ("latency_native", "native rcl/Fast DDS relay"),
        ("latency_native_udp", "native rcl/Fast DDS relay, UDP only"),
        ("latency_native_ping_rclpy", "rclpy relay"),
    ] {
        rep.declare(Latency, &format!("{prefix}_p50_us"), &format!("native pinger: {who} p50"), "µs", Info);
        rep.declare(Latency, &format!("{prefix}_p99_us"), &format!("native pinger: {who} p99"), "µs", Info);
        rep.declare(
            Latency,
            &format!("{prefix}_cpu_us_per_sample"),
            &format!("native pinger: {who} CPU/sample"),
            "µs",
            Info,
        );
        rep.declare(
            Latency,
            &format!("{prefix}_switches_per_sample"),
            &format!("native pinger: {who} context switches/sample"),
            "",
            Info,
        );
    }
    rep.declare(Latency, "latency_ours_over_native_p50", "p50 ratio ours / native rcl relay", "x", AtMost(1.0));
    rep.declare(Latency, "latency_ours_over_native_p99", "p99 ratio ours / native rcl relay", "x", AtMost(1.0));
    rep.declare(Realtime, "controller_allocs_per_step", "controller heap allocations per step", "", AtMost(1.0));
    rep.declare(Realtime, "sim_allocs_per_step", "simulator heap allocations per step", "", Info);
    rep.declare(Latency, "latency_ours_over_native_udp_p50", "p50 ratio ours / native relay, UDP only", "x", Info);
    rep.declare(Latency, "latency_ours_over_native_udp_p99", "p99 ratio ours / native relay, UDP only", "x", Info);
    rep.declare(Latency, "cpu_ours_over_native", "CPU/sample ratio ours / native rcl relay", "x", AtMost(1.0));
    rep.declare(Latency, "latency_udp_roundtrip_p50_us", "raw UDP round trip p50 (floor)", "µs", Info);
    rep.declare(Latency, "latency_ours_over_udp_p50", "p50 ratio ours / raw UDP (goal <= 3)", "x", Info);
    for (prefix, who) in [("latency_unsecured", "unsecured controller"), ("latency_secured", "secured controller")] {
        rep.declare(Security, &format!("{prefix}_p50_us"), &format!("IMU -> effort p50 ({who})"), "us", Info);
        rep.declare(Security, &format!("{prefix}_p99_us"), &format!("IMU -> effort p99 ({who})"), "us", Info);
        rep.declare(Security, &format!("{prefix}_max_us"), &format!("IMU -> effort max ({who})"), "us", Info);
        rep.declare(Security, &format!("{prefix}_cpu_pct"), &format!("CPU of the {who} at 1 kHz"), "%", Info);
        rep.declare(
            Security,
            &format!("{prefix}_switches_per_sample"),
            &format!("switches per sample ({who})"),
            "count",
            Info,
        );
    }
    rep.declare(Security, "security_latency_ratio_p50", "p50 ratio secured / unsecured", "x", AtMost(1.3));
    rep.declare(Security, "security_latency_ratio_p99", "p99 ratio secured / unsecured", "x", AtMost(1.3));
    rep.declare(Security, "security_cpu_ratio", "controller CPU ratio secured / unsecured", "x", AtMost(1.3));
    rep.declare(Latency, "latency_ours_over_relay_p50", "p50 ratio ours / minimal relay", "x", AtMost(1.15));
    rep.declare(Latency, "latency_ours_over_relay_p99", "p99 ratio ours / minimal relay", "x", AtMost(1.3));
    rep.declare(
        Latency,
        "controller_cpu_per_step_over_relay",
        "1 kHz controller CPU/step over relay CPU/sample",
        "x",
        AtMost(1.5),
    );
}

/// The figures that compare two phases of this run: ours against the
/// minimal ros2-client relay (latency, context switches, CPU per sample).
pub(crate) fn derived_figures(rep: &mut Report, s: &Setup) {
    let v = |rep: &Report, n: &str| rep.value(n).filter(|x| x.is_finite());
    for (q, name) in [("p50", "latency_ours_over_relay_p50"), ("p99", "latency_ours_over_relay_p99")] {
        if let (Some(ours), Some(relay)) =
            (v(rep, &format!("latency_ours_{q}_us")), v(rep, &format!("latency_rs_relay_{q}_us")))
            && relay > 0.0
        {
            rep.set(
                name,
                ours / relay,
                format!("{q} {} µs (gimbal_controller) / {} µs (minimal relay)", fmt_num(ours), fmt_num(relay)),
                serde_json::Map::new(),
            );
        }
    }
    if let (Some(ls), Some(floor)) = (v(rep, "lockstep_steps_per_s"), v(rep, "lockstep_floor_steps_per_s"))
        && floor > 0.0
    {
        rep.set(
            "lockstep_over_floor",
            ls / floor,
            format!(
                "{} steps/s (simulator + controller + experiment, lockstep) / {} round trips/s (minimal relay, back to back)",
                fmt_num(ls),
                fmt_num(floor)
            ),
            serde_json::Map::new(),
        );
    }
    if let (Some(ls), Some(floor)) = (v(rep, "lockstep_steps_per_s"), v(rep, "lockstep_traffic_floor_steps_per_s"))
        && floor > 0.0
    {
        rep.set(
            "lockstep_over_traffic_floor",
            ls / floor,
            format!(
                "{} steps/s (simulator + controller + experiment, lockstep) / {} steps/s (the same messages through minimal stand-ins)",
                fmt_num(ls),
                fmt_num(floor)
            ),
            serde_json::Map::new(),
        );
    }
    if let Some(relay) = v(rep, "latency_rs_relay_switches_per_sample") {
        rep.set_target("latency_ours_switches_per_sample", Target::AtMost((15.0 * relay).round() / 10.0));
    }
    if let (Some(ctl), Some(relay)) =
        (v(rep, "rt_1000hz_sample_cpu_controller_pct"), v(rep, "latency_rs_relay_cpu_pct"))
    {
        // CPU per step at 1 kHz against the relay's CPU per sample at the latency rate.
        let (per_step, per_sample) = (ctl / 1000.0, relay / s.cli.latency_rate_hz);
        if per_sample > 0.0 {
            let timer = v(rep, "rt_1000hz_cpu_controller_pct").map_or("?".into(), |t| fmt_num(t / 1000.0 / per_sample));
            rep.set(
                "controller_cpu_per_step_over_relay",
                per_step / per_sample,
                format!(
                    "{} µs of CPU per control step (gimbal_controller, 1 kHz, trigger: sample) / {} µs per sample (minimal relay); the timer run: {timer} x",
                    fmt_num(per_step * 1e4),
                    fmt_num(per_sample * 1e4)
                ),
                serde_json::Map::new(),
            );
        }
    }
}
