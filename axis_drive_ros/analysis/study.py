# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter studies: many parameter sets of one machine, one row of metrics per set.

A study is a base machine, a design and an engine:

* the design is a list of parameter sets, ``{key: value}`` each, from a grid
  (:func:`grid`), a random or Latin hypercube sample (:func:`sample`) or a CSV file
  (:func:`read_sets`); every value is checked by its parameter's declaration
  (:meth:`~axis_drive_ros.model.params.Spec.check`, the check ``--set`` makes), and every
  set's machine is built before anything runs (:func:`check_sets`), so a set the machine
  refuses (Nyquist, a coupling limit) stops the study before it starts;
* an engine runs the sets and yields one row of metrics per set, in the sets' order:
  ``engine.rows(base, sets) -> Iterator[dict]``.  :class:`LocalEngine` runs batches of
  sets on this machine's cores; :class:`DaskEngine` sends batches of sets as tasks to
  a ``dask.distributed`` cluster.  Both run their sets through :func:`run_batch`: the
  sets of one structure together on the batch scheduler
  (:mod:`~axis_drive_ros.model.batch`), a set it does not run (a compliant transmission,
  a cut) alone on the pure scheduler (:func:`run_set`).

A row holds every metric of ``metrics.json`` of ``axis-sim run --mode pure`` for that
machine but the timing, computed as the run goes
(:class:`~axis_drive_ros.analysis.metrics.RunMetrics` as the scheduler's sink, a chunk of
steps at a time): no trace is kept, so the memory of a study is its table and a chunk,
whatever each run's length.  A batched row is the single run's bit for bit (the batch
scheduler's compiled step); without a C compiler (numpy rows: numpy's SIMD exp and tanh,
docs/study.md) to ~1e-15 relative.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import itertools
import logging
import math
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.machine import ConfigError, Machine, override_value, yaml_scalar
from ..model.params import ParameterError, Spec, check_option
from .metrics import SIGNALS, BatchMetrics, RunMetrics

MAX_SETS = 100_000
"""The most parameter sets one study runs (its table is held in memory)."""
BATCH_SETS = 500
"""The most sets the batch scheduler runs at once (per Dask task: its batch's size)."""
PARALLEL_SETS = 200
"""The fewest sets the local engine splits over processes (below, a fork costs more than a
second core gains: bench/batch.py)."""
CHUNK_VALUES = 2_000_000
"""Recorded values (8 bytes each) a batch holds at a time: its chunk of steps is sized so."""
METHODS = ('lhs', 'random')
SET_COLUMN = 'set'


class StudyError(ValueError):
    """A study that cannot be run as asked (one line)."""


@dataclass(frozen=True)
class Vary:
    """One ``--vary KEY=...``: a range ``lo:hi`` (``points`` for a grid) or listed values."""

    key: str
    spec: Spec
    lo: Any = None
    hi: Any = None
    points: int | None = None
    values: tuple = ()

    @property
    def is_range(self) -> bool:
        return not self.values


def parameter_spec(machine: Machine, key: str, raw: str) -> Spec:
    """The declaration of parameter ``key``; an unknown key is refused as ``--set`` does."""
    section, _, rest = key.partition('.')
    comp, _, name = rest.rpartition('.')
    params = machine.get(f'{section}.{comp}')
    spec = params.specs().get(name) if params is not None else None
    if spec is None:
        machine.with_overrides([f'{key}={raw}'])   # raises the error --set gives for it
        raise ParameterError(key, raw, 'unknown parameter')
    return spec


def checked(spec: Spec, key: str, raw: str) -> Any:
    """``raw`` read as ``--set`` reads a value, checked against ``key``'s declaration."""
    return spec.check(key, override_value(raw))


