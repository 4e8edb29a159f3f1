"""The cocotb test module the simulator runs (``ifproc.testbench.runner`` starts it).

Environment: ``IFPROC_TB_DIR``, the exported testbench directory; ``IFPROC_TB_OUT`` (optional),
where the DUT's outputs and ``report.json`` are written; ``IFPROC_TB_RUN`` (optional), the
runner's id of the run, recorded in ``report.json``; ``IFPROC_TB_REGS`` (optional): ``axil`` for a
DUT with the register map (``ifproc_axil_top``, :mod:`ifproc.testbench.axil`), else the load
stream.
"""

from __future__ import annotations

import dataclasses
import os

import cocotb

from ..formats.tbdir import TestbenchDir
from .kit import Kit
from .runner import REGS_ENV, RUN_ENV


@cocotb.test()
async def golden_vectors(dut):
    """The whole exported run: every output sample of every stage and every saturation counter."""
    tb = TestbenchDir(os.environ["IFPROC_TB_DIR"])
    regs = None
    if os.environ.get(REGS_ENV) == "axil":
        from .axil import AxiLiteRegDriver  # cocotbext-axi: the rtl extra, needed for this front end only

        regs = AxiLiteRegDriver(dut, tb)
    kit = Kit(dut, tb, regs)
    report = dataclasses.replace(await kit.run(), run_id=os.environ.get(RUN_ENV, ""))
    out = os.environ.get("IFPROC_TB_OUT")
    if out:
        kit.write_outputs(out, report)
    dut._log.info(report.summary())
    assert report.ok, report.summary()
