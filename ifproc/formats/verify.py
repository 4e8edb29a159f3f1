"""Compare an RTL simulation's output with a golden file, sample by sample (`ifproc verify`).

The golden side is an ``ifproc-golden`` MCAP file or a testbench directory that ``ifproc export
--format testbench`` wrote (its manifest.json lists every channel file).  The result is one of:

* a $readmemh hex file of one channel, as ``ifproc export --format hex`` writes it (word k =
  golden sample first_sample + k);
* an MCAP file in the golden format (every channel of the stage, or the selected one; its
  saturation counters are checked when it records them);
* a directory laid out like the testbench export: ``samples/<stage>/<stem>.hex`` (or
  ``<stem>.hex`` at its top), stems as :func:`~ifproc.formats.export.file_stem` names them, and
  optionally ``saturation.json`` in the export's form (its counters are then checked).  Every
  output stage with at least one file there is compared, each of its channels must be present;
  :func:`result_files` is the one place that knows the layout.

The whole golden range is compared unless `allow_partial`: a result that ends early, or starts
after the golden channel's first sample, is an error.  RTL output usually starts with pipeline
latency: `skip_words` drops the first words of a hex result, `first_sample` names the golden
sample its first kept word is, `find_latency` searches the offset (0 ... K words) at which the
result matches.  A result that differs but matches the golden shifted by a few words says so
(:attr:`ChannelResult.shift`).  Exit codes (:attr:`Report.exit_code`): 0 bit-exact, 1 samples or
counters differ (or no latency matches), 2 bad input (including, per channel, a result of the
wrong length or an unreadable file).
"""

from __future__ import annotations

import array
import json
import os
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from ..datapath.config import STAGES, Config
from ..errors import IfprocError, as_int, need_int
from ..files import write_atomic
from .export import file_stem, read_hex
from .reader import GoldenFile
from .schema import SAMPLE_STAGES, Identity, decode_block, stage_identities

MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_FIND_LATENCY = 1 << 20  # words searched by find_latency at most
MAX_REPORT = 1 << 20  # mismatches kept at most
MAX_INDEX = (1 << 53) - 1  # sample indices and word counts
HINT_SHIFTS = 64  # a differing result is tried shifted by up to this many words (or find_latency's K)
MIN_SHIFT_OVERLAP = 16  # samples a shifted match must span to be reported
MANIFEST = "manifest.json"  # of a testbench directory (ifproc.formats.testbench)
SATURATION_FILE = "saturation.json"
EXIT_OK, EXIT_MISMATCH, EXIT_ERROR = 0, 1, 2