def parse_vary(machine: Machine, text: str) -> Vary:
    """``KEY=LO:HI`` (a sample's range), ``KEY=LO:HI:N`` (a grid) or ``KEY=V1,V2,...``.

    Raises
    ------
    StudyError
        Not of that form, a range of a parameter that is not a number, ``LO > HI``.
    ParameterError
        An unknown key, or a value outside the parameter's declared range.
    """
    key, sep, body = text.partition('=')
    key = key.strip()
    if not sep or not key or not body:
        raise StudyError(f'--vary {text!r}: expected KEY=LO:HI:N (a grid), KEY=LO:HI '
                         '(a sample) or KEY=V1,V2,...')
    spec = parameter_spec(machine, key, body.split(':')[0].split(',')[0])
    if ':' not in body:
        return Vary(key, spec, values=tuple(checked(spec, key, v) for v in body.split(',')))
    parts = body.split(':')
    if len(parts) not in (2, 3):
        raise StudyError(f'--vary {text}: expected KEY=LO:HI or KEY=LO:HI:N')
    if spec.boolean or spec.choices or spec.text:
        raise StudyError(f'--vary {text}: {key} is {spec.range_text()}, not a range of '
                         'numbers (list its values: KEY=V1,V2,...)')
    lo, hi = (checked(spec, key, v) for v in parts[:2])
    if lo > hi:
        raise StudyError(f'--vary {text}: LO = {lo!r} is above HI = {hi!r}')
    points = None
    if len(parts) == 3:
        try:
            points = int(parts[2])
        except ValueError:
            raise StudyError(f'--vary {text}: N = {parts[2]!r} is not a whole number of '
                             'points') from None
        check_option(f'--vary {key} points', points, '', 1, MAX_SETS, integer=True)
    return Vary(key, spec, lo, hi, points)


def _as_parameter(vary: Vary, values) -> tuple:
    """Values of a range, as the parameter takes them (an integer one rounded)."""
    if vary.spec.integer:
        values = np.round(values)
    return tuple(vary.spec.check(vary.key, float(v)) for v in values)


def grid(varied: Sequence[Vary]) -> list[dict[str, Any]]:
    """Every combination of the varied values, the last ``--vary`` changing fastest.

    A range ``LO:HI:N`` gives N evenly spaced values from LO to HI (both included).
    """
    axes = []
    for v in varied:
        if v.is_range and v.points is None:
            raise StudyError(f'--vary {v.key}={v.lo!r}:{v.hi!r}: a grid needs the number of '
                             'points (KEY=LO:HI:N), a sample --sample N')
        axes.append(v.values or _as_parameter(v, np.linspace(v.lo, v.hi, v.points)))
    count = math.prod(len(a) for a in axes)
    if count > MAX_SETS:
        raise StudyError(f'the grid has {count} parameter sets: at most {MAX_SETS}')
    keys = [v.key for v in varied]
    return [dict(zip(keys, combination)) for combination in itertools.product(*axes)]


def unit_sample(n: int, dims: int, method: str, rng: np.random.Generator) -> np.ndarray:
    """``n`` points in the unit cube ``[0, 1)^dims`` (rows).

    ``lhs``: a Latin hypercube: each column holds one point in each of the ``n`` strata
    ``[j / n, (j + 1) / n)``, placed uniformly within it, the strata in random order.
    ``random``: independent uniform points.
    """
    if method == 'random':
        return rng.random((n, dims))
    strata = np.stack([rng.permutation(n) for _ in range(dims)], axis=1)
    return (strata + rng.random((n, dims))) / n


def sample(varied: Sequence[Vary], n: int, method: str, seed: int) -> list[dict[str, Any]]:
    """``n`` parameter sets drawn over the ranges ``LO:HI`` (:func:`unit_sample`)."""
    check_option('--sample', n, '', 1, MAX_SETS, integer=True)
    check_option('--seed', seed, '', 0, 2 ** 64 - 1, integer=True)
    if method not in METHODS:
        raise StudyError(f'--method {method!r}: one of {", ".join(METHODS)}')
    for v in varied:
        if not v.is_range or v.points is not None:
            raise StudyError(f'--vary {v.key}: a sample takes a range KEY=LO:HI (no N, no '
                             'list of values)')
    unit = unit_sample(n, len(varied), method, np.random.default_rng(seed))
    columns = [_as_parameter(v, v.lo + unit[:, j] * (v.hi - v.lo)) for j, v in enumerate(varied)]
    return [dict(zip([v.key for v in varied], row)) for row in zip(*columns)]


