"""Files that are complete under their final name, or not there at all.

Every output a command writes goes to a temporary name in the destination's own directory and is
renamed over the final name only once it is complete (a rename within one file system is
atomic): an interrupt, a full disk or a vanished directory leaves the previous file, never a
truncated one that looks complete.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from typing import IO

from .errors import IfprocError

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def open_atomic(path: str, mode: str = "w") -> Iterator[IO]:
    """``with open_atomic(path) as f:`` writes `path` atomically: the file appears, complete,
    when the block ends without an exception, and not at all otherwise."""
    if os.path.isdir(path):
        raise IfprocError(f"{path}: is a directory; give a file name")
    directory = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".part", dir=directory)
    except OSError as e:
        raise IfprocError(f"{path}: cannot write ({e.strerror})") from None
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600: give the file open()'s permissions
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        _remove(tmp)
        raise IfprocError(f"{path}: cannot write ({e.strerror})") from None
    except BaseException:
        _remove(tmp)
        raise


def write_atomic(path: str, write: Callable[[IO], None], mode: str = "w") -> None:
    """Call ``write(f)`` on a temporary file beside `path`, then rename it to `path`.

    Raises
    ------
    IfprocError
        `path` is a directory, its directory does not exist or is not writable, or the disk is full:
        the message names the path and the reason; nothing is left under `path` or the temporary name.
    """
    with open_atomic(path, mode) as f:
        write(f)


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
    one whose nearest existing parent is not a writable directory."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise IfprocError(f"{what} {path}: exists and is not a directory")
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent) or not os.access(parent, os.W_OK):
        raise IfprocError(f"{what} {path}: {parent} is not a writable directory")


def write_text_atomic(path: str, text: str) -> None:
    """:func:`write_atomic` of one string."""
    write_atomic(path, lambda f: f.write(text))


def _remove(path: str) -> None:
    with contextlib.suppress(OSError):
        os.remove(path)
