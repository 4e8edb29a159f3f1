"""Exports of a golden file for HDL testbenches: $readmemh hex, Xilinx COE, CSV and SigMF (:mod:`.sigmf`).

Hex words (one per line, no address records): a complex sample of a B-bit format is one 2B-bit
word, I in the high half and Q in the low half (a, b for stage 'coeff'), each B-bit two's
complement: {I[B-1:0], Q[B-1:0]}, ceil(2B/4) hex digits.  Line k holds sample first_sample + k.
`ifproc.formats.tbdir` holds the word format (packing, digits) and `read_hex`, the strict inverse
used by `ifproc verify`.

The files of one export are one set (:class:`ifproc.files.OutputSet`): all of them appear, each
complete, or none does.  An INCOMPLETE golden file (stopped early) says so in every file: a
header line (hex, CSV) or ``ifproc:incomplete`` (SigMF), and :func:`incomplete_warning` is the
line to show a person.
"""

from __future__ import annotations

import contextlib
import os

from .._version import __version__
from ..errors import IfprocError
from ..files import OutputSet, member_of, open_atomic
from .reader import GoldenFile
from .schema import Identity, decode_block
from .sigmf import write_sigmf
from .tbdir import component_names, hex_digits, hex_word, pack_word


def file_stem(ident: Identity) -> str:
    """A file name stem for a channel: its topic without the slashes.

    Parameters
    ----------
    ident : Identity
        The channel.

    Returns
    -------
    str
        E.g. ``beam_X_t0_b0`` for ``/beam/X/t0/b0``, ``fir_a0_X_t0_b1`` for ``/fir/a0/X/t0/b1``.
    """
    return ident.topic.strip("/").replace("/", "_")


def incomplete_warning(golden: GoldenFile, holder: str) -> str | None:
    """What to tell a person about an export of an INCOMPLETE golden file; None if it is complete.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    holder : str
        What holds the recorded blocks only, with its verb (``'the testbench holds'``).

    Returns
    -------
    str or None
        ``'G is INCOMPLETE (stop reason: SIGINT): the testbench holds the 2 recorded blocks only'``.
    """
    if golden.complete:
        return None
    blocks = golden.metadata.get("ifproc-golden-end", {}).get("blocks", "?")
    return (
        f"{golden.path} is INCOMPLETE (stop reason: {golden.stop_reason}): {holder} the {blocks} recorded blocks only"
    )


def _stream_format(golden: GoldenFile, ident: Identity) -> tuple[int, int, int]:
    """(bits, frac, first sample) of a channel, from its first block."""
    info = golden.channels[ident.topic]
    if not info.samples:
        raise IfprocError(f"{golden.path}: {ident.topic} holds no samples")
    return info.bits, info.frac, info.first_sample


def header_lines(golden: GoldenFile, ident: Identity, comment: str) -> list[str]:
    """The comment lines that head a hex or CSV file of one channel: source, stage, channel,
    format, sample range and rate, word layout; and, for an INCOMPLETE golden file, a third
    saying so (``// INCOMPLETE golden file (stop reason: SIGINT): ...``).

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    ident : Identity
        The channel.
    comment : str
        The comment mark: ``'//'`` (hex) or ``'#'`` (CSV).

    Returns
    -------
    list of str
        The lines, without line ends.

    Raises
    ------
    IfprocError
        If the channel holds no samples.
    """
    bits, frac, first = _stream_format(golden, ident)
    info = golden.channels[ident.topic]
    names = component_names(ident.stage)
    lines = [
        f"{comment} ifproc {__version__} export of {os.path.basename(golden.path)}: stage {ident.stage}, "
        f"{ident.describe()}, s{bits}.{frac} ({info.metadata.get('requant', '')})",
        f"{comment} {info.samples} samples from sample index {first} "
        f"({info.metadata.get('sample_index', '')}) at {info.metadata.get('sample_rate_hz', '?')} Hz; "
        f"word = {{{names[0]}[{bits - 1}:0], {names[1]}[{bits - 1}:0]}}, two's complement",
    ]
    if not golden.complete:
        lines.append(f"{comment} INCOMPLETE golden file (stop reason: {golden.stop_reason}): the recorded blocks only")
    return lines


