# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Two runs at once on one machine do not disturb each other: other domains, or one domain
with two axis namespaces.  Two runs of one configuration write the same bytes."""

import os
import subprocess
import sys

from mcap.reader import make_reader

from axis_drive_ros.bag.definitions import MACHINE_STATE_TOPICS
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

RUNS = {'a': ['load.slide.mass=250.0'], 'b': ['load.slide.mass=450.0']}


MACHINE_WIDE = {'/clock', *(topic for topic, _, _ in MACHINE_STATE_TOPICS)}
"""Topics outside the run's namespace: the sim clock and the machine's state (published,
never taken by a node, so another run's cannot reach this one's bits)."""

def start(out, overrides, namespace, domain):
    args = [sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--duration', '0.3', '--quiet',
            '--no-plots', '--out', str(out), '--namespace', namespace]
    for o in overrides:
        args += ['--set', o]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    return subprocess.Popen(args, env=env, stderr=subprocess.PIPE, text=True)


def payloads(run_dir):
    with open(run_dir / 'bag' / 'bag_0.mcap', 'rb') as f:
        return [(c.topic, m.log_time, bytes(m.data)) for _, c, m in make_reader(f).iter_messages()]


def run_at_once(tmp_path, runs: dict, assert_bit_identical) -> None:
    """Start every run of ``runs`` (name -> overrides, namespace, domain) at once; each
    exits 0, its bag is the pure scheduler's bit for bit and holds only its namespace's."""
    procs = {k: start(tmp_path / k, *run) for k, run in runs.items()}
    try:
        codes = {k: p.wait(timeout=180) for k, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    assert codes == dict.fromkeys(runs, 0), {k: p.stderr.read() for k, p in procs.items()}
    for k, (overrides, namespace, _) in runs.items():
        machine = Machine.default().with_overrides(overrides + ['run.duration=0.3'])
        bag = read_run(str(tmp_path / k))
        assert bag.complete
        assert_bit_identical(simulate(machine), bag.trace)
        assert all(t.startswith(f'{namespace}/') or t in MACHINE_WIDE for t, _, _ in payloads(
            tmp_path / k))


def test_concurrent_runs_in_two_namespaces_of_one_domain_keep_to_themselves(
        tmp_path, isolated_dds, assert_bit_identical):
    """Also the control of test_clash: two namespaces of one domain are no clash."""
    run_at_once(tmp_path, {k: (RUNS[k], f'/axis_{k}', isolated_dds) for k in RUNS},
                assert_bit_identical)


def test_two_runs_of_one_config_in_two_domains_at_once_write_the_same_bytes(
        tmp_path, isolated_dds, second_domain, assert_bit_identical):
    """One namespace: only the domains keep them apart (in one they clash, test_clash)."""
    run_at_once(tmp_path, {'first': (RUNS['a'], '/x_axis', isolated_dds),
                           'second': (RUNS['a'], '/x_axis', second_domain)},
                assert_bit_identical)
    assert payloads(tmp_path / 'first') == payloads(tmp_path / 'second')
    assert ((tmp_path / 'first/bag/bag_0.mcap').read_bytes()
            == (tmp_path / 'second/bag/bag_0.mcap').read_bytes())
