"""The outcome of ``ifproc verify`` (:func:`ifproc.formats.verify.verify`): per channel and per
saturation point, the verdict and the exit code, and the report as JUnit XML for CI.

:class:`~ifproc.formats.tbdir.Mismatch` (one differing sample) is the testbench directory's,
shared with the cocotb kit's report.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from ..errors import EXIT_BAD_INPUT, EXIT_NEGATIVE, EXIT_OK
from ..files import write_atomic
from .schema import Identity
from .tbdir import Mismatch


@dataclass
class ChannelResult:
    """The comparison of one channel.

    Attributes
    ----------
    ident : Identity
        The channel.
    result : str
        The result file (or topic) it was compared with.
    golden_range : tuple of (int, int)
        The golden channel's samples ``[first, end)``.
    compared : int
        Samples compared.
    first_compared : int or None
        Golden index of the first compared sample.
    mismatches : int
        Samples that differ.
    first : list of Mismatch
        The first of them (at most the report's `max_report`, over all channels).
    latency : int or None
        Words of the result dropped before its first compared word (given, or found).
    latency_searched : int or None
        With find_latency: the largest offset tried; ``latency`` None then means none matched.
    partial : bool
        Whether less than the golden range was compared (only with allow_partial).
    shift : int or None
        For a differing result: the shift s (words) at which it matches the golden exactly, its
        kept word k being golden sample ``first_compared + k + s``.
    error : str or None
        Why the channel could not be compared (a directory of results: the channel's line).
    """

    ident: Identity
    result: str
    golden_range: tuple[int, int]
    compared: int = 0
    first_compared: int | None = None
    mismatches: int = 0
    first: list[Mismatch] = field(default_factory=list)
    latency: int | None = None
    latency_searched: int | None = None
    partial: bool = False
    shift: int | None = None
    error: str | None = None

    @property
    def status(self) -> str:
        """``'error'``, ``'fail'`` (samples differ, or no latency matched) or ``'pass'``."""
        if self.error is not None:
            return "error"
        if self.mismatches or (self.latency_searched is not None and self.latency is None):
            return "fail"
        return "pass"

    def summary(self) -> str:
        """The channel's verdict in a few words (the table's last column, JUnit's message)."""
        if self.error is not None:
            return f"ERROR {self.error}"
        if self.latency_searched is not None and self.latency is None:
            return f"no offset in [0, {self.latency_searched}] words matches" + shift_note(self.shift)
        span = f"[{self.first_compared}, {self.first_compared + self.compared})" if self.compared else "[]"
        part = f" PARTIAL {span} of [{self.golden_range[0]}, {self.golden_range[1]})" if self.partial else ""
        lat = f", latency {self.latency} words" if self.latency else ""
        if not self.mismatches:
            return f"bit-exact{lat}{part}"
        at = f", first at sample {self.first[0].sample}" if self.first else ""
        return f"{self.mismatches} of {self.compared} differ{at}{lat}{part}{shift_note(self.shift)}"


def shift_note(shift: int | None) -> str:
    """What a result that matches shifted by `shift` words means for its latency ('' for None)."""
    if shift is None:
        return ""
    return f"; matches if shifted by {shift:+d} words" + (
        " (the result starts later: fewer latency words to skip, or a later --first-sample)"
        if shift > 0
        else " (the result has more leading words: skip more)"
    )


@dataclass
class SaturationCheck:
    """The saturation counters of one requantization point, golden against result.

    Attributes
    ----------
    stage : str
        The point (``'fir'``, ``'coeff'``, ``'product'``, ``'beam'``).
    counters : int
        Counters compared (one per path, or per beam).
    differ : list of tuple of (str, int, int)
        ``(selector, expected, got)`` of each counter that differs.
    result : str
        Where the result's counters come from.
    error : str or None
        Why they could not be compared (another number of counters).
    note : str
        For the first counter that differs: the golden's events and a guess of the bug's class
        (:meth:`ifproc.formats.diagnose.Diagnosis.explain_counter`), or empty.
    """

    stage: str
    counters: int
    differ: list[tuple[str, int, int]]
    result: str
    error: str | None = None
    note: str = ""

    @property
    def status(self) -> str:
        return "error" if self.error else "fail" if self.differ else "pass"

    def summary(self) -> str:
        if self.error:
            return f"ERROR {self.error}"
        if not self.differ:
            return f"{self.counters} counters equal"
        sel, want, got = self.differ[0]
        note = f"; {self.note}" if self.note else ""
        return f"{len(self.differ)} of {self.counters} counters differ, first {sel}: expected {want}, got {got}{note}"


@dataclass
class Report:
    """The outcome of :func:`verify`.

    Attributes
    ----------
    golden, result : str
        What was compared.
    results : list of ChannelResult
        One per channel, in comparison order.
    saturation : list of SaturationCheck
        The counters checked (empty when the result provides none).
    notes : list of str
        What was not checked and why (e.g. a result without saturation counters).
    extra : list of str
        Channel files of a result directory that no golden channel has (an error each; with
        ``allow_extra`` they are notes instead).
    seconds : float
        Time the comparison took.
    """

    golden: str = ""
    result: str = ""
    results: list[ChannelResult] = field(default_factory=list)
    saturation: list[SaturationCheck] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    extra: list[str] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def compared(self) -> int:
        """Samples compared, over every channel."""
        return sum(r.compared for r in self.results)

    @property
    def mismatches(self) -> int:
        """Samples that differ, over every channel."""
        return sum(r.mismatches for r in self.results)

    @property
    def first(self) -> list[Mismatch]:
        """The first mismatches, in comparison order."""
        return [m for r in self.results for m in r.first]

    @property
    def first_compared(self) -> int | None:
        """Golden index of the first compared sample of the first channel compared."""
        return next((r.first_compared for r in self.results if r.first_compared is not None), None)

    @property
    def channels(self) -> list[str]:
        """Selectors (``A/POL/T/B``, ``POL/T/B`` ...) of the channels compared, in order."""
        return [r.ident.selector for r in self.results]

    @property
    def partial(self) -> bool:
        """Whether some channel was compared over less than its golden range."""
        return any(r.partial for r in self.results)

    @property
    def exit_code(self) -> int:
        """0 when everything compared is bit-exact, 2 if a channel or counter had an error or a
        file is no golden channel's, else 1."""
        items = [*self.results, *self.saturation]
        if self.extra or any(i.status == "error" for i in items):
            return EXIT_BAD_INPUT
        return EXIT_NEGATIVE if any(i.status == "fail" for i in items) else EXIT_OK

    def extra_summary(self, path: str) -> str:
        """What an extra file (one of :attr:`extra`) is: its row and JUnit message."""
        return f"ERROR {path}: no channel of {self.golden} has this file name (--allow-extra ignores it)"

    @property
    def ok(self) -> bool:
        """Whether every channel and counter compared matched (``exit_code == 0``)."""
        return self.exit_code == EXIT_OK


def write_junit(report: Report, path: str, error: str | None = None, error_type: str = "bad-input") -> None:
    """Write the report as JUnit XML: one test case per channel, per saturation point and per
    extra file.

    The file is written under a temporary name in its directory and renamed when complete
    (:func:`ifproc.files.write_atomic`).

    Parameters
    ----------
    report : Report
        The outcome of :func:`verify` (possibly empty, with `error`).
    path : str
        The XML file.
    error : str, optional
        Why the whole comparison could not run (bad input, an interrupt, a bug): written as one
        test case in error.
    error_type : str, optional
        Its kind, the error's ``type`` (default ``bad-input``).

    Raises
    ------
    IfprocError
        If the file cannot be written.
    """
    cases = []
    for r in report.results:
        cases.append((f"ifproc.verify.{r.ident.stage}", r.ident.selector, r.status, r.summary(), r))
    for s in report.saturation:
        cases.append(("ifproc.verify.saturation", s.stage, s.status, s.summary(), None))
    for p in report.extra:
        cases.append(("ifproc.verify.extra", os.path.relpath(p, report.result), "error", report.extra_summary(p), None))
    if error is not None:
        cases.append(("ifproc.verify", os.path.basename(report.result) or "verify", "error", error, None))
    n_fail = sum(c[2] == "fail" for c in cases)
    n_err = sum(c[2] == "error" for c in cases)
    counts = {"tests": str(len(cases)), "failures": str(n_fail), "errors": str(n_err), "time": f"{report.seconds:.3f}"}
    suites = ET.Element("testsuites", name="ifproc verify", **counts)
    suite = ET.SubElement(suites, "testsuite", name=f"ifproc verify {report.golden}", skipped="0", **counts)
    props = ET.SubElement(suite, "properties")
    for name, value in (("golden", report.golden), ("result", report.result), *(("note", n) for n in report.notes)):
        ET.SubElement(props, "property", name=name, value=value)
    for classname, name, status, summary, res in cases:
        case = ET.SubElement(suite, "testcase", classname=classname, name=name, time="0")
        if status == "pass":
            ET.SubElement(case, "system-out").text = summary
        else:
            tag = "failure" if status == "fail" else "error"
            kind = "mismatch" if tag == "failure" else error_type if classname == "ifproc.verify" else "bad-input"
            el = ET.SubElement(case, tag, message=summary, type=kind)
            el.text = "\n".join(f"MISMATCH {m.describe()}" for m in res.first) if res is not None else summary
    write_atomic(path, lambda f: ET.ElementTree(suites).write(f, encoding="utf-8", xml_declaration=True), mode="wb")
