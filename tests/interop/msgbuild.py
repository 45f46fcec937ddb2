"""Builds the interface package interfaces/gimbal_fsmc with the ROS 2 PyPI
wheels, and rclpy-usable type support for messages that no wheel carries.

1. `build_package()`: the real route. `cmake` (PyPI) configures
   interfaces/gimbal_fsmc (package.xml + CMakeLists.txt, i.e.
   `rosidl_generate_interfaces`) against the venv's ament_cmake and
   rosidl_default_generators wheels, builds it with `ninja` (PyPI) and
   installs it into `tests/interop/.build/pkg-<hash>/install`: the C, C++ and
   Python type support a colcon build gives. `controller_state_class()` puts
   its site-packages on sys.path and returns
   `gimbal_fsmc.msg.ControllerState`, a normal rclpy message class (fields,
   non-raw subscriptions; raw ones too). Two things differ from a colcon
   build on a ROS installation, both because of the wheels:
   `AMENT_PREFIX_PATH` must name the venv already at configure time (ament
   finds the type support packages through the ament index), and
   wheel_fix.cmake rewrites include directories that the wheels' exported
   CMake targets carry over from the machine that built them.
2. `build_library()` / `raw_type()`: rosidl generators driven by hand (C
   structs, Fast DDS C and introspection C type support, a typesupport_c
   dispatcher) into one shared library, for raw subscriptions only. Used by
   tfbuild.py for tf2_msgs/msg/TFMessage, which has no wheel and no package
   here.

Everything is cached by content hash; run as a script to build (or check)
the cache before the suite enters its network namespace:
`python msgbuild.py`. Decoding with rosbags from the .msg text
(`decode_state`) stays independent of both.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import time

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
MSG_FILE = ROOT / 'msg' / 'ControllerState.msg'
PKG = 'gimbal_fsmc'
TYPE = 'ControllerState'
IFACE_DIR = ROOT / 'interfaces' / 'gimbal_fsmc'
WHEEL_FIX = HERE / 'wheel_fix.cmake'
# What a change of rebuilds the package (besides the installed wheels, see _package_key).
PACKAGE_INPUTS = (MSG_FILE, ROOT / 'action' / 'PointAt.action', IFACE_DIR / 'package.xml', IFACE_DIR / 'CMakeLists.txt', WHEEL_FIX)
# Distributions (dist-info name prefixes) whose versions are part of the cache key.
BUILD_DISTS = ('ros_', 'cmake-', 'ninja-', 'numpy-', 'catkin_pkg-', 'empy-', 'lark')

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


def _run(cmd, cwd, env=None):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(
            f'building type support failed: {" ".join(map(str, cmd[:3]))} ...\n'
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


def _site_packages(prefix: pathlib.Path) -> pathlib.Path:
    return prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / 'site-packages'


def _package_key() -> str:
    """Content hash of the package's inputs, this file, the interpreter and
    the names (with versions) of the venv's distributions that take part in
    the build (the ROS wheels, cmake, ninja, numpy, ...)."""
    h = hashlib.sha256()
    for f in (*PACKAGE_INPUTS, pathlib.Path(__file__)):
        h.update(f.name.encode() + b'\0' + f.read_bytes() + b'\0')
    h.update(f'{sys.prefix}\0{sys.version}\0'.encode())
    site = pathlib.Path(sysconfig.get_paths()['purelib'])
    dists = sorted(d.name for d in site.glob('*.dist-info') if d.name.lower().startswith(BUILD_DISTS))
    h.update('\n'.join(dists).encode())
    return h.hexdigest()[:16]


def package_prefix() -> pathlib.Path:
    """Install prefix of interfaces/gimbal_fsmc built against this venv's wheels."""
    return HERE / '.build' / f'pkg-{_package_key()}' / 'install'


def _tool(name: str) -> str:
    exe = _prefix() / 'bin' / name
    if not exe.exists():
        raise RuntimeError(
            f'building interfaces/gimbal_fsmc: {exe} is missing; install tests/interop/requirements.txt '
            f'into this venv ({sys.prefix}): it pins {name} and the ament_cmake/rosidl wheels')
    return str(exe)


