# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What every ``axis-sim`` command shares: errors, the machine options, the metrics summary.

Defined once here; :mod:`axis_drive_ros.cli` and :mod:`axis_drive_ros.commands.analysis`
both import it, and neither imports the other's commands back.
"""

from __future__ import annotations

import json
import os
import signal
import sys

from ..model.machine import Machine
from ..nodes.entry import ros_missing

EXIT_USAGE = 2
SUMMARY = ('rise_time_s', 'overshoot_pct', 'settling_time_s', 'max_following_error_um',
           'steady_state_error_um', 'peak_current_a', 'rms_current_a', 'peak_torque_nm',
           'rms_torque_nm')
"""The metrics ``run`` and ``analyze`` print (``run`` its timing after them, ``analyze``
the energy split)."""


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class RunError(Exception):
    """A run that failed (a node died or did not answer): exit status 1."""


class Terminated(Exception):
    """SIGTERM (or SIGHUP during a ROS run): stop cleanly, exit status 128 + the signal."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(signal.Signals(signum).name)
        self.status = 128 + signum


def warn(text: str) -> None:
    """``axis-sim: warning: ...`` on stderr: the first line of ``text``."""
    lines = str(text).strip().splitlines() or ['(no reason given)']
    print(f'axis-sim: warning: {lines[0]}', file=sys.stderr)


def require_ros(what: str) -> None:
    """CliError, one line naming what to install, if rclpy cannot be imported."""
    problem = ros_missing(what)
    if problem:
        raise CliError(problem)


def machine_options(p) -> None:
    """``--config`` and ``--set``, as every command that builds a machine takes them."""
    p.add_argument('--config', metavar='PATH',
                   help='ROS 2 parameters file (default: the built-in default machine, '
                        'identical to config/axis.yaml)')
    p.add_argument('--set', action='append', metavar='SECTION.KEY=VALUE',
                   help='override one parameter, e.g. load.coupling.ratio=2 (repeatable)')


def own_parameters(node: str):
    """Names node ``node`` declares besides the machine's (read only when a file has them)."""
    from .. import runner
    return runner.node_parameter_table().get(node, {})


def load_machine(args, ros_sets: list[str] = ()) -> Machine:
    """Configuration file (or built-in default machine) with the command-line overrides.

    ``ros_sets``: the machine parameters given with ``--ros-param``, applied as ``--set``.
    """
    machine = Machine.load(args.config, own_parameters) if args.config else Machine.default()
    overrides = list(args.set or []) + list(ros_sets)
    if getattr(args, 'profile', None):
        overrides.append(f'controller.demand.profile={args.profile}')
    if getattr(args, 'duration', None) is not None:
        overrides.append(f'run.duration={args.duration!r}')
    if getattr(args, 'program', None):
        overrides.append(f'interpolator.program.file={json.dumps(os.path.abspath(args.program))}')
    machine = machine.with_overrides(overrides) if overrides else machine
    if getattr(args, 'program', None) and getattr(args, 'duration', None) is None:
        duration = machine.build('interpolator').duration + PROGRAM_SETTLE_S
        machine = machine.with_overrides([f'run.duration={duration!r}'])
    return machine


def config_machine(config: str | None, axis: str | None = None) -> Machine:
    """The machine of a run's ``config`` (None: the default); ``axis``'s of a machine file.

    CliError, one line, if the machine file has no such axis.
    """
    from ..model.axes import is_machine_file
    if config is None:
        return Machine.default()
    if axis is None or not is_machine_file(config):
        return Machine.load(config, own_parameters)
    from ..analysis.analyze import run_axes
    axes = run_axes(config)
    if axis not in axes.names:
        raise CliError(f'--axis {axis}: not an axis of {config} (its axes: '
                       f'{", ".join(axes.names)})')
    return axes[axis]


PROGRAM_SETTLE_S = 0.2
"""A run of a program (``--program``, no ``--duration``) lasts this long past its end: the
position loop's following error settles (about 6 time constants at Kv = 30 1/s)."""


def simulate_in_mode(machine: Machine, mode: str, workdir: str, progress=None,
                     node_params=None, namespace=None, sink=None, commands=None,
                     replayed=None):
    """Run with the pure scheduler or the ROS nodes, the run going to ``sink`` in chunks.

    ``commands``: participants started by the user's commands (processes mode).
    ``replayed``: a module played from a bag (:class:`.replay.Replayed`) in place of its own.
    Returns the stepping wall time the ROS modes measure (None in pure mode).
    """
    if mode == 'pure':
        from ..model.scheduler import simulate
        return simulate(machine, progress=progress, sink=sink,
                        replaced=(replayed.law,) if replayed else ())
    require_ros(f'--mode {mode}')
    from .. import runner
    run = runner.run_processes if mode == 'processes' else runner.run_in_process
    if replayed and mode == 'processes':
        commands = {**(commands or {}), replayed.name: replayed.command()}
    own = {'commands': commands} if commands else {}
    if replayed and mode == 'in-process':
        own['hosts'] = {replayed.name: replayed.host}
    try:
        return run(machine, workdir, namespace=namespace or runner.DEFAULT_NAMESPACE,
                   progress=progress, extra_params=node_params, sink=sink, **own)
    except runner.RunFailed as err:
        raise RunError(str(err)) from None
    except runner.Interrupted as err:
        raise KeyboardInterrupt if err.signum == signal.SIGINT else Terminated(
            err.signum) from None


def print_metrics(rows) -> None:
    """``(name, value)`` rows as an aligned table, ``n/a`` for a missing value."""
    rows = list(rows)
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f'{key:<{width}}  {"n/a" if value is None else format(value, ".6g")}')
