"""The ``ifproc`` console script: signal handlers first, then the command line.

A signal that arrives while Python imports the command line (before :func:`ifproc.cli.main` has
its handlers) would end in a KeyboardInterrupt traceback, or kill the process without a word.
Nothing has been read or written by then, so the handlers set here end the process at once, with
the documented exit code and one line; :func:`ifproc.cli.main` replaces them with its own.

When the command is done, :func:`console` ends the process without the interpreter's tear-down
(warp's objects alone take ~0.2 s to dismantle), where one thread and no child process are left:
the exit handlers run and standard output and error are flushed first
(:func:`ifproc.files.end_now`).
"""

import os
import signal
import sys
import threading


def _stop_early(signum, frame):
    name = signal.Signals(signum).name
    os.write(2, f"ifproc: interrupted ({name}) during start-up; nothing was written\n".encode())
    os._exit(128 + signum)


for _sig in (signal.SIGINT, signal.SIGTERM):
    if signal.getsignal(_sig) is not signal.SIG_IGN:  # ignored by the parent (a shell's `&`): stays so
        signal.signal(_sig, _stop_early)


def main() -> int:
    from .cli import main as cli_main

    try:
        return cli_main()
    finally:  # cli_main put these back: a signal while Python shuts down is not "during start-up"
        for sig, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
            if signal.getsignal(sig) is _stop_early:
                signal.signal(sig, default)


def console() -> int:
    """The console script: :func:`main`, then the process ends at once where that loses nothing."""
    rc = main()
    mp = sys.modules.get("multiprocessing")
    if isinstance(rc, int) and threading.active_count() == 1 and not (mp and mp.active_children()):
        from .files import end_now

        end_now(rc)
    return rc
