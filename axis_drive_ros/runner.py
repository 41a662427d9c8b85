# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run the axis as ROS nodes, in separate processes or all in this one.

``processes`` starts each node as its own process, as ``ros2 launch`` would; ``in-process``
hosts them all on one executor.  Both give the pure scheduler's numbers bit for bit.  In
both the recorder writes the run's bag to ``WORKDIR/bag``, and the Trace returned is read
back from that bag: what the run's metrics and plots show is what the bag holds.  Given a
``sink``, the run is read back a chunk at a time into ``sink(chunk)`` instead, in bounded
memory for a run of any length, and only the stepping wall time is returned.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import re
import signal
import subprocess
import sys
import time

import yaml

from . import shm
from .interface import topics
from .model import system
from .model.machine import Machine
from .model.params import ParameterError

PARTICIPANTS = list(system.PARTICIPANTS)
OBSERVERS = list(system.OBSERVERS)
NODES = system.NODES
"""The nodes of every run; a run with an optional module has its node too (:func:`run_nodes`)."""
DEFAULT_NAMESPACE = '/x_axis'
BAG = 'bag'
RECORDER_STATS = 'recorder.stats.json'
SHM_SCAN_PERIOD = 0.2
"""Seconds between two looks at the shared-memory files the running nodes hold."""


class RunFailed(Exception):
    """A node failed; the message names it."""


class Interrupted(Exception):
    """The run was stopped by a signal (SIGINT, SIGTERM, SIGHUP); ``signum`` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class StopRequest:
    """The last stop signal received.

    Handlers only record it; the spin loops act on it between spins, never inside
    rclpy's C++ calls (an exception raised there is mangled).
    """

    signum: int | None = None

    @classmethod
    def check(cls) -> None:
        if cls.signum is not None:
            raise Interrupted(cls.signum)

    @classmethod
    def handler(cls, signum, frame) -> None:
        cls.signum = signum


SET_BY_THE_RUNNER = {'recorder': ('output', 'stats_file'),
                     system.CLOCK: ('participants', 'observers')}
"""Node parameters a run sets itself (its bag, the nodes it starts)."""


def run_participants(machine: Machine) -> list[str]:
    """The participants the clock waits for: the module hosts, the optional ones configured."""
    return PARTICIPANTS + list(machine.optional_modules())


def run_nodes(optional=()) -> tuple[str, ...]:
    """The nodes a run starts, in order: :data:`NODES` with the ``optional`` modules' hosts.

    A run starts those its machine has (``machine.optional_modules()``); the launch file
    starts all of them, and one without its module in the run exits at once (status 0).
    """
    return (*PARTICIPANTS, *optional, system.CLOCK, *OBSERVERS)


def node_parameter_table() -> dict[str, dict]:
    """Node -> {name: NodeParameter}: what each node declares besides the machine."""
    from .nodes import declarations as declared
    tables = {name: declared.HOST_PARAMETERS
              for name in (*PARTICIPANTS, *system.OPTIONAL_NODES)}
    tables.update(lockstep_clock=declared.CLOCK_PARAMETERS, recorder=declared.RECORDER_PARAMETERS)
    return {node: {p.name: p for p in table} for node, table in tables.items()}


def parse_node_params(assignments: list[str]) -> tuple[list[str], dict]:
    """``--ros-param NODE.NAME=VALUE`` strings -> (machine ``--set`` strings, node parameters).

    A machine parameter of the node is the same as ``--set NODE.NAME=VALUE``; any other
    name must be one the node declares, the value of its type (an integer is taken for a
    double).  ValueError, one line, for anything else.
    """
    from .model.machine import COMPONENT_SECTION, RUN
    machine_sets: list[str] = []
    params: dict = {}
    table = node_parameter_table() if assignments else {}
    for text in assignments or []:
        key, sep, raw = text.partition('=')
        node, dot, name = key.strip().partition('.')
        where = f'--ros-param {text}'
        if not sep or not dot or not name:
            raise ValueError(f'{where}: expected NODE.NAME=VALUE')
        if node not in table:
            raise ValueError(f"{where}: unknown node (one of {', '.join(table)})")
        component = name.partition('.')[0]
        if component == RUN:
            raise ValueError(f'{where}: the run settings are shared by every node; '
                             f'use --set {name}={raw}')
        if component in COMPONENT_SECTION:
            if COMPONENT_SECTION[component] != node:
                raise ValueError(f'{where}: {name} is a parameter of node '
                                 f"'{COMPONENT_SECTION[component]}'")
            machine_sets.append(f'{node}.{name}={raw}')
        else:
            params.setdefault(node, {})[name] = node_value(where, table[node], node, name, raw)
    return machine_sets, params


def node_value(where: str, declared: dict, node: str, name: str, raw: str):
    """The value of a node's own parameter, checked against its declaration."""
    from .model.params import unknown_key_hint
    if name not in declared:
        raise ValueError(f'{where}: {unknown_key_hint(name, declared)}')
    if name in SET_BY_THE_RUNNER.get(node, ()):
        raise ValueError(f'{where}: set by the run itself')
    try:
        value = yaml.safe_load(raw)
    except (yaml.YAMLError, ValueError):   # ValueError: an integer of > 4300 digits
        value = raw
    try:
        return declared[name].checked(value)
    except TypeError as err:
        raise ValueError(f'{where}: {err}') from None
    except OverflowError:                  # an integer too large for a double
        raise ValueError(f'{where}: too large for a floating-point number') from None


