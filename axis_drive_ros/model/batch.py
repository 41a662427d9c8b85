# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Batch scheduler: N parameter sets of one machine advanced together.

The sets' modules are built by the model's own code (``Machine.build_modules``) once,
from the sets' parameters stacked (:func:`build_stacked`; where a constructor does not
take arrays, each set's, then stacked): each value that differs between the sets is an
array over the sets (shape ``(N,)``), one that does not the scalar it is.  The stacked
modules run the
modules' own ``output`` and ``update`` code on those arrays, and the components' methods
run as their *array forms*: the same source, compiled again with ``a if c else b`` as
``np.where(c, a, b)``, chained comparisons and ``and`` elementwise, an early ``return``
folded into the last one, and ``math`` and ``abs`` as numpy's (:func:`array_function`).
The physics is written once, in the components and modules.

The drive's step is the one piece with data-dependent control flow (one exact step while
the amplifier is linear, else sub-steps halved at each saturation mode change):
:class:`BatchDrive` runs it per row with masks, each row's discretisations computed by
``DriveModule.linear_system`` (once per distinct drive and mode met, for all of them at
once: :func:`rows_linear_system` runs that code with the rows' axis last, each row's
matrices the bits of its own call; discretised by ``linalg.zoh_stack``, the same bits as
``zoh``) and
advanced by ``DriveModule._advance``; rows in sub-steps are grouped by (mode, piece
length), a loop over the few groups present, never over rows.

Agreement with :func:`~.scheduler.simulate` of each set alone: every elementwise
operation is the scalar code's, in its order, so on the ``numpy`` engine (below) a row is
the single run bit for bit except where numpy's transcendental functions differ from the
C library's: ``np.exp``,
``np.tanh`` and ``**`` with a fractional exponent use the CPU's SIMD routines (AVX-512
here), which round some arguments to the neighbouring double (1 ulp).  The friction,
drag and bearing torques carry that ulp; the rows agree with the single runs to ~1e-15
relative (test/model/test_batch.py asserts 1e-12).

Two engines run that step: ``compiled`` (the default) traces the step once and runs it
as one compiled loop over the rows (:class:`CompiledStep`, :mod:`.kernel`: the same
operations in the same order, on the C library's functions: a row is its single run bit
for bit), the sub-steps of the rows that leave the linear range still by
:class:`BatchDrive`; ``numpy`` runs the stacked modules' code itself, a numpy call per
operation over all rows (and is what ``compiled`` falls back to without a C compiler).

Not batched (:class:`BatchError`): a compliant transmission, a cutting force, parameter
changes during the run, sets whose structure differs (a boolean or a choice, the run's
timing): :func:`structure_key` groups sets that can share a batch.
"""

from __future__ import annotations

import ast
import functools
import inspect
import math
import operator
import os
import pickle
import signal
import textwrap
import time
import types
from dataclasses import dataclass

import numpy as np

from . import kernel
from .linalg import zoh_stack
from .machine import Machine
from .modules import ControllerModule, DriveModule, Module
from .params import Params
from .scheduler import Trace, gather, resolve_wiring
from .system import SPECS


class BatchError(ValueError):
    """Sets the batch scheduler cannot run together (one line)."""


# Array forms of the components' code ---------------------------------------------------
class _ArrayForm(ast.NodeTransformer):
    """Rewrite scalar branching as elementwise selection (see the module docstring)."""

    def __init__(self):
        self.names = 0

    def visit_IfExp(self, node):
        self.generic_visit(node)
        return ast.Call(ast.Name('_where', ast.Load()), [node.test, node.body, node.orelse], [])

    def visit_BinOp(self, node):
        self.generic_visit(node)
        if isinstance(node.op, ast.Pow):   # math.pow: the power C's pow() gives ``**``
            return ast.Call(ast.Attribute(ast.Name('math', ast.Load()), 'pow', ast.Load()),
                            [node.left, node.right], [])
        return node

    def visit_BoolOp(self, node):
        self.generic_visit(node)
        name = '_and' if isinstance(node.op, ast.And) else '_or'
        out = node.values[0]
        for value in node.values[1:]:
            out = ast.Call(ast.Name(name, ast.Load()), [out, value], [])
        return out

    def visit_Compare(self, node):
        self.generic_visit(node)
        if len(node.ops) == 1:
            return node
        # a < b < c: each middle operand evaluated once, as Python does.
        operands, parts = [node.left], []
        for op, right in zip(node.ops, node.comparators):
            if right is not node.comparators[-1]:
                self.names += 1
                name = f'_middle{self.names}'
                right = ast.NamedExpr(ast.Name(name, ast.Store()), right)
                parts.append(ast.Compare(operands[-1], [op], [right]))
                operands.append(ast.Name(name, ast.Load()))
            else:
                parts.append(ast.Compare(operands[-1], [op], [right]))
        return self.visit_BoolOp(ast.BoolOp(ast.And(), parts))

    def visit_FunctionDef(self, node):
        node.decorator_list = []
        node.body = self._fold_returns(node.body)
        self.generic_visit(node)
        return node

    @staticmethod
    def _fold_returns(body):
        """``if c: return a`` ... ``return b`` -> ... ``return a if c else b``."""
        for n, stmt in enumerate(body):
            if (isinstance(stmt, ast.If) and not stmt.orelse and len(stmt.body) == 1
                    and isinstance(stmt.body[0], ast.Return)
                    and isinstance(body[-1], ast.Return) and n < len(body) - 1):
                rest = _ArrayForm._fold_returns(body[n + 1:])
                last = rest[-1]
                rest[-1] = ast.Return(ast.IfExp(stmt.test, stmt.body[0].value, last.value))
                return body[:n] + rest
        return body


def _array_names(xp) -> dict:
    """The names an array form is compiled with, for the array module ``xp``."""
    def where(condition, if_true, if_false):
        """``xp.where`` for numbers and tuples of them; one truth value picks a branch."""
        if isinstance(condition, (bool, np.bool_)):
            return if_true if condition else if_false
        if isinstance(if_true, tuple):
            return tuple(map(functools.partial(where, condition), if_true, if_false))
        return xp.where(condition, if_true, if_false)
    functions = types.SimpleNamespace(
        **{name: getattr(math, name) for name in ('pi', 'e', 'inf', 'nan', 'tau')},
        exp=xp.exp, tanh=xp.tanh, pow=xp.power, floor=xp.floor, sqrt=xp.sqrt, log=xp.log,
        sin=xp.sin, cos=xp.cos, isfinite=xp.isfinite)
    return {'math': functions, 'abs': xp.abs, 'float': lambda x: x * 1.0, '_where': where,
            '_and': xp.logical_and, '_or': xp.logical_or}


BACKENDS = {'numpy': lambda: np}
"""Array modules an array form can be compiled for (bench/batch.py adds ``jax.numpy``)."""


@functools.cache
def backend_names(backend: str) -> dict:
    return _array_names(BACKENDS[backend]())


def _ours(obj) -> bool:
    return getattr(obj, '__module__', '').startswith(__package__ + '.')


@functools.cache
def array_function(func, backend: str = 'numpy'):
    """``func`` compiled again from its own source, elementwise on ``BACKENDS[backend]``."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    tree = ast.fix_missing_locations(_ArrayForm().visit(tree))
    names = dict(func.__globals__)
    for n in func.__code__.co_names:   # the model's functions it calls: their array forms
        f = names.get(n)
        if isinstance(f, types.FunctionType) and _ours(f) and f is not func:
            names[n] = array_function(f, backend)
    names.update(backend_names(backend))
    exec(compile(tree, inspect.getsourcefile(func), 'exec'), names)  # noqa: S102 - our source
    return names[func.__name__]


