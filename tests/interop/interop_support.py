"""Helpers for the interop suite: our nodes as subprocesses, an rclpy peer
spinning in a background thread, and polling waits with readable failures.

Every wait is "poll a condition until a deadline"; nothing sleeps and hopes.
"""

from __future__ import annotations

import ctypes
import math
import os
import pathlib
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
from rclpy.signals import SignalHandlerOptions

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
BIN = ROOT / 'target' / 'release'
JOINTS = ['azimuth_joint', 'roll_joint', 'pitch_joint']
PARAM_SERVICES = ['describe_parameters', 'get_parameter_types', 'get_parameters',
                  'list_parameters', 'set_parameters', 'set_parameters_atomically']

# DiagnosticStatus levels.
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def reliable(depth: int = 10) -> QoSProfile:
    """rclpy's default profile (what `create_subscription(..., 10)` gives)."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)


def best_effort(depth: int = 5) -> QoSProfile:
    """Same as rclpy's qos_profile_sensor_data, with a chosen depth."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)


class WaitTimeout(AssertionError):
    pass


def wait_for(cond: Callable[[], Any], timeout: float, what: str,
             detail: Optional[Callable[[], str]] = None, period: float = 0.01):
    """Polls `cond()` until it returns a truthy value (returned) or `timeout` s pass."""
    deadline = time.monotonic() + timeout
    while True:
        r = cond()
        if r:
            return r
        if time.monotonic() >= deadline:
            msg = f'timed out after {timeout:.1f} s waiting for {what}'
            try:
                load = os.getloadavg()[0]
                cores = os.cpu_count() or 1
                msg += f' (load average {load:.1f} on {cores} cores{"; overloaded" if load > 2 * cores else ""})'
            except OSError:
                pass
            if detail is not None:
                try:
                    msg += f'\n  last seen: {detail()}'
                except Exception as e:  # a detail must never hide the timeout
                    msg += f'\n  (detail failed: {e!r})'
            raise WaitTimeout(msg)
        time.sleep(period)


def level_of(status) -> int:
    """DiagnosticStatus.level as int (rclpy gives `byte` fields as bytes)."""
    lv = status.level
    return lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv)


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def all_finite(xs) -> bool:
    return all(math.isfinite(x) for x in xs)


def _die_with_parent():
    # PR_SET_PDEATHSIG = 1: the node gets SIGTERM if the test process dies,
    # so a crashed or killed pytest never leaves DDS participants behind.
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)


RT_PRIORITY = int(os.environ.get('INTEROP_RT_PRIORITY', '10'))


def _realtime_child(priority: int = RT_PRIORITY):
    """preexec for real-time loops: SCHED_RR (as a control loop is deployed), else nice -10, else as is.

    Keeps unrelated load on the machine (builds) from adding scheduling
    latency to the loop under test. The kernel's RT throttling
    (sched_rt_runtime_us) still leaves CPU to everything else.
    """
    _die_with_parent()
    if RT_PRIORITY > 0 and priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
            return
        except (OSError, AttributeError):
            pass
    try:
        os.nice(-10)
    except OSError:
        pass


