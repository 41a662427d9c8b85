# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Every table that lists the modules says what the system table (model/system.py) says.

The topic table, the parameter sections, the runner's and the launch file's nodes, the
installed node executables (scripts/, which setup.py installs), the clock's participants
and the benchmark's roles; and the system table itself is consistent (every output on one
topic, every input wired once, the components' parameter sections unique).
"""

import importlib
import inspect
import os
import pkgutil
import sys

import pytest
from test_launch import launch_file  # noqa: F401 - the launch file against stand-ins

from axis_drive_ros import runner
from axis_drive_ros.interface import topics
from axis_drive_ros.model import system
from axis_drive_ros.model.machine import COMPONENT_SECTION, OTHER_NODES, SECTIONS, Machine
from axis_drive_ros.model.scheduler import resolve_wiring

NAMES = tuple(spec.name for spec in system.MODULES)


def test_every_output_is_on_exactly_one_topic_and_the_done_topic_is_one_of_them():
    for spec in system.MODULES:
        published = [s for signals in spec.topics.values() for s in signals]
        assert sorted(published) == sorted(spec.module.output_names()), spec.name
        assert spec.done_topic in spec.topics, spec.name
        assert spec.module.NAME == spec.name
        assert set(spec.stamps) == set(spec.topics), spec.name   # what each stamp describes


def test_every_input_is_wired_once_from_an_existing_output():
    modules = Machine.default().build_modules()
    plan = resolve_wiring(list(modules), system.WIRING)
    assert [len(p) for p in plan] == [len(spec.module.INPUTS) for spec in system.MODULES]


def test_components_are_named_once_across_the_modules_and_built_in_the_table_order():
    names = [c for spec in system.MODULES for c in spec.components]
    assert len(names) == len(set(names))
    machine = Machine.default()
    for spec, module in zip(system.MODULES, machine.build_modules(), strict=True):
        assert type(module) is spec.module
        classes = {klass for _, klass in spec.components.values() if klass is not None}
        parts = [v for v in vars(module).values() if type(v) in classes]
        assert sorted(type(p).__name__ for p in parts) == sorted(
            klass.__name__ for klass in classes), spec.name


def test_the_topic_table_is_the_system_tables():
    assert tuple(topics.MODULES) == NAMES
    assert {m: topics.MODULES[m] for m in NAMES} == {s.name: s.module for s in system.MODULES}
    for spec in system.MODULES:
        assert {t: tuple(s for s, _ in entries) for t, entries in topics.TOPICS[spec.name].items()
                } == spec.topics
        assert {t: topics.STAMPS[t] for t in spec.topics} == spec.stamps
        assert topics.LAST_TOPIC[spec.name] == spec.done_topic
        assert topics.publishing_order(spec.name)[-1].topic == spec.done_topic
    topics.check_table()


def test_the_fields_follow_the_units():
    # The JointState array of each signal: speeds in velocity; torques, forces, voltages and
    # currents in effort; the rest in position (interface/topics.py's docstring).
    units = {(m, n): u for m, k in topics.MODULES.items() for n, u in k.OUTPUTS}
    fields = {(m, s): f for m, table in topics.TOPICS.items()
              for entries in table.values() for s, f in entries}
    assert fields[('drive', 'speed')] == fields[('load', 'slide_speed')] == 'velocity'
    assert fields[('drive', 'motor_torque')] == fields[('drive', 'current')] == 'effort'
    assert fields[('controller', 'command')] == fields[('load', 'slide_force')] == 'effort'
    assert fields[('drive', 'acceleration')] == fields[('drive', 'preamp_t2')] == 'position'
    assert {f for (m, s), f in fields.items() if units[(m, s)] in ('rad/s', 'm/s')} == \
        {'velocity'}


def test_the_parameter_sections_are_the_system_tables():
    optional = system.OPTIONAL_NODES   # the cut's
    assert tuple(SECTIONS) == ('run', *NAMES, *optional)
    for spec in system.MODULES + system.OPTIONAL:
        assert SECTIONS[spec.name] == spec.parameters
    assert set(COMPONENT_SECTION.values()) == set(NAMES + optional)
    assert set(OTHER_NODES) == set(system.EXECUTABLES) - set(NAMES) - set(optional)


def test_the_runners_nodes_are_the_system_tables():
    assert runner.NODES == system.NODES == (*NAMES, 'lockstep_clock', 'recorder')
    assert runner.PARTICIPANTS == list(NAMES)
    assert set(runner.node_parameter_table()) == {*system.NODES, *system.OPTIONAL_NODES}
    # A run starts an optional module's node only when its machine has the module.
    assert system.OPTIONAL_NODES == tuple(spec.name for spec in system.OPTIONAL)
    assert runner.run_nodes() == system.NODES
    assert runner.run_nodes(system.OPTIONAL_NODES) == (
        *NAMES, *system.OPTIONAL_NODES, 'lockstep_clock', 'recorder')


def test_the_launch_file_starts_the_system_tables_nodes(launch_file):  # noqa: F811
    actions = launch_file['generate_launch_description']()
    assert tuple(a.kwargs['executable'] for a in actions if 'executable' in a.kwargs) == \
        runner.run_nodes(system.OPTIONAL_NODES)


def test_the_installed_executables_are_the_system_tables():
    # setup.py installs scripts/* (and setup.cfg puts them in lib/axis_drive_ros).
    with open('setup.py', encoding='utf-8') as f:
        assert "scripts=sorted(glob('scripts/*'))" in f.read()
    assert sorted(os.listdir('scripts')) == sorted(system.EXECUTABLES)
    with open('scripts/drive', encoding='utf-8') as f:
        template = f.read()
    for name in system.EXECUTABLES:   # each one the same script, named by its file
        with open(os.path.join('scripts', name), encoding='utf-8') as f:
            assert f.read() == template, name


def test_the_entry_point_runs_exactly_the_system_tables_executables():
    from axis_drive_ros.nodes import entry
    assert entry.executables() == system.EXECUTABLES


def test_the_clock_waits_for_the_system_tables_participants_and_observers():
    from axis_drive_ros.nodes.declarations import CLOCK_PARAMETERS
    defaults = {p.name: p.default for p in CLOCK_PARAMETERS}
    assert defaults['participants'] == list(system.PARTICIPANTS) == list(NAMES)
    assert defaults['observers'] == list(system.OBSERVERS)


@pytest.fixture
def bench_lockstep(monkeypatch):
    monkeypatch.syspath_prepend('bench')
    monkeypatch.delitem(sys.modules, 'lockstep', raising=False)
    import lockstep
    return lockstep


def test_the_benchmarks_roles_are_the_system_tables(bench_lockstep):
    roles = bench_lockstep.ROLES
    assert tuple(roles) == NAMES
    feeds = {dst.split('.')[0]: set() for _, dst in system.WIRING}
    for src, dst in system.WIRING:
        module, signal = src.split('.')
        if module not in system.SPECS:
            continue   # an optional module (the cut's profile): no node, no lockstep topic
        feeds[dst.split('.')[0]].add(next(t for t, s in system.SPECS[module].topics.items()
                                          if signal in s))
    for spec in system.MODULES:
        published, waits_for = roles[spec.name]
        assert set(published) == set(spec.topics) and published[-1] == spec.done_topic
        assert set(waits_for) == feeds[spec.name], spec.name


def test_ports_are_declared_by_the_modules_only():
    # A component's inputs and outputs are its methods' arguments and results; a separate
    # declaration of them would be read by nothing and drift (it did: the ballscrew's and
    # the coupling's left out the acceleration their methods take).
    import axis_drive_ros.model as model
    from axis_drive_ros.model.modules import Module
    for info in pkgutil.iter_modules(model.__path__):
        source = importlib.import_module(f'axis_drive_ros.model.{info.name}')
        for name, klass in inspect.getmembers(source, inspect.isclass):
            if klass.__module__ == source.__name__ and not issubclass(klass, Module):
                assert not {'INPUTS', 'OUTPUTS', 'STATES'} & set(vars(klass)), name


def test_a_check_declared_in_the_table_refuses_a_machine(monkeypatch):
    """Conditions across components (the compliance's mode limit) are the table's checks:
    machine.py runs whatever a module declares, it names no component."""
    import dataclasses

    from axis_drive_ros.model import machine as machine_module
    from axis_drive_ros.model.params import ParameterError

    def refuse(machine):
        raise ParameterError('load.slide.mass', machine['load.slide'].mass, 'refused')
    load = dataclasses.replace(system.SPECS['load'], checks=(refuse,))
    monkeypatch.setattr(machine_module, 'MODULES', tuple(
        load if spec.name == 'load' else spec for spec in system.MODULES))
    with pytest.raises(ParameterError, match='load.slide.mass'):
        Machine.default()


def test_only_its_file_its_modules_and_the_table_name_the_compliant_transmission():
    """Adding a component touches its own file, its module and the table: nothing else in
    the package names the compliance or its ports (the independent verification truths,
    the linear model and the stiff-solver reference, keep their own model of it)."""
    import re
    root = os.path.dirname(os.path.dirname(os.path.abspath(system.__file__)))
    allowed = {os.path.join('model', f) for f in ('compliance.py', 'modules.py', 'system.py')}
    allowed |= {os.path.join('analysis', f) for f in ('linear.py', 'reference.py')}
    naming = re.compile(r'\b(compliance|second_[a-z_]+)\b')
    found = []
    for folder, _, files in os.walk(root):
        for name in files:
            path = os.path.join(folder, name)
            if name.endswith('.py') and os.path.relpath(path, root) not in allowed:
                with open(path, encoding='utf-8') as f:
                    found += [f'{os.path.relpath(path, root)}: {m.group(0)}'
                              for m in naming.finditer(f.read())]
    assert not found
