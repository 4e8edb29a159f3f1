"""Builds an RTL with the exported configuration package and runs the kit on it under Icarus Verilog.

``python -m ifproc.testbench TB_DIR [--rtl rtl] [--out DIR] [--define NAME[=VALUE]]`` is the
command-line form (:mod:`ifproc.testbench.__main__`).

The compiler and the simulator run in a process group of their own, stopped with the kit: an
interrupt (SIGINT, SIGTERM, any exception) that ends :func:`run` stops the group before it goes
on, so no simulator outlives the kit.  The simulation writes the DUT's outputs and
``report.json`` as one set (:class:`ifproc.files.OutputSet`), tagged with the run's id: a
directory holds one run's complete set, and a report from an earlier run is not taken for this
one's.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import shutil
import signal
import subprocess

from ..files import WriteError, check_output_dir, new_run_id
from ..formats.tbdir import TestbenchDir, TestbenchError
from .report import Report

TOPLEVEL = "ifproc_top"
TEST_MODULE = "ifproc.testbench.cocotb_test"
FILE_LIST = "files.f"  # the RTL's sources in compile order, one per line, relative to its directory
RUN_ENV = "IFPROC_TB_RUN"  # the run's id, which the simulation writes into report.json
STOP_GRACE_S = 2.0  # a stopped simulator's time to exit on SIGTERM before SIGKILL
LOW_DISK_BYTES = 1 << 20  # a simulation that ends without a report with less free: the disk is full
_MACRO_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_$]*\Z")  # a Verilog identifier


def rtl_sources(rtl_dir: str) -> list[str]:
    """The RTL's source files, in compile order, from ``RTL_DIR/files.f``.

    Parameters
    ----------
    rtl_dir : str
        The RTL directory (the reference RTL: ``rtl/`` of the checkout).

    Returns
    -------
    list of str
        Paths of the sources.

    Raises
    ------
    TestbenchError
        If ``files.f`` is missing or names a file that is not there.
    """
    listing = os.path.join(rtl_dir, FILE_LIST)
    try:
        with open(listing) as f:
            names = [ln.strip() for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as e:
        raise TestbenchError(f"{listing}: cannot read ({e.strerror}); --rtl names the RTL directory") from None
    paths = [os.path.join(rtl_dir, n) for n in names]
    for p in paths:
        if not os.path.isfile(p):
            raise TestbenchError(f"{listing}: names {p}, which is missing")
    return paths


def run(
    tb_dir: str,
    out_dir: str,
    rtl_dir: str = "rtl",
    defines: dict[str, object] | None = None,
    waves: bool = False,
) -> Report:
    """Compile the RTL with ``TB_DIR/config/ifproc_cfg_pkg.sv`` and run the cocotb kit on it.

    Parameters
    ----------
    tb_dir : str
        The exported testbench directory.
    out_dir : str
        Where the build (``build/``), the simulator log (``sim.log``), the DUT's outputs in the
        testbench layout and ``report.json`` go.
    rtl_dir : str, optional
        The RTL directory with its ``files.f`` (default ``rtl``, the checkout's reference RTL).
    defines : dict, optional
        Verilog defines for the build (e.g. ``{"IFPROC_INJECT_COEFF_RND": 1}``).
    waves : bool, optional
        Dump an FST waveform (``build/ifproc_top.fst``).

    Returns
    -------
    Report
        The verdict, the first mismatch of every stage, the counters (``report.json``).

    Raises
    ------
    IfprocError
        Before any work: `out_dir` a file, under a file or not writable, a define whose name is
        not a Verilog identifier (TestbenchError), the directory or the RTL incomplete, iverilog
        not installed.  After: the build fails, or the simulation ends without a report (the
        message names the log, and a full disk).
    KeyboardInterrupt
        SIGINT (or SIGTERM, as ifproc.errors.Terminated, where the caller's handler raises it):
        the compiler or simulator was stopped first.
    """
    check_output_dir(out_dir, "--out")
    out_dir = os.path.abspath(out_dir)
    defines = dict(defines or {})
    for name in defines:
        if not isinstance(name, str) or not _MACRO_NAME.match(name):
            why = "is not a Verilog macro name (a letter or _, then letters, digits, _ or $)"
            raise TestbenchError(why, field="--define", value=name)
    tb = TestbenchDir(tb_dir)
    sources = [tb.file(f"config/{tb.manifest['package']}.sv"), *rtl_sources(rtl_dir)]
    if shutil.which("iverilog") is None:
        raise TestbenchError(
            "iverilog: not found on PATH (Debian: apt-get install iverilog; `make test` does it as root)"
        )
    from cocotb_tools.runner import Icarus

    class _Grouped(Icarus):
        """cocotb's Icarus runner, each command in a process group of its own (:func:`_run_group`),
        its log silent: what goes wrong is this module's one line."""

        def __init__(self):
            super().__init__()
            self.log.propagate = False
            if not self.log.handlers:
                self.log.addHandler(logging.NullHandler())

        def _execute_cmds(self, cmds, cwd, stdout=None):
            for cmd in cmds:
                rc = _run_group(cmd, cwd, self.env, stdout)
                if rc:  # as cocotb 2.0 raises it: 2.1's test() catches it too, and says so in the log
                    raise subprocess.CalledProcessError(rc, cmd)

    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as e:
        raise WriteError(out_dir, e.strerror) from None
    build_dir = os.path.join(out_dir, "build")
    build_log = os.path.join(out_dir, "build.log")
    log = os.path.join(out_dir, "sim.log")
    run_id = new_run_id()
    sim = _Grouped()
    try:
        sim.build(
            sources=sources,
            hdl_toplevel=TOPLEVEL,
            build_dir=build_dir,
            defines=defines,
            always=True,
            waves=waves,
            timescale=("1ps", "1ps"),
            log_file=build_log,
        )
    except OSError as e:  # the build directory or the log cannot be written
        raise WriteError(e.filename or build_log, e.strerror) from None
    except (SystemExit, Exception) as e:  # the runner raises its own errors for a failed build
        _refuse_a_full_disk(out_dir, build_log, "the build failed")
        raise TestbenchError(f"{build_log}: the RTL does not build ({type(e).__name__}: {e})") from None
    # A failed cocotb test under pytest, or a simulator crash, exits: report.json tells which.
    try:
        with contextlib.suppress(SystemExit):
            sim.test(
                test_module=TEST_MODULE,
                hdl_toplevel=TOPLEVEL,
                build_dir=build_dir,
                test_dir=out_dir,
                results_xml=os.path.join(out_dir, "results.xml"),
                extra_env={"IFPROC_TB_DIR": os.path.abspath(tb_dir), "IFPROC_TB_OUT": out_dir, RUN_ENV: run_id},
                waves=waves,
                log_file=log,
            )
    except OSError as e:  # the log cannot be written
        raise WriteError(e.filename or log, e.strerror) from None
    report = _read_report(os.path.join(out_dir, "report.json"))
    if report is None or report.run_id != run_id:  # none, or an earlier run's
        _refuse_a_full_disk(out_dir, log, "the simulation ended without a report")
        raise TestbenchError(f"{log}: the simulation ended without a report (see the log)")
    return report


def _run_group(cmd: list[str], cwd: str, env: dict, stdout) -> int:
    """Run `cmd` in a new session (its own process group, off the terminal) and return its exit
    status; whatever ends the wait (SIGINT, SIGTERM, any exception) first stops the group."""
    proc = None
    try:
        proc = subprocess.Popen(
            cmd,
            cwd=cwd,
            env=env,
            stdout=stdout,
            stderr=None if stdout is None else subprocess.STDOUT,
            start_new_session=True,
        )
        return proc.wait()
    except BaseException:
        if proc is not None:
            _stop_group(proc)
        raise


def _stop_group(proc: subprocess.Popen) -> None:
    """SIGTERM to `proc`'s process group, SIGKILL once STOP_GRACE_S has passed or another
    interrupt comes, and wait for `proc`."""
    try:
        _signal_group(proc, signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=STOP_GRACE_S)
    finally:  # the grace spent, a second interrupt, or what of the group outlived its leader
        _signal_group(proc, signal.SIGKILL)
        proc.wait()


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError):  # the group has ended
        os.killpg(proc.pid, sig)


def _read_report(path: str) -> Report | None:
    """The report at `path`, or None where there is none; one that is not a kit report is refused."""
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise TestbenchError(f"{path}: cannot read ({e.strerror})") from None
    except ValueError as e:  # not UTF-8, not JSON
        raise TestbenchError(f"{path}: not a kit report ({e})") from None
    try:
        return Report.from_json(data)
    except TypeError as e:
        raise TestbenchError(f"{path}: not a kit report ({e})") from None


def _refuse_a_full_disk(out_dir: str, log: str, what: str) -> None:
    """A step that failed with the out directory's disk (nearly) full: say so, not "see the log"
    (which the full disk may have kept from being written)."""
    st = os.statvfs(out_dir)
    free = st.f_bavail * st.f_frsize
    if free < LOW_DISK_BYTES:
        raise TestbenchError(f"{log}: {what}; {out_dir}: cannot write (No space left on device: {free} bytes free)")
