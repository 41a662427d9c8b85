# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim``: run, inspect and tune the simulated axis from the command line."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shlex
import shutil
import signal
import sys
import time

from .commands.common import (
    EXIT_USAGE,
    SUMMARY,
    CliError,
    RunError,
    Terminated,
    load_machine,
    machine_options,
    print_metrics,
    require_ros,
    simulate_in_mode,
)
from .commands.gcode import check_program
from .model.demand import DemandParams
from .model.machine import OTHER_NODES, ConfigError, Machine
from .model.params import ParameterError, check_option
from .output import FORCE_HELP, Output, OutputError, OutputRefused, size_text, tree_size

RUN_TIMING = ('wall_time_s', 'real_time_factor')
"""What ``run`` prints after the :data:`SUMMARY` metrics: how fast it stepped."""


PATH_OPTIONS = {'config': '--config', 'machine': '--machine', 'out': '--out',
                'path': 'BAG_OR_RUN_DIR', 'bag': 'BAG', 'sim': 'SIM', 'measured': 'MEASURED'}


def refuse_empty_paths(args) -> None:
    """An empty path (``--config "$UNSET"``) is an error, not the default it would select."""
    for dest, option in PATH_OPTIONS.items():
        if getattr(args, dest, None) == '':
            raise CliError(f"{option} '': empty path")


def ros_params(args) -> tuple[list[str], dict]:
    """``--ros-param`` as (machine ``--set`` strings, node parameters); CliError if bad."""
    from . import runner
    try:
        return runner.parse_node_params(args.ros_param or [])
    except ValueError as err:
        raise CliError(str(err)) from None


def run_node_params(args, given: dict) -> dict:
    """The node parameters of ``--config`` (a run's config.yaml holds them), then ``given``.

    Called once the file has been read as a machine (so it is valid YAML).
    """
    from . import runner
    try:
        node_params = runner.node_params_in_file(args.config) if args.config else {}
    except ValueError as err:
        raise CliError(str(err)) from None
    for node, params in given.items():
        node_params.setdefault(node, {}).update(params)
    return node_params


NOT_PARTICIPANTS = OTHER_NODES


def participant_commands(args) -> dict[str, list[str]]:
    """``--participant NAME=COMMAND`` as {NAME: argv}; CliError, one line, if bad."""
    commands: dict[str, list[str]] = {}
    for text in args.participant or []:
        name, sep, command = text.partition('=')
        where = f'--participant {text}'
        if args.mode != 'processes':
            raise CliError(f'{where}: needs --mode processes (the participant is a process '
                           f'of its own), not --mode {args.mode}')
        if not sep or not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', name):
            raise CliError(f'{where}: expected NAME=COMMAND, NAME a node name '
                           '(letters, digits, _)')
        if name in NOT_PARTICIPANTS or name in commands:
            raise CliError(f'{where}: {name} is ' + ('given twice' if name in commands else
                                                     'not a lockstep participant'))
        try:
            argv = shlex.split(command)
        except ValueError as err:
            raise CliError(f'{where}: {err}') from None
        if not argv or shutil.which(argv[0]) is None:
            raise CliError(f'{where}: no program ' + (repr(argv[0]) if argv else 'given'))
        commands[name] = argv
    return commands


def progress_bar(total_steps: int, dt: float, enabled: bool):
    """A tqdm bar showing sim time, steps/s and real-time factor; None when disabled."""
    if not enabled:
        return None, lambda: None
    from tqdm import tqdm
    bar = tqdm(total=total_steps, unit='step', file=sys.stderr, dynamic_ncols=True,
               mininterval=0.5)
    start = time.perf_counter()

    def update(k):
        bar.update(k - bar.n)
        wall = time.perf_counter() - start
        if wall > 0:
            bar.set_postfix_str(f'sim {k * dt:.2f} s, RTF {k * dt / wall:.1f}x', refresh=False)
    return update, bar.close


def open_pure_bag(machine: Machine, staging: str, args, node_params: dict):
    """The bag a recorder would write for the pure run (same bytes as the ROS modes)."""
    from . import runner
    from .bag.messages import TraceBag
    from .bag.writer import DEFAULT_CHUNK_STEPS
    recorder = node_params.get('recorder', {})
    try:
        return TraceBag(os.path.join(staging, runner.BAG), machine.run.exchange_period,
                        machine.run.steps, namespace=args.namespace or runner.DEFAULT_NAMESPACE,
                        compression=str(recorder.get('compression', 'zstd')),
                        chunk_steps=int(recorder.get('chunk_steps', DEFAULT_CHUNK_STEPS)),
                        optional=machine.optional_modules(), machine=machine)
    except ValueError as err:
        raise CliError(f'--ros-param recorder: {err}') from None


