"""The reference RTLs under cocotb on the golden fixtures, SystemVerilog under Icarus and Verilator,
VHDL under GHDL: bit-exact on every channel and every saturation counter, and an injected bug
caught with a report naming stage, path and sample."""

from __future__ import annotations

import shutil

import pytest

from ifproc.cli import main as cli_main
from ifproc.formats.tbdir import TestbenchDir, read_words
from ifproc.formats.verify import verify
from ifproc.testbench.__main__ import main as kit_main
from ifproc.testbench.runner import run

pytestmark = pytest.mark.slow

# The injected bug of docs/rtl.md: coefficient rounding RND where the configuration says RND_CONV.
COEFF_RND_BUG = "IFPROC_INJECT_COEFF_RND"


@pytest.mark.parametrize("sim", ["icarus", "verilator", "ghdl"])  # ghdl: the VHDL reference RTL, rtl/vhdl
@pytest.mark.parametrize("name", ["ci", "ci_modes", "corners"])
def test_bit_exact_on_every_channel_and_counter(name, sim, testbench, simulator, fixtures_dir, tmp_path):
    tb_dir = testbench(name)
    report = run(tb_dir, str(tmp_path), str(simulator(sim)), sim=sim)
    assert report.ok, report.summary()
    tb = TestbenchDir(tb_dir)
    assert report.outputs_seen == report.outputs_expected == tb.manifest["counts"]["output_samples"]
    # the resampler tap too (the reference RTLs have m_resampler_tdata) where the golden file
    # records it: ci and corners; ci_modes is a file without it, which the kit reads as before
    taps = ["resampler"] if name != "ci_modes" else []
    assert bool(tb.channels("resampler")) == bool(taps)
    assert list(report.stages) == [*taps, "fir", "coeff", "product", "beam"]
    assert all(v["compared"] == report.outputs_seen and v["mismatches"] == 0 for v in report.stages.values())
    golden_sat = tb.saturation()
    assert {s: v["compared"] for s, v in report.saturation.items()} == {s: len(c) for s, c in golden_sat.items()}
    # the DUT's output, written in the testbench layout, is the golden one word for word
    for stage in (*taps, "fir", "coeff", "product", "beam"):
        assert tb.channels(stage)
        for entry in tb.channels(stage):
            assert read_words(str(tmp_path / entry["path"])) == tb.words(entry), entry["path"]
    # ... and so ifproc verify's directory mode finds it and its counters equal
    assert cli_main(["verify", str(fixtures_dir / "golden" / f"{name}.mcap"), str(tmp_path)]) == 0
    v = verify(str(fixtures_dir / "golden" / f"{name}.mcap"), str(tmp_path))
    compared = {r.ident.stage for r in v.results if r.compared}
    assert compared == {*taps, "fir", "coeff", "product", "beam"}, compared
    assert v.exit_code == 0


def test_coefficient_rounding_bug_is_caught_on_corners(testbench, rtl_dir, iverilog, tmp_path, capsys):
    """ci does not catch it (its few exact coefficient ties fall where RND and RND_CONV agree):
    corners drives the coefficient requantization through ties with q even."""
    rc = kit_main([testbench("corners"), "--rtl", str(rtl_dir), "--out", str(tmp_path), "--define", COEFF_RND_BUG])
    out = capsys.readouterr().out
    assert rc == 1, out
    lines = out.splitlines()
    assert lines[0] == "ifproc testbench: corners.mcap: the DUT differs from the golden file (first at stage coeff)"
    assert lines[1].startswith(
        "  MISMATCH stage coeff, path (antenna 1, pol X, tuning 0, beam 0) [1/X/0/0], sample 769: "
        "expected a=0x37334 (-36044) b=0x07332 (29490), got a=0x37334 (-36044) b=0x07333 (29491); "
    )
    assert lines[2].startswith("  MISMATCH stage product,") and lines[3].startswith("  MISMATCH stage beam,")
    assert all("SATURATION" not in ln for ln in lines)  # the bug moves ties, it saturates nothing


def test_a_dut_without_the_resampler_port_is_checked_as_before(testbench, rtl_dir, iverilog, fixtures_dir, tmp_path):
    """m_resampler_tdata is optional: a team's RTL without it (here the reference RTL with the port
    cut out) passes ci on the other stages, its output directory holds no resampler files, and
    ifproc verify compares the rest."""
    own = tmp_path / "rtl"
    shutil.copytree(rtl_dir, own, ignore=shutil.ignore_patterns("vhdl"))
    for name in ("ifproc_top.sv", "ifproc_axil_top.sv"):
        src = (own / name).read_text()
        (own / name).write_text("".join(ln for ln in src.splitlines(True) if "m_resampler_tdata" not in ln))
    assert "m_resampler_tdata" not in (own / "ifproc_top.sv").read_text()
    out = tmp_path / "out"
    report = run(testbench("ci"), str(out), str(own))
    assert report.ok, report.summary()
    assert list(report.stages) == ["fir", "coeff", "product", "beam"]
    assert not (out / "samples" / "resampler").exists()
    v = verify(str(fixtures_dir / "golden" / "ci.mcap"), str(out))
    assert v.exit_code == 0 and {r.ident.stage for r in v.results} == {"fir", "coeff", "product", "beam"}
