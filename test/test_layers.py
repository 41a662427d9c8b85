# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The import contract: layers run one way (docs/architecture.md), read from the source.

model <- interface <- bag <- nodes <- runner <- cli, and analysis beside nodes on model,
interface and bag only.  Every import counts, also one inside a function: a lower layer
never reaches up.  model imports only numpy, the stdlib and itself (and PyYAML for its
parameters files, in two named modules); nothing below nodes
imports ROS (rclpy, the message packages), so the pure run, the bag and the analysis work
without ROS installed (test_without_ros.py runs them so).
"""

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'axis_drive_ros'
LAYERS = {
    'model': ('model',),
    'interface': ('interface',),
    'bag': ('bag',),
    'analysis': ('analysis',),
    'nodes': ('nodes',),
    'runner': ('runner', 'shm'),
    'cli': ('cli', 'commands', 'console'),
    'support': ('', 'output'),   # the package's __version__; output directories (stdlib)
}
"""Layer -> the top-level names in axis_drive_ros/ that make it up ('' the package itself)."""
MAY_IMPORT = {
    'model': {'model'},
    'interface': {'model'},
    'bag': {'model', 'interface', 'support'},
    'analysis': {'model', 'interface', 'bag', 'support'},
    'nodes': {'model', 'interface', 'bag', 'support'},
    'runner': {'model', 'interface', 'bag', 'nodes', 'support'},
    'cli': {'model', 'interface', 'bag', 'analysis', 'nodes', 'runner', 'support'},
    'support': set(),
}
"""Layer -> the other layers it may import."""
THIRD_PARTY = {'model': {'numpy'}, 'interface': set(), 'support': set()}
"""Layer -> the only third-party modules it may import (other layers: any, ROS aside)."""
THIRD_PARTY_EXCEPTIONS = {'axis_drive_ros.model.yamlfile': {'yaml'},
                          'axis_drive_ros.model.machine': {'yaml'}}
"""The parameters files' format, read and written by the machine (Machine.load, to_yaml,
--set values): PyYAML in these two modules of model/ and nowhere else in it."""
ROS_FREE = {'model', 'interface', 'bag', 'analysis', 'support'}
ROS_FREE_NODES = ('axis_drive_ros.nodes', 'axis_drive_ros.nodes.names',
                  'axis_drive_ros.nodes.declarations', 'axis_drive_ros.nodes.entry')
"""The modules of nodes/ a pure run reads (the namespace rules, the nodes' own parameters,
whether ROS is installed)."""


def is_ros(module: str) -> bool:
    """A module of the ROS wheels: rclpy, rcl*, rosidl*, ament*, launch*, *_msgs, ..."""
    top = module.split('.')[0]
    return (top.startswith(('rcl', 'rosidl', 'rmw', 'ament', 'launch', 'rpyutils'))
            or top.endswith(('_msgs', '_interfaces')))


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob('*.py'))}


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """Every module ``path`` imports, anywhere in it, resolved to absolute names."""
    name = module_name(path)
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.rsplit('.', node.level - 1)[0] if node.level > 1 else package
                base = f'{anchor}.{base}' if base else anchor
            for alias in node.names:   # ``from . import shm`` imports a module
                sub = f'{base}.{alias.name}'
                found.add(sub if sub in known else base)
    return found


def layer_of(module: str) -> str | None:
    """The layer of a module of the package; None for any other module."""
    parts = module.split('.')
    if parts[0] != 'axis_drive_ros':
        return None
    top = parts[1] if len(parts) > 1 else ''
    return next((layer for layer, tops in LAYERS.items() if top in tops), 'unassigned')


def import_graph():
    """(importing module, imported module) for every import of the package's modules."""
    known = modules()
    return [(m, imported) for m, path in known.items() for imported in imports(path, known)]


def layer_cycles(edges) -> list[list[str]]:
    """Every cycle among the layers (one per strongly connected set of two or more)."""
    graph: dict[str, set[str]] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):   # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in list(graph):
        if v not in index:
            visit(v)
    return cycles


