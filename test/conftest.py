# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""DDS isolation for every test: its own domain, discovery on localhost only, and a check
that every process the test started has ended."""

import contextlib
import glob
import itertools
import json
import os
import random
import subprocess
import sys
import threading
import uuid
from pathlib import Path

import numpy as np
import pytest

# Every process started by this session inherits the marker, even one orphaned later;
# pytest-xdist's workers inherit it from the controller, so they are one session.
SESSION = os.environ.setdefault('AXIS_TEST_SESSION', uuid.uuid4().hex)
# Domains 1-101: the range ROS 2 documents as safe on Linux (higher ones collide with the
# ephemeral ports).  A random start keeps concurrent sessions apart; the session's workers
# share it and worker w of n cycles through the offsets w, w + n, w + 2n ... below 101,
# so no two tests running at once in one session share a domain.
_START = int(os.environ.setdefault('AXIS_TEST_DOMAIN_START',
                                   str(random.SystemRandom().randrange(101))))
_WORKER = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0').removeprefix('gw'))
_WORKERS = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
_domains = ((_START + _WORKER + _WORKERS * (i % (101 // _WORKERS))) % 101 + 1
            for i in itertools.count())


@pytest.fixture(autouse=True)
def isolated_dds(monkeypatch):
    domain = next(_domains)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield domain
    assert_none_left(domain)


@pytest.fixture
def second_domain(isolated_dds):
    """Another domain of this test's own, for a second run beside the test's domain."""
    domain = next(_domains)
    yield domain
    assert_none_left(domain)


def assert_none_left(domain: int) -> None:
    leftovers = processes_in_domain(domain)
    assert not leftovers, f'processes left running in domain {domain}: {leftovers}'


def processes_in_domain(domain: int) -> list[int]:
    """PIDs (other than ours) of this session whose environment has ROS_DOMAIN_ID=domain."""
    found = []
    needle = f'ROS_DOMAIN_ID={domain}'.encode()
    marker = f'AXIS_TEST_SESSION={SESSION}'.encode()
    for pid in os.listdir('/proc'):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            with open(f'/proc/{pid}/environ', 'rb') as f:
                env = f.read().split(b'\0')
            with open(f'/proc/{pid}/stat', 'rb') as f:
                zombie = f.read().split(b') ')[-1][:1] == b'Z'
        except OSError:
            continue
        if needle in env and marker in env and not zombie:
            found.append(int(pid))
    return found


def python_under_c_locale(code: str, *argv: str) -> tuple[int, str, str]:
    """``python -c CODE ARGV`` of this source tree under the C locale (no UTF-8 mode nor
    coercion, so open() without an encoding would decode ASCII): (status, stdout, stderr)."""
    root = str(Path(__file__).parents[1])
    env = {**os.environ, 'LC_ALL': 'C', 'PYTHONUTF8': '0', 'PYTHONCOERCECLOCALE': '0',
           'PYTHONPATH': root}
    done = subprocess.run([sys.executable, '-c', code, *argv], env=env, cwd=root,
                          capture_output=True, text=True, timeout=60)
    return done.returncode, done.stdout, done.stderr


def pure_machine_run(root, machine_text: str):
    """``root/run``: a pure run of the machine file ``machine_text`` (``root/xy.yaml``)."""
    from axis_drive_ros import cli
    (root / 'xy.yaml').write_text(machine_text, encoding='utf-8')
    run = root / 'run'
    assert cli.main(['run', '--mode', 'pure', '--machine', str(root / 'xy.yaml'),
                     '--out', str(run), '--quiet', '--no-plots']) == 0
    return run


def recorded_steps(parent, out: str = 'run') -> int:
    """Steps the recorder of a CLI run ``--out parent/out`` has written so far (its stats file)."""
    for path in glob.glob(str(parent / f'{out}.partial-*' / 'recorder.stats.json')):
        try:
            with open(path, encoding='utf-8') as f:
                return json.load(f)['steps']
        except (OSError, ValueError):
            pass
    return 0


TEST_DIR = os.path.dirname(os.path.abspath(__file__))

# The files that took longest in a clean-clone suite (pytest --durations=0, summed per
# file), longest first.  make test hands files to its xdist workers in collection order
# (--dist loadfile --no-loadscope-reorder): long files first, so that what a worker may
# end up running alone at the end is short.  xdist's default order, by number of tests,
# put the long files of one or two tests that start nodes last.  Only the order: a file
# missing here runs after these, in its usual place.
LONGEST_FIRST = (
    'nodes/test_node_death.py', 'test_output.py', 'test_without_ros.py',
    'test_contour_run.py', 'nodes/test_modes.py', 'nodes/test_participant.py',
    'nodes/test_isolation.py', 'nodes/test_replay_as_nodes.py', 'analysis/test_identify.py',
    'nodes/test_by_hand.py', 'nodes/test_signals.py', 'analysis/test_compliance.py',
    'model/test_reference.py', 'nodes/test_parameters.py', 'test_ros_param.py',
    'nodes/test_recorder.py', 'nodes/test_clash.py', 'test_replay_as.py',
    'analysis/test_study_dask.py', 'analysis/test_study.py', 'nodes/test_axes_modes.py',
    'nodes/test_liveness.py', 'test_cutting.py', 'nodes/test_bad_messages.py',
    'nodes/test_shm.py', 'nodes/test_overrides.py', 'model/test_energy.py',
    'test_cli_property.py', 'test_colcon.py', 'nodes/test_node_params.py',
    'model/test_torque_and_emf_constants.py', 'nodes/test_diagnostics.py',
)


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(  # stable: a file's tests keep their order
        os.path.relpath(item.path, TEST_DIR), len(rank)))


@pytest.fixture
def faulty_nodes(monkeypatch):
    """The runner builds (in-process) and starts (processes) the nodes of test/faults.py,
    which take the ``inject_*`` parameters the installed nodes do not have."""
    import faults

    from axis_drive_ros import runner
    monkeypatch.setattr(runner, 'node_command', faults.command)
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
        p for p in (TEST_DIR, os.environ.get('PYTHONPATH')) if p))
    for (module, name), klass in faults.FAULTY.items():
        monkeypatch.setattr(module, name, klass)


SIDE_OBSERVER = 'side_node'
"""The name a side node reports ``lockstep/done`` under, to hold back the run's start."""


