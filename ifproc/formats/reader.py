"""Reads an "ifproc-golden 1" MCAP file back: configuration, register loads, input blocks and the
expected output of every recorded stage.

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
from dataclasses import dataclass, field
from typing import Iterator

from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..datapath.config import Config
from ..errors import IfprocError
from .schema import (BLOCK_ENCODING, FORMAT_NAME, FORMAT_VERSION, PROFILE, SAMPLE_STAGES, Block, Identity, Samples,
                          decode_block, stage_identities)

MAGIC_BYTES = 8


@dataclass
class ChannelInfo:
    topic: str
    ident: Identity | None  # None for register channels
    kind: str  # the stage of a sample channel (ident set), 'delay' or 'coeff' for register loads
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
            raise IfprocError(f"{path}: truncated: it ends inside an MCAP record, without the footer ({size} bytes; "
                              f"{kind}): a golden file is valid only when its writer finished it") from None
        raise IfprocError(f"{path}: corrupt MCAP file ({kind}: {e}; near byte {where} of {size})") from None


class GoldenFile:
    """A validated golden file.  `config`, `metadata`, `attachments`, `channels` are read at open."""

    def __init__(self, path: str):
        self.path = path
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, bytes] = {}
        self.channels: dict[str, ChannelInfo] = {}
        self._by_id: dict[int, ChannelInfo] = {}
        profile = None
        try:
            f = open(path, "rb")
        except OSError as e:
            raise IfprocError(f"{path}: cannot read ({e.strerror})") from None
        with f:
            footer = None
            raw_channels: dict[int, Channel] = {}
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
                elif isinstance(rec, (Channel, Schema)):
                    if isinstance(rec, Channel) and rec.id not in raw_channels:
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
        if version != str(FORMAT_VERSION):
            raise IfprocError(f"{self.path}: {FORMAT_NAME} format version {version!r}; this ifproc reads version "
                              f"{FORMAT_VERSION} only (written by {meta.get('software', 'unknown software')})")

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
            if ch.message_encoding == BLOCK_ENCODING:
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
                raise IfprocError(f"{self.path}: {info.topic}: block at sample {blk.first_sample} is {blk.format}, "
                                  f"the channel's first block s{info.bits}.{info.frac}")
            elif blk.first_sample != info.first_sample + info.samples:
                raise IfprocError(f"{self.path}: {info.topic}: block at sample {blk.first_sample} does not follow "
                                  f"the previous one (expected {info.first_sample + info.samples})")
            info.samples += blk.n_samples
        else:
            try:
                json.loads(msg.data)
            except ValueError as e:
                raise IfprocError(f"{self.path}: {info.topic} message {info.messages}: not JSON ({e})") from None

    # -- queries ------------------------------------------------------------------------------
    @property
    def stages(self) -> tuple[str, ...]:
        held = {c.kind for c in self.channels.values() if c.ident is not None}
        return tuple(s for s in SAMPLE_STAGES if s in held)

    def select(self, stage: str, selector: str | None = None) -> list[Identity]:
        """Identities of `stage` held by the file, all or the one `selector` names (A/POL/T/B ...)."""
        if stage not in self.stages:
            raise IfprocError(f"{self.path}: holds no stage {stage!r} (it holds: {', '.join(self.stages)}; "
                              "record taps with `ifproc golden --taps`)")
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
        """The sample blocks of one channel, in sample order."""
        for k, (info, msg) in enumerate(self._messages({ident.topic})):
            yield decode_block(msg.data, ident, f"{self.path}: {info.topic} message {k + 1}")

    def samples(self, ident: Identity) -> Iterator[tuple[int, int, int]]:
        """(sample index, I, Q) of one channel (a, b for 'coeff')."""
        for blk in self.blocks(ident):
            v = blk.values
            for j in range(blk.n_samples):
                yield blk.first_sample + j, v[2 * j], v[2 * j + 1]

    def register_loads(self, kind: str) -> Iterator[dict]:
        """The recorded 'delay' or 'coeff' loads (dicts as in DELAY_SCHEMA / COEFF_SCHEMA), file order."""
        topics = {c.topic for c in self.channels.values() if c.ident is None and c.kind == kind}
        for _, msg in self._messages(topics):
            yield json.loads(msg.data)

    def load_registers(self, emu) -> None:
        """Queue every recorded register load on an emulator built from `config`."""
        for d in self.register_loads("delay"):
            emu.load_delay(d["path"], d["n"], d["tau0"], d["tau1"])
        for c in self.register_loads("coeff"):
            emu.load_coeff(c["path"], c["n"], c["a0"], c["a1"], c["b0"], c["b1"])

    def input_blocks(self) -> Iterator[tuple[int, Samples]]:
        """(first input sample, :class:`Samples` (n_streams, n, 2)) in order: the emulators' input."""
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
    def fir_table(self) -> list[list[int]]:
        data = self.attachments.get("fir_table.json")
        if data is None:
            raise IfprocError(f"{self.path}: no fir_table.json attachment")
        return json.loads(data)["taps"]


def _stack(row: dict[int, Block], n_streams: int, n: int) -> Samples:
    out = Samples(n_streams, n)
    for s in range(n_streams):
        blk = row[s]
        if blk.n_samples != n:
            raise IfprocError(f"{blk.ident.topic}: block at {blk.first_sample} has {blk.n_samples} samples, "
                              f"other streams {n}")
        out.data[s * 2 * n:(s + 1) * 2 * n] = array.array("i", blk.values)
    return out
