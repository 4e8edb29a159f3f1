"""Fixtures of the RTL tests: the reference RTL's directory, the simulators, exported testbenches.

The RTL tests need Icarus Verilog (``iverilog``); ``make test`` installs Debian's package where
it is missing and the user is root.  Without it they are skipped, saying so.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ifproc.formats.reader import GoldenFile
from ifproc.formats.testbench import write_testbench

RTL_DIR = Path(__file__).resolve().parents[2] / "rtl"
NO_IVERILOG = "iverilog is not installed (make test installs Debian's iverilog as root; else: apt-get install iverilog)"


@pytest.fixture(scope="session")
def rtl_dir() -> Path:
    """The reference RTL, rtl/ of the checkout (files.f lists its sources in compile order)."""
    return RTL_DIR


@pytest.fixture(scope="session")
def iverilog() -> str:
    """The iverilog executable; the test is skipped, saying why, when there is none."""
    exe = shutil.which("iverilog")
    if exe is None:
        pytest.skip(NO_IVERILOG)
    return exe


@pytest.fixture(scope="session")
def testbench(fixtures_dir, tmp_path_factory):
    """testbench(name): fixtures/golden/NAME.mcap exported with --format testbench (once per session)."""
    made: dict[str, str] = {}

    def get(name: str) -> str:
        if name not in made:
            out = str(tmp_path_factory.mktemp("tb") / name)
            write_testbench(GoldenFile(str(fixtures_dir / "golden" / f"{name}.mcap")), out)
            made[name] = out
        return made[name]

    return get