def write_hex(golden: GoldenFile, ident: Identity, path: str, outputs: OutputSet | None = None) -> int:
    """Write one channel as a $readmemh hex file, one packed word per sample.

    The file starts with the ``//`` comment lines of :func:`header_lines` (two; three for an
    INCOMPLETE golden file); line k after them holds sample ``first_sample + k`` as
    :func:`~ifproc.formats.tbdir.pack_word` packs it, :func:`~ifproc.formats.tbdir.hex_digits` digits wide, lower case.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    ident : Identity
        The channel, as ``golden.select`` returns it.
    path : str
        The file to write (replaced if it exists).
    outputs : OutputSet, optional
        The set to stage the file in (its owner commits it); default: the file alone, renamed
        when complete.

    Returns
    -------
    int
        The number of words written (the channel's sample count).

    Raises
    ------
    IfprocError
        If the channel holds no samples, or reading the golden file fails.
    ifproc.files.WriteError
        If `path` cannot be written (a full disk): the message names it; the previous
        file stays.
    """
    return write_hex_channels(golden, {path: ident}, outputs)[path]


def write_hex_channels(
    golden: GoldenFile, files: dict[str, Identity], outputs: OutputSet | None = None
) -> dict[str, int]:
    """Write several channels as $readmemh hex files (:func:`write_hex`'s layout) in one pass.

    The golden file is read once for all of them, which matters when a testbench directory
    holds every channel of a long recording.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    files : dict of str to Identity
        The file to write (replaced if it exists) for each channel.
    outputs : OutputSet, optional
        The set to stage the files in (its owner commits it); default: a set of their own, all
        renamed when every one is complete.

    Returns
    -------
    dict of str to int
        The number of words written per file.

    Raises
    ------
    IfprocError
        If a channel holds no samples, or reading the golden file fails.
    ifproc.files.WriteError
        If a file cannot be written (a full disk): the message names it; the previous
        file stays.
    """
    by_topic: dict[str, tuple[str, int]] = {}
    handles = {}
    counts = dict.fromkeys(files, 0)
    # Every file appears complete when all are, or none does.
    with member_of(outputs) as staged, contextlib.ExitStack() as stack:
        for path, ident in files.items():
            head = header_lines(golden, ident, "//")
            by_topic[ident.topic] = (path, golden.channels[ident.topic].bits)
            handles[path] = f = stack.enter_context(staged.open(path))
            f.write("\n".join(head) + "\n")
        # GoldenFile streams single channels; one scan of the file for all of them is this
        # package's use of its message iterator.
        seen: dict[str, int] = {}
        for info, msg in golden._messages(set(by_topic)):
            seen[info.topic] = seen.get(info.topic, 0) + 1
            blk = decode_block(msg.data, info.ident, f"{golden.path}: {info.topic} message {seen[info.topic]}")
            path, bits = by_topic[info.topic]
            digits = hex_digits(bits)
            v = blk.values
            handles[path].write(
                "".join(f"{pack_word(v[2 * j], v[2 * j + 1], bits):0{digits}x}\n" for j in range(blk.n_samples))
            )
            counts[path] += blk.n_samples
        stack.close()  # every file complete and flushed
    return counts


def write_csv(golden: GoldenFile, ident: Identity, path: str, outputs: OutputSet | None = None) -> int:
    """Write one channel as CSV: the ``#`` comment lines of :func:`header_lines` (two; three for
    an INCOMPLETE golden file), a header row, one row per sample.

    The header is ``sample,I,Q`` (``sample,a,b`` for stage ``'coeff'``); the values are the
    signed integer codes of the channel's sB.F format.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    ident : Identity
        The channel, as ``golden.select`` returns it.
    path : str
        The file to write (replaced if it exists).
    outputs : OutputSet, optional
        The set to stage the file in (its owner commits it); default: the file alone.

    Returns
    -------
    int
        The number of rows of samples written.

    Raises
    ------
    IfprocError
        If the channel holds no samples, or reading the golden file fails.
    ifproc.files.WriteError
        If `path` cannot be written (a full disk): the message names it; the previous
        file stays.
    """
    head = header_lines(golden, ident, "#")
    names = component_names(ident.stage)
    n = 0
    with member_of(outputs) as staged, staged.open(path) as f:
        f.write("\n".join(head) + "\n")
        f.write(f"sample,{names[0]},{names[1]}\n")
        for s, i, q in golden.samples(ident):
            f.write(f"{s},{i},{q}\n")
            n += 1
    return n