@functools.cache
def array_class(cls, backend: str = 'numpy'):
    """A subclass of component class ``cls`` whose methods are their array forms."""
    methods = {}
    for base in reversed(cls.__mro__):
        if not _ours(base):
            continue
        for name, value in vars(base).items():
            if isinstance(value, types.FunctionType) and name != '__init__':
                methods[name] = array_function(value, backend)
            elif isinstance(value, staticmethod):
                methods[name] = staticmethod(array_function(value.__func__, backend))
    return type(cls.__name__, (cls,), {**methods, 'SCALAR_CLASS': cls})


# A system's assembly for many rows at once ---------------------------------------------
class _RowsLast:
    """The numpy calls a system's assembly makes, each array with the rows' axis last.

    ``zeros(shape)`` is ``(*shape, size)``, ``array(nested)`` stacks each entry over the
    rows, ``outer`` is the rows' outer products: every element is made by the same
    operation as in the scalar call, so each row's matrices are that row's bits.
    """

    def __init__(self, size: int):
        self.size = size

    def zeros(self, shape):
        return np.zeros((*np.atleast_1d(shape), self.size))

    def array(self, nested):
        if isinstance(nested, (list, tuple)):
            return np.stack([self.array(entry) for entry in nested])
        return np.broadcast_to(np.asarray(nested, dtype=float), (self.size,))

    def outer(self, x, y):
        size = self.size
        return x.reshape(-1, size)[:, None, :] * y.reshape(-1, size)[None, :, :]


@functools.cache
def _rows_last_class(cls, size: int):
    """``cls`` with its (and its bases') methods running on :class:`_RowsLast` as ``np``."""
    cls = getattr(cls, 'SCALAR_CLASS', cls)
    xp = _RowsLast(size)
    methods = {}
    for base in reversed(cls.__mro__):
        if not _ours(base):
            continue
        for name, value in vars(base).items():
            func = value.__func__ if isinstance(value, staticmethod) else value
            if isinstance(func, types.FunctionType) and name != '__init__':
                rebound = types.FunctionType(func.__code__, {**func.__globals__, 'np': xp},
                                             func.__name__, func.__defaults__, func.__closure__)
                methods[name] = staticmethod(rebound) if func is not value else rebound
    return type(cls.__name__, (cls,), methods)


def _rows_last(obj, size: int, memo: dict):
    """``obj`` (a stacked object) and the components it holds on :class:`_RowsLast`."""
    if not _ours(type(obj)) or not hasattr(obj, '__dict__') or isinstance(obj, Params):
        return obj
    if id(obj) not in memo:
        out = memo[id(obj)] = object.__new__(_rows_last_class(type(obj), size))
        out.__dict__.update({n: _rows_last(v, size, memo) for n, v in vars(obj).items()})
    return memo[id(obj)]


def rows_linear_system(drive: DriveModule, inertia: np.ndarray, mode):
    """``DriveModule.linear_system`` of every row of a stacked ``drive`` at once.

    ``inertia``: each row's load inertia.  Returns ``(a, b)`` stacked ``(rows, 5, n)``:
    the very code of ``linear_system`` and the components' ``state_space`` on
    :class:`_RowsLast`, each row's matrices the bits of its own call.
    """
    size = len(inertia)
    a, b = _rows_last(drive, size, {}).linear_system(np.asarray(inertia, dtype=float), mode)
    return np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0)


