# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The README's set-up commands and the generated tables (in the README and in docs/)
agree with the code, and every relative link of the README and docs/ leads somewhere."""

import re
import warnings
from pathlib import Path

from axis_drive_ros.interface.topics import check_table, markdown_table

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]


def read(name: str) -> str:
    return (ROOT / name).read_text(encoding='utf-8')


def readme():
    return read('README.md')


def test_readme_starts_with_the_two_setup_commands():
    block = re.search(r'```sh\n(.*?)```', readme(), re.S).group(1)
    commands = [line.split('#')[0].strip() for line in block.strip().splitlines()]
    assert commands == ['make run', 'make test']
    with open(ROOT / '.ci' / 'run', encoding='utf-8') as f:
        lines = [ln.strip() for ln in f if ln.strip() and not ln.startswith('#')]
    assert lines[-1] == 'make test'


def test_topic_table_is_the_generated_one():
    check_table()   # every module output is on exactly one topic
    assert markdown_table() in readme()


def test_parameter_table_is_the_generated_one(capsys):
    from axis_drive_ros.cli import main
    assert main(['params', '--markdown']) == 0
    assert capsys.readouterr().out.strip() in read('docs/parameters.md')


def anchors(document: Path) -> set[str]:
    """The anchors GitHub gives ``document``'s headings: lower case, punctuation other
    than ``-`` and ``_`` dropped, spaces as ``-``."""
    text = re.sub(r'```.*?```', '', document.read_text(encoding='utf-8'), flags=re.S)
    headings = re.findall(r'^#+ (.+)$', text, re.M)
    return {re.sub(r'[^\w\- ]', '', h.strip().lower()).replace(' ', '-') for h in headings}


def relative_links(document: Path) -> list[str]:
    text = re.sub(r'```.*?```', '', document.read_text(encoding='utf-8'), flags=re.S)
    links = re.findall(r'\]\(([^)\s]+)\)', text)
    return [link for link in links if not re.match(r'[a-z]+:', link)]


def test_every_relative_link_leads_to_a_file_and_heading():
    broken = []
    for document in DOCUMENTS:
        for link in relative_links(document):
            path, _, anchor = link.partition('#')
            target = (document.parent / path).resolve() if path else document
            if not target.is_file() or (anchor and anchor not in anchors(target)):
                broken.append(f'{document.relative_to(ROOT)}: {link}')
    assert broken == []


def test_the_readme_links_every_document():
    links = relative_links(ROOT / 'README.md')
    linked = {(ROOT / link.partition('#')[0]).resolve() for link in links}
    assert set(DOCUMENTS[1:]) <= linked


def test_the_readmes_bag_example_reads_the_signal_a_third_party_reader_reads(tmp_path):
    with warnings.catch_warnings():  # the module's docstring is a deprecation warning
        warnings.simplefilter('ignore', DeprecationWarning)
        from mcap_ros2.reader import read_ros2_messages
    from axis_drive_ros.cli import main
    assert main(['run', '--mode', 'pure', '--out', str(tmp_path / 'c'), '--quiet']) == 0
    bag = tmp_path / 'c' / 'bag'
    code = re.search(r'```python\n(.*?)```', readme(), re.S).group(1)
    assert "'runs/c/bag'" in code
    scope = {}
    exec(code.replace("'runs/c/bag'", repr(str(bag))), scope)
    last = None
    for m in read_ros2_messages(str(bag / 'bag_0.mcap'), topics=['/x_axis/load/torques']):
        last = m
    msg = last.ros_msg
    assert scope['t_ns'] == last.log_time_ns > 0
    assert scope['slide_speed'] == msg.velocity[list(msg.name).index('slide_speed')]


def test_every_input_file_the_readmes_commands_name_is_in_the_repository():
    commands = [line.split('#')[0] for line in readme().splitlines()
                if line.startswith('.venv/bin/axis-sim ')]
    named = {word for line in commands for word in line.split()
             if re.fullmatch(r'[\w./-]+\.(csv|nc|yaml|py)', word) and not word.startswith('runs/')}
    assert named and not [f for f in sorted(named) if not (ROOT / f).is_file()]
