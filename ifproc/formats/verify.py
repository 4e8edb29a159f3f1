"""Compare an RTL simulation's output with a golden file, sample by sample (`ifproc verify`).

The result is either a $readmemh hex file as `ifproc export --format hex` writes it (one channel,
word k = sample first_sample + k) or an MCAP file in the golden format (every channel of the
stage, or the selected one).  Both sides are streamed; only the first mismatches are kept.

RTL output usually starts with pipeline-latency words and stops early: `skip_words` drops the
first words of a hex result and `first_sample` names the golden sample its first kept word is.
With either, the hex result may end before the golden channel does (the compared range is
reported); without, the word count must match exactly.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

from ..errors import IfprocError
from .export import read_hex
from .reader import GoldenFile
from .schema import Identity

MCAP_MAGIC = b"\x89MCAP0\r\n"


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
    where: str  # 'FILE:LINE' for hex results, the topic for MCAP results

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
class Report:
    """The outcome of :func:`verify`.

    Attributes
    ----------
    compared : int
        Samples compared, over every channel.
    first_compared : int or None
        Golden sample index of the first compared sample (None if none was compared).
    mismatches : int
        Samples that differ, over every channel.
    first : list of Mismatch
        The first mismatches, at most `max_report` of them, in comparison order.
    channels : list of str
        Selectors (``A/POL/T/B``, ``POL/T/B`` ...) of the channels compared, in order.
    """

    compared: int = 0
    first_compared: int | None = None  # golden sample index of the first compared sample
    mismatches: int = 0
    first: list[Mismatch] = field(default_factory=list)
    channels: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether every compared sample matched.

        Returns
        -------
        bool
            True when `mismatches` is 0.
        """
        return self.mismatches == 0


def _compare(report: Report, ident: Identity, bits: int, expected, got, max_report: int) -> None:
    """expected: (sample, i, q); got: (where, i, q); equal lengths already checked by the caller."""
    for (n, ei, eq), (where, gi, gq) in zip(expected, got):
        if report.first_compared is None:
            report.first_compared = n
        report.compared += 1
        if ei != gi or eq != gq:
            report.mismatches += 1
            if len(report.first) < max_report:
                report.first.append(Mismatch(ident, n, (ei, eq), (gi, gq), bits, where))


