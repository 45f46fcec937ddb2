"""ROS 2 message types for Eclipse Cyclone DDS's Python binding, spelled as
rmw_cyclonedds puts them on the wire: DDS type names
`<pkg>::msg::dds_::<Type>_`, final (appendable is not what rosidl
generates), plain CDR. Only the types the interop tests exchange.

Topics carry ROS 2 names with the `rt/` prefix (`/imu` is `rt/imu`).

`participant()` makes a DomainParticipant on ROS_DOMAIN_ID that stays on
the loopback interface (the tests run inside netns-run, whose only
interface is a multicast-capable `lo`).
"""


import os
from dataclasses import dataclass, field

import cyclonedds.idl.annotations as annotate
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, int64, sequence, uint8, uint32, uint64


@dataclass
@annotate.final
class Time(IdlStruct, typename='builtin_interfaces::msg::dds_::Time_'):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Header(IdlStruct, typename='std_msgs::msg::dds_::Header_'):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ''


@dataclass
@annotate.final
class Vector3(IdlStruct, typename='geometry_msgs::msg::dds_::Vector3_'):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename='geometry_msgs::msg::dds_::Quaternion_'):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@annotate.final
class Vector3Stamped(IdlStruct, typename='geometry_msgs::msg::dds_::Vector3Stamped_'):
    header: Header = field(default_factory=Header)
    vector: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class Imu(IdlStruct, typename='sensor_msgs::msg::dds_::Imu_'):
    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)


@dataclass
@annotate.final
class JointState(IdlStruct, typename='sensor_msgs::msg::dds_::JointState_'):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
@annotate.final
class KeyValue(IdlStruct, typename='diagnostic_msgs::msg::dds_::KeyValue_'):
    key: str = ''
    value: str = ''


@dataclass
@annotate.final
class DiagnosticStatus(IdlStruct, typename='diagnostic_msgs::msg::dds_::DiagnosticStatus_'):
    level: uint8 = 0
    name: str = ''
    message: str = ''
    hardware_id: str = ''
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
@annotate.final
class DiagnosticArray(IdlStruct, typename='diagnostic_msgs::msg::dds_::DiagnosticArray_'):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


TYPES = {
    'sensor_msgs/msg/Imu': Imu,
    'sensor_msgs/msg/JointState': JointState,
    'geometry_msgs/msg/Vector3Stamped': Vector3Stamped,
    'diagnostic_msgs/msg/DiagnosticArray': DiagnosticArray,
}

_LOOPBACK = ('<CycloneDDS><Domain id="any"><General><Interfaces>'
             '<NetworkInterface name="lo" multicast="true"/></Interfaces>'
             '<AllowMulticast>true</AllowMulticast></General></Domain></CycloneDDS>')


def participant(domain_id=None):
    """A DomainParticipant on `domain_id` (default: ROS_DOMAIN_ID, else 0), on `lo` with multicast."""
    os.environ.setdefault('CYCLONEDDS_URI', _LOOPBACK)
    from cyclonedds.domain import DomainParticipant
    return DomainParticipant(int(domain_id if domain_id is not None else os.environ.get('ROS_DOMAIN_ID', '0')))


def dds_topic(ros_name: str) -> str:
    """`/imu` -> `rt/imu` (ROS 2's topic prefix)."""
    return 'rt/' + ros_name.lstrip('/')




# Services in rmw_cyclonedds's format: each request and reply body starts
# with the call's header (`cdds_request_header_t`: the client's id, the
# request writer's instance handle, and the call's sequence number), then
# the request or response, on `rq/<service>Request` / `rr/<service>Reply`.

@dataclass
@annotate.final
class TriggerRequestCyclone(IdlStruct, typename='std_srvs::srv::dds_::Trigger_Request_'):
    client_id: uint64 = 0
    seq: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
