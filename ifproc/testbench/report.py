"""The outcome of a kit run, as data: the first mismatch per stage, the counters, the verdict.

Written by the kit inside the simulator (``report.json``) and read back by the runner; no cocotb
here.  A mismatch is described by :class:`ifproc.formats.tbdir.Mismatch`, as ``ifproc verify``
describes one.
"""

from __future__ import annotations

from dataclasses import dataclass, field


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
        differ) and ``first`` (the first mismatch, ``Mismatch.describe()``, or None).
    first_stage : str or None
        The earliest stage of the datapath that differs: where to look first.
    saturation : dict
        Per point: ``compared`` (counters) and ``mismatches`` (lines naming the counter).
    errors : list of str
        Anything else (samples out of order, a timeout, a late register load).
    golden : dict
        The golden file's identity, from the manifest.
    run_id : str
        The id of the runner's run that wrote it (``ifproc.testbench.runner``): a report left by
        an earlier run is not taken for this one's.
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
    run_id: str = ""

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
