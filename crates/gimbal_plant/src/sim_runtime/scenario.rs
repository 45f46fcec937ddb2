//! The scenario `gimbal_sim` plays (`scenario.*`): the base motion and,
//! for experiments, the command profile.

use gimbal_core::Axis;
use gimbal_core::params::Rule;

use crate::plant::GRAVITY_M_S2;
use crate::{BaseMotion, Signal};

gimbal_core::spelled_enum! {
/// The vehicle's motion, on top of the `scenario.base_*` sinusoids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile("scenario") {
    /// The sinusoids alone (the paper's disturbance by default).
    Paper => "paper",
    /// A multirotor's flight, repeating every 60 s (see [`Scenario::base_motion`]).
    Flight => "flight",
    /// A circle about the world origin (`orbit.*`), counter-clockwise, the
    /// vehicle heading along it, with the flight profile's rocking on top
    /// (see [`Scenario::vehicle_position_m`]).
    Orbit => "orbit",
    /// A straight pass over the world origin along +x, with the flight
    /// profile's rocking on top: `orbit.altitude_m` up, at
    /// `orbit.speed_m_s`, starting `orbit.radius_m` before it.
    Pass => "pass",
}
}

/// Length of the flight profile's manoeuvres, s (the rocking goes on).
pub const FLIGHT_PROFILE_S: f64 = 60.0;

/// The flight profile's coordinated turn: start and length of its steady
/// part, s, and its lateral acceleration, in g (at `flight.scale` 1).
pub const FLIGHT_TURN: (f64, f64, f64) = (20.0, 30.0, 0.3);

/// The base motion and command profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The vehicle's motion on top of the sinusoids.
    pub profile: Profile,
    /// Scale of the flight profile's rocking, turns and acceleration (0: none), 1.
    pub flight_scale: f64,
    /// The orbit's radius about the world origin, m.
    pub orbit_radius_m: f64,
    /// The speed along the orbit, m/s.
    pub orbit_speed_m_s: f64,
    /// The orbit's height above the world origin, m.
    pub orbit_altitude_m: f64,
    /// Base rate sinusoid amplitude per base axis (x, y, z): a + b·sin(2π f t + φ), rad/s.
    pub base_amplitude_rad_s: [f64; 3],
    /// Base sinusoid frequencies, Hz.
    pub base_frequency_hz: [f64; 3],
    /// Base sinusoid phases (π/2 = cosine), rad.
    pub base_phase_rad: [f64; 3],
    /// Base rate offsets, rad/s.
    pub base_offset_rad_s: [f64; 3],
    /// Which frame tracks the experiment command, or none (publish no setpoint).
    pub command_axis: Option<Axis>,
    /// Command amplitude, rad/s.
    pub command_amplitude_rad_s: f64,
    /// Command frequency, Hz.
    pub command_frequency_hz: f64,
    /// Length of a run (0 = until stopped), s.
    pub duration_s: f64,
    /// Fault injection: time from which the base rate is stepped by `base_step_rad_s` (negative: never), s.
    pub base_step_time_s: f64,
    /// Size of the base-rate step (x, y, z), rad/s.
    pub base_step_rad_s: [f64; 3],
    /// Base-yaw manoeuvre (the UAV turning): rate added to the base z rate during the turn, rad/s.
    pub yaw_turn_rate_rad_s: f64,
    /// Start of the turn, s.
    pub yaw_turn_start_s: f64,
    /// Length of the turn (0 = off), s.
    pub yaw_turn_duration_s: f64,
    /// Length of the turn's raised-cosine roll-in and roll-out (0: a step,
    /// which the prescribed base motion passes straight to the payload), s.
    pub yaw_turn_rise_s: f64,
    /// Frame vibration (a UAV's rotors, typically 80-200 Hz) frequency per base axis (x, y, z), Hz.
    pub vibration_hz: [f64; 3],
    /// Amplitude of the vibration per base axis (x, y, z), rad/s.
    pub vibration_rad_s: [f64; 3],
}

