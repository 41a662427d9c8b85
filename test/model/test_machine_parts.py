# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Machine's small parts: get, the build_* shortcuts, --set texts that hold a second '='
or name no section (mutation pass on machine.py: what test_params leaves open)."""

import dataclasses

import pytest

from axis_drive_ros.model.machine import ConfigError, Machine
from axis_drive_ros.model.modules import (
    ControllerModule,
    CuttingForceModule,
    DriveModule,
    LoadModule,
)
from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.model.slide import SlideParams


@pytest.fixture(scope='module')
def machine():
    return Machine.default()


def test_get_gives_a_components_parameters_or_none(machine):
    assert machine.get('load.slide') == SlideParams()
    assert machine.get('load.nothing') is None and machine.get('nothing.slide') is None
    assert machine.get('load') is None


def test_each_build_shortcut_builds_its_own_module(machine):
    assert isinstance(machine.build_controller(), ControllerModule)
    assert isinstance(machine.build_drive(), DriveModule)
    assert isinstance(machine.build_load(), LoadModule)


def test_a_default_machine_has_no_optional_module_a_program_brings_the_interpolator(
        machine, tmp_path):
    assert machine.optional_modules() == ()
    program = tmp_path / 'part.nc'
    program.write_text('G1 X10 F600\n')
    with_program = machine.with_overrides([f'interpolator.program.file={program}'])
    assert with_program.optional_modules() == ('interpolator',)


def test_a_run_mapping_in_the_wildcard_section_sets_the_run(tmp_path):
    config = tmp_path / 'run.yaml'
    config.write_text('/**:\n  ros__parameters:\n    run:\n      duration: 2.0\n')
    assert Machine.load(str(config)).run.duration == 2.0
    config.write_text('/**:\n  ros__parameters:\n    run: 5\n')
    with pytest.raises(ConfigError) as caught:
        Machine.load(str(config))
    assert str(caught.value) == f'{config}: run: expected a mapping of parameters'


def test_an_optional_module_is_built_by_its_name():
    cut = Machine.default().with_overrides(['cutting_force.cutting.profile=step'])
    assert isinstance(cut.build('cutting_force'), CuttingForceModule)
    assert [type(m) for m in cut.build_optional()] == [CuttingForceModule]


@pytest.mark.parametrize('assignment, message', [
    ('run.duration=1=2', "run.duration = '1=2': must be a number in (0, 1e+06] s"),
    ('run.duration=[', "run.duration = '[': must be a number in (0, 1e+06] s"),
    ('lod.slide.mass=1', "lod.slide.mass = '1': unknown section; did you mean 'load'?"),
    ('slide.mass.x=1', "slide.mass.x = '1': unknown section"),
    ('load.slid.mass=1', "load.slid.mass = '1': unknown component; did you mean 'slide'?"),
    ('run.x.y=1', "run.x.y = '1': unknown component"),
])
def test_a_bad_set_is_refused_word_for_word(machine, assignment, message):
    # The value is what follows the first '='; a value YAML cannot read is kept as text.
    with pytest.raises(ParameterError) as caught:
        machine.with_overrides([assignment])
    assert str(caught.value) == message


@pytest.mark.parametrize('text, message', [
    ('/**:\n  ros__parameters:\n    slid:\n      mass: 1\n',
     "slid = '...': unknown component; did you mean 'slide'?"),
    ('/**/load:\n  ros__parameters:\n    slid:\n      mass: 1\n',
     "load.slid = {'mass': 1}: unknown component; did you mean 'slide'?"),
])
def test_an_unknown_component_in_a_file_is_refused_word_for_word(tmp_path, text, message):
    config = tmp_path / 'bad.yaml'
    config.write_text(text)
    with pytest.raises(ConfigError) as caught:
        Machine.load(str(config))
    assert str(caught.value) == f'{config}: {message}'


def test_run_is_no_node_section_of_its_own(tmp_path):
    config = tmp_path / 'run.yaml'
    config.write_text('/**/run:\n  ros__parameters:\n    duration: 2.0\n')
    with pytest.raises(ConfigError) as caught:
        Machine.load(str(config))
    assert str(caught.value).startswith(f'{config}: /**/run: unknown node section')


def test_another_nodes_section_in_a_file_is_skipped(tmp_path):
    config = tmp_path / 'with_clock.yaml'
    config.write_text('/**/lockstep_clock:\n  ros__parameters:\n    participant_timeout: 5.0\n'
                      '/**:\n  ros__parameters:\n    run:\n      duration: 2.0\n')
    assert Machine.load(str(config)).run.duration == 2.0


def test_the_controller_follows_the_interpolator_exactly_when_the_run_has_one(machine,
                                                                              tmp_path):
    program = tmp_path / 'part.nc'
    program.write_text('G1 X10 F600\n')
    with_program = machine.with_overrides([f'interpolator.program.file={program}'])
    assert with_program.build('controller').interpolated is True
    assert machine.build('controller').interpolated is False


def test_a_batch_s_machines_share_the_modules_and_components_of_the_same_parameters():
    # ModuleSpec.build's made: what two machines build from the very same parameter
    # objects is built once and shared; another parameter object gets its own.
    base = Machine.default()
    values = {section: dict(comps) for section, comps in base.values.items()}
    values['drive']['motor'] = dataclasses.replace(base['drive.motor'], torque_constant=0.5)
    other = Machine(values)
    made = {}
    controller, drive, load = base.build_modules(made)
    controller_2, drive_2, load_2 = other.build_modules(made)
    assert controller_2 is controller and load_2 is load
    assert drive_2 is not drive
    assert drive_2.amp is drive.amp and drive_2.tacho is drive.tacho
    assert drive_2.motor is not drive.motor and drive_2.motor.p.torque_constant == 0.5
    assert drive.motor.p.torque_constant == base['drive.motor'].torque_constant
    alone = base.build_modules()   # without made, every build is a new one
    assert not any(a is b for a, b in zip(alone, (controller, drive, load)))
    assert base.build('drive', made) is drive
    half = base.run.exchange_period / 2
    values['run'] = {'': dataclasses.replace(base.run, exchange_period=half)}
    values['drive'] = base.values['drive']
    finer = Machine(values).build_modules(made)   # the same components, another step
    assert not any(a is b for a, b in zip(finer, (controller, drive, load)))
    assert finer[1].dt == half and finer[1].motor is drive.motor
