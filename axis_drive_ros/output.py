# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Output directories: written beside ``OUT``, published whole, replaced only if provably ours.

A command that writes an output directory (``run``, ``sweep``) writes it under a staging
name ``OUT.partial-<pid>-<n>`` beside ``OUT``, created with the user's umask.  Its first
file is the marker :data:`MARKER`, which names the program and the kind of output; on
publishing the marker also lists every file and directory the command wrote.  That list is
the proof :meth:`Output.publish` needs before it replaces an existing ``OUT`` (``--force``):
a directory whose marker is missing, or which holds anything the list does not name, is
not replaced.  Neither are the working directory or a parent of it, a home directory, ``/``
or a mount point.  Those are refused with :class:`OutputRefused` (one line, exit status 2)
before anything is written.

Replacing is atomic: the old output is renamed aside, the new one renamed in, then the old
one deleted.  A run that fails or is interrupted keeps what is worth keeping
(:meth:`Output.keep_incomplete`): at ``OUT`` when there was no earlier output, else beside
it as ``OUT.incomplete-YYYYmmdd-HHMMSS``, the earlier output untouched.  A write error
(full disk) removes everything the run wrote (:class:`OutputError`, exit status 1).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import pwd
import shutil
import signal
import stat
import time

MARKER = '.axis-sim-output'
PROGRAM = 'axis-sim'
FORCE_HELP = ('replace an earlier output of axis-sim at DIR (nothing else: not a directory '
              'holding files it did not write)')
FULL_DISK_BYTES = 1 << 20
"""Less free space than this after a failed run: the disk is full, nothing is kept."""


class OutputRefused(Exception):
    """``--out`` names a path this command may not write or replace: exit status 2."""


class OutputError(Exception):
    """The output could not be written; what this run wrote is removed: exit status 1."""


def write_marker(path: str, kind: str, files: list[str]) -> None:
    """Write ``path/.axis-sim-output``: program, kind and the entries written."""
    with open(os.path.join(path, MARKER), 'w', encoding='utf-8') as f:
        json.dump({'program': PROGRAM, 'kind': kind, 'files': files}, f, indent=1)
        f.write('\n')


def read_marker(path: str) -> dict | None:
    """The marker of ``path`` if it is one this program wrote, else None."""
    try:
        with open(os.path.join(path, MARKER), encoding='utf-8') as f:
            marker = json.load(f)
    except (OSError, ValueError):
        return None
    ok = (isinstance(marker, dict) and marker.get('program') == PROGRAM
          and isinstance(marker.get('files'), list)
          and all(isinstance(name, str) for name in marker['files']))
    return marker if ok else None


def listing(root: str, prefix: str = '') -> list[str]:
    """Every entry under ``root`` but its marker, relative to it, sorted.

    A directory ends in ``/``, a symbolic link in ``@`` (this program writes none, so a
    link is always foreign).
    """
    entries = []
    with os.scandir(root) as it:
        for entry in it:
            name = prefix + entry.name
            if entry.is_symlink():
                entries.append(name + '@')
            elif entry.is_dir():
                entries += [name + '/', *listing(entry.path, name + '/')]
            elif name != MARKER:
                entries.append(name)
    return sorted(entries)


def record_files(path: str, names) -> None:
    """Add ``names`` (written later, e.g. by ``analyze``) to an output's marker, if any."""
    marker = read_marker(path)
    if marker is not None:
        files = sorted(set(marker['files']) | set(names))
        write_marker(path, marker.get('kind', '?'), files)


def prepare_files(directory: str, names, kind: str) -> list[str]:
    """Make ``directory`` ready to take the files ``names``; return those that are new.

    A missing directory is created (with the user's umask) and marked as ``kind``.  An
    existing file among ``names`` is replaced only if the directory's marker lists it and
    it is a plain file of its own: not a symbolic link, nor a hard link to another name
    (writing it would write the file it leads to).

    Raises
    ------
    OutputRefused
        A file of that name is there that this program cannot prove it wrote.
    OSError
        The directory cannot be created.
    """
    if not os.path.isdir(directory):
        os.makedirs(directory)
        write_marker(directory, kind, [])
    marker = read_marker(directory)
    ours = set(marker['files']) if marker else set()
    taken = [n for n in names if os.path.lexists(os.path.join(directory, n))]
    foreign = [n for n in taken if n not in ours or not _own_file(os.path.join(directory, n))]
    if foreign:
        raise OutputRefused(f'--out {directory}: holds {foreign[0]}, which {PROGRAM} '
                            'cannot prove it wrote (give another --out)')
    return [n for n in names if n not in taken]


