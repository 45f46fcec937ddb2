//! All `gimbal_controller` parameters: the runtime's
//! ([`ControllerParams`]) and what only the node uses (QoS, `/tf`, the
//! control thread's real-time settings, lifecycle, the debug-topic rate).

use gimbal_core::params::{ParamError, Rule};
use gimbal_runtime::ControllerParams;

use super::vehicle_input::VehicleSource;
use crate::qos::{Reliability, TopicQos};

/// All `gimbal_controller` parameters, one table (`ros2 param list` shows
/// them side by side).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerNodeParams {
    /// What the controller runtime uses.
    pub runtime: ControllerParams,
    /// Rate of `~/sliding_surface`, `~/sigma` and `~/attitude`, Hz.
    pub debug_rate_hz: f64,
    /// A managed (lifecycle) node: starts unconfigured with the effort off;
    /// effort only in `active`. Start-up only.
    pub lifecycle: bool,
    /// Publish the gimbal's frames on `/tf` at `debug_rate_hz`. Start-up only.
    pub tf_publish: bool,
    /// Frame names: reference, base, azimuth, roll, pitch, camera
    /// (`urdf/gimbal.urdf`'s links). Start-up only.
    pub tf_frames: [String; 6],
    /// The camera's origin in the pitch frame, m. Start-up only.
    pub tf_camera_offset_m: [f64; 3],
    /// `SCHED_FIFO` priority of the control thread, 0 = normal scheduling.
    /// Needs CAP_SYS_NICE or an rtprio limit; refused → a warning and normal
    /// scheduling. Start-up only.
    pub fifo_priority: i64,
    /// Lock the process's memory (`mlockall`) so the loop never
    /// page-faults; refused → a warning. Start-up only.
    pub lock_memory: bool,
    /// With `lock_memory`: MiB of malloc heap pre-faulted at start-up (one
    /// arena, never trimmed), so the resident size stays flat under load;
    /// 0 = none (see `gimbal_runtime::realtime::prefault_heap`). Start-up only.
    pub prefault_heap_mib: i64,
    /// Reliability of `imu` and `joint_states`. Start-up only.
    pub sensor_reliability: Reliability,
    /// History depth of `imu` and `joint_states`. Start-up only.
    pub sensor_depth: i64,
    /// Reliability of the setpoints and of everything published. Start-up only.
    pub command_reliability: Reliability,
    /// History depth of the setpoints and of everything published. Start-up only.
    pub command_depth: i64,
    /// The topic of the vehicle's attitude (`vehicle/imu` or
    /// `vehicle/odometry`). Start-up only.
    pub vehicle_source: VehicleSource,
}

gimbal_core::param_table! {
    ControllerNodeParams {
        runtime => table,
        fifo_priority = 0 => (
            "realtime.fifo_priority", "", Rule::Int(0, 99),
            "SCHED_FIFO priority of the control thread, 0: normal scheduling", read_only
        ),
        lock_memory = false => ("realtime.lock_memory", "", Rule::None, "mlockall the process memory", read_only),
        prefault_heap_mib = 32 => (
            "realtime.prefault_heap_mib", "MiB", Rule::Int(0, 4096),
            "with lock_memory: malloc heap pre-faulted at start-up (one arena, never trimmed), 0: none", read_only
        ),
        debug_rate_hz = 50.0 => ("debug_rate_hz", "Hz", Rule::Positive, "rate of ~/sliding_surface, ~/sigma and ~/attitude"),
        lifecycle = false => (
            "lifecycle", "", Rule::None,
            "a managed node (~/change_state ...): effort only in the active state", read_only
        ),
        tf_publish = true => ("tf.publish", "", Rule::None, "publish the gimbal's frames on /tf", read_only),
        tf_frames = ["gimbal_reference", "base_link", "azimuth_link", "roll_link", "pitch_link", "camera_link"]
            .map(String::from) => (
            "tf.frames", "", Rule::Names,
            "/tf frame names: reference, base, azimuth, roll, pitch, camera", read_only
        ),
        tf_camera_offset_m = [0.0; 3] => (
            "tf.camera_offset_m", "m", Rule::Within(-10.0, 10.0),
            "the camera's origin in the pitch frame (x, y, z)", read_only
        ),
        sensor_reliability = Reliability::BestEffort => (
            "qos.sensor.reliability", "", Rule::None, "imu, joint_states: best_effort | reliable", read_only
        ),
        sensor_depth = 5 => ("qos.sensor.depth", "", Rule::Int(1, 10_000), "imu, joint_states: history depth", read_only),
        command_reliability = Reliability::Reliable => (
            "qos.command.reliability", "", Rule::None,
            "setpoints and published topics: best_effort | reliable", read_only
        ),
        command_depth = 10 => (
            "qos.command.depth", "", Rule::Int(1, 10_000),
            "setpoints and published topics: history depth", read_only
        ),
        vehicle_source = VehicleSource::Imu => (
            "vehicle.source", "", Rule::None,
            "the vehicle's attitude from: imu (vehicle/imu) | odometry (vehicle/odometry, ENU/FLU frames)", read_only
        ),
    }
    check = ControllerNodeParams::check_rules;
}

impl ControllerNodeParams {
    /// The node's parameters around the given runtime parameters, every
    /// node-only parameter at its default.
    #[must_use]
    pub fn around(runtime: ControllerParams) -> Self {
        Self { runtime, ..Self::default() }
    }

    /// QoS of `imu` and `joint_states`.
    #[must_use]
    pub fn sensor_qos(&self) -> TopicQos {
        TopicQos { reliability: self.sensor_reliability, depth: self.sensor_depth }
    }

    /// QoS of the setpoints and of everything published.
    #[must_use]
    pub fn command_qos(&self) -> TopicQos {
        TopicQos { reliability: self.command_reliability, depth: self.command_depth }
    }

    fn check_rules(&self) -> Result<(), ParamError> {
        gimbal_core::params::Table::check(&self.runtime)
    }
}
