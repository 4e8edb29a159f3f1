"""cocotb components: the drivers, the monitor and scoreboard, the saturation check (docs/rtl.md).

The DUT interface (the reference RTL's ``ifproc_top``, or any RTL with the same ports):

* ``clk``, ``rst`` (synchronous, active high), ``start_sample`` (n0, sampled during reset),
  ``ready`` (high once the reset state is computed);
* ``s_adc_tvalid`` / ``s_adc_tready`` / ``s_adc_tdata``: one input sample of every stream per
  beat, stream s at ``[s * 2B +: 2B]`` as ``{I, Q}``;
* ``s_reg_tvalid`` / ``s_reg_tready`` / ``s_reg_kind`` (0 delay, 1 coefficient) /
  ``s_reg_path`` / ``s_reg_tdata`` (the load's word, as in the exported ``regs/*.hex``), or, for
  ``ifproc_axil_top``, the register map on the AXI4-Lite slave ``s_axil_*``
  (:mod:`ifproc.testbench.axil`);
* ``m_out_tvalid``, ``m_out_n`` and ``m_beam_tdata`` (every beam), ``m_fir_tdata``,
  ``m_coeff_tdata``, ``m_product_tdata`` (every path), element i at ``[i * 2B +: 2B]``;
* optionally ``m_resampler_tdata``: the resampler tap, ``{u[31:0], tau[31:0]}`` of path i at
  ``[i * 64 +: 64]`` (docs/mcap.md), read and compared where the DUT has the port and the
  testbench holds the stage (a DUT without it is checked as before);
* ``sat_fir``, ``sat_coeff``, ``sat_product`` (per path), ``sat_beam`` (per beam): the
  saturation counters, equal-width fields; ``err_late_load`` (sticky).

One clocked coroutine (:meth:`Kit.run`) calls every component once per cycle, so that a clock
costs one trigger in Python: signals are sampled at the rising edge (the values the DUT's
flip-flops see) and the next beats driven after it.
"""

from __future__ import annotations

import json
import os

from cocotb.clock import Clock
from cocotb.triggers import RisingEdge

from ..files import OutputSet
from ..formats.tbdir import (
    REG_KIND_CODES,
    SATURATION_FILE,
    Mismatch,
    TestbenchDir,
    TestbenchError,
    describe_channel,
    hex_word,
    unpack_word,
)
from .report import Report

CLOCK_PS = 6452  # one input sample per clock: about 155 MHz
RESET_CYCLES = 4
NO_LOAD = 1 << 64  # n_eff beyond every sample: no register load is outstanding


def read(handle) -> int:
    """A DUT signal's value as an unsigned integer; X or Z bits are a TestbenchError naming it."""
    try:
        return int(handle.value)
    except ValueError:
        raise TestbenchError(f"DUT signal {handle._path} = {handle.value}: X or Z bits") from None


def has_port(dut, name: str) -> bool:
    """Whether the DUT has a signal `name` (an optional port such as ``m_resampler_tdata``)."""
    try:
        getattr(dut, name)
    except AttributeError:
        return False
    return True


class AdcDriver:
    """Streams the exported input, one sample of every stream per beat, one beat per clock.

    A beat that would complete an output whose register loads have not all been handed to the
    DUT is held back (the only gaps in the 155-in / 103-out pattern): input m completes the outputs
    n with q(n) + 5 <= m (docs/fixed-point.md section 10).

    Parameters
    ----------
    dut : cocotb handle
        The DUT.
    tb : TestbenchDir
        The exported directory.
    """

    def __init__(self, dut, tb: TestbenchDir):
        streams = tb.channels("adc")
        if not streams:
            raise TestbenchError(f"{tb.path}: the testbench holds no ADC input (stage adc)")
        self.dut = dut
        width = 2 * streams[0]["bits"]
        columns = [tb.words(e) for e in streams]
        self.beats = [sum(w << (s * width) for s, w in enumerate(ws)) for ws in zip(*columns)]
        self.m0 = streams[0]["first_sample"]
        self.r_num, self.r_den = tb.config_json["ratio"]["r_num"], tb.config_json["ratio"]["r_den"]
        self.sent = 0
        self.driven = -1  # the beat on the data lines
        self.valid = False

    def last_output_of(self, m: int) -> int:
        """The last output sample that input m completes: the largest n with q(n) + 5 <= m."""
        return ((m - 4) * self.r_den - 1) // self.r_num

    def accepted(self) -> None:
        """The beat on the port was taken at this edge."""
        self.sent += 1

    def drive(self, first_load_pending: int) -> None:
        """Drive the next beat, unless it would complete output `first_load_pending` or a later one."""
        ok = self.sent < len(self.beats) and self.last_output_of(self.m0 + self.sent) < first_load_pending
        if ok and self.driven != self.sent:
            self.dut.s_adc_tdata.value = self.beats[self.sent]
            self.driven = self.sent
        if ok != self.valid:
            self.dut.s_adc_tvalid.value = int(ok)
            self.valid = ok


