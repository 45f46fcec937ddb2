//! Manual control and follow shaping, in process (the controller runtime
//! against the simulator's full dynamics, lockstep): a joystick's deadband,
//! expo and maximum rate measured on the payload (truth) against their
//! parameters; a follow acceleration limit measured on the payload while it
//! re-centres after a 60 °/s vehicle turn; roll, pitch and yaw switched
//! between lock, follow and fpv in flight with no step in effort beyond the
//! run's normal per-step change. For the FSMC and PI.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Vector3;

use gimbal_core::Axis;
use gimbal_core::control::estimator::AttitudeSource;
use gimbal_core::control::{ControllerConfig, ControllerKind};
use gimbal_plant::PlantParams;
use gimbal_plant::runtime::{Profile, SimSample};
use gimbal_runtime::controller::{AxisMode, ControllerParams, ControllerRuntime, Kinematics, YawMode};
use gimbal_tools::experiment::Protocol;
use gimbal_tools::experiment::protocol::{Setpoint, run_pair_with};

const KINDS: [ControllerKind; 2] = [ControllerKind::Fsmc, ControllerKind::Pi];

/// Per sample: t (s), the payload's world rate, its body rate (rad/s), the effort (N·m).
type Row = (f64, Vector3<f64>, [f64; 3], [f64; 3]);

/// A still base (no disturbance), the Jacobian mapping, the complementary
/// attitude estimate.
fn still(duration_s: f64) -> Protocol {
    let mut p = Protocol {
        duration_s,
        kinematics: Kinematics::Jacobian,
        attitude_source: AttitudeSource::Complementary,
        yaw_mode: YawMode::Follow,
        ..Protocol::default()
    };
    p.scenario.base_amplitude_rad_s = [0.0; 3];
    p
}

/// The payload's inertial rate in the world frame (truth), rad/s.
fn world_rate(s: &SimSample) -> Vector3<f64> {
    s.truth.payload_attitude * Vector3::from(s.truth.payload_rate_rad_s)
}

/// Runs `protocol` with `cparams` changed by `tune`, the setpoint
/// `setpoint`, `joy(t)` the joystick's axes at t (None: no message) and
/// `retune(t, params)` a live parameter change; returns per sample (t,
/// world rate, payload body rate, effort).
fn run(
    protocol: &Protocol,
    kind: ControllerKind,
    tune: &dyn Fn(&mut ControllerParams),
    setpoint: Setpoint,
    joy: &dyn Fn(f64) -> Option<Vec<f32>>,
    retune: &dyn Fn(f64, &mut ControllerParams) -> bool,
) -> Vec<Row> {
    let config = ControllerConfig { kind, ..ControllerConfig::product() };
    let mut sim = protocol.sim_params(&PlantParams::default(), Axis::Pitch);
    sim.scenario.command_axis = None;
    let mut cparams = protocol.controller_params(&config);
    // The setpoint once, at the start, as a ground station sends it.
    cparams.setpoint_sync = false;
    tune(&mut cparams);
    let mut live = cparams.clone();
    let mut trace = Vec::new();
    let mut before = |s: &SimSample, ctl: &mut ControllerRuntime| {
        let t = s.truth.t_s;
        if let Some(axes) = joy(t) {
            ctl.on_joy(&axes, s.stamp_ns).map_err(|e| e.to_string())?;
        }
        if retune(t, &mut live) {
            ctl.retune(live.clone()).map_err(|e| e.to_string())?;
        }
        Ok(())
    };
    let once = move |s: &SimSample| (s.index == 0).then_some(setpoint);
    run_pair_with(&sim, cparams, Axis::Pitch, &once, &mut before, &mut |s, _, out| {
        trace.push((s.truth.t_s, world_rate(s), s.truth.payload_rate_rad_s, out.effort_nm));
        true
    })
    .unwrap();
    trace
}

