"""Errors raised for bad input, and the exit codes the command line turns them into.

Each message names the field, file or line and the offending value.  Exit codes (docs/errors.md): 1
is a negative answer (verify found mismatches, a reference check failed), not an error.
"""

import os

EXIT_OK, EXIT_NEGATIVE, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_BROKEN_PIPE, EXIT_SIGINT, EXIT_SIGTERM = 141, 130, 143
DEBUG_ENV = "IFPROC_DEBUG"  # set (not "0"): tracebacks and warp's own messages, as the CLI's --debug


def debug_from_env() -> bool:
    """Whether the environment asks for debugging output (:data:`DEBUG_ENV`)."""
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


class IfprocError(ValueError):
    """Base class: bad configuration or bad input, reported before any state changes."""


class ConfigError(IfprocError):
    """An invalid configuration field (the message starts with the field's dotted name)."""


class InputError(IfprocError):
    """Invalid samples or register updates handed to the emulator."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised wherever the command is, as SIGINT raises KeyboardInterrupt: every
    cleanup on the way out runs (temporaries removed, children stopped)."""