def build_package(verbose: bool = False) -> pathlib.Path:
    """Builds and installs interfaces/gimbal_fsmc with cmake if not cached;
    returns the install prefix (lib/, share/, include/, lib/python3.X/site-packages)."""
    prefix = package_prefix()
    work = prefix.parent
    done = work / 'done'
    if done.exists():
        return prefix
    if work.exists():
        shutil.rmtree(work)  # an interrupted build
    build_dir = work / 'build'
    build_dir.mkdir(parents=True)
    venv = _prefix()
    cmake, ninja = _tool('cmake'), _tool('ninja')
    # ament finds the generators and type support packages through the ament
    # index on AMENT_PREFIX_PATH (a ROS setup.bash sets it; here it is the venv).
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(p for p in (str(venv), env.get('AMENT_PREFIX_PATH', '')) if p)
    env['PATH'] = os.pathsep.join((str(venv / 'bin'), env.get('PATH', '')))
    steps = [
        [cmake, '-S', str(IFACE_DIR), '-B', str(build_dir), '-G', 'Ninja', f'-DCMAKE_MAKE_PROGRAM={ninja}',
         '-DCMAKE_BUILD_TYPE=Release', '-DBUILD_TESTING=OFF',
         f'-DCMAKE_INSTALL_PREFIX={prefix}', f'-DCMAKE_PREFIX_PATH={venv}',
         f'-DPython3_EXECUTABLE={sys.executable}', f'-DCMAKE_PROJECT_INCLUDE={WHEEL_FIX}',
         # The libraries and Python extensions find each other and the wheels'
         # libraries without LD_LIBRARY_PATH.
         f'-DCMAKE_INSTALL_RPATH={prefix / "lib"};{venv / "lib"}'],
        [cmake, '--build', str(build_dir), '-j', '2'],
        [cmake, '--install', str(build_dir)],
    ]
    log = work / 'build.log'
    t0 = time.monotonic()
    with log.open('w') as out:
        for cmd in steps:
            out.write(f'$ {" ".join(cmd)}\n')
            out.flush()
            r = subprocess.run(cmd, env=env, stdout=out, stderr=subprocess.STDOUT, text=True)
            if r.returncode != 0:
                out.close()
                raise RuntimeError(f'building interfaces/gimbal_fsmc failed (exit {r.returncode}): '
                                   f'{" ".join(cmd[:3])} ...; log {log}:\n{log.read_text()[-4000:]}')
    module = _site_packages(prefix) / PKG / 'msg' / '_controller_state.py'
    if not module.exists():
        raise RuntimeError(f'building interfaces/gimbal_fsmc: the install has no {module}; log {log}')
    shutil.rmtree(build_dir)
    done.write_text(f'{time.monotonic() - t0:.1f} s\n')
    if verbose:
        print(f'msgbuild: built interfaces/gimbal_fsmc in {time.monotonic() - t0:.1f} s into {prefix}',
              file=sys.stderr)
    return prefix


_CLASS = None
_CLASS_LIBS: list = []  # keeps the package's libraries loaded


def controller_state_class():
    """`gimbal_fsmc.msg.ControllerState` from the package build: a normal rclpy
    message class (fields; non-raw and raw subscriptions)."""
    global _CLASS
    if _CLASS is None:
        prefix = build_package()
        site = _site_packages(prefix)
        if str(site) not in sys.path:
            sys.path.insert(0, str(site))
        # The type support dispatchers (rosidl_typesupport_c/cpp) dlopen
        # libgimbal_fsmc__rosidl_typesupport_fastrtps_c.so and the like by
        # bare name when a message type is first used. A workspace's
        # setup.bash puts <prefix>/lib on LD_LIBRARY_PATH for that; the
        # dynamic loader reads that variable only at process start, so here
        # the libraries are loaded by path first (dlopen then finds them by
        # soname), and the variable is set for child processes.
        lib = prefix / 'lib'
        _CLASS_LIBS.extend(ctypes.CDLL(str(so)) for so in sorted(lib.glob(f'lib{PKG}__*.so')))
        paths = [p for p in os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if p]
        if str(lib) not in paths:
            os.environ['LD_LIBRARY_PATH'] = os.pathsep.join([str(lib), *paths])
        from gimbal_fsmc.msg import ControllerState
        origin = pathlib.Path(sys.modules['gimbal_fsmc'].__file__).resolve()
        if site.resolve() not in origin.parents:
            raise RuntimeError(f'gimbal_fsmc imported from {origin}, not from the package build {site}')
        _CLASS = ControllerState
    return _CLASS


def point_at_class():
    """`gimbal_fsmc.action.PointAt` from the package build (after the same
    loading as `controller_state_class`)."""
    controller_state_class()
    from gimbal_fsmc.action import PointAt
    return PointAt


def controller_state_type():
    """The class to subscribe to ~/state with (`raw=True` or not)."""
    return controller_state_class()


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
    print(build_package(verbose=True))
