//! The [`Recorder`]: topics, schemas and channels of one MCAP file, and the
//! rosbag2 bag metadata written at [`Recorder::finish`].

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use rustdds::no_key::SerializerAdapter;

use gimbal_ros::msgs::RosMessage;

use super::{
    BAG_METADATA_VERSION, CDR_LE_HEADER, MESSAGE_ENCODING, PROFILE, RecordError, SCHEMA_ENCODING, message_definition,
    type_hash,
};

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
