"""The register-map front end (ifproc.testbench.axil, rtl/ifproc_axil_top.sv and its VHDL twin): the
writes of a load, and the same bits as the load stream through cocotbext-axi's AxiLiteMaster."""

from __future__ import annotations

import pytest

from ifproc.testbench import axil
from ifproc.testbench.__main__ import main as kit_main
from ifproc.testbench.runner import run


def test_a_load_is_its_fields_then_its_commit():
    base = 0x100 + 3 * 0x40  # path 3
    assert axil.register_writes("delay", 3, (5 << 32) + 7, {"tau0": 1234, "tau1": -2}) == [
        (base + 0x00, 7),
        (base + 0x04, 5),
        (base + 0x08, 1234),
        (base + 0x0C, 0xFFFF_FFFE),  # two's complement: the RTL takes the field's low bits
        (base + 0x30, 1),
    ]
    writes = axil.register_writes("coeff", 0, 1030, {"a0": -1, "a1": 2, "b0": 3, "b1": -4})
    assert [a for a, _ in writes] == [0x110, 0x114, 0x118, 0x11C, 0x120, 0x124, 0x134]
    assert [v for _, v in writes] == [1030, 0, 0xFFFF_FFFF, 2, 3, 0xFFFF_FFFC, 1]


def test_an_unknown_front_end_is_one_line(testbench, tmp_path, capsys):
    assert kit_main([testbench("ci"), "--regs", "apb", "--out", str(tmp_path / "out")]) == 2
    assert (
        capsys.readouterr().err == "ifproc testbench: error: --regs: 'apb' is not a front end (one of stream, axil)\n"
    )


# ci and corners through the SystemVerilog wrapper, corners (every corner of the loads: a reset off
# an epoch, skipped epochs, 16 paths) through the VHDL one: the test budget of `make test`.
REGISTER_MAP_RUNS = [("ci", "icarus"), ("corners", "icarus"), ("corners", "ghdl")]


@pytest.mark.slow
@pytest.mark.parametrize("name, sim", REGISTER_MAP_RUNS)
def test_the_register_map_gives_the_same_bits(name, sim, testbench, simulator, tmp_path):
    report = run(testbench(name), str(tmp_path), str(simulator(sim)), sim=sim, regs="axil")
    assert report.ok, report.summary()
    assert report.outputs_seen == report.outputs_expected
    assert all(v["mismatches"] == 0 for v in report.stages.values())