def test_every_module_is_in_a_layer():
    assert 'axis_drive_ros.model.scheduler' in modules()
    unassigned = sorted(m for m in modules() if layer_of(m) == 'unassigned')
    assert not unassigned, f'not in any layer of LAYERS: {unassigned}'


def test_no_cycle_between_layers():
    edges = {(layer_of(a), layer_of(b)) for a, b in import_graph()
             if layer_of(b) is not None and layer_of(a) != layer_of(b)}
    cycles = layer_cycles(edges)
    assert not cycles, 'layers importing each other: ' + '; '.join(map(' <-> '.join, cycles))


def test_no_import_cycle_between_modules():
    edges = [(a, b) for a, b in import_graph() if layer_of(b) is not None and a != b]
    cycles = layer_cycles(edges)
    assert not cycles, 'modules importing each other: ' + '; '.join(map(' <-> '.join, cycles))


def test_each_layer_imports_only_the_layers_below_it():
    wrong = sorted(f'{a} imports {b}' for a, b in import_graph()
                   if layer_of(b) not in (None, layer_of(a))
                   and layer_of(b) not in MAY_IMPORT[layer_of(a)])
    assert not wrong, 'imports up or across the layers:\n' + '\n'.join(wrong)


def test_the_lower_layers_import_no_ros_and_only_their_third_party_modules():
    wrong = []
    for a, b in import_graph():
        layer = layer_of(a)
        if layer_of(b) is not None or b == '__future__' or b.split('.')[0] in STDLIB:
            continue
        allowed = THIRD_PARTY.get(layer, set()) | THIRD_PARTY_EXCEPTIONS.get(a, set())
        if layer in ROS_FREE and is_ros(b) or (
                layer in THIRD_PARTY and b.split('.')[0] not in allowed):
            wrong.append(f'{a} imports {b}')
    assert not wrong, 'imports the layer may not make:\n' + '\n'.join(sorted(wrong))


STDLIB = sys.stdlib_module_names


def test_what_a_pure_run_reads_of_nodes_needs_no_ros():
    graph: dict[str, set[str]] = {}
    for a, b in import_graph():
        graph.setdefault(a, set()).add(b)
    seen, todo = set(), list(ROS_FREE_NODES)
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo += [b for b in graph.get(module, ()) if layer_of(b) is not None]
    wrong = sorted(f'{a} imports {b}' for a in seen for b in graph.get(a, ()) if is_ros(b))
    assert 'axis_drive_ros.bag.writer' in seen and not wrong, wrong


@pytest.mark.parametrize('where, source, problem', [
    ('bag', 'from ..nodes.lockstep import LOCKSTEP_QOS\n', 'bag.x imports axis_drive_ros.nodes'),
    ('bag', 'def f():\n    from .. import cli\n', 'bag.x imports axis_drive_ros.cli'),
    ('bag', 'import rclpy\n', 'bag.x imports rclpy'),
    ('analysis', 'from .. import runner\n', 'analysis.x imports axis_drive_ros.runner'),
    ('interface', 'from ..bag import writer\n', 'interface.x imports axis_drive_ros.bag'),
    ('interface', 'import numpy\n', 'interface.x imports numpy'),
    ('model', 'from ..interface import topics\n', 'model.x imports axis_drive_ros.interface'),
    ('model', 'import scipy.linalg\n', 'model.x imports scipy.linalg'),
    ('model', 'import yaml\n', 'model.x imports yaml'),
])
def test_the_contract_catches_an_upward_or_foreign_import(tmp_path, monkeypatch, where, source,
                                                          problem):
    # The checks above, on a copy of the package with one bad module added.
    import shutil
    copy = tmp_path / 'axis_drive_ros'
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns('__pycache__'))
    (copy / where / 'x.py').write_text(source)
    monkeypatch.setattr(sys.modules[__name__], 'PACKAGE', copy)
    with pytest.raises(AssertionError, match='axis_drive_ros.' + problem.replace('.', r'\.')):
        test_each_layer_imports_only_the_layers_below_it()
        test_the_lower_layers_import_no_ros_and_only_their_third_party_modules()
