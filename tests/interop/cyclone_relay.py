"""A relay on Eclipse Cyclone DDS (its Python binding, no ROS): copies
messages from one ROS 2 topic to another, as relay.py does with rclpy.

    cyclone_relay.py ITEM [ITEM ...]
      ITEM = pkg/msg/Type:SRC:DST:QOS        relay SRC -> DST
      QOS  = reliable | best_effort          (keep last 10 | 5, volatile, as relay.py)

Types: those of cyclone_types.TYPES. Runs in its own process on
ROS_DOMAIN_ID, on `lo`; forwards from Cyclone's listener threads. Prints
`ready` once every route's reader and writer exist and, on SIGINT/SIGTERM,
one line of message counts per route (`SRC COUNT`).
"""

import signal
import sys
import threading

from cyclonedds.core import Listener, Policy, Qos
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


class Forward(Listener):
    def __init__(self, writer, counts, src):
        super().__init__()
        self.writer, self.counts, self.src = writer, counts, src

    def on_data_available(self, reader):
        for s in reader.take(N=64):
            # Disposals and unregistrations (a writer went away) carry no data.
            if isinstance(s, InvalidSample):
                continue
            self.writer.write(s)
            self.counts[self.src] += 1


def main(argv: list[str]) -> int:
    dp = participant()
    counts: dict[str, int] = {}
    keep = []
    for route in argv:
        type_spec, src, dst, q, *_ = route.split(':')
        if type_spec not in TYPES:
            raise SystemExit(f'cyclone_relay.py: no Cyclone type for {type_spec!r} (known: {sorted(TYPES)})')
        t = TYPES[type_spec]
        w = DataWriter(dp, Topic(dp, dds_topic(dst), t), qos=qos(q))
        counts[src] = 0
        r = DataReader(dp, Topic(dp, dds_topic(src), t), qos=qos(q), listener=Forward(w, counts, src))
        keep += [w, r]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print('ready', flush=True)
    while not stop.wait(0.1):
        pass
    for src, n in counts.items():
        print(f'{src} {n}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
