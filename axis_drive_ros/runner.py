"""Run the axis as ROS nodes, in separate processes or all in this one.

``processes`` starts each node as its own process, as ``ros2 launch`` would; ``in-process``
hosts them all on one executor.  Both give the pure scheduler's numbers bit for bit.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time

import yaml

from .model.machine import Machine

NODES = ('controller', 'drive', 'load', 'lockstep_clock')
PARTICIPANTS = ['controller', 'drive', 'load']
OBSERVERS = ['recorder']
DEFAULT_NAMESPACE = '/x_axis'


class RunFailed(Exception):
    """A node failed; the message names it."""


class Interrupted(Exception):
    """The run was stopped by a signal (SIGINT or SIGTERM); ``signum`` says which."""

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


def parse_node_params(assignments: list[str]) -> dict:
    """``NODE.NAME=VALUE`` strings -> ``{node: {name: value}}`` (value parsed as YAML)."""
    out: dict = {}
    for text in assignments or []:
        key, sep, raw = text.partition('=')
        node, dot, name = key.strip().partition('.')
        if not sep or not dot or not name:
            raise ValueError(f'--ros-param {text!r}: expected NODE.NAME=VALUE')
        out.setdefault(node, {})[name] = yaml.safe_load(raw)
    return out


def write_params(machine: Machine, path: str, extra: dict | None = None) -> str:
    """The run's ROS 2 parameters file: the machine plus the clock's participants."""
    clock = {'participants': PARTICIPANTS, 'observers': OBSERVERS,
             **(extra or {}).get('lockstep_clock', {})}
    text = machine.to_yaml()
    text += yaml.safe_dump({'/**/lockstep_clock': {'ros__parameters': clock}},
                           default_flow_style=None, sort_keys=False)
    for node, params in (extra or {}).items():
        if node != 'lockstep_clock':
            text += yaml.safe_dump({f'/**/{node}': {'ros__parameters': params}},
                                   default_flow_style=None, sort_keys=False)
    with open(path, 'w', encoding='utf-8') as f:
        f.write(text)
    return path


def ros_args(params_file: str, namespace: str) -> list[str]:
    return ['--ros-args', '--params-file', params_file, '-r', f'__ns:={namespace}']


def stop_processes(procs: dict[str, subprocess.Popen], grace: float = 3.0) -> None:
    """SIGINT every child still running, then SIGKILL what has not exited after ``grace``."""
    for p in procs.values():
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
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
    """While a ROS run is going on, SIGINT and SIGTERM request a clean stop."""
    StopRequest.signum = None
    previous = {s: signal.signal(s, StopRequest.handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def run_processes(machine: Machine, workdir: str, namespace: str = DEFAULT_NAMESPACE,
                  progress=None, extra_params: dict | None = None, log_dir: str | None = None):
    """Start every node as its own process, record the run here; return the Trace.

    On SIGINT or SIGTERM every child gets SIGINT (then SIGKILL after a grace period) and
    :class:`Interrupted` is raised.
    """
    with stop_on_signals():
        return _run_processes(machine, workdir, namespace, progress, extra_params, log_dir)


def _run_processes(machine, workdir, namespace, progress, extra_params, log_dir):
    from .nodes.lockstep import ros_session
    from .nodes.recorder import Recorder
    params = write_params(machine, os.path.join(workdir, 'params.yaml'), extra_params)
    args = ros_args(params, namespace)
    log_dir = log_dir or workdir
    procs: dict[str, subprocess.Popen] = {}
    logs = {}
    try:
        for name in NODES:
            logs[name] = open(os.path.join(log_dir, f'{name}.log'), 'w+', encoding='utf-8')
            procs[name] = subprocess.Popen(
                [sys.executable, '-m', f'axis_drive_ros.nodes.{name}', *args],
                stdout=logs[name], stderr=subprocess.STDOUT, start_new_session=True)
        with ros_session(args, signal_handlers=False):
            from rclpy.experimental import EventsExecutor
            recorder = Recorder()
            executor = EventsExecutor()
            executor.add_node(recorder)
            while not recorder.finished.done():
                executor.spin_until_future_complete(recorder.finished, timeout_sec=0.1)
                StopRequest.check()
                if progress is not None:
                    progress(recorder.k)
                failed = [n for n, p in procs.items() if p.poll() not in (None, 0)]
                if failed:
                    raise RunFailed(describe_failure(failed[0], procs, logs))
                if procs['lockstep_clock'].poll() == 0 and not recorder.finished.done():
                    executor.spin_once(timeout_sec=0.5)
                    if not recorder.finished.done():
                        raise RunFailed('recorder: the clock finished before every step '
                                        'was recorded')
            if progress is not None:
                progress(recorder.k)
            trace = recorder.trace()
            trace.stepping_wall_time = recorder.stepping_wall_time
            executor.remove_node(recorder)
            recorder.destroy_node()
        for name, p in procs.items():
            try:
                code = p.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                raise RunFailed(f'{name}: did not exit after the run') from None
            if code != 0:
                raise RunFailed(describe_failure(name, procs, logs))
        return trace
    finally:
        stop_processes(procs)
        for f in logs.values():
            f.close()


def describe_failure(name: str, procs, logs) -> str:
    """One line naming the failed node and, for the clock, what it reported."""
    code = procs[name].poll()
    f = logs[name]
    f.flush()
    f.seek(0)
    lines = [ln.strip() for ln in f.read().splitlines() if 'error' in ln.lower()]
    detail = lines[-1] if lines else f'exit status {code}'
    return f'node {name!r} failed (exit status {code}): {detail}'


def run_in_process(machine: Machine, workdir: str, namespace: str = DEFAULT_NAMESPACE,
                   progress=None, extra_params: dict | None = None):
    """Host every node in this process on one EventsExecutor; return the Trace."""
    with stop_on_signals():
        return _run_in_process(machine, workdir, namespace, progress, extra_params)


def _run_in_process(machine, workdir, namespace, progress, extra_params):
    from rclpy.experimental import EventsExecutor

    from .nodes.host import ModuleHost
    from .nodes.lockstep import ros_session
    from .nodes.lockstep_clock import LockstepClock
    from .nodes.recorder import Recorder
    params = write_params(machine, os.path.join(workdir, 'params.yaml'), extra_params)
    with ros_session(ros_args(params, namespace), signal_handlers=False):
        nodes = [ModuleHost('controller'), ModuleHost('drive'), ModuleHost('load')]
        recorder = Recorder()
        clock = LockstepClock()
        nodes += [recorder, clock]
        executor = EventsExecutor()
        for n in nodes:
            executor.add_node(n)
        while not clock.finished.done():
            executor.spin_until_future_complete(clock.finished, timeout_sec=0.1)
            StopRequest.check()
            if progress is not None:
                progress(recorder.k)
        if not clock.finished.result():
            raise RunFailed(f'node {"lockstep_clock"!r} failed: {clock.error}')
        if progress is not None:
            progress(recorder.k)
        trace = recorder.trace()
        trace.stepping_wall_time = recorder.stepping_wall_time
        for n in nodes:
            executor.remove_node(n)
            n.destroy_node()
        return trace