# Stacking: many rows' objects as one ----------------------------------------------------
def stack(objects: list, memo: dict | None = None):
    """One object whose every attribute holds the rows' values (an array where they differ).

    Components become their :func:`array_class`; modules and parameters keep their
    class.  Booleans, strings and other structure must agree across the rows.
    """
    memo = {} if memo is None else memo
    first = objects[0]
    if isinstance(first, (bool, str, type(None))) or not isinstance(first, (
            int, float, tuple, list, dict, types.MethodType)) and not _ours(type(first)):
        if not callable(first) and objects.count(first) != len(objects):
            raise BatchError(f'the sets differ in structure ({first!r} and others): '
                             'batch them separately')
        return first
    if isinstance(first, (int, float)):
        if objects.count(first) == len(objects) and set(map(type, objects)) == {type(first)}:
            return first
        return np.array(objects, dtype=float)
    if isinstance(first, (tuple, list)):
        if any(len(o) != len(first) for o in objects):
            raise BatchError('the sets differ in structure: batch them separately')
        return type(first)(stack(list(column), memo) for column in zip(*objects))
    if isinstance(first, dict):
        return {}
    if isinstance(first, types.MethodType):
        return getattr(stack([o.__self__ for o in objects], memo), first.__func__.__name__)
    if len(objects) > 1 and len(set(map(id, objects))) == 1:
        objects = [first]   # one object for every row (built once): its values for all
    key = tuple(map(id, objects))
    if key in memo:
        return memo[key]
    cls = type(first)
    if isinstance(first, (Module, Params)) or not hasattr(first, '__dict__'):
        stacked = object.__new__(cls)
    else:
        stacked = object.__new__(array_class(cls))
    memo[key] = stacked
    attributes = [vars(o) for o in objects]
    for name in attributes[0]:
        stacked.__dict__[name] = stack(list(map(operator.itemgetter(name), attributes)), memo)
    return stacked


def restrict(stacked, rows: np.ndarray, size: int, memo: dict | None = None):
    """``stacked`` for the rows ``rows`` only: every per-row array (length ``size``) indexed."""
    return map_arrays(stacked, lambda a: a[rows] if a.shape == (size,) else a, memo)


def map_arrays(stacked, function, memo: dict | None = None):
    """``stacked`` with each of its arrays (attributes, tuples, bound methods) ``function``'s."""
    memo = {} if memo is None else memo
    if isinstance(stacked, np.ndarray):
        return function(stacked)
    if isinstance(stacked, (tuple, list)):
        return type(stacked)(map_arrays(v, function, memo) for v in stacked)
    if isinstance(stacked, types.MethodType):
        return getattr(map_arrays(stacked.__self__, function, memo), stacked.__func__.__name__)
    if not _ours(type(stacked)) or not hasattr(stacked, '__dict__'):
        return stacked
    if id(stacked) not in memo:
        out = memo[id(stacked)] = object.__new__(type(stacked))
        out.__dict__.update({n: map_arrays(v, function, memo) for n, v in vars(stacked).items()})
    return memo[id(stacked)]


def structure_key(machine) -> tuple:
    """What sets must share to run in one batch: the run's timing, every non-number."""
    return (machine.run, tuple(
        (section, comp, name, value) for section, comps in machine.values.items()
        if section != 'run' for comp, params in comps.items()
        for name, value in vars(params).items()
        if isinstance(value, (bool, str)) or value is None))


OPTIONAL_WHY = {'cutting_force': 'a cutting force profile', 'interpolator': 'a part program'}
"""What puts each optional module in a run, for the refusal."""


def refusal(machine, modules=None) -> str:
    """Why the batch scheduler cannot run ``machine`` ('' if it can).

    It runs the paper's rigid axis: a module beyond it (``Module.beyond_the_paper``) or
    an optional module (the cut) is refused.  ``modules``: the machine's, if built.
    """
    if machine.optional_modules():
        name = machine.optional_modules()[0]
        return f'the module {name} ({OPTIONAL_WHY[name]})'
    for module in modules or machine.build_modules():
        beyond = module.beyond_the_paper()
        if beyond:
            return beyond
    return ''


