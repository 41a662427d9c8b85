# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS name rules for the axis namespace, in pure Python (pure mode needs no ROS).

The rules are rmw's (``rmw_validate_full_topic_name``, ``rmw_validate_namespace``):
absolute; only ASCII letters, digits, ``_`` and ``/``; no ``//``; no token starting with
a digit; no trailing ``/`` (a namespace may be ``/`` alone); at most
:data:`TOPIC_MAX_LENGTH` characters for a topic, :data:`NAMESPACE_MAX_LENGTH` for a
namespace.  test/nodes/test_names.py checks them against rclpy's own validators.
"""

from __future__ import annotations

import string

from ..interface.topics import DONE_TOPIC, STEP_TOPIC, TOPICS

TOPIC_MAX_LENGTH = 247       # RMW_TOPIC_MAX_NAME_LENGTH (255 - 8)
NAMESPACE_MAX_LENGTH = 245   # RMW_NAMESPACE_MAX_LENGTH (TOPIC_MAX_LENGTH - 2)
ALLOWED = frozenset(string.ascii_letters + string.digits + '_/')


def topic_name_problem(name: str, what: str = 'topic name') -> str | None:
    """What makes ``name`` an invalid fully qualified topic name; None if it is valid."""
    if not name:
        return f'{what} must not be empty'
    if name[0] != '/':
        return f"{what} must be absolute, it must lead with a '/'"
    if name[-1] == '/':
        return f"{what} must not end with a '/'"
    bad = next((i for i, c in enumerate(name) if c not in ALLOWED), None)
    if bad is not None:
        return (f"{what} must not contain characters other than alphanumerics, '_', or '/' "
                f'({name[bad]!r} at index {bad})')
    if '//' in name:
        return f"{what} must not contain repeated '/'"
    if any(token[:1].isdigit() for token in name.split('/')):
        return f'{what} must not have a token that starts with a number'
    if len(name) > TOPIC_MAX_LENGTH:
        return f'{what} must not exceed {TOPIC_MAX_LENGTH} characters'
    return None


def namespace_problem(namespace: str) -> str | None:
    """What makes ``namespace`` an invalid ROS namespace; None if it is valid."""
    if namespace == '/':
        return None
    problem = topic_name_problem(namespace, 'namespace')
    if problem and problem.endswith("end with a '/'"):
        problem += ", unless only a '/'"
    if problem is None and len(namespace) > NAMESPACE_MAX_LENGTH:
        problem = f'namespace must not exceed {NAMESPACE_MAX_LENGTH} characters'
    return problem


def axis_topics(namespace: str) -> list[str]:
    """The fully qualified names of the topics the axis nodes use in ``namespace``."""
    relative = [t for module in TOPICS.values() for t in module] + [DONE_TOPIC, STEP_TOPIC]
    return [namespace.rstrip('/') + '/' + t for t in relative]


def axis_namespace_problem(namespace: str) -> str | None:
    """``namespace`` as the axis namespace: valid itself, and so is every topic in it."""
    problem = namespace_problem(namespace)
    if problem is None:
        longest = max(axis_topics(namespace), key=len)
        if len(longest) > TOPIC_MAX_LENGTH:
            problem = (f'too long: its topic {longest[-24:]!r} would have {len(longest)} '
                       f'characters, more than the {TOPIC_MAX_LENGTH} ROS allows')
    return problem
