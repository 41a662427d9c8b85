# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What each node declares besides the machine's parameters, as plain data (no rclpy).

The nodes declare these (nodes/parameters.py turns them into ROS descriptors); the runner
and ``axis-sim run --mode pure`` check ``--ros-param`` and a run's ``config.yaml`` against
them, which needs no ROS installed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..bag.writer import COMPRESSION, DEFAULT_CHUNK_STEPS, MAX_CHUNK_STEPS
from ..interface.topics import OBSERVERS, PARTICIPANTS
from ..model.params import shown


@dataclass(frozen=True)
class NodeParameter:
    """A read-only node parameter that is not the machine's (a timeout, the bag's file).

    Each node declares its own from its table here, which the runner and the command line
    read too, so ``--ros-param`` is checked against what the nodes really declare.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    constraints: str = ''

    def checked(self, value: Any) -> Any:
        """``value`` as the declared type (an integer taken for a double); TypeError if not."""
        kind = type(self.default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if kind is list and isinstance(value, list) and all(isinstance(v, str) for v in value):
            return value
        if type(value) is not kind or kind is list:
            raise TypeError(f'expected {TYPE_NAMES[kind]}, got {shown(value)}')
        return value


TYPE_NAMES = {float: 'a floating-point number', int: 'an integer', str: 'a string',
              bool: 'true or false', list: 'a list of strings'}


START_ALLOWANCE = 30.0
"""Wall time [s] a node waiting for peers gets on top of ``peer_timeout`` before step 1:
the nodes may be started by hand one after another, and discovery is slow under load."""
PEER_TIMEOUT = NodeParameter(
    'peer_timeout', 8.0, 'wall time without a step after which the node gives up, naming '
    'what it waits for (the clock reports a silent participant sooner) [s]; '
    f'{START_ALLOWANCE:g} s more at the start', 0.1, 3600.0)
"""A host's and the recorder's."""
RECORDER_LAG = 8
"""Steps an observer (the recorder) may trail the clock: well inside the QoS depth."""

HOST_PARAMETERS = (NodeParameter('diagnostics_period', 100,
                                 'steps between two /diagnostics publications [step]', 1,
                                 10 ** 9),
                   PEER_TIMEOUT)
"""A host's own parameters besides the machine's."""
CLOCK_PARAMETERS = (
    NodeParameter('participants', list(PARTICIPANTS), 'node names that must report every step'),
    NodeParameter('observers', list(OBSERVERS), 'node names that must report every step but '
                  f"may trail by {RECORDER_LAG} steps (the recorder); [''] for none"),
    NodeParameter('participant_timeout', 2.0,
                  'wall time a participant may take for one step [s]'),
    NodeParameter('startup_timeout', 30.0,
                  'wall time allowed for every participant to start and take step 1, and '
                  'for the observers the last step (the recorder closes the bag) [s]'))
"""The clock's own parameters besides the run settings."""
RECORDER_PARAMETERS = (
    NodeParameter('output', '', 'bag directory to write (default: axis_bag_<date-time>)'),
    NodeParameter('compression', 'zstd', 'MCAP chunk compression',
                  constraints=', '.join(COMPRESSION)),
    NodeParameter('chunk_steps', DEFAULT_CHUNK_STEPS,
                  'steps per MCAP chunk, flushed to disk when full [step]', 1, MAX_CHUNK_STEPS),
    NodeParameter('stats_file', '', 'JSON file for the stepping wall time and counts (optional)'),
    NodeParameter('axes', [''], "a machine's axes, each recorded in its namespace /<axis> "
                  '(docs/axes.md): its name, then its optional modules, space-separated; '
                  "[''] for the one axis of the recorder's namespace"),
    NodeParameter('robot_description', '', "the machine's URDF, published on "
                  '/robot_description and recorded (docs/machine3d.md); empty: written from '
                  "the recorder's own parameters for each of its axes"),
    PEER_TIMEOUT)
"""The recorder's own parameters besides the run settings."""