# The drive's step, per row -------------------------------------------------------------
class BatchDrive:
    """:meth:`DriveModule.update` for the rigid load on every row at once.

    Parameters
    ----------
    stacked : DriveModule
        The rows' drives, stacked.
    keys : sequence
        Each row's drive as what its discretisations depend on (its components'
        parameters and its load inertia): rows of one key share them.
    inertia : sequence of float
        Each row's reflected load inertia (the load's constant ``reflected_inertia``).
    """

    def __init__(self, stacked: DriveModule, keys, inertia):
        self.stacked = stacked
        self.inertia = np.array(inertia, dtype=float)
        self.size = len(self.inertia)
        self.dt, self.substeps = stacked.dt, stacked.substeps
        self.linear = array_function(DriveModule._linear)
        self.mode = array_function(DriveModule.mode)
        distinct: dict = {}   # rows of the same drive and load inertia share their systems
        self.kind = np.array([distinct.setdefault(key, len(distinct)) for key in keys])
        self.first_of_kind = np.unique(self.kind, return_index=True)[1]
        self.tables: dict = {}
        self.one_piece_system = self.systems(np.arange(self.size), (0, 0), self.dt)

    def systems(self, rows: np.ndarray, mode, h: float):
        """``DriveModule._discrete`` of every row in ``rows`` for ``mode`` and ``h``, stacked."""
        table, done = self.tables.setdefault((mode, h), (np.empty((self.size, 46)),
                                                         np.zeros(self.size, bool)))
        kinds = np.unique(self.kind[rows[~done[rows]]])
        if kinds.size:
            # Once per distinct drive and mode: DriveModule._discrete's, for all at once.
            first = self.first_of_kind[kinds]
            a, b = rows_linear_system(restrict(self.stacked, first, self.size),
                                      self.inertia[first], mode)
            phi, gamma = zoh_stack(a, b, h)
            values = np.concatenate([np.concatenate([phi, gamma], axis=2).reshape(
                len(first), -1), gamma[:, :, 1], gamma[:, 3:4, 1]], axis=1)
            members = np.flatnonzero(np.isin(self.kind, kinds))
            table[members] = values[np.searchsorted(kinds, self.kind[members])]
            done[members] = True
        columns = np.ascontiguousarray(table[rows].T)
        return tuple(tuple(columns[8 * j:8 * j + 8]) for j in range(5)), list(columns[40:45]), \
            columns[45]

    def one_piece(self, x, u):
        """The step in one piece of every row (``DriveModule._update_rigid``'s first part).

        Returns ``(state, whole, command, t_const, slope)``: ``whole`` is true for the
        rows whose step stays linear, the others take the sub-steps (:meth:`finish`).
        """
        command, torque, slope, w_ref, load_inertia = u[:5]
        slope = np.where(slope < 0.0, 0.0, slope)
        t_const = torque - slope * w_ref
        z = x[:5]
        z1, w1 = DriveModule._advance(z, command, t_const, slope, self.one_piece_system)
        whole = self.linear(self.stacked, *z[:3]) & self.linear(self.stacked, *z1[:3])
        return (*z1, t_const + slope * w1, load_inertia), whole, command, t_const, slope

    def update(self, k, x, u):
        size = self.size
        u = tuple(_full(v, size) for v in u[:5])
        z = tuple(_full(v, size) for v in x[:5])
        state, whole, command, t_const, slope = self.one_piece(z, u)
        if not whole.all():
            return self.finish(z, state, whole, command, t_const, slope)
        return state

    def finish(self, z, state, whole, command, t_const, slope):
        """``state`` with the sub-stepped step of the rows not ``whole``, from ``z``."""
        if not whole.all():
            rows = np.flatnonzero(~whole)
            z_sub, w_sub = self._substeps(rows, [c[rows] for c in z], command[rows],
                                          t_const[rows], slope[rows])
            state = [np.array(c, dtype=float) for c in state]
            for c, part in zip(state, z_sub):
                c[rows] = part
            state[5][rows] = t_const[rows] + slope[rows] * w_sub
        return tuple(state)

    def _substeps(self, rows, z, command, t_const, slope):
        """The sub-stepped step of the rows ``rows`` (DriveModule._substep, iterated).

        The recursion's pieces in its order: each row's position in the step counts
        pieces of the finest length ``h / 2**MAX_HALVINGS``; a piece whose end is in
        another mode than its start is halved, an accepted one moves the row on to the
        next piece the recursion takes, of the depth its position's alignment gives.
        """
        deepest = DriveModule.MAX_HALVINGS
        h = self.dt / self.substeps
        lengths = [h]
        for _ in range(deepest):
            lengths.append(lengths[-1] / 2)
        drive = restrict(self.stacked, rows, self.size)
        count = len(rows)
        end = self.substeps << deepest
        position = np.zeros(count, np.int64)
        depth = np.zeros(count, np.int64)
        w1 = np.zeros(count)
        z = [np.array(c, dtype=float) for c in z]
        while True:
            active = position < end
            if not active.any():
                return z, w1
            start = self.mode(drive, z[0], z[1], z[2])
            code = (start[0] + 1) * 3 + start[1] + 1
            group = np.where(active, code * (deepest + 1) + depth, -1)
            z_end = [c.copy() for c in z]
            w_end = w1.copy()
            for key in np.unique(group[active]):
                sel = np.flatnonzero(group == key)
                mode = (int(start[0][sel[0]]), int(start[1][sel[0]]))
                piece, w_piece = DriveModule._advance(
                    [c[sel] for c in z], command[sel], t_const[sel], slope[sel],
                    self.systems(rows[sel], mode, lengths[key % (deepest + 1)]))
                for c, part in zip(z_end, piece):
                    c[sel] = part
                w_end[sel] = w_piece
            stop = self.mode(drive, z_end[0], z_end[1], z_end[2])
            same = (stop[0] == start[0]) & (stop[1] == start[1])
            accept = active & ((depth >= deepest) | same)
            for c, c_end in zip(z, z_end):
                c[accept] = c_end[accept]
            w1[accept] = w_end[accept]
            position[accept] += 1 << (deepest - depth[accept])
            lowest = position & -position
            depth = np.where(accept, deepest - np.minimum(
                np.log2(np.maximum(lowest, 1)).astype(np.int64), deepest),
                np.where(active, depth + 1, depth))


def _full(value, size: int) -> np.ndarray:
    """``value`` (a row array or one number for all rows) as an array over the rows."""
    return value if isinstance(value, np.ndarray) and value.shape == (size,) else \
        np.full(size, value, dtype=float)