def read_sets(machine: Machine, path: str) -> tuple[list[dict[str, Any]], list[str]]:
    """The parameter sets of a CSV file: a header of parameter keys, one set a line.

    Returns the sets and the label of each (``--sets FILE: line N``) for :func:`check_sets`.
    Each value is read as ``--set`` reads it and checked by its parameter's declaration.

    Raises
    ------
    StudyError
        The file cannot be read, or a header, line or value is wrong: the message names
        the file, the line and the column (both from 1).
    """
    try:
        with open(path, encoding='utf-8', newline='') as f:
            return _parse_sets(machine, path, csv.reader(f))
    except OSError as err:
        raise StudyError(f'--sets {path}: cannot read: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise StudyError(f'--sets {path}: not a text file (byte {err.start}: not UTF-8)'
                         ) from None
    except csv.Error as err:
        raise StudyError(f'--sets {path}: {err}') from None


def _parse_sets(machine: Machine, path: str, reader):
    header = next(reader, None)
    if not header or not any(h.strip() for h in header):
        raise StudyError(f'--sets {path}: line 1: expected a header of parameter keys')
    keys = [h.strip() for h in header]
    specs = []
    for column, key in enumerate(keys, 1):
        where = f'--sets {path}: line 1, column {column}'
        if key in keys[:column - 1]:
            raise StudyError(f'{where}: {key!r} is given twice')
        try:
            specs.append(parameter_spec(machine, key, '0'))
        except ParameterError as err:                   # no value yet: the key alone
            raise StudyError(f'{where}: {err.key}: {err.allowed}') from None
        except ConfigError as err:
            raise StudyError(f'{where}: {err}') from None
    sets, labels = [], []
    for row in reader:
        line = reader.line_num
        if not row:
            continue
        if len(row) != len(keys):
            raise StudyError(f'--sets {path}: line {line}: {len(row)} values, the header '
                             f'has {len(keys)}')
        values = {}
        for column, (key, spec, raw) in enumerate(zip(keys, specs, row), 1):
            where = f'--sets {path}: line {line}, column {column}'
            if not raw.strip():
                raise StudyError(f'{where}: no value for {key}')
            try:
                values[key] = checked(spec, key, raw)
            except ParameterError as err:
                raise StudyError(f'{where}: {err}') from None
        sets.append(values)
        labels.append(f'--sets {path}: line {line}')
        if len(sets) > MAX_SETS:
            raise StudyError(f'--sets {path}: more than {MAX_SETS} parameter sets')
    if not sets:
        raise StudyError(f'--sets {path}: no parameter set below the header')
    return sets, labels


def overrides(values: dict[str, Any]) -> list[str]:
    """A set as the ``--set KEY=VALUE`` strings that give its machine."""
    return [f'{key}={yaml_scalar(value)}' for key, value in values.items()]


def machine_for(base: Machine, values: dict[str, Any]) -> Machine:
    """The base machine with one set's values (as ``--set`` would apply them)."""
    return base.with_overrides(overrides(values))


def checked_machine(base: Machine, values: dict[str, Any]) -> Machine:
    """:func:`machine_for` of a set :func:`check_sets` accepted, without the text round trip.

    Each component the set touches is built again from the base's parameters and the
    set's, the others are the base's (already checked); then the checks across
    components run: the machine ``with_overrides`` gives, at a fraction of the cost.
    """
    from ..model.system import MODULES, OPTIONAL
    changed: dict[tuple[str, str], dict[str, Any]] = {}
    for key, value in values.items():
        section, _, rest = key.partition('.')
        component, _, name = rest.rpartition('.')
        changed.setdefault((section, component), {})[name] = value
    nested = {section: dict(components) for section, components in base.values.items()}
    for (section, component), names in changed.items():
        params = nested[section][component]
        nested[section][component] = type(params).from_dict({**params.as_dict(), **names})
    machine = Machine(nested)
    for spec in (*MODULES, *OPTIONAL):
        for check in spec.checks:
            check(machine)
    return machine


def describe(values: dict[str, Any]) -> str:
    return ', '.join(overrides(values))


def check_sets(base: Machine, sets: Sequence[dict[str, Any]], labels=None) -> list[str]:
    """Build every set's machine; the first one refused stops the study, named.

    ``labels[i]`` names set ``i`` in the message (default ``set i``, its values beside).
    Returns, for each set the batch scheduler does not run, why (:func:`per_set`).
    """
    alone = []
    for i, values in enumerate(sets):
        try:
            machine = machine_for(base, values)
        except (ParameterError, ConfigError) as err:
            label = labels[i] if labels else f'set {i}'
            raise StudyError(f'{label} ({describe(values)}): {err}') from None
        alone += [why for why in (per_set(machine),) if why]
    return alone


