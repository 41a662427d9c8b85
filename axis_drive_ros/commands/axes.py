# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim run --machine FILE``: the machine's axes from the command line, run in a mode.

The machine file and the module names: :mod:`axis_drive_ros.model.axes`; the command
itself is ``cli.cmd_run_machine``.
"""

from __future__ import annotations

from ..model.axes import Axes
from .common import PROGRAM_SETTLE_S, CliError, RunError, Terminated, own_parameters
from .gcode import check_program, machine_file_program, program_axes

PER_AXIS = ('each axis has its namespace and parameters in the machine file; '
            '--set AXIS.SECTION.KEY=VALUE')
REFUSED_WITH_MACHINE = {'config': ('--config', PER_AXIS), 'namespace': ('--namespace', PER_AXIS),
                        'participant': ('--participant', PER_AXIS),
                        'ros_param': ('--ros-param', PER_AXIS)}
"""Options of ``run`` a machine's run does not take, and why."""


def load_axes(args) -> Axes:
    """The machine file with the command line's overrides (``--set``, ``--duration``...)."""
    for dest, (option, why) in REFUSED_WITH_MACHINE.items():
        if getattr(args, dest, None):
            raise CliError(f'{option}: not with --machine ({why})')
    check_program(args)
    axes = Axes.load(args.machine, own_parameters)
    overrides = list(args.set or [])
    if getattr(args, 'profile', None):
        overrides.append(f'controller.demand.profile={args.profile}')
    if getattr(args, 'duration', None) is not None:
        overrides.append(f'run.duration={args.duration!r}')
    axes = axes.with_overrides(overrides) if overrides else axes
    if getattr(args, 'program', None):
        axes = program_axes(axes, args.program)
        if getattr(args, 'duration', None) is None:
            axes = lasting_the_program(axes)
    else:
        axes = follow_machine_file_program(axes, args)
    return axes


def follow_machine_file_program(axes: Axes, args) -> Axes:
    """``axes`` following the program its machine file names, checked as ``--program``'s.

    Every axis follows its letter of the one plan; the run lasts the program (and the
    settling) unless the file's ``run.duration`` or ``--duration`` says otherwise.
    """
    program = machine_file_program(axes)
    if program is None:
        return axes
    option = f'{args.machine}: interpolator.program.file'
    if getattr(args, 'profile', None):
        raise CliError(f"--profile {args.profile}: the demand is the program's ({option})")
    axes = program_axes(axes, program, option)
    given = 'duration' in axes.shared.get('run', {}).get('', {})
    return axes if given or getattr(args, 'duration', None) is not None else \
        lasting_the_program(axes)


def lasting_the_program(axes: Axes) -> Axes:
    """``axes`` with ``run.duration`` the program's and :data:`PROGRAM_SETTLE_S`."""
    duration = axes[axes.names[0]].build('interpolator').duration + PROGRAM_SETTLE_S
    return axes.with_overrides([f'run.duration={duration!r}'])


def simulate_axes_in_mode(axes: Axes, mode: str, workdir: str, progress, sink):
    """The machine's run in ``mode`` into ``sink``; the ROS modes' stepping wall time."""
    if mode == 'pure':
        from ..model.axes import simulate_axes
        return simulate_axes(axes, progress=progress, sink=sink)
    from .. import runner
    from .common import require_ros
    require_ros(f'--mode {mode}')
    run = runner.run_axes_processes if mode == 'processes' else runner.run_axes_in_process
    try:
        return run(axes, workdir, progress=progress, sink=sink)
    except runner.RunFailed as err:
        raise RunError(str(err)) from None
    except runner.Interrupted as err:
        import signal
        raise KeyboardInterrupt if err.signum == signal.SIGINT else Terminated(
            err.signum) from None