def check_namespace(namespace: str | None) -> None:
    """``--namespace`` by ROS's name rules, before anything starts (pure Python)."""
    from .nodes.names import axis_namespace_problem
    problem = namespace is not None and axis_namespace_problem(namespace)
    if problem:
        raise ParameterError('--namespace', namespace, problem)


class PureRecording:
    """The pure run's sink: each chunk to the bag and the digest, timed apart from stepping."""

    def __init__(self, bag, digest):
        self.bag, self.digest, self.wall_time = bag, digest, 0.0

    def __call__(self, chunk) -> None:
        start = time.perf_counter()
        self.bag.add(chunk)
        self.digest.add(chunk)
        self.wall_time += time.perf_counter() - start


BAG_BYTES_PER_STEP = 180   # zstd, default machine: 10.7 MB for a 60 s pure run
STEPS_PER_S = {'pure': 4000, 'in-process': 3000, 'processes': 2000}  # bag included, 2 cores
LONG_RUN_S, LARGE_BAG = 600.0, 1e9


def long_run_warning(machine: Machine, mode: str, out: str) -> str | None:
    """A line saying what a long run will take (disk and time); None for a short one."""
    steps = machine.run.steps
    size, wall = steps * BAG_BYTES_PER_STEP, steps / STEPS_PER_S[mode]
    if size < LARGE_BAG and wall < LONG_RUN_S:
        return None
    where = os.path.abspath(out)
    while not os.path.isdir(where):
        where = os.path.dirname(where)
    free = shutil.disk_usage(where).free
    return (f'run.duration = {machine.run.duration:g} s is {steps:.3g} steps: a bag of '
            f'~{size / 1e9:.3g} GB ({free / 1e9:.3g} GB free in {where}), ~{wall / 3600:.3g} h '
            f'in {mode} mode')


def cmd_run(args) -> int:
    from . import runner
    if getattr(args, 'machine', None):
        return cmd_run_machine(args)
    check_namespace(args.namespace)
    check_program(args)
    ros_sets, given = ros_params(args)
    replayed = None
    if getattr(args, 'as_module', None):   # axis-sim replay BAG --as MODULE
        from .commands.replay import prepare
        machine, replayed = prepare(args, ros_sets)
    else:
        machine = load_machine(args, ros_sets)
    node_params = run_node_params(args, given)
    commands = participant_commands(args)
    warning = long_run_warning(machine, args.mode, args.out)
    if warning:
        print(f'axis-sim: warning: {warning}', file=sys.stderr)
    config = runner.config_text(machine, node_params)   # what reaches the nodes
    output = Output(args.out, args.force, 'run')
    staging = output.path
    bag = None
    try:
        from .analysis.analyze import RunDigest
        from .analysis.metrics import following_warning
        steps = machine.run.steps
        long_run = steps >= 20000 or args.mode != 'pure' and steps >= 2000
        show = args.progress or (args.progress is None and long_run and sys.stderr.isatty())
        # Only what the metrics and the plot need is kept of the run, whatever its length.
        digest = RunDigest(machine, steps + 1, energy=False)
        sink = digest.add
        if args.mode == 'pure':  # the ROS modes' recorder writes STAGING/bag itself
            bag = open_pure_bag(machine, staging, args, node_params)
            sink = PureRecording(bag, digest)
        stepping, wall = timed_run(
            lambda progress: simulate_in_mode(machine, args.mode, staging, progress, node_params,
                                              args.namespace, sink, commands, replayed),
            steps, machine.run.exchange_period, show, bag, sink)
        # Real-time factor of the stepping itself; start-up (processes, discovery) apart.
        metrics = digest.result(stepping or wall)
        metrics['total_wall_time_s'] = wall
        metrics['mode'] = args.mode
        if commands:
            metrics['participants'] = {n: shlex.join(c) for n, c in commands.items()}
        if replayed:
            metrics['replayed'] = replayed.describe()
        write_run_files(staging, metrics, config)
        copy_program(machine, staging)
        if args.plots:
            from .analysis.plots import plot_response  # matplotlib: ~0.5 s to import
            plot_response(digest.view, os.path.join(staging, 'response.png'),
                          f'{demand_title(machine)}, {args.mode} mode')
        output.publish()
    except BaseException as err:
        end_failed_run(err, bag, output, config)
        raise
    warning = following_warning(metrics, machine)
    if warning:
        print(f'axis-sim: warning: {warning}', file=sys.stderr)
    if not args.quiet:
        print_metrics((key, metrics.get(key)) for key in SUMMARY + RUN_TIMING)
        print_written(args.out, args.plots and 'response.png',
                      bool(machine['interpolator.program'].file))
    return 0