# The batch's controller: each row's own demand --------------------------------------------
class _BatchDemand:
    """Each row's demand at step ``k``, from the distinct demands' own tables."""

    def __init__(self, machines):
        distinct: dict = {}
        self.which = np.array([distinct.setdefault(m['controller.demand'], len(distinct))
                               for m in machines])
        self.sources = [machines[list(self.which).index(i)].build('controller')
                        for i in range(len(distinct))]
        self.chunk, self.table = -1, None

    def distinct(self, first: int, stop: int) -> np.ndarray:
        """The distinct demands of steps ``first .. stop - 1``: ``[k - first, q, demand]``."""
        return np.ascontiguousarray(np.array(
            [[c.demand_at(k) for k in range(first, stop)] for c in self.sources],
            dtype=float).transpose(1, 2, 0))

    def rows_at(self, k: int):
        chunk, i = divmod(k, ControllerModule.CHUNK)
        if chunk != self.chunk:
            steps = range(chunk * ControllerModule.CHUNK, (chunk + 1) * ControllerModule.CHUNK)
            tables = np.array([[c.demand_at(s) for s in steps] for c in self.sources])
            if len(self.sources) == 1:
                self.table = tables[0].tolist()
            else:
                self.table = [tuple(row) for row in np.moveaxis(tables[self.which], 0, -1)]
            self.chunk = chunk
        return self.table[i]


class _BatchController(ControllerModule):
    def demand_at(self, k):
        return self._batch_demand.rows_at(k)


# The compiled step ---------------------------------------------------------------------
class _TracedDemand:
    """The demand of the step being traced: three inputs of the trace."""

    def __init__(self, demand):
        self.demand = demand

    def rows_at(self, k):
        return self.demand


class CompiledStep:
    """One step of a :class:`BatchScheduler`'s rows, traced and compiled (:mod:`.kernel`).

    The step's program reads the live components of the modules' states (those that
    change from step to step: the others are traced as the numbers they keep) and the
    demand, and writes the next state, the recorded outputs and, for the drive's rows
    that leave the linear range, what :meth:`BatchDrive.finish` needs to sub-step them.
    """

    SIDE = 4
    """The drive's ``whole``, ``command``, ``t_const``, ``slope``: after the states."""

    def __init__(self, scheduler: BatchScheduler, wanted):
        self.scheduler, self.size = scheduler, scheduler.size
        with np.errstate(divide='ignore', invalid='ignore'):
            self.initial = [m.initial_state() for m in scheduler.modules]
        constant = [[False] * len(x) for x in self.initial]
        for _ in range(len(self.initial) + 2):
            trace = self._trace(constant, wanted)
            found = [[c or (not isinstance(n, kernel.Tracer) and _same(n, x0, self.size))
                      for c, n, x0 in zip(cs, nexts, x0s)]
                     for cs, nexts, x0s in zip(constant, trace[2], self.initial)]
            if found == constant:
                break
            constant = found
        else:
            raise kernel.TraceError('the constant state components do not settle')
        graph, slots, nexts, side, recorded = trace
        self._layout(graph, slots, nexts, side, recorded)

    def _trace(self, constant, wanted):
        sched = self.scheduler
        graph = kernel.Graph(self.size)
        slots, states = [], []
        for i, (cs, x0) in enumerate(zip(constant, self.initial)):
            x = []
            for j, (c, v) in enumerate(zip(cs, x0)):
                if c:
                    x.append(v)
                else:
                    x.append(graph.input())
                    slots.append((i, j, x[-1].index))
            states.append(tuple(x))
        demand = tuple(graph.input() for _ in range(3))
        controller = sched.modules[sched.names.index('controller')]
        own = controller._batch_demand
        controller._batch_demand = _TracedDemand(demand)
        try:
            ys = [m.output(0, x) for m, x in zip(sched.modules, states)]
            nexts, side = [], None
            for i, (m, x, src) in enumerate(zip(sched.modules, states, sched.plan)):
                u = gather(ys, src)
                if i == sched.drive_index:
                    state, *side = sched.drive.one_piece(x, u)
                    nexts.append(state)
                else:
                    nexts.append(m.update(0, x, u))
        finally:
            controller._batch_demand = own
        self.demand_slots = [d.index for d in demand]
        recorded = [ys[i][j] for i, j, _ in wanted]
        return graph, slots, nexts, side, recorded

    def _layout(self, graph, slots, nexts, side, recorded):
        """The live state components, the program's source, its arrays."""
        operand = graph.operand
        side = [operand(v) for v in side]
        recorded = [operand(v) for v in recorded]
        next_of = {index: operand(nexts[i][j]) for i, j, index in slots}
        live = kernel.live_ops(graph, [*side, *recorded])
        while True:   # a component is live if a live operation reads it: to a fixed point
            more = kernel.live_ops(graph, [next_of[s] for s in next_of if s in live])
            if more <= live:
                break
            live |= more
        self.slots = [(i, j, index) for i, j, index in slots if index in live]
        inputs = [index for _, _, index in self.slots]
        outputs = [next_of[index] for _, _, index in self.slots] + side
        self.text, self.numbers = kernel.source(graph, inputs, self.demand_slots, outputs,
                                                recorded, side[0])
        self.arrays = (np.array(graph.arrays, dtype=float) if graph.arrays
                       else np.zeros((1, self.size)))
        self.numbers = np.append(self.numbers, 0.0)   # never empty: a pointer to pass
        self.function = kernel.compiled(self.text)
        self.constant = {(i, j) for i, x in enumerate(self.initial) for j in range(len(x))}
        rows = {j: row for row, (i, j, _) in enumerate(self.slots)
                if i == self.scheduler.drive_index}
        if any(j not in rows for j in range(6)):
            raise kernel.TraceError('the drive\'s state is not all live')
        self.drive_rows = [rows[j] for j in range(6)]
        self.constant -= {(i, j) for i, j, _ in slots}

    def first_state(self) -> np.ndarray:
        """The live components of the initial state, one row each."""
        x = np.zeros((len(self.slots), self.size))
        for row, (i, j, _) in enumerate(self.slots):
            x[row] = self.initial[i][j]
        return x

    def states(self, x: np.ndarray) -> list[tuple]:
        """The modules' states as the numpy step keeps them (a dead component is nan)."""
        out = [[math.nan] * len(x0) for x0 in self.initial]
        for i, j in self.constant:
            out[i][j] = self.initial[i][j]
        for row, (i, j, _) in enumerate(self.slots):
            out[i][j] = x[row]
        return [tuple(s) for s in out]