def waiting_for_side_node() -> dict:
    """Node parameters for a run whose start barrier also waits for a side node."""
    return {'lockstep_clock': {'observers': ['recorder', SIDE_OBSERVER]}}


def run_beside(machine, out: str, target, *args, join_timeout: float = 30):
    """``runner.run_processes(machine, out)``, its start barrier waiting for a side node,
    with ``target(*args, stop)`` in a thread beside it: ``stop`` is set and the thread
    joined when the run ends, however it ends.  The run's trace."""
    from axis_drive_ros import runner
    stop = threading.Event()
    thread = threading.Thread(target=target, args=(*args, stop))
    thread.start()
    try:
        return runner.run_processes(machine, out, extra_params=waiting_for_side_node())
    finally:
        stop.set()
        thread.join(timeout=join_timeout)


def join_start_barrier(node, executor, ready, machine, stop) -> bool:
    """Spin until ``ready()``, then report to the clock as an observer that has done the
    run's last step: step 1 waits for this report, nothing after it does.  False if
    ``stop`` is set first (the run has ended)."""
    from std_msgs.msg import Header

    from axis_drive_ros.interface.stamps import step_nanoseconds
    from axis_drive_ros.interface.topics import DONE_TOPIC
    from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS
    pub = node.create_publisher(Header, f'/x_axis/{DONE_TOPIC}', LOCKSTEP_QOS)
    while not ready():
        if stop.is_set():
            return False
        executor.spin_once(timeout_sec=0.05)
    report = Header(frame_id=SIDE_OBSERVER)
    report.stamp.sec, report.stamp.nanosec = divmod(
        machine.run.steps * step_nanoseconds(machine.run.exchange_period), 10 ** 9)
    pub.publish(report)   # transient-local: the clock gets it whenever it matches
    return True


@pytest.fixture
def side_node():
    """``with side_node(name) as (node, executor, clock_step):`` a node in its own rclpy
    context and executor, for a test thread that acts beside a run; ``clock_step()`` is the
    latest step seen on /clock (-1 before the first; always -1 with ``clock=False``, which
    spares the run a slow reader of every step)."""
    return _side_node


@contextlib.contextmanager
def _side_node(name, clock=True):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from axis_drive_ros.nodes.lockstep import CLOCK_QOS
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node(name, context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        seen = [-1]
        if clock:   # transient-local, as the clock offers it: step 0 even if matched late
            node.create_subscription(Clock, '/clock', lambda m: seen.__setitem__(
                0, (m.clock.sec * 10 ** 9 + m.clock.nanosec) // 1_000_000), CLOCK_QOS)
        try:
            yield node, executor, lambda: seen[0]
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def assert_bit_identical():
    """Check that two Traces hold the same signals with the same bits at every step."""
    return _assert_bit_identical


def _assert_bit_identical(a, b):
    assert a.outputs.keys() == b.outputs.keys()
    for module in a.outputs:
        assert list(a.outputs[module]) == list(b.outputs[module])
        for name, x in a.outputs[module].items():
            y = b.outputs[module][name]
            assert x.shape == y.shape, f'{module}.{name}'
            same = np.asarray(x, dtype=np.float64).view(np.uint64) == np.asarray(
                y, dtype=np.float64).view(np.uint64)
            assert same.all(), f'{module}.{name} differs first at step {np.argmin(same)}'
