"""The RFI response plot of a LEO run (PNG), drawn here or in a helper process.

:func:`render_png` draws the plot from plain data (:func:`host.leo.results.plot_data`: arrays, strings and
the PNG's text chunks), so that another process can draw it.  `ifproc run` starts a
:class:`PlotHelper` before it imports warp: matplotlib's import (~0.8 s of Python, serial) then runs
on another core while this process loads warp and simulates, and the helper draws the plot when
the run is measured.  Whatever goes wrong in the helper (it could not start, died, timed out,
wrote no PNG), the plot is drawn in this process instead: same function, same bytes.

This module imports numpy and matplotlib only inside :func:`render_png` (the helper starts before
them), and never imports warp.
"""

from __future__ import annotations

import io
import os
import pickle
import signal
import subprocess
import sys

HELPER_TIMEOUT_S = 120.0  # beyond: the helper is killed and the plot drawn here
_HELPER = "from host.leo.plot import _helper_main; _helper_main()"


def render_png(data: dict) -> bytes:
    """The PNG of :func:`host.leo.results.plot_data`'s `data` (its keys: ``curves``, ``title``, ``xlabel``,
    ``null_bandwidth_hz``, ``text``: the PNG's text chunks)."""
    import numpy as np
    from matplotlib.figure import Figure  # not pyplot: no GUI state, ~0.3 s less to import

    def _db(x):
        return 10 * np.log10(np.maximum(x, 1e-14))

    c = data["curves"]
    f = c["tone_hz"] / 1e6
    half_mhz = data["null_bandwidth_hz"] / 2e6
    fig = Figure(figsize=(9, 5))
    ax = fig.subplots()
    ax.axvspan(-half_mhz, half_mhz, color="0.92", label="null band")
    ax.plot(c["dense_hz"] / 1e6, _db(c["dense_off"]), color="C0", lw=0.8, alpha=0.6, label="float model, nulling off")
    ax.plot(c["dense_hz"] / 1e6, _db(c["dense_on"]), color="C3", lw=0.8, alpha=0.6, label="float model, nulling on")
    ax.plot(f, _db(c["fixed_off"]), "o", color="C0", ms=5, label="bit-exact emulator, nulling off")
    ax.plot(f, _db(c["fixed_on"]), "s", color="C3", ms=5, label="bit-exact emulator, nulling on")
    ax.plot(f, _db(c["noise_on"]), "_", color="0.4", ms=8, label="noise floor of one DFT bin (subtracted)")
    ax.set_xlabel(data["xlabel"])
    ax.set_ylabel("beam response toward the LEO (dB re beam max)")
    ax.set_title(data["title"], fontsize=10)
    ax.set_ylim(max(-110, _db(c["noise_on"]).min() - 15), 5)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png", metadata=dict(data["text"]))
    return buf.getvalue()


def _several_cores() -> bool:
    try:
        return len(os.sched_getaffinity(0)) > 1
    except AttributeError:  # not Linux
        return (os.cpu_count() or 1) > 1


class PlotHelper:
    """A process that imports matplotlib at once and draws one plot when asked (:meth:`png`).

    Use it as a context manager: leaving the block (an error, an interrupt) ends the process.
    On a machine with one core it starts nothing (the import would only take turns with this
    process's work) and :meth:`png` draws here.
    """

    def __init__(self):
        self._proc = None
        if not _several_cores():
            return
        from ifproc.files import signals_held

        # The helper imports this very package: its folder first on the path, and not the current
        # directory (-P), where a folder of the same name would be taken instead.
        root = os.path.dirname(os.path.abspath(next(iter(sys.modules[__package__].__path__))))  # host's parent
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p))
        try:
            with signals_held():  # an interrupt now ends the run, but never leaves a child behind
                self._proc = subprocess.Popen(
                    [sys.executable, "-P", "-c", _HELPER],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    env=env,
                )
        except OSError:  # no process to be had: the plot is drawn here
            self._proc = None
        except BaseException:  # a signal held while it started, delivered now: the run ends here
            self.close()
            raise

    def png(self, data: dict) -> bytes:
        """The PNG of `data` (:func:`render_png`), from the helper or, failing it, drawn here."""
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                out, err = proc.communicate(pickle.dumps(data), timeout=HELPER_TIMEOUT_S)
                if proc.returncode == 0 and out.startswith(b"\x89PNG"):
                    if err:  # matplotlib's own warnings (an unwritable config folder): as if drawn here
                        sys.stderr.write(err.decode(errors="replace"))
                    return out
            except (OSError, subprocess.TimeoutExpired):
                pass
            finally:
                _end(proc)
        return render_png(data)

    def close(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            _end(proc)

    def __enter__(self) -> PlotHelper:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _end(proc: subprocess.Popen) -> None:
    """Kill `proc` if it still runs, reap it and close its pipes."""
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    for f in (proc.stdin, proc.stdout, proc.stderr):
        if f is not None:
            f.close()


def _helper_main() -> None:
    """The helper's side: import matplotlib, read the data (pickled, on stdin), write the PNG to stdout.

    The parent ends it whenever the run ends.  A signal to the helper (a terminal's ^C reaches the
    whole process group) takes the default action: the helper ends without a word and the parent,
    which handles the signal for the run, is told nothing it needs.  The helper was started with
    the parent's signals held (:class:`PlotHelper`): a mask survives exec, so it is lifted here."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # an ignored SIGINT stays ignored
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    import matplotlib.backends.backend_agg
    import matplotlib.figure  # noqa: F401

    raw = sys.stdin.buffer.read()
    if not raw:  # the parent ended without asking
        return
    sys.stdout.buffer.write(render_png(pickle.loads(raw)))
    from ifproc.files import end_now

    end_now(0)  # the parent waits for the exit: skip the interpreter's tear-down (~0.2 s)