def node_params_in_file(path: str) -> dict:
    """The node parameters of a parameters file's ``/**/NODE`` sections (a run's config.yaml).

    The machine's own sections and the parameters a run sets itself are left out; an
    unknown name or a wrong type is a ValueError naming the file.  The file has been read
    as a machine already, so it is valid YAML.
    """
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f) or {}
    table = node_parameter_table()
    params: dict = {}
    for key, block in doc.items():
        node = str(key).rsplit('/', 1)[-1]
        if node not in table or not isinstance(block, dict):
            continue
        for name, value in (block.get('ros__parameters') or {}).items():
            if name in table[node] and name not in SET_BY_THE_RUNNER.get(node, ()):
                try:
                    params.setdefault(node, {})[name] = table[node][name].checked(value)
                except TypeError as err:
                    raise ValueError(f'{path}: {node}.{name}: {err}') from None
    return params


def config_text(machine: Machine, node_params: dict | None = None) -> str:
    """The machine's parameters file followed by a ``/**/NODE`` section per node given."""
    text = machine.to_yaml()
    for node, params in (node_params or {}).items():
        text += yaml.safe_dump({f'/**/{node}': {'ros__parameters': params}},
                               default_flow_style=None, sort_keys=False)
    return text


def write_params(machine: Machine, path: str, extra: dict | None = None,
                 participants=None) -> str:
    """The run's ROS 2 parameters file: the machine plus the clock's participants.

    ``participants`` default to :func:`run_participants`.
    """
    extra = dict(extra or {})
    participants = run_participants(machine) if participants is None else participants
    extra[system.CLOCK] = {'participants': list(participants), 'observers': OBSERVERS,
                           **extra.get(system.CLOCK, {})}
    with open(path, 'w', encoding='utf-8') as f:
        f.write(config_text(machine, extra))
    return path


def ros_args(params_file: str, namespace: str) -> list[str]:
    return ['--ros-args', '--params-file', params_file, '-r', f'__ns:={namespace}']


def stop_processes(procs: dict[str, subprocess.Popen], signum: int = signal.SIGINT,
                   grace: float = 3.0) -> None:
    """``signum`` to every child still running, then SIGKILL after ``grace``.

    ``signum`` is the runner's own stop signal (SIGINT when a node failed): the recorder's
    bag names the signal it was stopped by.
    """
    for p in procs.values():
        if p.poll() is None:
            try:
                os.killpg(p.pid, signum)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace
    for p in procs.values():
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


