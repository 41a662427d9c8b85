# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim compare``, ``identify`` and ``import``: a run against a measurement.

``identify`` estimates the parameters a recording implies; ``import`` turns a measured
CSV into a run directory whose bag a replay (``--as drive``) plays to the load model.

``cli.build_parser`` registers them with :func:`add_compare`, :func:`add_identify` and
:func:`add_import`;
the analysis modules are imported inside the commands.  Exit status: 0 done; 1 the output
could not be written; 2 bad or unreadable input (one line naming the file, line and
column).  docs/compare.md describes both.
"""

from __future__ import annotations

import json
import os
import sys

from .common import CliError, config_machine, load_machine, machine_options, warn


def add_compare(subparsers) -> None:
    """Register ``compare SIM MEASURED [--out DIR]``."""
    p = subparsers.add_parser(
        'compare', help='a run against a measurement (bag or CSV): delay, RMS and max error',
        description='Align the measurement on the simulated run by cross-correlation '
                    '(sub-sample), then report the RMS and maximum error of each signal both '
                    'have; write compare.json and compare.png.  MEASURED is a bag or a CSV '
                    'with a header of time_s and any of position_m, speed_m_per_s, '
                    'motor_speed_rad_per_s, current_a (docs/compare.md).')
    p.add_argument('sim', metavar='SIM', help="the simulated run's directory or bag")
    p.add_argument('measured', metavar='MEASURED', help='a bag, run directory or .csv file')
    p.add_argument('--out', metavar='DIR',
                   help="where to write (default: the simulated run's directory)")
    p.add_argument('--axis', metavar='NAME',
                   help="the axis of a machine's bag (x_axis, ...; needed there): SIM's, "
                        "and MEASURED's if it is a machine's bag too (a CSV or one axis's "
                        'bag is taken as the measurement of that axis); writes '
                        'compare_NAME.json and compare_NAME.png')
    p.add_argument('--json', action='store_true', help='print compare.json on stdout')
    p.set_defaults(func=cmd_compare)


AXIS_HELP = ("the axis of a machine's bag (x_axis, ...; needed there, the axis's own "
             'machine from its config.yaml); writes identify_NAME.json, .png and .yaml')


def axis_files(names, axis: str | None) -> dict[str, str]:
    """Output file name -> its kind (one of ``names``): ``compare_y_axis.json`` for an axis."""
    if axis is None:
        return {name: name for name in names}
    return {'{0}_{2}{1}'.format(*os.path.splitext(name), axis): name for name in names}


def _write_json(data: dict):
    def write(path: str) -> None:
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(data, f, indent=2)
            f.write('\n')
    return write


def compared_axes(args) -> tuple[str | None, str | None]:
    """``--axis`` for SIM and for MEASURED: for each that is a machine's bag.

    The other, one axis's bag or a CSV, is taken as that axis's (its own axis is not
    checked).  If neither is a machine's, SIM's bag checks the name (its own axis only).
    """
    from ..analysis.analyze import bag_axes
    machines = [bool(args.axis) and bool(bag_axes(path)) for path in (args.sim, args.measured)]
    if not any(machines):
        return args.axis, None
    return tuple(args.axis if machine else None for machine in machines)


def cmd_compare(args) -> int:
    from ..analysis import compare as cmp
    from ..analysis.analyze import bag_axes
    from ..output import write_files
    sim_axis, measured_axis = compared_axes(args)
    try:
        sim = cmp.read_bag_series(args.sim, sim_axis)
        measured = cmp.read_series(args.measured, measured_axis)
        result = cmp.compare(sim, measured)
    except cmp.CompareError as err:
        raise CliError(str(err)) from None
    for series in (sim, measured):
        if series.problem:
            warn(f'{series.source}: {series.problem}; what was recovered is compared')
    summary = result.summary(sim.source, measured.source, cmp.resolution(sim))
    axis = args.axis if measured_axis or bag_axes(args.sim) else None   # a machine's bag
    if axis:
        summary['axis'] = axis
    out = os.path.abspath(args.out or cmp.default_out(args.sim))
    what = f' ({axis})' if axis else ''
    writers = {'compare.json': _write_json(summary),
               'compare.png': lambda path: cmp.plot_comparison(
                   result, path, f'{sim.source}{what} against {measured.source}')}
    files = axis_files(cmp.FILES, axis)
    write_files(out, list(files), 'compare', lambda name, path: writers[files[name]](path))
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        _print_comparison(summary, out, files)
    return 0


def _print_comparison(summary: dict, out: str, files) -> None:
    print(f'delay {summary["delay_s"] * 1e3:.4f} ms (measured behind simulated; resolution '
          f'{summary["delay_resolution_s"] * 1e3:.2g} ms), aligned on '
          f'{summary["aligned_on"]}, correlation {summary["correlation"]:.4f}, overlap '
          f'{summary["overlap_s"]:.4g} s')
    print(f'{"signal":<22} {"unit":<6} {"rms_error":>11} {"max_error":>11} {"rms_sim":>11} '
          f'{"rel_rms":>8}')
    for name, e in summary['signals'].items():
        rel = 'n/a' if e['relative_rms_error'] is None else f'{e["relative_rms_error"]:.3%}'
        print(f'{name:<22} {e["unit"]:<6} {e["rms_error"]:11.4g} {e["max_error"]:11.4g} '
              f'{e["rms_sim"]:11.4g} {rel:>8}')
    print(f'written: {out}/{{{",".join(files)}}}')


def add_identify(subparsers) -> None:
    """Register ``identify BAG [--out DIR] [--kt KT] [--resistance R] [--min-speed W]``."""
    p = subparsers.add_parser(
        'identify', help='J, B, Coulomb and Stribeck friction and Kt of a recording',
        description='Least squares on the rotor balance and the armature equation (eq. 4), '
                    'integrated over each step: total inertia J, viscous B, Coulomb Tc, the '
                    'Stribeck hump Ts and velocity ws (a bounded nonlinear fit) and a torque '
                    'offset at the motor shaft, and Kt (= Ke from the armature, or --kt), '
                    'each with a 95 % confidence interval; a parameter '
                    'the recording does not excite is reported as not identifiable, with '
                    'the reason.  Writes identify.json, identify.png and identify.yaml (a '
                    'parameters fragment).  docs/compare.md.')
    p.add_argument('bag', metavar='BAG', help='run directory or bag')
    p.add_argument('--out', metavar='DIR', help="where to write (default: the run's directory)")
    p.add_argument('--config', metavar='PATH',
                   help="the run's machine, for R (default: config.yaml of the run directory, "
                        'else the built-in default machine)')
    p.add_argument('--kt', type=float, metavar='N*m/A',
                   help='a known torque constant (then the armature equation is not used)')
    p.add_argument('--resistance', type=float, metavar='OHM',
                   help='the armature resistance (default: the machine\'s motor.resistance)')
    p.add_argument('--min-speed', type=float, metavar='RAD_PER_S',
                   help='use only steps faster than this (default: a tenth of the largest '
                        'speed recorded)')
    p.add_argument('--simulate', action='store_true',
                   help='refine J, B, Tc, Ts, ws by output error: candidate machines (the '
                        "run's, with those terms changed) simulated on the batch scheduler "
                        'against the recorded current; removes the 1 ms sampling bias of J '
                        '(needs the machine the bag recorded: its config.yaml)')
    p.add_argument('--axis', metavar='NAME', help=AXIS_HELP)
    p.add_argument('--json', action='store_true', help='print identify.json on stdout')
    p.set_defaults(func=cmd_identify)


def _identify_inputs(args):
    """(recording, source, machine, axis or None), every bad value one CliError line."""
    from ..analysis.analyze import AnalysisError, bag_axis, locate, read_bag
    from ..analysis.identify import recording_from_trace
    from ..model.axes import axis_trace
    from ..model.params import check_option
    if args.kt is not None:
        check_option('--kt', args.kt, 'N*m/A', 0.0, 10.0, lo_open=True)
    if args.resistance is not None:
        check_option('--resistance', args.resistance, 'ohm', 0.0, 100.0, lo_open=True)
    if args.min_speed is not None:
        check_option('--min-speed', args.min_speed, 'rad/s', 0.0, 1e6)
    try:
        where = locate(args.bag, args.out, args.config)
        axis = bag_axis(where.bag, args.axis)
        run = read_bag(where.bag)
    except AnalysisError as err:
        raise CliError(str(err)) from None
    trace = axis_trace(run.trace, axis) if axis else run.trace
    machine = config_machine(where.config, axis)
    resistance = args.resistance
    if resistance is None and args.kt is None:
        resistance = machine['drive.motor'].resistance
        if where.config is None:
            warn('no config.yaml beside the bag: R of the default machine is assumed')
    if not run.complete:
        warn(f'{run.problem or "the bag is incomplete"}; what was recovered is used')
    for module in machine.build_modules():
        if beyond := module.beyond_the_paper():
            warn(f'{beyond}: the rotor balance assumes the paper\'s rigid axis (J is then not '
                 'one inertia)')
    if args.simulate and where.config is not None:
        _refuse_another_demand(trace, machine, where.bag)
    return recording_from_trace(trace, resistance), where, machine, axis


def _refuse_another_demand(trace, machine, bag: str) -> None:
    """CliError unless the bag's demand is the one ``machine`` gives (``--simulate``).

    The candidates are ``machine`` run on its own demand: a bag that recorded another (an
    imported measurement records none: NaN) would be fitted to the wrong run.
    """
    import numpy as np

    from ..model.scheduler import simulate
    recorded = np.asarray(trace.outputs['controller']['demand_position'], dtype=float)
    own = machine.with_overrides([f'run.duration={float(trace.steps[-1] * trace.dt)!r}'])
    expected = simulate(own)['controller.demand_position'][trace.steps]
    if not np.allclose(recorded, expected, rtol=1e-9, atol=1e-12):
        raise CliError(f'--simulate: {bag} did not record the demand of its config.yaml\'s '
                       'machine (an imported measurement records none): the candidates '
                       'would be fitted to another run')


def cmd_identify(args) -> int:
    from ..analysis import identify as ident
    from ..model.batch import BatchError
    from ..output import write_files
    rec, where, machine, axis = _identify_inputs(args)
    if args.simulate and where.config is None:
        raise CliError(f'--simulate: no config.yaml beside {where.bag} (give --config): the '
                       'candidates are the machine that recorded it')
    try:
        result = ident.identify(rec, args.kt, args.min_speed,
                                machine=machine if args.simulate else None)
    except ident.IdentifyError as err:
        raise CliError(f'{where.bag}: {err}') from None
    except BatchError as err:
        raise CliError(f'--simulate: {err}') from None
    summary = result.summary(where.bag)
    if axis:
        summary['axis'] = axis
    fragment = ident.config_fragment(result, result.load_share(rec))
    files = axis_files(ident.FILES, axis)

    def write(name, path):
        kind = files[name]
        if kind == 'identify.json':
            _write_json(summary)(path)
        elif kind == 'identify.yaml':
            with open(path, 'w', encoding='utf-8') as f:
                f.write(fragment)
        else:
            ident.plot_identification(rec, result, path, f'identification from {where.name}'
                                      + (f' ({axis})' if axis else ''))
    write_files(where.out, list(files), 'identify', write)
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        _print_identification(summary, where.out, files)
    return 0


def _print_identification(summary: dict, out: str, files) -> None:
    print(f'Kt from {summary["kt_from"]}; {summary["steps_used"]} steps faster than '
          f'{summary["min_speed_rad_per_s"]:.4g} rad/s')
    for name, p in summary['parameters'].items():
        if p['identifiable']:
            lo, hi = p['ci95']
            note = f'  ({p["note"]})' if p.get('note') else ''
            print(f'{name:<3} {p["value"]:12.6g} {p["unit"]:<10} 95 % [{lo:.6g}, {hi:.6g}]'
                  f'{note}')
        else:
            print(f'{name:<3} not identifiable: {p["reason"]}')
    simulated = summary['stribeck'].get('simulated')
    if simulated and simulated['run']:
        print(f'J, B, Tc, Ts, ws by output error: {simulated["evaluations"]} batches of '
              'candidate machines simulated')
    elif simulated:
        print(f'--simulate not used: {simulated["reason"]}')
    elif summary['stribeck']['reported']:
        print('J, B, Tc, T0 from the Stribeck fit (bounded nonlinear least squares)')
    print(f'written: {out}/{{{",".join(files)}}}')


def add_import(subparsers) -> None:
    """Register ``import MEASURED.csv --out DIR [--config PATH] [--set K=V] [--force]``."""
    from ..output import FORCE_HELP
    p = subparsers.add_parser(
        'import', help='a measured CSV as a run directory (its bag: the drive\'s topics)',
        description='Read a measured CSV (the columns of compare: time_s and any of '
                    'position_m, speed_m_per_s, motor_speed_rad_per_s, current_a) and write '
                    'DIR as a run directory: bag/ with every topic a run records, the drive\'s '
                    'carrying the measurement (what was not measured is NaN), and '
                    'config.yaml, the machine the signals are read with (its lead and ratio, '
                    'encoder, exchange period).  axis-sim replay DIR --as drive then plays '
                    'the measured motion to the load model.  docs/compare.md.')
    p.add_argument('measured', metavar='MEASURED.csv', help='the measured CSV')
    machine_options(p)
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    p.add_argument('--force', action='store_true', help=FORCE_HELP)
    p.set_defaults(func=cmd_import)


def cmd_import(args) -> int:
    from ..analysis.compare import CompareError, read_csv
    from ..analysis.measurement import trace_of
    from ..bag.messages import write_trace
    from ..output import Output
    machine = load_machine(args)
    try:
        trace, interpolated = trace_of(read_csv(args.measured), machine)
    except CompareError as err:
        raise CliError(str(err)) from None
    steps = len(trace) - 1
    if steps < 1:
        raise CliError(f'{args.measured}: shorter than one step of run.exchange_period = '
                       f'{trace.dt:g} s')
    machine = machine.with_overrides([f'run.duration={steps * trace.dt!r}'])
    if interpolated:
        warn(f'{args.measured}: its time stamps are not on the {trace.dt:g} s grid of '
             'run.exchange_period: resampled onto it (linear interpolation)')
    with Output(args.out, args.force, 'import') as output:
        write_trace(trace, os.path.join(output.path, 'bag'), machine=machine)
        with open(os.path.join(output.path, 'config.yaml'), 'w', encoding='utf-8') as f:
            f.write(machine.to_yaml())
        output.publish()
    print(f'{steps + 1} steps of {trace.dt:g} s from {args.measured}; written: '
          f'{os.path.abspath(args.out)}/{{bag,config.yaml}}')
    return 0
