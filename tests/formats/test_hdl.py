"""The configuration packages of the testbench directory (ifproc.formats.hdl): they elaborate and
hold the configuration's values."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from ifproc.formats import hdl
from ifproc.formats.reader import GoldenFile


@pytest.fixture(params=["ci", "corners"])
def golden(request, fixtures_dir) -> GoldenFile:
    """ci (start at 0) and corners (start 677, beams of antenna subsets)."""
    return GoldenFile(str(fixtures_dir / "golden" / f"{request.param}.mcap"))


@pytest.mark.skipif(shutil.which("iverilog") is None, reason="iverilog is not installed (make test installs it)")
def test_the_systemverilog_package_elaborates(golden, tmp_path):
    pkg = tmp_path / f"{hdl.PACKAGE}.sv"
    pkg.write_text(hdl.sv_package(golden.config, golden.start_sample, "the test"))
    probe = tmp_path / "probe.sv"
    probe.write_text(
        "module probe;\n"
        "  import ifproc_cfg_pkg::*;\n"
        '  initial $display("%0d %0d %0d %0d", N_PATHS, START_SAMPLE, '
        "$signed(FIR_TABLE[FIR_TAP_BITS-1:0]), BEAM_FIRST_PATH[N_BEAMS*32 +: 32]);\n"
        "endmodule\n"
    )
    vvp = tmp_path / "probe.vvp"
    subprocess.run(["iverilog", "-g2012", "-o", str(vvp), str(pkg), str(probe)], check=True)
    got = subprocess.run(["vvp", str(vvp)], capture_output=True, text=True, check=True).stdout.split()
    cj = hdl.config_json(golden.config, golden.start_sample)
    assert [int(x) for x in got] == [len(cj["paths"]), cj["start_sample"], cj["fir"]["table"][0][0], len(cj["paths"])]


@pytest.mark.skipif(shutil.which("ghdl") is None, reason="ghdl is not installed (optional: the VHDL package check)")
def test_the_vhdl_package_analyses(golden, tmp_path):
    pkg = tmp_path / f"{hdl.PACKAGE}.vhd"
    pkg.write_text(hdl.vhdl_package(golden.config, golden.start_sample, "the test"))
    subprocess.run(["ghdl", "-a", "--std=08", f"--workdir={tmp_path}", str(pkg)], check=True, cwd=tmp_path)
