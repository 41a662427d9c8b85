# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter validation: ranges, types, unknown keys, YAML files and overrides."""

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from axis_drive_ros.model.ballscrew import BallscrewParams
from axis_drive_ros.model.coupling import CouplingParams
from axis_drive_ros.model.cutting import CuttingForceParams
from axis_drive_ros.model.machine import SECTIONS, ConfigError, Machine, RunParams
from axis_drive_ros.model.motor import MotorParams
from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.model.slide import SlideParams

CLASSES = [(f'{s}.{c}' if c else s, k) for s, comps in SECTIONS.items() for c, k in comps.items()]
NUMERIC = [(where, cls, name, spec) for where, cls in CLASSES for name, spec in cls.specs().items()
           if not spec.choices and not spec.text and not isinstance(getattr(cls(), name), bool)]
INTEGER = {(cls, name) for _, cls, name, spec in NUMERIC if spec.integer}
FLAGS = [(cls, name) for _, cls in CLASSES for name in cls.specs()
         if isinstance(getattr(cls(), name), bool)]
CHOICES = [(cls, name, spec.choices) for _, cls in CLASSES
           for name, spec in cls.specs().items() if spec.choices]

# Regression (found by these tests, fixed since): params.Spec.check converts integer fields
# with int() before the finiteness check: NaN raises a bare ValueError and inf an
# OverflowError, neither naming the key


def _ids(cases):
    return [f'{c[1].__name__}.{c[2]}' for c in cases]


def _one_line(err, *parts):
    text = str(err)
    assert '\n' not in text
    for part in parts:
        assert part in text, f'{part!r} not in {text!r}'
    return text


def _range_parts(spec):
    parts = []
    if spec.lo is not None:
        parts.append(f'{spec.lo:g}')
    if spec.hi is not None:
        parts.append(f'{spec.hi:g}')
    return parts


def test_field_inventory():
    # every component the machine is built from is covered below
    names = {cls.__name__ for _, cls in CLASSES}
    assert {'SlideParams', 'MotorParams', 'CouplingParams', 'BallscrewParams', 'BearingParams',
            'AmplifierParams', 'PreamplifierParams', 'EncoderParams', 'TachometerParams',
            'DemandParams', 'PositionControllerParams', 'RunParams'} <= names
    assert len(NUMERIC) > 40
    assert ('EncoderParams', 'counts_per_rev') in {(c.__name__, n) for c, n in INTEGER}


@pytest.mark.parametrize('cls, name, value', [
    (SlideParams, 'mass', -1.0), (SlideParams, 'mass', 0.0),
    (MotorParams, 'rotor_inertia', -1e-3), (CouplingParams, 'driving_inertia', -1e-6),
    (CouplingParams, 'driven_inertia', -2.0), (BallscrewParams, 'inertia', -8.1e-4),
    (CouplingParams, 'efficiency', 1.01), (CouplingParams, 'efficiency', 0.0),
    (CouplingParams, 'efficiency', -0.5),
    (BallscrewParams, 'efficiency', 1.0000001), (BallscrewParams, 'efficiency', 0.0),
    (BallscrewParams, 'lead', 0.0), (BallscrewParams, 'lead', -0.01),
    (MotorParams, 'resistance', 0.0), (MotorParams, 'inductance', 2.0),
])
def test_named_out_of_range_rejected(cls, name, value):
    spec = cls.specs()[name]
    with pytest.raises(ParameterError) as err:
        cls(**{name: value})
    _one_line(err.value, name, repr(value), *_range_parts(spec), spec.unit)
    assert err.value.key == name


@pytest.mark.parametrize('cls, name, value', [
    (CouplingParams, 'efficiency', 1.0), (BallscrewParams, 'efficiency', 1.0),
    (CouplingParams, 'driving_inertia', 0.0), (SlideParams, 'mass', 1e5),
    (BallscrewParams, 'lead', 1e-6), (MotorParams, 'viscous_friction', 0.0),
])
def test_boundary_values_accepted(cls, name, value):
    assert getattr(cls(**{name: value}), name) == value


def _nonfinite_cases():
    cases = []
    for where, cls, name, spec in NUMERIC:
        for value in (math.nan, math.inf, -math.inf):
            cases.append(pytest.param(cls, name, spec, value,
                                      id=f'{cls.__name__}.{name}={value}'))
    return cases


