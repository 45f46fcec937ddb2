//! `std_srvs`: the `SetBool` and `Trigger` services.

use super::*;

/// `std_srvs/srv/SetBool` request.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    /// The requested state (e.g. enable).
    pub data: bool,
}
impl Message for SetBoolRequest {}

/// `std_srvs/srv/SetBool` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    /// Whether the request was carried out.
    pub success: bool,
    /// Informational, e.g. the error.
    pub message: String,
}
impl Message for SetBoolResponse {}

/// `std_srvs/srv/SetBool`.
pub struct SetBool;
impl RosService for SetBool {
    type Request = SetBoolRequest;
    type Response = SetBoolResponse;
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "SetBool";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("data", "bool")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("success", "bool"), ("message", "string")];
}

/// `std_srvs/srv/Trigger` request: empty in the `.srv`, but rosidl gives
/// every empty structure one `uint8` member, which is on the wire (1 byte).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// rosidl's placeholder member of an empty structure; always 0.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the trigger succeeded.
    pub success: bool,
    /// Informational, e.g. the error.
    pub message: String,
}
impl Message for TriggerResponse {}

/// `std_srvs/srv/Trigger`.
pub struct Trigger;
impl RosService for Trigger {
    type Request = TriggerRequest;
    type Response = TriggerResponse;
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "Trigger";
    const REQUEST_FIELDS: &'static [(&'static str, &'static str)] = &[("structure_needs_at_least_one_member", "uint8")];
    const RESPONSE_FIELDS: &'static [(&'static str, &'static str)] = &[("success", "bool"), ("message", "string")];
}
