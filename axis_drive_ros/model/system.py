# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The system table: the axis's modules, their components, topics and wiring, declared once.

Everything else that lists the modules derives from :data:`MODULES` and :data:`WIRING`:
the parameter sections (:data:`~.machine.SECTIONS`) and the building of the modules, the
topic table (:mod:`axis_drive_ros.interface.topics`), the nodes a run starts and the
lockstep clock waits for (:data:`NODES`, :data:`PARTICIPANTS`), the launch file, the node
executables (``scripts/``, checked against :data:`EXECUTABLES` by a test), the recorder
and the benchmarks.  A module's named ports are its class's ``INPUTS`` and ``OUTPUTS``.

Adding a component: its own file (parameters and class), its module, and its line here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from .amplifier import Amplifier, AmplifierParams
from .ballscrew import Ballscrew, BallscrewParams
from .bearings import BearingParams, SupportBearings
from .compliance import ComplianceParams, check_machine
from .controller import PositionController, PositionControllerParams
from .coupling import Coupling, CouplingParams
from .cutting import CuttingForce, CuttingForceParams
from .cutting import check_sampling as check_cut_sampling
from .demand import DemandGenerator, DemandParams
from .demand import check_sampling as check_demand_sampling
from .interpolator import AxisLimits, ProgramParams
from .interpolator import check_program as check_interpolated_program
from .modules import (
    LOAD_TERMS,
    ControllerModule,
    CuttingForceModule,
    DriveModule,
    InterpolatorModule,
    LoadModule,
    Module,
)
from .motor import DCMotor, MotorParams
from .params import Params
from .preamplifier import Preamplifier, PreamplifierParams
from .sensors import Encoder, EncoderParams, Tachometer, TachometerParams
from .slide import Slide, SlideParams


@dataclass(frozen=True)
class ModuleSpec:
    """One module of the axis: what it is made of and where its outputs are published.

    ``components`` maps each component's name (its parameter section, unique across the
    modules) to ``(parameter class, component class)``; a component class of None: the
    module takes the parameters and builds the component itself (from other components).
    ``arguments`` are the module constructor's, in order: component names, ``run.``
    settings and ``present.NAME`` (True when the optional module NAME is in the run).
    ``topics`` maps each output topic (relative to the axis namespace) to the signals it
    carries, in publishing order; every output is on exactly one.  ``done_topic`` is the
    topic the clock takes as "step done".  ``stamps`` says, per topic, what a message
    stamped ``t_k`` describes (and per signal where it differs): the topic table's column.
    ``checks`` are run on every machine built (``check(machine)``, raising a
    ``ParameterError``): the conditions across components a component's own ranges cannot
    express.
    """

    name: str
    module: type[Module]
    components: dict[str, tuple[type[Params], type | None]]
    arguments: tuple[str, ...]
    topics: dict[str, tuple[str, ...]]
    done_topic: str
    stamps: dict[str, str] = field(default_factory=dict)
    checks: tuple[Callable[..., None], ...] = ()

    @property
    def parameters(self) -> dict[str, type[Params]]:
        """Component name -> its parameter class."""
        return {name: p for name, (p, _) in self.components.items()}

    def build(self, params: dict[str, Params], run, present=(), made=None) -> Module:
        """The module, its components built from ``params`` (component -> parameters).

        ``present``: the optional modules in the run.  ``made``: a dict shared by the
        builds of many machines (a batch): a module or component built from the very
        parameter objects of one built before (machines made from one base share those
        they do not change) is that one, not built again.
        """
        if made is None:
            return self._build(params, run, present, None)
        key = (self.name, *map(id, params.values()), id(run), tuple(present))
        if key not in made:   # the parameters kept in the value: their ids stay theirs
            made[key] = self._build(params, run, present, made), params, run
        return made[key][0]

    def _build(self, params, run, present, made) -> Module:
        parts = {name: params[name] if klass is None else _component(klass, params[name], made)
                 for name, (_, klass) in self.components.items()}

        def argument(a: str):
            if a.startswith('run.'):
                return getattr(run, a.removeprefix('run.'))
            if a.startswith('present.'):
                return a.removeprefix('present.') in present
            return parts[a]
        return self.module(*(argument(a) for a in self.arguments))