def _own_file(path: str) -> bool:
    """``path`` is a regular file with no other name (no link leads elsewhere)."""
    st = os.lstat(path)
    return stat.S_ISREG(st.st_mode) and st.st_nlink == 1


def remove_files(directory: str, names) -> None:
    """Remove the files ``names`` from ``directory`` (after a failed write), if there."""
    for name in names:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(os.path.join(directory, name))


def foreign_entry(path: str) -> str | None:
    """Why ``path`` is not an output this program may replace; None if it is one."""
    if os.path.islink(path):
        return 'is a symbolic link'
    if not os.path.isdir(path):
        return 'is not a directory'
    marker = read_marker(path)
    if marker is None:
        return f'is not an output of {PROGRAM} (it has no {MARKER} marker)'
    try:
        found = listing(path)
    except OSError as err:
        return f'cannot be listed: {err.strerror}'
    foreign = [e for e in found if e not in set(marker['files'])]
    if foreign:
        return f'holds {foreign[0]!r}, which {PROGRAM} did not write'
    return None


def _homes() -> set[str]:
    homes = {os.path.expanduser('~'), os.environ.get('HOME') or '/'}
    with contextlib.suppress(OSError):
        homes |= {p.pw_dir for p in pwd.getpwall() if p.pw_dir}
    return {os.path.realpath(h) for h in homes}


def protected(path: str) -> str | None:
    """Why ``path`` (existing) must never be replaced, whatever it holds; None otherwise."""
    real = os.path.realpath(path)
    if real == os.path.realpath(os.sep):
        return 'is the root directory'
    with contextlib.suppress(OSError):
        cwd = os.path.realpath(os.getcwd())
        if cwd == real:
            return 'is the working directory'
        if cwd.startswith(real.rstrip(os.sep) + os.sep):
            return 'is a parent of the working directory'
    if real in _homes():
        return 'is a home directory'
    if os.path.ismount(real):
        return 'is a mount point'
    return None


def check_target(out: str, force: bool) -> str:
    """``out`` made absolute, if this command may write it (``force``: replace it).

    Raises
    ------
    OutputRefused
        An empty path; an existing path without ``force``; a protected path
        (:func:`protected`); anything that is not an earlier output (:func:`foreign_entry`).
    """
    if not out:
        raise OutputRefused("--out '': empty path")
    path = os.path.abspath(out)
    if not os.path.lexists(path):
        return path
    why = protected(path)
    if why:
        raise OutputRefused(f'--out {path}: {why}; --force replaces only an earlier '
                            f'{PROGRAM} output')
    if not force:
        raise OutputRefused(f'--out {path}: already exists (use --force to replace an '
                            f'earlier {PROGRAM} output)')
    why = foreign_entry(path)
    if why:
        raise OutputRefused(f'--out {path}: {why}; --force replaces only an earlier '
                            f'{PROGRAM} output (remove it yourself if you mean it)')
    return path


def _claim_sibling(out: str, label: str) -> str:
    """Create and return an empty directory ``OUT.<label>-YYYYmmdd-HHMMSS[-n]``.

    A rename onto it is then atomic and can overwrite nothing else.
    """
    stem = f'{out}.{label}-{time.strftime("%Y%m%d-%H%M%S")}'
    for n in range(1, 1000):
        name = stem if n == 1 else f'{stem}-{n}'
        try:
            os.mkdir(name)
            return name
        except FileExistsError:
            continue
    raise FileExistsError(f'{stem}: 999 siblings of that name exist')


def _first_missing(path: str) -> str | None:
    """The outermost ancestor of ``path`` that does not exist (None: all exist)."""
    missing = None
    while not os.path.lexists(path):
        missing, path = path, os.path.dirname(path)
    return missing