def write_coe(golden: GoldenFile, path: str) -> int:
    """Write the file's FIR table as a Xilinx COE ROM image.

    Address ``phase * 8 + k`` holds tap k of phase ``phase`` (tap k multiplies x[m - 3 + k]),
    ``fir.tap_bits`` two's complement in hex, after two ``;`` comment lines.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file (its ``fir_table.json`` attachment and configuration are used).
    path : str
        The ``.coe`` file to write (replaced if it exists).

    Returns
    -------
    int
        The number of ROM words written (``n_phases * 8``).

    Raises
    ------
    IfprocError
        If the golden file has no ``fir_table.json`` attachment.
    ifproc.files.WriteError
        If `path` cannot be written (a full disk): the message names it; the previous
        file stays.
    """
    cfg = golden.config
    taps = golden.fir_table
    bits = cfg.fir.tap_bits
    words = [hex_word(h, bits) for row in taps for h in row]
    with open_atomic(path) as f:
        f.write(
            f"; ifproc {__version__} FIR table from {os.path.basename(golden.path)}: {cfg.fir.n_phases} phases x "
            f"{len(taps[0])} taps, s{bits}.{cfg.fir.tap_frac} two's complement\n"
        )
        f.write("; address = phase * 8 + k; tap k multiplies x[m - 3 + k]; row p realizes the delay p/n_phases\n")
        f.write("memory_initialization_radix=16;\nmemory_initialization_vector=\n")
        f.write(",\n".join(words) + ";\n")
    return len(words)


FORMATS = {"hex": (".hex", write_hex), "csv": (".csv", write_csv), "sigmf": ("", write_sigmf)}


def export(
    golden: GoldenFile,
    fmt: str,
    out_dir: str,
    stage: str | None = None,
    selector: str | None = None,
    archive: bool = False,
) -> list[tuple[str, int]]:
    """Export channels of a golden file for an HDL testbench (``ifproc export``).

    One file (two for SigMF) per selected channel, named by :func:`file_stem`, all of them one
    set (renamed together when every one is complete: an error or an interrupt leaves the
    previous files), or, for ``'coe'``, the FIR table as ``fir_table.coe``.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    fmt : str
        ``'hex'`` ($readmemh, :func:`write_hex`), ``'csv'`` (:func:`write_csv`), ``'sigmf'``
        (:func:`write_sigmf`) or ``'coe'`` (the FIR table, :func:`write_coe`).
    out_dir : str
        The directory to write into; created (with its parents) if missing.
    stage : str, optional
        The sample stage to export (``'adc'``, ``'fir'``, ``'coeff'``, ``'product'``,
        ``'beam'``); needed for every format but ``'coe'``, which refuses it.
    selector : str, optional
        One channel of `stage`, as :meth:`GoldenFile.select` takes it; None (the default)
        exports every channel of the stage (``'coe'`` refuses one).
    archive : bool
        SigMF only: one ``.sigmf`` archive per channel instead of the meta/data pair.

    Returns
    -------
    list of tuple of (str, int)
        ``(file written, count)`` per channel, in row order: the count of words (hex, coe) or
        samples (csv, sigmf); for SigMF the file is the ``.sigmf-data`` one (or the archive).

    Raises
    ------
    IfprocError
        If `fmt` is not one of the four, `stage` is missing (or given for ``'coe'``), the file
        holds no such stage or channel, a selected channel holds no samples, or the golden file has no FIR table
        (``'coe'``).
    OSError, ifproc.files.WriteError
        If `out_dir` or a file in it cannot be written (the previous files stay, as they were).
    """
    if archive and fmt != "sigmf":
        raise IfprocError(f"archive: only for format sigmf, not {fmt}")
    if fmt == "coe" and (stage is not None or selector is not None):
        raise IfprocError(
            f"stage {stage}, channel {selector}: format coe is the FIR table, which has no stage or channel"
        )
    if fmt == "coe":
        os.makedirs(out_dir, exist_ok=True)
        path = os.path.join(out_dir, "fir_table.coe")
        return [(path, write_coe(golden, path))]
    if fmt not in FORMATS:
        raise IfprocError(f"format: {fmt!r} is not one of hex, csv, sigmf, coe")
    if stage is None:
        raise IfprocError(f"stage: needed for format {fmt} (the file holds: {', '.join(golden.stages)})")
    channels = golden.select(stage, selector)  # refused here, before out_dir is made
    ext, writer = FORMATS[fmt]
    os.makedirs(out_dir, exist_ok=True)
    paths = [os.path.join(out_dir, file_stem(ident) + ext) for ident in channels]
    with OutputSet() as outputs:
        if fmt == "hex":  # every channel in one pass over the golden file
            counts = write_hex_channels(golden, dict(zip(paths, channels)), outputs)
        elif fmt == "sigmf":
            counts = {path: write_sigmf(golden, ident, path, outputs, archive) for path, ident in zip(paths, channels)}
        else:
            counts = {path: writer(golden, ident, path, outputs) for path, ident in zip(paths, channels)}
        outputs.commit()
    ext = (".sigmf" if archive else ".sigmf-data") if fmt == "sigmf" else ""
    return [(path + ext, counts[path]) for path in paths]
