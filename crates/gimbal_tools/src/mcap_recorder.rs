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

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use rustdds::no_key::SerializerAdapter;

use gimbal_ros::msgs::RosMessage;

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

/// A publisher's QoS as rosbag2 records it in `offered_qos_profiles` (so
/// `ros2 bag play` offers the same). Deadline, lifespan and liveliness lease
/// are recorded as infinite, liveliness as automatic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OfferedQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
    /// Keep-last depth; `None` = keep all.
    pub keep_last: Option<u32>,
}

impl OfferedQos {
    /// rclcpp's default publisher QoS: reliable, volatile, keep last 10.
    pub const DEFAULT: OfferedQos = OfferedQos { reliable: true, transient_local: false, keep_last: Some(10) };
    /// `SensorDataQoS`: best effort, volatile, keep last 5.
    pub const SENSOR_DATA: OfferedQos = OfferedQos { reliable: false, transient_local: false, keep_last: Some(5) };

    /// One profile as rosbag2 (metadata version 9) serializes it, as a YAML
    /// block mapping with every line prefixed by `indent`, the first by
    /// `indent` + `"- "` (a sequence entry).
    fn yaml_entry(&self, indent: &str) -> String {
        const INF: &str = "sec: 9223372036\n{i}    nsec: 854775807";
        let inf = INF.replace("{i}", indent);
        let (history, depth) = match self.keep_last {
            Some(d) => ("keep_last", d),
            None => ("keep_all", 0),
        };
        let reliability = if self.reliable { "reliable" } else { "best_effort" };
        let durability = if self.transient_local { "transient_local" } else { "volatile" };
        format!(
            "{indent}- history: {history}\n\
             {indent}  depth: {depth}\n\
             {indent}  reliability: {reliability}\n\
             {indent}  durability: {durability}\n\
             {indent}  deadline:\n{indent}    {inf}\n\
             {indent}  lifespan:\n{indent}    {inf}\n\
             {indent}  liveliness: automatic\n\
             {indent}  liveliness_lease_duration:\n{indent}    {inf}\n\
             {indent}  avoid_ros_namespace_conventions: false\n"
        )
    }
}

/// Messages recorded, per topic, returned by [`Recorder::finish`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RecordSummary {
    /// The MCAP file.
    pub path: PathBuf,
    /// Messages per topic (every registered topic, possibly 0).
    pub messages: BTreeMap<String, u64>,
    /// Type per topic, `pkg/msg/Name`.
    pub types: BTreeMap<String, String>,
    /// All messages.
    pub total: u64,
    /// Earliest and latest log time, ns (`None` without messages).
    pub time_range_ns: Option<(u64, u64)>,
    /// The bag metadata (rosbag2 `BagMetadata`, version 9) as YAML, without
    /// the `rosbag2_bagfile_information` key: what the file's `rosbag2`
    /// metadata record holds.
    pub serialized_metadata: String,
}

impl RecordSummary {
    /// Messages recorded on `topic` (0 if never seen).
    pub fn count(&self, topic: &str) -> u64 {
        self.messages.get(topic).copied().unwrap_or(0)
    }

    /// The `metadata.yaml` rosbag2 would write next to the file: put the
    /// `.mcap` and this into one directory and it is a rosbag2 bag directory
    /// (`ros2 bag info DIR`, `rosbags` `AnyReader([DIR])`).
    pub fn metadata_yaml(&self) -> String {
        let mut out = String::from("rosbag2_bagfile_information:\n");
        for line in self.serialized_metadata.lines() {
            out.push_str("  ");
            out.push_str(line);
            out.push('\n');
        }
        out
    }
}

struct TopicEntry {
    channel_id: u16,
    ros_type: String,
    type_hash: String,
    qos: Option<OfferedQos>,
    count: u64,
}

/// Writes one MCAP file as `ros2 bag record -s mcap` does; see the module docs.
///
/// Not thread safe by itself (`&mut self`): record from one task, or behind a
/// `Mutex`. Dropping it without [`finish`](Self::finish) still closes the
/// file validly (summary and footer), but without the `rosbag2` metadata
/// record and without reporting errors.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<String, u16>,
    topics: BTreeMap<String, TopicEntry>,
    buf: Vec<u8>,
    time_range_ns: Option<(u64, u64)>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").field("path", &self.path).field("topics", &self.topics.len()).finish_non_exhaustive()
    }
}