@annotate.final
class TriggerResponseCyclone(IdlStruct, typename='std_srvs::srv::dds_::Trigger_Response_'):
    client_id: uint64 = 0
    seq: int64 = 0
    success: bool = False
    message: str = ''


@dataclass
@annotate.final
class SetBoolRequestCyclone(IdlStruct, typename='std_srvs::srv::dds_::SetBool_Request_'):
    client_id: uint64 = 0
    seq: int64 = 0
    data: bool = False


@dataclass
@annotate.final
class SetBoolResponseCyclone(IdlStruct, typename='std_srvs::srv::dds_::SetBool_Response_'):
    client_id: uint64 = 0
    seq: int64 = 0
    success: bool = False
    message: str = ''


@dataclass
@annotate.final
class ParameterValue(IdlStruct, typename='rcl_interfaces::msg::dds_::ParameterValue_'):
    type: uint8 = 0
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ''
    byte_array_value: sequence[uint8] = field(default_factory=list)
    bool_array_value: sequence[bool] = field(default_factory=list)
    integer_array_value: sequence[int64] = field(default_factory=list)
    double_array_value: sequence[float64] = field(default_factory=list)
    string_array_value: sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class GetParametersRequestCyclone(IdlStruct, typename='rcl_interfaces::srv::dds_::GetParameters_Request_'):
    client_id: uint64 = 0
    seq: int64 = 0
    names: sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class GetParametersResponseCyclone(IdlStruct, typename='rcl_interfaces::srv::dds_::GetParameters_Response_'):
    client_id: uint64 = 0
    seq: int64 = 0
    values: sequence[ParameterValue] = field(default_factory=list)


@dataclass
@annotate.final
class Parameter(IdlStruct, typename='rcl_interfaces::msg::dds_::Parameter_'):
    name: str = ''
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
@annotate.final
class SetParametersResult(IdlStruct, typename='rcl_interfaces::msg::dds_::SetParametersResult_'):
    successful: bool = False
    reason: str = ''


@dataclass
@annotate.final
class SetParametersRequestCyclone(IdlStruct, typename='rcl_interfaces::srv::dds_::SetParameters_Request_'):
    client_id: uint64 = 0
    seq: int64 = 0
    parameters: sequence[Parameter] = field(default_factory=list)


@dataclass
@annotate.final
class SetParametersResponseCyclone(IdlStruct, typename='rcl_interfaces::srv::dds_::SetParameters_Response_'):
    client_id: uint64 = 0
    seq: int64 = 0
    results: sequence[SetParametersResult] = field(default_factory=list)


class CycloneServiceClient:
    """A client of one service as rmw_cyclonedds makes it: a request writer
    and a reply reader (reliable, keep last 10, as rmw's services' QoS),
    and its id in each request's header; a reply is ours when it carries
    our id and call."""

    def __init__(self, dp, service: str, request_type, response_type, client_id: int):
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration
        qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
        name = service.lstrip('/')
        self.writer = DataWriter(dp, Topic(dp, f'rq/{name}Request', request_type), qos=qos)
        self.reader = DataReader(dp, Topic(dp, f'rr/{name}Reply', response_type), qos=qos)
        self.client_id, self.seq = client_id, 0
        self.others = 0

    def matched(self) -> bool:
        return bool(self.writer.get_matched_subscriptions()) and bool(self.reader.get_matched_publications())

    def call(self, request, timeout: float):
        """Writes `request` (its header filled in) and returns our reply, or
        None after `timeout`; replies for other calls are counted in `others`."""
        import time

        from cyclonedds.sub import InvalidSample
        self.seq += 1
        request.client_id, request.seq = self.client_id, self.seq
        self.writer.write(request)
        end = time.time() + timeout
        while time.time() < end:
            for r in self.reader.take(N=10):
                if isinstance(r, InvalidSample):
                    continue
                if (r.client_id, r.seq) == (self.client_id, self.seq):
                    return r
                self.others += 1
            time.sleep(0.002)
        return None
