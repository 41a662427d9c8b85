# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Bad input of every kind: one line naming the option or parameter, its value and what is
allowed; exit status 2; no traceback; nothing written (issue 11, items 6, 7 and 10)."""

import os
import subprocess
import sys

import pytest
from mcap.reader import make_reader

from axis_drive_ros import runner
from axis_drive_ros.cli import main

HUGE = '9' * 400


def refused(capsys, argv, *expected):
    """Run ``axis-sim argv``: exit 2, one stderr line holding every ``expected`` text."""
    status = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and 'Traceback' not in err, err
    for text in expected:
        assert text in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def binary_file(tmp_path):
    path = tmp_path / 'machine.yaml'
    path.write_bytes(bytes(range(256)) * 4)
    return path


def test_400_digit_number_in_set(tmp_path, capsys):
    out = tmp_path / 'run'
    refused(capsys, ['run', '--mode', 'pure', '--out', str(out), '--set',
                     f'run.duration={HUGE}'], 'run.duration', '400 digits', '(0, 1e+06] s')
    assert list(tmp_path.iterdir()) == []


def test_400_digit_number_in_a_config_file(tmp_path, capsys):
    path = tmp_path / 'machine.yaml'
    path.write_text(f'/**/load:\n  ros__parameters:\n    slide:\n      mass: {HUGE}\n')
    refused(capsys, ['params', '--config', str(path)], str(path), 'load.slide.mass',
            '(0, 100000] kg')


@pytest.mark.parametrize('command', [['params'], ['run', '--mode', 'pure'], ['tune']])
def test_binary_config_file(tmp_path, capsys, binary_file, command):
    out = ['--out', str(tmp_path / 'run')] if command[0] == 'run' else []
    refused(capsys, command + ['--config', str(binary_file)] + out, str(binary_file),
            'not a text file')
    assert sorted(os.listdir(tmp_path)) == ['machine.yaml']


@pytest.mark.parametrize('option, value, allowed', [
    ('--crossover-hz', '0', '[1, 1000] Hz'),
    ('--crossover-hz', 'nan', '[1, 1000] Hz'),
    ('--a', '1', '(1, 100]'),
    ('--rise-time', '0', '(0, 10] s'),
    ('--rise-time', '-1', '(0, 10] s'),
])
def test_tune_target_out_of_range(capsys, option, value, allowed):
    refused(capsys, ['tune', option, value], option, value, allowed)


@pytest.mark.parametrize('option, value, reason', [
    ('--rise-time', '0.001', 'no position gain'),
    ('--a', '1.01', 'under-damped'),
])
def test_tune_target_no_gain_meets(capsys, option, value, reason):
    refused(capsys, ['tune', option, value], reason, value)


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory):
    run = tmp_path_factory.mktemp('replay') / 'run'
    assert main(['run', '--mode', 'pure', '--duration', '0.3', '--quiet', '--no-plots',
                 '--out', str(run)]) == 0
    return run


@pytest.mark.parametrize('content', [b'', os.urandom(4096), b'\x89MCAP0\r\n'])
def test_replay_of_no_mcap_file(tmp_path, capsys, content):
    path = tmp_path / 'bag.mcap'
    path.write_bytes(content)
    refused(capsys, ['replay', '--rate', '0', str(path)], str(path), 'not an MCAP file')


@pytest.mark.parametrize('option, value, allowed', [
    ('--rate', '1e-300', '[0.001, 1e+06]'),
    ('--rate', 'nan', '[0.001, 1e+06]'),
    ('--rate', '-1', '[0.001, 1e+06]'),
    ('--wait-subscribers', 'inf', '[0, 3600] s'),
])
def test_replay_pacing_out_of_range(capsys, recorded_run, option, value, allowed):
    refused(capsys, ['replay', str(recorded_run), option, value], option, allowed)


def chunk_ends(mcap) -> list[tuple[int, int]]:
    """``(end offset, messages up to it)`` of every chunk, from the file's own index.

    The messages a replay publishes: not the machine's (a recorder makes them again).
    """
    from axis_drive_ros.nodes.replay import DERIVED_TOPICS
    with open(mcap, 'rb') as f:
        reader = make_reader(f)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        times = sorted(m.log_time for _, c, m in reader.iter_messages()
                       if c.topic not in DERIVED_TOPICS)
    return [(c.chunk_start_offset + c.chunk_length,
             sum(t <= c.message_end_time for t in times)) for c in chunks]


def test_replay_of_a_truncated_bag_replays_what_is_readable(tmp_path, recorded_run):
    """The whole chunks are published, with analyze's warning, and exit status 1."""
    mcap = next((recorded_run / 'bag').glob('*.mcap'))
    ends = chunk_ends(mcap)
    assert len(ends) >= 2
    end, expected = ends[0]
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(mcap.read_bytes()[:end + 10])       # 10 bytes into the next record
    cli = [sys.executable, '-m', 'axis_drive_ros.cli']
    analyze = subprocess.run(cli + ['analyze', str(cut), '--out', str(tmp_path / 'a')],
                             capture_output=True, text=True, timeout=120)
    warning = [w for w in analyze.stderr.splitlines() if 'bag cut short' in w]
    replay = subprocess.run(cli + ['replay', '--rate', '0', str(cut)],
                            capture_output=True, text=True, timeout=120)
    assert replay.returncode == 1 and 'Traceback' not in replay.stderr, replay.stderr
    assert warning and replay.stderr.splitlines()[0] == warning[0]
    assert f'replayed {expected} messages' in replay.stderr


