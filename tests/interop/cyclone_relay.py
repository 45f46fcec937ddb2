"""A relay on Eclipse Cyclone DDS (its Python binding, no ROS): copies
messages from one ROS 2 topic to another, as relay.py does with rclpy.

    cyclone_relay.py ITEM [ITEM ...]
      ITEM = pkg/msg/Type:SRC:DST:QOS[:lat]  relay SRC -> DST
      QOS  = reliable | best_effort          (keep last 10 | 5, volatile, as relay.py)

Types: those of cyclone_types.TYPES. Runs in its own process on
ROS_DOMAIN_ID, on `lo`; forwards from one loop on a WaitSet. Prints
`ready` once every route's reader and writer exist and, on SIGINT/SIGTERM,
one line of message counts per route (`SRC COUNT`) and, for routes marked
`:lat` (a header stamped in wall time), `latency SRC p50 p99 max` in ms.
"""

import signal
import sys
import threading
import time

from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader, InvalidSample
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from cyclone_types import TYPES, dds_topic, participant


def qos(name: str) -> Qos:
    if name == 'reliable':
        return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10),
                   Policy.Durability.Volatile)
    if name == 'best_effort':
        return Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5), Policy.Durability.Volatile)
    raise SystemExit(f'cyclone_relay.py: QOS must be reliable or best_effort, got {name!r}')


class Route:
    """One SRC -> DST copy, served from the main loop (not from Cyclone's
    receive thread: a Python listener there would hold back every packet
    behind it, and a loaded machine's backlog would turn into seconds of
    latency instead of dropped best-effort samples)."""

    def __init__(self, reader, writer, src, ages):
        self.reader, self.writer, self.src, self.ages = reader, writer, src, ages
        self.count = 0

    def forward(self):
        for s in self.reader.take(N=64):
            # Disposals and unregistrations (a writer went away) carry no data.
            if isinstance(s, InvalidSample):
                continue
            self.writer.write(s)
            self.count += 1
            if self.ages is not None:
                st = s.header.stamp
                self.ages.append(time.time_ns() - (st.sec * 1_000_000_000 + st.nanosec))


def main(argv: list[str]) -> int:
    dp = participant()
    ages: dict[str, list] = {}
    routes = []
    waitset = WaitSet(dp)
    for route in argv:
        type_spec, src, dst, q, *opts = route.split(':')
        if type_spec not in TYPES:
            raise SystemExit(f'cyclone_relay.py: no Cyclone type for {type_spec!r} (known: {sorted(TYPES)})')
        t = TYPES[type_spec]
        w = DataWriter(dp, Topic(dp, dds_topic(dst), t), qos=qos(q))
        lat = ages.setdefault(src, []) if 'lat' in opts else None
        r = DataReader(dp, Topic(dp, dds_topic(src), t), qos=qos(q))
        waitset.attach(ReadCondition(r, SampleState.NotRead | ViewState.Any | InstanceState.Any))
        routes.append(Route(r, w, src, lat))
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print('ready', flush=True)
    while not stop.is_set():
        waitset.wait(duration(milliseconds=100))
        for r in routes:
            r.forward()
    for r in routes:
        print(f'{r.src} {r.count}', flush=True)
    for src, a in ages.items():
        a = sorted(a[len(a) // 10:])  # without the start-up transient
        if a:
            print(f'latency {src} {a[len(a) // 2] / 1e6:.2f} {a[min(len(a) - 1, int(0.99 * len(a)))] / 1e6:.2f} '
                  f'{a[-1] / 1e6:.2f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
