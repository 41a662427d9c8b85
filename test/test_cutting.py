# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The cutting load (issue 13, item 6): a force F at the slide, along the axis, loads the
motor with F lead / (2 pi eta i) (eta: the ballscrew's and the coupling's efficiencies, the
paper's constant-efficiency form), in the pure scheduler (a profile) and in a ROS run
(any node publishing geometry_msgs/WrenchStamped on cutting_force); read with rosbags."""

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from axis_drive_ros import runner
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.model.cutting import CuttingForce, CuttingForceParams
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.model.scheduler import simulate

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from conftest import SIDE_OBSERVER, waiting_for_side_node  # noqa: E402
from signals_of import signals  # noqa: E402

CRUISE = ['run.duration=0.9', 'controller.demand.cruise_time=0.85']
STEADY = slice(600, 800)   # 0.6-0.8 s: in the cruise, 0.5 s after the cut starts
STEP_AT = 0.1


def motor_torque_per_newton(machine: Machine) -> float:
    """lead / (2 pi eta i): the motor torque that holds one N at the slide (by hand)."""
    screw, coupling = machine['load.ballscrew'], machine['load.coupling']
    return screw.lead / (2 * math.pi * screw.efficiency * coupling.ratio * coupling.efficiency)


def with_step(machine: Machine, force: float) -> Machine:
    return machine.with_overrides(['cutting_force.cutting.profile=step',
                                   f'cutting_force.cutting.force={force!r}',
                                   f'cutting_force.cutting.start_time={STEP_AT!r}'])


@pytest.mark.parametrize('coupling, force', [
    ([], 300.0), ([], -500.0),
    (['load.coupling.kind=gear', 'load.coupling.ratio=3', 'load.coupling.efficiency=0.95'],
     1500.0),
    (['load.compliance.kind=axial'], 500.0)])   # beyond the screw's spring, as the slide
def test_a_force_step_changes_the_steady_motor_torque_by_f_lead_over_2_pi_eta_i(
        tmp_path, coupling, force):
    machine = Machine.default().with_overrides(CRUISE + coupling)
    free = simulate(machine)
    cut = with_step(machine, force)
    expected = force * motor_torque_per_newton(machine)
    cut_trace = simulate(cut)
    change = cut_trace['drive.motor_torque'][STEADY] - free['drive.motor_torque'][STEADY]
    assert np.mean(change) == pytest.approx(expected, rel=0.01)   # measured < 0.1 %
    # Visible in load/torques, at the stamps of the step, as the bag holds it.
    bag = signals(write_trace(cut_trace, str(tmp_path / 'bag')))
    stamps, torque = bag['/x_axis/load/torques:torque_cutting']
    _, applied = bag['/x_axis/load/torques:force_cutting']
    on = stamps >= round(STEP_AT * 1e9)
    np.testing.assert_array_equal(applied, np.where(on, force, 0.0))
    np.testing.assert_allclose(torque, np.where(on, expected, 0.0), rtol=1e-14, atol=0)


def test_without_a_profile_there_is_no_cut():
    trace = simulate(Machine.default())
    assert 'cutting_force' not in trace.outputs
    assert not np.any(trace['load.force_cutting']) and not np.any(trace['load.torque_cutting'])


def test_the_profiles_step_pulses_and_csv(tmp_path):
    step = CuttingForce(CuttingForceParams(profile='step', force=250.0, start_time=0.1))
    assert [step.force(t) for t in (0.0, 0.0999, 0.1, 5.0)] == [0.0, 0.0, 250.0, 250.0]
    # 100 Hz teeth, each cutting 30 % of its period with a half-sine pulse of 400 N.
    pulses = CuttingForce(CuttingForceParams(profile='pulses', force=400.0, start_time=0.2,
                                             tooth_frequency=100.0, engagement=0.3))
    period = 0.01
    for tooth in range(3):
        start = 0.2 + tooth * period
        assert pulses.force(start + 0.15 * period) == pytest.approx(400.0)
        assert pulses.force(start + 0.05 * period) == pytest.approx(400.0 * math.sin(
            math.pi / 6))
        assert pulses.force(start + 0.5 * period) == 0.0
    assert pulses.force(0.19) == 0.0
    table = tmp_path / 'cut.csv'
    table.write_text('time_s, force_n\n0.1, 0\n0.2, 100\n0.4, -50\n')
    csv = CuttingForce(CuttingForceParams(profile='csv', csv_file=str(table)))
    assert [csv.force(t) for t in (0.0, 0.15, 0.2, 0.3, 0.4, 9.0)] == pytest.approx(
        [0.0, 50.0, 100.0, 25.0, -50.0, -50.0])


@pytest.mark.parametrize('text, problem', [
    (None, 'must be a readable file'),
    ('time, force\n', 'must hold "time, force" rows'),
    ('0.1, 5\n0.1, 6\n', 'times increasing'),
    ('0.1, nan\n', 'finite numbers'),
    ('time, force\n0.1; 100\n0.2, 200\n', 'line 2 is not a "time, force" row of numbers'),
    ('0.1, 100\n0.2, abc\n0.3, 50\n', 'line 2 is not'),
    ('0.1, 100\n0.2\n', 'line 2 is not'),
    (b'0.1, 100\n\xff\xfe\n', 'must be a UTF-8 text file')])
def test_a_bad_csv_profile_is_one_line_naming_it(tmp_path, text, problem):
    path = tmp_path / 'cut.csv'
    if isinstance(text, bytes):
        path.write_bytes(text)
    elif text is not None:
        path.write_text(text)
    with pytest.raises(ParameterError) as err:
        CuttingForceParams(profile='csv', csv_file=str(path))
    # The value shown shortened, as every parameter error shows it.
    assert str(err.value).startswith("csv_file = '/") and problem in str(err.value)
    assert '\n' not in str(err.value)


PUBLISHER = textwrap.dedent('''
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Header
    from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS
    rclpy.init()
    node = rclpy.create_node('cutter', namespace='/x_axis')
    pub = node.create_publisher(WrenchStamped, 'cutting_force', 10)
    done = node.create_publisher(Header, 'lockstep/done', LOCKSTEP_QOS)
    msg = WrenchStamped()
    msg.wrench.force.x = {force!r}
    hold = {hold!r}   # (observer, stamp of the last step): report it once matched
    report = Header(frame_id=hold[0]) if hold else None
    if hold:
        report.stamp.sec, report.stamp.nanosec = hold[1]

    def tick():
        pub.publish(msg)
        if report is not None and pub.get_subscription_count() and \
                not report.frame_id.startswith('sent:'):
            done.publish(report)   # matched the load: the run may start
            report.frame_id = 'sent:' + report.frame_id
    node.create_timer(0.005, tick)
    rclpy.spin(node)
''')


def test_a_ros_run_applies_the_latest_published_force(tmp_path):
    # Without a profile any node may publish the force; the load applies the latest
    # message at each step boundary (not deterministic: from whenever it first arrives)
    # and records it.  In-process: the publisher is another process in every mode, the
    # load node's code the same; processes mode carries a force in the two tests below.
    # The publisher holds the run's start (an observer of the clock's, reporting the last
    # step) until it has matched the load's reader: the run steps faster than discovery.
    force = 800.0
    machine = Machine.default().with_overrides(['run.duration=6.0',
                                                'controller.demand.cruise_time=5.95'])
    last_stamp = divmod(machine.run.steps * 1_000_000, 10 ** 9)
    cutter = subprocess.Popen([sys.executable, '-c', PUBLISHER.format(
        force=force, hold=(SIDE_OBSERVER, last_stamp))])
    try:
        runner.run_in_process(machine, str(tmp_path), extra_params=waiting_for_side_node())
    finally:
        cutter.terminate()
        cutter.wait(timeout=10)
    bag = signals(tmp_path / runner.BAG)
    with Reader(tmp_path / runner.BAG) as reader:   # another node's force: not recorded
        assert '/x_axis/cutting_force' not in {c.topic for c in reader.connections}
    _, applied = bag['/x_axis/load/torques:force_cutting']
    on = np.flatnonzero(applied)
    assert len(on) and np.all(applied[on[0]:] == force), 'the force came late or went'
    assert on[0] < 4500, f'first applied at step {on[0]}: too late to settle'
    _, torque = bag['/x_axis/velocity:motor_torque']
    free = simulate(machine)['drive.motor_torque']
    steady = slice(5500, 5900)
    expected = force * motor_torque_per_newton(machine)
    assert np.mean(torque[steady] - free[steady]) == pytest.approx(expected, rel=0.01)


def test_a_step_played_by_the_cutting_force_node_in_processes_mode(tmp_path):
    # The must-show in a ROS run: the cutting_force node plays the step, the load applies
    # it; the steady motor torque in the bag (read with rosbags) changes by
    # F lead / (2 pi eta i) against the same run without a cut.
    force = 400.0
    machine = Machine.default().with_overrides(CRUISE)
    free = simulate(machine)['drive.motor_torque']
    runner.run_processes(with_step(machine, force), str(tmp_path))
    bag = signals(tmp_path / runner.BAG)
    _, torque = bag['/x_axis/velocity:motor_torque']
    stamps, applied = bag['/x_axis/load/torques:force_cutting']
    np.testing.assert_array_equal(applied, np.where(stamps >= round(STEP_AT * 1e9), force, 0.0))
    expected = force * motor_torque_per_newton(machine)
    assert np.mean(torque[STEADY] - free[STEADY]) == pytest.approx(expected, rel=0.01)


def test_another_publisher_beside_the_cutting_force_node_stops_the_run(tmp_path):
    # With a profile the cut is the node's alone: a second publisher on cutting_force
    # would make the run depend on when its messages come, so the load stops the run,
    # naming the topic (a VOLATILE publisher, ros2 topic pub's default, cannot even reach
    # the lockstep subscription: it is counted all the same).
    machine = with_step(Machine.default().with_overrides(['run.duration=4.0']), 300.0)
    cutter = subprocess.Popen([sys.executable, '-c', PUBLISHER.format(force=800.0,
                                                                      hold=None)])
    try:
        with pytest.raises(runner.RunFailed) as err:
            runner.run_processes(machine, str(tmp_path))
    finally:
        cutter.terminate()
        cutter.wait(timeout=10)
    assert "node 'load' failed" in str(err.value)
    assert 'cutting_force: 2 publishers, while the cutting_force node plays the configured ' \
        'profile' in str(err.value)