class RegDriver:
    """Sends every register load on the register port, in n_eff order, as early as the DUT takes them.

    The kit calls :meth:`start` after reset, then :meth:`sample` after each rising edge and
    :meth:`drive` before the next (:class:`ifproc.testbench.axil.AxiLiteRegDriver` has the same
    interface).

    Parameters
    ----------
    dut : cocotb handle
        The DUT.
    tb : TestbenchDir
        The exported directory.
    """

    PORTS = ("s_reg_tvalid", "s_reg_kind", "s_reg_path", "s_reg_tdata")  # zero in reset

    def __init__(self, dut, tb: TestbenchDir):
        self.dut = dut
        self.loads = tb.register_loads()
        self.sent = 0
        self.driven = -1  # the load on the data lines
        self.valid = False
        self.errors: list[str] = []

    async def start(self) -> None:
        """Nothing to do before the first cycle: the port is driven cycle by cycle."""

    def sample(self) -> None:
        """Note a load taken at this edge."""
        if self.valid and read(self.dut.s_reg_tready):
            self.accepted()

    @property
    def first_pending(self) -> int:
        """n_eff of the first load not yet taken by the DUT (NO_LOAD when all are)."""
        return self.loads[self.sent].n_eff if self.sent < len(self.loads) else NO_LOAD

    def accepted(self) -> None:
        """The load on the port was taken at this edge."""
        self.sent += 1

    def drive(self) -> None:
        """Drive the next load (or nothing); the port is written only when its beat changes."""
        if self.sent < len(self.loads):
            if self.driven != self.sent:
                ld = self.loads[self.sent]
                self.dut.s_reg_kind.value = REG_KIND_CODES[ld.kind]
                self.dut.s_reg_path.value = ld.path
                self.dut.s_reg_tdata.value = ld.word
                self.driven = self.sent
            if not self.valid:
                self.dut.s_reg_tvalid.value = 1
                self.valid = True
        elif self.valid:
            self.dut.s_reg_tvalid.value = 0
            self.valid = False


class Scoreboard:
    """Compares the DUT's output of every sample and stage with the golden words, as they come.

    Parameters
    ----------
    tb : TestbenchDir
        The exported directory: ``samples/<stage>/*.hex`` for fir, coeff, product (when
        recorded) and beam.
    taps : tuple of str
        Diagnostic taps the DUT also outputs (``'resampler'``), compared first where the
        testbench holds them.
    """

    def __init__(self, tb: TestbenchDir, taps: tuple[str, ...] = ()):
        self.first_sample = tb.manifest["start_sample"]
        self.expected_count = tb.manifest["counts"]["output_samples"]
        self.stages = [s for s in taps if tb.channels(s)] + tb.output_stages
        self.channels = {s: tb.channels(s) for s in self.stages}
        self.bits = {s: self.channels[s][0]["bits"] for s in self.stages}
        self.expected = {}
        for s in self.stages:
            width = 2 * self.bits[s]
            cols = [tb.words(e) for e in self.channels[s]]
            self.expected[s] = [sum(w << (c * width) for c, w in enumerate(ws)) for ws in zip(*cols)]
        self.got: dict[str, list[int]] = {s: [] for s in self.stages}
        self.mismatches = dict.fromkeys(self.stages, 0)
        self.first: dict[str, Mismatch] = {}
        self.errors: list[str] = []

    @property
    def seen(self) -> int:
        """Output samples received so far."""
        return len(self.got[self.stages[0]])

    @property
    def done(self) -> bool:
        """Every expected output sample has arrived (or the order broke)."""
        return self.seen >= self.expected_count or bool(self.errors)

    def sample(self, n: int, buses: dict[str, int]) -> None:
        """Check output sample `n`: `buses` holds each stage's whole output bus as an integer."""
        k = self.seen
        if n != self.first_sample + k:
            self.errors.append(
                f"output sample index {n} arrived where {self.first_sample + k} was due "
                f"({k} of {self.expected_count} samples received)"
            )
            return
        for s in self.stages:
            got = buses[s]
            self.got[s].append(got)
            if got != self.expected[s][k]:
                self._diff(s, n, self.expected[s][k], got)

    def _diff(self, stage: str, n: int, exp: int, got: int) -> None:
        bits = self.bits[stage]
        width = 2 * bits
        for c, entry in enumerate(self.channels[stage]):
            e, g = (exp >> (c * width)) & ((1 << width) - 1), (got >> (c * width)) & ((1 << width) - 1)
            if e != g:
                self.mismatches[stage] += 1
                if stage not in self.first:
                    ch = entry["channel"]
                    who = describe_channel(stage, ch["antenna"], ch["pol"], ch["tuning"], ch["beam"])
                    self.first[stage] = Mismatch(
                        stage, f"{who} [{ch['selector']}]", n, unpack_word(e, bits), unpack_word(g, bits), bits
                    )

    def channel_words(self, stage: str, c: int) -> list[int]:
        """The words the DUT gave for channel `c` of `stage`, in sample order."""
        width = 2 * self.bits[stage]
        return [(bus >> (c * width)) & ((1 << width) - 1) for bus in self.got[stage]]