@pytest.mark.parametrize('cls, name, spec, value', _nonfinite_cases())
def test_nonfinite_rejected(cls, name, spec, value):
    with pytest.raises(ParameterError) as err:
        cls(**{name: value})
    _one_line(err.value, name, repr(value), *_range_parts(spec))


@pytest.mark.parametrize('where, cls, name, spec', NUMERIC, ids=_ids(NUMERIC))
def test_non_numbers_rejected(where, cls, name, spec):
    for value in ('1.0', '0', None, True, [1.0], {'v': 1}):
        with pytest.raises(ParameterError) as err:
            cls(**{name: value})
        text = _one_line(err.value, name, repr(value), *_range_parts(spec))
        assert ('a number' in text) or ('an integer' in text)


@pytest.mark.parametrize('cls, name', FLAGS, ids=[f'{c.__name__}.{n}' for c, n in FLAGS])
def test_flags_accept_only_booleans(cls, name):
    for value in (True, False):
        assert getattr(cls(**{name: value}), name) is value
    for value in (1, 0, 1.0, 'true', 'yes', None):
        with pytest.raises(ParameterError) as err:
            cls(**{name: value})
        _one_line(err.value, name, repr(value))


TEXTS = [(cls, name) for _, cls in CLASSES for name, spec in cls.specs().items() if spec.text]


CHECKED_TEXTS = {('ProgramParams', 'file'): str(Path(__file__).parents[1] / 'data' / 'x_move.nc'),
                 ('ProgramParams', 'machine_axes'): 'xy'}
"""Texts checked beyond their type (a program must parse, the axes be letters): a good one."""


@pytest.mark.parametrize('cls, name', TEXTS, ids=[f'{c.__name__}.{n}' for c, n in TEXTS])
def test_text_accepts_only_strings(cls, name):
    text = CHECKED_TEXTS.get((cls.__name__, name), 'any text')
    assert getattr(cls(**{name: text}), name) == text
    for value in (1.0, 0, True, None, ['a']):
        with pytest.raises(ParameterError) as err:
            cls(**{name: value})
        _one_line(err.value, name, repr(value), 'must be text')


@pytest.mark.parametrize('cls, name, choices', CHOICES,
                         ids=[f'{c.__name__}.{n}' for c, n, _ in CHOICES])
def test_choices(cls, name, choices):
    for value in choices:
        extra = {'ratio': 1.0} if (cls, value) == (CouplingParams, 'direct') else {}
        if (cls, value) == (CuttingForceParams, 'csv'):
            extra = {'csv_file': str(Path(__file__).parents[1] / 'data' / 'cutting_profile.csv')}
        if cls.__name__ == 'ProgramParams':      # the axis must be one of the machine's
            extra = {'machine_axes': 'xyz'}
        assert getattr(cls(**{name: value}, **extra), name) == value
    for value in ('bogus', choices[0].upper(), 1.0, None):
        with pytest.raises(ParameterError) as err:
            cls(**{name: value})
        _one_line(err.value, name, repr(value), *choices)


@pytest.mark.parametrize('where, cls', CLASSES, ids=[c.__name__ for _, c in CLASSES])
def test_unknown_key_suggests_closest(where, cls):
    for name in cls.specs():
        typo = name + 'x'
        with pytest.raises(ParameterError) as err:
            cls.from_dict({typo: 1.0})
        _one_line(err.value, typo, f"did you mean '{name}'")
    with pytest.raises(ParameterError) as err:
        cls.from_dict({'zzzzqqqq': 1.0})
    text = _one_line(err.value, 'zzzzqqqq', 'unknown')
    assert 'did you mean' not in text


def test_integer_field():
    from axis_drive_ros.model.sensors import EncoderParams
    assert EncoderParams(counts_per_rev=4096.0).counts_per_rev == 4096
    assert isinstance(EncoderParams(counts_per_rev=4096.0).counts_per_rev, int)
    for value, shown in ((2.5, '2.5'), (0, '0'), (-1, '-1'), (2e9, '2000000000')):
        with pytest.raises(ParameterError) as err:
            EncoderParams(counts_per_rev=value)
        _one_line(err.value, 'counts_per_rev', shown, '1e+09')


