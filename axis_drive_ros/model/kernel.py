# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The batch scheduler's step as one compiled loop over the rows, generated from a trace.

The batch scheduler's step (:mod:`.batch`) is the modules' own ``output`` and ``update``
code run on the stacked rows, the components' methods as their array forms.  Here that
very code runs once more on *tracers*: values that stand for a row's state and demand
and record every elementwise operation applied to them (numpy's ufuncs and ``np.where``,
through ``__array_ufunc__`` and ``__array_function__``; Python's operators as the ufuncs
numpy applies for them).  What involves no tracer (the parameters, the set-up's
arithmetic) is computed as it is, once: a number for all rows or an array of one per
row.  The record is a straight-line program from the step's state and demand to the
next state and the recorded outputs; operations no recorded output or later state needs
are dropped.  The program is written out as the source of a plain function whose loop
over the rows evaluates, per row, the same operations in the same order on scalars: C
(``np.where(c, a, b)`` as ``c ? a : b``, both evaluated first as numpy does), compiled by
the system's C compiler (``cc``) without fast-math and without fused multiply-adds
(:data:`COMPILE`), on the C library's ``exp``, ``tanh`` and ``pow``, as Python's ``math``.
So the compiled step is the components' code and nothing else: no physics is written
here, and a row is the single run bit for bit (test/model/test_batch.py).

A branch of the traced code on a row's value (Python ``if`` on a tracer) cannot be
traced: :class:`TraceError`, and the batch scheduler steps with numpy, as it does
without a C compiler.
"""

from __future__ import annotations

import ctypes
import functools
import os
import shlex
import shutil
import subprocess
import tempfile

import numpy as np

BINARY = {'add': '({} + {})', 'subtract': '({} - {})', 'multiply': '({} * {})',
          'divide': '({} / {})', 'power': 'pow({}, {})', 'less': '({} < {})',
          'greater': '({} > {})', 'less_equal': '({} <= {})', 'greater_equal': '({} >= {})',
          'equal': '({} == {})', 'not_equal': '({} != {})',
          'logical_and': '(({} != 0) && ({} != 0))', 'logical_or': '(({} != 0) || ({} != 0))',
          'bitwise_and': '({} & {})', 'bitwise_or': '({} | {})'}
UNARY = {'negative': '(-{})', 'absolute': 'fabs({})', 'exp': 'exp({})',
         'tanh': 'tanh({})', 'floor': 'floor({})', 'sqrt': 'sqrt({})',
         'log': 'log({})', 'sin': 'sin({})', 'cos': 'cos({})',
         'isfinite': '(isfinite({}) != 0)', 'logical_not': '(!{})', 'invert': '(!{})'}
TRUTH = {'less', 'greater', 'less_equal', 'greater_equal', 'equal', 'not_equal',
         'logical_and', 'logical_or', 'bitwise_and', 'bitwise_or', 'isfinite',
         'logical_not', 'invert'}
"""numpy's ufuncs, by name, as the C expression of one row (``TRUTH``: of a truth value)."""


class TraceError(ValueError):
    """The step cannot be traced (a branch on a row's value, an operation not listed)."""


class Tracer:
    """One value of the step being traced, a row at a time (an input or an operation)."""

    __slots__ = ('graph', 'index')
    __array_priority__ = 1000

    def __init__(self, graph: Graph, index: int):
        self.graph, self.index = graph, index

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if method != '__call__' or kwargs:
            raise TraceError(f'np.{ufunc.__name__}.{method}: not traced')
        return self.graph.op(ufunc.__name__, inputs)

    def __array_function__(self, func, types, args, kwargs):
        if func is np.where and len(args) == 3 and not kwargs:
            return self.graph.op('where', args)
        raise TraceError(f'np.{func.__name__}: not traced')

    def __bool__(self):
        raise TraceError('the step branches on a row\'s value')

    def __abs__(self):
        return self.graph.op('absolute', (self,))

    def __neg__(self):
        return self.graph.op('negative', (self,))

    def __pos__(self):
        return self

    def __invert__(self):
        return self.graph.op('invert', (self,))


def _binary(name, reflected=False):
    def method(self, other):
        return self.graph.op(name, (other, self) if reflected else (self, other))
    return method


for _name, _ufunc in (('add', 'add'), ('sub', 'subtract'), ('mul', 'multiply'),
                      ('truediv', 'divide'), ('pow', 'power'), ('and', 'bitwise_and'),
                      ('or', 'bitwise_or')):
    setattr(Tracer, f'__{_name}__', _binary(_ufunc))
    setattr(Tracer, f'__r{_name}__', _binary(_ufunc, reflected=True))