class Kit:
    """Drives the DUT through a whole exported run and checks it.

    Parameters
    ----------
    dut : cocotb handle
        The DUT (ports as this module's docstring lists them).
    tb : TestbenchDir
        The exported directory.
    regs : RegDriver or AxiLiteRegDriver, optional
        The register-load driver (default: :class:`RegDriver` on the load stream).
    """

    def __init__(self, dut, tb: TestbenchDir, regs=None):
        self.dut, self.tb = dut, tb
        self.adc = AdcDriver(dut, tb)
        self.regs = RegDriver(dut, tb) if regs is None else regs
        self.board = Scoreboard(tb, ("resampler",) if has_port(dut, "m_resampler_tdata") else ())
        self.ports = {s: getattr(dut, f"m_{s}_tdata") for s in self.board.stages}
        n_delay = tb.manifest["counts"]["delay_loads"]
        # inputs, the reset computation and each delay load's divisions, with a wide margin
        # (and the register map's bus writes, a few cycles each)
        self.max_cycles = 4 * len(self.adc.beats) + 2000 * (n_delay + 1) + 50 * len(self.regs.loads) + 10_000
        self.cycles = 0

    async def _reset(self) -> None:
        dut = self.dut
        for name in ("s_adc_tvalid", "s_adc_tdata", *self.regs.PORTS):
            getattr(dut, name).value = 0
        dut.start_sample.value = self.tb.manifest["start_sample"]
        dut.rst.value = 1
        for _ in range(RESET_CYCLES):
            await RisingEdge(dut.clk)
        dut.rst.value = 0
        while True:
            await RisingEdge(dut.clk)
            self.cycles += 1
            if read(dut.ready):
                return
            if self.cycles > self.max_cycles:
                raise TestbenchError(f"the DUT did not raise `ready` within {self.max_cycles} cycles of reset")

    async def run(self) -> Report:
        """Reset the DUT, stream the run, compare every output and the saturation counters.

        Returns
        -------
        Report
            The verdict and the first mismatch of every stage.
        """
        dut, adc, regs, board = self.dut, self.adc, self.regs, self.board
        Clock(dut.clk, CLOCK_PS, unit="ps", impl="gpi").start()
        try:
            await self._reset()
            await regs.start()
        except TestbenchError as e:
            board.errors.append(str(e))
            return self._report()
        regs.drive()
        adc.drive(regs.first_pending)
        while not board.done:
            await RisingEdge(dut.clk)
            self.cycles += 1
            try:
                regs.sample()
                if adc.valid and read(dut.s_adc_tready):
                    adc.accepted()
                if read(dut.m_out_tvalid):
                    board.sample(read(dut.m_out_n), {s: read(h) for s, h in self.ports.items()})
            except TestbenchError as e:
                board.errors.append(f"cycle {self.cycles}: {e}")
                break
            regs.drive()
            adc.drive(regs.first_pending)
            if self.cycles > self.max_cycles:
                board.errors.append(
                    f"timeout: {board.seen} of {board.expected_count} output samples after {self.cycles} cycles "
                    f"({adc.sent} of {len(adc.beats)} input beats and {regs.sent} of {len(regs.loads)} register "
                    "loads taken)"
                )
                break
        for _ in range(3):  # the counters count the last outputs' events a cycle after them
            await RisingEdge(dut.clk)
        return self._report()

    def dut_counters(self, stage: str) -> list[int]:
        """The DUT's saturation counters of one point, per path (fir, coeff, product) or beam."""
        handle = getattr(self.dut, f"sat_{stage}")
        n = len(self.tb.rows(stage))
        width = len(handle) // n
        bus = read(handle)
        return [(bus >> (i * width)) & ((1 << width) - 1) for i in range(n)]

    def _saturation(self) -> dict:
        out = {}
        for stage, want in self.tb.saturation().items():
            rows = self.tb.rows(stage)
            try:
                got = self.dut_counters(stage)
            except TestbenchError as e:
                out[stage] = {"compared": len(want), "mismatches": [str(e)]}
                continue
            out[stage] = {
                "compared": len(want),
                "mismatches": [
                    f"{'beam' if stage == 'beam' else 'path'} {rows[i]['selector']} (index {i}): expected {w}, got {g}"
                    for i, (w, g) in enumerate(zip(want, got))
                    if w != g
                ],
            }
        return out

    def _report(self) -> Report:
        board = self.board
        errors = list(board.errors) + self.regs.errors
        if board.seen < board.expected_count and not errors:
            errors.append(f"{board.seen} of {board.expected_count} output samples received")
        try:
            if read(self.dut.err_late_load):
                errors.append("err_late_load: a register load was still pending after its n_eff (driver too late)")
        except TestbenchError as e:
            errors.append(str(e))
        stages = {
            s: {
                "channels": len(board.channels[s]),
                "compared": board.seen,
                "mismatches": board.mismatches[s],
                "first": board.first[s].describe() if s in board.first else None,
            }
            for s in board.stages
        }
        sat = self._saturation()
        first_stage = next((s for s in board.stages if board.mismatches[s]), None)
        ok = first_stage is None and not errors and not any(v["mismatches"] for v in sat.values())
        return Report(
            ok,
            board.expected_count,
            board.seen,
            self.cycles,
            stages,
            first_stage,
            sat,
            errors,
            self.tb.manifest["golden"],
        )

    def write_outputs(self, out_dir: str, report: Report) -> None:
        """Write what the DUT produced, laid out as the testbench directory: ``samples/<stage>/<stem>.hex``,
        ``saturation.json`` (the DUT's counters) and ``report.json``, as one set: renamed together
        once all are complete, over the previous run's, whose channel files this run does not
        write are removed (:class:`ifproc.files.OutputSet`).

        Parameters
        ----------
        out_dir : str
            The directory (created if missing).
        report : Report
            The run's report (:meth:`run`).
        """
        board = self.board
        written = []
        with OutputSet() as out:
            for s in board.stages:
                os.makedirs(os.path.join(out_dir, "samples", s), exist_ok=True)
                for c, entry in enumerate(board.channels[s]):
                    written.append(os.path.join(out_dir, *entry["path"].split("/")))
                    with out.open(written[-1]) as f:
                        f.write(f"// DUT output, {entry['holds']}, from sample {board.first_sample}\n")
                        f.write("".join(f"{hex_word(w, 2 * board.bits[s])}\n" for w in board.channel_words(s, c)))
            totals = {}
            for stage in self.tb.saturation():
                rows = self.tb.rows(stage)
                try:
                    counts = self.dut_counters(stage)
                except TestbenchError:  # X counters: the report says so; nothing to write
                    continue
                totals[stage] = [
                    {"index": i, "selector": r["selector"], "count": c} for i, (r, c) in enumerate(zip(rows, counts))
                ]
            with out.open(os.path.join(out_dir, SATURATION_FILE)) as f:
                what = "the DUT's saturation counters at the end of the run"
                json.dump({"what": what, "totals": totals}, f, indent=1)
            with out.open(os.path.join(out_dir, "report.json")) as f:
                json.dump(report.to_json(), f, indent=1)
            samples = os.path.join(out_dir, "samples")
            earlier = {os.path.join(d, n) for d, _, names in os.walk(samples) for n in names if n.endswith(".hex")}
            out.commit(remove=tuple(sorted(earlier - set(written))))