def test_replay_of_a_killed_recorders_run_directory(tmp_path, recorded_run):
    """A bag still under its temporary name (bag.partial) is found, as analyze finds it."""
    mcap = next((recorded_run / 'bag').glob('*.mcap'))
    end, expected = chunk_ends(mcap)[0]
    (tmp_path / 'run' / 'bag.partial').mkdir(parents=True)
    (tmp_path / 'run' / 'bag.partial' / mcap.name).write_bytes(mcap.read_bytes()[:end + 10])
    replay = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'replay', '--rate',
                             '0', str(tmp_path / 'run')],
                            capture_output=True, text=True, timeout=120)
    assert replay.returncode == 1, replay.stderr
    assert 'bag.partial' in replay.stderr.splitlines()[0]
    assert f'replayed {expected} messages' in replay.stderr


@pytest.mark.parametrize('namespace, reason', [
    ('/a b', "' ' at index 2"),
    ('x_axis', "lead with a '/'"),
    ('/x_axis/', "end with a '/'"),
    ('/1axis', 'starts with a number'),
    ('/a//b', "repeated '/'"),
    ('/' + 'a' * 240, 'too long'),
])
def test_invalid_namespace_pure(tmp_path, capsys, namespace, reason):
    refused(capsys, ['run', '--mode', 'pure', '--namespace', namespace,
                     '--out', str(tmp_path / 'run')], '--namespace', reason)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('mode', ['processes', 'in-process'])
def test_invalid_namespace_refused_before_any_node_starts(tmp_path, capsys, monkeypatch, mode):
    def started(*args, **kwargs):
        raise AssertionError('nodes started')
    monkeypatch.setattr(runner, 'run_processes', started)
    monkeypatch.setattr(runner, 'run_in_process', started)
    refused(capsys, ['run', '--mode', mode, '--namespace', '/a b',
                     '--out', str(tmp_path / 'run')], '--namespace', "'/a b'")
    assert list(tmp_path.iterdir()) == []


def test_duration_of_less_than_one_step(tmp_path, capsys):
    refused(capsys, ['run', '--mode', 'pure', '--duration', '1e-12', '--out',
                     str(tmp_path / 'run')], 'run.duration', '1e-12', 'fewer than one step')
    assert list(tmp_path.iterdir()) == []


def test_half_a_step_is_one_step(tmp_path, capsys):
    assert main(['run', '--mode', 'pure', '--duration', '0.0005', '--quiet',
                 '--out', str(tmp_path / 'run')]) == 0


def test_long_run_is_announced_with_its_size_and_time(tmp_path, capsys, monkeypatch):
    import axis_drive_ros.cli as cli

    def stop(*args):
        raise cli.CliError('stopped by the test')
    monkeypatch.setattr(cli, 'Output', stop)
    assert main(['run', '--mode', 'pure', '--duration', '1e6', '--out',
                 str(tmp_path / 'run')]) == 2
    warning, error = capsys.readouterr().err.strip().splitlines()
    assert warning.startswith('axis-sim: warning: run.duration = 1e+06 s is 1e+09 steps')
    assert 'GB' in warning and 'free in' in warning and ' h in pure mode' in warning
    assert main(['run', '--mode', 'pure', '--out', str(tmp_path / 'run')]) == 2
    assert 'warning' not in capsys.readouterr().err


