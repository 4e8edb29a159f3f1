"""Files that are complete under their final name, or not there at all.

Every output a command writes goes to a temporary name in the destination's own directory and is
renamed over the final name only once it is complete (a rename within one file system is
atomic): an interrupt, a full disk or a vanished directory leaves the previous file, never a
truncated one that looks complete.  Files that belong together (one run's MCAP, JSON and PNG) are
staged the same way and renamed together by an :class:`OutputSet`; a directory that is one
output (the testbench export) is built under a temporary name and swapped in by
:func:`replace_dir`.

Concurrent writers of one output never share a temporary (each name has random digits of its
own, :func:`temporary_name`), and the renames of a set or a directory happen under an exclusive
lock of their directory (:func:`directory_lock`): two commands writing the same output leave the
whole output of the one that finished last.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import os
import secrets
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import IO

from .errors import IfprocError


class WriteError(IfprocError):
    """An output could not be written: `path` is the final name, `reason` the system's words."""

    def __init__(self, path: str, reason: str):
        super().__init__(f"{path}: cannot write ({reason})")
        self.path = path
        self.reason = reason


def temporary_name(path: str) -> str:
    """A new name beside `path` for its temporary: ``.NAME.XXXXXXXX.part``, 8 random hex digits.

    Each writer draws its own, so two writers of one output never share a temporary (create it
    with O_EXCL all the same).  A writer killed outright (SIGKILL, a power cut) leaves its
    temporary behind: a hidden name that no reader opens, left for a person to remove, because a
    live writer's temporary looks the same."""
    directory, name = os.path.split(os.path.abspath(path))
    return os.path.join(directory, f".{name}.{secrets.token_hex(4)}.part")


