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
from cyclonedds.idl.types import array, float64, int32, sequence, uint8, uint32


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




@dataclass
@annotate.final
class TriggerRequestCyclone(IdlStruct, typename='std_srvs::srv::dds_::Trigger_Request_'):
    """std_srvs/srv/Trigger's request as rmw_cyclonedds writes it: the call's
    16-byte header (the client GUID's last 8 bytes, the sequence number's
    high and low halves), then the body (rosidl's placeholder member)."""
    guid_second_half: array[uint8, 8] = field(default_factory=lambda: [0] * 8)
    sequence_number_high: int32 = 0
    sequence_number_low: uint32 = 0
    structure_needs_at_least_one_member: uint8 = 0
