# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""scheduler.steppings refuses a module whose Stepping breaks its contract (Module.stepping):
outputs left out that are not its last ones, a copy stamped otherwise than what it copies,
constants that never settle; each in one line."""

import dataclasses

import pytest

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LoadModule
from axis_drive_ros.model.scheduler import resolve_wiring, steppings


def stepped(modules):
    return steppings(modules, resolve_wiring(modules))


def with_stepping(module, change):
    """``module`` as an instance of a subclass whose stepping is ``change(its own)``."""
    base = type(module)

    class Changed(base):
        def stepping(self, fixed):
            return change(base.stepping(self, fixed))
    module.__class__ = Changed
    return module


LEFT_OUT = ('the outputs its stepping leaves out are not its last ones, or a copy is not '
            'stamped as what it copies')


def test_a_stepping_leaving_out_an_output_that_is_not_a_last_one_is_refused():
    controller, drive, load = Machine.default().build_modules()
    first = drive.output_names()[0]
    with_stepping(drive, lambda s: dataclasses.replace(s, constants={first: 0.0}))
    with pytest.raises(ValueError) as err:
        stepped([controller, drive, load])
    assert str(err.value) == f'drive: {LEFT_OUT}'


def test_a_copy_stamped_otherwise_than_what_it_copies_is_refused():
    # The rigid load's last output, a constant, made instead a copy of an output whose
    # stamp differs (FROM_INPUTS, of the step's inputs, against one of its state).
    controller, drive, load = Machine.default().build_modules()
    last = load.output_names()[-1]
    other = next(n for n in load.output_names()
                 if (n in load.FROM_INPUTS) != (last in load.FROM_INPUTS))

    def copying(s):
        assert last in s.constants
        return dataclasses.replace(s, constants={n: v for n, v in s.constants.items()
                                                 if n != last}, copies={last: other})
    with_stepping(load, copying)
    with pytest.raises(ValueError) as err:
        stepped([controller, drive, load])
    assert str(err.value) == f'load: {LEFT_OUT}'


def test_constants_that_never_settle_are_refused():
    # A load whose constant outputs come and go on every telling.
    controller, drive, load = Machine.default().build_modules()
    calls = []

    def flipping(s):
        calls.append(1)
        return s if len(calls) % 2 else dataclasses.replace(s, constants={})
    with_stepping(load, flipping)
    assert isinstance(load, LoadModule)
    with pytest.raises(RuntimeError) as err:
        stepped([controller, drive, load])
    assert str(err.value) == "the modules' constant outputs do not settle"
