"""The configuration packages of the testbench directory (ifproc.formats.hdl): they elaborate and
hold the configuration's values."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from ifproc.datapath.fixed import Overflow, Quantization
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


def test_one_numbering_of_the_modes_in_the_docs_the_packages_and_config_json(golden):
    """docs/fixed-point.md's mode tables, the packages' named constants and config.json number the
    modes as ifproc.Quantization and ifproc.Overflow do (the docs once listed SAT_SYM before SAT_ZERO)."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "fixed-point.md").read_text()
    in_docs = {name: int(code) for code, name in re.findall(r"^\| (\d) \| `([A-Z_]+)` \|", doc, re.M)}
    want = {m.name: int(m) for m in (*Quantization, *Overflow)}
    assert in_docs == want
    sv = hdl.sv_package(golden.config, golden.start_sample, "the test")
    vhd = hdl.vhdl_package(golden.config, golden.start_sample, "the test")
    for m in (*Quantization, *Overflow):
        name = f"{'Q' if isinstance(m, Quantization) else 'O'}_{m.name}"
        assert f"localparam int {name} = {int(m)};" in sv and f"constant {name} : integer := {int(m)};" in vhd
    cj = hdl.config_json(golden.config, golden.start_sample)
    assert cj["modes"] == {
        "quantization": {q.name: int(q) for q in Quantization},
        "overflow": {o.name: int(o) for o in Overflow},
    }
