"""Compare an RTL simulation's output with a golden file, sample by sample (`ifproc verify`).

The golden side is an ``ifproc-golden`` MCAP file or a testbench directory that ``ifproc export
--format testbench`` wrote (:class:`~ifproc.formats.tbdir.TestbenchDir` reads it and checks it
whole, as the cocotb kit does).  The result is one of:

* a $readmemh hex file of one channel, as ``ifproc export --format hex`` writes it (word k =
  golden sample first_sample + k);
* an MCAP file in the golden format (every channel of the stage, or the selected one; its
  saturation counters are checked when it records them);
* a directory laid out like the testbench export: ``samples/<stage>/<stem>.hex`` (or
  ``<stem>.hex`` at its top), stems as :func:`~ifproc.formats.export.file_stem` names them, and
  optionally ``saturation.json`` in the export's form (its counters are then checked).  Every
  output stage with at least one file there is compared, each of its channels must be present,
  and a channel file that is none of the golden side's (:func:`extra_files`) is an error unless
  `allow_extra`; :func:`result_files` is the one place that knows the layout.

The whole golden range is compared unless `allow_partial`: a result that ends early, or starts
after the golden channel's first sample, is an error.  RTL output usually starts with pipeline
latency: `skip_words` drops the first words of a hex result, `first_sample` names the golden
sample its first kept word is, `find_latency` searches the offset (0 ... K words) at which the
result matches.  A result that differs but matches the golden shifted by a few words says so
(:attr:`ChannelResult.shift`).  The outcome is a :class:`~ifproc.formats.report.Report`; its exit
codes (:attr:`Report.exit_code`): 0 bit-exact, 1 samples or counters differ (or no latency
matches), 2 bad input (including, per channel, a result of the wrong length or an unreadable file).
"""

from __future__ import annotations

import array
import json
import os
import re
import time
from dataclasses import dataclass, replace

from ..datapath.config import STAGES, Config
from ..errors import IfprocError, need_int
from .diagnose import Diagnosis, golden_loads, tbdir_loads
from .export import file_stem
from .reader import GoldenFile
from .report import ChannelResult, Report, SaturationCheck, shift_note
from .schema import SAMPLE_STAGES, Identity, decode_block, stage_identities
from .tbdir import MANIFEST, SATURATION_FILE, Mismatch, TestbenchDir, read_hex, read_saturation_json, unpack_word

MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_FIND_LATENCY = 1 << 20  # words searched by find_latency at most
MAX_REPORT = 1 << 20  # mismatches kept at most
MAX_INDEX = (1 << 53) - 1  # sample indices and word counts
HINT_SHIFTS = 64  # a differing result is tried shifted by up to this many words (or find_latency's K)
MIN_SHIFT_OVERLAP = 16  # samples a shifted match must span to be reported
# A channel's file name, file_stem of a topic of one of Identity.topic's shapes (any pol name).
_CHANNEL_NAME = re.compile(
    r"(adc_a\d+_[^_]+_t\d+|beam_[^_]+_t\d+_b\d+|(fir|coeff|product)_a\d+_[^_]+_t\d+_b\d+)\.hex\Z"
)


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