def _same(value, initial, size: int) -> bool:
    """Whether a traced next value is the initial value, for every row."""
    try:
        return bool(np.array_equal(np.broadcast_to(value, (size,)),
                                   np.broadcast_to(initial, (size,))))
    except (TypeError, ValueError):
        return False


class _CorrectlyRounded(np.ndarray):
    """A parameter's values over the sets, refusing an operation numpy rounds otherwise.

    numpy's ``+ - * /``, ``sqrt``, comparisons and selection are correctly rounded, the
    bits of the scalar code's; its ``power``, ``exp``, ``log``, ``tanh``, ``sin`` ... are
    SIMD routines that round some arguments to the neighbouring double, not C's (a
    constructor's ``d ** 3``).  Those raise TypeError: that module is built per set.
    """

    EXACT = frozenset({np.add, np.subtract, np.multiply, np.true_divide, np.sqrt,
                       np.negative, np.positive, np.absolute, np.less, np.less_equal,
                       np.greater, np.greater_equal, np.equal, np.not_equal,
                       np.logical_and, np.logical_or, np.logical_not})
    FUNCTIONS = frozenset({np.where, np.broadcast_to, np.shape, np.ndim})

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if ufunc not in self.EXACT or method != '__call__' or kwargs:
            raise TypeError(f'{ufunc.__name__}.{method} on a parameter over the sets')
        return _guarded(ufunc(*map(_unguarded, inputs)))

    def __array_function__(self, func, types, args, kwargs):
        if func not in self.FUNCTIONS:
            raise TypeError(f'{func.__name__} on a parameter over the sets')
        return _guarded(func(*map(_unguarded, args), **kwargs))


def _guarded(value):
    return value.view(_CorrectlyRounded) if isinstance(value, np.ndarray) else value


def _unguarded(value):
    return value.view(np.ndarray) if isinstance(value, np.ndarray) else value


def build_stacked(machines, built=None) -> list | None:
    """The machines' modules built by the model, each once from the parameters stacked.

    Every component's parameters become one :class:`Params` whose differing values are
    arrays over the sets (:func:`stack`), and ``Machine.build`` builds each module from
    them: each derived value is the constructors' own operation on the rows' values, the
    bits of each set's own build, as long as it is correctly rounded
    (:class:`_CorrectlyRounded`).  A module whose constructors do not take arrays (a
    branch on a value that differs, a ``math`` call, a power) is each set's build
    (``built``'s if given), stacked.  None if a set is refused: then each set's modules
    are built.
    """
    first = machines[0]
    try:   # sets of other structures too: the per-set path names what differs
        values = {section: {comp: map_arrays(stack([m.values[section][comp]
                                                    for m in machines]), _guarded)
                            for comp in comps} for section, comps in first.values.items()}
        at_once, made = Machine(values), {}
    except ValueError:
        return None
    modules = []
    for index, name in enumerate(SPECS):
        try:
            with np.errstate(all='raise'):
                module = stack([map_arrays(at_once.build(name), _unguarded)])
        except (TypeError, ValueError, ArithmeticError):
            module = stack([own[index] for own in built] if built is not None else
                           [m.build(name, made) for m in machines])
        modules.append(module)
    if refusal(first, modules):
        return None   # each set's, to name the refusal
    return modules


# The scheduler -------------------------------------------------------------------------
@dataclass
class BatchTrace:
    """Outputs of consecutive steps of every row: ``outputs[module][name][row, i]``."""

    dt: float
    outputs: dict[str, dict[str, np.ndarray]]
    first_step: int = 0

    def __len__(self) -> int:
        return next(iter(next(iter(self.outputs.values())).values())).shape[1]

    def __getitem__(self, dotted: str) -> np.ndarray:
        module, name = dotted.split('.', 1)
        return self.outputs[module][name]

    @property
    def rows(self) -> int:
        return next(iter(next(iter(self.outputs.values())).values())).shape[0]

    def row(self, r: int) -> Trace:
        """Row ``r`` as the :class:`~.scheduler.Trace` its single run gives."""
        return Trace(self.dt, {m: {n: a[r] for n, a in names.items()}
                               for m, names in self.outputs.items()},
                     first_step=self.first_step)