def copy_program(machine: Machine, directory: str) -> None:
    """The program the run's interpolator played, copied into ``directory``."""
    from .model.interpolator import RUN_PROGRAM
    path = machine['interpolator.program'].file
    if path:
        shutil.copyfile(path, os.path.join(directory, RUN_PROGRAM))


def demand_title(machine: Machine) -> str:
    """What the axis followed, for a plot's title."""
    path = machine['interpolator.program'].file
    return f'program {os.path.basename(path)}' if path else \
        f'{machine["controller.demand"].profile} demand'


def cmd_run_machine(args) -> int:
    """``run --machine FILE``: every axis of a machine on one clock, in one bag.

    The run directory holds ``metrics.json`` (``axes``: axis -> that axis's metrics, as a
    single axis's run has them), ``config.yaml`` (the run's machine file, every axis in
    full), one ``response_<axis>.png`` per axis and the ``bag/`` (topics ``/<axis>/...``).
    """
    from . import runner
    from .analysis.analyze import AxesDigest
    from .analysis.metrics import following_warning
    from .bag.messages import TraceBag
    from .commands.axes import load_axes, simulate_axes_in_mode
    axes = load_axes(args)
    steps = axes.run.steps
    warning = long_run_warning(axes[axes.names[0]], args.mode, args.out)
    if warning:
        print(f'axis-sim: warning: {warning} (per axis)', file=sys.stderr)
    config = axes.to_yaml()
    output = Output(args.out, args.force, 'run')
    staging = output.path
    bag = None
    try:
        long_run = steps >= 20000 or args.mode != 'pure' and steps >= 2000
        show = args.progress or (args.progress is None and long_run and sys.stderr.isatty())
        digest = AxesDigest(axes, steps + 1, energy=False)
        sink = digest.add
        if args.mode == 'pure':
            bag = TraceBag(os.path.join(staging, runner.BAG), axes.run.exchange_period, steps,
                           axes=axes.optional_modules(),
                           machines={axis: axes[axis] for axis in axes.names})
            sink = PureRecording(bag, digest)
        stepping, wall = timed_run(
            lambda progress: simulate_axes_in_mode(axes, args.mode, staging, progress, sink),
            steps, axes.run.exchange_period, show, bag, sink)
        metrics = {'axes': digest.result(stepping or wall), 'total_wall_time_s': wall,
                   'mode': args.mode}
        write_run_files(staging, metrics, config)
        copy_program(axes[axes.names[0]], staging)
        if args.plots:
            from .analysis.plots import plot_response
            for axis, view in digest.views().items():
                plot_response(view, os.path.join(staging, f'response_{axis}.png'),
                              f'{axis}: {demand_title(axes[axis])}, {args.mode} mode')
        output.publish()
    except BaseException as err:
        end_failed_run(err, bag, output, config)
        raise
    for axis, axis_metrics in metrics['axes'].items():
        warning = following_warning(axis_metrics, axes[axis])
        if warning:
            print(f'axis-sim: warning: {axis}: {warning}', file=sys.stderr)
    if not args.quiet:
        timing = next(iter(metrics['axes'].values()))   # one clock: the same for every axis
        print_metrics([*((f'{axis}.{key}', m.get(key)) for axis, m in metrics['axes'].items()
                         for key in SUMMARY), *((key, timing.get(key)) for key in RUN_TIMING)])
        print_written(args.out, args.plots and 'response_<axis>.png',
                      bool(axes[axes.names[0]]['interpolator.program'].file))
    return 0


def print_written(out: str, plot: str | bool, program: bool) -> None:
    """The ``written:`` line of a run: its files, the plot (``plot``, a name) if it wrote one."""
    names = ['metrics.json', *([plot] if plot else []), 'config.yaml',
             *(['program.nc'] if program else []), 'bag/']
    print(f'written: {os.path.abspath(out)}/{{{",".join(names)}}}')


