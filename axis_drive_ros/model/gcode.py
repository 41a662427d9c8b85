# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""G-code subset parser: a part program as path segments in metres (docs/gcode.md).

The subset (RS274/NGC, as LinuxCNC reads it): G0 rapid, G1 line, G2/G3 arc in the XY
plane (G17) with I/J (centre offset from the start, always incremental) or R (radius;
negative: the arc of more than 180 deg), F feed per minute, G90/G91 absolute/incremental
coordinates, G20/G21 inch/mm, G4 dwell with P in seconds, comments ``( )`` and ``;``,
N line numbers, blank lines and a ``%`` line.  Anything else is refused before anything
runs, with :class:`GcodeError`: one line naming the program's line number and the reason.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

MM = 1e-3
INCH = 25.4e-3
ARC_TOLERANCE = 5e-6
"""m: how far an arc's end may be off its circle (the radius at the end against the radius
at the start, I/J; half the chord beyond |R|, R).  5 um covers coordinates rounded to
0.001 mm or 0.0001 inch; LinuxCNC's own check is of this order."""

G_CODES = {0: 'motion', 1: 'motion', 2: 'motion', 3: 'motion', 4: 'dwell', 17: 'plane',
           20: 'units', 21: 'units', 90: 'distance', 91: 'distance'}
"""The G words of the subset -> their modal group (two of one group on a line: refused)."""
OTHER_PLANES = {18: 'G18 (XZ plane)', 19: 'G19 (YZ plane)'}
LETTERS = frozenset('GXYZIJRFPN')
SUBSET = 'G0 G1 G2 G3 G4 G17 G20 G21 G90 G91 with X Y Z I J R F P, N line numbers'
WORD = re.compile(r'([A-Za-z])\s*([+-]?(?:\d+\.?\d*|\.\d+))')


class GcodeError(ValueError):
    """A program outside the subset; the message is one line: ``line N: reason``.

    Parameters
    ----------
    line : int
        Line number in the program text (1 = first line; not the N word).
    reason : str
        What is wrong and what would be accepted.
    program : str
        Name of the program (a file name), put in front of the line number if given.
    """

    def __init__(self, line: int, reason: str, program: str = ''):
        self.line, self.reason, self.program = line, reason, program
        where = f'{program} line {line}' if program else f'line {line}'
        super().__init__(f'{where}: {reason}')


@dataclass(frozen=True)
class Segment:
    """One move of a program: a line, an arc or a dwell, in metres and seconds.

    ==========  =======  ==================================================================
    field       unit     meaning
    ==========  =======  ==================================================================
    kind        -        'line', 'arc' or 'dwell'
    line        -        line number of the program text it came from
    start, end  m        (x, y, z) where it starts and ends (a dwell: both where it holds)
    feed        m/s      programmed path speed; 0 for a rapid (G0: the rapid parameter)
                         and for a dwell
    rapid       -        True for G0
    centre      m        (x, y) of an arc's circle, else None
    clockwise   -        an arc's direction seen from +Z (G2 True, G3 False), else None
    dwell       s        how long a dwell holds, else 0
    ==========  =======  ==================================================================
    """

    kind: str
    line: int
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    feed: float = 0.0
    rapid: bool = False
    centre: tuple[float, float] | None = None
    clockwise: bool | None = None
    dwell: float = 0.0

    @property
    def radius(self) -> float:
        """An arc's radius (m), from its centre to its start."""
        return math.dist(self.start[:2], self.centre)

    @property
    def sweep(self) -> float:
        """An arc's signed angle from start to end (rad; + counter-clockwise), in (0, 2 pi]."""
        cx, cy = self.centre
        a0 = math.atan2(self.start[1] - cy, self.start[0] - cx)
        a1 = math.atan2(self.end[1] - cy, self.end[0] - cx)
        turn = (a0 - a1) if self.clockwise else (a1 - a0)
        turn %= 2.0 * math.pi
        if turn <= 1e-12:          # end on start: a full circle (I/J only)
            turn = 2.0 * math.pi
        return -turn if self.clockwise else turn

    @property
    def length(self) -> float:
        """Path length (m): the chord of a line, radius x angle of an arc, 0 for a dwell."""
        if self.kind == 'arc':
            return self.radius * abs(self.sweep)
        return math.dist(self.start, self.end)