class BatchScheduler:
    """The pure scheduler's schedule for N machines of one structure at once.

    Parameters
    ----------
    machines : sequence of Machine
        The sets, each a whole machine; they must share :func:`structure_key` and be
        rigid and without a cutting force (else :class:`BatchError`).
    built : sequence of tuple of Module, optional
        Each machine's ``build_modules()``, if built already: stacked where the
        machines' stacked parameters do not build (:func:`build_stacked`).
    """

    ENGINES = ('compiled', 'numpy')

    def __init__(self, machines, built=None, engine: str = 'compiled'):
        if engine not in self.ENGINES:
            raise BatchError(f'engine {engine!r}: one of {", ".join(self.ENGINES)}')
        self.engine = engine
        machines = list(machines)
        if not machines:
            raise BatchError('no parameter sets to run')
        if len({m.run for m in machines}) > 1:   # the rest of the structure: stack()'s
            raise BatchError('the sets differ in structure (the run settings): batch them '
                             'separately (structure_key)')
        run = machines[0].run
        self.dt, self.steps, self.size = run.exchange_period, run.steps, len(machines)
        # ``built`` (each set's modules, the same by contract): only where the sets' stacked
        # parameters do not build.
        self.modules = build_stacked(machines, built) or self._stacked_rows(machines, built)
        self.plan = resolve_wiring(self.modules)
        self.names = names = [m.NAME for m in self.modules]
        controller = self.modules[names.index('controller')]
        controller.__class__ = _BatchController
        controller._batch_demand = _BatchDemand(machines)
        controller._chunk = -1
        self.drive_index = names.index('drive')
        inertia = self.modules[names.index('load')].reflected_inertia
        self.drive = BatchDrive(self.modules[self.drive_index], [
            (m['drive.preamplifier'], m['drive.amplifier'], m['drive.motor'],
             m['drive.tachometer'], j) for m, j in zip(machines, _full(inertia, self.size))],
            _full(inertia, self.size))

    @staticmethod
    def _stacked_rows(machines, built):
        """Each set's modules, by the model (``built``: already built, one tuple a set), stacked."""
        made: dict = {}   # what the sets share, built once (Machine.build_modules)
        rows = list(built) if built is not None else [m.build_modules(made) for m in machines]
        for m, modules in zip(machines, rows):
            why = refusal(m, modules)
            if why:
                raise BatchError(f'the batch scheduler runs the rigid axis without a cut, '
                                 f'not {why}')
        return [stack([r[i] for r in rows]) for i in range(len(rows[0]))]

    def run(self, sink, record=None, chunk: int = 1000) -> None:
        """Run steps 0..steps of every row; ``sink(BatchTrace)`` gets them a chunk at a time.

        ``record``: the ``module.output`` signals to keep (default every output).
        """
        wanted = self._recorded(record)
        step = self.compiled_step(wanted)
        if step is not None:
            return self._run_compiled(step, sink, wanted, chunk)
        return self._run_numpy(sink, wanted, chunk)

    def compiled_step(self, wanted):
        """The step traced and compiled (:class:`CompiledStep`), None if it cannot be."""
        if self.engine != 'compiled' or kernel.compiler() is None:
            return None
        try:
            return CompiledStep(self, wanted)
        except kernel.TraceError:
            return None

    def _run_compiled(self, step: CompiledStep, sink, wanted, chunk: int) -> None:
        size, live = self.size, len(step.slots)
        # The state of step k in buffers[k % 2]; the C loop writes the next into the other.
        buffers = [np.zeros((live + CompiledStep.SIDE, size)) for _ in range(2)]
        buffers[0][:live] = step.first_state()
        drive = step.drive_rows
        held = [row for row, (i, _, _) in enumerate(step.slots)
                if not self.modules[i].FROM_INPUTS]
        demand = self.modules[self.names.index('controller')]._batch_demand
        which = demand.which.astype(np.int_)
        arguments = (buffers[0].ctypes.data, buffers[1].ctypes.data, step.numbers.ctypes.data,
                     step.arrays.ctypes.data)
        first = 0
        while first <= self.steps:
            stop = min(first + chunk, self.steps + 1)
            recorded = np.empty((len(wanted), stop - first, size))
            table = demand.distinct(first, stop)

            def steps(k0, k1):
                return step.function(size, k0, k1, first, stop - first, *arguments,
                                     recorded.ctypes.data, table.ctypes.data,
                                     which.ctypes.data, table.shape[2])
            k = first
            while k < stop:
                if k == self.steps:   # the last step: its update of its inputs only
                    steps(k, k + 1)
                    buffers[(k + 1) % 2][held] = buffers[k % 2][held]
                    k += 1
                    continue
                k = steps(k, min(stop, self.steps))
                if k < min(stop, self.steps):   # step k's rows outside the linear range
                    x, x_next = buffers[k % 2], buffers[(k + 1) % 2]
                    x_next[drive[:6]] = self.drive.finish(
                        [x[row] for row in drive[:5]], [x_next[row] for row in drive[:6]],
                        x_next[live] != 0.0, *(x_next[live + n] for n in range(1, 4)))
                    k += 1
            sink(self._trace(list(recorded), wanted, first, stop,
                             step.states(buffers[stop % 2])))
            recorded = None   # freed before the next chunk's are made
            first = stop

    def _run_numpy(self, sink, wanted, chunk: int) -> None:
        modules, size = self.modules, self.size
        updates = [m.update for m in modules]
        updates[self.drive_index] = self.drive.update
        outputs = [m.output for m in modules]
        with np.errstate(divide='ignore', invalid='ignore'):
            states = [m.initial_state() for m in modules]
            first = 0
            while first <= self.steps:
                stop = min(first + chunk, self.steps + 1)
                buffers = [np.empty((stop - first, size)) for _ in wanted]
                for k in range(first, stop):
                    ys = [out(k, x) for out, x in zip(outputs, states)]
                    for buffer, (i, j, _) in zip(buffers, wanted):
                        buffer[k - first] = ys[i][j]
                    if k < self.steps:
                        states = [upd(k, x, gather(ys, src))
                                  for upd, x, src in zip(updates, states, self.plan)]
                    else:   # the last step's outputs of its inputs: its update
                        states = [upd(k, x, gather(ys, src)) if m.FROM_INPUTS else x
                                  for m, upd, x, src in zip(modules, updates, states,
                                                            self.plan)]
                sink(self._trace(buffers, wanted, first, stop, states))
                buffers = None   # freed before the next chunk's are made
                first = stop

    def _recorded(self, record):
        names = [m.NAME for m in self.modules]
        if record is None:
            record = [f'{m.NAME}.{n}' for m in self.modules for n in m.output_names()]
        wanted = []
        for dotted in record:
            module, name = dotted.split('.', 1)
            m = self.modules[names.index(module)]
            wanted.append((names.index(module), m.output_index(name), name in m.FROM_INPUTS))
        return wanted

    def _trace(self, buffers, wanted, first, stop, states) -> BatchTrace:
        outputs: dict[str, dict[str, np.ndarray]] = {}
        after = {}
        for buffer, (i, j, from_inputs) in zip(buffers, wanted):
            m = self.modules[i]
            if from_inputs:   # recorded with the step whose inputs it describes
                if i not in after:
                    after[i] = m.output(stop, states[i])
                buffer[:-1] = buffer[1:]
                buffer[-1] = after[i][j]
            outputs.setdefault(m.NAME, {})[m.output_names()[j]] = buffer.T
        return BatchTrace(self.dt, outputs, first_step=first)


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else \
        os.cpu_count() or 1


