"""rclpy-usable type support for tf2_msgs/msg/TFMessage (no PyPI wheel
carries tf2_msgs), built by msgbuild.py's builder from TFMessage.msg. Raw
subscriptions only; decoding is rosbags' (its Kilted typestore has
tf2_msgs/msg/TFMessage built in, an independent definition from ours).
"""

from __future__ import annotations

import hashlib
import pathlib
import sys

import msgbuild

HERE = pathlib.Path(__file__).resolve().parent
PKG, TYPE = 'tf2_msgs', 'TFMessage'
MSG_TEXT = 'geometry_msgs/TransformStamped[] transforms\n'


def library_path() -> pathlib.Path:
    h = hashlib.sha256()
    h.update(MSG_TEXT.encode())
    h.update(pathlib.Path(__file__).read_bytes())
    h.update(pathlib.Path(msgbuild.__file__).read_bytes())
    h.update(str(sys.prefix).encode())
    return HERE / '.build' / ('tf-' + h.hexdigest()[:16]) / 'libtf2_msgs_interop.so'


def build() -> pathlib.Path:
    return msgbuild.build_library(library_path(), PKG, TYPE, 'tf_message', MSG_TEXT,
                                  ('geometry_msgs', 'std_msgs', 'builtin_interfaces'))


_TYPE = None


def tf_message_type():
    """A class rclpy takes for `create_subscription(cls, '/tf', cb, qos, raw=True)`."""
    global _TYPE
    if _TYPE is None:
        _TYPE = msgbuild.raw_type(build(), PKG, TYPE)
    return _TYPE


def decode(raw: bytes):
    """Decodes serialized TFMessage bytes with rosbags' own tf2_msgs definition."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_KILTED).deserialize_cdr(raw, 'tf2_msgs/msg/TFMessage')


if __name__ == '__main__':
    print(build())