gimbal_core::param_table! {
    Scenario {
        profile = Profile::Paper => (
            "scenario", "", Rule::None,
            "vehicle motion on top of scenario.base_*: paper (none) | flight (rocking 10 deg at 0.5 Hz to 2 deg at 3 Hz, 60 deg/s yaw turns, a 30 s coordinated turn at 0.3 g) | orbit (a circle about the world origin, orbit.*, with the flight rocking) | pass (straight over the world origin along +x: orbit.altitude_m up, orbit.speed_m_s, from orbit.radius_m before it)"
        ),
        flight_scale = 1.0 => (
            "flight.scale", "1", Rule::NonNegative, "scale of the flight profile's rocking, turns and acceleration"
        ),
        orbit_radius_m = 20.0 => ("orbit.radius_m", "m", Rule::Positive, "scenario orbit: radius about the world origin"),
        orbit_speed_m_s = 5.0 => ("orbit.speed_m_s", "m/s", Rule::NonNegative, "scenario orbit: speed along the circle"),
        orbit_altitude_m = 10.0 => (
            "orbit.altitude_m", "m", Rule::Finite, "scenario orbit: height above the world origin (the target)"
        ),
        // The paper's disturbance, 2π·cos(2πt) °/s on every axis.
        base_amplitude_rad_s = [std::f64::consts::TAU.to_radians(); 3] => (
            "scenario.base_amplitude_rad_s", "rad/s", Rule::Finite, "base rate sinusoid amplitude (x, y, z)"
        ),
        base_frequency_hz = [1.0; 3] => (
            "scenario.base_frequency_hz", "Hz", Rule::NonNegative, "base rate sinusoid frequency (x, y, z)"
        ),
        base_phase_rad = [std::f64::consts::FRAC_PI_2; 3] => (
            "scenario.base_phase_rad", "rad", Rule::Finite, "base rate sinusoid phase (x, y, z); pi/2: cosine"
        ),
        base_offset_rad_s = [0.0; 3] => (
            "scenario.base_offset_rad_s", "rad/s", Rule::Finite, "base rate offset (x, y, z)"
        ),
        command_axis = None => (
            "scenario.command_axis", "", Rule::None,
            "frame tracking the experiment command: none | azimuth | pitch | roll"
        ),
        command_amplitude_rad_s = 10.0_f64.to_radians() => (
            "scenario.command_amplitude_rad_s", "rad/s", Rule::Finite, "command amplitude"
        ),
        command_frequency_hz = 0.5 => ("scenario.command_frequency_hz", "Hz", Rule::NonNegative, "command frequency"),
        duration_s = 0.0 => ("scenario.duration_s", "s", Rule::NonNegative, "length of a run (0: until stopped)"),
        base_step_time_s = -1.0 => (
            "scenario.base_step_time_s", "s", Rule::Finite, "fault: base-rate step time (< 0: none)"
        ),
        base_step_rad_s = [0.0; 3] => ("scenario.base_step_rad_s", "rad/s", Rule::Finite, "fault: base-rate step (x, y, z)"),
        yaw_turn_rate_rad_s = 0.0 => (
            "scenario.yaw_turn_rate_rad_s", "rad/s", Rule::Finite,
            "base-yaw turn: rate added to the base z rate over [start, start + duration) (0: off)"
        ),
        yaw_turn_start_s = 0.0 => ("scenario.yaw_turn_start_s", "s", Rule::NonNegative, "base-yaw turn start"),
        yaw_turn_duration_s = 0.0 => (
            "scenario.yaw_turn_duration_s", "s", Rule::NonNegative, "base-yaw turn length (0: off)"
        ),
        yaw_turn_rise_s = 0.0 => (
            "scenario.yaw_turn_rise_s", "s", Rule::NonNegative,
            "base-yaw turn: raised-cosine roll-in and roll-out within the turn's length (0: a rate step)"
        ),
        vibration_hz = [0.0; 3] => (
            "scenario.vibration_hz", "Hz", Rule::NonNegative,
            "frame vibration (rotors) added to the base rate per base axis (x, y, z); 0: off"
        ),
        vibration_rad_s = [0.0; 3] => (
            "scenario.vibration_rad_s", "rad/s", Rule::Finite,
            "frame vibration amplitude per base axis (x, y, z); 0: off"
        ),
    }
}