impl Recorder {
    /// Creates (truncates) the MCAP file at `path`. The parent directory must
    /// exist.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io { path: path.to_path_buf(), source })?;
        let options = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("gimbal_fsmc/", env!("CARGO_PKG_VERSION"), " (", "mcap-rust", ")"))
            .compression(None);
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|source| RecordError::Mcap { path: path.to_path_buf(), source })?;
        Ok(Recorder {
            path: path.to_path_buf(),
            writer,
            schemas: HashMap::new(),
            topics: BTreeMap::new(),
            buf: Vec::with_capacity(1024),
            time_range_ns: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Registers `topic` with type `T` and the publisher QoS `qos` (recorded
    /// in `offered_qos_profiles`) before its first message; without this,
    /// [`write`](Self::write) registers a topic on its first message with an
    /// empty `offered_qos_profiles`. Registering an already registered topic
    /// with the same type does nothing (its QoS stays as first recorded).
    pub fn add_topic<T: RosMessage>(&mut self, topic: &str, qos: Option<OfferedQos>) -> Result<(), RecordError> {
        self.channel_for::<T>(topic, qos).map(|_| ())
    }

    /// Records `msg` on `topic` (absolute name) with receive time
    /// `log_time_ns` and send time `publish_time_ns` (ns since the epoch of
    /// the recording's clock, e.g. simulated time). The first message of a
    /// topic registers its channel (and the type's schema, once per type).
    pub fn write<T: RosMessage + serde::Serialize>(
        &mut self,
        topic: &str,
        log_time_ns: i64,
        publish_time_ns: i64,
        msg: &T,
    ) -> Result<(), RecordError> {
        let channel_id = self.channel_for::<T>(topic, None)?;
        let log_time = self.time(topic, log_time_ns)?;
        let publish_time = self.time(topic, publish_time_ns)?;
        let payload = <rustdds::CDRSerializerAdapter<T> as SerializerAdapter<T>>::to_bytes(msg).map_err(|e| {
            RecordError::Serialize {
                path: self.path.clone(),
                topic: topic.to_string(),
                ros_type: T::ros_type_string(),
                reason: e.to_string(),
            }
        })?;
        self.buf.clear();
        self.buf.extend_from_slice(&CDR_LE_HEADER);
        self.buf.extend_from_slice(&payload);
        let entry = self.topics.get_mut(topic).ok_or_else(|| RecordError::Io {
            path: self.path.clone(),
            source: std::io::Error::other(format!("topic {topic} lost its channel")),
        })?;
        entry.count += 1;
        // Per-channel sequence number, 1-based like DDS's.
        let header = MessageHeader { channel_id, sequence: entry.count as u32, log_time, publish_time };
        self.writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| RecordError::Mcap { path: self.path.clone(), source })?;
        self.time_range_ns = Some(match self.time_range_ns {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
        Ok(())
    }

    /// Writes the `rosbag2` metadata record, the summary section and the
    /// footer, flushes and closes the file.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        let mut summary = RecordSummary {
            path: self.path.clone(),
            messages: self.topics.iter().map(|(t, e)| (t.clone(), e.count)).collect(),
            types: self.topics.iter().map(|(t, e)| (t.clone(), e.ros_type.clone())).collect(),
            total: self.topics.values().map(|e| e.count).sum(),
            time_range_ns: self.time_range_ns,
            serialized_metadata: String::new(),
        };
        summary.serialized_metadata = self.bag_metadata(&summary);
        let metadata = Metadata {
            name: "rosbag2".to_string(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), summary.serialized_metadata.clone())]),
        };
        let path = self.path.clone();
        let mcap_err = |source| RecordError::Mcap { path: path.clone(), source };
        self.writer.write_metadata(&metadata).map_err(mcap_err)?;
        self.writer.finish().map_err(mcap_err)?;
        let buffered = self.writer.into_inner();
        let file = buffered.into_inner().map_err(|e| RecordError::Io { path: path.clone(), source: e.into_error() })?;
        file.sync_all().map_err(|source| RecordError::Io { path: path.clone(), source })?;
        Ok(summary)
    }

    fn time(&self, topic: &str, time_ns: i64) -> Result<u64, RecordError> {
        u64::try_from(time_ns).map_err(|_| RecordError::NegativeTime {
            path: self.path.clone(),
            topic: topic.to_string(),
            time_ns,
        })
    }

    fn channel_for<T: RosMessage>(&mut self, topic: &str, qos: Option<OfferedQos>) -> Result<u16, RecordError> {
        let ros_type = T::ros_type_string();
        if let Some(entry) = self.topics.get(topic) {
            if entry.ros_type != ros_type {
                return Err(RecordError::TopicType {
                    path: self.path.clone(),
                    topic: topic.to_string(),
                    recorded: entry.ros_type.clone(),
                    requested: ros_type,
                });
            }
            return Ok(entry.channel_id);
        }
        if !topic.starts_with('/') || topic.len() < 2 {
            return Err(RecordError::TopicName { path: self.path.clone(), topic: topic.to_string() });
        }
        let unknown = || RecordError::UnknownType {
            path: self.path.clone(),
            topic: topic.to_string(),
            ros_type: ros_type.clone(),
        };
        let definition = message_definition(&ros_type).ok_or_else(unknown)?;
        let type_hash = type_hash(&ros_type).ok_or_else(unknown)?;
        let schema_id = match self.schemas.get(&ros_type) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(&ros_type, SCHEMA_ENCODING, definition.as_bytes())
                    .map_err(|source| RecordError::Mcap { path: self.path.clone(), source })?;
                self.schemas.insert(ros_type.clone(), id);
                id
            }
        };
        let qos_yaml = qos.map(|q| q.yaml_entry("")).unwrap_or_default();
        let metadata = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos_yaml),
            ("topic_type_hash".to_string(), type_hash.clone()),
        ]);
        let channel_id = self
            .writer
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata)
            .map_err(|source| RecordError::Mcap { path: self.path.clone(), source })?;
        self.topics.insert(topic.to_string(), TopicEntry { channel_id, ros_type, type_hash, qos, count: 0 });
        Ok(channel_id)
    }

    /// rosbag2's `BagMetadata` (version 9) as YAML, in the layout of
    /// `metadata.yaml` below its top key.
    fn bag_metadata(&self, summary: &RecordSummary) -> String {
        let (start, end) = summary.time_range_ns.unwrap_or((0, 0));
        let duration = end - start;
        let file_name = self.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        // rosbag2 records $ROS_DISTRO; without it, the distribution ros2-client was built for.
        let distro = std::env::var("ROS_DISTRO")
            .ok()
            .filter(|d| !d.is_empty())
            .unwrap_or_else(|| ros2_client::COMPILED_ROS_DISTRO.as_str().to_string());
        let mut y = String::new();
        let _ = writeln!(y, "version: {BAG_METADATA_VERSION}");
        let _ = writeln!(y, "storage_identifier: mcap");
        let _ = writeln!(y, "duration:\n  nanoseconds: {duration}");
        let _ = writeln!(y, "starting_time:\n  nanoseconds_since_epoch: {start}");
        let _ = writeln!(y, "message_count: {}", summary.total);
        if self.topics.is_empty() {
            let _ = writeln!(y, "topics_with_message_count: []");
        } else {
            let _ = writeln!(y, "topics_with_message_count:");
        }
        for (name, e) in &self.topics {
            let _ = writeln!(y, "  - topic_metadata:");
            let _ = writeln!(y, "      name: {}", yaml_str(name));
            let _ = writeln!(y, "      type: {}", yaml_str(&e.ros_type));
            let _ = writeln!(y, "      serialization_format: {MESSAGE_ENCODING}");
            match e.qos {
                Some(q) => {
                    let _ = write!(y, "      offered_qos_profiles:\n{}", q.yaml_entry("        "));
                }
                None => {
                    let _ = writeln!(y, "      offered_qos_profiles: []");
                }
            }
            let _ = writeln!(y, "      type_description_hash: {}", yaml_str(&e.type_hash));
            let _ = writeln!(y, "    message_count: {}", e.count);
        }
        let _ = writeln!(y, "compression_format: \"\"");
        let _ = writeln!(y, "compression_mode: \"\"");
        let _ = writeln!(y, "relative_file_paths:\n  - {}", yaml_str(&file_name));
        let _ = writeln!(y, "files:\n  - path: {}", yaml_str(&file_name));
        let _ = writeln!(y, "    starting_time:\n      nanoseconds_since_epoch: {start}");
        let _ = writeln!(y, "    duration:\n      nanoseconds: {duration}");
        let _ = writeln!(y, "    message_count: {}", summary.total);
        let _ = writeln!(y, "custom_data: ~");
        let _ = writeln!(y, "ros_distro: {}", yaml_str(&distro));
        y
    }
}