class NodeProcess:
    """One of our binaries, started with `--ros-args ...`; output to a log file."""

    def __init__(self, binary: str, ros_args: list[str], domain_id: int,
                 extra_env: Optional[dict] = None, raw_args: Optional[list[str]] = None,
                 program: Optional[list[str]] = None, realtime: bool | int = False):
        self.binary = binary
        if program is None:
            path = BIN / binary
            if not path.exists():
                raise FileNotFoundError(f'{path} missing: build with `cargo build --release --bins`')
            program = [str(path)]
        self.args = program + (raw_args if raw_args is not None else ['--ros-args', *ros_args])
        env = dict(os.environ)
        for k in ('RUST_LOG', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY'):
            env.pop(k, None)
        env.update(ROS_DOMAIN_ID=str(domain_id), ROS_DISTRO='kilted')
        if extra_env:
            env.update(extra_env)
        self.log = tempfile.NamedTemporaryFile(prefix=f'{binary}-', suffix='.log', delete=False)
        self.started = time.monotonic()
        self.proc = subprocess.Popen(self.args, env=env, stdin=subprocess.DEVNULL, stdout=self.log,
                                     stderr=subprocess.STDOUT,
                                     preexec_fn=self._preexec(realtime))
        self.returncode: Optional[int] = None

    @staticmethod
    def _preexec(realtime):
        """`realtime`: False, True (RT_PRIORITY) or an RR priority (1..99)."""
        if realtime is False:
            return _die_with_parent
        prio = RT_PRIORITY if realtime is True else int(realtime)
        return lambda: _realtime_child(prio)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        try:
            return pathlib.Path(self.log.name).read_text(errors='replace')
        except OSError:
            return ''

    def tail(self, n: int = 25) -> str:
        return '\n'.join(self.output().splitlines()[-n:])

    def wait_exit(self, timeout: float) -> Optional[int]:
        try:
            self.returncode = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        return self.returncode

    def stop(self, timeout: float = 5.0) -> Optional[int]:
        """SIGINT, then wait; SIGKILL if it does not exit. Returns the exit code
        of a clean exit, None if it had to be killed."""
        if self.proc.poll() is not None:
            self.returncode = self.proc.returncode
            return self.returncode
        self.proc.send_signal(signal.SIGINT)
        rc = self.wait_exit(timeout)
        if rc is None:
            self.proc.kill()
            self.proc.wait(timeout=5)
            self.returncode = None
        return rc

    def describe(self) -> str:
        state = 'running' if self.alive() else f'exited with {self.proc.returncode}'
        return f'{self.binary} (pid {self.pid}, {state}): {" ".join(self.args[1:])}'

    def close(self):
        try:
            os.unlink(self.log.name)
        except OSError:
            pass


@dataclass
class Recorder:
    """Messages of one subscription: (monotonic receive time, message) pairs."""
    topic: str
    items: list = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)
    sub: Any = None
    node: Any = None

    def add(self, msg):
        t = time.monotonic()
        with self.lock:
            self.items.append((t, msg))

    def snapshot(self) -> list:
        with self.lock:
            return list(self.items)

    def msgs(self) -> list:
        return [m for _, m in self.snapshot()]

    def since(self, t0: float) -> list:
        return [m for t, m in self.snapshot() if t >= t0]

    def count(self) -> int:
        with self.lock:
            return len(self.items)

    def last(self):
        with self.lock:
            return self.items[-1][1] if self.items else None

    def clear(self):
        with self.lock:
            self.items.clear()

    def wait_count(self, n: int, timeout: float, what: Optional[str] = None) -> list:
        wait_for(lambda: self.count() >= n, timeout, what or f'{n} messages on {self.topic}',
                 lambda: f'{self.count()} received; {self.graph()}')
        return self.msgs()

    def graph(self) -> str:
        """What the peer's middleware knows of the topic: the publishers in
        its graph and those matched with this subscription (a timeout with
        none in the graph is a discovery failure; one with a publisher in the
        graph but none matched, a failed endpoint match)."""
        if self.sub is None or self.node is None:
            return 'no graph'
        try:
            pubs = self.node.get_publishers_info_by_topic(self.topic)
            seen = ', '.join(f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in pubs) or 'none'
            return f'publishers in the graph: {seen}; matched: {self.sub.get_publisher_count()}'
        except Exception as e:  # a diagnosis must never hide the failure
            return f'graph unavailable: {e!r}'

    def wait_match(self, pred: Callable[[Any], bool], timeout: float, what: str, t0: float = 0.0):
        """Waits for a message received at or after `t0` matching `pred`; returns it."""
        def find():
            for t, m in self.snapshot():
                if t >= t0 and pred(m):
                    return (m,)
            return None
        return wait_for(find, timeout, what,
                        lambda: f'{self.count()} messages, last {self.last()!r:.600}; {self.graph()}')[0]


class FileRecord:
    """Reads, incrementally, a record file written by relay.py (`record=` items)."""

    def __init__(self, path):
        self.path = pathlib.Path(path)
        self.offset = 0
        self.rest = b''
        self.items: list[bytes] = []

    def msgs(self) -> list:
        try:
            with open(self.path, 'rb') as f:
                f.seek(self.offset)
                data = f.read()
        except FileNotFoundError:
            return self.items
        self.offset += len(data)
        buf = self.rest + data
        i = 0
        while len(buf) - i >= 4:
            n = int.from_bytes(buf[i:i + 4], 'little')
            if len(buf) - i - 4 < n:
                break
            self.items.append(buf[i + 4:i + 4 + n])
            i += 4 + n
        self.rest = buf[i:]
        return self.items

    def count(self) -> int:
        return len(self.msgs())

    def last(self):
        m = self.msgs()
        return m[-1] if m else None


class Peer:
    """An rclpy node in its own context (own ROS_DOMAIN_ID), spun by a background thread."""

    def __init__(self, domain_id: int, name: str = 'interop_peer'):
        self.domain_id = domain_id
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._errors: list[BaseException] = []
        self._thread = threading.Thread(target=self._spin, name='rclpy-spin', daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.02)
            except Exception as e:  # surfaced by check_errors()
                if self._stop.is_set():
                    break
                self._errors.append(e)
                if len(self._errors) > 20:
                    break

    def check_errors(self):
        if self._errors:
            raise AssertionError(f'rclpy callbacks raised: {self._errors[:3]!r}')

    def now_msg(self):
        return self.node.get_clock().now().to_msg()

    def record(self, msg_type, topic: str, qos, raw: bool = False, **kw) -> Recorder:
        rec = Recorder(topic)
        rec.sub = self.node.create_subscription(msg_type, topic, rec.add, qos, raw=raw, **kw)
        rec.node = self.node
        return rec

    def publisher(self, msg_type, topic: str, qos):
        return self.node.create_publisher(msg_type, topic, qos)

    def every(self, period_s: float, fn: Callable[[], None]):
        """A timer running `fn` in the spin thread; cancel with `.cancel()`."""
        return self.node.create_timer(period_s, fn)

    def call(self, client, request, timeout: float = 5.0, what: str = 'service'):
        wait_for(lambda: client.service_is_ready(), timeout, f'{what} to be available')
        fut = client.call_async(request)
        return self.result(fut, timeout, what)

    def result(self, fut, timeout: float, what: str):
        wait_for(fut.done, timeout, f'response from {what}')
        exc = fut.exception()
        if exc is not None:
            raise AssertionError(f'{what} failed: {exc!r}')
        return fut.result()

    # Graph helpers.
    def nodes(self) -> set:
        return set(self.node.get_node_names_and_namespaces())

    def topics(self) -> dict:
        return {n: list(t) for n, t in self.node.get_topic_names_and_types()}

    def services(self) -> dict:
        return {n: list(t) for n, t in self.node.get_service_names_and_types()}

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        try:
            self.node.destroy_node()
        except Exception:
            pass
        try:
            rclpy.shutdown(context=self.ctx)
        except Exception:
            pass


