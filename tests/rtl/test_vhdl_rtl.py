"""The VHDL reference RTL (rtl/vhdl/) beyond bit-exactness, which test_reference_rtl.py checks on the
fixtures under GHDL: its injected bug is a top-level generic that the kit's --define sets."""

from __future__ import annotations

import pytest

from ifproc.testbench.runner import run

pytestmark = pytest.mark.slow


def test_the_coefficient_rounding_bug_is_a_generic_and_caught_on_corners(testbench, simulator, tmp_path):
    """As the SystemVerilog define (test_reference_rtl.py): the first tie with q even differs."""
    report = run(
        testbench("corners"), str(tmp_path), str(simulator("ghdl")), {"IFPROC_INJECT_COEFF_RND": 1}, sim="ghdl"
    )
    assert not report.ok and report.first_stage == "coeff"
    assert report.stages["coeff"]["first"].startswith(
        "stage coeff, path (antenna 1, pol X, tuning 0, beam 0) [1/X/0/0], sample 769: "
        "expected a=0x37334 (-36044) b=0x07332 (29490), got a=0x37334 (-36044) b=0x07333 (29491)"
    )
    assert not any(v["mismatches"] for v in report.saturation.values())  # it moves ties, saturates nothing