def timed_run(run, steps: int, dt: float, show: bool, bag, sink) -> tuple[float | None, float]:
    """``run(progress)`` under a progress bar: (stepping wall time, total wall time).

    The pure run's ``bag`` (``sink`` a :class:`PureRecording`) is closed after it, and the
    time its writing took is not stepping; the ROS modes' ``run`` returns their stepping.
    """
    progress, close = progress_bar(steps, dt, show)
    start = time.perf_counter()
    try:
        stepping = run(progress)
    finally:
        close()
    wall = time.perf_counter() - start
    if bag is not None:
        bag.close()
        stepping = wall - sink.wall_time
    return stepping, wall


def write_run_files(staging: str, metrics: dict, config: str) -> None:
    """A run directory's ``metrics.json`` and ``config.yaml``."""
    with open(os.path.join(staging, 'metrics.json'), 'w', encoding='utf-8') as f:
        json.dump(metrics, f, indent=2)
    with open(os.path.join(staging, 'config.yaml'), 'w', encoding='utf-8') as f:
        f.write(config)


def end_failed_run(err: BaseException, bag, output: Output, config: str) -> None:
    """A run that failed or was interrupted: its bag closed, what it recorded kept.

    A run error, an interruption or a stop signal keeps the steps recorded (the error
    then says where: a RunError is raised again with the note); any other failure
    leaves nothing.
    """
    if not isinstance(err, (RunError, KeyboardInterrupt, Terminated)):
        abort_bag(bag, 'run failed')
        output.abandon(err)
        return
    abort_bag(bag, end_reason(err))
    kept = keep_recorded_steps(output, config, err)
    if kept and isinstance(err, RunError):
        raise RunError(f'{err}; {kept}') from None
    if kept:
        err.kept = kept


def end_reason(err) -> str:
    """Why a run ended early: 'interrupted by SIGNAL', or the failure."""
    if isinstance(err, KeyboardInterrupt):
        return 'interrupted by SIGINT'
    return f'interrupted by {err}' if isinstance(err, Terminated) else str(err)


def abort_bag(bag, reason: str) -> None:
    """Close the pure run's bag as ended early; on a write error it stays ``bag.partial``."""
    if bag is not None:
        with contextlib.suppress(OSError):
            bag.abort(reason)


def keep_recorded_steps(output: Output, config: str, err) -> str | None:
    """Keep the bag of a failed or interrupted run, marked INCOMPLETE; say where.

    Returns the note for the message, or None when nothing was recorded (nothing is left).
    The bag was closed by the recorder (or cut short, still under its temporary name).
    It goes to ``--out`` if there was no earlier output there, else beside it.
    """
    staging = output.path
    steps = recorded_steps(staging) if any(
        os.path.isdir(os.path.join(staging, b)) for b in ('bag', 'bag.partial')) else -1
    if steps < 0:
        output.discard()
        return None
    size = size_text(sum(tree_size(os.path.join(staging, b)) for b in ('bag', 'bag.partial')))
    return output.keep_incomplete(f'the steps recorded (0..{steps}, bag {size})', {
        'INCOMPLETE': f'run did not finish: {end_reason(err)}\n', 'config.yaml': config})


def recorded_steps(run_dir: str) -> int:
    """The last step a run directory's bag holds whole; -1 for none (or no readable bag)."""
    from .bag.reader import BagError, inspect_run
    try:
        return inspect_run(run_dir).steps
    except (BagError, OSError):
        return -1


def parameter_rows(machine: Machine) -> list[tuple[str, ...]]:
    """(node, ROS parameter name, unit, value, range, meaning, source) of every parameter.

    The name is the node's own (``ros2 param list``); ``--set`` takes ``NODE.NAME``, or the
    name alone for the run settings every node shares.
    """
    from .model.machine import RUN
    rows = []
    for section, comps in machine.values.items():
        for comp, p in comps.items():
            for name, spec in p.specs().items():
                node = 'all' if section == 'run' else section
                rows.append((node, f'{comp or RUN}.{name}', spec.unit or '-',
                             repr(getattr(p, name)), spec.range_text(), spec.description,
                             spec.source or '-'))
    return rows


