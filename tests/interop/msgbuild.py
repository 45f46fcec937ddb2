"""Builds rclpy-usable type support for gimbal_fsmc/msg/ControllerState.

rclpy has no generic (type-name only) subscription: even `raw=True` needs a
message class whose metaclass carries a `rosidl_message_type_support_t`, and
Fast DDS matches a reader to a writer only when the DDS type names agree
(`gimbal_fsmc::msg::dds_::ControllerState_`). We have no colcon/ament here, so
this module does what `rosidl_generate_interfaces` would do, by hand, from the
pip-installed ROS 2 wheels:

1. msg/ControllerState.msg -> .idl (rosidl_adapter),
2. C structs + type description, Fast DDS C type support and C introspection
   type support (rosidl_generator_c, rosidl_typesupport_fastrtps_c,
   rosidl_typesupport_introspection_c),
3. one shared library (gcc/g++) plus a tiny dispatcher playing the part of
   rosidl_typesupport_c (hands out the fastrtps_c or introspection_c handle).

`controller_state_type()` then returns a class that rclpy accepts for
`create_subscription(..., raw=True)`. Only raw use is supported: the class has
no Python fields, and decoding is done independently with rosbags from the
same .msg text (that is the point of check 8).

Run as a script to build (or check) the cache: `python msgbuild.py`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
MSG_FILE = ROOT / 'msg' / 'ControllerState.msg'
PKG = 'gimbal_fsmc'
TYPE = 'ControllerState'
LIB_NAME = 'libgimbal_fsmc_interop_msgs.so'

DISPATCH_C = r'''
#include <string.h>
#include "rosidl_runtime_c/message_type_support_struct.h"
#include "rosidl_typesupport_interface/macros.h"
#include "gimbal_fsmc/msg/detail/controller_state__type_support.h"
#include "gimbal_fsmc/msg/detail/controller_state__functions.h"

const rosidl_message_type_support_t *
ROSIDL_TYPESUPPORT_INTERFACE__MESSAGE_SYMBOL_NAME(rosidl_typesupport_fastrtps_c, gimbal_fsmc, msg, ControllerState)(void);
const rosidl_message_type_support_t *
ROSIDL_TYPESUPPORT_INTERFACE__MESSAGE_SYMBOL_NAME(rosidl_typesupport_introspection_c, gimbal_fsmc, msg, ControllerState)(void);

static const rosidl_message_type_support_t * dispatch(const rosidl_message_type_support_t * h, const char * id)
{
  const rosidl_message_type_support_t * c[2] = {
    ROSIDL_TYPESUPPORT_INTERFACE__MESSAGE_SYMBOL_NAME(rosidl_typesupport_fastrtps_c, gimbal_fsmc, msg, ControllerState)(),
    ROSIDL_TYPESUPPORT_INTERFACE__MESSAGE_SYMBOL_NAME(rosidl_typesupport_introspection_c, gimbal_fsmc, msg, ControllerState)(),
  };
  (void)h;
  for (int i = 0; i < 2; i++) {
    if (strcmp(id, c[i]->typesupport_identifier) == 0) {
      return c[i];
    }
  }
  return NULL;
}

static rosidl_message_type_support_t handle = {
  "rosidl_typesupport_c", NULL, dispatch,
  &gimbal_fsmc__msg__ControllerState__get_type_hash,
  &gimbal_fsmc__msg__ControllerState__get_type_description,
  &gimbal_fsmc__msg__ControllerState__get_type_description_sources,
};

const rosidl_message_type_support_t *
ROSIDL_TYPESUPPORT_INTERFACE__MESSAGE_SYMBOL_NAME(rosidl_typesupport_c, gimbal_fsmc, msg, ControllerState)(void)
{
  return &handle;
}
'''

GENERATE_PY = r'''
import pathlib, sys
from rosidl_adapter.msg import convert_msg_to_idl
from rosidl_generator_c.cli import GenerateC
from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport
pkg, out, share = (pathlib.Path(a) for a in sys.argv[1:4])
convert_msg_to_idl(pkg, 'gimbal_fsmc', pathlib.Path('msg/ControllerState.msg'), pkg / 'msg')
files = [f'{pkg}:msg/ControllerState.idl']
for cls in (GenerateC, GenerateFastRTPSCTypesupport, GenerateIntrospectionCTypesupport):
    cls(cls.__name__).generate('gimbal_fsmc', files, [str(share)], out / cls.__name__ / 'gimbal_fsmc')
'''


def _prefix() -> pathlib.Path:
    """The venv holding the ROS 2 wheels (include/, lib/, share/)."""
    return pathlib.Path(sys.prefix)


def _key() -> str:
    h = hashlib.sha256()
    h.update(MSG_FILE.read_bytes())
    h.update(pathlib.Path(__file__).read_bytes())
    h.update(str(_prefix()).encode())
    return h.hexdigest()[:16]


def library_path() -> pathlib.Path:
    return HERE / '.build' / _key() / LIB_NAME


def _run(cmd, cwd, env=None):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(
            f'building ControllerState type support failed: {" ".join(map(str, cmd[:3]))} ...\n'
            f'{r.stdout[-3000:]}\n{r.stderr[-3000:]}')
    return r


def build_library(lib: pathlib.Path, pkg_name: str, type_name: str, snake: str, msg_text: str,
                  dep_pkgs: tuple[str, ...]) -> pathlib.Path:
    """Builds `lib` (rosidl C, Fast DDS C and introspection C type support of
    `pkg_name/msg/type_name` from `msg_text`, linked against `dep_pkgs`' type
    support) if it is not there yet; returns its path."""
    if lib.exists():
        return lib
    work = lib.parent
    work.mkdir(parents=True, exist_ok=True)
    prefix = _prefix()
    pkg = work / 'pkg'
    (pkg / 'msg').mkdir(parents=True, exist_ok=True)
    (pkg / 'msg' / f'{type_name}.msg').write_text(msg_text)
    out = work / 'gen'
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix))
    generate = GENERATE_PY.replace("'gimbal_fsmc'", repr(pkg_name)).replace('ControllerState', type_name)
    _run([sys.executable, '-c', generate, str(pkg), str(out), str(prefix / 'share')], work, env)
    inc = [f'-I{prefix / "include"}'] + [f'-I{d}' for d in sorted((prefix / 'include').iterdir()) if d.is_dir()]
    inc += [f'-I{out / g}' for g in ('GenerateC', 'GenerateFastRTPSCTypesupport', 'GenerateIntrospectionCTypesupport')]
    dispatch = DISPATCH_C.replace('gimbal_fsmc', pkg_name).replace('controller_state', snake).replace(
        'ControllerState', type_name)
    (work / 'dispatch.c').write_text(dispatch)
    detail = f'{pkg_name}/msg/detail'
    sources = [
        ('gcc', out / 'GenerateC' / detail / f'{snake}__description.c'),
        ('gcc', out / 'GenerateC' / detail / f'{snake}__functions.c'),
        ('gcc', out / 'GenerateC' / detail / f'{snake}__type_support.c'),
        ('gcc', out / 'GenerateIntrospectionCTypesupport' / detail / f'{snake}__type_support.c'),
        ('g++', out / 'GenerateFastRTPSCTypesupport' / detail / f'{snake}__type_support_c.cpp'),
        ('gcc', work / 'dispatch.c'),
    ]
    objs = []
    for i, (cc, src) in enumerate(sources):
        obj = work / f'{i}.o'
        std = ['-std=c++17'] if cc == 'g++' else []
        _run([cc, '-c', '-fPIC', '-O1', *std, *inc, str(src), '-o', str(obj)], work)
        objs.append(str(obj))
    libdir = prefix / 'lib'
    tmp = work / (lib.name + '.tmp')
    libs = []
    for p in dep_pkgs:
        libs += [f'-l{p}__rosidl_generator_c', f'-l{p}__rosidl_typesupport_fastrtps_c',
                 f'-l{p}__rosidl_typesupport_introspection_c']
    _run(['g++', '-shared', '-o', str(tmp), *objs, f'-L{libdir}', f'-Wl,-rpath,{libdir}',
          '-lrosidl_runtime_c', '-lrosidl_typesupport_fastrtps_c', '-lrosidl_typesupport_introspection_c',
          '-lfastcdr', *libs, '-lrcutils'], work)
    tmp.rename(lib)
    return lib


def build() -> pathlib.Path:
    """Builds the ControllerState library if it is not cached; returns its path."""
    return build_library(library_path(), PKG, TYPE, 'controller_state', MSG_FILE.read_text(),
                         ('std_msgs', 'builtin_interfaces'))


def raw_type(lib_path: pathlib.Path, pkg_name: str, type_name: str):
    """A class rclpy takes for `create_subscription(cls, topic, cb, qos, raw=True)`,
    backed by the type support handle of `pkg_name/msg/type_name` in `lib_path`."""
    lib = ctypes.CDLL(str(lib_path))
    get = getattr(lib, f'rosidl_typesupport_c__get_message_type_support_handle__{pkg_name}__msg__{type_name}')
    get.restype = ctypes.c_void_p
    new_capsule = ctypes.pythonapi.PyCapsule_New
    new_capsule.restype = ctypes.py_object
    new_capsule.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    capsule = new_capsule(get(), None, None)

    # rclpy reads _TYPE_SUPPORT from the metaclass and checks the other
    # four are set; with raw=True it never converts, so they are placeholders.
    meta = type(f'Metaclass_{type_name}', (type,), {
        '_TYPE_SUPPORT': capsule, '_CREATE_ROS_MESSAGE': capsule, '_CONVERT_FROM_PY': capsule,
        '_CONVERT_TO_PY': capsule, '_DESTROY_ROS_MESSAGE': capsule,
        '_lib': lib,  # keep the library loaded
        '__import_type_support__': classmethod(lambda cls: None),
    })
    return meta(type_name, (), {'__doc__': f'{pkg_name}/msg/{type_name}, raw subscriptions only.'})


_TYPE = None


def controller_state_type():
    """A class rclpy takes for `create_subscription(cls, topic, cb, qos, raw=True)`."""
    global _TYPE
    if _TYPE is None:
        _TYPE = raw_type(build(), PKG, TYPE)
    return _TYPE


_STORE = None


def typestore():
    """rosbags typestore (Kilted) with gimbal_fsmc/msg/ControllerState from msg/ControllerState.msg."""
    global _STORE
    if _STORE is None:
        from rosbags.typesys import Stores, get_typestore, get_types_from_msg
        ts = get_typestore(Stores.ROS2_KILTED)
        ts.register(get_types_from_msg(MSG_FILE.read_text(), f'{PKG}/msg/{TYPE}'))
        _STORE = ts
    return _STORE


def decode_state(raw: bytes):
    """Decodes serialized ControllerState bytes (with the CDR encapsulation header) with rosbags."""
    return typestore().deserialize_cdr(raw, f'{PKG}/msg/{TYPE}')


def state_stamp_ns(raw: bytes) -> int:
    """header.stamp of serialized ControllerState bytes, without a full decode.

    CDR little endian (encapsulation 00 01): Header is the first member, its
    stamp (int32 sec, uint32 nanosec) the first 8 bytes of the body.
    """
    import struct
    if raw[:2] != b'\x00\x01':
        return decode_state(raw).header.stamp.sec * 1_000_000_000 + decode_state(raw).header.stamp.nanosec
    sec, nsec = struct.unpack_from('<iI', raw, 4)
    return sec * 1_000_000_000 + nsec


if __name__ == '__main__':
    print(build())