def test_repeated_key_in_a_config_file(tmp_path, capsys):
    path = tmp_path / 'twice.yaml'
    path.write_text('/**/load:\n  ros__parameters:\n    slide:\n      mass: 300.0\n'
                    '      viscous_friction: 50.0\n      mass: 400.0\n')
    refused(capsys, ['run', '--mode', 'pure', '--config', str(path),
                     '--out', str(tmp_path / 'run')],
            str(path), "duplicate key 'mass'", 'line 6', 'first at line 4')
    assert sorted(os.listdir(tmp_path)) == ['twice.yaml']


def test_repeated_node_section_in_a_config_file(tmp_path, capsys):
    path = tmp_path / 'twice.yaml'
    path.write_text('/**/load:\n  ros__parameters: {}\n/**/load:\n  ros__parameters: {}\n')
    refused(capsys, ['params', '--config', str(path)], "duplicate key '/**/load'", 'line 3',
            'first at line 1')


@pytest.mark.parametrize('profile, setting', [
    ('sine', 'controller.demand.frequency=500'),
    ('sine', 'controller.demand.frequency=900'),
    ('chirp', 'controller.demand.chirp_end_frequency=600'),
    ('chirp', 'controller.demand.chirp_start_frequency=500'),
])
def test_demand_above_nyquist(tmp_path, capsys, profile, setting):
    refused(capsys, ['run', '--mode', 'pure', '--profile', profile, '--set', setting,
                     '--out', str(tmp_path / 'run')],
            setting.split('=')[0], 'must be below 500 Hz', 'Nyquist')
    assert list(tmp_path.iterdir()) == []


def test_demand_above_nyquist_of_a_slower_exchange(capsys):
    refused(capsys, ['params', '--set', 'run.exchange_period=0.01',
                     '--set', 'controller.demand.profile=sine',
                     '--set', 'controller.demand.frequency=60'], 'below 50 Hz')
    assert main(['params', '--set', 'run.exchange_period=0.01',
                 '--set', 'controller.demand.frequency=60']) == 0   # trapezoid: unused


@pytest.mark.parametrize('frequency', ['500', '1000', '4000'])
def test_tooth_pulses_above_nyquist(tmp_path, capsys, frequency):
    # Sampled once a 1 ms step, 1000 Hz teeth are a zero force at every step: no cut.
    refused(capsys, ['run', '--mode', 'pure', '--set', 'cutting_force.cutting.profile=pulses',
                     '--set', f'cutting_force.cutting.tooth_frequency={frequency}',
                     '--out', str(tmp_path / 'run')],
            'cutting_force.cutting.tooth_frequency', 'must be below 500 Hz', 'Nyquist')
    assert list(tmp_path.iterdir()) == []
    assert main(['params', '--set', f'cutting_force.cutting.tooth_frequency={frequency}']) == 0


