"""Reads an "ifproc-golden" MCAP file back (format versions 1 and 2): configuration, register loads,
input blocks, the expected output of every recorded stage and the per-block summaries.

Opening a file reads it once from end to end with every CRC checked (chunks, the data section
and the summary), so a file cut short or with one corrupted byte is refused before any of its data
is used.  Sample data is then streamed block by block (memory bounded by one block).
"""

from __future__ import annotations

import array
import json
import os
import tomllib
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field

from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..datapath.config import Config
from ..errors import IfprocError
from .schema import (
    BLOCK_ENCODING,
    BLOCK_SCHEMA_NAME,
    COVERAGE_RECORD,
    FORMAT_NAME,
    LEGACY_BLOCK_ENCODING,
    PROFILE,
    READ_VERSIONS,
    SAMPLE_STAGES,
    Block,
    Identity,
    Samples,
    decode_block,
    stage_identities,
    utc_text,
)

MAGIC_BYTES = 8


@dataclass
class ChannelInfo:
    """What the open-time scan learned about one channel of a golden file.

    Attributes
    ----------
    topic : str
        The MCAP topic, e.g. ``/beam/X/t0/b0`` or ``/fir/a0/X/t0/b1``.
    ident : Identity or None
        The signal a sample channel carries; None for a register-load channel.
    kind : str
        The stage of a sample channel (``ident.stage``), ``'delay'`` / ``'coeff'`` for
        register loads, ``'summary'`` for a per-block summary (:mod:`ifproc.formats.summary`).
    messages : int
        Number of messages on the channel.
    samples : int
        Number of complex samples over all blocks (sample channels; 0 otherwise).
    first_sample : int or None
        Sample index of the first block (sample channels).
    bits, frac : int
        The samples' format sB.F, the same for every block of the channel (sample channels).
    first_time_ns, last_time_ns : int or None
        Smallest and largest MCAP log time of the channel's messages.
    metadata : dict
        The channel's MCAP metadata (``requant``, ``sample_rate_hz``, ``sample_index``, ...).
    """

    topic: str
    ident: Identity | None  # None for register and summary channels
    kind: str  # the stage of a sample channel (ident set), 'delay', 'coeff' or 'summary'
    messages: int = 0
    samples: int = 0
    first_sample: int | None = None  # of the first block (sample channels)
    bits: int = 0  # format sB.F of the samples (sample channels)
    frac: int = 0
    first_time_ns: int | None = None
    last_time_ns: int | None = None
    metadata: dict = field(default_factory=dict)


def _records(path: str, f) -> Iterator:
    """Every MCAP record of the file with CRCs checked; mcap's exceptions become IfprocError."""
    size = os.fstat(f.fileno()).st_size
    try:
        yield from StreamReader(f, validate_crcs=True).records
    except Exception as e:  # corrupt input can make the parser fail in many ways; none may escape raw
        where = f.tell()
        kind = type(e).__name__
        if size < MAGIC_BYTES or (kind == "InvalidMagic" and where <= MAGIC_BYTES):
            raise IfprocError(f"{path}: not an MCAP file (no MCAP magic at its start)") from None
        if kind == "InvalidMagic":
            raise IfprocError(f"{path}: corrupt MCAP file (the closing magic bytes are damaged)") from None
        if where >= size - MAGIC_BYTES:
            raise IfprocError(
                f"{path}: truncated: it ends inside an MCAP record, without the footer ({size} bytes; "
                f"{kind}): a golden file is valid only when its writer finished it"
            ) from None
        raise IfprocError(f"{path}: corrupt MCAP file ({kind}: {e}; near byte {where} of {size})") from None