# Regression (found by these tests, fixed since): params.Spec.check tests integrality with
# float(value) != int(value): an int above 2**53 does not survive float() and is reported as
# "must be an integer"


@pytest.mark.parametrize('value', [2 ** 53 + 1, 10 ** 20 + 1])
def test_huge_integer_message(value):
    from axis_drive_ros.model.sensors import EncoderParams
    with pytest.raises(ParameterError) as err:
        EncoderParams(counts_per_rev=value)
    _one_line(err.value, 'counts_per_rev', str(value), 'out of range')


def test_slide_coulomb_velocity_not_above_stribeck_velocity():
    with pytest.raises(ParameterError) as err:
        SlideParams(stribeck_velocity=1e-3, coulomb_velocity=2e-3)
    _one_line(err.value, 'coulomb_velocity', '0.002', '0.001')
    assert SlideParams(stribeck_velocity=1e-3, coulomb_velocity=1e-3).coulomb_velocity == 1e-3


@pytest.mark.parametrize('period, step', [(1e-3, 3e-4), (1e-3, 1.5e-4), (1e-3, 2e-3),
                                          (1e-3, 7e-4), (5e-4, 3e-4)])
def test_run_exchange_period_not_multiple_rejected(period, step):
    with pytest.raises(ParameterError) as err:
        RunParams(exchange_period=period, internal_step=step)
    _one_line(err.value, 'exchange_period', repr(period), f'{step:g}')


@pytest.mark.parametrize('period, step, n', [(1e-3, 1e-4, 10), (1e-3, 2.5e-4, 4),
                                             (3e-3, 1e-3, 3), (1e-3, 1e-3, 1),
                                             (0.7e-3, 0.1e-3, 7)])
def test_run_exchange_period_multiple_accepted(period, step, n):
    assert RunParams(exchange_period=period, internal_step=step).substeps == n


# Machine: overrides and files ------------------------------------------------------------

def test_with_overrides_applies_values():
    m = Machine.default().with_overrides(['load.slide.mass=450', 'run.duration=1.5',
                                          'drive.encoder.quantised=false',
                                          'controller.demand.profile=sine'])
    assert m['load.slide'].mass == 450.0
    assert m.run.duration == 1.5
    assert m['drive.encoder'].quantised is False
    assert m['controller.demand'].profile == 'sine'
    assert Machine.default()['load.slide'].mass == 300.0


@pytest.mark.parametrize('text, parts', [
    ('load.slide.mass=-1', ['load.slide.mass', '-1.0', '100000', 'kg']),
    ('load.slide.mass=abc', ['load.slide.mass', "'abc'", 'a number']),
    ('load.slide.mas=3', ['load.slide.mas', "did you mean 'mass'"]),
    ('load.slid.mass=3', ['load.slid', "did you mean 'slide'"]),
    ('lod.slide.mass=3', ['lod', "did you mean 'load'"]),
    ('slide.mass=450', ['slide.mass', '450', "did you mean 'load.slide.mass'"]),
    ('preamplifier.gain=9e5', ['preamplifier.gain', "did you mean 'drive.preamplifier.gain'"]),
    ('load.ballscrew.efficiency=1.2', ['load.ballscrew.efficiency', '1.2', '(0, 1]']),
    ('load.coupling.efficiency=0', ['load.coupling.efficiency', '0.0', '(0, 1]']),
    ('load.ballscrew.lead=0', ['load.ballscrew.lead', '0.0']),
    ('drive.motor.rotor_inertia=-0.003', ['drive.motor.rotor_inertia', '-0.003']),
    ('load.coupling.kind=direct', ['load.coupling.ratio', '1.5', 'direct']),
    ('run.internal_step=3e-4', ['run.exchange_period', '0.001', '0.0003']),
    ('run.exchange_period=1.55e-3', ['run.exchange_period', '0.00155', '0.0001']),
    ('drive.encoder.quantised=3', ['drive.encoder.quantised', '3']),
    ('run.exchange_perod=1e-3', ['run.exchange_perod', "did you mean 'exchange_period'"]),
])
def test_with_overrides_reports_qualified_key(text, parts):
    with pytest.raises((ParameterError, ConfigError)) as err:
        Machine.default().with_overrides([text])
    _one_line(err.value, *parts)


def test_with_overrides_without_equals_sign():
    with pytest.raises(ConfigError) as err:
        Machine.default().with_overrides(['load.slide.mass'])
    _one_line(err.value, 'load.slide.mass')