/// A YAML scalar: plain when unambiguous (ROS names, types, hashes), else
/// JSON-quoted (a valid YAML double-quoted scalar).
fn yaml_str(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '_' | '.' | '-'))
        && s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '/' || c == '_')
        && !matches!(s, "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "True" | "False" | "Null");
    if plain { s.to_string() } else { serde_json::Value::String(s.to_string()).to_string() }
}

// ---------------------------------------------------------------------------
// Message definitions

/// The `.msg` definitions of every type our nodes publish, verbatim (comments
/// included: rosbag2 stores the files as they are).
pub mod defs {
    /// `gimbal_fsmc/msg/ControllerState.msg` (ours).
    pub const GIMBAL_FSMC_CONTROLLER_STATE: &str = include_str!("../../../msg/ControllerState.msg");

    /// `builtin_interfaces/msg/Time.msg`.
    pub const BUILTIN_INTERFACES_TIME: &str = r#"# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9).
uint32 nanosec
"#;

    /// `std_msgs/msg/Header.msg`.
    pub const STD_MSGS_HEADER: &str = r#"# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"#;

    /// `std_msgs/msg/MultiArrayDimension.msg`.
    pub const STD_MSGS_MULTI_ARRAY_DIMENSION: &str = r#"# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

string label   # label of given dimension
uint32 size    # size of given dimension (in type units)
uint32 stride  # stride of given dimension
"#;

    /// `std_msgs/msg/MultiArrayLayout.msg`.
    pub const STD_MSGS_MULTI_ARRAY_LAYOUT: &str = r#"# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# The multiarray declares a generic multi-dimensional array of a
# particular data type.  Dimensions are ordered from outer most
# to inner most.
#
# Accessors should ALWAYS be written in terms of dimension stride
# and specified outer-most dimension first.
#
# multiarray(i,j,k) = data[data_offset + dim_stride[1]*i + dim_stride[2]*j + k]
#
# A standard, 3-channel 640x480 image with interleaved color channels
# would be specified as:
#
# dim[0].label  = "height"
# dim[0].size   = 480
# dim[0].stride = 3*640*480 = 921600  (note dim[0] stride is just size of image)
# dim[1].label  = "width"
# dim[1].size   = 640
# dim[1].stride = 3*640 = 1920
# dim[2].label  = "channel"
# dim[2].size   = 3
# dim[2].stride = 3
#
# multiarray(i,j,k) refers to the ith row, jth column, and kth channel.

MultiArrayDimension[] dim # Array of dimension properties
uint32 data_offset        # padding bytes at front of data
"#;

    /// `std_msgs/msg/Float64MultiArray.msg`.
    pub const STD_MSGS_FLOAT64_MULTI_ARRAY: &str = r#"# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# Please look at the MultiArrayLayout message definition for
# documentation on all multiarrays.

MultiArrayLayout  layout        # specification of data layout
float64[]         data          # array of data
"#;

    /// `geometry_msgs/msg/Vector3.msg`.
    pub const GEOMETRY_MSGS_VECTOR3: &str = r#"# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
"#;

    /// `geometry_msgs/msg/Quaternion.msg`.
    pub const GEOMETRY_MSGS_QUATERNION: &str = r#"# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1
"#;

    /// `geometry_msgs/msg/Vector3Stamped.msg`.
    pub const GEOMETRY_MSGS_VECTOR3_STAMPED: &str = r#"# This represents a Vector3 with reference coordinate frame and timestamp

# Note that this follows vector semantics with it always anchored at the origin,
# so the rotational elements of a transform are the only parts applied when transforming.

std_msgs/Header header
Vector3 vector
"#;