for _name, _ufunc in (('lt', 'less'), ('gt', 'greater'), ('le', 'less_equal'),
                      ('ge', 'greater_equal'), ('eq', 'equal'), ('ne', 'not_equal')):
    setattr(Tracer, f'__{_name}__', _binary(_ufunc))
Tracer.__hash__ = None


class Graph:
    """The operations recorded, ``ops[i] = (name, operands)``.

    An operand is a tracer's index (int), ``('c', number)`` or ``('p', slot)`` (a per-row
    array, ``arrays[slot]``).
    """

    def __init__(self, size: int):
        self.size = size
        self.ops: list[tuple[str, tuple]] = []
        self.arrays: list[np.ndarray] = []
        self._slots: dict[int, int] = {}

    def input(self) -> Tracer:
        self.ops.append(('input', ()))
        return Tracer(self, len(self.ops) - 1)

    def operand(self, value):
        if isinstance(value, Tracer):
            if value.graph is not self:
                raise TraceError('a tracer of another trace')
            return value.index
        if isinstance(value, np.ndarray) and value.shape == (self.size,):
            key = id(value)
            if key not in self._slots:
                self._slots[key] = len(self.arrays)
                self.arrays.append(value)
            return ('p', self._slots[key])
        if isinstance(value, np.ndarray) and value.shape == ():
            value = value[()]
        if isinstance(value, (bool, np.bool_)):
            return ('c', bool(value))
        if isinstance(value, (int, float, np.integer, np.floating)):
            return ('c', float(value))
        raise TraceError(f'an operand of type {type(value).__name__} is not traced')

    def op(self, name: str, operands) -> Tracer:
        if name not in BINARY and name not in UNARY and name != 'where':
            raise TraceError(f'np.{name} is not traced')
        self.ops.append((name, tuple(self.operand(v) for v in operands)))
        return Tracer(self, len(self.ops) - 1)


def live_ops(graph: Graph, roots) -> set[int]:
    """The operations the ``roots`` (operands) need, themselves included."""
    live, stack = set(), [r for r in roots if isinstance(r, int)]
    while stack:
        i = stack.pop()
        if i not in live:
            live.add(i)
            stack.extend(o for o in graph.ops[i][1] if isinstance(o, int))
    return live


def source(graph: Graph, inputs: list[int], demand: list[int], states: list, recorded: list,
           count=None, name: str = 'steps') -> tuple[str, np.ndarray]:
    """The C function that runs the traced program for steps ``k0 .. k1 - 1`` of every row.

    ``name(n, k0, k1, first, steps, A, B, S, P, R, D, W, m)``: the state of step ``k`` is
    ``X = A`` for even ``k``, ``B`` for odd, the next state goes to the other;
    ``X[j n + r]`` is input ``inputs[j]`` of row ``r`` (of ``n``), ``D[((k - first) 3 + q)
    m + W[r]]`` its ``demand[q]`` (``m`` distinct demands, ``W[r]`` the row's), ``S[s]``
    the program's ``s``-th number (the same for every row), ``P[s n + r]`` its per-row
    array ``s``.  A step writes ``states[j]`` of row ``r`` to ``XN[j n + r]`` and
    ``recorded[j]`` to ``R[(j steps + k - first) n + r]``.  It returns the first step
    after which some row's ``count`` (an operand) is false, else ``k1``.  Only the
    operations the outputs need are written.  Returns the source and ``S`` (numbers are
    arguments, not literals, so batches of one structure share the compiled function).
    """
    live = live_ops(graph, [*states, *recorded])
    slot = {index: f'X[{j} * n + r]' for j, index in enumerate(inputs)}
    slot.update({index: f'D[(i * 3 + {q}) * m + w]' for q, index in enumerate(demand)})
    numbers: list[float] = []
    truth: set[int] = set()

    def ref(operand) -> str:
        if isinstance(operand, int):
            return f't{operand}'
        kind, value = operand
        if kind == 'p':
            return f'P[{value} * n + r]'
        if isinstance(value, bool):
            return '1' if value else '0'
        numbers.append(value)
        return f'S[{len(numbers) - 1}]'

    def is_truth(operand) -> bool:
        return operand in truth or isinstance(operand, tuple) and isinstance(operand[1], bool)
    body = ['const long w = W[r];']
    for index, (op, operands) in enumerate(graph.ops):
        if index not in live:
            continue
        if op == 'input':
            if index not in slot:
                raise TraceError('an input of the step is not given')
            expression = slot[index]
        elif op == 'where':
            c, a, b = map(ref, operands)
            expression = f'({c} ? {a} : {b})'
            if is_truth(operands[1]) and is_truth(operands[2]):
                truth.add(index)
        else:
            expression = (BINARY if op in BINARY else UNARY)[op].format(*map(ref, operands))
            if op in TRUTH:
                truth.add(index)
        kind = 'int' if index in truth else 'double'
        body.append(f'const {kind} t{index} = {expression};')
    body += [f'XN[{j} * n + r] = {ref(out)};' for j, out in enumerate(states)]
    body += [f'R[({j} * steps + i) * n + r] = {ref(out)};' for j, out in enumerate(recorded)]
    if count is not None:
        body.append(f'false_rows += !({ref(count)});')
    lines = ['#include <math.h>',
             f'long {name}(long n, long k0, long k1, long first, long steps, double *A,',
             '           double *B, const double *S, const double *P, double *R,',
             '           const double *D, const long *W, long m) {',
             '    for (long k = k0; k < k1; k++) {',
             '        const double *X = (k & 1) ? B : A;',
             '        double *XN = (k & 1) ? A : B;',
             '        const long i = k - first;',
             '        long false_rows = 0;',
             '        for (long r = 0; r < n; r++) {', *('            ' + line for line in body),
             '        }', '        if (false_rows) return k;', '    }', '    return k1;', '}']
    return '\n'.join(lines) + '\n', np.array(numbers, dtype=float)