@pytest.mark.parametrize('value', ['.nan', '.inf'])
def test_with_overrides_nonfinite_integer(value):
    with pytest.raises(ParameterError) as err:
        Machine.default().with_overrides([f'drive.encoder.counts_per_rev={value}'])
    _one_line(err.value, 'drive.encoder.counts_per_rev')


def _write(tmp_path, text, name='axis.yaml'):
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return str(path)


GOOD = """\
/**:
  ros__parameters:
    exchange_period: 0.002
    internal_step: 0.0005
/**/load:
  ros__parameters:
    slide:
      mass: 420.0
    coupling: {kind: gear, ratio: 3.0}
/**/drive:
  ros__parameters:
    encoder: {counts_per_rev: 4096, quantised: false}
"""


def test_load_good_file(tmp_path):
    m = Machine.load(_write(tmp_path, GOOD))
    assert m.run.exchange_period == 0.002 and m.run.substeps == 4
    assert m['load.slide'].mass == 420.0
    assert m['load.coupling'].kind == 'gear' and m['load.coupling'].ratio == 3.0
    assert m['drive.encoder'].counts_per_rev == 4096
    assert m['drive.encoder'].quantised is False
    assert m['drive.motor'] == Machine.default()['drive.motor']


def test_load_round_trips_generated_yaml(tmp_path):
    m = Machine.default().with_overrides(['load.slide.mass=321.5', 'drive.motor.inductance=0.004'])
    assert Machine.load(_write(tmp_path, m.to_yaml())).nested() == m.nested()


@pytest.mark.parametrize('text, parts', [
    ('/**/load:\n  ros__parameters:\n    slide: {mass: -1}\n', ['load.slide.mass', '-1.0']),
    ('/**/load:\n  ros__parameters:\n    slide: {mas: 1}\n',
     ['load.slide.mas', "did you mean 'mass'"]),
    ('/**/load:\n  ros__parameters:\n    slid: {mass: 1}\n', ['load.slid', "'slide'"]),
    ('/**/lod:\n  ros__parameters: {}\n', ['/**/lod', "'/**/load'"]),
    ('/**:\n  ros__parameters: {exchange_period: 0.001, internal_step: 0.0003}\n',
     ['run.exchange_period', '0.0003']),
    ('/**/load:\n  ros__parameters:\n    ballscrew: {efficiency: 1.5}\n',
     ['load.ballscrew.efficiency', '1.5']),
    ('/**/load:\n  ros__parameters:\n    ballscrew: {lead: "0.01"}\n',
     ['load.ballscrew.lead', "'0.01'"]),
    ('/**/drive:\n  ros__parameters:\n    motor: {resistance: .nan}\n',
     ['drive.motor.resistance', 'nan']),
    ('/**/load:\n  ros__parameters:\n    slide: 5\n', ['load.slide']),
    ('/**/load:\n  parameters: {}\n', ['/**/load', 'ros__parameters']),
    ('- 1\n- 2\n', ['mapping']),
])
def test_load_bad_values_name_file_and_key(tmp_path, text, parts):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    _one_line(err.value, path, *parts)


# Regression (found by these tests, fixed since): machine.parse_parameter_file does not
# check that ros__parameters is a mapping: dict(5) / 5.items() escape Machine.load as
# TypeError / AttributeError without the file name


@pytest.mark.parametrize('key', ['foo', 'x_axis'])
def test_load_unknown_top_level_key_lists_the_sections(tmp_path, key):
    path = _write(tmp_path, f'{key}:\n  ros__parameters: {{}}\n')
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    text = _one_line(err.value, path, key, 'unknown node section', '/**/load')
    assert "'...'" not in text


def test_load_of_an_axis_section_points_to_machine_files(tmp_path):
    path = _write(tmp_path, '/x_axis/**:\n  ros__parameters: {}\n')
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    _one_line(err.value, path, '/x_axis/**', 'an axis of a machine of several axes',
              'axis-sim run --machine FILE')


@pytest.mark.parametrize('text', ['/**:\n  ros__parameters: 5\n',
                                  '/**/load:\n  ros__parameters: [1, 2]\n'])
def test_load_scalar_ros_parameters_block(tmp_path, text):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    _one_line(err.value, path, 'ros__parameters')