def print_machine_description(args) -> int:
    """``params --urdf`` / ``--foxglove``: the URDF or the Foxglove layout of the machine.

    One axis (``--config``, the default one in /x_axis), or every axis of ``--machine``.
    """
    from . import runner
    from .interface.foxglove import layout_json
    from .interface.urdf import machine_urdf
    if args.machine:
        from .commands.common import own_parameters
        from .model.axes import Axes
        if args.config:
            raise CliError('--config: not with --machine (each axis has its parameters in the '
                           'machine file)')
        axes = Axes.load(args.machine, own_parameters)
        axes = axes.with_overrides(args.set) if args.set else axes
        described = [(f'/{axis}', axes[axis]) for axis in axes.names]
    else:
        described = [(runner.DEFAULT_NAMESPACE, load_machine(args))]
    sys.stdout.write(machine_urdf(described) if args.urdf
                     else layout_json([ns for ns, _ in described]))
    return 0


def cmd_params(args) -> int:
    if args.urdf or args.foxglove:
        return print_machine_description(args)
    if args.machine:
        raise CliError('--machine: only with --urdf or --foxglove')
    machine = load_machine(args)
    if args.yaml:
        sys.stdout.write(machine.to_yaml())
        return 0
    rows = parameter_rows(machine)
    if args.markdown:
        print('| node | parameter | unit | value | range | meaning | source |')
        print('|---|---|---|---|---|---|---|')
        for r in rows:
            print('| ' + ' | '.join(c.replace('|', '\\|') for c in r) + ' |')
        return 0
    header = ('node', 'parameter', 'unit', 'value', 'range', 'meaning', 'source')
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(5)]
    for r in (header, *rows):
        print('  '.join(c.ljust(w) for c, w in zip(r[:5], widths)) + '  ' + r[5]
              + (f' [{r[6]}]' if r[6] != '-' else ''))
    return 0


REPLAY_AS_ONLY = {'out': '--out', 'mode': '--mode', 'set': '--set', 'config': '--config',
                  'participant': '--participant', 'ros_param': '--ros-param',
                  'namespace': '--namespace', 'force': '--force', 'progress': '--progress',
                  'quiet': '--quiet', 'axis': '--axis', 'plots': '--no-plots'}
"""``replay`` options that belong to a re-run (``--as``)."""
PLAYBACK_ONLY = {'rate': '--rate', 'topics': '--topics', 'wait_subscribers': '--wait-subscribers'}
"""``replay`` options that belong to a playback (without ``--as``)."""


def cmd_replay(args) -> int:
    wrong = PLAYBACK_ONLY if args.as_module else REPLAY_AS_ONLY
    given = next((option for dest, option in wrong.items() if getattr(args, dest) is not None),
                 None)
    if given:
        raise CliError(f'replay {given}: ' + ('not with --as (a re-run is in lockstep)'
                                              if args.as_module else 'only with --as MODULE'))
    if args.as_module:
        if args.out is None:
            raise CliError('replay --as: --out DIR is needed (the re-run\'s output)')
        args.mode = args.mode or 'processes'
        args.plots = args.plots is None
        return cmd_run(args)
    require_ros('replay')
    from .nodes.replay import main as replay_main
    argv = ['axis-sim', args.bag, '--rate', repr(args.rate or 1.0),
            '--wait-subscribers', repr(args.wait_subscribers or 0.0)]
    if args.topics:
        argv += ['--topics', *args.topics]
    code = replay_main(argv, exit_guarded=False)
    from .nodes.lockstep import StopSignal
    if StopSignal.signum is not None:   # a stopped node exits 0; axis-sim 128 + signal
        raise KeyboardInterrupt if StopSignal.signum == signal.SIGINT else Terminated(
            StopSignal.signum)
    return code