@contextlib.contextmanager
def _signals_held(block: bool = True):
    """Defer SIGINT, SIGTERM and SIGHUP until the renames are done.

    Blocking them in this thread is not enough: the kernel gives a signal sent to the
    process to any thread that does not block it (DDS's, tqdm's monitor), and Python then
    runs the handler in the main thread all the same.  So the handlers are replaced too,
    by one noting the signal, which is raised again once the old handlers are back.
    ``block`` False: the handlers only (see :func:`signals_deferred`).
    """
    held = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    caught = []
    previous = {}
    with contextlib.suppress(ValueError):          # not the main thread: the mask only
        for s in held:
            previous[s] = signal.signal(s, lambda signum, frame: caught.append(signum))
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, held) if block else None
    try:
        yield
    finally:
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)


def signals_deferred():
    """A context in which SIGINT, SIGTERM and SIGHUP are noted, and raised at its end.

    For starting child processes that must be closed whole (a Dask cluster): the signals
    are not blocked, as a blocked mask would be inherited across ``exec`` by the children.
    """
    return _signals_held(block=False)


def tree_size(path: str) -> int:
    """Bytes of the regular files under ``path``."""
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            with contextlib.suppress(OSError):
                total += os.lstat(os.path.join(root, name)).st_size
    return total


def size_text(n: int) -> str:
    """``n`` bytes for a message: ``812 B``, ``35.2 kB``, ``1.4 MB``, ``2.1 GB``."""
    for unit, scale in (('GB', 1e9), ('MB', 1e6), ('kB', 1e3)):
        if n >= scale:
            return f'{n / scale:.1f} {unit}'
    return f'{n} B'


class Output:
    """One command's output directory ``out``, written in :attr:`path` until published.

    Use as a context manager around the writing: an exception that leaves the block
    unpublished and not kept removes everything this run wrote; an ``OSError`` becomes
    :class:`OutputError` naming the path.

    Parameters
    ----------
    out : str
        The ``--out`` argument.
    force : bool
        Replace an earlier output of this program at ``out``.
    kind : str
        What the output is (``run``, ``sweep``), recorded in the marker.

    Raises
    ------
    OutputRefused
        ``out`` may not be written (:func:`check_target`), or the staging directory
        cannot be created.
    """

    def __init__(self, out: str, force: bool, kind: str):
        self.out = check_target(out, force)
        self.force = force
        self.kind = kind
        self.done = False                 # published, kept or discarded
        parent = os.path.dirname(self.out)
        self._created_parent = _first_missing(parent)
        self.path = None
        try:
            os.makedirs(parent, exist_ok=True)
            self.path = self._make_staging()
            write_marker(self.path, kind, [])
        except BaseException as err:      # a signal here too: nothing is left behind
            self.discard()
            if isinstance(err, OSError):
                raise OutputRefused(f'--out {self.out}: cannot write: {err.strerror}') from None
            raise

    def _make_staging(self) -> str:
        """``OUT.partial-<pid>-<n>``, made by mkdir so the user's umask applies."""
        for n in range(1000):
            name = f'{self.out}.partial-{os.getpid()}-{n}'
            try:
                os.mkdir(name)
                return name
            except FileExistsError:
                continue
        raise FileExistsError(f'{self.out}.partial-{os.getpid()}-*: too many left over')

    def __enter__(self) -> Output:
        return self

    def __exit__(self, kind, err, tb) -> None:
        if err is not None:
            self.abandon(err)

    def abandon(self, err: BaseException) -> None:
        """After ``err``: remove what this run wrote unless published or kept.

        An ``OSError`` is raised again as :class:`OutputError`, naming the path.
        """
        if self.done:
            return
        self.discard()
        if isinstance(err, OSError):
            raise self.write_failed(err) from None

    def write_failed(self, err: OSError) -> OutputError:
        """The one-line error for ``err``, naming ``out`` and the file within it."""
        where = self.out
        name = os.fsdecode(err.filename) if err.filename else ''
        if name.startswith(self.path + os.sep):
            where += f' ({os.path.relpath(name, self.path)})'
        elif name and name != self.path:
            where = name
        return OutputError(f'cannot write {where}: {err.strerror or err}; what this run '
                           'wrote is removed')

    def discard(self) -> None:
        """Remove the staging directory and any parent directory this run created."""
        self.done = True
        if self.path:
            shutil.rmtree(self.path, ignore_errors=True)
        if self._created_parent:
            parent = os.path.dirname(self.out)
            with contextlib.suppress(OSError):  # only empty directories go
                while True:
                    os.rmdir(parent)
                    if parent == self._created_parent:
                        break
                    parent = os.path.dirname(parent)

    def _seal(self) -> None:
        write_marker(self.path, self.kind, listing(self.path))

    def publish(self) -> None:
        """Move the finished output to ``out``, atomically replacing an earlier one."""
        self._seal()
        with _signals_held():
            if os.path.lexists(self.out):
                self._replace()
            else:
                os.rename(self.path, self.out)
            self.done = True

    def _replace(self) -> None:
        why = protected(self.out) or (None if self.force else 'appeared during the run')
        why = why or foreign_entry(self.out)
        if why:
            self._keep_beside(why)
        old = _claim_sibling(self.out, 'old')
        os.rename(self.out, old)
        # What is deleted is what was checked: ``out`` may have been swapped after the
        # check, but nothing else can be at ``old``, a name this run made.
        why = foreign_entry(old)
        if why:
            os.rename(old, self.out)
            self._keep_beside(why)
        try:
            os.rename(self.path, self.out)
        except OSError:
            os.rename(old, self.out)
            raise
        shutil.rmtree(old)

    def _keep_beside(self, why: str) -> None:
        """``out`` is not ours after all: leave it, keep this run beside it, raise."""
        beside = _claim_sibling(self.out, 'complete')
        os.rename(self.path, beside)
        self.done = True
        raise OutputError(f'--out {self.out}: {why} (changed during the run), left '
                          f'untouched; this run is in {beside}')

    def keep_incomplete(self, what: str, notes: dict[str, str]) -> str:
        """Keep an unfinished run, with ``notes`` (name: text) written into it.

        It is published at ``out`` if nothing is there, else kept beside the earlier
        output as ``OUT.incomplete-YYYYmmdd-HHMMSS``.

        Returns the message's note (``WHAT are kept in PATH; ...``).

        Raises
        ------
        OutputError
            The disk is full or the notes cannot be written: everything is removed.
        """
        try:
            free = shutil.disk_usage(self.path).free
            if free < FULL_DISK_BYTES:
                raise OSError(errno.ENOSPC, f'disk full ({size_text(free)} free)', self.out)
            for name, text in notes.items():
                with open(os.path.join(self.path, name), 'w', encoding='utf-8') as f:
                    f.write(text)
            if not os.path.lexists(self.out):
                self.publish()
                return f'{what} are kept in {self.out}'
            self._seal()
            with _signals_held():
                beside = _claim_sibling(self.out, 'incomplete')
                os.rename(self.path, beside)
                self.done = True
        except OSError as err:
            self.discard()
            raise self.write_failed(err) from None
        return f'{what} are kept in {beside}; the earlier output {self.out} is untouched'