def _component(klass, params: Params, made: dict | None):
    """``klass(params)``, once per parameter object in ``made`` (if given)."""
    if made is None:
        return klass(params)
    key = (klass, id(params))
    if key not in made:
        made[key] = klass(params), params
    return made[key][0]


MODULES: tuple[ModuleSpec, ...] = (
    ModuleSpec(
        'controller', ControllerModule,
        {'demand': (DemandParams, DemandGenerator),
         'position_controller': (PositionControllerParams, PositionController)},
        ('demand', 'position_controller', 'run.exchange_period', 'present.interpolator'),
        {'setpoint': ('command',),
         'demand': ('demand_position', 'demand_velocity', 'demand_acceleration',
                    'following_error', 'command_gain', 'following_error_limit')},
        done_topic='demand',
        stamps={'setpoint': 'the command held over [t_k, t_k+1], computed from the encoder '
                            'count of t_k-1 (eq. 1)',
                'demand': 'the demand at t_k; `following_error`: the error at t_k-1 that '
                          '`command` at t_k is computed from'},
        checks=(check_demand_sampling,)),
    ModuleSpec(
        'drive', DriveModule,
        {'preamplifier': (PreamplifierParams, Preamplifier),
         'amplifier': (AmplifierParams, Amplifier), 'motor': (MotorParams, DCMotor),
         'tachometer': (TachometerParams, Tachometer), 'encoder': (EncoderParams, Encoder)},
        ('preamplifier', 'amplifier', 'motor', 'tachometer', 'encoder', 'run.exchange_period',
         'run.substeps'),
        {'velocity': ('angle', 'speed', 'acceleration', 'motor_torque', 'encoder_count',
                      'encoder_counts_per_rad', 'tacho_voltage', 'current', 'voltage',
                      'current_demand', 'load_torque_applied', 'preamp_gain', 'preamp_t1',
                      'preamp_t2', 'preamp_t3', 'second_angle', 'second_speed',
                      'second_acceleration')},
        done_topic='velocity',
        stamps={'velocity': 'the motor and sensors at t_k; `load_torque_applied`: the load '
                            'torque at the speed of t_k; `second_*`: beyond a compliant '
                            'transmission, at t_k'}),
    ModuleSpec(
        'load', LoadModule,
        {'coupling': (CouplingParams, Coupling), 'ballscrew': (BallscrewParams, Ballscrew),
         'bearings': (BearingParams, SupportBearings), 'slide': (SlideParams, Slide),
         'compliance': (ComplianceParams, None)},
        ('coupling', 'ballscrew', 'bearings', 'slide', 'run.exchange_period', 'compliance'),
        {'reaction_torque': ('load_torque', 'load_torque_slope', 'reference_speed',
                             'reflected_inertia', 'motor_angle_per_metre', 'stiffness',
                             'damping', 'second_inertia', 'second_torque',
                             'second_torque_slope', 'second_reference_speed'),
         'load/torques': (*('torque_' + t for t in LOAD_TERMS),
                          *('force_' + t for t in LOAD_TERMS),
                          'slide_position', 'slide_speed', 'slide_acceleration', 'slide_force',
                          'reaction_torque', 'torque_cutting', 'force_cutting',
                          'torque_weight', 'force_weight')},
        done_topic='reaction_torque',
        stamps={'reaction_torque': 'what the drive applies over [t_k, t_k+1], from the motion '
                                   'of t_k-1: `load_torque` and its slope at '
                                   '`reference_speed`, the speed predicted for t_k+1, '
                                   '`second_torque` at `second_reference_speed`, likewise (a '
                                   'stuck slide\'s: its speed at t_k-1); constants',
                'load/torques': 'the load at t_k, from the motion of t_k (published after the '
                                'step\'s update); `*_cutting`: the cutting force applied in '
                                'the update of step k; `*_weight`: a vertical slide\'s '
                                'weight less its counterweight\'s'},
        checks=(check_machine,)),
)
"""The modules, in the order they are built, stepped, recorded and started."""

