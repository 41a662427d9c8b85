# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""yamlfile: a repeated key is refused naming both places, merge keys still work, and a
configuration file is read whole up to the size limit and refused beyond it."""

import io

import pytest
import yaml

from axis_drive_ros.model.yamlfile import MAX_CHARS, TooLarge, load, read_text


def refusal(text):
    with pytest.raises(yaml.constructor.ConstructorError) as err:
        load(text)
    return err.value


def test_a_repeated_key_names_the_key_and_both_lines_and_columns():
    err = refusal('slide:\n  mass: 300.0\n  viscous_friction: 50.0\n  mass: 400.0\n')
    assert err.problem == "duplicate key 'mass' (first at line 2, column 3)"
    assert (err.problem_mark.line, err.problem_mark.column) == (3, 2)    # 0-based: line 4
    assert err.context is None and err.context_mark is None
    assert "line 4, column 3" in str(err)


def test_a_repeated_key_deeper_in_the_file_is_found_at_its_own_columns():
    err = refusal('a: 1\nb:\n  c:\n      d: 1\n      e: 2\n      d: 3\n')
    assert err.problem == "duplicate key 'd' (first at line 4, column 7)"
    assert (err.problem_mark.line, err.problem_mark.column) == (5, 6)


def test_distinct_keys_load_as_safe_load_does():
    text = 'a: 1\nb: [1, 2.5, x]\nc: {d: true, e: null}\n'
    assert load(text) == yaml.safe_load(text) == {'a': 1, 'b': [1, 2.5, 'x'],
                                                  'c': {'d': True, 'e': None}}


def test_a_merged_key_may_be_overridden():
    text = 'base: &b {mass: 300.0, friction: 50.0}\nslide:\n  <<: *b\n  mass: 400.0\n'
    assert load(text)['slide'] == {'mass': 400.0, 'friction': 50.0}


def test_a_key_repeated_after_a_merge_key_is_refused():
    err = refusal('base: &b {x: 1}\nslide:\n  <<: *b\n  mass: 1.0\n  mass: 2.0\n')
    assert err.problem == "duplicate key 'mass' (first at line 4, column 3)"


def test_two_merge_keys_are_not_a_repeated_key():
    text = 'a: &a {x: 1}\nb: &b {y: 2}\nc:\n  <<: *a\n  <<: *b\n  z: 3\n'
    assert load(text)['c'] == {'x': 1, 'y': 2, 'z': 3}


def test_a_file_of_exactly_the_limit_is_read_whole():
    text = 'x' * MAX_CHARS
    assert read_text(io.StringIO(text)) == text


def test_one_character_beyond_the_limit_is_too_large():
    with pytest.raises(TooLarge) as err:
        read_text(io.StringIO('x' * (MAX_CHARS + 1)))
    assert str(err.value) == (f'more than {MAX_CHARS} characters: too large for a '
                              'parameters file')


class Endless(io.TextIOBase):
    """A stream that never ends (``/dev/zero`` as text): any size asked for is there."""

    def read(self, size=-1):
        if size is None or size < 0:
            raise AssertionError('read to the end of a stream that has no end')
        return ' ' * size


def test_an_endless_stream_is_refused_without_reading_to_its_end():
    with pytest.raises(TooLarge):
        read_text(Endless())