def _hex_side(path: str, bits: int, expected: int | None = None) -> _Side:
    values, lines = array.array("q"), array.array("q")
    for ln, i, q in read_hex(path, bits, expected):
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
    allow_extra: bool = False
    complete: bool = False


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
                if len(res.first) < budget or not res.first:  # every failing channel's first sample
                    res.first.append(
                        Mismatch(
                            ident.stage, ident.describe(), start + k, (ei, eq), (gi, gq), bits, got.where(skip + k)
                        )
                    )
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
            f"{got.lines[skip + want]}); {where}{shift_note(_matching_shift(exp, got, start - exp.first, skip))}"
        )
    if allow_partial:
        return
    if kept < want:
        raise IfprocError(
            f"{got.name}: wrong word count: {kept} words (ends at line {got.lines[-1]}); {where} "
            f"(--allow-partial compares only what the result holds)"
            f"{shift_note(_matching_shift(exp, got, start - exp.first, skip))}"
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
    return {i.topic: next((c for c in _candidates(directory, i) if os.path.isfile(c)), None) for i in idents}


def extra_files(directory: str, idents: list[Identity]) -> list[str]:
    """The channel files of a directory of RTL output that are none of the golden channels'.

    Parameters
    ----------
    directory : str
        The result directory.
    idents : list of Identity
        Every channel of the golden side, of every stage.

    Returns
    -------
    list of str
        Every ``.hex`` file under ``DIR/samples/`` and every file at the top of `directory` with
        a channel's name (``beam_Z_t9_b9.hex``, not ``fir_table.hex``) that no channel of
        `idents` has, sorted.
    """
    known = {os.path.normpath(c) for i in idents for c in _candidates(directory, i)}
    samples = os.path.join(directory, "samples")
    found = [os.path.join(d, n) for d, _, names in os.walk(samples) for n in names if n.endswith(".hex")]
    with os.scandir(directory) as top:
        found += [e.path for e in top if _CHANNEL_NAME.match(e.name)]
    return sorted(p for p in found if os.path.normpath(p) not in known)


def _candidates(directory: str, ident: Identity) -> tuple[str, str]:
    """Where a result directory may hold a channel, in the order looked at."""
    stem = file_stem(ident) + ".hex"
    return os.path.join(directory, "samples", ident.stage, stem), os.path.join(directory, stem)


class _TestbenchGolden:
    """The golden side read from a testbench directory (:class:`TestbenchDir` checks it), its
    channels named as the golden file names them."""

    def __init__(self, directory: str):
        self.tb = TestbenchDir(directory)
        self.path, self.config = directory, self.tb.config
        self.entries: dict[str, tuple[Identity, dict]] = {}
        for stage in self.tb.stages:
            idents = stage_identities(self.config, stage)
            for entry in self.tb.channels(stage):
                ident, topic = idents[entry["channel"]["index"]], entry["channel"].get("topic")
                if topic != ident.topic:
                    raise IfprocError(
                        f"{self.tb.file(MANIFEST)}: {entry['path']}: unknown channel {topic!r} (channel "
                        f"{ident.index} of stage {stage} is {ident.topic})"
                    )
                self.entries[topic] = (ident, entry)

    def select(self, stage: str | None, selector: str | None) -> list[Identity]:
        idents = [i for i, _ in self.entries.values() if stage is None or i.stage == stage]
        if selector is not None:
            idents = [i for i in idents if selector in (i.selector, i.topic)]
        if not idents:
            raise IfprocError(f"{self.path}: holds no channel of stage {stage} {selector or ''}".rstrip())
        return sorted(idents, key=lambda i: (SAMPLE_STAGES.index(i.stage), i.index))

    def side(self, ident: Identity) -> tuple[int, _Side]:
        _, entry = self.entries[ident.topic]
        side = _hex_side(self.tb.file(entry["path"]), entry["bits"], entry["words"])
        side.first = entry["first_sample"]
        return entry["bits"], side

    def saturation(self) -> dict[str, list[int]]:
        return self.tb.saturation()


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
    allow_extra: bool = False,
    complete: bool = False,
    reference=None,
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
    allow_extra : bool, optional
        A directory result: channel files that the golden side has no channel for
        (:func:`extra_files`) are noted and ignored.  Default False: each is an error
        (:attr:`Report.extra`).
    complete : bool, optional
        A directory result must hold every output stage the golden side records (the diagnostic
        ``resampler`` tap aside) and ``saturation.json``: each missing channel file, and missing
        counters, is an error row (a CI check that a DUT's dump did not silently stop).  Default
        False: a stage with no file at all, and missing counters, are noted and not compared.
    reference : class, optional
        :class:`ifproc.ReferenceEmulator` (the command line passes it): the first mismatch of every
        failing channel, and the first differing counter of each point, are then noted with what
        the golden run is there and a guess of the bug's class (:mod:`ifproc.formats.diagnose`).
        Default None: not diagnosed (this package loads no emulator).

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
    opt = _Options(skip_words, first_sample, allow_partial, find_latency, max_report, allow_extra, complete)
    _check_args(opt)
    t0 = time.perf_counter()
    if os.path.isdir(golden_path) and not os.path.isdir(result_path):
        raise IfprocError(
            f"{result_path}: a file where a directory is expected (the golden side {golden_path} is a "
            "testbench directory: give the directory of RTL output laid out the same way)"
        )
    golden = _TestbenchGolden(golden_path) if os.path.isdir(golden_path) else GoldenFile(golden_path)
    report = Report(golden_path, result_path)
    sides: dict[tuple[str, int], _Side] = {}
    if os.path.isdir(result_path):
        _verify_directory(report, golden, result_path, stage, selector, opt, sides)
    else:
        _verify_file(report, golden, result_path, stage, selector, opt, sides)
    if reference is not None:
        _diagnose(report, golden, sides, reference)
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


def _verify_file(report: Report, golden: GoldenFile, result_path: str, stage, selector, opt: _Options, sides) -> None:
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
            sides[(ident.stage, ident.index)] = exp[ident.topic]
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
    exp = sides[(ident.stage, ident.index)] = _golden_sides(golden, idents)[ident.topic]
    report.results.append(_compare(ident, bits, exp, _hex_side(result_path, bits), opt, opt.max_report, False))


def _verify_directory(report: Report, golden, result_dir: str, stage, selector, opt: _Options, sides) -> None:
    """Every channel file of the result directory's output stages; one channel's error is its row."""
    if isinstance(golden, _TestbenchGolden):
        idents = golden.select(stage, selector)
    else:
        idents = [i for s in _output_stages(golden.stages, stage) for i in golden.select(s, selector)]
    idents = [i for i in idents if i.stage != "adc" or stage == "adc"]
    files = result_files(result_dir, idents)
    every = [i for s in _stages_of(golden) for i in golden.select(s, None)]
    extra = extra_files(result_dir, every)
    present = {i.stage for i in idents if files[i.topic]}
    if opt.complete:  # every recorded stage is expected: its missing files become error rows below
        present |= {i.stage for i in idents if i.stage not in OPTIONAL_STAGES}
    if not present:
        unknown = f"; {len(extra)} files are no golden channel's: {', '.join(extra[:3])}" if extra else ""
        ex = next((i for i in idents if i.stage not in OPTIONAL_STAGES), idents[0])  # a stage every DUT has
        raise IfprocError(
            f"{result_dir}: no channel file of stage{'s' if stage is None else ''} "
            f"{stage or ', '.join(sorted({i.stage for i in idents}))} (expected samples/<stage>/<stem>.hex, "
            f"e.g. samples/{ex.stage}/{file_stem(ex)}.hex, or {file_stem(ex)}.hex){unknown}"
        )
    if opt.allow_extra:
        report.notes += [f"{p}: no channel of {golden.path} (ignored: --allow-extra)" for p in extra]
    else:
        report.extra = extra
    idents = [i for i in idents if i.stage in present]  # a stage the RTL does not dump is not compared
    skipped = sorted(set(_output_stages(_stages_of(golden), stage)) - present)
    report.notes += [f"stage {s}: no file in {result_dir} (not compared)" for s in skipped if s not in OPTIONAL_STAGES]
    expected = None if isinstance(golden, _TestbenchGolden) else _golden_sides(golden, idents)
    for ident in idents:
        path = files[ident.topic]
        if isinstance(golden, _TestbenchGolden):
            bits, exp = golden.side(ident)
        else:
            bits, exp = golden.channels[ident.topic].bits, expected[ident.topic]
        sides[(ident.stage, ident.index)] = exp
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
    elif opt.complete:
        report.saturation = [
            SaturationCheck("all", 0, [], sat_path, error=f"missing: no {SATURATION_FILE} (--complete)")
        ]
    else:
        report.notes.append(f"saturation: no {SATURATION_FILE} in {result_dir} (counters not checked)")


# The stages whose output a stage's sample is computed from (of the same path; of its paths for beam).
UPSTREAM = {
    "resampler": (),
    "fir": ("resampler",),
    "coeff": (),
    "product": ("resampler", "fir", "coeff"),
    "beam": ("resampler", "fir", "coeff", "product"),
}
OPTIONAL_STAGES = ("resampler",)  # a diagnostic tap: compared where the result has it, else silently not


# -- what the golden knows about the differing samples ----------------------------------------------
def _diagnose(report: Report, golden, sides: dict, reference) -> None:
    """Note on the first mismatch of every failing channel and on the first differing counter of
    every point what the golden run is there and a guess of the bug's class (ifproc.formats.diagnose)."""
    firsts = [(r.ident, r.first[0]) for r in report.results if r.first]  # Mismatch is frozen: replaced below
    counters = [c for c in report.saturation if c.differ and not c.error]
    if not firsts and not counters:
        return
    cfg = golden.config
    if isinstance(golden, _TestbenchGolden):
        tb = golden.tb
        if not tb.channels("adc"):
            report.notes.append(f"diagnosis: {golden.path} holds no ADC input (not replayed)")
            return
        diag = Diagnosis(cfg, tb.manifest["start_sample"], tbdir_loads(tb), lambda: _tb_input(tb), reference)
    else:
        if "adc" not in golden.stages:
            report.notes.append(f"diagnosis: {golden.path} holds no ADC input (not replayed)")
            return
        diag = Diagnosis(cfg, golden.start_sample, golden_loads(golden), golden.input_blocks, reference)
    rows = {
        s: {i.selector: i.index for i in stage_identities(cfg, "beam" if s == "beam" else "fir")}
        for s in {c.stage for c in counters}
    }
    end = max(side.first + side.n for side in sides.values()) - 1
    diag.replay(
        [(i.stage, i.index, m.sample) for i, m in firsts], end if counters else max(m.sample for _, m in firsts)
    )

    def neighbours(stage: str, row: int, n: int):
        side = sides.get((stage, row))
        k = n - side.first if side is not None else -1
        return (side.values[2 * k], side.values[2 * k + 1]) if side is not None and 0 <= k < side.n else None

    first_at = {(i.stage, i.index): m.sample for i, m in firsts}
    for r in report.results:
        if r.first:
            m, stage, row = r.first[0], r.ident.stage, r.ident.index
            upstream = [
                (s, p, first_at[(s, p)])
                for s in UPSTREAM[stage]
                for p in diag.paths_of(stage, row)
                if first_at.get((s, p), m.sample + 1) <= m.sample
            ]
            if upstream:
                s, p, n = min(upstream, key=lambda u: u[2])
                note = f"downstream of stage {s}'s first mismatch (path {p}, sample {n}): look there first"
            else:
                note = diag.explain(stage, row, m.sample, m.expected, m.got, neighbours)
            r.first[0] = replace(m, note=note)
    for c in counters:
        sel, want, got = c.differ[0]
        c.note = diag.explain_counter(c.stage, rows[c.stage][sel], want, got)


def _tb_input(tb: TestbenchDir, block: int = 512):
    """A testbench directory's ADC input in blocks of `block` samples, ``(first input sample, rows)``,
    streams in row order (the replay stops after the last sample it needs)."""
    entries = tb.channels("adc")
    bits, m0 = entries[0]["bits"], entries[0]["first_sample"]
    rows = [[unpack_word(w, bits) for w in tb.words(e)] for e in entries]
    for k in range(0, len(rows[0]), block):
        yield m0 + k, [r[k : k + block] for r in rows]


def _stages_of(golden) -> list[str]:
    return golden.tb.stages if isinstance(golden, _TestbenchGolden) else list(golden.stages)
