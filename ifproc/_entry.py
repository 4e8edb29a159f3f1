"""The ``ifproc`` console script: signal handlers first, then the command line.

A signal that arrives while Python imports the command line (before :func:`ifproc.cli.main` has
its handlers) would end in a KeyboardInterrupt traceback, or kill the process without a word.
Nothing has been read or written by then, so the handlers set here end the process at once, with
the documented exit code and one line; :func:`ifproc.cli.main` replaces them with its own.
"""

import os
import signal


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