def verify(
    golden_path: str,
    result_path: str,
    stage: str,
    selector: str | None = None,
    max_report: int = 10,
    skip_words: int = 0,
    first_sample: int | None = None,
) -> Report:
    """Compare an RTL simulation's output with a golden file, sample by sample (``ifproc verify``).

    Both files are streamed; only the first `max_report` mismatches are kept.  A mismatch is
    reported in the result, not raised; a result of the wrong shape (another channel, sample
    range or word count) is an error.

    Parameters
    ----------
    golden_path : str
        The golden file.
    result_path : str
        The result: a $readmemh hex file of one channel, as ``ifproc export --format hex``
        writes it (word k = golden sample ``first_sample + k``), or an MCAP file in the golden
        format, told apart by the MCAP magic bytes.
    stage : str
        The stage to compare (``'adc'``, ``'fir'``, ``'coeff'``, ``'product'``, ``'beam'``).
    selector : str, optional
        One channel of `stage`, as :meth:`GoldenFile.select` takes it.  A hex result needs it
        unless the stage has a single channel; for an MCAP result, None (the default) compares
        every channel of the stage.
    max_report : int, optional
        How many mismatches to keep in ``Report.first`` (default 10); all are counted.
    skip_words : int, optional
        Hex results only: words to drop from the start of the result (pipeline latency).
    first_sample : int, optional
        Hex results only: the golden sample that the first kept word is (default: the
        channel's first sample).  With `skip_words` or `first_sample`, the result may end
        before the golden channel does, and the compared range is reported; without, the word
        count must match exactly.

    Returns
    -------
    Report
        Counts, the first mismatches and the channels compared; ``Report.ok`` is the verdict.

    Raises
    ------
    IfprocError
        If `skip_words` is negative; either file cannot be read or is not valid (see
        :class:`GoldenFile` and :func:`read_hex`); the golden file lacks `stage` or the selected
        channel; an MCAP result is given `skip_words` or `first_sample`, lacks a compared
        channel or holds another sample range; a hex result is compared against a stage of
        several channels without a selector; `first_sample` is outside the golden channel; or
        the hex result has no words, more words than the golden range, or (without
        `skip_words` and `first_sample`) fewer.
    """
    if skip_words < 0:
        raise IfprocError(f"skip_words: {skip_words} must be >= 0")
    golden = GoldenFile(golden_path)
    idents = golden.select(stage, selector)
    try:
        with open(result_path, "rb") as f:
            is_mcap = f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError as e:
        raise IfprocError(f"{result_path}: cannot read ({e.strerror})") from None
    report = Report()
    if is_mcap:
        if skip_words or first_sample is not None:
            raise IfprocError(
                f"{result_path}: skip_words/first_sample apply to hex results only; an MCAP "
                "result carries its own sample indices"
            )
        result = GoldenFile(result_path)
        for ident in idents:
            exp, got_info = golden.channels[ident.topic], result.channels.get(ident.topic)
            if got_info is None or got_info.ident is None:
                raise IfprocError(f"{result_path}: holds no {ident.topic} (stage {stage}, {ident.describe()})")
            if (got_info.first_sample, got_info.samples) != (exp.first_sample, exp.samples):
                raise IfprocError(
                    f"{result_path}: {ident.topic} holds samples [{got_info.first_sample}, "
                    f"{got_info.first_sample + got_info.samples}); the golden file "
                    f"[{exp.first_sample}, {exp.first_sample + exp.samples})"
                )
            got = ((ident.topic, i, q) for _, i, q in result.samples(ident))
            _compare(report, ident, exp.bits, golden.samples(ident), got, max_report)
            report.channels.append(ident.selector)
        return report
    if len(idents) != 1:
        flag = "--beam" if stage == "beam" else "--path"
        raise IfprocError(
            f"{result_path}: a hex file holds one channel; stage {stage} of {golden_path} has "
            f"{len(idents)}: choose one with {flag} ({', '.join(i.selector for i in idents[:6])}"
            f"{', ...' if len(idents) > 6 else ''})"
        )
    ident = idents[0]
    info = golden.channels[ident.topic]
    words = itertools.islice(read_hex(result_path, info.bits), skip_words, None)
    expected = golden.samples(ident)
    if skip_words or first_sample is not None:
        start = info.first_sample if first_sample is None else first_sample
        end = info.first_sample + info.samples
        if not info.first_sample <= start < end:
            raise IfprocError(
                f"first_sample: {start} is outside the golden {ident.describe()} "
                f"(stage {stage}): samples [{info.first_sample}, {end})"
            )
        expected = itertools.dropwhile(lambda e: e[0] < start, expected)
        counted = _counted(words, result_path, end - start, ident, start, allow_short=True)
    else:  # the word count is checked on the fly: a short or long file is an error, not a partial pass
        counted = _counted(words, result_path, info.samples, ident, info.first_sample)
    got = ((f"{result_path}:{ln}", i, q) for ln, i, q in counted)
    _compare(report, ident, info.bits, expected, got, max_report)
    for _ in got:  # zip stops at the golden's end: drain, so that extra words are reported
        pass
    report.channels.append(ident.selector)
    return report


def _counted(words, path: str, n_expected: int, ident: Identity, first: int, allow_short: bool = False):
    n = 0
    last_line = 0
    for ln, i, q in itertools.islice(words, n_expected):
        n += 1
        last_line = ln
        yield ln, i, q
    extra = next(words, None)
    if n == 0 or (n < n_expected and not allow_short) or extra is not None:
        got = (
            f"{n} words (ends at line {last_line})"
            if extra is None
            else f"more than {n_expected} words (word {n_expected + 1} at line {extra[0]})"
        )
        raise IfprocError(
            f"{path}: wrong word count: {got}; the golden file's {ident.describe()} "
            f"(stage {ident.stage}) has {n_expected} samples from sample {first}"
        )
