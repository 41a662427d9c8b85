# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The pure-Python ROS name rules (nodes/names.py) agree with rclpy's validators."""

import string

from hypothesis import example, given, settings
from hypothesis import strategies as st
from rclpy.exceptions import InvalidNamespaceException, InvalidTopicNameException
from rclpy.validate_full_topic_name import validate_full_topic_name
from rclpy.validate_namespace import validate_namespace

from axis_drive_ros.nodes import names

# NUL is left out (rclpy hands the string to C, which stops reading at it), and lone
# surrogates (rclpy cannot encode them).
NEAR_VALID = st.text(alphabet=string.ascii_letters[:4] + '019_/' + ' ~-.{}é\t', max_size=12)
ANY = st.text(alphabet=st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)),
              max_size=12)
LONG = st.builds(lambda n, c: '/' + c * n, st.integers(235, 252), st.sampled_from('a_'))
NAMES = st.one_of(st.builds(lambda s: '/' + s, NEAR_VALID), NEAR_VALID, ANY, LONG)


def rclpy_accepts(validate, exception, name: str) -> bool:
    try:
        return validate(name)
    except exception:
        return False


@settings(max_examples=400, deadline=None)
@given(NAMES)
@example('/a b')
@example('/')
@example('')
@example('/x_axis/')
@example('/1x')
@example('/a//b')
@example('/é')
def test_namespace_rule_is_rclpys(name):
    ours = names.namespace_problem(name)
    assert (ours is None) == rclpy_accepts(validate_namespace, InvalidNamespaceException,
                                           name), ours


@settings(max_examples=400, deadline=None)
@given(NAMES)
@example('/')
@example('/x_axis/load/torques')
def test_topic_rule_is_rclpys(name):
    ours = names.topic_name_problem(name)
    assert (ours is None) == rclpy_accepts(validate_full_topic_name,
                                           InvalidTopicNameException, name), ours


@settings(max_examples=200, deadline=None)
@given(NAMES)
def test_axis_namespace_valid_only_if_every_topic_is(name):
    ok = names.axis_namespace_problem(name) is None
    every = rclpy_accepts(validate_namespace, InvalidNamespaceException, name) and all(
        rclpy_accepts(validate_full_topic_name, InvalidTopicNameException, t)
        for t in names.axis_topics(name))
    assert ok == every
