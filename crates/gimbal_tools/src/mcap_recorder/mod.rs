//! Recording topics to an MCAP file the way `ros2 bag record -s mcap`
//! (rosbag2's MCAP storage plugin) writes it, so Foxglove, PlotJuggler,
//! `ros2 bag info/play`, the `mcap` CLI, `mcap_ros2` and `rosbags` read it
//! with no custom interfaces built.
//!
//! What a file holds (and what rosbag2 does the same way):
//! - header profile `ros2`, no chunk compression (rosbag2's default);
//! - one schema per message type: name `pkg/msg/Name`, encoding `ros2msg`,
//!   data = the full `.msg` text with its dependencies, assembled exactly as
//!   rosbag2's `LocalMessageDefinitionSource` does (see [`message_definition`]);
//! - one channel per topic: message encoding `cdr`, metadata
//!   `offered_qos_profiles` (rosbag2's YAML, or empty when unknown) and
//!   `topic_type_hash` (the REP-2011 `RIHS01_…` hash, see [`type_hash`]);
//! - messages: the CDR little-endian payload with its 4-byte encapsulation
//!   header `[0x00, 0x01, 0x00, 0x00]`, serialized by RustDDS's CDR serializer,
//!   byte for byte what our nodes put on the wire; `log_time` = receive time,
//!   `publish_time` = send time (ns);
//! - at [`Recorder::finish`], a `rosbag2` metadata record whose
//!   `serialized_metadata` is the bag metadata (version 9) that rosbag2 writes
//!   there and into `metadata.yaml` ([`RecordSummary::metadata_yaml`]).
//!
//! The message definitions are embedded ([`defs`]): the standard ones copied
//! from ROS 2 Kilted's `share/<pkg>/msg/*.msg` (identical in Jazzy for these
//! types), ours from `msg/ControllerState.msg`.
//!
//! One concept per file: the [`Recorder`] and its summary (`recorder`), the
//! embedded `.msg` texts ([`defs`]), the `.msg` walker that assembles full
//! definitions and dependency closures (`definition`), and the REP-2011 type
//! hash (`type_hash`).

use std::path::PathBuf;

mod definition;
pub mod defs;
mod recorder;
mod type_hash;

pub use definition::{definition_text, dependency_closure, message_definition};
pub use defs::DEFINITIONS;
pub use recorder::{OfferedQos, RecordSummary, Recorder};
pub use type_hash::type_hash;

/// CDR encapsulation header for little-endian plain CDR (`CDR_LE`), which
/// rosbag2 stores in front of every payload.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// MCAP profile of ROS 2 bags.
pub const PROFILE: &str = "ros2";
/// Channel message encoding.
pub const MESSAGE_ENCODING: &str = "cdr";
/// Schema encoding of `.msg` definitions.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Version of the rosbag2 bag metadata written (Jazzy and Kilted write 9).
pub const BAG_METADATA_VERSION: u32 = 9;

/// Why recording failed. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Creating, writing or flushing the file failed.
    #[error("recording {path}: {source}")]
    Io {
        /// The MCAP file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("recording {path}: MCAP: {source}")]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
    /// No embedded `.msg` definition for this type (add it to [`defs`]).
    #[error("recording {path}: no message definition for {ros_type} (topic {topic})")]
    UnknownType {
        /// The MCAP file.
        path: PathBuf,
        /// The topic being registered.
        topic: String,
        /// `pkg/msg/Name`.
        ros_type: String,
    },
    /// A topic was first recorded with one type and now with another.
    #[error("recording {path}: topic {topic} is recorded as {recorded}, not {requested}")]
    TopicType {
        /// The MCAP file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The type it was registered with.
        recorded: String,
        /// The type of the rejected message.
        requested: String,
    },
    /// Topic names are recorded fully qualified (`/ns/name`), as rosbag2 does.
    #[error("recording {path}: topic name {topic:?} must be absolute (start with '/')")]
    TopicName {
        /// The MCAP file.
        path: PathBuf,
        /// The rejected name.
        topic: String,
    },
    /// MCAP timestamps are unsigned nanoseconds.
    #[error("recording {path}: negative timestamp {time_ns} ns on {topic}")]
    NegativeTime {
        /// The MCAP file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The rejected time.
        time_ns: i64,
    },
    /// The CDR serializer rejected the message.
    #[error("recording {path}: CDR serialization of a {ros_type} on {topic}: {reason}")]
    Serialize {
        /// The MCAP file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// `pkg/msg/Name`.
        ros_type: String,
        /// The serializer's message.
        reason: String,
    },
}

#[cfg(test)]
mod tests;