    /// `sensor_msgs/msg/Imu.msg`.
    pub const SENSOR_MSGS_IMU: &str = r#"# This is a message to hold data from an IMU (Inertial Measurement Unit)
#
# Accelerations should be in m/s^2 (not in g's), and rotational velocity should be in rad/sec
#
# If the covariance of the measurement is known, it should be filled in (if all you know is the
# variance of each measurement, e.g. from the datasheet, just put those along the diagonal)
# A covariance matrix of all zeros will be interpreted as "covariance unknown", and to use the
# data a covariance will have to be assumed or gotten from some other source
#
# If you have no estimate for one of the data elements (e.g. your IMU doesn't produce an
# orientation estimate), please set element 0 of the associated covariance matrix to -1
# If you are interpreting this message, please check for a value of -1 in the first element of each
# covariance matrix, and disregard the associated estimate.

std_msgs/Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance # Row major x, y z
"#;

    /// `sensor_msgs/msg/JointState.msg`.
    pub const SENSOR_MSGS_JOINT_STATE: &str = r#"# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
"#;

    /// `diagnostic_msgs/msg/KeyValue.msg`.
    pub const DIAGNOSTIC_MSGS_KEY_VALUE: &str = r#"# What to label this value when viewing.
string key
# A value to track over time.
string value
"#;

    /// `diagnostic_msgs/msg/DiagnosticStatus.msg`.
    pub const DIAGNOSTIC_MSGS_DIAGNOSTIC_STATUS: &str = r#"# This message holds the status of an individual component of the robot.

# Possible levels of operations.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

# Level of operation enumerated above.
byte level
# A description of the test/component reporting.
string name
# A description of the status.
string message
# A hardware unique string.
string hardware_id
# An array of values associated with the status.
KeyValue[] values

"#;

    /// `diagnostic_msgs/msg/DiagnosticArray.msg`.
    pub const DIAGNOSTIC_MSGS_DIAGNOSTIC_ARRAY: &str = r#"# This message is used to send diagnostic information about the state of the robot.
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
"#;

    /// `rosgraph_msgs/msg/Clock.msg`.
    pub const ROSGRAPH_MSGS_CLOCK: &str = r#"# This message communicates the current time.
#
# For more information, see https://design.ros2.org/articles/clock_and_time.html.
builtin_interfaces/Time clock
"#;
}

/// `(type as "pkg/Name", .msg text)` of every embedded definition.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", defs::BUILTIN_INTERFACES_TIME),
    ("std_msgs/Header", defs::STD_MSGS_HEADER),
    ("std_msgs/MultiArrayDimension", defs::STD_MSGS_MULTI_ARRAY_DIMENSION),
    ("std_msgs/MultiArrayLayout", defs::STD_MSGS_MULTI_ARRAY_LAYOUT),
    ("std_msgs/Float64MultiArray", defs::STD_MSGS_FLOAT64_MULTI_ARRAY),
    ("geometry_msgs/Vector3", defs::GEOMETRY_MSGS_VECTOR3),
    ("geometry_msgs/Quaternion", defs::GEOMETRY_MSGS_QUATERNION),
    ("geometry_msgs/Vector3Stamped", defs::GEOMETRY_MSGS_VECTOR3_STAMPED),
    ("sensor_msgs/Imu", defs::SENSOR_MSGS_IMU),
    ("sensor_msgs/JointState", defs::SENSOR_MSGS_JOINT_STATE),
    ("diagnostic_msgs/KeyValue", defs::DIAGNOSTIC_MSGS_KEY_VALUE),
    ("diagnostic_msgs/DiagnosticStatus", defs::DIAGNOSTIC_MSGS_DIAGNOSTIC_STATUS),
    ("diagnostic_msgs/DiagnosticArray", defs::DIAGNOSTIC_MSGS_DIAGNOSTIC_ARRAY),
    ("rosgraph_msgs/Clock", defs::ROSGRAPH_MSGS_CLOCK),
    ("gimbal_fsmc/ControllerState", defs::GIMBAL_FSMC_CONTROLLER_STATE),
];

/// `"pkg/msg/Name"` or `"pkg/Name"` → `("pkg", "Name")`.
fn split_type(ros_type: &str) -> Option<(&str, &str)> {
    let mut parts = ros_type.split('/');
    let (pkg, mid, name, rest) = (parts.next()?, parts.next()?, parts.next(), parts.next());
    match (name, rest) {
        (None, None) => Some((pkg, mid)),
        (Some(name), None) if mid == "msg" => Some((pkg, name)),
        _ => None,
    }
}

/// The embedded `.msg` text of one type (`"pkg/msg/Name"` or `"pkg/Name"`).
pub fn definition_text(ros_type: &str) -> Option<&'static str> {
    let (pkg, name) = split_type(ros_type)?;
    DEFINITIONS.iter().find(|(t, _)| split_type(t) == Some((pkg, name))).map(|(_, text)| *text)
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

/// One declaration line of a `.msg` (field or constant).
struct Decl<'a> {
    /// The type token, e.g. `float64[9]`, `string<=8`, `Vector3`.
    ty: &'a str,
    name: &'a str,
    constant: bool,
}

impl Decl<'_> {
    /// The type without array suffix and string bound: `float64`, `Vector3`.
    fn base(&self) -> &str {
        let end = self.ty.find(['[', '<']).unwrap_or(self.ty.len());
        &self.ty[..end]
    }
}