@contextlib.contextmanager
def stop_on_signals():
    """While a ROS run is going on, SIGINT, SIGTERM and SIGHUP request a clean stop.

    SIGHUP too: when the terminal goes, only the runner's process group gets it, and the
    nodes (in groups of their own) must not run on without it.
    """
    StopRequest.signum = None
    previous = {s: signal.signal(s, StopRequest.handler)
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def run_processes(machine: Machine, workdir: str, namespace: str = DEFAULT_NAMESPACE,
                  progress=None, extra_params: dict | None = None, log_dir: str | None = None,
                  sink=None, commands: dict[str, list[str]] | None = None):
    """Start every node (the recorder too) as its own process; return the recorded Trace.

    ``commands``: participant name -> the command that starts it instead of the stock node
    of that name (another name adds a participant the clock waits for), with the run's ROS
    arguments appended, ``-r __node:=NAME`` among them (see ``nodes/participant.py``).
    The recorder writes ``workdir/bag``; the Trace is read back from it.  On SIGINT,
    SIGTERM or SIGHUP every child gets the same signal (then SIGKILL after a grace period)
    and :class:`Interrupted` is raised, whatever the nodes' exit statuses (a node stopped
    by a signal exits 0).
    """
    with stop_on_signals():
        return _run_processes(machine, workdir, namespace, progress, extra_params, log_dir,
                              sink, commands or {})


def recorder_params(extra: dict | None, bag_dir: str, stats_file: str = '') -> dict:
    """``extra`` node parameters with the recorder's output (the run's bag) filled in."""
    out = {node: dict(params) for node, params in (extra or {}).items()}
    out.setdefault('recorder', {}).update(output=bag_dir, stats_file=stats_file)
    return out


def trace_from_bag(bag_dir: str, stepping_wall_time: float | None, sink=None):
    """The Trace of the bag the recorder wrote; RunFailed if the bag is not whole.

    With ``sink``, the bag's steps go to ``sink`` a chunk at a time and the stepping wall
    time is returned instead.
    """
    from .bag.reader import BagError, read_run
    try:
        run = read_run(bag_dir, sink) if sink else read_run(bag_dir)
    except BagError as err:
        raise RunFailed(f'recorder: {err}') from None
    if not run.complete:
        raise RunFailed(f'recorder: {run.problem}')
    if sink:
        return stepping_wall_time
    run.trace.stepping_wall_time = stepping_wall_time
    return run.trace


def read_stats(path: str) -> dict:
    """The recorder's stats file (steps written so far, stepping wall time at the end)."""
    try:
        with open(path, encoding='utf-8') as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def node_command(name: str) -> list[str]:
    """The command that runs node ``name`` (its executable's entry, with this interpreter)."""
    return [sys.executable, '-m', 'axis_drive_ros.nodes.entry', name]


def start_node(name: str, args: list[str], log, env: dict | None = None,
               command: list[str] | None = None) -> subprocess.Popen:
    """Start node ``name`` as its own process, output to the file ``log``.

    ``command`` starts it (default: its executable, :func:`node_command`).  The node leads
    its own process group, so a terminal's Ctrl-C reaches the runner alone (it forwards
    the stop), but stays in the runner's session: where the kernel
    groups scheduling by session (autogroup), a session per node would make each node its
    own scheduling group, preempted mid-step to share the cores among groups (about 20 %
    fewer steps/s on two cores).  No stdin: a background process group reading the
    terminal would be stopped.
    """
    return subprocess.Popen([*(command or node_command(name)), *args], env=env,
                            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                            process_group=0)


def _run_processes(machine, workdir, namespace, progress, extra_params, log_dir, sink,
                   commands):
    log_dir = log_dir or workdir
    stats = os.path.join(log_dir, RECORDER_STATS)
    extra = recorder_params(extra_params, os.path.join(workdir, BAG), stats)
    participants = run_participants(machine)
    added = [name for name in commands if name not in participants]
    params = write_params(machine, os.path.join(workdir, 'params.yaml'), extra,
                          participants + added)
    args = ros_args(params, namespace)
    starts = {name: (name, args + (['-r', f'__node:={name}'] if name in commands else []),
                     commands.get(name))
              for name in (*run_nodes(machine.optional_modules()), *added)}
    return launch(starts, workdir, log_dir, machine.run.steps, progress, sink)


def launch(starts: dict[str, tuple[str, list[str], list[str] | None]], workdir: str,
           log_dir: str, steps: int, progress, sink):
    """Start every node of ``starts`` as its own process, wait for them; the recorded Trace.

    ``starts``: key (the name in logs and errors) -> (node, its ROS arguments, the command
    that starts it instead of the stock node or None).  ``log_dir`` gets ``KEY.log`` per
    node (a ``/`` in the key as ``.``) and the recorder's stats; ``workdir`` has the bag.
    """
    stats = os.path.join(log_dir, RECORDER_STATS)
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    shm_locks: set[str] = set()   # the Fast DDS lock files the nodes held (see shm.py)
    scanned = [0.0]
    try:
        for key, (name, args, command) in starts.items():
            logs[key] = open(os.path.join(log_dir, f'{key.replace("/", ".")}.log'), 'w+',
                             encoding='utf-8')
            procs[key] = start_node(name, args, logs[key], command=command)

        def wait(timeout):   # the recorder rewrites its stats file at every chunk
            time.sleep(timeout)
            if time.monotonic() - scanned[0] >= SHM_SCAN_PERIOD:
                scanned[0] = time.monotonic()
                for p in procs.values():
                    shm_locks.update(shm.held_locks(p.pid))
            done = read_stats(stats).get('steps') if progress is not None else None
            if done:
                progress(done - 1)

        try:
            wait_for_processes(procs, logs, wait)
        except RunFailed as err:
            stop_processes(procs)  # the recorder closes the bag with every completed step
            raise RunFailed(f'{err}{recorded_note(workdir)}') from None
        result = trace_from_bag(os.path.join(workdir, BAG),
                                read_stats(stats).get('stepping_wall_time'), sink)
        if progress is not None:
            progress(steps)
        return result
    finally:
        stop_processes(procs, StopRequest.signum or signal.SIGINT)
        shm.remove_abandoned(shm_locks)   # what a node killed outright left in /dev/shm
        for f in logs.values():
            f.close()


def wait_for_processes(procs, logs, wait, exit_timeout: float = 10.0) -> None:
    """Until every node has exited 0; RunFailed naming the node whose failure came first.

    A node stopped by a signal the runner did not send (its last line says so) has failed
    too, though it exits 0.  A node's own failure is reported before the clock's (the clock
    failing is then a consequence: a participant it waited for is gone), and the clock's
    before that of a node the clock stopped (which may exit first: it is given a few seconds).
    """
    deadline = None
    first_failure = None
    while True:
        StopRequest.check()
        failed = [n for n, p in procs.items()
                  if p.poll() not in (None, 0) or p.poll() == 0 and stop_line(logs[n])]
        if failed:
            first_failure = first_failure or time.monotonic()
            name = min(failed, key=lambda n: failure_rank(n, logs[n]))
            if failure_rank(name, logs[name]) < 2 or time.monotonic() - first_failure > 5.0:
                raise RunFailed(describe_failure(name, procs, logs))
        running = [n for n, p in procs.items() if p.poll() is None]
        if not running:
            return
        if deadline is None and procs[system.CLOCK].poll() == 0:
            deadline = time.monotonic() + exit_timeout
        if deadline is not None and time.monotonic() > deadline:
            raise RunFailed(f'{running[0]}: did not exit after the run')
        wait(0.1)


def failure_rank(name: str, log) -> int:
    """How early a node's failure is reported: lowest first.

    -1: it found another run in the same domain and namespace (the cause of the rest),
    0: it failed on its own, 1: the clock gave up, 2: the clock stopped the node.
    """
    lines = log_lines(log)
    if any(topics.ANOTHER_RUN in line for line in lines):
        return -1
    if name == system.CLOCK:
        return 1
    return 2 if any(topics.CLOCK_STOPPED in line for line in lines) else 0


def log_lines(log) -> list[str]:
    """The lines a node has written to its log file so far."""
    log.flush()
    log.seek(0)
    return log.read().splitlines()


def recorded_note(workdir: str) -> str:
    """'; steps 0..N recorded' for the bag a failed run left, or '' when there is none."""
    from .bag.reader import BagError, inspect_run
    try:
        steps = inspect_run(workdir).steps
    except (BagError, OSError):
        return ''
    return f'; steps 0..{steps} recorded' if steps >= 0 else '; no step recorded'


STOP_LINE = re.compile(r'^\w+: stopped by SIG[A-Z]+$')


def stop_line(log) -> str | None:
    """The line in which a node said a signal stopped it (see ``nodes.lockstep.stopped``)."""
    return next((ln.strip() for ln in reversed(log_lines(log)) if STOP_LINE.match(ln.strip())),
                None)


def describe_failure(name: str, procs, logs) -> str:
    """One line naming the failed node and, for the clock, what it reported."""
    code = procs[name].poll()
    lines = [ln.strip() for ln in log_lines(logs[name]) if 'error' in ln.lower()]
    stop = stop_line(logs[name])
    if lines:
        detail = lines[-1]
    elif stop:
        detail = f'{stop}, not by the runner'
    elif code is not None and code < 0:
        detail = f'killed by {signal.Signals(-code).name}'
    elif code is not None and code - 128 in set(signal.Signals):
        detail = f'stopped by {signal.Signals(code - 128).name}'
    else:
        detail = f'exit status {code}'
    return f'node {name!r} failed (exit status {code}): {detail}'


def create_node(name: str, factory):
    """``factory()``; a bad parameter is a RunFailed naming the node, as in processes mode."""
    from rclpy.exceptions import ParameterException

    from .bag.writer import BagExists
    from .nodes.lockstep import one_line
    try:
        return factory()
    except (ParameterError, ParameterException, BagExists) as err:
        raise RunFailed(f'node {name!r} failed: {one_line(err)}') from None


def run_in_process(machine: Machine, workdir: str, namespace: str = DEFAULT_NAMESPACE,
                   progress=None, extra_params: dict | None = None, sink=None,
                   hosts: dict | None = None):
    """Host every node in this process on one EventsExecutor; return the recorded Trace.

    The recorder writes ``workdir/bag`` (closed, with what it holds, if the run fails); the
    Trace is read back from it.  ``hosts``: participant name -> the function making its
    node instead of the stock host.
    """
    with stop_on_signals():
        return _run_in_process(machine, workdir, namespace, progress, extra_params, sink,
                               hosts or {})


def _run_in_process(machine, workdir, namespace, progress, extra_params, sink, hosts):
    from .nodes.host import ModuleHost
    from .nodes.lockstep_clock import LockstepClock
    from .nodes.recorder import Recorder
    extra = recorder_params(extra_params, os.path.join(workdir, BAG))
    params = write_params(machine, os.path.join(workdir, 'params.yaml'), extra)
    factories = {**{p: functools.partial(ModuleHost, p) for p in run_participants(machine)},
                 system.CLOCK: LockstepClock, 'recorder': Recorder}   # it opens the bag
    factories.update(hosts)
    return host_nodes(ros_args(params, namespace),
                      {name: factories[name] for name in run_nodes(machine.optional_modules())},
                      progress, sink)


DELIVERIES_PER_TURN = 1000
"""Messages handed from node to node in-process between two turns of the executor, each
of which handles every event ready (timers, services, DDS messages: ``spin_once`` would
handle one): some 50 steps of a 3-axis machine, ~20-50 ms of wall time.  A turn costs
~0.1 ms even with no event; at 200 messages a turn that was 1.4 % of a 3-axis step."""


def host_nodes(args: list[str], factories: dict, progress, sink):
    """Host every node of ``factories`` here on one EventsExecutor; the recorded Trace.

    The lockstep's messages go from node to node in this process (:mod:`.nodes.intra_process`),
    and out on DDS for the ROS tools.

    ``factories``: key -> the function making the node, in the ROS session of the global
    ``args``, in order.  The keys name the nodes in errors; ``lockstep_clock`` and
    ``recorder`` are among them.
    """
    import rclpy
    from rclpy.experimental import EventsExecutor

    from .nodes import intra_process
    from .nodes.lockstep import ros_session
    with ros_session(args, signal_handlers=False), \
            intra_process.delivery(rclpy.get_default_context()) as delivery:
        nodes = {key: create_node(key, factory) for key, factory in factories.items()}
        delivery.start()
        clock, recorder = nodes[system.CLOCK], nodes['recorder']
        executor = EventsExecutor()
        for n in nodes.values():
            executor.add_node(n)
        try:
            shown = time.monotonic()
            while not clock.finished.done():
                if delivery.deliver(DELIVERIES_PER_TURN):   # then every event ready
                    executor.spin_until_future_complete(clock.finished, timeout_sec=0.0)
                else:   # nothing to hand over: wait for an event (one is handled)
                    executor.spin_once(timeout_sec=0.1)
                StopRequest.check()
                if progress is not None and time.monotonic() - shown >= 0.1:
                    shown = time.monotonic()
                    progress(recorder.k)
            if not clock.finished.result():
                raise RunFailed(f'node {"lockstep_clock"!r} failed: {clock.error}')
        except Interrupted as err:
            recorder.close(f'interrupted by {err}')
            raise
        except BaseException as err:
            recorder.close(f'run failed: {err}' if isinstance(err, RunFailed) else 'run failed')
            raise
        if progress is not None:
            progress(recorder.k)
        result = trace_from_bag(recorder.close(), recorder.stepping_wall_time, sink)
        for n in nodes.values():
            executor.remove_node(n)
            n.destroy_node()
        return result


MACHINE_NAMESPACE = '/'
"""The namespace of a machine's clock and recorder (docs/axes.md): its lockstep topics are
``/lockstep/...``, and every axis's hosts are remapped to them: one clock for all axes."""


def axis_remappings() -> list[tuple[str, str]]:
    """An axis node's grant and stop topics -> the machine's clock's.

    An optional module's node reports its steps on its axis's own ``lockstep/done``: the
    clock hears each axis's there (its report names the node, not the axis).
    """
    return [(topic, f'{MACHINE_NAMESPACE}{topic}') for topic in (topics.STEP_TOPIC,
                                                                 topics.STOP_TOPIC)]


def axis_remaps() -> list[str]:
    """:func:`axis_remappings` as ROS arguments."""
    return [arg for old, new in axis_remappings() for arg in ('-r', f'{old}:={new}')]


def write_axes_params(axes, workdir: str, extra: dict) -> tuple[str, dict[str, str]]:
    """The parameters files of a machine's run: the clock's and recorder's, each axis's.

    Each axis's hosts get their axis resolved into one ``/**`` section (``-p`` then wins,
    docs/axes.md); the clock gets the run settings and every axis's hosts as participants
    (``y_axis/drive``), the recorder the axes to record (``extra``: its output).
    """
    from .bag.definitions import axes_parameter
    from .interface.urdf import machine_urdf
    per_axis = {}
    for axis in axes.names:
        per_axis[axis] = os.path.join(workdir, f'params_{axis}.yaml')
        with open(per_axis[axis], 'w', encoding='utf-8') as f:
            f.write(config_text(axes[axis]))
    extra = {node: dict(p) for node, p in extra.items()}
    extra.setdefault('recorder', {})['axes'] = axes_parameter(axes.optional_modules())
    # Each axis's own parameters (its limits) in the URDF, as the pure run writes it.
    extra['recorder']['robot_description'] = machine_urdf(
        [(f'/{axis}', axes[axis]) for axis in axes.names])
    clock_machine = Machine.from_nested({'run': {'': axes.run.as_dict()}})
    return write_params(clock_machine, os.path.join(workdir, 'params.yaml'), extra,
                        list(axes_participants(axes))), per_axis


def axes_participants(axes) -> dict[str, tuple[str, str]]:
    """A machine's participants (``y_axis/drive``) -> (their axis, their module).

    Axis after axis, its hosts, then its optional modules' nodes.
    """
    from .model.axes import module_name
    return {module_name(axis, m): (axis, m)
            for axis, optional in axes.optional_modules().items()
            for m in (*PARTICIPANTS, *optional)}


def axis_host_args(per_axis: dict[str, str], axis: str) -> list[str]:
    """The ROS arguments of an axis's host: its parameters, its namespace, the clock's topics."""
    return [*ros_args(per_axis[axis], f'/{axis}'), *axis_remaps()]


def run_axes_processes(axes, workdir: str, progress=None, sink=None, log_dir: str | None = None):
    """A machine's run (:class:`~.model.axes.Axes`), every node its own process.

    One clock and one recorder (namespace :data:`MACHINE_NAMESPACE`), each axis's hosts in
    its namespace.  Returns the recorded Trace (its modules named per axis); a machine of
    one axis is :func:`run_processes` in its namespace.
    """
    if len(axes) == 1:
        axis = axes.names[0]
        return run_processes(axes[axis], workdir, f'/{axis}', progress, log_dir=log_dir,
                             sink=sink)
    with stop_on_signals():
        log_dir = log_dir or workdir
        extra = recorder_params({}, os.path.join(workdir, BAG),
                                os.path.join(log_dir, RECORDER_STATS))
        params, per_axis = write_axes_params(axes, workdir, extra)
        starts = {name: (module, axis_host_args(per_axis, axis), None)
                  for name, (axis, module) in axes_participants(axes).items()}
        starts.update({n: (n, ros_args(params, MACHINE_NAMESPACE), None)
                       for n in (system.CLOCK, *OBSERVERS)})
        return launch(starts, workdir, log_dir, axes.run.steps, progress, sink)


def run_axes_in_process(axes, workdir: str, progress=None, sink=None):
    """:func:`run_axes_processes` with every node hosted in this process (one executor)."""
    if len(axes) == 1:
        axis = axes.names[0]
        return run_in_process(axes[axis], workdir, f'/{axis}', progress, sink=sink)
    from .nodes.host import ModuleHost
    from .nodes.lockstep_clock import LockstepClock
    from .nodes.recorder import Recorder
    with stop_on_signals():
        params, per_axis = write_axes_params(
            axes, workdir, recorder_params({}, os.path.join(workdir, BAG)))
        factories = {name: functools.partial(ModuleHost, module,
                                             cli_args=axis_host_args(per_axis, axis))
                     for name, (axis, module) in axes_participants(axes).items()}
        factories.update({system.CLOCK: LockstepClock, 'recorder': Recorder})
        return host_nodes(ros_args(params, MACHINE_NAMESPACE), factories, progress, sink)


class NodeFailed(RuntimeError):
    """A node of a launched axis (``ros2 launch``) ended with an error."""


def stop_on_failure(event, context):
    """The launch files' handler of a node's exit: on an error, shut the launch down.

    Launch's own ``Shutdown`` action ends ``ros2 launch`` with status 0; an error raised by
    an event handler shuts the launched system down and makes it return 1 (launch_service's
    run loop), so that is what a failed node does.  Exits during a shutdown already under
    way (Ctrl-C, another node's failure) are not failures of their own.
    """
    if event.returncode != 0 and not context.is_shutdown:
        raise NodeFailed(f'{event.process_name} exited with status {event.returncode}: '
                         'shutting the axis down')
