"""An rclpy relay / recorder node: copies serialized messages from one topic to
another, or records them to a file.

    relay.py ITEM [ITEM ...]
      ITEM = pkg/msg/Type:SRC:DST:QOS[:lat]        relay SRC -> DST
           | record=pkg/msg/Type:SRC:QOS:PATH      append SRC's messages to PATH
      QOS  = reliable | best_effort

A record file is a sequence of (uint32 little-endian length, serialized
message) pairs, flushed every 20 ms (`interop_support.FileRecord` reads it).

Runs in its own process (ROS_DOMAIN_ID from the environment) so the test's
own recording does not share its interpreter lock, and spins rclpy's
EventsExecutor (C++) to keep the added latency low. Prints `ready` once every
route's subscription is created and, on SIGINT/SIGTERM, one line of message
counts per route (`SRC COUNT`) and, for routes marked `:lat` (messages with a
header stamped in wall time), `latency SRC p50 p99 max` in ms: the age of the
stamp when the message went through.
"""

from __future__ import annotations

import importlib
import signal
import struct
import sys
import threading
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions


def qos(name: str, depth: int | None = None) -> QoSProfile:
    rel = {'reliable': ReliabilityPolicy.RELIABLE, 'best_effort': ReliabilityPolicy.BEST_EFFORT}[name]
    return QoSProfile(depth=depth or (10 if name == 'reliable' else 5), reliability=rel,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)


def msg_class(spec: str):
    pkg, kind, name = spec.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def main(argv: list[str]) -> int:
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('interop_relay')
    counts: dict[str, int] = {}
    ages: dict[str, list] = {}
    keep = []
    files = []
    for route in argv:
        if route.startswith('record='):
            type_spec, src, q, path = route[len('record='):].split(':', 3)
            f = open(path, 'ab')
            files.append(f)

            def record(raw: bytes, f=f, src=src):
                f.write(struct.pack('<I', len(raw)))
                f.write(raw)
                counts[src] += 1
            counts[src] = 0
            keep.append(node.create_subscription(msg_class(type_spec), src, record, qos(q, 1000), raw=True))
            continue
        type_spec, src, dst, q, *opts = route.split(':')
        t = msg_class(type_spec)
        pub = node.create_publisher(t, dst, qos(q))
        counts[src] = 0
        lat = ages.setdefault(src, []) if 'lat' in opts else None

        def forward(raw: bytes, pub=pub, src=src, t=t, lat=lat):
            pub.publish(raw)
            counts[src] += 1
            if lat is not None:
                from rclpy.serialization import deserialize_message
                s = deserialize_message(raw, t).header.stamp
                lat.append(time.time_ns() - (s.sec * 1_000_000_000 + s.nanosec))
        keep.append(node.create_subscription(t, src, forward, qos(q), raw=True))
    try:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    except ImportError:  # older rclpy
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    if files:
        keep.append(node.create_timer(0.02, lambda: [f.flush() for f in files]))
    executor.add_node(node)
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()
        executor.wake() if hasattr(executor, 'wake') else None
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print('ready', flush=True)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.1)
    for f in files:
        f.close()
    for src, n in counts.items():
        print(f'{src} {n}', flush=True)
    for src, a in ages.items():
        a = sorted(a[len(a) // 10:])  # without the start-up transient
        if a:
            q = lambda f: a[min(len(a) - 1, int(f * len(a)))] / 1e6  # noqa: E731
            print(f'latency {src} {q(0.5):.2f} {q(0.99):.2f} {a[-1] / 1e6:.2f}', flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
