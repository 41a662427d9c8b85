# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim replay BAG --as MODULE``: the other modules re-run against a recorded module.

The module named is replaced by its recorded outputs (read by name from the bag, played
on the module's schedule: :mod:`axis_drive_ros.model.recorded`); every other module runs
live against them, and the run is written to a new ``--out`` as ``axis-sim run`` writes
one, the input bag untouched.  In the pure mode the recording is a module of the pure
scheduler; in the ROS modes a lockstep participant under the module's name
(:mod:`axis_drive_ros.nodes.recorded`), so the stock hosts, or a user's
``--participant``, run against it.  The machine is the recorded run's (its
``config.yaml``, or ``--config``), its time grid the bag's; ``--set`` may change any
module but the one replayed, whose parameters would have no effect.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..interface.stamps import step_nanoseconds
from ..model.machine import Machine
from ..model.modules import Module
from ..model.system import SPECS
from .common import CliError, config_machine

FROM_THE_BAG = ('run.exchange_period', 'run.duration')
"""Run settings a replay takes from the bag (a ``--set`` of them is refused)."""


@dataclass(frozen=True)
class Replayed:
    """The module replayed: its name, its bag and its recording as a module."""

    name: str
    bag: str
    law: Module
    axis: str | None = None   # the axis of a machine's bag whose recording plays

    def command(self) -> list[str]:
        """The process that plays it as a lockstep participant (processes mode)."""
        from .. import runner
        return [*runner.node_command('replay'), self.bag, '--as', self.name,
                *(('--axis', self.axis) if self.axis else ())]

    def host(self):
        """The node that plays it (in-process mode)."""
        from ..nodes.recorded import RecordedHost
        return RecordedHost(self.name, self.bag, self.axis)

    def describe(self) -> dict:
        return {'module': self.name, 'bag': self.bag,
                **({'axis': self.axis} if self.axis else {})}


def prepare(args, ros_sets: list[str]) -> tuple[Machine, Replayed]:
    """The replay's machine and its recorded module; CliError, one line, if either is bad.

    Nothing is written: every refusal comes before the run's output exists.
    """
    from ..bag.reader import BagError, read_outputs
    from ..model.recorded import recorded_module
    module = args.as_module
    if module not in SPECS:
        raise CliError(f'--as {module}: not a module (one of {", ".join(SPECS)})')
    refuse_replayed_changes(module, [*(('--set', t) for t in args.set or []),
                                     *(('--ros-param', t) for t in ros_sets)],
                            args.participant or [])
    try:
        recorded, chunks = read_outputs(args.bag, module, args.axis)
    except BagError as err:
        raise CliError(f'--as {module}: {err}') from None
    refuse_output_over(recorded.path, args.out)
    beside = os.path.join(os.path.dirname(recorded.path), 'config.yaml')
    if args.config is None and os.path.isfile(beside):
        args.config = beside   # the recorded run's machine and node parameters (the bag's)
    axis = machine_axis(args, recorded)
    machine = recorded_machine(args, recorded, ros_sets, axis)
    law = recorded_module(SPECS[module].module, chunks)
    return machine, Replayed(module, recorded.path, law, axis)


def machine_axis(args, recorded) -> str | None:
    """The axis replayed of a machine's bag (``--axis``), None for one axis's bag.

    The re-run is that axis's run alone (each axis of a machine runs as it would alone,
    docs/axes.md), in the axis's namespace unless ``--namespace`` says otherwise.
    """
    from ..bag.reader import topic_namespaces
    namespaces = topic_namespaces(recorded.topics or [])
    if len(namespaces) < 2:
        return None
    if args.namespace is None:
        args.namespace = next(ns for ns in namespaces if ns.rsplit('/', 1)[-1] == args.axis)
    return args.axis


def refuse_replayed_changes(module: str, overrides, participants: list[str]) -> None:
    """A change of the replayed module (or of the bag's time grid) has no effect: refused.

    ``overrides``: ``(option, 'section.component.name=value')`` of the machine.
    """
    for option, text in overrides:
        key = text.partition('=')[0].strip()
        if key.split('.')[0] == module:
            raise CliError(f'{option} {text}: {module} is replayed from the bag, its parameters '
                           'have no effect (change another module\'s)')
        if key in FROM_THE_BAG:
            raise CliError(f'{option} {text}: a replay takes {key} from the bag')
    for text in participants:
        if text.partition('=')[0] == module:
            raise CliError(f'--participant {text}: {module} is replayed from the bag')


def refuse_output_over(bag_dir: str, out: str) -> None:
    """``--out`` must not be, hold or lie within the replayed bag (or the run that holds it)."""
    from ..output import MARKER
    run_dir = os.path.dirname(bag_dir)
    kept = os.path.realpath(run_dir if os.path.isfile(os.path.join(run_dir, MARKER))
                            else bag_dir)
    target = os.path.realpath(out)
    if os.path.commonpath([kept, target]) in (kept, target):
        raise CliError(f'--out {out}: the replayed bag is there ({bag_dir}); write the re-run '
                       'to a new directory')


def recorded_machine(args, recorded, ros_sets: list[str], axis: str | None = None) -> Machine:
    """``--config`` (or the default machine), on the bag's time grid.

    ``axis``: of a machine's bag; its machine is that axis's of a machine file.
    """
    machine = config_machine(args.config, axis)
    overrides = [*(args.set or []), *ros_sets]
    dt_ns = step_nanoseconds(recorded.dt)
    if step_nanoseconds(machine.run.exchange_period) != dt_ns:
        overrides.append(f'run.exchange_period={dt_ns / 1e9!r}')
    machine = machine.with_overrides(overrides) if overrides else machine
    if machine.run.steps != recorded.final_step:
        period = machine.run.exchange_period
        machine = machine.with_overrides([f'run.duration={recorded.final_step * period!r}'])
    return machine