@contextlib.contextmanager
def directory_lock(directory: str) -> Iterator[None]:
    """Hold an exclusive ``flock`` of `directory` itself (no lock file) while the block runs.

    Writers take it only to rename their finished outputs into `directory`, so one writer's
    renames never interleave with another's.  On a file system without ``flock``, or in a
    directory this user may write but not read, the block runs unlocked."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        fd = None
    try:
        if fd is not None:
            with contextlib.suppress(OSError):  # EOPNOTSUPP, ENOLCK: a file system without flock
                fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        if fd is not None:
            os.close(fd)  # and the lock with it


@contextlib.contextmanager
def _staged(path: str, mode: str, staged: list[tuple[str, str]]) -> Iterator[IO]:
    """A file written under a temporary name beside `path`, complete (flushed to disk) when the
    block ends and then left in `staged` as ``(temporary, path)``; removed if it ends by an
    exception.  The pair is in `staged` before the file exists, so that whoever unwinds an
    interrupt that lands in between removes it too."""
    if os.path.isdir(path):
        raise IfprocError(f"{path}: is a directory; give a file name")
    tmp = temporary_name(path)
    staged.append((tmp, path))
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # open()'s permissions
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:
        staged.remove((tmp, path))
        _remove(tmp)
        raise WriteError(path, e.strerror) from None
    except BaseException:
        staged.remove((tmp, path))
        _remove(tmp)
        raise


@contextlib.contextmanager
def open_atomic(path: str, mode: str = "w") -> Iterator[IO]:
    """``with open_atomic(path) as f:`` writes `path` atomically: the file appears, complete,
    when the block ends without an exception, and not at all otherwise."""
    with OutputSet() as one:
        with one.open(path, mode) as f:
            yield f
        one.commit()


def write_atomic(path: str, write: Callable[[IO], None], mode: str = "w") -> None:
    """Call ``write(f)`` on a temporary file beside `path`, then rename it to `path`.

    Raises
    ------
    WriteError
        `path` is a directory, its directory does not exist or is not writable, or the disk is full:
        the message names the path and the reason; nothing is left under `path` or the temporary name.
    """
    with open_atomic(path, mode) as f:
        write(f)


@contextlib.contextmanager
def signal_handlers(handlers: dict) -> Iterator[None]:
    """Install ``handlers`` ({signal: handler}) while the block runs, the previous ones after.

    A signal the parent ignores (SIG_IGN: a shell's ``&`` ignores SIGINT) stays ignored, and one
    whose handler was set outside Python (``getsignal`` gives None) is left alone: it could not be
    put back.  Main thread only (signal.signal's rule)."""
    old = {}
    for sig, handler in handlers.items():
        if signal.getsignal(sig) not in (signal.SIG_IGN, None):
            old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while the block runs (a few renames that must happen together);
    one that arrives meanwhile is delivered when the block ends.

    Two layers: the main thread blocks both signals, and their Python handlers are replaced by
    one that only notes them, because a signal sent to the process can be taken by another thread
    (a worker pool, BLAS), whose C handler still makes the main thread run the Python handler in
    the block.  At the end the handlers are put back and every noted signal is raised again.
    """
    if threading.current_thread() is not threading.main_thread():  # signals go to the main thread
        yield
        return
    held = (signal.SIGINT, signal.SIGTERM)
    noted: list[int] = []
    with signal_handlers({sig: lambda signum, frame: noted.append(signum) for sig in held}):
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, set(held))
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)  # a pending one reaches the noter
    for sig in dict.fromkeys(noted):  # the block's own handlers are back: deliver to them
        signal.raise_signal(sig)


class OutputSet:
    """Files that belong together (one run's outputs), renamed under their final names together.

    Each file is written under a temporary name beside its final one, as :func:`open_atomic`
    does, and :meth:`commit` renames them all, in the order they were staged, with SIGINT and
    SIGTERM held and the lock of each of their directories (:func:`directory_lock`) taken, so
    neither an interrupt nor another writer's commit can leave half of the set renamed.  Leaving
    the ``with`` block by an exception removes every temporary: the previous files stay as they
    were.  A crash between two renames can still mix two sets: writers record one run id in
    each member so that readers can tell (host.leo.results.load_results).
    """

    def __init__(self) -> None:
        self._staged: list[tuple[str, str]] = []  # (temporary, final)

    def open(self, path: str, mode: str = "w") -> contextlib.AbstractContextManager[IO]:
        """``with s.open(path) as f:`` writes the member `path` (renamed by :meth:`commit`)."""
        return _staged(path, mode, self._staged)

    def temporary(self, path: str) -> str:
        """A temporary name (:func:`temporary_name`) for a writer of its own to create (O_EXCL)
        and write `path` under, staged now, before the file exists, so that an interrupt in
        between cannot leave it behind."""
        tmp = temporary_name(path)
        self._staged.append((tmp, path))
        return tmp

    def commit(self, remove: tuple[str, ...] = ()) -> None:
        """Rename every staged file to its final name; first remove the files `remove` (members
        of an earlier set that this one does not write), so no other set's member stays beside it."""
        directories = {os.path.dirname(os.path.abspath(p)) for p in (*remove, *(p for _, p in self._staged))}
        with contextlib.ExitStack() as locks:
            for d in sorted(filter(os.path.isdir, directories)):  # in one order: two commits cannot deadlock
                locks.enter_context(directory_lock(d))
            locks.enter_context(signals_held())
            for path in remove:
                if os.path.lexists(path):
                    try:
                        os.remove(path)
                    except OSError as e:
                        self.discard()
                        raise IfprocError(f"{path}: cannot remove ({e.strerror})") from None
            while self._staged:
                tmp, path = self._staged.pop(0)
                _rename(tmp, path)

    def discard(self) -> None:
        """Remove every staged temporary."""
        while self._staged:
            _remove(self._staged.pop()[0])

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.discard()  # after commit nothing is staged: only an exception leaves temporaries


@contextlib.contextmanager
def member_of(outputs: OutputSet | None) -> Iterator[OutputSet]:
    """``with member_of(outputs) as s:`` stages a writer's files in `outputs` (whose owner
    commits it), or, if None, in a set of their own, committed when the block ends without an
    exception."""
    if outputs is not None:
        yield outputs
        return
    with OutputSet() as own:
        yield own
        own.commit()


def replace_dir(tmp: str, path: str, check: Callable[[], None]) -> None:
    """Rename the complete directory `tmp` (built under a :func:`temporary_name` of `path`) to
    `path`, with the lock of their directory taken.

    ``check()`` first sees `path` as it is then (another writer may have made it meanwhile) and
    raises to refuse it; an existing `path` is then swapped out and removed, with SIGINT and
    SIGTERM held: a reader sees the old directory, the new one, or for an instant none, never a
    mix."""
    with directory_lock(os.path.dirname(os.path.abspath(path))):
        check()
        with signals_held():
            if os.path.lexists(path):
                old = temporary_name(path)
                os.rename(path, old)
                os.rename(tmp, path)
                shutil.rmtree(old)
            else:
                os.rename(tmp, path)


def new_run_id() -> str:
    """An id for one command's output set: the UTC time and 6 random hex digits
    (``20261221T150342Z-3fa9c2``)."""
    return f"{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}-{secrets.token_hex(3)}"


def check_output_file(path: str, what: str) -> None:
    """Refuse, before any work, an output file that could not be written: a directory, or a file
    in a directory that does not exist.  `what` names the option in the message."""
    if os.path.isdir(path):
        raise IfprocError(f"{what} {path}: is a directory; give a file name")
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise IfprocError(f"{what} {path}: the directory {directory} does not exist")
    if not os.access(directory, os.W_OK):
        raise IfprocError(f"{what} {path}: the directory {directory} is not writable")


def check_output_dir(path: str, what: str) -> None:
    """Refuse, before any work, an output directory that could not be made: an existing file, or
    one whose nearest existing parent is not a writable directory, and an empty name (which would
    mean the current directory)."""
    if not str(path).strip():
        raise IfprocError(f"{what} {str(path)!r}: an empty name; give a directory")
    if os.path.exists(path) and not os.path.isdir(path):
        raise IfprocError(f"{what} {path}: exists and is not a directory")
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise IfprocError(f"{what} {path}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK):
        raise IfprocError(f"{what} {path}: {parent} is not a writable directory")


def write_text_atomic(path: str, text: str) -> None:
    """:func:`write_atomic` of one string."""
    write_atomic(path, lambda f: f.write(text))


def _rename(tmp: str, path: str) -> None:
    try:
        os.replace(tmp, path)
    except OSError as e:
        _remove(tmp)
        raise WriteError(path, e.strerror) from None


def _remove(path: str) -> None:
    with contextlib.suppress(OSError):
        os.remove(path)


def end_now(rc: int) -> None:
    """End the process with `rc` as Python's exit would, less the tear-down of its objects: the exit
    handlers run (matplotlib's temporary folder, logging, weakref finalizers) and standard output
    and error are flushed, then os._exit.  A stream that cannot be flushed: return, and Python's
    own exit reports it as it always did."""
    atexit._run_exitfuncs()
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:  # None where the descriptor was closed when Python started
                stream.flush()
    except (OSError, ValueError):  # a broken pipe, a closed file
        return
    os._exit(rc)