def wait_graph(peer: Peer, timeout: float, what: str, cond: Callable[[Peer], bool], detail: Callable[[Peer], str]):
    return wait_for(lambda: cond(peer), timeout, what, lambda: detail(peer), period=0.05)


def align(a: list, b: list, key_a=lambda x: x, key_b=lambda x: x, max_shift: int = 200, min_overlap: int = 20):
    """Finds the shift d such that key_a(a[i]) == key_b(b[i + d]) for all overlapping i.

    Both sequences are one message per control step, subscribed at slightly
    different moments; returns (d, overlap) or None if no shift makes them equal.
    """
    ka = [key_a(x) for x in a]
    kb = [key_b(x) for x in b]
    best = None
    for d in range(-max_shift, max_shift + 1):
        lo = max(0, -d)
        hi = min(len(ka), len(kb) - d)
        n = hi - lo
        if n < min_overlap:
            continue
        if all(ka[i] == kb[i + d] for i in range(lo, hi)):
            if best is None or n > best[1]:
                best = (d, n)
    return best


class Feeder:
    """Publishes a message built by `make(t_s)` every `period_s` from the spin thread.

    `t_s` is the time since the feeder started. Records (stamp_ns, monotonic
    publish time) of what it sent when the message has a header.
    """

    def __init__(self, peer: Peer, msg_type, topic: str, qos, period_s: float, make: Callable[[Any, float], None],
                 stamp: Optional[Callable[[], Any]] = None):
        self.peer = peer
        self.pub = peer.publisher(msg_type, topic, qos)
        self.msg_type = msg_type
        self.make = make
        self.stamp = stamp or peer.now_msg
        self.t0 = time.monotonic()
        self.sent: list[tuple[int, float]] = []
        self.lock = threading.Lock()
        self.timer = peer.every(period_s, self._tick)

    def _tick(self):
        m = self.msg_type()
        t = time.monotonic()
        if hasattr(m, 'header'):
            m.header.stamp = self.stamp()
        self.make(m, t - self.t0)
        self.pub.publish(m)
        if hasattr(m, 'header'):
            with self.lock:
                self.sent.append((stamp_ns(m.header.stamp), t))

    def stamps(self) -> set:
        with self.lock:
            return {s for s, _ in self.sent}

    def last_sent(self) -> Optional[tuple[int, float]]:
        with self.lock:
            return self.sent[-1] if self.sent else None

    def stop(self):
        """Stops publishing; returns (stamp_ns, monotonic time) of the last message sent."""
        self.timer.cancel()
        # The timer callback may be running right now in the spin thread: wait
        # until no new message appears for a few periods.
        n = -1
        def settled():
            nonlocal n
            with self.lock:
                cur = len(self.sent)
            done = cur == n
            n = cur
            return done
        wait_for(settled, 2.0, 'the feeder to stop', period=0.02)
        self.peer.node.destroy_timer(self.timer)
        return self.last_sent()

    def destroy(self):
        self.stop()
        self.peer.node.destroy_publisher(self.pub)


def imu_maker(rate_xyz: Callable[[float], tuple] | tuple):
    def make(m, t):
        x, y, z = rate_xyz(t) if callable(rate_xyz) else rate_xyz
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = float(x), float(y), float(z)
        m.orientation_covariance[0] = -1.0
    return make


def joint_state_maker(names=None):
    def make(m, t):
        m.name = list(names or JOINTS)
        m.position = [0.0] * len(m.name)
        m.velocity = [0.0] * len(m.name)
    return make


def vector_maker(v=(0.0, 0.0, 0.0)):
    def make(m, t):
        m.vector.x, m.vector.y, m.vector.z = (float(a) for a in v)
    return make


class KnownIssue(AssertionError):
    """The failing expectation of an xfail test (xfail(raises=KnownIssue)): any other
    failure of such a test (a timeout, an error) is reported as a real failure."""


def expect(cond: bool, msg: str):
    if not cond:
        raise KnownIssue(msg)
