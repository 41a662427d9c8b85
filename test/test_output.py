# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Output directories: ``--force`` replaces only an earlier output of axis-sim, atomically;
an interrupted or failed run never costs the earlier output; a full disk is left as found;
directories follow the user's umask.

Every command runs ``axis-sim`` from this source tree in a subprocess, on paths the test
made under its own ``tmp_path``.
"""

import contextlib
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import recorded_steps

from axis_drive_ros.bag.reader import read_run

REPO = Path(__file__).resolve().parents[1]
MARKER = '.axis-sim-output'


def axis_sim(*args, cwd=None, env=None, umask=None, timeout=180):
    environ = {**os.environ, 'PYTHONPATH': str(REPO), **(env or {})}
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *args], cwd=cwd,
                          env=environ, capture_output=True, text=True, timeout=timeout,
                          preexec_fn=None if umask is None else lambda: os.umask(umask))


def pure_run(out, *args, plots=False, **kwargs):
    # Without response.png unless asked (a second of each run's CPU): what these tests
    # check is which files a run may replace, the same with or without it.
    return axis_sim('run', '--mode', 'pure', '--duration', '0.05', '--quiet', '--out',
                    str(out), *args, *([] if plots else ['--no-plots']), **kwargs)


def snapshot(root: Path) -> dict:
    """Every entry under ``root``: relative path -> sha256 of a file, 'dir' for a directory."""
    return {str(p.relative_to(root)): 'dir' if p.is_dir() else
            hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.rglob('*'))}


@pytest.fixture(scope='module')
def first_output(tmp_path_factory) -> Path:
    """A real output of ``axis-sim run``, made once."""
    out = tmp_path_factory.mktemp('first') / 'out'
    r = pure_run(out, plots=True)   # with its plot, as a user's output has it
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture
def earlier(tmp_path, first_output) -> Path:
    """A byte copy of that output at tmp_path/out."""
    return as_output_copy(first_output, tmp_path / 'out')


def assert_refused(r, *words):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and 'Traceback' not in r.stderr, r.stderr
    for word in words:
        assert word in lines[0]


def as_output_copy(earlier: Path, where: Path) -> Path:
    """``where``: a byte copy of an earlier output (so only the rule under test refuses)."""
    shutil.copytree(earlier, where)
    return where


@pytest.mark.parametrize('spoil, reason', [
    (lambda out: (out / 'notes.txt').write_text('mine'), "'notes.txt'"),
    (lambda out: (out / 'bag' / 'notes.txt').write_text('mine'), "'bag/notes.txt'"),
    (lambda out: (out / 'data').mkdir(), "'data/'"),
    (lambda out: (out / MARKER).unlink(), 'not an output of axis-sim'),
    (lambda out: (out / MARKER).write_text('{"program": "other"}'), 'not an output'),
    (lambda out: (out / MARKER).write_text('{"program": "axis-sim", "files": [["bag/"]]}'),
     'not an output'),
])
def test_force_refuses_a_directory_with_anything_foreign(earlier, spoil, reason):
    spoil(earlier)
    before = snapshot(earlier)
    r = pure_run(earlier, '--force')
    assert_refused(r, str(earlier), reason, '--force replaces only')
    assert snapshot(earlier) == before
    assert sorted(os.listdir(earlier.parent)) == ['out']


def test_force_refuses_a_file_and_a_link(tmp_path, earlier):
    mine = tmp_path / 'mine.txt'
    mine.write_text('mine')
    assert_refused(pure_run(mine, '--force'), 'is not a directory')
    assert mine.read_text() == 'mine'
    link = tmp_path / 'link'
    link.symlink_to(earlier)
    before = snapshot(earlier)
    assert_refused(pure_run(link, '--force'), 'symbolic link')
    assert link.is_symlink() and snapshot(earlier) == before


@pytest.mark.parametrize('out', ['.', '', 'WORKDIR'])
def test_force_refuses_the_working_directory(tmp_path, earlier, out):
    work = as_output_copy(earlier, tmp_path / 'work')
    (work / 'my-notes.txt').write_text('mine')
    before = snapshot(work)
    r = pure_run(str(work) if out == 'WORKDIR' else out, '--force', cwd=work)
    assert_refused(r, "--out ''" if out == '' else 'is the working directory')
    assert snapshot(work) == before


def test_force_refuses_a_parent_of_the_working_directory(earlier):
    before = snapshot(earlier)
    r = pure_run('..', '--force', cwd=earlier / 'bag')
    assert_refused(r, str(earlier), 'is a parent of the working directory')
    assert snapshot(earlier) == before


def test_force_refuses_the_home_directory(tmp_path, earlier):
    home = as_output_copy(earlier, tmp_path / 'home')
    before = snapshot(home)
    caches = {'MPLCONFIGDIR': str(tmp_path / 'mpl'), 'XDG_CACHE_HOME': str(tmp_path / 'xdg')}
    r = pure_run(home, '--force', cwd=tmp_path, env={'HOME': str(home), **caches})
    assert_refused(r, str(home), 'is a home directory')
    assert snapshot(home) == before


@pytest.fixture
def tmpfs(tmp_path):
    """A function mounting a small tmpfs at a new directory under tmp_path."""
    mounted = []

    def mount(name: str, size: str) -> Path:
        where = tmp_path / name
        where.mkdir()
        r = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size},mode=0755', 'tmpfs',
                            str(where)], capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f'cannot mount a tmpfs here: {r.stderr.strip() or r.returncode}')
        mounted.append(where)
        return where
    yield mount
    for where in mounted:
        subprocess.run(['umount', '-l', str(where)], check=True)


def test_force_refuses_a_mount_point(tmp_path, earlier, tmpfs):
    mnt = tmpfs('mnt', '4m')
    for entry in earlier.iterdir():    # the mount holds an earlier output, and only that
        (shutil.copytree if entry.is_dir() else shutil.copy2)(entry, mnt / entry.name)
    before = snapshot(mnt)
    assert_refused(pure_run(mnt, '--force'), str(mnt), 'is a mount point')
    assert snapshot(mnt) == before


def test_force_replaces_an_earlier_output_and_leaves_nothing_beside(tmp_path, earlier):
    r = pure_run(earlier, '--force', '--set', 'load.slide.mass=450')
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path)) == ['out']
    assert 'mass: 450' in (earlier / 'config.yaml').read_text()
    # The marker is the proof of ownership: it lists exactly what the run wrote.
    marker = json.loads((earlier / MARKER).read_text())
    assert marker['program'] == 'axis-sim' and marker['kind'] == 'run'
    written = sorted(str(p.relative_to(earlier)) + ('/' if p.is_dir() else '')
                     for p in earlier.rglob('*') if p.name != MARKER)
    assert marker['files'] == written and 'bag/bag_0.mcap' in written
    r = pure_run(earlier, '--force')          # and again: its own output is replaceable
    assert r.returncode == 0 and sorted(os.listdir(tmp_path)) == ['out']


def test_interrupted_force_rerun_keeps_the_earlier_output(tmp_path, earlier):
    before = snapshot(earlier)
    p = subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--duration',
                          '60', '--quiet', '--force', '--out', str(earlier)],
                         env={**os.environ, 'PYTHONPATH': str(REPO)}, stderr=subprocess.PIPE,
                         text=True)
    try:
        deadline = time.monotonic() + 90
        while recorded_steps(tmp_path, 'out') < 400:   # a few hundred steps recorded
            assert time.monotonic() < deadline and p.poll() is None
            time.sleep(0.05)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
    finally:
        for stop in (signal.SIGINT, signal.SIGKILL):   # SIGINT: the runner ends its nodes
            if p.poll() is None:
                p.send_signal(stop)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(timeout=30)
    assert p.returncode == 143 and 'Traceback' not in err, err
    assert snapshot(earlier) == before
    beside = [n for n in os.listdir(tmp_path) if n != 'out']
    assert len(beside) == 1 and beside[0].startswith('out.incomplete-'), beside
    partial = tmp_path / beside[0]
    line, = err.strip().splitlines()
    assert f'kept in {partial};' in line and f'earlier output {earlier} is untouched' in line
    assert (partial / 'INCOMPLETE').exists() and not (partial / 'metrics.json').exists()
    bag = read_run(str(partial))
    assert bag.steps >= 400 and not bag.complete
    r = pure_run(partial, '--force')          # the kept partial is an output of ours too
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize('mode', ['pure', 'processes'])
def test_full_disk_leaves_nothing_and_names_the_path(tmpfs, mode):
    disk = tmpfs('small', '400k')
    out = disk / 'sub' / 'run'
    r = axis_sim('run', '--mode', mode, '--duration', '4', '--quiet', '--out', str(out))
    line, = r.stderr.strip().splitlines()
    assert r.returncode == 1 and 'Traceback' not in line, r.stderr
    assert f'cannot write {out}' in line and 'removed' in line
    assert ('No space left on device' in line) or ('disk full' in line)
    assert list(disk.iterdir()) == []         # nor the parent directory it created


def test_full_disk_on_a_force_rerun_keeps_the_earlier_output(tmpfs):
    disk = tmpfs('small', '400k')
    out = disk / 'run'
    assert pure_run(out).returncode == 0
    before = snapshot(out)
    r = pure_run(out, '--force', '--duration', '4')
    assert r.returncode == 1 and f'cannot write {out}' in r.stderr, r.stderr
    assert os.listdir(disk) == ['run'] and snapshot(out) == before


@pytest.mark.parametrize('umask, dirs, files', [(0o022, 0o755, 0o644), (0o027, 0o750, 0o640)])
def test_output_follows_the_umask(tmp_path, umask, dirs, files):
    out = tmp_path / 'out'
    assert pure_run(out, umask=umask).returncode == 0
    assert (out.stat().st_mode & 0o777, (out / 'bag').stat().st_mode & 0o777) == (dirs, dirs)
    assert (out / 'metrics.json').stat().st_mode & 0o777 == files


def test_sweep_force_refuses_a_foreign_directory(tmp_path):
    out = tmp_path / 'sweep'
    out.mkdir()
    (out / 'sweep.csv').write_text('my own data')
    r = axis_sim('sweep', '--freqs', '2', '3', '--out', str(out), '--force')
    assert_refused(r, 'not an output of axis-sim')
    assert (out / 'sweep.csv').read_text() == 'my own data'


def test_analyze_in_place_keeps_the_run_replaceable(tmp_path, earlier):
    r = axis_sim('analyze', str(earlier), '--json')
    assert r.returncode == 0, r.stderr
    assert (earlier / 'torques.png').exists()
    assert axis_sim('analyze', str(earlier), '--json').returncode == 0   # its own plots
    r = pure_run(earlier, '--force')
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path)) == ['out']


def test_analyze_never_overwrites_a_foreign_file(tmp_path, earlier):
    plots = tmp_path / 'plots'
    plots.mkdir()
    (plots / 'response.png').write_text('my own picture')
    r = axis_sim('analyze', str(earlier), '--out', str(plots))
    assert_refused(r, 'response.png', 'cannot prove')
    assert sorted(os.listdir(plots)) == ['response.png']
    assert (plots / 'response.png').read_text() == 'my own picture'
    fresh = tmp_path / 'fresh' / 'plots'       # a directory it creates is its own
    assert axis_sim('analyze', str(earlier), '--out', str(fresh), umask=0o027).returncode == 0
    assert axis_sim('analyze', str(earlier), '--out', str(fresh)).returncode == 0
    assert fresh.stat().st_mode & 0o777 == 0o750


@pytest.mark.parametrize('link', [os.symlink, os.link])
def test_analyze_never_writes_through_a_link_in_its_own_output(tmp_path, earlier, link):
    """A plot the marker lists, replaced by a link to the user's file: refused, not written
    through (the link would lead the plot onto that file)."""
    mine = tmp_path / 'precious.txt'
    mine.write_text('my own file')
    (earlier / 'response.png').unlink()
    link(mine, earlier / 'response.png')
    r = axis_sim('analyze', str(earlier))
    assert_refused(r, 'response.png', 'cannot prove')
    assert mine.read_text() == 'my own file'
    assert not (earlier / 'torques.png').exists()


def test_force_deletes_only_what_it_checked(tmp_path, earlier, monkeypatch):
    """A file put into the earlier output just after publish checked it (simulated by the
    first check passing): nothing is deleted, the run is kept beside."""
    from axis_drive_ros import output
    out = output.Output(str(earlier), True, 'run')
    (Path(out.path) / 'metrics.json').write_text('{}')
    (earlier / 'notes.txt').write_text('mine, written during the run')
    before = snapshot(earlier)
    checks = []
    real = output.foreign_entry
    monkeypatch.setattr(output, 'foreign_entry',
                        lambda path: checks.append(path) or (real(path) if len(checks) > 1
                                                             else None))
    with pytest.raises(output.OutputError, match='notes.txt'):
        out.publish()
    assert snapshot(earlier) == before
    beside = sorted(n for n in os.listdir(tmp_path) if n != 'out')
    assert len(beside) == 1 and beside[0].startswith('out.complete-'), beside
    assert (tmp_path / beside[0] / 'metrics.json').read_text() == '{}'


SIGNAL_DURING_RENAMES = r"""
import os, signal, sys, threading
sys.path.insert(0, sys.argv[1])
from axis_drive_ros.output import _signals_held
# As an interactive shell has it (a shell's background job starts with SIGINT ignored).
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
go, sent = threading.Event(), threading.Event()

def send():
    go.wait()
    os.kill(os.getpid(), signal.SIGINT)    # delivered to this thread, at once
    sent.set()

other = threading.Thread(target=send)
other.start()
steps = []
try:
    with _signals_held():
        go.set()
        sent.wait(60)
        for k in range(100):               # the handler would run between these
            steps.append(k)
except KeyboardInterrupt:
    print('interrupted after', len(steps))
other.join()
"""


def test_a_signal_during_the_renames_waits_for_them():
    """SIGINT sent to the process by another thread (as DDS's or tqdm's are there): that
    thread gets it, as it does not block it, yet it must still wait for the renames' end.
    (In a fresh interpreter, SIGINT handled as in an interactive shell.)"""
    r = subprocess.run([sys.executable, '-c', SIGNAL_DURING_RENAMES, str(REPO)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == 'interrupted after 100', r.stdout + r.stderr
