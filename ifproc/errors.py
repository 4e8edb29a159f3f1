"""Errors raised for bad input, the one set of checks that raise them, and the exit codes.

Each message names the field, file or line and the offending value.  An error about one field
keeps its parts as attributes (`field`, `value`, `why`), so that a caller that knows the field by
another name (a file's key, a section prefix) re-raises it with :meth:`IfprocError.renamed`
instead of parsing the message.

:func:`as_int` is the one integer test (NumPy's integers are integers, bools are not);
:func:`need_int` and :func:`need_number` are the one source of type and range checks.  This module
imports only the standard library, so that every layer may use it (the datapath, the file
formats, host.model).  Exit codes (docs/errors.md): 1 is a negative answer (verify found
mismatches, a reference check failed), not an error; :func:`reported` turns whatever ends a
command into one line (:func:`describe`) and its exit code, for the command line and the cocotb
kit alike.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from collections.abc import Callable
from typing import Any

_NO_VALUE = object()  # `value` not given: the message shows none
EXIT_OK, EXIT_NEGATIVE, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_BROKEN_PIPE, EXIT_SIGINT, EXIT_SIGTERM = 141, 130, 143
DEBUG_ENV = "IFPROC_DEBUG"  # set (not "0"): tracebacks and warp's own messages, as the CLI's --debug


def debug_from_env() -> bool:
    """Whether the environment asks for debugging output (:data:`DEBUG_ENV`)."""
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


class IfprocError(ValueError):
    """Base class: bad configuration or bad input, reported before any state changes.

    Parameters
    ----------
    why : str
        The whole message; with `field`, what is wrong with the field's value.
    field : str, optional
        The field, key or argument at fault: the message is ``"{field}: {value!r} {why}"``
        (``"{field}: {why}"`` without a value).
    value : optional
        The offending value.
    """

    def __init__(self, why: str, *, field: str | None = None, value: Any = _NO_VALUE):
        shown = why if value is _NO_VALUE else f"{value!r} {why}"
        super().__init__(shown if field is None else f"{field}: {shown}")
        self.why = why
        self.field = field
        self.value = value

    def renamed(self, field: str, error: type[IfprocError] | None = None, why: str | None = None) -> IfprocError:
        """The same complaint about `field` (the caller's name for it), as `error` (default: this
        error's class), with `why` in place of the reason if given."""
        return (error or type(self))(self.why if why is None else why, field=field, value=self.value)


class ConfigError(IfprocError):
    """An invalid configuration field (the message starts with the field's dotted name)."""


class InputError(IfprocError):
    """Invalid samples or register updates handed to the emulator."""


def as_int(v: Any) -> int | None:
    """`v` as a Python int when it is an integer (an int, or a ``numbers.Integral`` such as
    numpy.int64); None for bools (Python's and NumPy's), floats, strings and the rest."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        return None
    return int(v)


def _span(lo, hi, lo_open: bool, hi_open: bool, spec: str) -> str:
    """`` in [lo, hi]`` (brackets by openness), `` >= lo``, `` <= hi`` or nothing (None: no bound)."""
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{lo:{spec}}, {hi:{spec}}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {lo:{spec}}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {hi:{spec}}"
    return ""


def need_int(
    value: Any, field: str, lo: int | None = None, hi: int | None = None, error: type[IfprocError] = ConfigError
) -> int:
    """`value` as a Python int in [lo, hi] (None: unbounded), by :func:`as_int`.

    Raises
    ------
    ConfigError (or `error`)
        ``"{field}: {value!r} must be an integer in [lo, hi]"``, the field as an attribute.
    """
    i = as_int(value)
    if i is None or (lo is not None and i < lo) or (hi is not None and i > hi):
        raise error(f"must be an integer{_span(lo, hi, False, False, '')}", field=field, value=value)
    return i


def need_number(
    value: Any,
    field: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    error: type[IfprocError] = ConfigError,
) -> float:
    """`value` as a finite float in the interval from lo to hi (each end closed unless open; None:
    unbounded): NaN, infinities, bools and strings are refused.

    Raises
    ------
    ConfigError (or `error`)
        ``"{field}: {value!r} must be a finite number in [lo, hi]"``, the field as an attribute.
    """
    x = float(value) if isinstance(value, numbers.Real) and not isinstance(value, bool) else math.nan
    if (
        not math.isfinite(x)
        or (lo is not None and (x < lo or (lo_open and x == lo)))
        or (hi is not None and (x > hi or (hi_open and x == hi)))
    ):
        raise error(f"must be a finite number{_span(lo, hi, lo_open, hi_open, 'g')}", field=field, value=value)
    return x


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised wherever the command is, as SIGINT raises KeyboardInterrupt: every
    cleanup on the way out runs (temporaries removed, children stopped)."""


def raise_terminated(signum, frame) -> None:
    """SIGTERM's handler while a command runs (SIGINT's is ``signal.default_int_handler``)."""
    raise Terminated()


def reported(prog: str, call: Callable[[], int], debug: bool = False) -> int:
    """``call()``'s exit code; whatever ends it early is one line on standard error,
    ``{prog}: {describe(e)}``, and :func:`exit_code` (docs/errors.md); a broken pipe ends it
    silently (141).  With `debug` an error propagates instead (its traceback); interrupts do not."""
    try:
        return call()
    except BrokenPipeError:  # the reader went away (`ifproc info f | head`): nothing more to say
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except (Exception, KeyboardInterrupt) as e:
        if debug and not isinstance(e, KeyboardInterrupt):
            raise
        return complain(prog, e)


def complain(prog: str, e: BaseException) -> int:
    """Say on standard error what ended `prog` (``{prog}: {describe(e)}``); its exit code."""
    print(f"{prog}: {describe(e)}", file=sys.stderr)
    return exit_code(e)


def describe(e: BaseException) -> str:
    """What ended a command, in one line: ``error: ...`` for bad input (:class:`IfprocError`) or a
    file that cannot be read or written (OSError, named), ``interrupted (SIGINT): ...`` (or
    SIGTERM), else ``internal error: ...`` (a bug, and how to see its traceback)."""
    if isinstance(e, KeyboardInterrupt):
        name = "SIGTERM" if isinstance(e, Terminated) else "SIGINT"
        return (
            f"interrupted ({name}): stopped; the files it wrote are complete, none is left half-written "
            "(docs/errors.md, Outputs)"
        )
    if isinstance(e, IfprocError):
        return f"error: {e}"
    if isinstance(e, OSError):
        return f"error: {f'{e.filename}: ' if e.filename else ''}{e.strerror or e}"
    return (
        f"internal error: {type(e).__name__}: {e} "
        f"(rerun with --debug or {DEBUG_ENV}=1 for the traceback, and please report it)"
    )


def exit_code(e: BaseException) -> int:
    """The exit code of what :func:`describe` says: 2 bad input, 130 SIGINT, 143 SIGTERM, 3 a bug."""
    if isinstance(e, KeyboardInterrupt):
        return EXIT_SIGTERM if isinstance(e, Terminated) else EXIT_SIGINT
    return EXIT_BAD_INPUT if isinstance(e, (IfprocError, OSError)) else EXIT_INTERNAL


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError:
        pass