def run_module(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('content', [b'', os.urandom(4096)])
def test_analyze_of_no_mcap_file_run_as_a_module(tmp_path, content):
    """``python -m axis_drive_ros.cli`` raised the subcommands' CliError as a traceback."""
    path = tmp_path / 'bag.mcap'
    path.write_bytes(content)
    r = run_module('analyze', str(path), '--out', str(tmp_path / 'plots'))
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and 'not an MCAP file' in r.stderr
    assert sorted(os.listdir(tmp_path)) == ['bag.mcap']


@pytest.mark.parametrize('points', ['1', '1000000000'])
def test_sweep_points_out_of_range(tmp_path, points):
    r = run_module('sweep', '--points', points, '--out', str(tmp_path / 'sweep'))
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert f'--points = {points}' in r.stderr and '[2, 1000]' in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_400_digit_number_in_ros_param(tmp_path, capsys):
    refused(capsys, ['run', '--mode', 'pure', '--out', str(tmp_path / 'run'), '--ros-param',
                     f'lockstep_clock.participant_timeout={HUGE}'],
            'lockstep_clock.participant_timeout', 'too large')
    assert list(tmp_path.iterdir()) == []



def test_config_file_too_large(tmp_path, capsys):
    """Read to its end before, however long: 2 MiB of blanks gave the default machine."""
    path = tmp_path / 'machine.yaml'
    path.write_text('# padding\n' + ' ' * (1 << 21) + '\n')
    refused(capsys, ['params', '--config', str(path)], str(path), 'too large')


@pytest.mark.parametrize('command, option', [
    (['run', '--mode', 'pure', '--out', 'OUT', '--config', ''], '--config'),
    (['params', '--config', ''], '--config'),
    (['tune', '--config', ''], '--config'),
    (['analyze', 'RUN', '--config', ''], '--config'),
    (['analyze', 'RUN', '--out', ''], '--out'),
    (['analyze', ''], 'BAG_OR_RUN_DIR'),
])
def test_an_empty_path_is_refused_not_taken_for_the_default(tmp_path, capsys, command, option):
    """``--config "$UNSET"`` must not run the default machine (nor write to a default place)."""
    run = tmp_path / 'run'
    run.mkdir()
    (run / 'config.yaml').write_text('not read\n')
    argv = [str(run) if a == 'RUN' else str(tmp_path / 'out') if a == 'OUT' else a
            for a in command]
    refused(capsys, argv, f"{option} ''", 'empty path')
    assert sorted(os.listdir(tmp_path)) == ['run'] and os.listdir(run) == ['config.yaml']


@pytest.mark.parametrize('duration', ['0.1', '20'])
def test_tune_does_not_depend_on_the_run_duration(capsys, duration):
    """A short run cut the rise off (other gains); a long one slowed the bisection and let
    the unstable trial gains overflow (RuntimeWarnings on stderr)."""
    import warnings
    assert main(['tune']) == 0
    default = capsys.readouterr().out
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        assert main(['tune', '--set', f'run.duration={duration}']) == 0
    out, err = capsys.readouterr()
    assert out == default and err == '' and not caught, [str(w.message) for w in caught]


def _foreign_mcap(path, encoding, schema):
    """A whole, valid MCAP file of another program: one channel, three messages."""
    from mcap.writer import Writer
    with open(path, 'wb') as f:
        writer = Writer(f)
        writer.start(profile='', library='test')
        sid = writer.register_schema(name=schema, encoding='ros2msg', data=b'int32 x') \
            if schema else 0
        cid = writer.register_channel(topic='/other', message_encoding=encoding, schema_id=sid)
        for k in range(3):
            writer.add_message(cid, log_time=k * 1000, data=b'\0\1\0\0\0\0\0\0',
                               publish_time=k * 1000)
        writer.finish()


@pytest.mark.parametrize('encoding, schema, reason', [
    ('json', None, "message encoding 'json'"),
    ('cdr', None, 'no message schema'),
    ('cdr', 'no_such_pkg/msg/Thing', "'no_such_pkg/msg/Thing' is not installed"),
    ('cdr', 'std_msgs/msg/NoSuchType', "'std_msgs/msg/NoSuchType' is not installed"),
])
def test_replay_of_a_bag_it_cannot_publish(tmp_path, capsys, encoding, schema, reason):
    """A valid MCAP whose channel is no installed ROS 2 type: one line before any node."""
    path = tmp_path / 'other.mcap'
    _foreign_mcap(path, encoding, schema)
    refused(capsys, ['replay', '--rate', '0', str(path)], str(path), 'topic /other', reason)


def test_yaml_aliases_that_expand_to_2_to_the_40_items(tmp_path):
    """A 1 kB file whose value, through nested aliases, is a list of 2**40 items: one line
    naming the parameter (the error message's repr of it never ended; the timeout only
    turns such a hang into a failure)."""
    items = ['&a0 [x, x]'] + [f'&a{i} [*a{i - 1}, *a{i - 1}]' for i in range(1, 40)]
    path = tmp_path / 'machine.yaml'
    path.write_text('/**:\n  ros__parameters:\n    slide:\n      mass: [' + ', '.join(items)
                    + ']\n')
    nodes = tmp_path / 'nodes.yaml'               # a node's own parameter, as in config.yaml
    nodes.write_text('/**/recorder:\n  ros__parameters:\n    compression: ['
                     + ', '.join(items) + ']\n')
    for given, name in ((['params', '--config', str(path)], 'load.slide.mass'),
                        (['params', '--set', f'load.slide.mass=[{", ".join(items)}]'],
                         'load.slide.mass'),
                        (['run', '--mode', 'pure', '--out', str(tmp_path / 'run'), '--config',
                          str(nodes)], 'recorder.compression')):
        r = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *given],
                           capture_output=True, text=True, timeout=300)
        line, = r.stderr.strip().splitlines()
        assert r.returncode == 2 and name in line and ('expected' in line or 'must be' in line)
    assert sorted(os.listdir(tmp_path)) == ['machine.yaml', 'nodes.yaml']


def test_replay_of_a_topic_the_bag_does_not_hold(capsys, recorded_run):
    """``--topics`` with a typo: one line naming it, not a replay of nothing with exit 0."""
    refused(capsys, ['replay', '--rate', '0', str(recorded_run), '--topics',
                     '/x_axis/velocity', '/x_axis/lodd/torques'],
            '--topics /x_axis/lodd/torques', 'not in the bag', '/x_axis/load/')