COMPILE = ('-O2', '-fPIC', '-shared', '-fno-fast-math', '-ffp-contract=off')
"""IEEE arithmetic as numpy's and Python's: no reassociation, no fused multiply-adds."""


def compiler() -> list[str] | None:
    """The C compiler's command (``$CC`` split as a shell does, else ``cc``), None without one.

    ``CC='ccache gcc'`` or ``CC='gcc -O0'``: the program found on the path, its arguments
    kept (the kernel's own flags follow them); an empty ``CC`` is ``cc``.
    """
    try:
        words = shlex.split(os.environ.get('CC') or 'cc')
    except ValueError:   # an unclosed quote: no command
        return None
    program = shutil.which(words[0]) if words else None
    return [program, *words[1:]] if program else None


@functools.cache
def compiled(text: str, name: str = 'steps'):
    """The function of ``text`` (from :func:`source`), compiled (once per text a process).

    Compiled in a temporary directory of its own, removed once the library is loaded.
    TraceError (the numpy engine runs) if it does not compile or load: a compiler that
    writes no library (``CC=/bin/true``), a temporary directory mounted ``noexec``.
    """
    cc = compiler()
    if cc is None:
        raise TraceError('no C compiler (cc, or $CC)')
    try:
        with tempfile.TemporaryDirectory(prefix='axis-sim-kernel-') as work:
            c_file, library = os.path.join(work, 'step.c'), os.path.join(work, 'step.so')
            with open(c_file, 'w', encoding='utf-8') as f:
                f.write(text)
            done = subprocess.run([*cc, *COMPILE, '-o', library, c_file, '-lm'],
                                  capture_output=True, text=True, check=False)
            if done.returncode:
                raise TraceError(f'{cc[0]}: {done.stderr.strip().splitlines()[:1]}')
            function = getattr(ctypes.CDLL(library), name)
    except OSError as err:
        raise TraceError(f'{cc[0]}: the kernel does not load: {err}') from None
    function.restype = ctypes.c_long
    function.argtypes = [ctypes.c_long] * 5 + [ctypes.c_void_p] * 7 + [ctypes.c_long]
    return function


PROBE = 'long steps(long a, long b, long c, long d, long e, void *p0, void *p1, void *p2, ' \
    'void *p3, void *p4, void *p5, void *p6, long f) { return a; }\n'
"""The smallest function of the step's signature: whether a step compiles and loads here."""


def engine() -> str:
    """``'compiled'`` if a step compiles and loads here (:data:`PROBE`), else ``'numpy'``."""
    if compiler() is None:   # as BatchScheduler.compiled_step: before the cache
        return 'numpy'
    try:
        return 'compiled' if compiled(PROBE)(7, *[0] * 4, *[None] * 7, 0) == 7 else 'numpy'
    except TraceError:
        return 'numpy'
