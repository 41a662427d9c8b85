# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim replay BAG --as MODULE --mode pure``: the other modules re-run against a bag.

Truths: the input bag itself, read by name with rosbags (a third-party reader), and closed
forms from the parameters: the slideway friction of eq. 9 with the Stribeck curve of
MODEL.md, and the encoder's ``floor(theta N / 2 pi)``.  The ROS modes: test/nodes/.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from axis_drive_ros.cli import main
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.system import SPECS

sys.path.insert(0, str(Path(__file__).resolve().parent / 'data'))
from signals_of import signals  # noqa: E402

G = 9.80665


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A default pure run: its run directory."""
    run = tmp_path_factory.mktemp('recorded') / 'run'
    assert main(['run', '--mode', 'pure', '--out', str(run), '--quiet', '--no-plots']) == 0
    return run


def replay(recorded, out, module, *options, plots=False):
    # Without response.png unless asked (a second of a re-run's CPU): what these tests
    # check is the bag.
    return main(['replay', str(recorded), '--as', module, '--mode', 'pure', '--out', str(out),
                 '--quiet', *([] if plots else ['--no-plots']), *options])


def re_run(recorded, out, module, change):
    """The signals of the recorded bag and of its re-run with ``--set change``."""
    assert replay(recorded, out, module, '--set', change) == 0
    return signals(recorded / 'bag'), signals(out / 'bag')


def assert_same(a, b, keys):
    for key in keys:
        assert np.array_equal(a[key][0], b[key][0]), key
        assert np.array_equal(a[key][1].view(np.uint64), b[key][1].view(np.uint64)), key


@pytest.mark.parametrize('module', ['drive', 'controller', 'load'])
def test_a_re_run_against_a_module_s_recording_reproduces_every_signal_bit_for_bit(
        recorded, tmp_path, module):
    assert replay(recorded, tmp_path / 'again', module, plots=module == 'drive') == 0
    assert (tmp_path / 'again' / 'response.png').exists() == (module == 'drive')
    before, after = signals(recorded / 'bag'), signals(tmp_path / 'again' / 'bag')
    assert sorted(before) == sorted(after)
    assert_same(before, after, before)
    if module == 'drive':   # the load re-ran against the drive's recording
        load = [f'/x_axis/{t}:{n}' for t, names in SPECS['load'].topics.items() for n in names]
        assert set(load) <= set(before) and len(load) > 30
    assert (recorded / 'bag' / 'bag_0.mcap').is_file()   # the input bag is untouched


def stribeck_force(v, slide):
    """MODEL.md: F = sqrt(2e)(F_brk - F_C) exp(-(v/v_St)^2) v/v_St + F_C tanh(v/v_C) + f_v v,
    F_C = mu W + F_seal, W = M g + normal load (eq. 9's mu W, plus the seals)."""
    coulomb = slide.friction_coefficient * (slide.mass * G + slide.normal_load) + slide.seal_drag
    r = v / slide.stribeck_velocity
    return (math.sqrt(2 * math.e) * (slide.breakaway_ratio - 1) * coulomb * np.exp(-r * r) * r
            + coulomb * np.tanh(v / slide.coulomb_velocity) + slide.viscous_friction * v)


def test_with_another_slideway_friction_the_motion_is_the_same_and_eq9_gives_the_torque(
        recorded, tmp_path):
    mu = 0.03
    before, after = re_run(recorded, tmp_path / 'mu', 'drive',
                           f'load.slide.friction_coefficient={mu}')
    assert_same(before, after, [k for k in before if k.startswith('/x_axis/velocity:')])
    machine = Machine.default()
    slide, screw, coupling = (machine[f'load.{c}'] for c in ('slide', 'ballscrew', 'coupling'))
    # The slide's speed from the recorded motor speed of the same step (the stamps align).
    v = before['/x_axis/velocity:speed'][1] * screw.lead / (2 * math.pi * coupling.ratio)
    assert np.allclose(after['/x_axis/load/torques:slide_speed'][1], v, rtol=1e-12, atol=0)
    # Eq. 9 at the motor: T = F lead / (2 pi eta_screw) / (i eta_coupling).
    at_motor = screw.lead / (2 * math.pi * screw.efficiency) / (coupling.ratio
                                                                * coupling.efficiency)
    old = stribeck_force(v, slide)
    new = stribeck_force(v, slide.replace(friction_coefficient=mu))
    force = '/x_axis/load/torques:force_slideway_friction'
    torque = '/x_axis/load/torques:torque_slideway_friction'
    assert np.allclose(before[force][1], old, rtol=1e-12, atol=1e-12)
    assert np.allclose(after[force][1], new, rtol=1e-12, atol=1e-12)
    assert np.allclose(after[torque][1], new * at_motor, rtol=1e-12, atol=1e-15)
    change = after[torque][1] - before[torque][1]
    assert np.max(np.abs(change)) > 0.1           # a change eq. 9 sees at full speed
    assert np.allclose(change, (new - old) * at_motor, rtol=1e-9, atol=1e-12)
    # The other terms are the same: the reaction torque changes by the slideway's alone.
    reaction = '/x_axis/load/torques:reaction_torque'
    assert np.allclose(after[reaction][1] - before[reaction][1], change, rtol=1e-9,
                       atol=1e-12)


def test_with_another_encoder_against_the_controller_s_recording_counts_follow_the_angle(
        recorded, tmp_path):
    counts = 4000
    before, after = re_run(recorded, tmp_path / 'enc', 'controller',
                           f'drive.encoder.counts_per_rev={counts}')
    # The same command: the same motion; the encoder feeds back into nothing replayed.
    assert_same(before, after, ['/x_axis/velocity:angle', '/x_axis/velocity:speed',
                                '/x_axis/setpoint:command'])
    angle = before['/x_axis/velocity:angle'][1]
    assert np.array_equal(after['/x_axis/velocity:encoder_count'][1],
                          np.floor(angle * counts / (2 * math.pi)))
    assert not np.array_equal(after['/x_axis/velocity:encoder_count'][1],
                              before['/x_axis/velocity:encoder_count'][1])


@pytest.mark.parametrize('options, line', [
    (['--as', 'motor'], "--as motor: not a module (one of controller, drive, load)"),
    (['--as', 'drive', '--set', 'drive.motor.viscous_friction=0.002'],
     "--set drive.motor.viscous_friction=0.002: drive is replayed from the bag, its "
     "parameters have no effect (change another module's)"),
    (['--as', 'load', '--set', 'run.duration=2'],
     '--set run.duration=2: a replay takes run.duration from the bag'),
    (['--as', 'load', '--ros-param', 'load.slide.mass=400'],
     "--ros-param load.slide.mass=400: load is replayed from the bag, its parameters have no "
     "effect (change another module's)"),
    (['--as', 'load', '--participant', 'load=true'],
     '--participant load=true: load is replayed from the bag'),
    (['--as', 'drive', '--rate', '2'], 'replay --rate: not with --as (a re-run is in lockstep)'),
])
def test_a_bad_re_run_is_refused_in_one_line_and_writes_nothing(recorded, tmp_path, capsys,
                                                                 options, line):
    out = tmp_path / 'out'
    assert main(['replay', str(recorded), *options, '--mode', 'pure', '--out', str(out)]) == 2
    assert capsys.readouterr().err == f'axis-sim: error: {line}\n'
    assert list(tmp_path.iterdir()) == []


def test_no_plots_is_an_option_of_a_re_run_alone(recorded, tmp_path, capsys):
    assert main(['replay', str(recorded), '--no-plots']) == 2
    assert capsys.readouterr().err == 'axis-sim: error: replay --no-plots: only with --as MODULE\n'
    assert list(tmp_path.iterdir()) == []


def rewritten(bag: Path, out: Path, change) -> Path:
    """A copy of ``bag`` (as mcap writes it) with ``change(topic, data)`` for each message:
    its new data, or None to leave it out; a topic whose every message is left out goes."""
    from mcap.records import Channel, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import Writer
    out.mkdir()
    topics, kept, ids = {}, {}, {}
    with open(bag / 'bag_0.mcap', 'rb') as f:
        records = list(StreamReader(f).records)
    for record in records:
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message):
            data = change(topics[record.channel_id], record.data)
            if data is not None:
                kept.setdefault(record.channel_id, []).append((record, data))
    with open(out / 'bag_0.mcap', 'wb') as g:
        writer = Writer(g)
        for record in records:
            if isinstance(record, Header):
                writer.start(record.profile, record.library)
            elif isinstance(record, Schema):
                writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.id in kept:
                ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, record.schema_id, record.metadata)
            elif isinstance(record, Message) and record.channel_id in kept:
                pass
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, record.metadata)
        for message in sorted((m for ms in kept.values() for m in ms),
                              key=lambda m: (m[0].log_time, m[0].channel_id)):
            record, data = message
            writer.add_message(ids[record.channel_id], record.log_time, data,
                               record.publish_time)
        writer.finish()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    counts = {topics[c]: len(ms) for c, ms in kept.items()}
    info['topics_with_message_count'] = [
        {**t, 'message_count': counts[t['topic_metadata']['name']]}
        for t in info['topics_with_message_count'] if t['topic_metadata']['name'] in counts]
    info['message_count'] = sum(counts.values())
    (out / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    return out


def without_signal(topic: str, signal: str):
    """A ``change`` for :func:`rewritten`: ``topic``'s JointStates without ``signal``."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)

    def change(name, data):
        if name != topic:
            return data
        msg = store.deserialize_cdr(data, 'sensor_msgs/msg/JointState')
        keep = [i for i, n in enumerate(msg.name) if n != signal]
        msg.name = [msg.name[i] for i in keep]
        for field in ('position', 'velocity', 'effort'):
            setattr(msg, field, getattr(msg, field)[keep])
        return bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))
    return change


def test_a_bag_without_the_module_s_topics_is_refused_naming_the_topic(recorded, tmp_path,
                                                                        capsys):
    partial = rewritten(recorded / 'bag', tmp_path / 'no_drive',
                        lambda topic, data: None if topic == '/x_axis/velocity' else data)
    assert signals(partial)   # a readable bag (rosbags) ...
    assert '/x_axis/velocity:speed' not in signals(partial)   # ... without the drive
    out = tmp_path / 'out'
    assert main(['replay', str(partial), '--as', 'drive', '--mode', 'pure',
                 '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err == 'axis-sim: error: --as drive: no topic .../velocity in the bag\n', err
    assert not out.exists()
    # The controller's topics are there: its re-run needs no more, and the drive re-runs.
    assert main(['replay', str(partial), '--as', 'controller', '--mode', 'pure', '--quiet',
                 '--no-plots', '--out', str(out)]) == 0
    before = signals(recorded / 'bag')
    assert_same(before, signals(out / 'bag'), before)


def test_the_output_may_not_be_the_bag_s_own_run(recorded, capsys):
    before = sorted(p.name for p in recorded.iterdir())
    assert main(['replay', str(recorded), '--as', 'drive', '--mode', 'pure', '--force',
                 '--out', str(recorded)]) == 2
    assert capsys.readouterr().err.startswith(f'axis-sim: error: --out {recorded}: the '
                                              'replayed bag is there')
    assert sorted(p.name for p in recorded.iterdir()) == before


@pytest.mark.parametrize('size', [1, 7, 1000])
@pytest.mark.parametrize('module', list(SPECS))
def test_a_recording_plays_the_same_in_chunks_of_any_size(module, size):
    """The pure scheduler's run with a module's own outputs played back is that run."""
    from axis_drive_ros.model.recorded import recorded_module
    from axis_drive_ros.model.scheduler import LockstepScheduler, simulate
    machine = Machine.default()
    trace = simulate(machine)
    columns = trace.outputs[module]
    rows = len(trace)
    chunks = ({n: v[i:i + size] for n, v in columns.items()} for i in range(0, rows, size))
    modules = [recorded_module(spec.module, chunks) if spec.name == module
               else machine.build(spec.name) for spec in SPECS.values()]
    again = LockstepScheduler(modules, machine.run.exchange_period).run(machine.run.steps)
    for m, outputs in trace.outputs.items():
        for name, values in outputs.items():
            assert np.array_equal(again[f'{m}.{name}'].view(np.uint64),
                                  values.view(np.uint64)), f'{m}.{name}'


def test_a_bag_of_several_chunks_re_runs_the_same(tmp_path):
    run = tmp_path / 'long'
    assert main(['run', '--mode', 'pure', '--duration', '2.5', '--out', str(run),
                 '--quiet', '--no-plots']) == 0
    before = signals(run / 'bag')
    assert len(before['/x_axis/velocity:speed'][1]) == 2501   # 3 chunks of the reader
    assert replay(run, tmp_path / 'again', 'load') == 0
    assert_same(before, signals(tmp_path / 'again' / 'bag'), before)


def test_a_bag_cut_short_is_refused_saying_what_it_lacks(recorded, tmp_path, capsys):
    import shutil
    cut = tmp_path / 'cut'
    shutil.copytree(recorded / 'bag', cut)
    data = (cut / 'bag_0.mcap').read_bytes()
    (cut / 'bag_0.mcap').write_bytes(data[:len(data) // 2])   # the recorder killed
    out = tmp_path / 'out'
    assert main(['replay', str(cut), '--as', 'load', '--mode', 'pure', '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f'axis-sim: error: --as load: {cut}: bag cut short') and \
        'recovered steps 0..' in err and err.count('\n') == 1, err
    assert not out.exists()


def test_a_bag_without_one_of_the_module_s_signals_is_refused_naming_it(recorded, tmp_path,
                                                                         capsys):
    partial = rewritten(recorded / 'bag', tmp_path / 'old',
                        without_signal('/x_axis/velocity', 'second_speed'))
    assert '/x_axis/velocity:speed' in signals(partial)   # rosbags reads it
    assert '/x_axis/velocity:second_speed' not in signals(partial)
    out = tmp_path / 'out'
    assert main(['replay', str(partial), '--as', 'drive', '--mode', 'pure',
                 '--out', str(out)]) == 2
    assert capsys.readouterr().err == (f'axis-sim: error: --as drive: {partial}/bag_0.mcap: no '
                                       'signal drive.second_speed on .../velocity in the bag\n')
    assert not out.exists()
