# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Every signal of a bag, read with rosbags (a third-party reader), by topic and name.

``python test/data/signals_of.py BAG > test/data/default_run.json`` wrote the reference
of today's default run (``axis-sim run --mode pure``) before issue 13 restructured the
model: for each signal, its stamps and the sha256 of its float64 values in stamp order (also
without the first or the last value, to compare a signal moved by one stamp).
"""

import hashlib
import json
import sys

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

FIELDS = ('position', 'velocity', 'effort')


def signals(bag) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``'topic:signal'`` -> (stamps in ns, values), for every JointState signal of ``bag``.

    A signal's value is the one of its message's three arrays that is not NaN.  The
    machine's ``/joint_states`` (each joint in all three arrays, the slide signals of
    ``load/torques`` again) is not a topic of signals.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    rows: dict[str, tuple[list, list]] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            if connection.msgtype != 'sensor_msgs/msg/JointState' or \
                    connection.topic == '/joint_states':
                continue
            msg = store.deserialize_cdr(raw, connection.msgtype)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            for i, name in enumerate(msg.name):
                value = next((float(getattr(msg, f)[i]) for f in FIELDS
                              if not np.isnan(getattr(msg, f)[i])), float('nan'))
                stamps, values = rows.setdefault(f'{connection.topic}:{name}', ([], []))
                stamps.append(stamp)
                values.append(value)
    return {key: (np.array(s, dtype=np.int64), np.array(v, dtype=np.float64))
            for key, (s, v) in rows.items()}


def digest(values: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(values, dtype='<f8').tobytes()).hexdigest()


def summary(bag) -> dict[str, dict]:
    return {key: {'first_stamp_ns': int(s[0]), 'last_stamp_ns': int(s[-1]), 'count': len(s),
                  'sha256': digest(v), 'sha256_without_first': digest(v[1:]),
                  'sha256_without_last': digest(v[:-1])}
            for key, (s, v) in sorted(signals(bag).items())}


if __name__ == '__main__':
    json.dump(summary(sys.argv[1]), sys.stdout, indent=1, sort_keys=True)
    print()