OPTIONAL: tuple[ModuleSpec, ...] = (
    ModuleSpec(
        'cutting_force', CuttingForceModule, {'cutting': (CuttingForceParams, CuttingForce)},
        ('cutting', 'run.exchange_period'), {'cutting_force': ('cutting_force',)},
        done_topic='', checks=(check_cut_sampling,)),
    ModuleSpec(
        'interpolator', InterpolatorModule,
        {'program': (ProgramParams, None), 'x_limits': (AxisLimits, None),
         'y_limits': (AxisLimits, None), 'z_limits': (AxisLimits, None)},
        ('program', 'x_limits', 'y_limits', 'z_limits', 'run.exchange_period'),
        {'interpolator/demand': tuple(InterpolatorModule.output_names())},
        done_topic='',
        stamps={'interpolator/demand': 'the demand of t_k+1 (a cycle ahead), which the '
                                       "controller's update of step k takes for step k+1"},
        checks=(check_interpolated_program,)),
)
"""Modules a run has only when configured, after :data:`MODULES`: the cut's profile
(``cutting_force.cutting.profile`` not ``none``) and the part program's interpolator
(``interpolator.program.file`` not empty).  In the ROS modes each is a participant
of its own (it reports its steps on ``lockstep/done``), started only then, and its topic
is recorded.  The inputs they feed have
defaults (``Module.DEFAULTS``) for a run without them: without the ``cutting_force``
node, any node may publish the force (``interface.topics.external_inputs``)."""

WIRING = (
    ('drive.encoder_count', 'controller.encoder_count'),
    ('drive.encoder_counts_per_rad', 'controller.encoder_counts_per_rad'),
    ('load.motor_angle_per_metre', 'controller.motor_angle_per_metre'),
    ('controller.command', 'drive.command'),
    ('load.load_torque', 'drive.load_torque'),
    ('load.load_torque_slope', 'drive.load_torque_slope'),
    ('load.reference_speed', 'drive.load_reference_speed'),
    ('load.reflected_inertia', 'drive.load_inertia'),
    ('drive.angle', 'load.motor_angle'),
    ('drive.speed', 'load.motor_speed'),
    ('drive.acceleration', 'load.motor_acceleration'),
    ('load.stiffness', 'drive.load_stiffness'),
    ('load.damping', 'drive.load_damping'),
    ('load.second_inertia', 'drive.second_inertia'),
    ('load.second_torque', 'drive.second_torque'),
    ('load.second_torque_slope', 'drive.second_torque_slope'),
    ('load.second_reference_speed', 'drive.second_reference_speed'),
    ('drive.second_angle', 'load.second_angle'),
    ('drive.second_speed', 'load.second_speed'),
    ('drive.second_acceleration', 'load.second_acceleration'),
    ('cutting_force.cutting_force', 'load.cutting_force'),
    ('interpolator.position', 'controller.demand_position'),
    ('interpolator.velocity', 'controller.demand_velocity'),
    ('interpolator.acceleration', 'controller.demand_acceleration'),
)
"""Which module output feeds which module input: every input exactly once."""

SLIDE_MOTION = ('drive.second_angle', 'drive.second_speed')
"""The outputs that carry the slide's position and speed at ``t_k``, as motor-shaft radians
(``load.motor_angle_per_metre`` converts): the motion beyond a compliant transmission's
spring, the motor's own for a rigid one.  The metrics, sweep and plots read them."""
RIGID_SLIDE_MOTION = ('drive.angle', 'drive.speed')
"""The same on the paper's rigid axis: a bag recorded without :data:`SLIDE_MOTION`."""

SPECS: dict[str, ModuleSpec] = {spec.name: spec for spec in MODULES}
"""Module name -> its declaration."""

PARTICIPANTS = tuple(SPECS)
"""The nodes the clock waits for at every step: the module hosts."""
CLOCK = 'lockstep_clock'
"""The node that grants the steps."""
OBSERVERS = ('recorder',)
"""The nodes the clock waits for at the start and the end, and lets trail a few steps."""
NODES = (*PARTICIPANTS, CLOCK, *OBSERVERS)
"""The nodes of a run, in the order they are started."""
OPTIONAL_NODES = tuple(spec.name for spec in OPTIONAL)
"""The optional modules' hosts: participants of the runs that have their module."""
TOOLS = ('replay',)
"""Node executables a run does not start (a recorded bag played back)."""
EXECUTABLES = (*NODES, *OPTIONAL_NODES, *TOOLS)
"""Every node executable the package installs (``scripts/``)."""
