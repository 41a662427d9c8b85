# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Property: whatever ``--set`` assignments, configuration file, ``--ros-param`` and
``--namespace`` a user gives, axis-sim never fails with a traceback (exit status 0, 1 or
2, and one error line at most) and writes nothing outside the run's own output."""

import contextlib
import io
import os
import tempfile

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from axis_drive_ros.cli import main
from axis_drive_ros.model.machine import SECTIONS
from axis_drive_ros.runner import node_parameter_table

KEYS = ['.'.join(p for p in (section, comp, name) if p)
        for section, comps in SECTIONS.items() for comp, klass in comps.items()
        for name in klass.specs()]
# Kept as they are by every run here: the run stays a few steps long.
PINNED = ('run.duration', 'run.exchange_period', 'run.internal_step')

WORD = st.text(alphabet='abcdefghijklmnopqrstuvwxyz_.*/ =', max_size=12)
KEY = st.one_of(st.sampled_from([k for k in KEYS if k not in PINNED]), WORD,
                st.sampled_from(['', '.', 'run', 'run.', 'load..mass', 'drive.motor']))
VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers().map(str),
    st.sampled_from(['9' * 400, '-' + '9' * 5000, '1e400', '0x10', '.inf', 'null', '~',
                     'true', 'no', '[1, 2', '{a: 1}', '[]', '!!python/object:os.system',
                     '&a [*a]', "'quoted'", 'trapezoid', 'sine', 'chirp', '1_000', '']),
    st.text(max_size=8))
ASSIGNMENT = st.builds(lambda k, v, eq: f'{k}{eq}{v}', KEY, VALUE,
                       st.sampled_from(['=', '=', '==', '']))

ROS_NAMES = [f'{node}.{name}' for node, table in node_parameter_table().items()
             for name in table]
ROS_PARAM = st.builds(lambda k, v: f'{k}={v}', st.one_of(
    st.sampled_from(ROS_NAMES), st.sampled_from(['recorder.nothing', 'nobody.x', 'drive.run',
                                                 'load.slide.mass', 'controller']), WORD),
    st.one_of(VALUE, st.sampled_from(['out2', '../elsewhere', '/tmp', 'none', 'lz4', '[a]'])))
NAMESPACE = st.one_of(st.none(), st.sampled_from(['/', '/x_axis', '/a/b', '/a b', 'x']),
                      st.text(alphabet='ab1_/ ', max_size=6))

NODE = st.sampled_from(['/**', '/**/load', '/**/drive', '/**/controller', '/**/recorder',
                        'load', '/x_axis/load', '/**/nobody', 'ros__parameters'])
LEAF = st.one_of(st.floats(allow_nan=True), st.integers(), st.booleans(), st.none(),
                 st.text(max_size=6), st.lists(st.integers(), max_size=2))
BLOCK = st.recursive(LEAF, lambda inner: st.dictionaries(
    st.one_of(st.sampled_from(['ros__parameters', 'slide', 'motor', 'mass', 'demand',
                               'profile', 'frequency', 'lockstep_window']), st.text(max_size=5)),
    inner, max_size=3), max_leaves=6)
DOCUMENT = st.one_of(
    st.dictionaries(NODE, BLOCK, max_size=3).map(lambda d: yaml.safe_dump(d).encode()),
    st.dictionaries(NODE, st.dictionaries(st.just('ros__parameters'), BLOCK), max_size=3)
      .map(lambda d: yaml.safe_dump(d).encode()),
    st.binary(max_size=64),
    st.text(max_size=64).map(lambda t: t.encode('utf-8', 'surrogatepass')),
    st.sampled_from([b'', b'a: 1\na: 2\n', b'/**:\n  ros__parameters:\n    duration: [\n',
                     b'- 1\n- 2\n', b'\xff\xfe', b'/**: &x\n  ros__parameters: *x\n']))


def snapshot(root: str) -> dict[str, tuple[int, int]]:
    """Every path under ``root`` with its size and modification time."""
    out = {}
    for where, dirs, files in os.walk(root):
        for name in dirs + files:
            path = os.path.join(where, name)
            st_ = os.lstat(path)
            out[os.path.relpath(path, root)] = (st_.st_size, st_.st_mtime_ns)
    return out


def axis_sim(argv: list[str]) -> tuple[int, str]:
    """``main(argv)`` in this process: its exit status and stderr (an exception fails)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(argv)
        except SystemExit as exit_:          # argparse's usage errors
            status = exit_.code
    return status, err.getvalue()


def check(command: list[str], sets: list[str], document: bytes | None,
          extra: list[str] = ()) -> None:
    with tempfile.TemporaryDirectory() as sandbox:
        (open(os.path.join(sandbox, 'mine.txt'), 'w')).close()   # a user's file beside
        argv = list(command)
        if document is not None:
            path = os.path.join(sandbox, 'machine.yaml')
            with open(path, 'wb') as f:
                f.write(document)
            argv += ['--config', path]
        for assignment in sets:
            argv += ['--set', assignment]
        argv += list(extra)
        out = os.path.join(sandbox, 'out')
        if command[0] == 'run':
            argv += ['--set', 'run.exchange_period=0.001', '--set', 'run.internal_step=0.0001',
                     '--duration', '0.004', '--out', out]
        before = snapshot(sandbox)
        cwd = os.getcwd()
        os.chdir(sandbox)
        try:
            status, err = axis_sim(argv)
        finally:
            os.chdir(cwd)
        after = snapshot(sandbox)
    assert status in (0, 1, 2), (argv, status, err)
    assert 'Traceback' not in err, err
    errors = [line for line in err.splitlines() if 'error' in line]
    assert len(errors) <= 1 and (status == 0) == (not errors), (argv, err)
    outside = {p: v for p, v in after.items() if p != 'out' and not p.startswith('out/')}
    assert outside == before, (argv, sorted(set(outside) ^ set(before)))
    if status != 0:
        assert 'out' not in after, (argv, err)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(ASSIGNMENT, max_size=4), st.none() | DOCUMENT)
def test_params_never_a_traceback(sets, document):
    check(['params'], sets, document)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(ASSIGNMENT, max_size=3), st.none() | DOCUMENT, st.lists(ROS_PARAM, max_size=2),
       NAMESPACE)
def test_pure_run_never_a_traceback_nor_a_write_outside_its_output(sets, document, ros_params,
                                                                   namespace):
    extra = [a for p in ros_params for a in ('--ros-param', p)]
    extra += ['--namespace', namespace] if namespace is not None else []
    check(['run', '--mode', 'pure', '--quiet'], sets, document, extra)