def test_load_nonfinite_integer(tmp_path):
    path = _write(tmp_path, '/**/drive:\n  ros__parameters:\n    encoder: {counts_per_rev: .inf}\n')
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    _one_line(err.value, path, 'drive.encoder.counts_per_rev')


def test_load_missing_file(tmp_path):
    path = str(tmp_path / 'nope' / 'axis.yaml')
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    _one_line(err.value, path, 'cannot read')


@pytest.mark.parametrize('text, line', [
    ('/**/load:\n  ros__parameters:\n    slide: {mass: [1\n', None),
    ('/**/load:\n  ros__parameters:\n   slide:\n  mass: 1\n\t- x\n', None),
    ('/**/load: [unclosed\n', 2),
    ('a: b: c\n', 1),
])
def test_load_malformed_yaml(tmp_path, text, line):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        Machine.load(path)
    text = _one_line(err.value, path, 'malformed YAML')
    if line is not None:
        assert f'line {line}' in text


def test_load_empty_file_is_default(tmp_path):
    assert Machine.load(_write(tmp_path, '')).nested() == Machine.default().nested()


# Properties ------------------------------------------------------------------------------

FLOATS = [c for c in NUMERIC if (c[1], c[2]) not in INTEGER]


def _compatible(cls, name, value):
    """Other fields to set so that cross-field checks accept ``name = value``."""
    if cls is SlideParams and name == 'stribeck_velocity':
        return {'coulomb_velocity': value}
    if cls is SlideParams and name == 'coulomb_velocity':
        return {'stribeck_velocity': 1.0}
    if cls is SlideParams and name == 'counterweight_mass':   # a vertical axis's
        return {'gravity': 'negative'}
    if cls is RunParams and name == 'exchange_period':
        return {'internal_step': value}
    if cls is RunParams and name == 'internal_step':
        return {'exchange_period': value}
    if cls is RunParams and name == 'duration':   # at least one step
        return {'exchange_period': min(value, 1e-3), 'internal_step': min(value, 1e-3)}
    return {}


@st.composite
def out_of_range(draw):
    where, cls, name, spec = draw(st.sampled_from(NUMERIC))
    sides = [s for s, bound in (('lo', spec.lo), ('hi', spec.hi)) if bound is not None]
    side = draw(st.sampled_from(sides))
    if (cls, name) in INTEGER:
        value = (draw(st.integers(max_value=int(spec.lo) - 1)) if side == 'lo'
                 else draw(st.integers(min_value=int(spec.hi) + 1)))
    elif side == 'lo':
        value = draw(st.floats(max_value=spec.lo, exclude_max=not spec.lo_open,
                               allow_nan=False, allow_infinity=False))
    else:
        value = draw(st.floats(min_value=spec.hi, exclude_min=not spec.hi_open,
                               allow_nan=False, allow_infinity=False))
    return where, cls, name, spec, value


@st.composite
def in_range(draw):
    where, cls, name, spec = draw(st.sampled_from(NUMERIC))
    if (cls, name) in INTEGER:
        value = draw(st.integers(min_value=int(spec.lo), max_value=int(spec.hi)))
    else:
        value = draw(st.floats(min_value=spec.lo, max_value=spec.hi, exclude_min=spec.lo_open,
                               exclude_max=spec.hi_open, allow_nan=False,
                               allow_infinity=False))
    return where, cls, name, spec, value


@settings(max_examples=300, deadline=None)
@given(out_of_range())
def test_property_out_of_range_always_rejected(case):
    where, cls, name, spec, value = case
    with pytest.raises(ParameterError) as err:
        cls(**{name: value})
    text = _one_line(err.value, name, *_range_parts(spec))
    assert err.value.key == name
    assert 'out of range' in text
    # the same value through the machine is reported with its section-qualified key
    with pytest.raises(ParameterError) as err:
        Machine.default().with_overrides([f'{where}.{name}={value!r}'])
    assert f'{where}.{name}' in str(err.value)


@settings(max_examples=300, deadline=None)
@given(in_range())
def test_property_in_range_accepted(case):
    where, cls, name, spec, value = case
    p = cls(**{name: value}, **_compatible(cls, name, value))
    assert getattr(p, name) == value
    assert type(getattr(p, name)) is (int if (cls, name) in INTEGER else float)