def write_files(directory: str, names, kind: str, write) -> list[str]:
    """Write the files ``names`` into ``directory`` with ``write(name, path)``; their paths.

    As :func:`prepare_files` allows (a missing directory is created and marked ``kind``;
    an existing file replaced only if provably ours).  Each file is written under a
    temporary name and renamed into place, so none is ever half-written; the new names
    are added to the marker.  On a write error every file this call created is removed.

    Raises
    ------
    OutputRefused
        A file of one of those names is there that this program did not write.
    OutputError
        A file could not be written (nothing this call wrote is left).
    """
    try:
        new = prepare_files(directory, names, kind)
    except OSError as err:
        raise OutputRefused(f'--out {directory}: cannot write: {err.strerror}') from None
    paths = [os.path.join(directory, name) for name in names]
    temporary = [os.path.join(directory, '.{0}.partial-{2}{1}'.format(
        *os.path.splitext(name), os.getpid())) for name in names]   # the extension kept
    try:
        for name, path in zip(names, temporary):
            write(name, path)
        for path, final in zip(temporary, paths):
            os.replace(path, final)
        record_files(directory, names)
    except BaseException as err:          # an interrupt too: nothing half-written is left
        remove_files(directory, [os.path.basename(p) for p in temporary] + new)
        if isinstance(err, OSError):
            raise OutputError(f'--out {directory}: cannot write: {err.strerror or err}; '
                              'what this command wrote is removed') from None
        raise
    return paths