def cmd_tune(args) -> int:
    from .model.tuning import TuningTargets, tune
    machine = load_machine(args)
    targets = TuningTargets(
        check_option('--crossover-hz', args.crossover_hz, 'Hz', 1.0, 1000.0),
        check_option('--a', args.a, '', 1.0, 100.0, lo_open=True),
        check_option('--rise-time', args.rise_time, 's', 0.0, 10.0, lo_open=True))
    try:
        r = tune(machine, targets)
    except ValueError as err:  # no gain meets the targets: say which
        raise CliError(f'tune: {err}') from None
    print(f'velocity loop: symmetric optimum, crossover {targets.velocity_crossover_hz:g} Hz, '
          f'a = {targets.symmetric_optimum_a:g}, phase margin {r.phase_margin_deg:.1f} deg')
    print(f'position loop: Kv = {r.position_gain:.4g} 1/s for a 10-90 % rise of '
          f'{r.rise_time:.4g} s; dominant pole {r.dominant_pole.real:.4g} 1/s')
    print('overrides:')
    for o in r.overrides():
        print(f'  --set {o}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='axis-sim', description=__doc__)
    sub = parser.add_subparsers(dest='command', required=True)

    run = sub.add_parser('run', help='simulate one run and write metrics.json, response.png')
    machine_options(run)
    run.add_argument('--mode', choices=('processes', 'in-process', 'pure'), default='processes',
                     help='processes: every node its own process (default); in-process: all '
                          'nodes on one executor here; pure: the core scheduler, no ROS')
    run.add_argument('--profile', choices=DemandParams.specs()['profile'].choices,
                     help='demand shape (default: controller.demand.profile, trapezoid)')
    run.add_argument('--program', metavar='FILE',
                     help='G-code part program (docs/gcode.md) the axis follows instead of the '
                          'demand profile, played by the interpolator node; checked before '
                          'anything starts; copied into the output as program.nc (default '
                          'duration: the program and 0.2 s)')
    run.add_argument('--namespace', metavar='NS', help='axis namespace (default /x_axis)')
    run.add_argument('--machine', metavar='PATH',
                     help='a machine of several axes (e.g. config/xyz.yaml, docs/axes.md): '
                          'every axis under its own namespace, on one clock, in one bag')
    run.add_argument('--ros-param', action='append', metavar='NODE.NAME=VALUE',
                     help='a parameter of one node, e.g. lockstep_clock.participant_timeout=5, '
                          'in every mode and recorded in config.yaml (repeatable; a machine '
                          'parameter such as load.slide.mass=450 is the same as --set)')
    run.add_argument('--participant', action='append', metavar='NAME=COMMAND',
                     help="start participant NAME with COMMAND instead of the stock node, e.g. "
                          "'controller=.venv/bin/python examples/p_controller.py' (processes "
                          'mode; the run\'s ROS arguments are appended; a new NAME adds a '
                          'participant; repeatable; see docs/participant.md)')
    run.add_argument('--duration', type=float, metavar='S',
                     help='simulated time (s; default: run.duration, 0.6), rounded up to '
                          'whole exchange steps')
    run.add_argument('--out', required=True, metavar='DIR', help='output directory')
    run.add_argument('--force', action='store_true', help=FORCE_HELP)
    run.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                     help='progress bar (default: on for long runs on a terminal)')
    run.add_argument('--quiet', action='store_true', help='do not print the metrics')
    run.add_argument('--no-plots', dest='plots', action='store_false',
                     help='write no response*.png (~1 s less for a short run; analyze '
                          'draws them later from the bag)')
    run.set_defaults(func=cmd_run)

    params = sub.add_parser('params', help='list every parameter with unit, value, range, source')
    machine_options(params)
    fmt = params.add_mutually_exclusive_group()
    fmt.add_argument('--yaml', action='store_true', help='print as a ROS 2 parameters file')
    fmt.add_argument('--markdown', action='store_true', help='print as a Markdown table')
    fmt.add_argument('--urdf', action='store_true',
                     help="print the machine's URDF (what a run publishes on /robot_description)")
    fmt.add_argument('--foxglove', action='store_true',
                     help="print a Foxglove layout for the machine's runs (docs/machine3d.md)")
    params.add_argument('--machine', metavar='FILE',
                        help='with --urdf or --foxglove: every axis of a machine file '
                             '(config/xyz.yaml)')
    params.set_defaults(func=cmd_params)

    tune = sub.add_parser('tune', help='compute the loop gains by the documented method')
    machine_options(tune)
    tune.add_argument('--crossover-hz', type=float, default=50.0,
                      help='velocity loop crossover (Hz, default 50)')
    tune.add_argument('--a', type=float, default=3.0,
                      help='symmetric optimum spacing a (default 3: 53 deg phase margin '
                           'of the ideal loop, 51 with the current loop lag)')
    tune.add_argument('--rise-time', type=float, default=0.08,
                      help='target 10-90 %% rise of the slide speed (s, default 0.08)')
    tune.set_defaults(func=cmd_tune)

    from .commands.analysis import add_analyze, add_sweep
    add_analyze(sub)
    add_sweep(sub)
    from .commands.measured import add_compare, add_identify, add_import
    add_compare(sub)
    add_identify(sub)
    add_import(sub)
    from .commands.gcode import add_gcode_check
    add_gcode_check(sub)
    from .commands.circle import add_circle
    add_circle(sub)
    from .commands.study import add_study
    add_study(sub)

    replay = sub.add_parser('replay', help="publish a bag's messages back on their topics, "
                                           'with /clock (as ros2 bag play --clock); with --as '
                                           'MODULE, re-run the other modules against it',
                            description='Exit status 1 if the bag is incomplete (its readable '
                                        'part is replayed), 2 if it cannot be read.  With '
                                        "--as MODULE: MODULE's recorded outputs in its place, "
                                        'the other modules live, written to --out as by run '
                                        '(docs/usage.md, "Re-running a module against a bag").')
    replay.add_argument('bag', help='run directory, bag directory or .mcap file')
    replay.add_argument('--rate', type=float,
                        help='times real time (default 1; 0: as fast as possible)')
    replay.add_argument('--topics', nargs='+', help='only these topics')
    replay.add_argument('--wait-subscribers', type=float, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic')
    replay.add_argument('--as', dest='as_module', metavar='MODULE',
                        help="re-run: MODULE's recorded outputs (controller, drive or load) "
                             'replace it, the other modules run against them')
    replay.add_argument('--axis', metavar='NAME',
                        help="with --as: the axis of a machine's bag re-run (x_axis, ...; "
                             'needed there): that axis alone, in its namespace')
    replay.add_argument('--config', metavar='PATH',
                        help="with --as: the machine's parameters file (default: the recorded "
                             "run's config.yaml beside the bag, else the default machine)")
    replay.add_argument('--set', action='append', metavar='SECTION.KEY=VALUE',
                        help='with --as: override a parameter of another module than the one '
                             'replayed (repeatable)')
    replay.add_argument('--mode', choices=('processes', 'in-process', 'pure'),
                        help='with --as: as for run (default processes)')
    for option, metavar in (('--namespace', 'NS'), ('--ros-param', 'NODE.NAME=VALUE'),
                            ('--participant', 'NAME=COMMAND')):
        replay.add_argument(option, metavar=metavar, help=f'with --as: as {option} of run',
                            action='append' if option != '--namespace' else None)
    replay.add_argument('--out', metavar='DIR', help='with --as: the re-run\'s output directory '
                                                     '(never the bag\'s own)')
    replay.add_argument('--force', action='store_true', default=None,
                        help=f'with --as: {FORCE_HELP}')
    replay.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                        help='with --as: progress bar')
    replay.add_argument('--quiet', action='store_true', default=None,
                        help='with --as: do not print the metrics')
    replay.add_argument('--no-plots', dest='plots', action='store_false', default=None,
                        help='with --as: write no response.png, as run --no-plots')
    replay.set_defaults(func=cmd_replay, profile=None, duration=None)
    return parser


