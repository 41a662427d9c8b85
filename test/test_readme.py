# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The README's set-up commands and generated tables agree with the code."""

import re

from axis_drive_ros.nodes.topics import check_table, markdown_table


def readme():
    with open('README.md', encoding='utf-8') as f:
        return f.read()


def test_readme_starts_with_the_two_setup_commands():
    block = re.search(r'```sh\n(.*?)```', readme(), re.S).group(1)
    commands = [line.split('#')[0].strip() for line in block.strip().splitlines()]
    assert commands == ['make run', 'make test']
    with open('.ci/run', encoding='utf-8') as f:
        lines = [ln.strip() for ln in f if ln.strip() and not ln.startswith('#')]
    assert lines[-1] == 'make test'


def test_topic_table_is_the_generated_one():
    check_table()   # every module output is on exactly one topic
    assert markdown_table() in readme()


def test_parameter_table_is_the_generated_one(capsys):
    from axis_drive_ros.cli import main
    assert main(['params', '--markdown']) == 0
    assert capsys.readouterr().out.strip() in readme()