@dataclass
class _Modal:
    """The modal state a line starts with and may change."""

    motion: int | None = None
    scale: float = MM
    absolute: bool = True
    feed: float | None = None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)


def parse(text: str, program: str = '',
          start: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> list[Segment]:
    """The segments of the program ``text`` (the machine starts at ``start``, m).

    Raises
    ------
    GcodeError
        For the first line outside the subset, naming its number and the reason.
    """
    state = _Modal(position=tuple(float(v) for v in start))
    segments: list[Segment] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        try:
            words = _words(_strip_comments(raw))
            segments.extend(_execute(words, state, number))
        except _Refusal as refusal:
            raise GcodeError(number, str(refusal), program) from None
    return segments


class _Refusal(Exception):
    """Why the current line is refused (GcodeError adds the line number)."""


def _strip_comments(raw: str) -> str:
    """The line without its ``( )`` comments and what follows a ``;`` outside them."""
    code, inside = [], False
    for char in raw:
        if char == '(':
            if inside:
                raise _Refusal("'(' inside a comment: comments do not nest")
            inside = True
        elif char == ')':
            if not inside:
                raise _Refusal("')' without '('")
            inside = False
        elif not inside:
            if char == ';':
                break
            code.append(char)
    if inside:
        raise _Refusal("'(' comment not closed on its line")
    return ''.join(code)


def _words(code: str) -> dict[str, float]:
    """{letter: value} of one line; an unknown or repeated letter, or junk, is refused."""
    if code.strip() == '%':
        return {}
    words: dict[str, float] = {}
    position = 0
    for match in WORD.finditer(code):
        _no_junk(code[position:match.start()])
        position = match.end()
        letter, value = match.group(1).upper(), float(match.group(2))
        if not math.isfinite(value):
            raise _Refusal(f"'{match.group(0).strip()[:20]}...': the number is too large")
        if letter == 'G':
            _check_g(value)
            letter = f'G{int(value)}'
        elif letter not in LETTERS:
            raise _Refusal(f"unknown word '{match.group(0).strip()}' (the subset: {SUBSET})")
        if letter in words:
            raise _Refusal(f"'{letter}' twice on one line")
        words[letter] = value
    _no_junk(code[position:])
    if 'N' in words and next(iter(words)) != 'N':
        raise _Refusal('N (line number) must be the first word of its line')
    words.pop('N', None)
    return words


def _no_junk(text: str) -> None:
    if text.strip():
        raise _Refusal(f"'{text.strip()}' is not a word (a letter and a number)")


def _check_g(value: float) -> None:
    code = int(value) if value.is_integer() else None
    if code in OTHER_PLANES:
        raise _Refusal(f'{OTHER_PLANES[code]} is not in the subset: arcs only in G17 (XY)')
    if code not in G_CODES:
        raise _Refusal(f"unknown word 'G{value:g}' (the subset: {SUBSET})")


def _execute(words: dict[str, float], state: _Modal, number: int) -> list[Segment]:
    """Apply one line's words to ``state``; the segments it moves (none, one or a dwell)."""
    _one_per_group(words)
    if 'G20' in words or 'G21' in words:
        state.scale = INCH if 'G20' in words else MM
    if 'G90' in words or 'G91' in words:
        state.absolute = 'G90' in words
    if 'F' in words:
        if words['F'] <= 0:
            raise _Refusal(f"F{words['F']:g}: the feed must be > 0 (units per minute)")
        state.feed = words['F'] * state.scale / 60.0
    if 'G4' in words:
        return [_dwell(words, state, number)]
    if 'P' in words:
        raise _Refusal('P only with G4 (dwell seconds)')
    for code in (0, 1, 2, 3):
        if f'G{code}' in words:
            state.motion = code
    if not any(axis in words for axis in 'XYZIJR'):
        return []
    return _move(words, state, number)


def _one_per_group(words: dict[str, float]) -> None:
    seen: dict[str, str] = {}
    for word in words:
        group = G_CODES.get(int(word[1:])) if word.startswith('G') else None
        if group in ('motion', 'dwell'):
            group = 'motion'       # G4 with a motion on its line: which one moves?
        if group in seen:
            raise _Refusal(f'{seen[group]} and {word} on one line: one of them only')
        if group:
            seen[group] = word


def _dwell(words: dict[str, float], state: _Modal, number: int) -> Segment:
    extra = [w for w in words if w not in ('P', 'F') and not w.startswith('G')]
    if extra:
        raise _Refusal(f"G4 takes only P (seconds), not {', '.join(extra)}")
    if 'P' not in words:
        raise _Refusal('G4 without P: the dwell in seconds (G4 P0.5)')
    if words['P'] < 0:
        raise _Refusal(f"G4 P{words['P']:g}: the dwell must be >= 0 s")
    here = state.position
    return Segment('dwell', number, here, here, dwell=words['P'])


def _move(words: dict[str, float], state: _Modal, number: int) -> list[Segment]:
    if state.motion is None:
        raise _Refusal('coordinates without a motion mode: G0, G1, G2 or G3 first')
    if state.motion != 0 and state.feed is None:
        raise _Refusal(f'G{state.motion} without a feed: F (units per minute) on or before '
                       'the first G1/G2/G3')
    end = _target(words, state)
    start = state.position
    state.position = end
    if state.motion in (0, 1):
        if any(k in words for k in 'IJR'):
            raise _Refusal(f'I, J and R only with G2/G3, not G{state.motion}')
        if math.dist(start, end) == 0.0:
            return []          # a move to where it is: nothing to interpolate
        if state.motion == 0:
            return [Segment('line', number, start, end, rapid=True)]
        return [Segment('line', number, start, end, feed=state.feed)]
    return [_arc(words, state, number, start, end)]


def _target(words: dict[str, float], state: _Modal) -> tuple[float, float, float]:
    """Where the line's X, Y, Z lead (m): absolute (G90) or from here (G91)."""
    target = list(state.position)
    for i, axis in enumerate('XYZ'):
        if axis in words:
            value = words[axis] * state.scale
            target[i] = value if state.absolute else target[i] + value
    return tuple(target)


def _arc(words, state: _Modal, number: int, start, end) -> Segment:
    clockwise = state.motion == 2
    name = f'G{state.motion}'
    if end[2] != start[2]:
        raise _Refusal(f'{name} moves Z: helical arcs are not in the subset (XY arcs only)')
    has_ij, has_r = ('I' in words or 'J' in words), 'R' in words
    if has_ij and has_r:
        raise _Refusal(f'{name} with both R and I/J: give one of them')
    if not (has_ij or has_r):
        raise _Refusal(f'{name} without I/J or R: the arc has no centre')
    if has_r:
        centre = _centre_from_radius(words['R'] * state.scale, start, end, clockwise, name)
    else:
        offset = (words.get('I', 0.0) * state.scale, words.get('J', 0.0) * state.scale)
        centre = _centre_from_offset(offset, start, end, name)
    return Segment('arc', number, start, end, feed=state.feed, centre=centre,
                   clockwise=clockwise)


def _centre_from_radius(radius, start, end, clockwise: bool, name: str):
    """The centre of the arc of signed ``radius`` (< 0: more than 180 deg) start -> end.

    The centre lies on the chord's perpendicular bisector, sqrt(R^2 - (c/2)^2) from the
    chord's middle: on its left for a counter-clockwise arc of at most 180 deg (R > 0),
    on its right for a clockwise one; a negative R swaps the sides.
    """
    if radius == 0.0:
        raise _Refusal(f'{name} R0: the radius must not be 0')
    dx, dy = end[0] - start[0], end[1] - start[1]
    chord = math.hypot(dx, dy)
    if chord == 0.0:
        raise _Refusal(f'{name} with R ends where it starts: the centre is undefined '
                       '(a full circle needs I/J)')
    half = chord / 2.0
    if half > abs(radius) + ARC_TOLERANCE:
        raise _Refusal(f'{name} end is not on its circle: R{abs(radius) / MM:g} mm is '
                       f'shorter than half the chord ({half / MM:g} mm; tolerance '
                       f'{ARC_TOLERANCE / MM:g} mm)')
    rise = math.sqrt(max(radius * radius - half * half, 0.0))
    left = (-dy / chord, dx / chord)
    side = (1.0 if not clockwise else -1.0) * (1.0 if radius > 0 else -1.0)
    mid = ((start[0] + end[0]) / 2.0, (start[1] + end[1]) / 2.0)
    return (mid[0] + side * rise * left[0], mid[1] + side * rise * left[1])


def _centre_from_offset(offset, start, end, name: str):
    """The centre start + (I, J), refused if the end is off its circle by > ARC_TOLERANCE.

    Within the tolerance the centre is moved to the nearest point of the chord's
    perpendicular bisector, so that the arc is a true circle through both end points.
    """
    centre = (start[0] + offset[0], start[1] + offset[1])
    r_start = math.dist(start[:2], centre)
    r_end = math.dist(end[:2], centre)
    if r_start == 0.0:
        raise _Refusal(f'{name} I0 J0: the centre is the start point (radius 0)')
    if abs(r_end - r_start) > ARC_TOLERANCE:
        raise _Refusal(f'{name} end is not on its circle: radius {r_start / MM:g} mm at the '
                       f'start, {r_end / MM:g} mm at the end (tolerance '
                       f'{ARC_TOLERANCE / MM:g} mm)')
    dx, dy = end[0] - start[0], end[1] - start[1]
    chord = math.hypot(dx, dy)
    if chord == 0.0:
        return centre              # a full circle
    ux, uy = dx / chord, dy / chord
    along = (centre[0] - start[0]) * ux + (centre[1] - start[1]) * uy - chord / 2.0
    return (centre[0] - along * ux, centre[1] - along * uy)


def circle_test_program(radius: float, feed: float, clockwise: bool = False,
                        centre: tuple[float, float] = (0.0, 0.0),
                        overrun_deg: float = 90.0) -> tuple[str, int]:
    """The ISO 230-4 circular test as a program in the subset, and the measured circle's line.

    A rapid to the lead-in's start, a lead-in arc of ``overrun_deg``, the full circle
    measured (starting and ending at angle 0, +X of ``centre``), a lead-out arc of
    ``overrun_deg``: the arcs meet tangentially on one circle, so the path speed is the
    feed all through the measured circle and the starting and stopping happen outside it.

    Parameters
    ----------
    radius, centre : m
        The nominal circle.
    feed : m/s
        Path speed around it.
    clockwise : bool
        G2 if True, else G3.
    overrun_deg : float
        Angle of the lead-in and of the lead-out arc, in (0, 180] deg.
    """
    if not 0.0 < overrun_deg <= 180.0:
        raise ValueError(f'overrun_deg = {overrun_deg!r}: must be in (0, 180] deg')
    turn = -1.0 if clockwise else 1.0
    cx, cy = centre[0] / MM, centre[1] / MM
    r = radius / MM

    def at(deg):
        angle = math.radians(deg)
        return cx + r * math.cos(angle), cy + r * math.sin(angle)
    code = 'G2' if clockwise else 'G3'
    x0, y0 = at(-turn * overrun_deg)
    x1, y1 = at(turn * overrun_deg)
    lines = ['G21 G90 G17 (ISO 230-4 circular test)',
             f'G0 X{x0:.6f} Y{y0:.6f}',
             f'{code} X{cx + r:.6f} Y{cy:.6f} I{cx - x0:.6f} J{cy - y0:.6f} F{feed * 60e3:.6f}',
             f'{code} I{-r:.6f} J0 (measured)',
             f'{code} X{x1:.6f} Y{y1:.6f} I{-r:.6f} J0']
    return '\n'.join(lines) + '\n', 4