impl Scenario {
    /// The base motion signals: the sinusoids, vibration, step and turn of
    /// `scenario.*`, plus with `scenario: flight` (all scaled by
    /// `flight.scale`, here at 1):
    ///
    /// - rocking in roll and pitch, swept from ±10° at 0.5 Hz to ±2° at
    ///   3 Hz and back (peak rates 31-38 °/s; 20 s sweeps in roll, 27 s in pitch);
    /// - a 60 °/s yaw turn at 4 s and one back at 12 s (3 s each);
    /// - a coordinated left turn from 20 s to 50 s: banked 16.7° (rolled in
    ///   over 19-20 s, out over 50-51 s), turning at 12 °/s with 0.3 g
    ///   lateral acceleration (14 m/s), both ramped over 1 s at each end.
    ///
    /// The turn's rates are the body rates of the banked vehicle; the
    /// lateral acceleration is the centripetal one, so the specific force
    /// stays along the vehicle's z axis, as in a real coordinated turn.
    #[must_use]
    pub fn base_motion(&self) -> BaseMotion {
        let mut motion = self.sinusoid_motion();
        let add = |motion: &mut BaseMotion, extra: [Signal; 3]| {
            for (axis, extra) in motion.axes.iter_mut().zip(extra) {
                *axis = Signal::Sum(vec![std::mem::replace(axis, Signal::ZERO), extra]);
            }
        };
        if self.profile == Profile::Flight && self.flight_scale > 0.0 {
            let flight = flight_motion(self.flight_scale);
            add(&mut motion, flight.axes);
            motion.lateral_m_s2 = flight.lateral_m_s2;
        }
        if self.profile == Profile::Orbit {
            // Heading along the circle: turning left at v / r, with the
            // centripetal acceleration v² / r to the left.
            let (r, v) = (self.orbit_radius_m, self.orbit_speed_m_s);
            let [x, y] =
                if self.flight_scale > 0.0 { flight_rocking(self.flight_scale) } else { [Signal::ZERO, Signal::ZERO] };
            add(&mut motion, [x, y, Signal::Constant { value: v / r }]);
            motion.lateral_m_s2 = Signal::Constant { value: v * v / r };
        }
        if self.profile == Profile::Pass && self.flight_scale > 0.0 {
            let [x, y] = flight_rocking(self.flight_scale);
            add(&mut motion, [x, y, Signal::ZERO]);
        }
        motion
    }

    /// The vehicle's position at `t_s` (world frame: the base's axes at
    /// t = 0, z up), m: with `scenario: orbit` on the circle of
    /// `orbit.radius_m` about the origin at `orbit.altitude_m`, starting at
    /// (0, −r) heading along +x (so the base's initial attitude is the
    /// orbit's), counter-clockwise at `orbit.speed_m_s`; with `scenario:
    /// pass` on the line y = 0 at that height, from x = −`orbit.radius_m`
    /// along +x; else still at the origin.
    #[must_use]
    pub fn vehicle_position_m(&self, t_s: f64) -> [f64; 3] {
        let (r, v, h) = (self.orbit_radius_m, self.orbit_speed_m_s, self.orbit_altitude_m);
        match self.profile {
            Profile::Orbit => {
                let a = -std::f64::consts::FRAC_PI_2 + v / r * t_s;
                [r * a.cos(), r * a.sin(), h]
            }
            Profile::Pass => [v * t_s - r, 0.0, h],
            Profile::Paper | Profile::Flight => [0.0; 3],
        }
    }

    /// The vehicle's velocity at `t_s` (world frame), m/s: the derivative of
    /// [`Scenario::vehicle_position_m`].
    #[must_use]
    pub fn vehicle_velocity_m_s(&self, t_s: f64) -> [f64; 3] {
        let (r, v) = (self.orbit_radius_m, self.orbit_speed_m_s);
        match self.profile {
            Profile::Orbit => {
                let a = -std::f64::consts::FRAC_PI_2 + v / r * t_s;
                [-v * a.sin(), v * a.cos(), 0.0]
            }
            Profile::Pass => [v, 0.0, 0.0],
            Profile::Paper | Profile::Flight => [0.0; 3],
        }
    }

