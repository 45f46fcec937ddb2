//! `diagnostic_msgs`: the diagnostics the nodes publish.

use super::*;

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// What the value is.
    pub key: String,
    /// The value, as text.
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue", [("key", "string"), ("value", "string")]);

impl KeyValue {
    /// A key with a value formatted by `ToString`.
    pub fn new(key: impl Into<String>, value: impl ToString) -> Self {
        KeyValue { key: key.into(), value: value.to_string() }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`. `level` is one of the `byte`
/// constants [`DiagnosticStatus::OK`], `WARN`, `ERROR`, `STALE`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of `OK`, `WARN`, `ERROR`, `STALE`.
    pub level: u8,
    /// Component name.
    pub name: String,
    /// Short description of the status.
    pub message: String,
    /// Hardware identifier.
    pub hardware_id: String,
    /// Key values describing the status.
    pub values: Vec<KeyValue>,
}
ros_message!(
    DiagnosticStatus,
    "diagnostic_msgs",
    "DiagnosticStatus",
    [
        ("level", "byte"),
        ("name", "string"),
        ("message", "string"),
        ("hardware_id", "string"),
        ("values", "diagnostic_msgs/KeyValue[]"),
    ]
);

impl DiagnosticStatus {
    /// Level: all is well.
    pub const OK: u8 = 0;
    /// Level: degraded.
    pub const WARN: u8 = 1;
    /// Level: failed.
    pub const ERROR: u8 = 2;
    /// Level: no recent data.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray` (published on `/diagnostics`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp of the report.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(
    DiagnosticArray,
    "diagnostic_msgs",
    "DiagnosticArray",
    [("header", "std_msgs/Header"), ("status", "diagnostic_msgs/DiagnosticStatus[]"),]
);
