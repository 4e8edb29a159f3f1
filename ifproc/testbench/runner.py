"""Builds an RTL with the exported configuration package and runs the kit on it under Icarus Verilog.

``python -m ifproc.testbench TB_DIR [--rtl rtl] [--out DIR] [--define NAME[=VALUE]]`` is the
command-line form (:mod:`ifproc.testbench.__main__`).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil

from ..formats.tbdir import TestbenchDir, TestbenchError
from .report import Report

TOPLEVEL = "ifproc_top"
TEST_MODULE = "ifproc.testbench.cocotb_test"
FILE_LIST = "files.f"  # the RTL's sources in compile order, one per line, relative to its directory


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
    TestbenchError
        If iverilog is not installed, the directory or the RTL is incomplete, the build fails,
        or the simulation ends without a report (the message names the log).
    """
    if shutil.which("iverilog") is None:
        raise TestbenchError(
            "iverilog: not found on PATH (Debian: apt-get install iverilog; `make test` does it as root)"
        )
    from cocotb_tools.runner import get_runner

    tb = TestbenchDir(tb_dir)
    sources = [tb.file(f"config/{tb.manifest['package']}.sv"), *rtl_sources(rtl_dir)]
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    report_path = os.path.join(out_dir, "report.json")
    if os.path.exists(report_path):
        os.remove(report_path)
    build_dir = os.path.join(out_dir, "build")
    log = os.path.join(out_dir, "sim.log")
    sim = get_runner("icarus")
    try:
        sim.build(
            sources=sources,
            hdl_toplevel=TOPLEVEL,
            build_dir=build_dir,
            defines=dict(defines or {}),
            always=True,
            waves=waves,
            timescale=("1ps", "1ps"),
            log_file=os.path.join(out_dir, "build.log"),
        )
    except (SystemExit, Exception) as e:  # the runner raises its own errors for a failed build
        raise TestbenchError(f"{out_dir}/build.log: the RTL does not build ({type(e).__name__}: {e})") from None
    # A failed cocotb test under pytest, or a simulator crash, exits: report.json tells which.
    with contextlib.suppress(SystemExit):
        sim.test(
            test_module=TEST_MODULE,
            hdl_toplevel=TOPLEVEL,
            build_dir=build_dir,
            test_dir=out_dir,
            results_xml=os.path.join(out_dir, "results.xml"),
            extra_env={"IFPROC_TB_DIR": os.path.abspath(tb_dir), "IFPROC_TB_OUT": out_dir},
            waves=waves,
            log_file=log,
        )
    try:
        with open(report_path) as f:
            return Report.from_json(json.load(f))
    except OSError:
        raise TestbenchError(f"{log}: the simulation ended without a report (see the log)") from None
