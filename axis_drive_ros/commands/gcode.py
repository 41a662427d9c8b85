# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim gcode-check FILE``: a part program's segments, or why it is refused.

``cli.build_parser`` registers it with :func:`add_gcode_check`.  Exit status: 0 the
program is in the subset (docs/gcode.md); 2 it is not, or the file cannot be read (one
line naming the file and, for the program, its line number).
"""

from __future__ import annotations

import json
import math
import os

from .common import CliError

MM = 1e3          # m -> mm
MM_PER_MIN = 60e3  # m/s -> mm/min


def add_gcode_check(subparsers) -> None:
    """Register ``gcode-check FILE``."""
    p = subparsers.add_parser(
        'gcode-check', help="a G-code program's path segments, or the line it is refused at",
        description='Parse FILE as the G-code subset of docs/gcode.md and print one line per '
                    'segment (its program line, kind, start and end in mm, feed in mm/min, '
                    "an arc's centre and direction, a dwell's seconds); anything outside "
                    'the subset is one line naming the line number and the reason, exit '
                    'status 2.')
    p.add_argument('file', metavar='FILE', help='the part program (text, UTF-8)')
    p.set_defaults(func=cmd_gcode_check)


def read_program(path: str) -> str:
    """The text of the program at ``path``; CliError, one line, if it cannot be read."""
    from ..model.interpolator import read_program as read
    from ..model.params import ParameterError
    try:
        return read(path)
    except ParameterError as err:
        raise CliError(f'{path}: {err.allowed}') from None


def describe(seg) -> str:
    """One line for one segment, in mm, mm/min and s."""
    def point(p):
        return '(' + ', '.join(f'{v * MM:.4f}' for v in p) + ')'
    head = f'line {seg.line:>5}  {seg.kind:<5}'
    if seg.kind == 'dwell':
        return f'{head} at {point(seg.start)} for {seg.dwell:g} s'
    feed = 'rapid' if seg.rapid else f'F {seg.feed * MM_PER_MIN:g} mm/min'
    text = f'{head} {point(seg.start)} -> {point(seg.end)}  {feed}'
    if seg.kind == 'arc':
        way = 'cw' if seg.clockwise else 'ccw'
        text += (f'  centre {point(seg.centre)} r {seg.radius * MM:.4f} {way} '
                 f'{math.degrees(abs(seg.sweep)):.3f} deg')
    return text


def program_segments(path: str) -> list:
    """The segments of the program at ``path``; CliError, ``PATH line N: reason``."""
    from ..model.gcode import GcodeError, parse
    text = read_program(path)
    try:
        return parse(text, program=path)
    except GcodeError as err:
        raise CliError(str(err)) from None


def check_program(args) -> None:
    """``--program FILE`` read and parsed before anything starts; CliError naming its line."""
    if not getattr(args, 'program', None):
        return
    if getattr(args, 'profile', None):
        raise CliError(f'--profile {args.profile}: the demand is the program\'s (--program)')
    program_segments(args.program)


def program_letters(names, option: str = '--program') -> str:
    """The program axes (``'xy'``) of a machine's axes ``names`` (``x_axis``, ``y_axis``).

    CliError, naming ``option`` (where the program was given), for an axis that is not
    ``x_axis``, ``y_axis`` or ``z_axis``: no program letter drives it.
    """
    letters = ''
    for name in names:
        letter = name.removesuffix('_axis')
        if letter not in ('x', 'y', 'z') or not name.endswith('_axis'):
            raise CliError(f'{option}: axis {name} is not x_axis, y_axis or z_axis: no '
                           'program axis drives it')
        letters += letter
    return letters


def program_axes(axes, path: str, option: str = '--program'):
    """``axes`` (a machine of several axes) with every axis following the program ``path``.

    Each axis hosts an interpolator of the same plan (the limits of all the machine's
    axes), following its own letter (``y_axis``: Y).  ``option``: where the program was
    given, for a refusal.
    """
    letters = program_letters(axes.names, option)
    axes = axes.with_overrides(
        [f'interpolator.program.file={json.dumps(os.path.abspath(path))}',
         f'interpolator.program.machine_axes={letters}',
         *(f'{name}.interpolator.program.axis={letter}'
           for name, letter in zip(axes.names, letters))])
    check_one_plan(axes)
    return axes


def machine_file_program(axes) -> str | None:
    """The program the machine file itself names (``interpolator.program.file``), or None.

    CliError (:func:`check_one_plan`'s) if the axes do not all name the same one.
    """
    files = {axes[name]['interpolator.program'].file for name in axes.names}
    if files == {''}:
        return None
    check_one_plan(axes)
    return files.pop()


PLAN_SECTIONS = ('program', 'x_limits', 'y_limits', 'z_limits')
"""The interpolator's components every axis's copy plans the path from."""


def check_one_plan(axes) -> None:
    """CliError if two axes' interpolators would plan different paths.

    Each axis hosts its own interpolator, planning from its own copy of the limits: an axis
    section's ``interpolator`` override would give that axis alone another plan (a contour
    error on a straight line).  Only ``program.axis`` (the letter it follows) may differ.
    """
    first, *others = axes.names
    for section in PLAN_SECTIONS:
        reference = vars(axes[first][f'interpolator.{section}'])
        for name in others:
            for key, value in vars(axes[name][f'interpolator.{section}']).items():
                if key != 'axis' and value != reference[key]:
                    raise CliError(
                        f'interpolator.{section}.{key}: {name} has {value!r}, {first} '
                        f'{reference[key]!r}: every axis must plan the one path (set it '
                        'for every axis: under /** or --set without AXIS.)')


def cmd_gcode_check(args) -> int:
    segments = program_segments(args.file)
    for seg in segments:
        print(describe(seg))
    length = sum(seg.length for seg in segments)
    print(f'{len(segments)} segments, path length {length * MM:.4f} mm')
    return 0
