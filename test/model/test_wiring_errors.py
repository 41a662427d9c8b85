# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""resolve_wiring refuses a wiring table that is wrong, naming the wire, in one line each."""

import pytest

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import ControllerModule, Module
from axis_drive_ros.model.scheduler import resolve_wiring
from axis_drive_ros.model.system import WIRING

FIRST_DST = WIRING[0][1]


def refused(wiring):
    with pytest.raises(ValueError) as err:
        resolve_wiring(Machine.default().build_modules(), wiring)
    return str(err.value)


def test_the_tables_wiring_resolves():
    plan = resolve_wiring(Machine.default().build_modules())
    assert len(plan) == 3


def test_an_output_that_does_not_exist():
    assert refused(WIRING + (('drive.no_such', FIRST_DST),)) == 'wiring: no output drive.no_such'


def test_an_output_of_a_module_not_in_the_run_into_an_input_without_default():
    assert refused(WIRING + (('ghost.x', FIRST_DST),)) == 'wiring: no output ghost.x'


def test_an_input_that_does_not_exist():
    assert refused(WIRING + (('controller.command', 'drive.no_such'),)) == \
        'wiring: no input drive.no_such'


def test_an_input_fed_twice():
    assert refused(WIRING + (WIRING[0],)) == f'wiring: {FIRST_DST} fed twice'


def test_an_input_not_fed():
    assert refused(WIRING[1:]) == f'wiring: {FIRST_DST} is not fed'


def test_an_output_of_a_modules_inputs_feeds_nothing():
    module = next(m for m in Machine.default().build_modules() if m.FROM_INPUTS)
    src = f'{module.NAME}.{module.FROM_INPUTS[0]}'
    assert refused(WIRING + ((src, FIRST_DST),)) == (
        f"wiring: {src} describes its module's inputs, it can feed nothing")


def test_a_module_without_the_inputs_an_absent_optional_module_would_feed():
    # A user's controller in the stock one's place takes no demand inputs: the
    # interpolator's wires to them are left out when the interpolator is not in the run.
    class OwnController(Module):
        NAME = 'controller'
        INPUTS = tuple(i for i in ControllerModule.INPUTS if i[0] not in ControllerModule.DEFAULTS)
        OUTPUTS = ControllerModule.OUTPUTS
    modules = [OwnController(), *Machine.default().build_modules()[1:]]
    plan = resolve_wiring(modules)
    assert len(plan[0]) == len(OwnController.INPUTS) == 3
    # The same input wired from a module that is not optional stays refused.
    with pytest.raises(ValueError, match='wiring: no output ghost.position'):
        resolve_wiring(modules, WIRING + (('ghost.position', 'controller.no_such'),))


def test_the_same_for_the_modules_of_an_axis_of_several():
    # Modules and wires named per axis ('x/controller', 'x/interpolator.…'): the optional
    # module is known by its name after the axis.
    class OwnController(Module):
        NAME = 'controller'
        INPUTS = tuple(i for i in ControllerModule.INPUTS if i[0] not in ControllerModule.DEFAULTS)
        OUTPUTS = ControllerModule.OUTPUTS
    modules = [OwnController(), *Machine.default().build_modules()[1:]]
    names = [f'x/{m.NAME}' for m in modules]
    wiring = tuple((f'x/{src}', f'x/{dst}') for src, dst in WIRING)
    assert any(src.startswith('x/interpolator.') for src, _ in wiring)
    assert resolve_wiring(modules, wiring, names) == resolve_wiring(modules)
