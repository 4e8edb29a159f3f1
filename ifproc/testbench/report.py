"""The outcome of a kit run, as data: the first mismatch per stage, the counters, the verdict.

Written by the kit inside the simulator (``report.json``) and read back by the runner; no cocotb
here.
"""

from __future__ import annotations

from dataclasses import dataclass, field


def names(stage: str) -> tuple[str, str]:
    """The component names of a stage's samples: (a, b) for the coefficient, else (I, Q)."""
    return ("a", "b") if stage == "coeff" else ("I", "Q")


def signed(v: int, bits: int) -> int:
    """Read an unsigned `bits`-wide field as two's complement."""
    return v - (1 << bits) if v >> (bits - 1) else v


@dataclass
class Mismatch:
    """The first differing sample of one stage.

    Attributes
    ----------
    stage : str
        ``'fir'``, ``'coeff'``, ``'product'`` or ``'beam'``.
    sample : int
        The output sample index n.
    channel : dict
        The channel's identity from the manifest (``antenna``, ``pol``, ``tuning``, ``beam``,
        ``selector``, ...).
    expected, got : tuple of (int, int)
        ``(I, Q)`` (``(a, b)`` for coeff), signed integer codes.
    bits : int
        Width of each component.
    """

    stage: str
    sample: int
    channel: dict
    expected: tuple[int, int]
    got: tuple[int, int]
    bits: int

    def describe(self) -> str:
        """One line: stage, path or beam, sample index and both values in hex and decimal."""
        digits = -(-self.bits // 4)
        mask = (1 << self.bits) - 1
        pair_names = names(self.stage)

        def fmt(pair: tuple[int, int]) -> str:
            return " ".join(f"{nm}=0x{v & mask:0{digits}x} ({v})" for nm, v in zip(pair_names, pair))

        ch = self.channel
        who = (
            f"beam (pol {ch['pol']}, tuning {ch['tuning']}, beam {ch['beam']})"
            if self.stage == "beam"
            else f"path (antenna {ch['antenna']}, pol {ch['pol']}, tuning {ch['tuning']}, beam {ch['beam']})"
        )
        return (
            f"stage {self.stage}, {who} [{ch['selector']}], sample {self.sample}: "
            f"expected {fmt(self.expected)}, got {fmt(self.got)}"
        )


@dataclass
class Report:
    """The outcome of a run: what was compared and the first mismatch of every stage.

    Attributes
    ----------
    ok : bool
        Every sample of every stage and every saturation counter equal, nothing else wrong.
    outputs_expected, outputs_seen : int
        Output samples in the golden file and received from the DUT.
    cycles : int
        Clock cycles after reset.
    stages : dict
        Per stage: ``channels``, ``compared`` (samples), ``mismatches`` (channel samples that
        differ) and ``first`` (the first mismatch, :meth:`Mismatch.describe`, or None).
    first_stage : str or None
        The earliest stage of the datapath that differs: where to look first.
    saturation : dict
        Per point: ``compared`` (counters) and ``mismatches`` (lines naming the counter).
    errors : list of str
        Anything else (samples out of order, a timeout, a late register load).
    golden : dict
        The golden file's identity, from the manifest.
    """

    ok: bool
    outputs_expected: int
    outputs_seen: int
    cycles: int
    stages: dict
    first_stage: str | None
    saturation: dict
    errors: list[str] = field(default_factory=list)
    golden: dict = field(default_factory=dict)

    def summary(self) -> str:
        """Lines for a person: the verdict, then the first mismatch per stage and the counters."""
        name = self.golden.get("file", "?")
        if self.ok:
            n_sat = sum(v["compared"] for v in self.saturation.values())
            return (
                f"ifproc testbench: {name}: {self.outputs_seen} output samples bit-exact on every channel of "
                f"{', '.join(self.stages)}; {n_sat} saturation counters equal"
            )
        lines = [f"ifproc testbench: {name}: the DUT differs from the golden file"]
        if self.first_stage:
            lines[0] += f" (first at stage {self.first_stage})"
        for s, v in self.stages.items():
            if v["mismatches"]:
                lines.append(f"  MISMATCH {v['first']}; {v['mismatches']} channel samples of stage {s} differ")
        for s, v in self.saturation.items():
            lines += [f"  SATURATION {s}: {m}" for m in v["mismatches"]]
        lines += [f"  ERROR {e}" for e in self.errors]
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The report as JSON data (``report.json``); :meth:`from_json` reads it back."""
        return dict(self.__dict__)

    @classmethod
    def from_json(cls, data: dict) -> Report:
        """The report ``report.json`` holds."""
        return cls(**data)
