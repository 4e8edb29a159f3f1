"""The cocotb test module the simulator runs (``ifproc.testbench.runner`` starts it).

Environment: ``IFPROC_TB_DIR``, the exported testbench directory; ``IFPROC_TB_OUT`` (optional),
where the DUT's outputs and ``report.json`` are written.
"""

from __future__ import annotations

import os

import cocotb

from ..formats.tbdir import TestbenchDir
from .kit import Kit


@cocotb.test()
async def golden_vectors(dut):
    """The whole exported run: every output sample of every stage and every saturation counter."""
    kit = Kit(dut, TestbenchDir(os.environ["IFPROC_TB_DIR"]))
    report = await kit.run()
    out = os.environ.get("IFPROC_TB_OUT")
    if out:
        kit.write_outputs(out, report)
    dut._log.info(report.summary())
    assert report.ok, report.summary()
