"""rclpy-usable type support for tf2_msgs/msg/TFMessage, built as msgbuild.py
builds ControllerState's (no PyPI wheel carries tf2_msgs): TFMessage.msg ->
.idl -> C, Fast DDS C and introspection C type support -> one shared library
plus the rosidl_typesupport_c dispatcher. Raw subscriptions only; decoding
is rosbags' (its Kilted typestore has tf2_msgs/msg/TFMessage built in, an
independent definition from ours).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import pathlib
import sys

import msgbuild

HERE = pathlib.Path(__file__).resolve().parent
PKG, TYPE, SNAKE = 'tf2_msgs', 'TFMessage', 'tf_message'
MSG_TEXT = 'geometry_msgs/TransformStamped[] transforms\n'
LIB_NAME = 'libtf2_msgs_interop.so'
SYMBOL = f'rosidl_typesupport_c__get_message_type_support_handle__{PKG}__msg__{TYPE}'

DISPATCH_C = msgbuild.DISPATCH_C.replace('gimbal_fsmc', PKG).replace('controller_state', SNAKE).replace(
    'ControllerState', TYPE)

GENERATE_PY = msgbuild.GENERATE_PY.replace("'gimbal_fsmc'", repr(PKG)).replace(
    'ControllerState', TYPE)


def library_path() -> pathlib.Path:
    h = hashlib.sha256()
    h.update(MSG_TEXT.encode())
    h.update(pathlib.Path(__file__).read_bytes())
    h.update(pathlib.Path(msgbuild.__file__).read_bytes())
    h.update(str(sys.prefix).encode())
    return HERE / '.build' / ('tf-' + h.hexdigest()[:16]) / LIB_NAME


def build() -> pathlib.Path:
    lib = library_path()
    if lib.exists():
        return lib
    work = lib.parent
    work.mkdir(parents=True, exist_ok=True)
    prefix = pathlib.Path(sys.prefix)
    pkg = work / 'pkg'
    (pkg / 'msg').mkdir(parents=True, exist_ok=True)
    (pkg / 'msg' / f'{TYPE}.msg').write_text(MSG_TEXT)
    out = work / 'gen'
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix))
    msgbuild._run([sys.executable, '-c', GENERATE_PY, str(pkg), str(out), str(prefix / 'share')], work, env)
    inc = [f'-I{prefix / "include"}'] + [f'-I{d}' for d in sorted((prefix / 'include').iterdir()) if d.is_dir()]
    inc += [f'-I{out / g}' for g in ('GenerateC', 'GenerateFastRTPSCTypesupport', 'GenerateIntrospectionCTypesupport')]
    (work / 'dispatch.c').write_text(DISPATCH_C)
    detail = f'{PKG}/msg/detail'
    sources = [
        ('gcc', out / 'GenerateC' / detail / f'{SNAKE}__description.c'),
        ('gcc', out / 'GenerateC' / detail / f'{SNAKE}__functions.c'),
        ('gcc', out / 'GenerateC' / detail / f'{SNAKE}__type_support.c'),
        ('gcc', out / 'GenerateIntrospectionCTypesupport' / detail / f'{SNAKE}__type_support.c'),
        ('g++', out / 'GenerateFastRTPSCTypesupport' / detail / f'{SNAKE}__type_support_c.cpp'),
        ('gcc', work / 'dispatch.c'),
    ]
    objs = []
    for i, (cc, src) in enumerate(sources):
        obj = work / f'{i}.o'
        std = ['-std=c++17'] if cc == 'g++' else []
        msgbuild._run([cc, '-c', '-fPIC', '-O1', *std, *inc, str(src), '-o', str(obj)], work)
        objs.append(str(obj))
    libdir = prefix / 'lib'
    tmp = work / (LIB_NAME + '.tmp')
    libs = []
    for p in ('geometry_msgs', 'std_msgs', 'builtin_interfaces'):
        libs += [f'-l{p}__rosidl_generator_c', f'-l{p}__rosidl_typesupport_fastrtps_c',
                 f'-l{p}__rosidl_typesupport_introspection_c']
    msgbuild._run(['g++', '-shared', '-o', str(tmp), *objs, f'-L{libdir}', f'-Wl,-rpath,{libdir}',
                   '-lrosidl_runtime_c', '-lrosidl_typesupport_fastrtps_c', '-lrosidl_typesupport_introspection_c',
                   '-lfastcdr', *libs, '-lrcutils'], work)
    tmp.rename(lib)
    return lib


_TYPE = None


def tf_message_type():
    """A class rclpy takes for `create_subscription(cls, '/tf', cb, qos, raw=True)`."""
    global _TYPE
    if _TYPE is not None:
        return _TYPE
    lib = ctypes.CDLL(str(build()))
    get = getattr(lib, SYMBOL)
    get.restype = ctypes.c_void_p
    new_capsule = ctypes.pythonapi.PyCapsule_New
    new_capsule.restype = ctypes.py_object
    new_capsule.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    capsule = new_capsule(get(), None, None)

    class Metaclass_TFMessage(type):
        _TYPE_SUPPORT = capsule
        _CREATE_ROS_MESSAGE = capsule
        _CONVERT_FROM_PY = capsule
        _CONVERT_TO_PY = capsule
        _DESTROY_ROS_MESSAGE = capsule
        _lib = lib

        @classmethod
        def __import_type_support__(cls):
            pass

    class TFMessage(metaclass=Metaclass_TFMessage):
        """tf2_msgs/msg/TFMessage, raw subscriptions only."""

    _TYPE = TFMessage
    return _TYPE


def decode(raw: bytes):
    """Decodes serialized TFMessage bytes with rosbags' own tf2_msgs definition."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_KILTED).deserialize_cdr(raw, 'tf2_msgs/msg/TFMessage')


if __name__ == '__main__':
    print(build())
