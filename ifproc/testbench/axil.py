"""The register-map front end: register loads written over AXI4-Lite with cocotbext-axi (docs/rtl.md).

The reference RTL's ``ifproc_axil_top`` (``rtl/ifproc_axil_top.sv``, ``rtl/vhdl/ifproc_axil_top.vhd``)
puts a register map on an AXI4-Lite slave ``s_axil_*`` in place of ``ifproc_top``'s load stream:
per path, shadow registers for each field of a delay and a coefficient load, and a COMMIT
register per kind that sends the path's shadow to the datapath as one load, in force from the
output sample its N_EFF registers name.  :class:`AxiLiteRegDriver` is the host: it writes every
load's fields, then its commit, as early as the DUT takes them (a commit's write response comes
once the datapath has the load), so the ADC driver's rule holds as with the stream.
"""

from __future__ import annotations

import logging

import cocotb
from cocotbext.axi import AxiLiteBus, AxiLiteMaster, AxiResp

from ..formats.tbdir import TestbenchDir, TestbenchError

TOPLEVEL = "ifproc_axil_top"
# The register map (byte addresses of 32-bit registers), as the RTL's header lists it.
REGMAP_ID = 0x1F0C_0001  # ID: the map's identity, version 1
ID, STATUS, N_PATHS = 0x000, 0x004, 0x008
PATH_BASE, PATH_STRIDE = 0x100, 0x40  # path p's registers at PATH_BASE + p * PATH_STRIDE
FIELDS = {
    "delay": {"n_eff_lo": 0x00, "n_eff_hi": 0x04, "tau0": 0x08, "tau1": 0x0C},
    "coeff": {"n_eff_lo": 0x10, "n_eff_hi": 0x14, "a0": 0x18, "a1": 0x1C, "b0": 0x20, "b1": 0x24},
}
COMMIT = {"delay": 0x30, "coeff": 0x34}
NO_LOAD = 1 << 64  # n_eff beyond every sample: no register load is outstanding


def path_register(path: int, offset: int) -> int:
    """The byte address of path `path`'s register at `offset` (a FIELDS or COMMIT value)."""
    return PATH_BASE + path * PATH_STRIDE + offset


def register_writes(kind: str, path: int, n_eff: int, fields: dict[str, int]) -> list[tuple[int, int]]:
    """The (address, 32-bit value) writes of one load: its fields, then its commit.

    Parameters
    ----------
    kind : str
        ``'delay'`` or ``'coeff'``.
    path : int
        The path index.
    n_eff : int
        The output sample at which the load takes effect.
    fields : dict of str to int
        ``tau0``, ``tau1`` or ``a0``, ``a1``, ``b0``, ``b1`` (signed values as two's complement).

    Returns
    -------
    list of (int, int)
    """
    values = {"n_eff_lo": n_eff & 0xFFFF_FFFF, "n_eff_hi": n_eff >> 32, **fields}
    writes = [(path_register(path, off), values[name] & 0xFFFF_FFFF) for name, off in FIELDS[kind].items()]
    return writes + [(path_register(path, COMMIT[kind]), 1)]


class AxiLiteRegDriver:
    """Writes every register load through the register map, in n_eff order, with an AxiLiteMaster.

    Parameters
    ----------
    dut : cocotb handle
        An ``ifproc_axil_top``.
    tb : TestbenchDir
        The exported directory.
    """

    # held low through reset; the master is made after it (its monitors read the DUT's outputs,
    # which are X before the reset's first edge)
    PORTS = ("s_axil_awvalid", "s_axil_wvalid", "s_axil_bready", "s_axil_arvalid", "s_axil_rready")

    def __init__(self, dut, tb: TestbenchDir):
        self.dut = dut
        self.n_paths = tb.manifest["counts"]["paths"]
        self.loads = tb.register_loads()
        self.sent = 0
        self.master = None
        self.errors: list[str] = []

    @property
    def first_pending(self) -> int:
        """n_eff of the first load whose commit the DUT has not answered (NO_LOAD when none)."""
        return self.loads[self.sent].n_eff if self.sent < len(self.loads) else NO_LOAD

    async def start(self) -> None:
        """Check the map (:meth:`check_map`), then write the loads in the background (:meth:`run`)."""
        self.master = AxiLiteMaster(AxiLiteBus.from_prefix(self.dut, "s_axil"), self.dut.clk, self.dut.rst)
        self.master.write_if.log.setLevel(logging.WARNING)  # not a line per write in sim.log
        self.master.read_if.log.setLevel(logging.WARNING)
        await self.check_map(self.n_paths)
        cocotb.start_soon(self.run())

    def sample(self) -> None:
        """Nothing per cycle: the writes run on their own."""

    def drive(self) -> None:
        """Nothing per cycle: the writes run on their own."""

    async def check_map(self, n_paths: int) -> None:
        """Read ID and N_PATHS: a DUT with another map, or another configuration, is refused."""
        got = {
            name: int.from_bytes((await self.master.read(a, 4)).data, "little")
            for name, a in (("ID", ID), ("N_PATHS", N_PATHS))
        }
        if got != {"ID": REGMAP_ID, "N_PATHS": n_paths}:
            raise TestbenchError(
                f"register map: read ID 0x{got['ID']:08x}, N_PATHS {got['N_PATHS']}; "
                f"expected 0x{REGMAP_ID:08x}, {n_paths} (is the DUT an ifproc_axil_top of this configuration?)"
            )

    async def run(self) -> None:
        """Send every load: its field writes and its commit, each awaited."""
        for ld in self.loads:
            for address, value in register_writes(ld.kind, ld.path, ld.n_eff, ld.fields):
                resp = await self.master.write(address, value.to_bytes(4, "little"))
                if resp.resp != AxiResp.OKAY:
                    self.errors.append(
                        f"register map: write 0x{value:08x} to 0x{address:04x} answered {resp.resp.name}"
                    )
                    return
            self.sent += 1
