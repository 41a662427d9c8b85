# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Bring your own controller: a plain P position controller in place of the stock one.

    axis-sim run --participant 'controller=.venv/bin/python examples/p_controller.py' --out runs/p

``u = kp (x_demand - x)``, clipped to the D/A range, x the slide position from the
encoder.  The node joins the run through the public participant API
(docs/participant.md); the pure scheduler runs the same law (``PController``).
"""

import sys

import numpy as np

from axis_drive_ros.interface.topics import ports
from axis_drive_ros.model.demand import DemandGenerator
from axis_drive_ros.model.modules import Module

INPUTS = ('velocity/encoder_count', 'velocity/encoder_counts_per_rad',
          'reaction_torque/motor_angle_per_metre')
OUTPUTS = ('setpoint/command', 'demand/demand_position', 'demand/demand_velocity',
           'demand/demand_acceleration', 'demand/following_error', 'demand/command_gain',
           'demand/following_error_limit')
KP = 2500.0
"""Position loop gain [V/m] (the stock controller's is 2577 V/m)."""


class PController(Module):
    """The law: state (command [V], following error [m], gain [V/count])."""

    NAME, INPUTS, OUTPUTS = 'controller', ports(INPUTS), ports(OUTPUTS)

    def __init__(self, machine, kp: float = KP):
        self.demand = DemandGenerator(machine['controller.demand'])
        self.limits = machine['controller.position_controller']
        self.dt, self.kp = machine.run.exchange_period, kp

    def demand_at(self, k: int):
        return [float(v[0]) for v in self.demand.sample(np.array([k * self.dt]))]

    def initial_state(self):
        return (0.0, 0.0, 0.0)

    def output(self, k, x):
        command, error, gain = x
        return (command, *self.demand_at(k), error, gain, self.limits.following_error_limit)

    def update(self, k, x, u):
        count, counts_per_rad, rad_per_metre = u
        counts_per_metre = counts_per_rad * rad_per_metre
        error = self.demand_at(k)[0] - count / counts_per_metre
        command = min(max(self.kp * error, -self.limits.dac_limit), self.limits.dac_limit)
        return (command, error, self.kp / counts_per_metre)


def build(node):
    """The node's participant: the run's machine as the stock controller would see it."""
    from axis_drive_ros.nodes.participant import Participant, machine_of
    kp = node.declare_parameter('kp', KP).value
    return Participant(node, PController(machine_of(node, 'controller'), kp), INPUTS, OUTPUTS)


if __name__ == '__main__':
    from axis_drive_ros.nodes.participant import main
    sys.exit(main('controller', build))