    fn sinusoid_motion(&self) -> BaseMotion {
        BaseMotion {
            lateral_m_s2: Signal::ZERO,
            axes: std::array::from_fn(|i| {
                let wave = Signal::Sinusoid {
                    amplitude: self.base_amplitude_rad_s[i],
                    frequency_hz: self.base_frequency_hz[i],
                    phase_rad: self.base_phase_rad[i],
                    offset: self.base_offset_rad_s[i],
                };
                let mut parts = vec![wave];
                if self.vibration_rad_s[i] != 0.0 && self.vibration_hz[i] != 0.0 {
                    parts.push(Signal::sine(self.vibration_rad_s[i], self.vibration_hz[i]));
                }
                if self.base_step_time_s >= 0.0 && self.base_step_rad_s[i] != 0.0 {
                    parts.push(Signal::Steps {
                        times_s: vec![self.base_step_time_s],
                        values: vec![self.base_step_rad_s[i]],
                    });
                }
                if i == 2 && self.yaw_turn_rate_rad_s != 0.0 && self.yaw_turn_duration_s > 0.0 {
                    let (t0, t1) = (self.yaw_turn_start_s, self.yaw_turn_start_s + self.yaw_turn_duration_s);
                    let rise = self.yaw_turn_rise_s.min(0.5 * self.yaw_turn_duration_s);
                    parts.push(if rise > 0.0 {
                        Signal::Pulse {
                            start_s: t0,
                            rise_s: rise,
                            hold_s: self.yaw_turn_duration_s - 2.0 * rise,
                            value: self.yaw_turn_rate_rad_s,
                        }
                    } else {
                        Signal::Steps { times_s: vec![t0, t1], values: vec![self.yaw_turn_rate_rad_s, 0.0] }
                    });
                }
                if parts.len() == 1 { parts.remove(0) } else { Signal::Sum(parts) }
            }),
        }
    }

    /// Whether the vehicle accelerates (the flight profile's turn).
    #[must_use]
    pub fn accelerates(&self) -> bool {
        (self.profile == Profile::Flight && self.flight_scale > 0.0)
            || (self.profile == Profile::Orbit && self.orbit_speed_m_s > 0.0)
    }

    /// The command profile (payload x, y, z), if any.
    #[must_use]
    pub fn command(&self) -> Option<[Signal; 3]> {
        self.command_axis.map(|axis| {
            let mut c = [Signal::ZERO, Signal::ZERO, Signal::ZERO];
            c[axis.payload_index()] = Signal::sine(self.command_amplitude_rad_s, self.command_frequency_hz);
            c
        })
    }
}

/// The flight profile's rocking alone at `scale` (roll, pitch rates).
fn flight_rocking(scale: f64) -> [Signal; 2] {
    let deg = 1.0_f64.to_radians();
    let rocking = |sweep_s: f64, phase_rad: f64| Signal::Sweep {
        angle_start: 10.0 * deg * scale,
        angle_end: 2.0 * deg * scale,
        f_start_hz: 0.5,
        f_end_hz: 3.0,
        sweep_s,
        phase_rad,
    };
    [rocking(20.0, 0.0), rocking(27.0, std::f64::consts::FRAC_PI_2)]
}

