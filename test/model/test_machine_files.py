# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A parameters file's refusals word for word, a node's own parameters in its section, the
run's step checks (mutation pass on machine.py: what test_bad_config's subprocess runs and
test_machine_parts leave open)."""


import pytest
from conftest import python_under_c_locale

from axis_drive_ros.model.machine import ConfigError, Machine, RunParams, yaml_scalar
from axis_drive_ros.model.params import ParameterError


def refusal(path, data: bytes, **load) -> str:
    path.write_bytes(data)
    with pytest.raises(ConfigError) as caught:
        Machine.load(str(path), **load)
    return str(caught.value)


@pytest.mark.parametrize('data, message', [
    (b'#' * (1 << 20) + b'\n',
     'more than 1048576 characters: too large for a parameters file'),
    (b'a: 1\n\xff\xfe',
     'not a text file (byte 5: not UTF-8); expected a ROS 2 parameters file (YAML)'),
    # 'a: b: c': the second ':' is the fifth character of line 1
    (b'a: b: c\n', 'malformed YAML at line 1, column 5: mapping values are not allowed here'),
    # a control character: PyYAML's reader refuses it with no mark and no problem text
    (b'a: \x07\n', 'malformed YAML: invalid YAML'),
    (b'a: ' + b'7' * 5000 + b'\n',
     'malformed YAML: Exceeds the limit (4300 digits) for integer string conversion'),
    (b'- a\n', 'top level must be a mapping of node names'),
    (b'/x_axis/**:\n  ros__parameters: {}\n',
     "/x_axis/**: an axis of a machine of several axes; this command takes one axis's file "
     "(config/axis.yaml's form): `axis-sim run --machine FILE` runs a machine"),
    (b'/**/nothing:\n  ros__parameters: {}\n',
     "/**/nothing: unknown node section; did you mean '/**/cutting_force'? (one of /**, "
     "/**/controller, /**/drive, /**/load, /**/cutting_force, /**/interpolator, "
     "or a node's full name)"),
], ids=['too-large', 'not-utf-8', 'marked', 'unmarked', 'long-integer', 'list',
        'axis-section', 'unknown-section'])
def test_a_bad_file_is_refused_in_one_line_naming_it(tmp_path, data, message):
    path = tmp_path / 'bad.yaml'
    assert refusal(path, data) == f'{path}: {message}'


def test_a_file_is_read_as_utf_8_whatever_the_locale(tmp_path):
    # Under the C locale (no UTF-8 coercion or mode) open() would decode ASCII and refuse
    # the micro sign as 'not a text file'.
    path = tmp_path / 'config.yaml'
    path.write_text('# mass in kg (1 \u00b5m = 1e-6 m)\n'
                    '/**/load:\n  ros__parameters:\n    slide: {mass: 50.0}\n', encoding='utf-8')
    assert python_under_c_locale(
        'import sys; from axis_drive_ros.model.machine import Machine; '
        'print(Machine.load(sys.argv[1])["load.slide"].mass)', str(path)) == (0, '50.0\n', '')


def test_a_nodes_own_parameter_in_its_section_is_skipped_only_where_it_is_declared(tmp_path):
    path = tmp_path / 'config.yaml'
    data = b'/**/controller:\n  ros__parameters:\n    extra: 1\n    position_controller: {}\n'

    def declared(node):
        return {'extra'} if node == 'controller' else set()

    path.write_bytes(data)
    assert Machine.load(str(path), node_parameters=declared) == Machine.default()
    assert refusal(path, data) == f'{path}: controller.extra = 1: unknown component'
    assert refusal(path, data.replace(b'controller', b'drive', 1),
                   node_parameters=declared) == f'{path}: drive.extra = 1: unknown component'


def test_an_exchange_period_whose_float_quotient_is_off_by_rounding_is_a_whole_multiple():
    # 0.1 s / 1 us is 100000 exactly in decimals, 100000.00000000001 in binary floats
    run = RunParams(exchange_period=0.1, internal_step=1e-6)
    assert run.substeps == 100000


def test_a_run_shorter_than_one_exchange_period_is_refused():
    # 1e-12 s / 1 ms is 1e-9 exactly in floats: the bound itself, zero steps
    with pytest.raises(ParameterError) as caught:
        RunParams(duration=1e-12)
    assert str(caught.value) == ('duration = 1e-12: fewer than one step of '
                                 'exchange_period = 0.001 s')


@pytest.mark.parametrize('value, text', [
    # the words rcl's parameters file parser reads as booleans, in any case: quoted
    ('y', "'y'"), ('Y', "'Y'"), ('no', "'no'"), ('On', "'On'"), ('OFF', "'OFF'"),
    ('x', 'x'), ('xy', 'xy'), ('', "''"), (True, 'true'), (3, '3'),
    (1.0, '1.0'), (1e-6, '1.0e-06')])
def test_a_scalar_is_written_as_rcl_reads_it_back(value, text):
    assert yaml_scalar(value) == text