class ProcessEnded(RuntimeError):
    """A forked process of :func:`in_processes` ended without its result (killed)."""

    def __init__(self, pid: int, status: int, stopped: bool = False):
        how = ('stopped by SIGTERM' if stopped else
               f'killed by signal {os.WTERMSIG(status)}' if os.WIFSIGNALED(status) else
               f'exit status {os.waitstatus_to_exitcode(status)}')
        super().__init__(f'a batch process (pid {pid}) ended without a result ({how})')


def in_processes(function, parts) -> list:
    """``[function(part) for part in parts]``, each part but the first in a forked process.

    The parts run at once, the first in this process; each other's result (or exception)
    comes back pickled.  A row of a batch does not depend on the others in it, so the
    results are those of one process.  An interrupted or failed call ends the processes
    it started (by their pid) before it raises.
    """
    if not hasattr(os, 'fork'):   # no fork (Windows): one after the other, here
        return [function(part) for part in parts]
    children = []
    try:
        for part in parts[1:]:
            read, write = os.pipe()
            pid = os.fork()
            if pid == 0:   # the child: its part, its result into the pipe, no cleanup
                try:
                    os.close(read)
                    _child(function, part, write)
                finally:
                    os._exit(1)   # never the parent's code below, whatever happened
            os.close(write)
            children.append((pid, os.fdopen(read, 'rb')))
        results = [function(parts[0])]
        while children:
            pid, pipe = children[0]
            with pipe:
                data = pipe.read()
            children.pop(0)
            status = os.waitpid(pid, 0)[1]
            done, value = pickle.loads(data) if data else (False, ProcessEnded(pid, status))
            if isinstance(value, SystemExit):   # a SIGTERM from outside (_terminated)
                value = ProcessEnded(pid, status, stopped=True)
            if not done:
                raise value
            results.append(value)
        return results
    finally:
        for pid, _ in children:   # asked to end first: their own cleanup runs (a kernel's)
            os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + ENDING_S
        for pid, pipe in children:   # the pipe's close is idempotent: read or not
            _ended(pid, deadline)
            pipe.close()


ENDING_S = 5.0
"""How long a process :func:`in_processes` ends has to clean up before it is killed."""


def _ended(pid: int, deadline: float) -> None:
    """Wait for process ``pid`` until ``deadline`` (``time.monotonic``), then kill it."""
    while time.monotonic() < deadline:
        if os.waitpid(pid, os.WNOHANG)[0]:
            return
        time.sleep(0.01)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)


def _terminated(*_):
    raise SystemExit(128 + signal.SIGTERM)


def _child(function, part, write: int):
    signal.signal(signal.SIGTERM, _terminated)   # unwinds: temporary directories removed
    code = 0
    try:
        payload = pickle.dumps((True, function(part)))
    except BaseException as err:  # noqa: BLE001 - handed to the parent, which raises it
        code = 1
        try:
            payload = pickle.dumps((False, err))
        except Exception:  # noqa: BLE001 - an exception that does not pickle: its text
            payload = pickle.dumps((False, RuntimeError(f'{type(err).__name__}: {err}')))
    try:
        with os.fdopen(write, 'wb') as pipe:
            pipe.write(payload)
    finally:
        os._exit(code)


def simulate_batch(machines, sink, record=None, chunk: int = 1000) -> None:
    """Run ``machines`` (one structure) together; ``sink(BatchTrace)`` per chunk of steps."""
    BatchScheduler(machines).run(sink, record, chunk)