/// The declarations of a `.msg` text, comments and blank lines skipped.
fn decls(text: &str) -> impl Iterator<Item = Decl<'_>> {
    text.lines().filter_map(|line| {
        let line = line.split('#').next().unwrap_or("").trim();
        let mut it = line.split_whitespace();
        let ty = it.next()?;
        let name = it.next()?;
        let constant = name.contains('=') || it.next().is_some_and(|t| t.starts_with('='));
        let name = name.split('=').next().unwrap_or(name);
        Some(Decl { ty, name, constant })
    })
}

/// `Vector3` in package `geometry_msgs` → `geometry_msgs/Vector3`.
fn qualify(base: &str, pkg: &str) -> String {
    if base.contains('/') { base.to_string() } else { format!("{pkg}/{base}") }
}

/// The dependencies rosbag2 finds in a `.msg` (package-qualified `pkg/Name`,
/// sorted, primitives excluded), like its `parse_msg_dependencies`.
fn dependencies(text: &str, pkg: &str) -> BTreeSet<String> {
    decls(text)
        .map(|d| d.base().to_string())
        .filter(|b| !PRIMITIVES.contains(&b.as_str()))
        .map(|b| qualify(&b, pkg))
        .collect()
}

/// The complete definition of `ros_type` (`"pkg/msg/Name"` or `"pkg/Name"`)
/// in rosbag2's `ros2msg` encoding, exactly as rosbag2's
/// `LocalMessageDefinitionSource::get_full_text` assembles it: the type's
/// `.msg` text, then, depth first in sorted order, each dependency not yet
/// written as `"\n"` + 80 `'='` + `"\nMSG: pkg/Name\n"` + its `.msg` text.
/// `None` if a definition is not embedded.
pub fn message_definition(ros_type: &str) -> Option<String> {
    fn append(ty: &str, seen: &mut BTreeSet<String>, out: &mut String) -> Option<()> {
        let (pkg, _) = split_type(ty)?;
        let text = definition_text(ty)?;
        out.push_str(text);
        for dep in dependencies(text, pkg) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(&"=".repeat(80));
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, seen, out)?;
            }
        }
        Some(())
    }
    let mut out = String::new();
    append(ros_type, &mut BTreeSet::new(), &mut out)?;
    Some(out)
}

/// The package-qualified types `ros_type` depends on, directly or not
/// (`pkg/msg/Name`, sorted). `None` if a definition is not embedded.
pub fn dependency_closure(ros_type: &str) -> Option<BTreeSet<String>> {
    let mut found = BTreeSet::new();
    let mut queue = vec![ros_type.to_string()];
    while let Some(ty) = queue.pop() {
        let (pkg, _) = split_type(&ty)?;
        for dep in dependencies(definition_text(&ty)?, pkg) {
            let (p, n) = split_type(&dep)?;
            if found.insert(format!("{p}/msg/{n}")) {
                queue.push(dep);
            }
        }
    }
    Some(found)
}

// ---------------------------------------------------------------------------
// Type hash (REP-2011 RIHS01), as rosidl_generator_type_description computes it

/// `type_description_interfaces/msg/FieldType` id of a `.msg` type token, with
/// its capacity and string capacity.
fn field_type(ty: &str, pkg: &str) -> Option<(u8, u64, u64, String)> {
    let (elem, array) = match ty.find('[') {
        Some(i) => (&ty[..i], Some(ty[i + 1..].strip_suffix(']')?)),
        None => (ty, None),
    };
    let (base, string_capacity) = match elem.split_once("<=") {
        Some((b, n)) => (b, n.parse::<u64>().ok()?),
        None => (elem, 0),
    };
    let (mut id, nested) = match base {
        "int8" => (2, ""),
        "uint8" | "char" => (3, ""),
        "int16" => (4, ""),
        "uint16" => (5, ""),
        "int32" => (6, ""),
        "uint32" => (7, ""),
        "int64" => (8, ""),
        "uint64" => (9, ""),
        "float32" => (10, ""),
        "float64" => (11, ""),
        "bool" => (15, ""),
        "byte" => (16, ""),
        "string" if string_capacity == 0 => (17, ""),
        "wstring" if string_capacity == 0 => (18, ""),
        "string" => (21, ""),
        "wstring" => (22, ""),
        other => (1, other),
    };
    let nested = if nested.is_empty() {
        String::new()
    } else {
        let q = qualify(nested, pkg);
        let (p, n) = split_type(&q)?;
        format!("{p}/msg/{n}")
    };
    let capacity = match array {
        None => 0,
        Some("") => {
            id += 144;
            0
        }
        Some(b) if b.starts_with("<=") => {
            id += 96;
            b[2..].parse().ok()?
        }
        Some(n) => {
            id += 48;
            n.parse().ok()?
        }
    };
    Some((id, capacity, string_capacity, nested))
}

/// `{"type_name": …, "fields": [...]}` of one type, default values left out
/// (the hash ignores them); also returns the nested type names.
fn individual_description(ros_type: &str) -> Option<(String, Vec<String>)> {
    let (pkg, name) = split_type(ros_type)?;
    let text = definition_text(ros_type)?;
    let mut fields = Vec::new();
    let mut nested = Vec::new();
    for d in decls(text).filter(|d| !d.constant) {
        let (id, capacity, string_capacity, nested_name) = field_type(d.ty, pkg)?;
        fields.push(format!(
            "{{\"name\": {}, \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \"string_capacity\": \
             {string_capacity}, \"nested_type_name\": {}}}}}",
            serde_json::Value::String(d.name.to_string()),
            serde_json::Value::String(nested_name.clone())
        ));
        if !nested_name.is_empty() {
            nested.push(nested_name);
        }
    }
    let json = format!("{{\"type_name\": \"{pkg}/msg/{name}\", \"fields\": [{}]}}", fields.join(", "));
    Some((json, nested))
}

