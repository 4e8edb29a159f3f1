"""Where the work runs: in this process, on local worker processes, or on a Dask cluster.

Two phases share one set of workers: the inputs (one task per missing ADC input, each simulating on
several threads) and then the points (one task each, one emulator thread).  Every finished point
is appended to the resume log as it arrives.

SIGINT and SIGTERM (what a batch system sends) raise :class:`host.sweep.params.Interrupted` in
the sweep's main thread; local workers are then terminated and joined (they ignore SIGINT
themselves and, on Linux, die with their parent), Dask tasks are cancelled.  Finished points stay in
the log, so the same command resumes; half-written cache entries are never renamed into place.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator

from ifproc.files import signal_handlers

from .params import Interrupted, SweepError

SCHEDULER_TIMEOUT_S = 20  # how long to try to reach a Dask scheduler
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")  # Dask's network protocols


def check_scheduler(address: str) -> None:
    """Refuse a ``--scheduler`` address that is malformed, or (tcp) whose port does not answer,
    at once and in one line: Dask itself retries for SCHEDULER_TIMEOUT_S and then raises."""
    from urllib.parse import urlsplit

    url = urlsplit(address.strip() if "://" in address else f"tcp://{address.strip()}")
    try:
        port = url.port
    except ValueError:  # not a number, or outside [0, 65535]
        port = None
    if url.scheme not in SCHEDULER_SCHEMES or not url.hostname or not port:
        raise SweepError(
            f"--scheduler {address!r}: expected [PROTOCOL://]HOST:PORT with PORT in [1, 65535] and "
            f"PROTOCOL one of {', '.join(SCHEDULER_SCHEMES)}"
        )
    if url.scheme == "tcp":
        try:
            socket.create_connection((url.hostname, port), timeout=SCHEDULER_TIMEOUT_S).close()
        except OSError as e:
            raise SweepError(f"--scheduler {address}: cannot connect ({e.strerror or e})") from None


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise Interrupted in the main thread while the sweep runs (elsewhere: nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_(signum, _frame):
        raise Interrupted(signal.Signals(signum).name)

    with signal_handlers({signal.SIGINT: raise_, signal.SIGTERM: raise_}):  # an ignored one stays so
        yield


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the parent decides
    # The parent stops a worker with SIGTERM (pool.terminate): die quietly, not through the console
    # script's start-up handler, which the spawned worker inherits by importing the parent's __main__.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):  # die with the parent even if it is killed outright
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _call(task):
    fn, args = task
    return fn(*args)


class Runner:
    """Runs tasks ``(function, args)`` serially, on a local process pool or on a Dask scheduler.

    Parameters
    ----------
    workers : int
        Local worker processes; 1 runs everything in this process.
    scheduler : str, optional
        A Dask distributed scheduler address: the tasks run there instead.
    """

    def __init__(self, workers: int, scheduler: str | None = None):
        self.workers = max(1, workers)
        self.scheduler = scheduler
        self._pool = None
        self._client = None

    def __enter__(self) -> Runner:
        if self.scheduler:
            from dask.distributed import Client

            try:
                self._client = Client(self.scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
            except (OSError, ValueError) as e:  # ValueError: an address Dask cannot parse
                raise SweepError(f"--scheduler {self.scheduler}: cannot connect ({e})") from None
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._pool is not None:
            if exc_type is None:
                self._pool.close()
            else:
                self._pool.terminate()  # SIGTERM to every worker
            self._pool.join()
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def threads_for(self, n_tasks: int) -> int:
        """Threads per task that keep the local cores busy when `n_tasks` run at once."""
        return max(1, (os.cpu_count() or 1) // min(self.workers, max(n_tasks, 1)))

    def map(self, tasks: list[tuple[Callable, tuple]], on_result: Callable[[object], None]) -> None:
        """Run every task; on_result(result) in this process as each finishes (any order)."""
        if not tasks:
            return
        if self._client is not None:
            from dask.distributed import as_completed

            futs = [self._client.submit(_call, t, pure=False) for t in tasks]
            try:
                for fut in as_completed(futs):
                    on_result(fut.result())
            finally:
                self._client.cancel(futs)
        elif self.workers == 1:
            for t in tasks:
                on_result(_call(t))
        else:
            if self._pool is None:
                import multiprocessing as mp

                self._pool = mp.get_context("spawn").Pool(self.workers, initializer=_worker_init)
            for res in self._pool.imap_unordered(_call, tasks):
                on_result(res)


class Progress:
    """A one-line progress bar on a terminal's stderr (nothing otherwise)."""

    def __init__(self, total: int, done: int = 0, what: str = "points"):
        self.total, self.done, self.what, self.t0 = total, done, what, time.time()
        self.tty = sys.stderr.isatty()
        self.show()

    def show(self) -> None:
        if self.tty:
            bar = "#" * round(30 * self.done / max(self.total, 1))
            sys.stderr.write(
                f"\rifproc sweep: [{bar:<30}] {self.done}/{self.total} {self.what}, {time.time() - self.t0:.0f} s"
            )
            sys.stderr.flush()

    def step(self) -> None:
        self.done += 1
        self.show()

    def end(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