def _kept_note(err) -> str:
    kept = getattr(err, 'kept', None)
    return f'; {kept}' if kept else ''


def _on_sigterm(signum, frame):
    raise Terminated(signum)


STOP_HANDLERS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: _on_sigterm}
"""Every command's own: SIGINT is an interruption even when inherited ignored (a script's
background job starts so), as it is for a ROS run's runner and nodes (rclpy's handler)."""


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = {s: signal.signal(s, handler) for s, handler in STOP_HANDLERS.items()}
    try:
        refuse_empty_paths(args)
        return args.func(args)
    except (ConfigError, ParameterError, CliError, OutputRefused) as err:
        print(f'axis-sim: error: {err}', file=sys.stderr)
        return EXIT_USAGE
    except (RunError, OutputError) as err:
        print(f'axis-sim: error: {err}', file=sys.stderr)
        return 1
    except OSError as err:  # disk full, unwritable output: nothing half-written is left
        where = f'{err.filename}: ' if err.filename else ''
        print(f'axis-sim: error: cannot write output: {where}{err.strerror or err}',
              file=sys.stderr)
        return 1
    except KeyboardInterrupt as err:
        print('axis-sim: interrupted' + _kept_note(err), file=sys.stderr)
        return 130
    except Terminated as err:
        print(f'axis-sim: terminated by {err}' + _kept_note(err), file=sys.stderr)
        return err.status
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)


if __name__ == '__main__':
    sys.exit(main())
