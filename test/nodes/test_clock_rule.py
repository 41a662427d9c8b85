# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep clock's rule, report by report: the clock fed reports by hand (nothing spun).

It grants step k + 1 once every participant has reported step k and every observer step
k - RECORDER_LAG (step k itself at the start barrier and at the last step), and never
sooner; the reports come in random orders, hosts up to the window ahead, observers in
jumps.
"""

import random

import pytest

from axis_drive_ros import runner
from axis_drive_ros.interface.stamps import stamp_of
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.declarations import RECORDER_LAG
from axis_drive_ros.nodes.lockstep import ros_session

PARTICIPANTS = ['controller', 'drive', 'load']


def rule(k: int, latest: dict, observers, final: int) -> int:
    """The step the clock is at once ``latest`` is reported, from step ``k``."""
    while k < final:
        lag = 0 if k == 0 else RECORDER_LAG
        if not (all(latest[p] >= k for p in PARTICIPANTS)
                and all(latest[o] >= k - lag for o in observers)):
            break
        k += 1
    return k


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('observers', [['recorder'], ['recorder', 'watcher'], []])
def test_the_clock_moves_exactly_as_the_rule_says(tmp_path, seed, observers):
    from axis_drive_ros.nodes.lockstep_clock import LockstepClock
    machine = Machine.default().with_overrides(['run.duration=0.06', 'run.lockstep_window=5'])
    final, window = machine.run.steps, machine.run.lockstep_window
    params = runner.write_params(machine, str(tmp_path / 'params.yaml'),
                                 {'lockstep_clock': {'observers': observers or ['']}})
    rng = random.Random(seed)
    with ros_session(runner.ros_args(params, f'/rule{seed}'), signal_handlers=False):
        clock = LockstepClock()
        latest = dict.fromkeys(PARTICIPANTS + observers, -1)
        expected, complete = 0, False
        while not complete:
            name = rng.choice(PARTICIPANTS + observers)
            if name in PARTICIPANTS:
                step = min(latest[name] + 1, clock.k + window, final)
            else:   # an observer reports a jump, no further than the hosts have gone
                step = min(latest[name] + rng.randint(1, 6), min(latest[p] for p in PARTICIPANTS))
            if step <= latest[name]:
                continue
            latest[name] = step
            clock.on_step(name, *stamp_of(step, clock.dt_ns))
            expected = rule(expected, latest, observers, final)
            complete = expected == final and all(v >= final for v in latest.values())
            assert (clock.k, clock.finished.done()) == (expected, complete), (name, latest)
        assert clock.finished.result()
        clock.destroy_node()


class Elapsed:
    """A progress watch that says ``seconds`` of wall time have passed without progress."""

    def __init__(self, seconds: float):
        self.seconds = seconds

    def expired(self, limit: float) -> bool:
        return self.seconds > limit

    def progress(self) -> None:
        pass


@pytest.mark.parametrize('last, late', [(False, 'recorder'), (True, 'recorder'),
                                        (True, 'load')])
def test_the_last_step_has_the_start_up_allowance_for_the_bag_to_close(tmp_path, last, late):
    # Under load the recorder's closing of the bag (it reports the last step after) took
    # more than participant_timeout (2 s), and a complete run failed naming the recorder.
    # A host late at the last step is late after 2 s, as at any other.
    from axis_drive_ros.nodes.lockstep_clock import LockstepClock
    machine = Machine.default().with_overrides(['run.duration=0.06', 'run.lockstep_window=5'])
    final = machine.run.steps
    params = runner.write_params(machine, str(tmp_path / 'params.yaml'), {})
    with ros_session(runner.ros_args(params, f'/last{int(last)}{late}'), signal_handlers=False):
        clock = LockstepClock()
        assert (clock.timeout, clock.startup_timeout) == (2.0, 30.0)
        held = final if last else 20
        reached = {name: held for name in PARTICIPANTS + ['recorder']}
        reached[late] = held - 1 if last else held - RECORDER_LAG - 1
        for step in range(held + 1):
            for name, end in reached.items():
                clock.on_step(name, *stamp_of(min(step, end), clock.dt_ns))
        assert (clock.k, clock.waiting_for()) == (held, [late])
        allowance = 30 if (last, late) == (True, 'recorder') else 2
        clock.watch = Elapsed(5.0)
        clock.check_timeout()
        assert clock.finished.done() == (allowance == 2)
        clock.watch = Elapsed(31.0)
        clock.check_timeout()
        assert clock.finished.done()
        assert clock.error == (f"participant {late!r} did not complete step "
                               f'{reached[late] + 1} within {allowance} s of wall time')