@dataclass(frozen=True)
class Mismatch:
    """One sample where the result differs from the golden file.

    Attributes
    ----------
    ident : Identity
        The channel.
    sample : int
        The golden sample index.
    expected, got : tuple of (int, int)
        The golden and the result's ``(I, Q)`` (``(a, b)`` for stage ``'coeff'``), signed
        integer codes.
    bits : int
        Width of each component, for the hex rendering.
    where : str
        Where the result's sample is: ``'FILE:LINE'`` for a hex result, the topic for an MCAP
        result.
    """

    ident: Identity
    sample: int
    expected: tuple[int, int]
    got: tuple[int, int]
    bits: int
    where: str

    def describe(self) -> str:
        """One line for a person: stage, channel, sample, place, and both values in hex and decimal.

        Returns
        -------
        str
            E.g. ``stage beam, beam (pol X, tuning 0, beam 0), sample 17 (out.hex:19):
            expected I=0x0012 (18) Q=0xfffe (-2), got I=0x0013 (19) Q=0xfffe (-2)``.
        """
        names = ("a", "b") if self.ident.stage == "coeff" else ("I", "Q")
        digits = -(-self.bits // 4)
        mask = (1 << self.bits) - 1

        def fmt(pair: tuple[int, int]) -> str:
            return " ".join(f"{nm}=0x{v & mask:0{digits}x} ({v})" for nm, v in zip(names, pair))

        return (
            f"stage {self.ident.stage}, {self.ident.describe()}, sample {self.sample} ({self.where}): "
            f"expected {fmt(self.expected)}, got {fmt(self.got)}"
        )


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
            return f"no offset in [0, {self.latency_searched}] words matches" + _shift_note(self.shift)
        span = f"[{self.first_compared}, {self.first_compared + self.compared})" if self.compared else "[]"
        part = f" PARTIAL {span} of [{self.golden_range[0]}, {self.golden_range[1]})" if self.partial else ""
        lat = f", latency {self.latency} words" if self.latency else ""
        if not self.mismatches:
            return f"bit-exact{lat}{part}"
        at = f", first at sample {self.first[0].sample}" if self.first else ""
        return f"{self.mismatches} of {self.compared} differ{at}{lat}{part}{_shift_note(self.shift)}"


def _shift_note(shift: int | None) -> str:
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
    """

    stage: str
    counters: int
    differ: list[tuple[str, int, int]]
    result: str
    error: str | None = None

    @property
    def status(self) -> str:
        return "error" if self.error else "fail" if self.differ else "pass"

    def summary(self) -> str:
        if self.error:
            return f"ERROR {self.error}"
        if not self.differ:
            return f"{self.counters} counters equal"
        sel, want, got = self.differ[0]
        return f"{len(self.differ)} of {self.counters} counters differ, first {sel}: expected {want}, got {got}"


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
    seconds : float
        Time the comparison took.
    """

    golden: str = ""
    result: str = ""
    results: list[ChannelResult] = field(default_factory=list)
    saturation: list[SaturationCheck] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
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
        """0 when everything compared is bit-exact, 2 if a channel or counter had an error, else 1."""
        items = [*self.results, *self.saturation]
        if any(i.status == "error" for i in items):
            return EXIT_ERROR
        return EXIT_MISMATCH if any(i.status == "fail" for i in items) else EXIT_OK

    @property
    def ok(self) -> bool:
        """Whether every channel and counter compared matched (``exit_code == 0``)."""
        return self.exit_code == EXIT_OK


# -- the data of one channel -------------------------------------------------------------------------
@dataclass
class _Side:
    """One channel's samples as interleaved codes I0, Q0, I1, ... and where each one is."""

    first: int
    values: array.array  # 'q'
    lines: array.array | None = None  # hex: the line of each word
    name: str = ""  # the file or topic

    @property
    def n(self) -> int:
        return len(self.values) // 2

    def where(self, k: int) -> str:
        return f"{self.name}:{self.lines[k]}" if self.lines is not None else self.name

    def bytes(self) -> memoryview:
        return memoryview(self.values).cast("B")


def _hex_side(path: str, bits: int) -> _Side:
    values, lines = array.array("q"), array.array("q")
    for ln, i, q in read_hex(path, bits):
        values.append(i)
        values.append(q)
        lines.append(ln)
    return _Side(0, values, lines, path)


def _golden_sides(golden: GoldenFile, idents: list[Identity]) -> dict[str, _Side]:
    """Every channel of `idents` in one pass over the file."""
    sides = {i.topic: _Side(golden.channels[i.topic].first_sample or 0, array.array("q"), name=i.topic) for i in idents}
    seen: dict[str, int] = {}
    # GoldenFile streams single channels; one scan for many is this package's use of its iterator.
    for info, msg in golden._messages(set(sides)):
        seen[info.topic] = seen.get(info.topic, 0) + 1
        blk = decode_block(msg.data, info.ident, f"{golden.path}: {info.topic} message {seen[info.topic]}")
        sides[info.topic].values.extend(array.array("q", blk.values))
    return sides


# -- comparison ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Options:
    """How results are aligned and judged (:func:`verify`'s keyword arguments)."""

    skip_words: int = 0
    first_sample: int | None = None
    allow_partial: bool = False
    find_latency: int | None = None
    max_report: int = 10


def _equal(a: memoryview, b: memoryview) -> bool:
    return a == b  # byte views, compared in C; a difference in the first bytes ends it at once


def _matching_shift(exp: _Side, got: _Side, off: int, skip: int, limit: int = HINT_SHIFTS) -> int | None:
    """The smallest |s| <= limit at which the kept words got[skip:] equal the golden from index
    off + s over their whole overlap (at least MIN_SHIFT_OVERLAP samples), or None."""
    e, g = exp.bytes(), got.bytes()
    for mag in range(1, limit + 1):
        for s in (mag, -mag):
            e0, g0 = off + max(s, 0), skip + max(-s, 0)
            n = min(exp.n - e0, got.n - g0)
            if n >= MIN_SHIFT_OVERLAP and _equal(e[16 * e0 : 16 * (e0 + n)], g[16 * g0 : 16 * (g0 + n)]):
                return s
    return None


def _find_latency(exp: _Side, got: _Side, off: int, k_max: int) -> int | None:
    """The first d in [0, k_max] at which got[d:] equals the golden from index `off` (overlap >= 1)."""
    e, g = exp.bytes(), got.bytes()
    for d in range(k_max + 1):
        n = min(exp.n - off, got.n - d)
        if n < 1:
            return None
        if _equal(e[16 * off : 16 * (off + n)], g[16 * d : 16 * (d + n)]):
            return d
    return None


def _compare(ident: Identity, bits: int, exp: _Side, got: _Side, opt: _Options, budget: int, indexed: bool):
    """Compare one channel, keeping at most `budget` mismatches.  `indexed`: `got` carries its own
    first sample index (an MCAP result), else its word k after the skipped ones is golden sample
    first_sample + k.  A result of the wrong shape raises IfprocError."""
    end = exp.first + exp.n
    res = ChannelResult(ident, got.name, (exp.first, end))
    if indexed:
        start, skip = got.first, 0
        inside = exp.first <= got.first and got.first + got.n <= end and got.n
        if (got.first, got.n) != (exp.first, exp.n) and not (opt.allow_partial and inside):
            raise IfprocError(
                f"{got.name}: {ident.topic} holds samples [{got.first}, {got.first + got.n}); the golden file "
                f"[{exp.first}, {end})" + ("" if opt.allow_partial else " (--allow-partial compares a part)")
            )
    else:
        start = exp.first if opt.first_sample is None else opt.first_sample
        _check_start(ident, start, exp, end)
        skip = opt.skip_words
        if opt.find_latency is not None:
            res.latency_searched = opt.find_latency
            skip = _find_latency(exp, got, start - exp.first, opt.find_latency)
            if skip is None:
                res.shift = _matching_shift(exp, got, start - exp.first, 0, max(opt.find_latency, HINT_SHIFTS))
                return res
        _check_count(ident, exp, got, start, skip, end, opt.allow_partial)
        res.latency = skip if skip or opt.find_latency is not None else None
    n = min(got.n - skip, end - start)
    off = start - exp.first
    res.compared, res.first_compared = n, start
    res.partial = start > exp.first or start + n < end
    e, g = exp.values, got.values
    if not _equal(exp.bytes()[16 * off : 16 * (off + n)], got.bytes()[16 * skip : 16 * (skip + n)]):
        for k in range(n):
            ei, eq, gi, gq = e[2 * (off + k)], e[2 * (off + k) + 1], g[2 * (skip + k)], g[2 * (skip + k) + 1]
            if ei != gi or eq != gq:
                res.mismatches += 1
                if len(res.first) < budget:
                    res.first.append(Mismatch(ident, start + k, (ei, eq), (gi, gq), bits, got.where(skip + k)))
        res.shift = _matching_shift(exp, got, off, skip, max(opt.find_latency or 0, HINT_SHIFTS))
    return res


def _check_start(ident: Identity, start: int, exp: _Side, end: int) -> None:
    if not exp.first <= start < end:
        raise IfprocError(
            f"first_sample: {start} is outside the golden {ident.describe()} (stage {ident.stage}): "
            f"samples [{exp.first}, {end})"
        )


def _check_count(ident, exp: _Side, got: _Side, start: int, skip: int, end: int, allow_partial: bool) -> None:
    """A hex result must hold exactly the golden range from `start` (fewer with allow_partial)."""
    kept, want = got.n - skip, end - start
    where = f"the golden file's {ident.describe()} (stage {ident.stage}) has {want} samples from sample {start}"
    if kept <= 0:
        raise IfprocError(f"{got.name}: wrong word count: no words after the {skip} skipped; {where}")
    if kept > want:
        raise IfprocError(
            f"{got.name}: wrong word count: more than {want} words (word {want + 1} at line "
            f"{got.lines[skip + want]}); {where}{_shift_note(_matching_shift(exp, got, start - exp.first, skip))}"
        )
    if allow_partial:
        return
    if kept < want:
        raise IfprocError(
            f"{got.name}: wrong word count: {kept} words (ends at line {got.lines[-1]}); {where} "
            f"(--allow-partial compares only what the result holds)"
            f"{_shift_note(_matching_shift(exp, got, start - exp.first, skip))}"
        )
    if start > exp.first:
        raise IfprocError(
            f"first_sample: {start}: the result covers samples [{start}, {end}) of the golden "
            f"[{exp.first}, {end}); the first {start - exp.first} are not compared (--allow-partial accepts that)"
        )


# -- saturation counters ---------------------------------------------------------------------------
def _golden_saturation(golden: GoldenFile) -> dict[str, list[int]]:
    text = golden.metadata.get("ifproc-golden-end", {}).get("saturation", "{}") or "{}"
    try:
        sat = json.loads(text)
    except ValueError as e:
        raise IfprocError(f"{golden.path}: its saturation counters cannot be read ({e})") from None
    return sat if isinstance(sat, dict) else {}


def read_saturation_json(path: str) -> dict[str, list[int]]:
    """The counters of a ``saturation.json`` in the testbench export's form.

    Parameters
    ----------
    path : str
        The file: ``{"totals": {stage: [{"index": i, "count": n}, ...]}}``.

    Returns
    -------
    dict of str to list of int
        Per stage, the counters in index order.

    Raises
    ------
    IfprocError
        If the file does not read, is not JSON, or a field is missing or not a non-negative integer
        (the message names the file and the field).
    """
    try:
        with open(path) as f:
            doc = json.load(f)
    except OSError as e:
        raise IfprocError(f"{path}: cannot read ({e.strerror})") from None
    except ValueError as e:
        raise IfprocError(f"{path}: not JSON ({e})") from None
    totals = doc.get("totals") if isinstance(doc, dict) else None
    if not isinstance(totals, dict):
        raise IfprocError(f"{path}: no 'totals' table (the export's saturation.json form)")
    out = {}
    for stage, rows in totals.items():
        if not isinstance(rows, list):
            raise IfprocError(f"{path}: totals.{stage} is not a list")
        counts = {}
        for k, row in enumerate(rows):
            idx, n = (row.get("index"), row.get("count")) if isinstance(row, dict) else (None, None)
            for name, v in (("index", idx), ("count", n)):
                if as_int(v) is None or v < 0:
                    raise IfprocError(f"{path}: totals.{stage}[{k}].{name} = {v!r} is not a non-negative integer")
            counts[idx] = n
        if sorted(counts) != list(range(len(counts))):
            raise IfprocError(f"{path}: totals.{stage}: indices {sorted(counts)[:6]} are not 0 .. {len(counts) - 1}")
        out[stage] = [counts[i] for i in range(len(counts))]
    return out


def _check_saturation(cfg: Config, want: dict, got: dict, where: str) -> list[SaturationCheck]:
    """Every point whose counters both sides hold, in datapath order."""
    checks = []
    for stage in (s for s in STAGES if s in got and s in want):
        idents = stage_identities(cfg, "beam" if stage == "beam" else "fir")
        w, g = want[stage], got[stage]
        if len(g) != len(w):
            checks.append(SaturationCheck(stage, len(w), [], where, f"{len(g)} counters, the golden {len(w)}"))
            continue
        differ = [(i.selector, a, b) for i, a, b in zip(idents, w, g) if a != b]
        checks.append(SaturationCheck(stage, len(w), differ, where))
    return checks


# -- layouts -----------------------------------------------------------------------------------------
def result_files(directory: str, idents: list[Identity]) -> dict[str, str | None]:
    """Where a directory of RTL output holds each channel, laid out as the testbench export.

    Parameters
    ----------
    directory : str
        The result directory.
    idents : list of Identity
        The golden channels.

    Returns
    -------
    dict of str to str or None
        Per topic, ``DIR/samples/<stage>/<stem>.hex`` if it exists, else ``DIR/<stem>.hex`` if
        that exists (``ifproc export --format hex`` names), else None.
    """
    out = {}
    for ident in idents:
        stem = file_stem(ident) + ".hex"
        cands = (os.path.join(directory, "samples", ident.stage, stem), os.path.join(directory, stem))
        out[ident.topic] = next((c for c in cands if os.path.isfile(c)), None)
    return out


class _TestbenchGolden:
    """The golden side read from a testbench directory (manifest.json, its hex files)."""

    def __init__(self, directory: str):
        self.path = directory
        mpath = os.path.join(directory, MANIFEST)
        try:
            with open(mpath) as f:
                self.manifest = json.load(f)
        except OSError as e:
            raise IfprocError(
                f"{directory}: no readable {MANIFEST} ({e.strerror}): not a testbench directory"
            ) from None
        except ValueError as e:
            raise IfprocError(f"{mpath}: not JSON ({e})") from None
        files = self.manifest.get("files") if isinstance(self.manifest, dict) else None
        if not isinstance(files, list):
            raise IfprocError(f"{mpath}: no 'files' list (written by ifproc export --format testbench?)")
        self.config = Config.from_toml(os.path.join(directory, "config", "config.toml"))
        by_topic = {i.topic: i for s in SAMPLE_STAGES for i in stage_identities(self.config, s)}
        self.entries: dict[str, tuple[Identity, dict]] = {}
        for k, entry in enumerate(files):
            if isinstance(entry, dict) and entry.get("kind") == "samples":
                channel, first = entry.get("channel"), entry.get("first_sample", 0)
                topic = channel.get("topic") if isinstance(channel, dict) else None
                if (
                    topic not in by_topic
                    or as_int(entry.get("bits")) is None
                    or not isinstance(entry.get("path"), str)
                    or as_int(first) is None
                ):
                    raise IfprocError(
                        f"{mpath}: files[{k}] ({entry.get('path')!r}): unknown channel, or a path, bits or "
                        "first_sample of the wrong type"
                    )
                self.entries[topic] = (by_topic[topic], entry)
        if not self.entries:
            raise IfprocError(f"{mpath}: its 'files' list holds no sample channel (kind 'samples')")

    def select(self, stage: str | None, selector: str | None) -> list[Identity]:
        idents = [i for i, _ in self.entries.values() if stage is None or i.stage == stage]
        if selector is not None:
            idents = [i for i in idents if selector in (i.selector, i.topic)]
        if not idents:
            raise IfprocError(f"{self.path}: holds no channel of stage {stage} {selector or ''}".rstrip())
        return sorted(idents, key=lambda i: (SAMPLE_STAGES.index(i.stage), i.index))

    def side(self, ident: Identity) -> tuple[int, _Side]:
        _, entry = self.entries[ident.topic]
        side = _hex_side(os.path.join(self.path, *entry["path"].split("/")), entry["bits"])
        side.first = int(entry.get("first_sample", 0))
        return entry["bits"], side

    def saturation(self) -> dict[str, list[int]]:
        path = os.path.join(self.path, SATURATION_FILE)
        return read_saturation_json(path) if os.path.isfile(path) else {}


# -- the entry point -----------------------------------------------------------------------------
def verify(
    golden_path: str,
    result_path: str,
    stage: str | None = None,
    selector: str | None = None,
    max_report: int = 10,
    skip_words: int = 0,
    first_sample: int | None = None,
    allow_partial: bool = False,
    find_latency: int | None = None,
) -> Report:
    """Compare an RTL simulation's output with a golden file, sample by sample (``ifproc verify``).

    A mismatch is reported in the result, not raised.  With a single result file, a result of
    the wrong shape (another channel, sample range or word count) raises; with a result
    directory, each channel's problem is recorded in its :class:`ChannelResult` (``error``) and
    the other channels are still compared.

    Parameters
    ----------
    golden_path : str
        The golden file, or a testbench directory (``ifproc export --format testbench``).
    result_path : str
        A $readmemh hex file of one channel, an MCAP file in the golden format (told apart by its
        magic bytes), or a directory laid out like the testbench export (:func:`result_files`).
    stage : str, optional
        The stage to compare.  Needed for a hex result; otherwise None compares every output
        stage (not ``'adc'``) the result holds.
    selector : str, optional
        One channel of `stage`, as :meth:`GoldenFile.select` takes it.
    max_report : int, optional
        How many mismatches to keep, over all channels (default 10); all are counted.
    skip_words : int, optional
        Hex results (each file of a directory): words to drop from the start (pipeline latency).
    first_sample : int, optional
        Hex results: the golden sample that the first kept word is (default: the channel's
        first sample).
    allow_partial : bool, optional
        Compare what the result holds when it covers less than the golden range (ends early,
        starts later); the report says so (:attr:`Report.partial`).  Default False: an error.
    find_latency : int, optional
        Hex results: find the offset in [0, K] words at which the result matches (instead of
        `skip_words`), per channel.

    Returns
    -------
    Report
        Per channel results, saturation checks, notes; ``Report.exit_code`` is the verdict.

    Raises
    ------
    IfprocError
        Bad arguments (negative or conflicting values), unreadable or invalid files, a golden file
        without the stage or channel, a hex result without a stage or against several channels,
        a directory result against a single golden channel file, or (single result files) a
        result of the wrong shape.
    """
    opt = _Options(skip_words, first_sample, allow_partial, find_latency, max_report)
    _check_args(opt)
    t0 = time.perf_counter()
    if os.path.isdir(golden_path) and not os.path.isdir(result_path):
        raise IfprocError(
            f"{result_path}: a file where a directory is expected (the golden side {golden_path} is a "
            "testbench directory: give the directory of RTL output laid out the same way)"
        )
    golden = _TestbenchGolden(golden_path) if os.path.isdir(golden_path) else GoldenFile(golden_path)
    report = Report(golden_path, result_path)
    if os.path.isdir(result_path):
        _verify_directory(report, golden, result_path, stage, selector, opt)
    else:
        _verify_file(report, golden, result_path, stage, selector, opt)
    report.seconds = time.perf_counter() - t0
    return report


def _check_args(opt: _Options) -> None:
    for name, lo, hi in (
        ("max_report", 0, MAX_REPORT),
        ("skip_words", 0, MAX_INDEX),
        ("first_sample", 0, MAX_INDEX),
        ("find_latency", 0, MAX_FIND_LATENCY),
    ):
        v = getattr(opt, name)
        if v is not None:
            need_int(v, name, lo, hi, error=IfprocError)
    if opt.find_latency is not None and opt.skip_words:
        raise IfprocError("find_latency and skip_words: give one (find_latency searches the words to skip)")


def _is_mcap(path: str) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError as e:
        raise IfprocError(f"{path}: cannot read ({e.strerror})") from None


def _output_stages(stages, stage: str | None) -> list[str]:
    return [stage] if stage is not None else [s for s in stages if s != "adc"]


def _verify_file(report: Report, golden: GoldenFile, result_path: str, stage, selector, opt: _Options) -> None:
    if _is_mcap(result_path):
        if opt.skip_words or opt.first_sample is not None or opt.find_latency is not None:
            raise IfprocError(
                f"{result_path}: skip_words/first_sample/find_latency apply to hex results only; an MCAP "
                "result carries its own sample indices"
            )
        result = GoldenFile(result_path)
        idents = [i for s in _output_stages(golden.stages, stage) for i in golden.select(s, selector)]
        if stage is None:  # every output stage the result holds
            idents = [i for i in idents if i.stage in result.stages]
            if not idents:
                raise IfprocError(f"{result_path}: holds no output stage of {golden.path} ({', '.join(golden.stages)})")
        for ident in idents:
            info = result.channels.get(ident.topic)
            if info is None or info.ident is None:
                raise IfprocError(f"{result_path}: holds no {ident.topic} (stage {ident.stage}, {ident.describe()})")
        exp = _golden_sides(golden, idents)
        got = _golden_sides(result, idents)
        for ident in idents:
            got[ident.topic].name = f"{result_path}: {ident.topic}"
            bits, budget = golden.channels[ident.topic].bits, max(0, opt.max_report - len(report.first))
            report.results.append(_compare(ident, bits, exp[ident.topic], got[ident.topic], opt, budget, True))
        want, have = _golden_saturation(golden), _golden_saturation(result)
        report.saturation = _check_saturation(golden.config, want, have, result_path)
        if not have:
            report.notes.append(f"saturation: {result_path} records no counters (not checked)")
        return
    if stage is None:
        raise IfprocError(f"--stage: needed for a hex result (one of {', '.join(golden.stages)})")
    idents = golden.select(stage, selector)
    if len(idents) != 1:
        flag = "--beam" if stage == "beam" else "--path"
        raise IfprocError(
            f"{result_path}: a hex file holds one channel; stage {stage} of {golden.path} has "
            f"{len(idents)}: choose one with {flag} ({', '.join(i.selector for i in idents[:6])}"
            f"{', ...' if len(idents) > 6 else ''})"
        )
    ident = idents[0]
    bits = golden.channels[ident.topic].bits
    exp = _golden_sides(golden, idents)[ident.topic]
    report.results.append(_compare(ident, bits, exp, _hex_side(result_path, bits), opt, opt.max_report, False))


def _verify_directory(report: Report, golden, result_dir: str, stage, selector, opt: _Options) -> None:
    """Every channel file of the result directory's output stages; one channel's error is its row."""
    if isinstance(golden, _TestbenchGolden):
        idents = golden.select(stage, selector)
    else:
        idents = [i for s in _output_stages(golden.stages, stage) for i in golden.select(s, selector)]
    idents = [i for i in idents if i.stage != "adc" or stage == "adc"]
    files = result_files(result_dir, idents)
    present = {i.stage for i in idents if files[i.topic]}
    if not present:
        raise IfprocError(
            f"{result_dir}: no channel file of stage{'s' if stage is None else ''} "
            f"{stage or ', '.join(sorted({i.stage for i in idents}))} (expected samples/<stage>/<stem>.hex, "
            f"e.g. samples/{idents[0].stage}/{file_stem(idents[0])}.hex, or {file_stem(idents[0])}.hex)"
        )
    idents = [i for i in idents if i.stage in present]  # a stage the RTL does not dump is not compared
    skipped = sorted(set(_output_stages(_stages_of(golden), stage)) - present)
    report.notes += [f"stage {s}: no file in {result_dir} (not compared)" for s in skipped]
    expected = None if isinstance(golden, _TestbenchGolden) else _golden_sides(golden, idents)
    for ident in idents:
        path = files[ident.topic]
        if isinstance(golden, _TestbenchGolden):
            bits, exp = golden.side(ident)
        else:
            bits, exp = golden.channels[ident.topic].bits, expected[ident.topic]
        try:
            if path is None:
                raise IfprocError(f"missing: no {file_stem(ident)}.hex in {result_dir}")
            budget = max(0, opt.max_report - len(report.first))
            res = _compare(ident, bits, exp, _hex_side(path, bits), opt, budget, False)
        except IfprocError as e:
            res = ChannelResult(ident, path or result_dir, (exp.first, exp.first + exp.n), error=str(e))
        report.results.append(res)
    sat_path = os.path.join(result_dir, SATURATION_FILE)
    if os.path.isfile(sat_path):
        want = golden.saturation() if isinstance(golden, _TestbenchGolden) else _golden_saturation(golden)
        try:
            report.saturation = _check_saturation(golden.config, want, read_saturation_json(sat_path), sat_path)
        except IfprocError as e:  # its own row: the channels above still count
            report.saturation = [SaturationCheck("all", 0, [], sat_path, error=str(e))]
    else:
        report.notes.append(f"saturation: no {SATURATION_FILE} in {result_dir} (counters not checked)")


def _stages_of(golden) -> list[str]:
    if isinstance(golden, _TestbenchGolden):
        return sorted({i.stage for i, _ in golden.entries.values()}, key=SAMPLE_STAGES.index)
    return list(golden.stages)


# -- JUnit XML -----------------------------------------------------------------------------------
def write_junit(report: Report, path: str, error: str | None = None) -> None:
    """Write the report as JUnit XML: one test case per channel and per saturation point.

    The file is written under a temporary name in its directory and renamed when complete
    (:func:`ifproc.files.write_atomic`).

    Parameters
    ----------
    report : Report
        The outcome of :func:`verify` (possibly empty, with `error`).
    path : str
        The XML file.
    error : str, optional
        A failure of the whole comparison (bad input): written as one test case in error.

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
            el = ET.SubElement(case, tag, message=summary, type="mismatch" if tag == "failure" else "bad-input")
            el.text = "\n".join(f"MISMATCH {m.describe()}" for m in res.first) if res is not None else summary
    write_atomic(path, lambda f: ET.ElementTree(suites).write(f, encoding="utf-8", xml_declaration=True), mode="wb")