/// The flight profile at `scale` (see [`Scenario::base_motion`]).
fn flight_motion(scale: f64) -> BaseMotion {
    let deg = 1.0_f64.to_radians();
    let rocking = |sweep_s: f64, phase_rad: f64| Signal::Sweep {
        angle_start: 10.0 * deg * scale,
        angle_end: 2.0 * deg * scale,
        f_start_hz: 0.5,
        f_end_hz: 3.0,
        sweep_s,
        phase_rad,
    };
    let yaw_turn =
        |start_s: f64, dps: f64| Signal::Pulse { start_s, rise_s: 0.5, hold_s: 2.0, value: dps * deg * scale };
    let (t0, hold, g) = FLIGHT_TURN;
    let a = g * GRAVITY_M_S2 * scale;
    let bank = -(a / GRAVITY_M_S2).atan();
    // 14 m/s through the turn: the yaw rate is a / v.
    let r = a / 14.0;
    // The body rates of the banked vehicle turning at r about the vertical.
    // Only once banked: the ratio of the body rates, and with the speed
    // the lateral acceleration, then match the bank at every instant.
    let turn = |value: f64| Signal::Pulse { start_s: t0, rise_s: 1.0, hold_s: hold - 2.0, value };
    // Roll in over the second before the turn, out over the second after it
    // (a raised-cosine pulse of rise 0.5 s and no hold turns by value·0.5 s).
    let roll = |start_s: f64, angle: f64| Signal::Pulse { start_s, rise_s: 0.5, hold_s: 0.0, value: angle / 0.5 };
    BaseMotion {
        axes: [
            Signal::Sum(vec![rocking(20.0, 0.0), roll(t0 - 1.0, bank), roll(t0 + hold, -bank)]),
            Signal::Sum(vec![rocking(27.0, std::f64::consts::FRAC_PI_2), turn(r * bank.sin())]),
            Signal::Sum(vec![yaw_turn(4.0, 60.0), yaw_turn(12.0, -60.0), turn(r * bank.cos())]),
        ],
        lateral_m_s2: turn(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Plant, PlantParams, Simulator};
    use nalgebra::Vector3;

    /// The flight profile without its rocking.
    fn turns_only() -> BaseMotion {
        let mut m = flight_motion(1.0);
        for axis in &mut m.axes {
            if let Signal::Sum(parts) = axis {
                parts.retain(|p| !matches!(p, Signal::Sweep { .. }));
            }
        }
        m
    }

    #[test]
    fn the_coordinated_turn_is_banked_so_the_specific_force_stays_on_the_vehicle_z_axis() {
        let plant = Plant::new(PlantParams::default()).unwrap();
        let mut sim = Simulator::new(plant, turns_only(), 1e-3, 2).unwrap();
        let mut heading_at = Vec::new();
        while sim.time_s() < 40.0 {
            sim.advance([0.0; 3]).unwrap();
            let s = sim.sample();
            if (s.t_s - 30.0).abs() < 5e-4 || (s.t_s - 35.0).abs() < 5e-4 {
                let x = s.base_attitude * Vector3::x();
                heading_at.push(x.y.atan2(x.x));
                let a = Vector3::from(s.base_acceleration_m_s2);
                let f = Vector3::from(crate::sensors::specific_force(&s.base_attitude, s.base_acceleration_m_s2));
                // 0.3 g to the left, 1.044 g along the vehicle's z, nothing sideways.
                assert!((a.norm() / GRAVITY_M_S2 - 0.3).abs() < 1e-9, "{a:?}");
                assert!(f.x.abs() < 1e-3 && f.y.abs() < 1e-3, "specific force in the vehicle {f:?}");
                assert!((f.z / GRAVITY_M_S2 - 1.09_f64.sqrt()).abs() < 1e-3, "{f:?}");
                let (roll, _, _) = s.base_attitude.euler_angles();
                assert!((roll.to_degrees() + 16.7).abs() < 0.1, "banked left: {}", roll.to_degrees());
            }
        }
        // 12 °/s through the turn.
        let turned = (heading_at[1] - heading_at[0]).to_degrees();
        assert!((turned - 60.0).abs() < 0.5, "{turned} deg in 5 s");
    }

    #[test]
    fn flight_is_refused_on_unbalanced_frames_and_scales_to_nothing() {
        use crate::runtime::SimNodeParams;
        use gimbal_core::params::{ParamSet, ParamValue, Parameters};
        let mut set = ParamSet::new();
        set.insert("scenario", ParamValue::String("flight".into()));
        set.insert("plant.mass_kg", ParamValue::DoubleArray(vec![0.0, 0.0, 0.5]));
        set.insert("plant.cg_offset_m", ParamValue::DoubleArray(vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0]));
        let e = SimNodeParams::default().with(&set).unwrap_err().to_string();
        assert!(e.contains("scenario") && e.contains("unbalanced"), "{e}");
        set.insert("flight.scale", ParamValue::Double(0.0));
        let p = SimNodeParams::default().with(&set).unwrap();
        assert_eq!(p.scenario.base_motion(), Scenario::default().base_motion());
        let mut set = ParamSet::new();
        set.insert("scenario", ParamValue::String("spiral".into()));
        let e = SimNodeParams::default().with(&set).unwrap_err().to_string();
        assert!(e.contains("spiral") && e.contains("orbit") && e.contains("paper") && e.contains("flight"), "{e}");
    }
}
