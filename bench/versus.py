# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""An earlier commit against this tree, side by side in one run, with any benchmark here.

``python bench/versus.py REV bench/core.py`` extracts commit REV (``git archive``) into a
temporary directory of its own, then runs the benchmark script in that copy and in this
tree alternately (``--rounds`` times each, interleaved, so both see the same machine), and
prints every figure the script prints (a real-time factor ``RTF 123.4x`` or a rate
``1234 steps/s``) as the median over the rounds for REV and for this tree, with their
ratio.  Arguments after the script go to it, e.g.
``python bench/versus.py 97791b2 bench/lockstep.py --duration 3 --repeat 1``.
A section or figure the script has since renamed is matched with ``--alias OLD NEW``
(each occurrence of OLD in REV's labels reads NEW), e.g.
``--alias 'lockstep_window=5' 'lockstep_window=5, 1 axis'``; figures found in one tree only
are listed after the table, so a rename never hides them silently.
Each copy imports its own package (its directory is the working directory and first on
PYTHONPATH); both use this interpreter and its installed dependencies.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

FIGURE = re.compile(r'^\s*(?P<label>.*?)\s+(?:(?P<rate>\d+) steps/s'
                    r'|[\d.]+ ms\s+RTF\s+(?P<rtf>[\d.]+)x)')


def figures(output: str) -> dict[str, float]:
    """Label -> value of every rate or real-time factor line the benchmark printed."""
    found = {}
    section = ''
    for line in output.splitlines():
        if line.endswith(':') and not line.startswith(' '):
            section = line[:-1] + ' '
        m = FIGURE.match(line)
        if m:
            found[section + m['label'].strip()] = float(m['rate'] or m['rtf'])
    return found


def extract(rev: str, repo: Path, into: Path) -> None:
    archive = subprocess.run(['git', '-C', str(repo), 'archive', '--format=tar', rev],
                             capture_output=True, check=True).stdout
    tar = into / 'rev.tar'
    tar.write_bytes(archive)
    with tarfile.open(tar) as t:
        t.extractall(into / 'tree', filter='data')
    tar.unlink()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('rev', help='the earlier commit')
    parser.add_argument('script', help='the benchmark, a path relative to the repository')
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--alias', action='append', default=[], nargs=2,
                        metavar=('OLD', 'NEW'),
                        help="read NEW for OLD in REV's labels (repeatable)")
    args, rest = parser.parse_known_args()
    repo = Path(__file__).resolve().parent.parent
    work = Path(tempfile.mkdtemp(prefix='axis-versus-'))
    try:
        extract(args.rev, repo, work)
        trees = {args.rev: work / 'tree', 'this tree': repo}
        results: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
        for _ in range(args.rounds):
            for name, tree in trees.items():
                env = {**os.environ, 'PYTHONPATH': str(tree)}
                run = subprocess.run([sys.executable, args.script, *rest], cwd=tree, env=env,
                                     capture_output=True, text=True, check=False)
                if run.returncode != 0:
                    raise SystemExit(f'{args.script} in {name}: exit {run.returncode}\n'
                                     f'{run.stderr}')
                results[name].append(figures(run.stdout))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    old, new = (results[n] for n in trees)
    old = [aliased(r, args.alias) for r in old]
    print(f'{" ".join([args.script, *rest])}: median of {args.rounds} interleaved rounds')
    print(f'{"figure":<60} {args.rev[:12]:>12} {"this tree":>12} {"ratio":>7}')
    for label in old[0]:
        if all(label in r for r in old + new):
            a = statistics.median(r[label] for r in old)
            b = statistics.median(r[label] for r in new)
            ratio = f'{b / a:6.2f}x' if a else '      -'
            print(f'{label[:60]:<60} {a:12.4g} {b:12.4g} {ratio}')
    for name, rounds, other in ((args.rev, old, new), ('this tree', new, old)):
        alone = [label for label in rounds[0] if label not in other[0]]
        if alone:
            print(f'only in {name}: ' + '; '.join(alone))


def aliased(found: dict[str, float], aliases: list[list[str]]) -> dict[str, float]:
    """``found`` with each alias's OLD part of a label read as its NEW part."""
    for before, after in aliases:
        found = {label.replace(before, after): value for label, value in found.items()}
    return found


if __name__ == '__main__':
    main()