class GoldenFile:
    """A validated "ifproc-golden" MCAP file (format version 1 or 2), open for queries.

    Opening reads the whole file once, checking every CRC (chunks, data section, summary), the
    MCAP profile, the format version, the configuration attachment and the continuity of every
    sample channel.  Sample data is not kept: the query methods stream it from the file again,
    one block at a time.

    Parameters
    ----------
    path : str
        The golden file (an MCAP file written by :class:`ifproc.formats.recorder.Recorder`).

    Attributes
    ----------
    path : str
        The file, as given.
    config : Config
        The configuration the file was recorded with (its ``config.toml`` attachment).
    metadata : dict of str to dict of str to str
        The MCAP metadata records by name: ``'ifproc-golden'`` (format version, software, ...)
        and ``'ifproc-golden-end'`` (written when the recorder finished).
    attachments : dict of str to bytes
        The MCAP attachments by name (``config.toml``, ``fir_table.json``, ...).
    channels : dict of str to ChannelInfo
        Every channel by topic, sample and register-load channels alike.
    complete : bool
        True when the end record says the run completed; False when it was stopped early
        (Ctrl-C, SIGTERM) or the end record is missing.
    stop_reason : str
        Why the recording ended, from the end record (``'missing end record'`` without one).

    Raises
    ------
    IfprocError
        If the file cannot be read; is not an MCAP file; is truncated (no footer: its writer did
        not finish it) or corrupt (a CRC mismatch, damaged magic bytes, a record that does not
        parse); has another MCAP profile, another format version or no ``ifproc-golden``
        metadata; lacks a valid ``config.toml`` attachment before its first message; has a
        sample channel that is not a signal of that configuration, a message on an unknown
        channel, a block in another format than the channel's first or out of sample order, or
        a register load that is not JSON.
    ConfigError
        If the ``config.toml`` attachment is valid TOML but not a valid configuration (a
        subclass of IfprocError).
    """

    def __init__(self, path: str):
        self.path = path
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, bytes] = {}
        self.channels: dict[str, ChannelInfo] = {}
        self._by_id: dict[int, ChannelInfo] = {}
        profile = None
        if not isinstance(path, (str, os.PathLike)):  # open(3) would read file descriptor 3
            raise IfprocError(f"path: {path!r} is not a file name")
        try:
            f = open(path, "rb")
        except OSError as e:
            raise IfprocError(f"{path}: cannot read ({e.strerror})") from None
        with f:
            footer = None
            raw_channels: dict[int, Channel] = {}
            self._schema_names: dict[int, str] = {}
            for rec in _records(path, f):
                if isinstance(rec, Header):
                    profile = rec.profile
                    if profile != PROFILE:
                        raise IfprocError(f"{path}: not an {FORMAT_NAME} file (MCAP profile {profile!r})")
                elif isinstance(rec, Metadata):
                    self.metadata[rec.name] = dict(rec.metadata)
                    if rec.name == FORMAT_NAME:
                        self._check_version()
                elif isinstance(rec, Attachment):
                    self.attachments[rec.name] = rec.data
                elif isinstance(rec, Schema):
                    self._schema_names.setdefault(rec.id, rec.name)
                elif isinstance(rec, Channel):
                    if rec.id not in raw_channels:
                        raw_channels[rec.id] = rec
                elif isinstance(rec, Message):
                    if not self._by_id:
                        self._setup(raw_channels)
                    self._scan(rec)
                elif isinstance(rec, Footer):
                    footer = rec
            self._check_summary_crc(f, footer)
        if FORMAT_NAME not in self.metadata:
            raise IfprocError(f"{path}: no '{FORMAT_NAME}' metadata record: not a golden file")
        if not self._by_id:
            self._setup(raw_channels)
        end = self.metadata.get(FORMAT_NAME + "-end", {})
        self.complete = end.get("complete") == "true"
        self.stop_reason = end.get("stop_reason", "missing end record")

    # -- open-time checks ---------------------------------------------------------------------
    def _check_version(self) -> None:
        meta = self.metadata[FORMAT_NAME]
        version = meta.get("format_version")
        if version not in [str(v) for v in READ_VERSIONS]:
            raise IfprocError(
                f"{self.path}: {FORMAT_NAME} format version {version!r}; this ifproc reads versions "
                f"{' and '.join(map(str, READ_VERSIONS))} (written by {meta.get('software', 'unknown software')})"
            )

    def _check_summary_crc(self, f, footer: Footer | None) -> None:
        """The mcap reader checks chunk and data-section CRCs, not the summary's: check it here."""
        if footer is None or not footer.summary_crc:
            raise IfprocError(f"{self.path}: no footer with a summary CRC: not written by an ifproc recorder")
        size = os.fstat(f.fileno()).st_size
        f.seek(footer.summary_start)
        covered = f.read(size - MAGIC_BYTES - 4 - footer.summary_start)
        if zlib.crc32(covered) != footer.summary_crc:
            raise IfprocError(f"{self.path}: corrupt MCAP file (summary section CRC mismatch)")

    def _setup(self, raw_channels: dict[int, Channel]) -> None:
        self.config = self._config()
        idents = {i.topic: i for s in SAMPLE_STAGES for i in stage_identities(self.config, s)}
        for cid, ch in raw_channels.items():
            if ch.message_encoding == LEGACY_BLOCK_ENCODING or (
                ch.message_encoding == BLOCK_ENCODING and self._schema_names.get(ch.schema_id) == BLOCK_SCHEMA_NAME
            ):
                ident = idents.get(ch.topic)
                if ident is None:
                    raise IfprocError(f"{self.path}: channel {ch.topic} is not a signal of the recorded configuration")
                info = ChannelInfo(ch.topic, ident, ident.stage, metadata=dict(ch.metadata))
            else:
                info = ChannelInfo(ch.topic, None, ch.metadata.get("kind", "?"), metadata=dict(ch.metadata))
            self.channels[ch.topic] = self._by_id[cid] = info

    def _config(self) -> Config:
        data = self.attachments.get("config.toml")
        if data is None:
            raise IfprocError(f"{self.path}: no config.toml attachment before the first message")
        try:
            return Config.from_dict(tomllib.loads(data.decode()), source=f"{self.path}: config.toml")
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise IfprocError(f"{self.path}: config.toml attachment is not valid TOML ({e})") from None

    def _scan(self, msg: Message) -> None:
        info = self._by_id.get(msg.channel_id)
        if info is None:
            raise IfprocError(f"{self.path}: message on unknown channel id {msg.channel_id}")
        info.messages += 1
        if info.first_time_ns is None:
            info.first_time_ns = msg.log_time
        info.first_time_ns = min(info.first_time_ns, msg.log_time)
        info.last_time_ns = max(info.last_time_ns or 0, msg.log_time)
        if info.ident is not None:
            blk = decode_block(msg.data, info.ident, f"{self.path}: {info.topic} message {info.messages}")
            if info.first_sample is None:
                info.first_sample, info.bits, info.frac = blk.first_sample, blk.bits, blk.frac
            elif (blk.bits, blk.frac) != (info.bits, info.frac):
                raise IfprocError(
                    f"{self.path}: {info.topic}: block at sample {blk.first_sample} is {blk.format}, "
                    f"the channel's first block s{info.bits}.{info.frac}"
                )
            elif blk.first_sample != info.first_sample + info.samples:
                raise IfprocError(
                    f"{self.path}: {info.topic}: block at sample {blk.first_sample} does not follow "
                    f"the previous one (expected {info.first_sample + info.samples})"
                )
            info.samples += blk.n_samples
        else:
            try:
                json.loads(msg.data)
            except ValueError as e:
                raise IfprocError(f"{self.path}: {info.topic} message {info.messages}: not JSON ({e})") from None

    # -- queries ------------------------------------------------------------------------------
    @property
    def stages(self) -> tuple[str, ...]:
        """The sample stages the file holds, in datapath order.

        Returns
        -------
        tuple of str
            A subsequence of ``('adc', 'fir', 'coeff', 'product', 'beam')``: the stages with at
            least one channel.
        """
        held = {c.kind for c in self.channels.values() if c.ident is not None}
        return tuple(s for s in SAMPLE_STAGES if s in held)

    def select(self, stage: str, selector: str | None = None) -> list[Identity]:
        """The channels of one stage held by the file: all of them, or the one `selector` names.

        Parameters
        ----------
        stage : str
            A sample stage: ``'adc'``, ``'fir'``, ``'coeff'``, ``'product'`` or ``'beam'``.
        selector : str, optional
            One channel, by its ``--path`` / ``--beam`` spelling (``A/POL/T`` for ``'adc'``,
            ``A/POL/T/B`` for a path stage, ``POL/T/B`` for ``'beam'``) or by its topic.  None
            (the default) selects every channel of the stage.

        Returns
        -------
        list of Identity
            Without a selector, every channel of `stage` in the emulator's row order
            (``Identity.index``); with one, a list of the single channel it names.

        Raises
        ------
        IfprocError
            If the file holds no channel of `stage` (taps are recorded only with
            ``ifproc golden --taps``), or no channel of it matches `selector` (the message
            lists some that do exist).
        """
        if stage not in self.stages:
            raise IfprocError(
                f"{self.path}: holds no stage {stage!r} (it holds: {', '.join(self.stages)}; "
                "record taps with `ifproc golden --taps`)"
            )
        held = [c.ident for c in self.channels.values() if c.ident is not None and c.kind == stage]
        if selector is None:
            return sorted(held, key=lambda i: i.index)
        for ident in held:
            if ident.selector == selector or ident.topic == selector:
                return [ident]
        flag = "--beam POL/T/B" if stage == "beam" else "--path A/POL/T" if stage == "adc" else "--path A/POL/T/B"
        some = ", ".join(i.selector for i in held[:6]) + (", ..." if len(held) > 6 else "")
        raise IfprocError(f"{self.path}: stage {stage} holds no channel {selector!r} ({flag}; held: {some})")

    def _messages(self, topics: set[str]) -> Iterator[tuple[ChannelInfo, Message]]:
        with open(self.path, "rb") as f:
            for rec in _records(self.path, f):
                if isinstance(rec, Message):
                    info = self._by_id[rec.channel_id]
                    if info.topic in topics:
                        yield info, rec

    def blocks(self, ident: Identity) -> Iterator[Block]:
        """Stream the sample blocks of one channel, in sample order.

        The file is read again from its start; memory is bounded by one block.

        Parameters
        ----------
        ident : Identity
            The channel, as :meth:`select` returns it.

        Yields
        ------
        Block
            Each recorded message of the channel, decoded: ``first_sample``, ``n_samples``, the
            format (``bits``, ``frac``) and ``values`` (I0, Q0, I1, Q1, ... as integer codes).

        Raises
        ------
        IfprocError
            If a message does not decode, or the file no longer reads as it did at open
            (changed or damaged since).
        """
        for k, (info, msg) in enumerate(self._messages({ident.topic})):
            yield decode_block(msg.data, ident, f"{self.path}: {info.topic} message {k + 1}")

    def samples(self, ident: Identity) -> Iterator[tuple[int, int, int]]:
        """Stream the samples of one channel, one complex sample at a time.

        Parameters
        ----------
        ident : Identity
            The channel, as :meth:`select` returns it.

        Yields
        ------
        tuple of (int, int, int)
            ``(sample index, I, Q)``, in sample order; for stage ``'coeff'`` the pair is the
            coefficient ``(a, b)``.  I and Q are the integer codes of the channel's sB.F format
            (value = code * 2**-frac).

        Raises
        ------
        IfprocError
            As :meth:`blocks`.
        """
        for blk in self.blocks(ident):
            v = blk.values
            for j in range(blk.n_samples):
                yield blk.first_sample + j, v[2 * j], v[2 * j + 1]

    def register_loads(self, kind: str) -> Iterator[dict]:
        """Stream the recorded register loads of one kind, in file order.

        Parameters
        ----------
        kind : str
            ``'delay'`` or ``'coeff'``; any other kind yields nothing.

        Yields
        ------
        dict
            One load as recorded, with the fields of
            :data:`ifproc.formats.schema.DELAY_SCHEMA` (``path``, ``n``, ``tau0``, ``tau1``) or
            :data:`~ifproc.formats.schema.COEFF_SCHEMA` (``path``, ``n``, ``a0``, ``a1``,
            ``b0``, ``b1``).

        Raises
        ------
        IfprocError
            If the file no longer reads as it did at open.
        """
        topics = {c.topic for c in self.channels.values() if c.ident is None and c.kind == kind}
        for _, msg in self._messages(topics):
            yield json.loads(msg.data)

    def summaries(self, topic: str) -> Iterator[dict]:
        """Stream the per-block summaries of one summary channel, in file (= log_time) order.

        Parameters
        ----------
        topic : str
            A summary channel, e.g. ``/summary/beam/X/t0/b0`` or ``/summary/path/a0/X/t0/b0``.

        Yields
        ------
        dict
            One message, with the fields of :data:`ifproc.formats.summary.BEAM_SUMMARY_SCHEMA` or
            :data:`~ifproc.formats.summary.PATH_SUMMARY_SCHEMA`.

        Raises
        ------
        IfprocError
            If the file has no such summary channel (files before format version 2 have none),
            or no longer reads as it did at open.
        """
        info = self.channels.get(topic)
        if info is None or info.kind != "summary":
            some = [c.topic for c in self.channels.values() if c.kind == "summary"][:3]
            raise IfprocError(f"{self.path}: no summary channel {topic!r} (held: {', '.join(some) or 'none'})")
        for _, msg in self._messages({topic}):
            yield json.loads(msg.data)

    @property
    def time_origin_ns(self) -> int:
        """The log_time of emulated time 0, in ns since the Unix epoch (UTC).

        Returns
        -------
        int
            The end record's ``log_time_origin_ns``: a LEO scenario's ``utc_start``; 0 (log_time
            is emulated time) for a tone scenario and for files written before it was recorded.

        Raises
        ------
        IfprocError
            If the recorded value is not a non-negative integer.
        """
        text = self.metadata.get(FORMAT_NAME + "-end", {}).get("log_time_origin_ns", "0")
        if not text.isdigit():
            raise IfprocError(f"{self.path}: metadata log_time_origin_ns = {text!r} is not a non-negative integer")
        return int(text)

    @property
    def time_origin_utc(self) -> str | None:
        """:attr:`time_origin_ns` as RFC 3339 UTC (``2026-12-22T12:00:00.000000Z``); None when it is 0."""
        origin = self.time_origin_ns
        return utc_text(origin) if origin else None

    def load_registers(self, emu) -> None:
        """Queue every recorded register load on an emulator: the delays first, then the coefficients.

        Parameters
        ----------
        emu : Emulator or ReferenceEmulator
            An emulator built from this file's :attr:`config` (anything with ``load_delay`` and
            ``load_coeff``), usually a fresh one, before :meth:`input_blocks` is fed to it.

        Raises
        ------
        IfprocError
            If the file no longer reads as it did at open, or the emulator refuses a load
            (:class:`~ifproc.errors.InputError`, e.g. an emulator of another configuration).
        """
        for d in self.register_loads("delay"):
            emu.load_delay(d["path"], d["n"], d["tau0"], d["tau1"])
        for c in self.register_loads("coeff"):
            emu.load_coeff(c["path"], c["n"], c["a0"], c["a1"], c["b0"], c["b1"])

    def input_blocks(self) -> Iterator[tuple[int, Samples]]:
        """Stream the recorded ADC input, block by block: what the emulators were given.

        Yields
        ------
        tuple of (int, Samples)
            ``(first input sample, block)`` in sample order, where ``block`` is a
            :class:`~ifproc.formats.schema.Samples` of shape ``(n_streams, n, 2)`` (int32 I/Q
            codes, streams in the emulator's row order), ready for ``Emulator.process`` or
            ``ReferenceEmulator.process``.

        Raises
        ------
        IfprocError
            If the file holds no ``'adc'`` stage (recorded without it), holds ADC channels for
            another number of streams than its configuration, or some input block lacks a
            stream or differs in length between streams.
        """
        idents = {i.topic: i for i in self.select("adc")}
        n_streams = self.config.topology.n_streams
        if len(idents) != n_streams:
            raise IfprocError(f"{self.path}: {len(idents)} ADC channels, the configuration has {n_streams} streams")
        pending: dict[int, dict[int, Block]] = {}
        for k, (info, msg) in enumerate(self._messages(set(idents))):
            blk = decode_block(msg.data, info.ident, f"{self.path}: {info.topic} message {k + 1}")
            row = pending.setdefault(blk.first_sample, {})
            row[info.ident.index] = blk
            if len(row) == n_streams:  # every stream's block of this time: one emulator input block
                del pending[blk.first_sample]
                yield blk.first_sample, _stack(row, n_streams, blk.n_samples)
        if pending:
            raise IfprocError(f"{self.path}: ADC blocks at input samples {sorted(pending)[:3]} lack some streams")

    @property
    def start_sample(self) -> int:
        """The output sample index of the recorded run's reset.

        Returns
        -------
        int
            ``start_sample`` of the ``ifproc-golden`` metadata (0 for files written before it
            was recorded): build the emulator that replays the file as
            ``Emulator(config, start_sample)``; the first input block starts at q(start_sample).

        Raises
        ------
        IfprocError
            If the recorded value is not a non-negative integer.
        """
        text = self.metadata[FORMAT_NAME].get("start_sample", "0")
        if not text.isdigit():
            raise IfprocError(f"{self.path}: metadata start_sample = {text!r} is not a non-negative integer")
        return int(text)

    @property
    def coverage(self) -> dict | None:
        """The corner coverage measured while the file was recorded, or None if none was.

        Returns
        -------
        dict or None
            The ``ifproc-golden-coverage`` record's ``coverage`` (docs/mcap.md, "Coverage"):
            events per requantization point and kind, resampler, delay and coefficient traffic.

        Raises
        ------
        IfprocError
            If the record is present but its JSON does not read.
        """
        rec = self.metadata.get(COVERAGE_RECORD)
        if rec is None:
            return None
        try:
            data = json.loads(rec.get("coverage", ""))
        except ValueError as e:
            raise IfprocError(f"{self.path}: {COVERAGE_RECORD} metadata is not JSON ({e})") from None
        if not isinstance(data, dict):
            raise IfprocError(f"{self.path}: {COVERAGE_RECORD} metadata is not a table")
        return data

    @property
    def fir_table(self) -> list[list[int]]:
        """The FIR table the file was recorded with (its ``fir_table.json`` attachment).

        Returns
        -------
        list of list of int
            ``n_phases`` rows of 8 taps each, as integer codes of the configuration's tap format
            (``fir.tap_bits``, ``fir.tap_frac``); row p realizes the fractional delay
            p / n_phases.

        Raises
        ------
        IfprocError
            If the file has no ``fir_table.json`` attachment.
        """
        data = self.attachments.get("fir_table.json")
        if data is None:
            raise IfprocError(f"{self.path}: no fir_table.json attachment")
        return json.loads(data)["taps"]


def _stack(row: dict[int, Block], n_streams: int, n: int) -> Samples:
    out = Samples(n_streams, n)
    for s in range(n_streams):
        blk = row[s]
        if blk.n_samples != n:
            raise IfprocError(
                f"{blk.ident.topic}: block at {blk.first_sample} has {blk.n_samples} samples, other streams {n}"
            )
        out.data[s * 2 * n : (s + 1) * 2 * n] = array.array("i", blk.values)
    return out
