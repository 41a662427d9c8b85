# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The text of a refusal: a value shown in at most 40 characters, the allowed range in
interval notation with its unit, the closest known name of a mistyped one; and
``param``'s arguments as the declaration it builds."""

import pytest

from axis_drive_ros.model.cutting import CuttingForceParams
from axis_drive_ros.model.params import (
    ParameterError,
    Spec,
    check_option,
    param,
    shown,
    unknown_key_hint,
)


@pytest.mark.parametrize('value, text', [
    (5, '5'),
    (-2.5, '-2.5'),
    (True, 'True'),
    ('a' * 38, "'" + 'a' * 38 + "'"),                       # 40 characters: whole
    ('a' * 39, "'" + 'a' * 36 + '...'),                      # 41: cut to 40
    ('a' * 100, "'" + 'a' * 36 + '...'),
    (10 ** 40 - 1, '9' * 40),                                # 40 digits: whole
    (10 ** 40, '100000000000... (41 digits)'),
    (-10 ** 40, '-100000000000... (41 digits)'),
    (-3 * 10 ** 400, '-300000000000... (401 digits)'),
    (list(range(6)), '[0, 1, 2, 3, ...]'),
    ((1, 2, 3, 4, 5), '(1, 2, 3, 4, ...)'),
    ({'a': [[[[1]]]]}, "{'a': [[[...]]]}"),
])
def test_a_value_is_shown_in_at_most_40_characters(value, text):
    assert shown(value) == text
    assert len(text) <= 40


@pytest.mark.parametrize('spec, text', [
    (Spec('m', 0.0, 2.0, '', ''), '[0, 2] m'),
    (Spec('s', 0.0, 1e6, '', '', lo_open=True), '(0, 1e+06] s'),
    (Spec('Hz', 0.0, 500.0, '', '', hi_open=True), '[0, 500) Hz'),
    (Spec('N', None, None, '', ''), '(-inf, inf) N'),
    (Spec('N', None, 3.0, '', ''), '(-inf, 3] N'),
    (Spec('N', -3.0, None, '', ''), '[-3, inf) N'),
    (Spec('1', 0.0, 1.0, '', ''), '[0, 1]'),
    (Spec('', 1, 1000, '', '', integer=True), '[1, 1000]'),
    (Spec('', None, None, '', '', boolean=True), 'true or false'),
    (Spec('', None, None, '', '', text=True), 'text'),
    (Spec('', None, None, '', '', choices=('rigid', 'axial')), 'one of rigid, axial'),
])
def test_the_allowed_values_in_interval_notation(spec, text):
    assert spec.range_text() == text


def test_param_declares_what_its_arguments_say():
    f = param(1.5, 'm', 0.0, 2.0, desc='length', source='paper', lo_open=True, hi_open=True,
              tunable=True)
    assert f.default == 1.5
    assert f.metadata['spec'] == Spec('m', 0.0, 2.0, 'length', 'paper', lo_open=True,
                                      hi_open=True, tunable=True)
    assert param(3, lo=1, hi=9, integer=True, desc='n').metadata['spec'] == Spec(
        '', 1, 9, 'n', '', integer=True)


@pytest.mark.parametrize('default, kind', [
    (0.5, {}),
    (True, {'boolean': True}),
    ('', {'text': True}),
    ('a.csv', {'text': True}),
])
def test_param_defaults_and_the_kind_from_the_default(default, kind):
    spec = param(default, desc='d').metadata['spec']
    assert spec == Spec('', None, None, 'd', '', **kind)


def test_a_string_with_choices_is_an_enumeration_not_text():
    spec = param('a', choices=['a', 'b'], desc='d').metadata['spec']
    assert spec == Spec('', None, None, 'd', '', choices=('a', 'b'))


@pytest.mark.parametrize('name, known, text', [
    ('mas', ['mass', 'viscous_friction'], "unknown parameter; did you mean 'mass'?"),
    ('gains', ['gain', 'gain_2', 'offset'], "unknown parameter; did you mean 'gain'?"),
    ('abcdefgh', ['abcdxyzw'], "unknown parameter; did you mean 'abcdxyzw'?"),  # ratio 0.5
    ('zzz', ['mass', 'viscous_friction'], 'unknown parameter'),
])
def test_an_unknown_name_suggests_the_closest_known_one(name, known, text):
    assert unknown_key_hint(name, known) == text


def refusal(spec, value, name='x'):
    with pytest.raises(ParameterError) as err:
        spec.check(name, value)
    return err.value


@pytest.mark.parametrize('spec, value, allowed', [
    (Spec('', None, None, '', '', boolean=True), 1, 'must be true or false'),
    (Spec('', None, None, '', '', text=True), 2.5, 'must be text'),
    (Spec('m', 0.0, 1.0, '', ''), 'abc', 'must be a number in [0, 1] m'),
    (Spec('', 1, 9, '', '', integer=True), 'abc', 'must be an integer in [1, 9]'),
    (Spec('', 1, 9, '', '', integer=True), 2.5, 'must be an integer in [1, 9]'),
    (Spec('m', 0.0, 1.0, '', ''), 10 ** 400, 'must be finite, in [0, 1] m'),
    (Spec('Hz', 0.0, 500.0, '', '', hi_open=True), 500.0, 'out of range [0, 500) Hz'),
    (Spec('Hz', 0.0, 500.0, '', '', hi_open=True), 501, 'out of range [0, 500) Hz'),
    (Spec('Hz', 0.0, 500.0, '', ''), 500.5, 'out of range [0, 500] Hz'),
])
def test_a_refusal_names_the_value_and_what_is_allowed(spec, value, allowed):
    err = refusal(spec, value)
    assert (err.key, err.value, err.allowed) == ('x', value, allowed)


def test_the_upper_bound_itself_is_allowed_unless_open():
    assert Spec('Hz', 0.0, 500.0, '', '').check('f', 500) == 500.0
    assert Spec('Hz', 0.0, 500.0, '', '', hi_open=True).check('f', 499.5) == 499.5


def test_an_unknown_name_in_a_mapping_keeps_its_value_in_the_refusal():
    with pytest.raises(ParameterError) as err:
        CuttingForceParams.from_dict({'forse': 300.0})
    assert (err.value.key, err.value.value) == ('forse', 300.0)
    assert err.value.allowed == "unknown parameter; did you mean 'force'?"


def test_replace_copies_with_the_changes_validated():
    p = CuttingForceParams(force=100.0)
    q = p.replace(force=250.0, start_time=0.5)
    assert (p.force, q.force, q.start_time, q.profile) == (100.0, 250.0, 0.5, p.profile)
    with pytest.raises(ParameterError):
        p.replace(force=2e6)


def test_an_option_is_checked_as_a_parameter_is():
    assert check_option('--duration', 0.5, 's', 0.0, 10.0, lo_open=True) == 0.5
    with pytest.raises(ParameterError) as err:
        check_option('--points', 1, lo=2, hi=1000, integer=True)
    assert (err.value.key, err.value.value, err.value.allowed) == (
        '--points', 1, 'out of range [2, 1000]')
    with pytest.raises(ParameterError) as err:
        check_option('--duration', 0.0, 's', 0.0, 10.0, lo_open=True)
    assert str(err.value) == '--duration = 0.0: out of range (0, 10] s'