def run_set(base: Machine, values: dict[str, Any]) -> dict[str, Any]:
    """The metrics of ``metrics.json`` for one set, by the pure scheduler, timing aside."""
    return run_machine(machine_for(base, values))


def run_machine(machine: Machine) -> dict[str, Any]:
    from ..model.scheduler import simulate
    metrics = RunMetrics(machine['controller.demand'], machine.run.exchange_period)
    simulate(machine, sink=metrics.add)
    return metrics.result()


def run_together(machines: Sequence[Machine], built=None) -> list[dict[str, Any]]:
    """:func:`run_machine` of each, the machines (of one structure) on the batch scheduler.

    ``built``: each machine's modules, if built already.
    """
    from ..model.batch import BatchScheduler
    metrics = BatchMetrics([RunMetrics(m['controller.demand'], m.run.exchange_period)
                            for m in machines])
    steps = max(1, min(1000, CHUNK_VALUES // (len(machines) * len(SIGNALS))))
    BatchScheduler(machines, built).run(metrics.add, record=SIGNALS, chunk=steps)
    return metrics.results()


def per_set(machine: Machine) -> str:
    """Why ``machine`` runs alone, not batched ('' if it is batched)."""
    from ..model.batch import refusal
    return refusal(machine)


def run_batch(base: Machine, sets: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row of metrics per set, in order (a task of :class:`DaskEngine`).

    The sets of one structure (:func:`~axis_drive_ros.model.batch.structure_key`) run
    together on the batch scheduler, at most :data:`BATCH_SETS` at once; a set it does
    not run (:func:`per_set`) runs alone on the pure scheduler.
    """
    from ..model.batch import refusal, structure_key
    machines = [checked_machine(base, values) for values in sets]
    made: dict = {}   # what the sets share with the base, built once
    built = [m.build_modules(made) for m in machines]
    rows: list[dict[str, Any] | None] = [None] * len(sets)
    groups: dict[tuple, list[int]] = {}
    for i, machine in enumerate(machines):
        if refusal(machine, built[i]):
            rows[i] = run_machine(machine)
        else:
            groups.setdefault(structure_key(machine), []).append(i)
    for members in groups.values():
        for part in batches(members, BATCH_SETS):
            for i, row in zip(part, run_together([machines[i] for i in part],
                                                 [built[i] for i in part])):
                rows[i] = row
    return rows


class LocalEngine:
    """The sets on this machine's cores, :data:`BATCH_SETS` at a time (:func:`run_batch`).

    Parameters
    ----------
    processes : int, optional
        Batches run at once, each in a process of its own forked from this one
        (``model.batch.in_processes``; default: one per core).  A study of fewer than
        :data:`PARALLEL_SETS` sets runs in this process alone.  The rows are those of one
        process: a row does not depend on the others in its batch.
    """

    name = 'local'

    def __init__(self, processes: int | None = None):
        from ..model.batch import cores
        self.processes = processes or cores()

    def rows(self, base: Machine, sets: Sequence[dict[str, Any]]) -> Iterator[dict]:
        from ..model.batch import in_processes
        processes = self.processes if len(sets) >= PARALLEL_SETS else 1
        size = min(BATCH_SETS, math.ceil(len(sets) / processes))
        groups = batches(sets, size)
        for first in range(0, len(groups), processes):
            for rows in in_processes(functools.partial(run_batch, base),
                                     groups[first:first + processes]):
                yield from rows


def batches(sets: Sequence, size: int) -> list[Sequence]:
    return [sets[i:i + size] for i in range(0, len(sets), size)]


class DaskEngine:
    """Batches of sets as tasks on a ``dask.distributed`` cluster, rows gathered in order.

    Parameters
    ----------
    workers : int, optional
        Start a ``LocalCluster`` of this many worker processes (one thread each) here,
        closed when the rows are all in (or the study stops).
    address : str, optional
        Instead, the scheduler of an existing cluster (``tcp://host:8786``); its workers
        need this package installed, at the same version.
    batch_size : int, optional
        Sets per task (default: two tasks per worker thread, at most BATCH_SETS sets
        each: the batch scheduler's cost per set falls with the batch's size).
    """

    connect_timeout = '10s'
    """How long to try reaching ``address``'s scheduler."""

    def __init__(self, workers: int | None = None, address: str | None = None,
                 batch_size: int | None = None):
        self.workers, self.address, self.batch_size = workers, address, batch_size
        self.name = f'dask {address}' if address else f'dask LocalCluster of {workers} workers'

    def _cluster(self, stack: contextlib.ExitStack):
        """A LocalCluster, closed by ``stack``, its workers' files in a directory of its own.

        Dask's default, the temporary directory's ``dask-scratch-space``, would outlive
        the study; this one is removed after the cluster is closed.  A signal while the
        cluster starts is raised once it is up (and in ``stack``, which closes it).
        """
        import dask
        from distributed import LocalCluster

        from ..output import signals_deferred
        scratch = stack.enter_context(tempfile.TemporaryDirectory(prefix='axis-sim-dask-'))
        stack.enter_context(dask.config.set({'temporary-directory': scratch}))
        with signals_deferred():      # a cluster interrupted half made cannot be closed
            return stack.enter_context(LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                # No dashboard; its HTTP server (started regardless) on a free local
                # port: on None it takes 8787 and warns when another cluster holds it.
                dashboard_address='127.0.0.1:0', scheduler_kwargs={'dashboard': False},
                silence_logs=logging.CRITICAL, local_directory=scratch))

    def rows(self, base: Machine, sets: Sequence[dict[str, Any]]) -> Iterator[dict]:
        from distributed import Client
        with contextlib.ExitStack() as stack:
            if self.address:
                client = stack.enter_context(Client(self.address, timeout=self.connect_timeout))
            else:
                client = stack.enter_context(Client(self._cluster(stack)))
            threads = max(1, sum(client.nthreads().values()))
            size = self.batch_size or min(BATCH_SETS, max(1, math.ceil(len(sets) / (2 * threads))))
            shared = client.scatter(base, broadcast=True)
            futures = [client.submit(run_batch, shared, list(batch), pure=False)
                       for batch in batches(sets, size)]
            try:
                for future in futures:
                    yield from future.result()
                    future.release()
            finally:
                client.cancel(futures)


class StudyTable:
    """The study's table, a column per set number, parameter and metric, filled row by row.

    Parameters
    ----------
    keys : sequence of str
        The varied parameters, in the columns' order.
    """

    def __init__(self, keys: Sequence[str]):
        self.keys = list(keys)
        self.columns: dict[str, list] = {SET_COLUMN: [], **{k: [] for k in self.keys}}
        self.metrics: list[str] = []

    def add(self, values: dict[str, Any], metrics: dict[str, Any]) -> None:
        if not self.metrics:
            self.metrics = [m for m in metrics if m not in self.columns]
            self.columns.update({m: [] for m in self.metrics})
        self.columns[SET_COLUMN].append(len(self.columns[SET_COLUMN]))
        for key in self.keys:
            self.columns[key].append(values[key])
        for name in self.metrics:
            self.columns[name].append(metrics[name])

    def __len__(self) -> int:
        return len(self.columns[SET_COLUMN])

    def write_csv(self, path: str) -> None:
        """Write the table as CSV: a header line, then a line per set.

        Floats as ``repr`` (read back bit for bit), booleans as ``true``/``false`` (as
        ``--set`` reads them), an undefined metric as an empty cell.
        """
        names = list(self.columns)
        with open(path, 'w', encoding='utf-8', newline='') as f:
            writer = csv.writer(f, lineterminator='\n')
            writer.writerow(names)
            for row in zip(*(self.columns[n] for n in names)):
                writer.writerow([csv_cell(v) for v in row])

    def arrow(self):
        """The table as a ``pyarrow.Table`` (types from the values; None is null)."""
        import pyarrow as pa
        return pa.table({name: pa.array(values) for name, values in self.columns.items()})

    def write_parquet(self, path: str) -> None:
        import pyarrow.parquet as pq
        pq.write_table(self.arrow(), path)


def csv_cell(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return repr(value) if isinstance(value, float) else str(value)
