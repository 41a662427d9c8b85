# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Property: any configuration file with one bad value is refused in one line naming the
file, the key, the value and the allowed range, with exit status 2 and nothing written."""

import contextlib
import io
import math
import os
import tempfile

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from axis_drive_ros.cli import main
from axis_drive_ros.model.machine import SECTIONS, yaml_key

FIELDS = [(section, comp, name, spec) for section, comps in SECTIONS.items()
          for comp, klass in comps.items() for name, spec in klass.specs().items()]


def bad_values(spec):
    """Values outside what ``spec`` allows."""
    if spec.boolean:
        return st.sampled_from([0, 1, 'yes', 2.5])
    if spec.choices:
        return st.text(min_size=1, max_size=8).filter(lambda s: s not in spec.choices)
    if spec.text:
        return st.sampled_from([1.5, 3, True])
    options = [st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.just('fast')]
    number = st.integers if spec.integer else st.floats
    if spec.lo is not None:
        lo = int(spec.lo) if spec.integer else spec.lo
        options.append(number(max_value=lo, exclude_max=not spec.lo_open)
                       if not spec.integer else number(max_value=lo - (0 if spec.lo_open else 1)))
    if spec.hi is not None:
        hi = int(spec.hi) if spec.integer else spec.hi
        options.append(number(min_value=hi, exclude_min=not spec.hi_open)
                       if not spec.integer else number(min_value=hi + (0 if spec.hi_open else 1)))
    return st.one_of(*options).filter(lambda v: not (isinstance(v, float) and v == 0.0
                                                     and spec.lo == 0 and not spec.lo_open))


@st.composite
def bad_config(draw):
    section, comp, name, spec = draw(st.sampled_from(FIELDS))
    return section, comp, name, spec, draw(bad_values(spec))


@settings(max_examples=80, deadline=None)
@given(bad_config())
def test_one_bad_value_one_line_exit_2(case):
    section, comp, name, spec, value = case
    params = {name: value} if not comp else {comp: {name: value}}
    doc = {yaml_key(section): {'ros__parameters': params}}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, 'machine.yaml')
        with open(path, 'w', encoding='utf-8') as f:
            yaml.safe_dump(doc, f)
        out = os.path.join(d, 'out')
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(['run', '--mode', 'pure', '--config', path, '--out', out])
        lines = err.getvalue().strip().splitlines()
        assert code == 2 and len(lines) == 1, lines
        key = '.'.join(p for p in (section, comp, name) if p)
        line = lines[0]
        assert line.startswith(f'axis-sim: error: {path}: ') and 'Traceback' not in line
        if section == 'run' and name == 'internal_step' and 'multiple' in line:
            assert 'run.exchange_period' in line   # a valid value, but not a divisor
        else:
            assert key in line and (spec.range_text() in line or 'true or false' in line)
        assert sorted(os.listdir(d)) == ['machine.yaml']


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(FIELDS), st.text(alphabet='abcdefghijklmnopqrstuvwxyz_', min_size=1,
                                        max_size=3))
def test_misspelt_key_gets_a_suggestion(field, typo):
    section, comp, name, _ = field
    wrong = name + typo
    if any(wrong == n for s, c, n, _ in FIELDS if (s, c) == (section, comp)):
        return
    params = {wrong: 1.0} if not comp else {comp: {wrong: 1.0}}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, 'm.yaml')
        with open(path, 'w', encoding='utf-8') as f:
            yaml.safe_dump({yaml_key(section): {'ros__parameters': params}}, f)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(['run', '--mode', 'pure', '--config', path, '--out', f'{d}/o'])
        line, = err.getvalue().strip().splitlines()
        assert code == 2 and wrong in line and 'unknown parameter' in line
        assert os.listdir(d) == ['m.yaml']
