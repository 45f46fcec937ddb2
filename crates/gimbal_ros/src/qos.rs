//! The QoS choices a node offers as parameters (`qos.*`).

gimbal_core::spelled_enum! {
/// Reliability of a group of topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability("reliability") {
    /// Best effort (what SensorDataQoS publishers offer).
    BestEffort => "best_effort",
    /// Reliable.
    Reliable => "reliable",
}
}

/// QoS of one group of topics (KEEP_LAST `depth`, volatile durability).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    /// Reliability.
    pub reliability: Reliability,
    /// History depth, ≥ 1.
    pub depth: i64,
}
