# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""axis-sim study on Dask: the same table as the local run, bit for bit; nothing left behind.

``--workers 2`` starts a LocalCluster of two worker processes, so it runs in a process of
its own, in a session of its own: every process it starts (the nannies, the workers,
multiprocessing's resource tracker) is in that session, and none may outlive it.
``--cluster`` is tested against a scheduler started here (workers as threads, so this
process starts no other).
"""

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from axis_drive_ros import cli

REPO = Path(__file__).resolve().parents[2]
STUDY = ['study', '--vary', 'load.slide.mass=200:500:3', '--vary',
         'load.slide.friction_coefficient=0.002,0.05', '--duration', '0.2', '--quiet']


def in_session(sid: int) -> set[int]:
    """PIDs of the live processes in session ``sid`` (zombies are ended, not running)."""
    found = set()
    for pid in os.listdir('/proc'):
        if not pid.isdigit():
            continue
        try:
            with open(f'/proc/{pid}/stat', 'rb') as f:
                fields = f.read().rsplit(b') ', 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != b'Z':   # state, ppid, pgrp, session
            found.add(int(pid))
    return found


@pytest.fixture(scope='module')
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp('local') / 'study'
    assert cli.main([*STUDY, '--out', str(out)]) == 0
    return out


def same_table(a: Path, b: Path) -> None:
    assert (a / 'study.csv').read_bytes() == (b / 'study.csv').read_bytes()
    ta, tb = pq.read_table(a / 'study.parquet'), pq.read_table(b / 'study.parquet')
    assert ta.schema == tb.schema and ta.num_rows == 6
    assert ta.to_pylist() == tb.to_pylist()


def start_study(tmp_path, *argv):
    """``axis-sim study ARGV`` in a session of its own, TMPDIR in ``tmp_path``."""
    temporary = tmp_path / 'tmp'                 # the command's temporary directory
    temporary.mkdir()
    env = {**os.environ, 'TMPDIR': str(temporary),
           'PYTHONPATH': os.pathsep.join(filter(None, (str(REPO), os.environ.get('PYTHONPATH'))))}
    return subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.cli', *argv], env=env,
                            start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE), temporary


@contextlib.contextmanager
def sigint_ignored():
    """SIGINT ignored here, so in the processes started meanwhile (they inherit it)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def killed_if_left(proc):
    """The command's session killed if the test fails while it runs."""
    try:
        yield
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def ended_leaving_nothing(proc, temporary) -> None:
    """Every process of ``proc``'s session ended soon after it; its TMPDIR empty."""
    deadline = time.monotonic() + 30             # what outlives the command must end soon
    while in_session(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert in_session(proc.pid) == set(), 'processes left running'
    assert os.listdir(temporary) == []           # no dask-scratch-space left behind


@contextlib.contextmanager
def dashboard_port_taken():
    """Dask's dashboard port 8787 held while the study runs (or held already by another)."""
    with socket.socket() as held:
        with contextlib.suppress(OSError):
            held.bind(('127.0.0.1', 8787))
            held.listen()
        yield


def test_a_local_cluster_of_two_workers_gives_the_local_table_and_leaves_no_process(
        local, tmp_path):
    out = tmp_path / 'dask'
    seen: set[int] = set()
    with dashboard_port_taken():   # by another cluster: the study must not warn about it
        proc, temporary = start_study(tmp_path, *STUDY, '--workers', '2', '--out', str(out))
        with killed_if_left(proc):
            while proc.poll() is None:
                seen |= in_session(proc.pid)
                time.sleep(0.05)
            stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr.decode()
    assert stderr == b'' and stdout == b''
    same_table(local, out)
    assert len(seen - {proc.pid}) >= 2           # the two workers (and their nannies) ran
    ended_leaving_nothing(proc, temporary)


@pytest.mark.parametrize('workers_seen', [1, 2])
def test_an_interrupted_dask_study_closes_its_cluster_and_writes_nothing(tmp_path,
                                                                         workers_seen):
    # Interrupted as its first worker starts (the cluster half made), or once both run.
    out = tmp_path / 'out'
    # Long runs: on the batch scheduler 40 short sets end within the moments between the
    # workers' start and the signal (the study then exits 0, nothing interrupted).
    # Started with SIGINT ignored, as a shell starts a background job (a suite run in the
    # background so lost the signal): the command takes SIGINT all the same, as `run` does.
    with sigint_ignored():
        proc, temporary = start_study(tmp_path, 'study', '--vary',
                                      'load.slide.mass=200:500:40', '--duration', '60',
                                      '--workers', '2', '--out', str(out), '--quiet')
    with killed_if_left(proc):
        while proc.poll() is None and len(in_session(proc.pid) - {proc.pid}) < workers_seen:
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr.decode()
    assert stderr.decode().splitlines() == ['axis-sim: interrupted']
    assert sorted(os.listdir(tmp_path)) == ['tmp']
    ended_leaving_nothing(proc, temporary)


def test_an_existing_cluster_gives_the_local_table(local, tmp_path, capsys):
    import dask
    from distributed import LocalCluster
    with dask.config.set({'temporary-directory': str(tmp_path)}), LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, protocol='tcp',
            dashboard_address=None, local_directory=str(tmp_path)) as cluster:
        out = tmp_path / 'remote'
        status = cli.main([*STUDY, '--cluster', cluster.scheduler_address, '--out', str(out)])
        assert status == 0, capsys.readouterr().err
    same_table(local, out)


def test_a_scheduler_that_is_not_there_is_one_line_and_nothing_is_written(tmp_path, capsys,
                                                                          monkeypatch):
    from axis_drive_ros.analysis.study import DaskEngine
    monkeypatch.setattr(DaskEngine, 'connect_timeout', '1s')
    assert cli.main([*STUDY, '--cluster', 'tcp://127.0.0.1:9', '--out',
                     str(tmp_path / 'out')]) == 1
    err = capsys.readouterr().err
    assert err.startswith('axis-sim: error: dask tcp://127.0.0.1:9: ') and err.count('\n') == 1
    assert os.listdir(tmp_path) == []