/// Mean of `f` over samples with t in [t0, t1).
fn mean(trace: &[Row], t0: f64, t1: f64, f: impl Fn(&Vector3<f64>, &[f64; 3]) -> f64) -> f64 {
    let v: Vec<f64> = trace.iter().filter(|r| (t0..t1).contains(&r.0)).map(|r| f(&r.1, &r.2)).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn joystick_deadband_expo_and_maximum_rate_hold_on_the_payload() {
    let deg = 1.0_f64.to_radians();
    // Each stick through the same schedule, one axis at a time: inside the
    // deadband, half travel (the expo's middle), full travel, back.
    let schedule = [(0.08_f32, 0.0), (0.55, 0.5), (1.0, 1.0), (-1.0, -1.0), (-0.55, -0.5)];
    let hold_s = 1.2;
    let (max_rate, deadband, expo) = ([20.0 * deg, -20.0 * deg, 30.0 * deg], 0.1, 0.5);
    let tune = |p: &mut ControllerParams| {
        p.manual.axis = [3, 4, 0];
        p.manual.deadband = [deadband; 3];
        p.manual.expo = [expo; 3];
        p.manual.max_rate_rad_s = max_rate;
    };
    let expected = |i: usize, x: f64| {
        if x.abs() <= deadband {
            return 0.0;
        }
        let u = (x.abs() - deadband) / (1.0 - deadband);
        x.signum() * max_rate[i] * ((1.0 - expo) * u + expo * u.powi(3))
    };
    let segment_s = hold_s * schedule.len() as f64;
    let protocol = still(1.0 + 3.0 * segment_s + 0.5);
    for kind in KINDS {
        let joy = |t: f64| {
            let k = ((t - 1.0) / hold_s).floor();
            let mut axes = vec![0.0_f32; 6];
            if k >= 0.0 && (k as usize) < 3 * schedule.len() {
                let (axis, step) = ((k as usize) / schedule.len(), (k as usize) % schedule.len());
                axes[[3, 4, 0][axis]] = schedule[step].0;
            }
            Some(axes)
        };
        let trace = run(&protocol, kind, &tune, Setpoint::Rate([0.0; 3]), &joy, &|_, _| false);
        let mut worst = 0.0_f64;
        for axis in 0..3 {
            for (step, (x, _)) in schedule.iter().enumerate() {
                let t0 = 1.0 + (axis * schedule.len() + step) as f64 * hold_s;
                // The last 0.6 s of the hold: the payload at the commanded rate.
                let got = mean(&trace, t0 + hold_s - 0.6, t0 + hold_s, |_, b| b[axis]);
                let want = expected(axis, f64::from(*x));
                let err = (got - want).abs() / max_rate[axis].abs();
                worst = worst.max(err);
                eprintln!(
                    "{kind:?} axis {axis} stick {x:+.2}: payload {:+7.3} °/s, expected {:+7.3} °/s ({:.2} % of the maximum)",
                    got.to_degrees(),
                    want.to_degrees(),
                    100.0 * err
                );
                if want != 0.0 {
                    assert!((got - want).abs() <= 0.05 * want.abs(), "{kind:?} axis {axis} stick {x}: {got} vs {want}");
                } else {
                    assert!(got.abs() <= 0.05 * max_rate[axis].abs(), "{kind:?} axis {axis} in the deadband: {got}");
                }
            }
        }
        // Let go: the rate command from the sticks ends (zero rate).
        let end = protocol.duration_s;
        let after = mean(&trace, end - 0.3, end, |_, b| b[0].abs() + b[1].abs() + b[2].abs());
        eprintln!(
            "{kind:?}: worst {:.2} % of the maximum rate; after letting go {:.3} °/s",
            100.0 * worst,
            after.to_degrees()
        );
        assert!(after < 0.5 * deg, "{kind:?}: {after}");
    }
}

#[test]
fn under_an_angle_command_the_stick_moves_the_held_angle() {
    let deg = 1.0_f64.to_radians();
    let protocol = still(6.0);
    let tune = |p: &mut ControllerParams| {
        p.manual.axis = [-1, -1, 0];
        p.manual.max_rate_rad_s = [0.5; 3];
        p.yaw_mode = AxisMode::Lock;
    };
    for kind in KINDS {
        // Full stick for 1 s from t = 1 s: the yaw setpoint turns by 0.5 rad.
        let joy = |t: f64| Some(vec![if (1.0..2.0).contains(&t) { 1.0_f32 } else { 0.0 }]);
        let trace = run(&protocol, kind, &tune, Setpoint::Angle([0.0; 3]), &joy, &|_, _| false);
        let (_, _, _, _) = trace[0];
        let yaw: f64 = {
            let held = mean(&trace, 5.0, 6.0, |w, _| w.z.abs());
            assert!(held < 0.2 * deg, "{kind:?}: still turning at {held} rad/s");
            // Integrate the world yaw rate: the heading change.
            trace.windows(2).map(|w| (w[1].0 - w[0].0) * w[0].1.z).sum()
        };
        eprintln!(
            "{kind:?}: the held yaw moved by {:.2}° (stick: 0.5 rad/s for 1 s = {:.2}°)",
            yaw.to_degrees(),
            0.5_f64.to_degrees()
        );
        assert!((yaw - 0.5).abs() < 0.05 * 0.5, "{kind:?}: {yaw}");
    }
}

/// The payload's angular acceleration about the vertical (truth), from the
/// world yaw rate averaged over 10 ms, differenced over 10 ms, rad/s², per
/// sample (t, α).
fn yaw_acceleration(trace: &[Row]) -> Vec<(f64, f64)> {
    const N: usize = 10;
    let smooth: Vec<(f64, f64)> =
        trace.windows(N).map(|w| (w[N / 2].0, w.iter().map(|r| r.1.z).sum::<f64>() / N as f64)).collect();
    smooth.windows(N + 1).map(|w| (w[N / 2].0, (w[N].1 - w[0].1) / (w[N].0 - w[0].0))).collect()
}

#[test]
fn follow_acceleration_limit_holds_while_the_payload_re_centres_after_a_60_deg_s_turn() {
    let deg = 1.0_f64.to_radians();
    let limit = 100.0 * deg;
    let mut protocol = still(9.0);
    let s = &mut protocol.scenario;
    // A multirotor's brisk turn: 60 °/s, reached and left over 0.25 s.
    (s.yaw_turn_rate_rad_s, s.yaw_turn_start_s, s.yaw_turn_duration_s, s.yaw_turn_rise_s) =
        (60.0 * deg, 1.0, 3.0, 0.25);
    s.profile = Profile::Paper;
    // A snappy follow (0.1 s, the vehicle's own heading): without a limit
    // it re-centres at several hundred °/s².
    protocol.heading_source = gimbal_core::control::estimator::HeadingSource::Vehicle;
    let snappy = |p: &mut ControllerParams| p.yaw_follow_time_s = 0.1;
    let limited = |p: &mut ControllerParams| {
        snappy(p);
        p.follow.max_accel_rad_s2 = [0.0, 0.0, limit];
        p.follow.max_rate_rad_s = [0.0, 0.0, 90.0 * deg];
    };
    for kind in KINDS {
        let mut peaks = Vec::new();
        for (name, tune) in [("no limit", &snappy as &dyn Fn(&mut ControllerParams)), ("limited", &limited)] {
            let trace = run(&protocol, kind, tune, Setpoint::Angle([0.0; 3]), &|_| None, &|_, _| false);
            let acc = yaw_acceleration(&trace);
            let max_in = |t0: f64, t1: f64| {
                acc.iter().filter(|(t, _)| (t0..t1).contains(t)).map(|(_, a)| a.abs()).fold(0.0_f64, f64::max)
            };
            // The turn ends at 4 s: the payload, following 60 °/s behind the
            // heading, slows down and re-centres.
            let recentre = max_in(3.75, 8.0);
            let follow = max_in(1.0, 3.75);
            let rate_end = mean(&trace, 3.5, 3.75, |w, _| w.z);
            let rate_after = mean(&trace, 8.0, 9.0, |w, _| w.z.abs());
            eprintln!(
                "{kind:?} {name}: payload yaw rate {:.1} °/s at the end of the turn; max |yaw acceleration| {:.1} °/s² re-centring (3.75-8 s), {:.1} °/s² following (1-3.75 s); limit {:.0} °/s²; {:.2} °/s after",
                rate_end.to_degrees(),
                recentre.to_degrees(),
                follow.to_degrees(),
                limit.to_degrees(),
                rate_after.to_degrees()
            );
            assert!(rate_end > 55.0 * deg, "{kind:?} {name}: the payload did not follow the turn: {rate_end}");
            assert!(rate_after < 0.5 * deg, "{kind:?} {name}: {rate_after}");
            peaks.push(recentre);
        }
        // Without the limit the re-centring is brisker than the limit: it binds.
        assert!(peaks[0] > 1.3 * limit, "{kind:?}: without the limit only {} °/s²", peaks[0].to_degrees());
        assert!(peaks[1] <= 1.1 * limit, "{kind:?}: {} °/s²", peaks[1].to_degrees());
    }
}

#[test]
fn switching_axes_between_lock_follow_and_fpv_in_flight_gives_no_effort_step() {
    let mut protocol = still(44.0);
    protocol.scenario.profile = Profile::Flight;
    protocol.heading_source = gimbal_core::control::estimator::HeadingSource::None;
    // (time, axis, mode): every axis through every change.
    let switches: [(f64, usize, AxisMode); 9] = [
        (6.0, 0, AxisMode::Fpv),
        (9.0, 1, AxisMode::Fpv),
        (14.0, 2, AxisMode::Fpv),
        (18.0, 0, AxisMode::Follow),
        (22.0, 1, AxisMode::Follow),
        (26.0, 2, AxisMode::Lock),
        (30.0, 0, AxisMode::Lock),
        (34.0, 1, AxisMode::Lock),
        (38.0, 2, AxisMode::Follow),
    ];
    let retune = |t: f64, p: &mut ControllerParams| {
        let mut changed = false;
        for &(at, axis, mode) in &switches {
            let slot = match axis {
                0 => &mut p.roll_mode,
                1 => &mut p.pitch_mode,
                _ => &mut p.yaw_mode,
            };
            if t >= at && t < at + 0.0015 && *slot != mode {
                *slot = mode;
                changed = true;
            }
        }
        changed
    };
    for kind in KINDS {
        let trace = run(&protocol, kind, &|_| {}, Setpoint::Angle([0.0; 3]), &|_| None, &retune);
        let steps: Vec<(f64, f64)> = trace
            .windows(2)
            .map(|w| (w[1].0, (0..3).map(|i| (w[1].3[i] - w[0].3[i]).abs()).fold(0.0, f64::max)))
            .collect();
        let near_switch = |t: f64| switches.iter().any(|&(at, ..)| (at..at + 1.0).contains(&t));
        let normal = steps.iter().filter(|(t, _)| *t > 2.0 && !near_switch(*t)).map(|s| s.1).fold(0.0, f64::max);
        for &(at, axis, mode) in &switches {
            let after = steps.iter().filter(|(t, _)| (at..at + 1.0).contains(t)).map(|s| s.1).fold(0.0, f64::max);
            // A jump shows at once: the first 50 ms.
            let at_once = steps.iter().filter(|(t, _)| (at..at + 0.05).contains(t)).map(|s| s.1).fold(0.0, f64::max);
            eprintln!(
                "{kind:?}: axis {axis} to {mode} at {at} s: largest per-step effort change {at_once:.5} N·m in the next 50 ms, {after:.5} N·m in the next 1 s; normal (the run outside those seconds) {normal:.5} N·m"
            );
            assert!(at_once <= normal, "{kind:?}: axis {axis} to {mode} at {at} s: {at_once} > {normal}");
        }
    }
}
