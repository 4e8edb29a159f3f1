"""Per-block summary channels: what a person plots (Foxglove's Plot panel, one message path each).

One JSON message (schema encoding jsonschema) per block and channel, stamped with the block's
first output sample:

* ``/summary/beam/POL/tT/bB`` (:data:`BEAM_SUMMARY_SCHEMA`): the beam's mean power over the
  block in dB re full scale and its saturated components in the block;
* ``/summary/path/aA/POL/tT/bB`` (:data:`PATH_SUMMARY_SCHEMA`): the path's saturated components
  in the block at fir, coeff and product, and its coefficient's magnitude and phase at the block's
  first output sample, from the registers.

They are for eyes: the sample channels and the register loads are the exact record.  The writer
side is :class:`Summarizer` (the recorder feeds it); :meth:`GoldenFile.summaries
<ifproc.formats.reader.GoldenFile.summaries>` reads them back.
"""

from __future__ import annotations

import bisect
import math
import operator

from ..datapath.config import Config
from .schema import Identity

SUMMARY_KIND = "summary"  # the channels' metadata `kind`
_TYPECODES = {1: "b", 2: "h", 4: "i", 8: "q"}

_BLOCK_FIELDS = {
    "n": {"type": "integer", "description": "first output sample of the block (log_time is its time)"},
    "n_samples": {"type": "integer", "description": "output samples in the block"},
}

BEAM_SUMMARY_SCHEMA = {
    "title": "ifproc.BeamSummary",
    "type": "object",
    "description": "One beam over one block: its power in dB re full scale and its saturations",
    "properties": {
        **_BLOCK_FIELDS,
        "power_dbfs": {
            "type": ["number", "null"],
            "description": "10 log10(mean(I^2 + Q^2) / 2^(2(B-1))) over the block, dB re full scale (dBFS) of the "
            "beam format sB.F: 0 dBFS is a complex tone of amplitude 2^(B-1) codes; null if every sample is 0",
        },
        "saturation": {
            "type": "integer",
            "description": "saturated components (I or Q) at the beam point in the block",
        },
    },
    "required": ["n", "n_samples", "power_dbfs", "saturation"],
}

_SATURATION_POINTS = ("fir", "coeff", "product")
PATH_SUMMARY_SCHEMA = {
    "title": "ifproc.PathSummary",
    "type": "object",
    "description": "One path over one block: its saturations per point and its coefficient at the block start",
    "properties": {
        **_BLOCK_FIELDS,
        "saturation": {
            "type": "object",
            "description": "saturated components (I or Q; a or b) in the block, per requantization point",
            "properties": {p: {"type": "integer"} for p in _SATURATION_POINTS},
            "required": list(_SATURATION_POINTS),
        },
        "coeff_magnitude": {
            "type": "number",
            "description": "|a + ib| at output sample n from the registers, a = (a0 * 2^slope_shift + a1 * t) * "
            "2^-(reg_frac + slope_shift), t = n mod coeff_period_samples (before requantization to coeff.out)",
        },
        "coeff_phase_deg": {"type": "number", "description": "arg(a + ib) in degrees, (-180, 180]"},
    },
    "required": ["n", "n_samples", "saturation", "coeff_magnitude", "coeff_phase_deg"],
}


def beam_summary_topic(ident: Identity) -> str:
    """``/summary/beam/X/t0/b0`` for the beam ``/beam/X/t0/b0``."""
    return "/summary" + ident.topic


def path_summary_topic(ident: Identity) -> str:
    """``/summary/path/a0/X/t0/b1`` for path (antenna 0, X, tuning 0, beam 1)."""
    return f"/summary/path/a{ident.antenna}/{ident.pol}/t{ident.tuning}/b{ident.beam}"


def power_dbfs(raw: memoryview, size: int, bits: int) -> float | None:
    """Mean I^2 + Q^2 of interleaved native integers (`size` bytes each) in dB re (2^(bits-1))^2;
    None for an all-zero block."""
    v = raw.cast(_TYPECODES[size])
    if not len(v):
        return None
    energy = sum(map(operator.mul, v, v))  # exact integers
    if not energy:
        return None
    return 10 * math.log10(energy / (len(v) // 2) / 4 ** (bits - 1))


class Summarizer:
    """The summary messages of each block, from what the recorder sees.

    It keeps every path's coefficient loads not yet superseded (they arrive ahead of the blocks),
    so that the coefficient at each block's start comes from the registers active there: the
    last load with n_eff <= n, the zero reset registers before the first (docs/fixed-point.md
    sections 3 and 6).
    """

    def __init__(self, config: Config, paths: list[Identity]):
        self.config = config
        self.paths = paths
        self._loads: list[list[tuple[int, tuple[int, int, int, int]]]] = [[] for _ in paths]

    def load_coeff(self, path: int, n: int, regs: tuple[int, int, int, int]) -> None:
        """A coefficient load (loads of a path arrive in increasing n)."""
        self._loads[path].append((n, regs))

    def coefficient(self, path: int, n: int) -> tuple[float, float]:
        """(magnitude, phase in degrees) of the path's coefficient at output sample `n`; loads
        before the active one are dropped (`n` does not decrease between calls)."""
        loads = self._loads[path]
        k = bisect.bisect_right(loads, n, key=operator.itemgetter(0))
        if k > 1:
            del loads[: k - 1]
        a0, a1, b0, b1 = loads[0][1] if k else (0, 0, 0, 0)
        c = self.config.coeff
        t = n % self.config.rates.coeff_period_samples
        scale = 2.0 ** -(c.reg_frac + c.slope_shift)
        a = ((a0 << c.slope_shift) + a1 * t) * scale
        b = ((b0 << c.slope_shift) + b1 * t) * scale
        return math.hypot(a, b), math.degrees(math.atan2(b, a))

    def path_message(self, path: int, first: int, n: int, saturation: dict[str, list[int]]) -> dict:
        mag, phase = self.coefficient(path, first)
        return {
            "n": first,
            "n_samples": n,
            "saturation": {p: saturation[p][path] for p in _SATURATION_POINTS},
            "coeff_magnitude": mag,
            "coeff_phase_deg": phase,
        }

    def beam_message(self, beam: int, first: int, n: int, row: memoryview, size: int, saturation: dict) -> dict:
        return {
            "n": first,
            "n_samples": n,
            "power_dbfs": power_dbfs(row, size, self.config.beam.format.bits),
            "saturation": saturation["beam"][beam],
        }