/// The REP-2011 type hash `RIHS01_<sha256 hex>` of `ros_type`, computed from
/// the embedded definitions as `rosidl_generator_type_description` does (the
/// value rosbag2 records as `topic_type_hash` and Kilted/Jazzy nodes announce
/// in discovery). `None` if a definition is not embedded.
pub fn type_hash(ros_type: &str) -> Option<String> {
    let (top, _) = individual_description(ros_type)?;
    let mut referenced = Vec::new();
    for dep in dependency_closure(ros_type)? {
        referenced.push(individual_description(&dep)?.0);
    }
    let json =
        format!("{{\"type_description\": {top}, \"referenced_type_descriptions\": [{}]}}", referenced.join(", "));
    Some(format!("RIHS01_{}", sha256_hex(json.as_bytes())))
}

/// SHA-256 (FIPS 180-4) as lowercase hex.
fn sha256_hex(data: &[u8]) -> String {
    const K: [u32; 64] = [
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5, 0xd807aa98,
        0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786,
        0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8,
        0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13,
        0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819,
        0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a,
        0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2,
    ];
    let mut h: [u32; 8] =
        [0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19];
    let mut msg = data.to_vec();
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&((data.len() as u64).wrapping_mul(8)).to_be_bytes());
    for block in msg.chunks_exact(64) {
        let mut w = [0u32; 64];
        for (i, word) in block.chunks_exact(4).enumerate() {
            w[i] = u32::from_be_bytes([word[0], word[1], word[2], word[3]]);
        }
        for i in 16..64 {
            let s0 = w[i - 15].rotate_right(7) ^ w[i - 15].rotate_right(18) ^ (w[i - 15] >> 3);
            let s1 = w[i - 2].rotate_right(17) ^ w[i - 2].rotate_right(19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16].wrapping_add(s0).wrapping_add(w[i - 7]).wrapping_add(s1);
        }
        let [mut a, mut b, mut c, mut d, mut e, mut f, mut g, mut hh] = h;
        for i in 0..64 {
            let s1 = e.rotate_right(6) ^ e.rotate_right(11) ^ e.rotate_right(25);
            let ch = (e & f) ^ (!e & g);
            let t1 = hh.wrapping_add(s1).wrapping_add(ch).wrapping_add(K[i]).wrapping_add(w[i]);
            let s0 = a.rotate_right(2) ^ a.rotate_right(13) ^ a.rotate_right(22);
            let maj = (a & b) ^ (a & c) ^ (b & c);
            let t2 = s0.wrapping_add(maj);
            hh = g;
            g = f;
            f = e;
            e = d.wrapping_add(t1);
            d = c;
            c = b;
            b = a;
            a = t1.wrapping_add(t2);
        }
        for (x, y) in h.iter_mut().zip([a, b, c, d, e, f, g, hh]) {
            *x = x.wrapping_add(y);
        }
    }
    h.iter().fold(String::with_capacity(64), |mut s, x| {
        let _ = write!(s, "{x:08x}");
        s
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_ros::msgs::*;

    use std::sync::atomic::{AtomicU32, Ordering};

    /// Hashes from the Kilted wheels' `share/<pkg>/msg/<Name>.json`
    /// (`type_hashes[0]`); ours computed by rosidl_generator_type_description
    /// from `msg/ControllerState.msg` (update it when the .msg changes; the
    /// interop test recomputes it with rosidl).
    const KNOWN_HASHES: &[(&str, &str)] = &[
        ("builtin_interfaces/msg/Time", "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"),
        ("std_msgs/msg/Header", "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"),
        ("std_msgs/msg/MultiArrayDimension", "RIHS01_5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe"),
        ("std_msgs/msg/MultiArrayLayout", "RIHS01_4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6"),
        ("std_msgs/msg/Float64MultiArray", "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"),
        ("geometry_msgs/msg/Vector3", "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d"),
        ("geometry_msgs/msg/Quaternion", "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684"),
        ("geometry_msgs/msg/Vector3Stamped", "RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a"),
        ("sensor_msgs/msg/Imu", "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"),
        ("sensor_msgs/msg/JointState", "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"),
        ("diagnostic_msgs/msg/KeyValue", "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42"),
        (
            "diagnostic_msgs/msg/DiagnosticStatus",
            "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4",
        ),
        (
            "diagnostic_msgs/msg/DiagnosticArray",
            "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
        ),
        ("rosgraph_msgs/msg/Clock", "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"),
        ("gimbal_fsmc/msg/ControllerState", "RIHS01_e27021d7a6915d89c8a1c68e2a1085a1fa04f290ab4a503c773066d3cfc7108c"),
    ];

    fn temp_path(name: &str) -> PathBuf {
        static N: AtomicU32 = AtomicU32::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        std::env::temp_dir().join(format!("gimbal_fsmc_record_{}_{n}_{name}", std::process::id()))
    }

    fn header(ns: i64, frame: &str) -> Header {
        Header { stamp: Time::from_nanos(ns), frame_id: frame.into() }
    }

    #[test]
    fn sha256_vectors() {
        assert_eq!(sha256_hex(b""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        assert_eq!(
            sha256_hex(b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
    }

    #[test]
    fn type_hashes_match_rosidl() {
        for (ty, hash) in KNOWN_HASHES {
            assert_eq!(type_hash(ty).as_deref(), Some(*hash), "{ty}");
        }
        assert_eq!(KNOWN_HASHES.len(), DEFINITIONS.len());
    }

    /// The embedded definitions declare exactly the fields of the Rust
    /// structs (names, types, order).
    #[test]
    fn definitions_match_fields() {
        fn check<T: RosMessage>() {
            let ty = T::ros_type_string();
            let text = definition_text(&ty).unwrap_or_else(|| panic!("no definition for {ty}"));
            let fields: Vec<(String, String)> = decls(text)
                .filter(|d| !d.constant)
                .map(|d| {
                    let base = d.base();
                    let ty = if PRIMITIVES.contains(&base) {
                        d.ty.to_string()
                    } else {
                        format!("{}{}", qualify(base, T::PACKAGE), &d.ty[base.len()..])
                    };
                    (d.name.to_string(), ty)
                })
                .collect();
            let expected: Vec<(String, String)> =
                T::FIELDS.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
            assert_eq!(fields, expected, "{ty}");
        }
        check::<Time>();
        check::<Header>();
        check::<MultiArrayDimension>();
        check::<MultiArrayLayout>();
        check::<Float64MultiArray>();
        check::<Vector3>();
        check::<Quaternion>();
        check::<Vector3Stamped>();
        check::<Imu>();
        check::<JointState>();
        check::<KeyValue>();
        check::<DiagnosticStatus>();
        check::<DiagnosticArray>();
        check::<Clock>();
        check::<ControllerState>();
    }

    /// When the Kilted wheels' venv is there, the embedded copies equal its
    /// `share/<pkg>/msg/*.msg`.
    #[test]
    fn definitions_match_venv_share() {
        let share = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/share");
        if !share.is_dir() {
            eprintln!("skipped: no {}", share.display());
            return;
        }
        for (ty, text) in DEFINITIONS.iter().filter(|(t, _)| !t.starts_with("gimbal_fsmc/")) {
            let (pkg, name) = split_type(ty).unwrap();
            let file = share.join(pkg).join("msg").join(format!("{name}.msg"));
            assert_eq!(std::fs::read_to_string(&file).unwrap(), *text, "{}", file.display());
        }
    }

    #[test]
    fn full_definition_format() {
        let sep = "=".repeat(80);
        let expected = format!(
            "{}\n{sep}\nMSG: geometry_msgs/Vector3\n{}\n{sep}\nMSG: std_msgs/Header\n{}\n{sep}\nMSG: builtin_interfaces/Time\n{}",
            defs::GEOMETRY_MSGS_VECTOR3_STAMPED,
            defs::GEOMETRY_MSGS_VECTOR3,
            defs::STD_MSGS_HEADER,
            defs::BUILTIN_INTERFACES_TIME
        );
        assert_eq!(message_definition("geometry_msgs/msg/Vector3Stamped").unwrap(), expected);
        assert_eq!(message_definition("geometry_msgs/Vector3Stamped").unwrap(), expected);
        // Time is written once although Header and Clock-like paths reach it;
        // the order is depth first over sorted dependency names.
        let imu = message_definition("sensor_msgs/msg/Imu").unwrap();
        let order: Vec<&str> = imu.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            order,
            ["geometry_msgs/Quaternion", "geometry_msgs/Vector3", "std_msgs/Header", "builtin_interfaces/Time"]
        );
        let fma = message_definition("std_msgs/msg/Float64MultiArray").unwrap();
        let order: Vec<&str> = fma.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(order, ["std_msgs/MultiArrayLayout", "std_msgs/MultiArrayDimension"]);
        let cs = message_definition("gimbal_fsmc/msg/ControllerState").unwrap();
        assert!(cs.starts_with(defs::GIMBAL_FSMC_CONTROLLER_STATE));
        let order: Vec<&str> = cs.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(order, ["std_msgs/Header", "builtin_interfaces/Time"]);
        assert_eq!(message_definition("rosgraph_msgs/msg/Clock").unwrap().matches("MSG: ").count(), 1);
        assert_eq!(message_definition("nope_msgs/msg/Nope"), None);
        assert_eq!(message_definition("sensor_msgs/srv/Imu"), None);
        assert_eq!(
            dependency_closure("diagnostic_msgs/msg/DiagnosticArray").unwrap().into_iter().collect::<Vec<_>>(),
            [
                "builtin_interfaces/msg/Time",
                "diagnostic_msgs/msg/DiagnosticStatus",
                "diagnostic_msgs/msg/KeyValue",
                "std_msgs/msg/Header"
            ]
        );
    }

    fn state(k: i64) -> ControllerState {
        ControllerState {
            header: header(k * 1_000_000, "payload"),
            controller: "fsmc".into(),
            enabled: true,
            joint_names: vec!["azimuth_joint".into(), "roll_joint".into(), "pitch_joint".into()],
            e: [1.0, -2.0, k as f64],
            effort: [0.5, -0.25, 0.125],
            saturated: [false, true, false],
            deadline_misses: k as u64,
            ..Default::default()
        }
    }

    /// Writes a small file and reads it back with the `mcap` crate.
    #[test]
    fn write_and_read_back() {
        let path = temp_path("small.mcap");
        let mut rec = Recorder::create(&path).unwrap();
        rec.add_topic::<Clock>("/clock", Some(OfferedQos::DEFAULT)).unwrap();
        rec.add_topic::<DiagnosticArray>("/diagnostics", None).unwrap(); // registered, never written
        for k in 0..5_i64 {
            let t = 1_000_000_000 + k * 1_000_000;
            rec.write("/clock", t, t, &Clock { clock: Time::from_nanos(t) }).unwrap();
            let imu = Imu {
                header: header(t, "payload"),
                angular_velocity: Vector3::new(0.1 * k as f64, -0.2, 0.3),
                orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ..Default::default()
            };
            rec.write("/imu", t, t, &imu).unwrap();
            rec.write("/gimbal_controller/state", t + 10, t, &state(k)).unwrap();
            let vs = Vector3Stamped { header: header(t, "payload"), vector: Vector3::new(1.0, 2.0, 3.0) };
            rec.write("/gimbal_sim/truth/payload_rate", t, t, &vs).unwrap();
            rec.write("/gimbal_sim/truth/base_rate", t, t, &vs).unwrap();
        }
        rec.write("/effort_commands", 1_000_000_000, 1_000_000_000, &Float64MultiArray::from_vec(vec![0.1, 0.2, 0.3]))
            .unwrap();
        // Errors: another type on a recorded topic, a relative name, a negative time.
        let err = rec.write("/imu", 0, 0, &Clock::default()).unwrap_err();
        assert!(matches!(err, RecordError::TopicType { .. }), "{err}");
        assert!(err.to_string().contains(&path.display().to_string()), "{err}");
        assert!(err.to_string().contains("sensor_msgs/msg/Imu"), "{err}");
        assert!(matches!(rec.write("imu", 0, 0, &Clock::default()), Err(RecordError::TopicName { .. })));
        assert!(matches!(rec.write("/clock", -1, 0, &Clock::default()), Err(RecordError::NegativeTime { .. })));
        let summary = rec.finish().unwrap();
        assert_eq!(summary.count("/clock"), 5);
        assert_eq!(summary.count("/imu"), 5);
        assert_eq!(summary.count("/effort_commands"), 1);
        assert_eq!(summary.count("/diagnostics"), 0);
        assert_eq!(summary.total, 26);
        assert_eq!(summary.time_range_ns, Some((1_000_000_000, 1_004_000_010)));
        assert_eq!(summary.types["/gimbal_controller/state"], "gimbal_fsmc/msg/ControllerState");

        let bytes = std::fs::read(&path).unwrap();
        let s = mcap::Summary::read(&bytes).unwrap().expect("summary section");
        let stats = s.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, 26);
        assert_eq!(stats.channel_count, 7);
        assert_eq!(stats.schema_count, 6); // Clock, DiagnosticArray, Imu, ControllerState, Vector3Stamped, Float64MultiArray
        let mut by_topic: BTreeMap<String, u64> = BTreeMap::new();
        for (id, ch) in &s.channels {
            let schema = ch.schema.as_ref().expect("schema");
            assert_eq!(ch.message_encoding, "cdr");
            assert_eq!(schema.encoding, "ros2msg");
            assert_eq!(std::str::from_utf8(&schema.data).unwrap(), message_definition(&schema.name).unwrap());
            assert_eq!(ch.metadata.get("topic_type_hash"), type_hash(&schema.name).as_ref(), "{}", ch.topic);
            assert!(ch.metadata.contains_key("offered_qos_profiles"));
            by_topic.insert(ch.topic.clone(), stats.channel_message_counts.get(id).copied().unwrap_or(0));
            assert_eq!(summary.types[&ch.topic], schema.name);
        }
        assert_eq!(by_topic, summary.messages);
        let clock = s.channels.values().find(|c| c.topic == "/clock").unwrap();
        assert!(clock.metadata["offered_qos_profiles"].starts_with("- history: keep_last\n  depth: 10\n"));
        let imu = s.channels.values().find(|c| c.topic == "/imu").unwrap();
        assert_eq!(imu.metadata["offered_qos_profiles"], "");

        // Messages: header + CDR that decodes back to what was written.
        let mut n = 0;
        let mut last_seq: BTreeMap<String, u32> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            n += 1;
            assert_eq!(&m.data[..4], &CDR_LE_HEADER);
            let seq = last_seq.entry(m.channel.topic.clone()).or_insert(0);
            assert_eq!(m.sequence, *seq + 1);
            *seq = m.sequence;
            if m.channel.topic == "/gimbal_controller/state" {
                let k = i64::from(m.sequence) - 1;
                use rustdds::no_key::DeserializerAdapter;
                let v = <rustdds::CDRDeserializerAdapter<ControllerState> as DeserializerAdapter<ControllerState>>::from_bytes(
                    &m.data[4..],
                    rustdds::RepresentationIdentifier::CDR_LE,
                )
                .unwrap();
                assert_eq!(v, state(k));
                assert_eq!(m.log_time, (1_000_000_000 + k * 1_000_000 + 10) as u64);
                assert_eq!(m.publish_time, (1_000_000_000 + k * 1_000_000) as u64);
            }
        }
        assert_eq!(n, 26);

        // The rosbag2 metadata record.
        assert_eq!(s.metadata_indexes.len(), 1);
        let md = mcap::read::metadata(&bytes, &s.metadata_indexes[0]).unwrap();
        assert_eq!(md.name, "rosbag2");
        let y = &md.metadata["serialized_metadata"];
        assert_eq!(y, &summary.serialized_metadata);
        assert!(y.starts_with("version: 9\nstorage_identifier: mcap\nduration:\n  nanoseconds: 4000010\n"), "{y}");
        assert!(y.contains("      name: /imu\n      type: sensor_msgs/msg/Imu\n      serialization_format: cdr\n"));
        assert!(y.contains("    message_count: 5\n"));
        assert!(summary.metadata_yaml().starts_with("rosbag2_bagfile_information:\n  version: 9\n"));
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn recorder_is_send() {
        fn send<T: Send>() {}
        send::<Recorder>();
        send::<RecordError>();
    }

    #[test]
    fn create_error_names_the_path() {
        let path = temp_path("no/such/dir/x.mcap");
        let err = Recorder::create(&path).unwrap_err();
        assert!(matches!(err, RecordError::Io { .. }));
        assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    }
}
