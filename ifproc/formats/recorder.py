"""Streams an emulation to an "ifproc-golden 2" MCAP file while it runs.

Each input block and each BlockResult is written as one message per stream / path / beam (a
protobuf SampleBlock), with one summary message per beam and path (JSON, :mod:`.summary`), and then
dropped.  Messages are written in log_time order: each waits in a queue until nothing recorded
later can be earlier (the next output sample's time, and the next input sample's when the input is
recorded), so memory stays bounded by about one block plus one MCAP chunk, plus the register loads
queued ahead of their time.  The file
is written under a temporary name of its own (``.FILE.XXXXXXXX.part``, :mod:`ifproc.files`) and
renamed when `finish` has written the summary and footer, so a file under the final name is
always complete, also when two runs write the same file at once (the last to finish wins); a
run stopped early (Ctrl-C, SIGTERM: the caller stops at a block boundary and calls finish) says
so in its end metadata.
"""

from __future__ import annotations

import contextlib
import ctypes
import heapq
import importlib.metadata
import itertools
import json
import os
import platform
from typing import TYPE_CHECKING, Any

from mcap.writer import CompressionType, Writer

from .._version import __version__
from ..datapath.config import TAP_STAGES, Config
from ..errors import IfprocError
from ..files import OutputSet, WriteError, check_output_file
from .schema import (
    BLOCK_DESCRIPTOR,
    BLOCK_ENCODING,
    BLOCK_SCHEMA_NAME,
    COEFF_SCHEMA,
    COVERAGE_RECORD,
    DELAY_SCHEMA,
    FORMAT_NAME,
    FORMAT_VERSION,
    PROFILE,
    RESAMPLER_FORMAT,
    SAMPLE_STAGES,
    Identity,
    check_resampler_tap,
    encode_block,
    register_topic,
    resampler_description,
    schema_bytes,
    stage_identities,
    time_ns,
)
from .summary import (
    BEAM_SUMMARY_SCHEMA,
    PATH_SUMMARY_SCHEMA,
    SUMMARY_KIND,
    Summarizer,
    beam_summary_topic,
    path_summary_topic,
)

if TYPE_CHECKING:  # the emulators' block result; importing it at run time would load warp
    from ..datapath.stream import BlockResult

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
DEFAULT_COMPRESSION = "zstd"  # measured in docs/mcap.md: ~2.5x smaller than none, writes fast enough
CHUNK_BYTES = 1 << 20  # MCAP chunk size: what a crash could lose, and the writer's buffer


def stage_requant(config: Config, stage: str):
    """(Format, 'sB.F MODE/MODE' or 'sB.F') of a recorded stage."""
    if stage == "adc":
        return config.adc, config.adc.describe()
    if stage == "resampler":
        return RESAMPLER_FORMAT, resampler_description(config)
    rq = {"fir": config.fir.out, "coeff": config.coeff.out, "product": config.product, "beam": config.beam}[stage]
    return rq.format, rq.describe()


def host_bytes(arr: Any) -> tuple[memoryview, int]:
    """(raw little-endian bytes in C order, bytes per element) of an array.

    Takes anything with ``__array_interface__`` (warp CPU arrays, NumPy arrays,
    :class:`~ifproc.formats.schema.Samples`) or a buffer; an array on another device (a warp CUDA
    array) is first copied to the host with its ``to("cpu")``.
    """
    if getattr(arr, "__array_interface__", None) is None and hasattr(arr, "to"):
        arr = arr.to("cpu")
    iface = getattr(arr, "__array_interface__", None)
    if iface is None:
        mv = memoryview(arr)
        return (mv.cast("B") if mv.c_contiguous else memoryview(mv.tobytes())), mv.itemsize
    size = int(iface["typestr"][2:])
    shape = tuple(iface["shape"])
    n = size
    for d in shape:
        n *= d
    if n == 0:
        return memoryview(b""), size
    ptr = iface["data"][0]
    strides = iface.get("strides")
    contiguous = [size]
    for d in reversed(shape[1:]):
        contiguous.insert(0, contiguous[0] * d)
    if strides is None or tuple(strides) == tuple(contiguous):
        return memoryview(ctypes.string_at(ptr, n)), size
    # A strided view (a slice of a longer recording): gather its innermost runs.
    out = bytearray()
    inner = shape[-1] * size
    runs_contiguous = strides[-1] == size

    def walk(offset: int, dim: int) -> None:
        if dim == len(shape) - 1:
            if runs_contiguous:
                out.extend(ctypes.string_at(ptr + offset, inner))
            else:
                for k in range(shape[-1]):
                    out.extend(ctypes.string_at(ptr + offset + k * strides[-1], size))
            return
        for k in range(shape[dim]):
            walk(offset + k * strides[dim], dim + 1)

    walk(0, 0)
    return memoryview(bytes(out)), size


class _PartFile:
    """FILE's temporary, the stream the MCAP writer writes: a failed write (a full disk, a
    vanished directory) raises :class:`~ifproc.files.WriteError` naming FILE."""

    def __init__(self, path: str, part: str):
        self._path = path
        try:
            self._f = open(part, "xb")
        except OSError as e:
            raise WriteError(path, e.strerror) from None

    def _call(self, name: str, *args):
        try:
            return getattr(self._f, name)(*args)
        except OSError as e:
            raise WriteError(self._path, e.strerror) from None

    def write(self, data) -> int:
        return self._call("write", data)

    def tell(self) -> int:
        return self._f.tell()

    def flush(self) -> None:
        self._call("flush")

    def close(self) -> None:
        self._call("close")


class Recorder:
    """Writes a golden file.  Use as a context manager, or call `finish` yourself.

    Parameters
    ----------
    path : str
        The file to write; it is written under a temporary name beside it and renamed by
        :meth:`finish`.
    config : Config
        The configuration of the run (recorded as the attachment ``config.toml``).
    stages : tuple of str
        The sample stages to record: 'beam' always is; 'adc' (the input) only when named (leave
        it out for long runs: the ATA-42's input is ~0.3 GB per ms; :meth:`input_block` then
        only counts the samples); taps ('fir', 'coeff', 'product') need ``process(..., taps=True)``.
    compression : {'zstd', 'lz4', 'none'}
        MCAP chunk compression.
    scenario : dict, optional
        Plain data describing how the run was made (recorded as JSON metadata).
    seed : int, optional
        The stimulus seed.
    start_sample : int, optional
        The output sample index of the emulators' reset (``Emulator(config, start_sample)``):
        the first input sample recorded is q(start_sample), the first output start_sample.
    run_id : str, optional
        The id of the run whose outputs the file belongs to (``ifproc run``), recorded in the
        metadata so that a file of another run beside them can be told.
    output_set : OutputSet, optional
        The set the file belongs to: its temporary is staged in it, and :meth:`finish` leaves
        it for the set's commit to rename.  Without one the file is a set of its own.
    summaries : bool
        Record the per-block summary channels (:mod:`ifproc.formats.summary`; default on).
    """

    def __init__(
        self,
        path: str,
        config: Config,
        stages: tuple[str, ...] = ("adc", "beam"),
        compression: str = DEFAULT_COMPRESSION,
        scenario: dict | None = None,
        seed: int | None = None,
        start_sample: int = 0,
        run_id: str | None = None,
        output_set: OutputSet | None = None,
        summaries: bool = True,
    ):
        if compression not in COMPRESSIONS:
            raise IfprocError(f"compression: {compression!r} is not one of {', '.join(COMPRESSIONS)}")
        bad = [s for s in stages if s not in SAMPLE_STAGES]
        if bad:
            raise IfprocError(f"stages: {bad[0]!r} is not a stage ({', '.join(SAMPLE_STAGES)})")
        self.path = path
        self.config = config
        self.stages = tuple(s for s in SAMPLE_STAGES if s in set(stages) | {"beam"})
        if "resampler" in self.stages:
            check_resampler_tap(config)
        self.summaries = summaries
        check_output_file(path, "golden file")  # before the temporary exists: nothing left behind
        self._own_set = output_set is None
        self._set = OutputSet() if output_set is None else output_set
        self._part = self._set.temporary(path)  # before the file exists: the set's unwinding removes it too
        self._file = None
        self._finished = False
        try:
            self._file = _PartFile(path, self._part)
            self._start(compression, scenario or {}, seed, start_sample, run_id)
        except BaseException:
            self.abort()
            raise

    def _start(self, compression: str, scenario: dict, seed: int | None, start_sample: int, run_id: str | None):
        config = self.config
        self._w = Writer(
            self._file, chunk_size=CHUNK_BYTES, compression=COMPRESSIONS[compression], enable_data_crcs=True
        )
        self._w.start(profile=PROFILE, library=f"ifproc {__version__}")
        self.blocks = 0
        self.output_samples = 0
        self.next_output_sample = start_sample
        self.input_samples = 0
        self._next_input_sample = 0
        self._seq: dict[int, int] = {}
        self._origin_ns = 0  # log_time of emulated time 0 (set_time_origin)
        # Messages not yet written: (log_time, arrival, channel, payload, n_eff of a register load).
        self._queue: list[tuple[int, int, int, bytes | dict, int | None]] = []
        self._arrival = itertools.count()
        self._written_ns = 0  # log_time of the last message written
        self._topics: dict[int, str] = {}
        self._write_description(compression, scenario, seed, start_sample, run_id)
        self._channels: dict[str, dict[int, tuple[Identity, int]]] = {}
        block_schema = self._w.register_schema(BLOCK_SCHEMA_NAME, BLOCK_ENCODING, BLOCK_DESCRIPTOR)
        rates = config.rates
        for stage in self.stages:
            fmt, described = stage_requant(config, stage)
            rate = rates.fs_in_hz if stage == "adc" else rates.fs_out_hz
            chans = {}
            for ident in stage_identities(config, stage):
                meta = {
                    "stage": stage,
                    "format": fmt.describe(),
                    "requant": described,
                    "index": str(ident.index),
                    "pol": ident.pol,
                    "tuning": str(ident.tuning),
                    "sample_rate_hz": str(rate),
                    "sample_index": "input m" if stage == "adc" else "output n",
                }
                if ident.antenna is not None:
                    meta["antenna"] = str(ident.antenna)
                if ident.beam is not None:
                    meta["beam"] = str(ident.beam)
                cid = self._channel(ident.topic, BLOCK_ENCODING, block_schema, meta)
                chans[ident.index] = (ident, cid)
            self._channels[stage] = chans
        self._paths = stage_identities(config, "fir")  # path identities, for the register messages
        self._reg_channels: dict[str, list[int]] = {}
        for kind, schema in (("delay", DELAY_SCHEMA), ("coeff", COEFF_SCHEMA)):
            sid = self._w.register_schema(schema["title"], "jsonschema", schema_bytes(schema))
            self._reg_channels[kind] = [
                self._channel(register_topic(kind, ident), "json", sid, {"kind": kind, "path": str(ident.index)})
                for ident in self._paths
            ]
        self._summarizer = Summarizer(config, self._paths)
        if self.summaries:
            beam_sid = self._w.register_schema(
                BEAM_SUMMARY_SCHEMA["title"], "jsonschema", schema_bytes(BEAM_SUMMARY_SCHEMA)
            )
            path_sid = self._w.register_schema(
                PATH_SUMMARY_SCHEMA["title"], "jsonschema", schema_bytes(PATH_SUMMARY_SCHEMA)
            )
            kind = {"kind": SUMMARY_KIND}
            self._beam_summary = [
                self._channel(beam_summary_topic(i), "json", beam_sid, {**kind, "beam": str(i.index)})
                for i in stage_identities(config, "beam")
            ]
            self._path_summary = [
                self._channel(path_summary_topic(i), "json", path_sid, {**kind, "path": str(i.index)})
                for i in self._paths
            ]

    def _channel(self, topic: str, encoding: str, schema_id: int, meta: dict) -> int:
        cid = self._w.register_channel(topic, encoding, schema_id, meta)
        self._topics[cid] = topic
        return cid

    def set_time_origin(self, utc_ns: int) -> None:
        """Stamp messages in UTC: log_time = `utc_ns` + emulated time (a LEO scenario's
        ``utc_start``); without it log_time is emulated time from 0.  Only before the first message.

        Raises
        ------
        IfprocError
            If a message was already recorded, or `utc_ns` is not a non-negative integer.
        """
        if self._queue or self._seq:
            raise IfprocError("recorder: the time origin must be set before the first message")
        if not isinstance(utc_ns, int) or utc_ns < 0:
            raise IfprocError(f"recorder: time origin {utc_ns!r} is not a non-negative integer of ns")
        self._origin_ns = utc_ns

    def _time(self, sample: int, rate_hz: int) -> int:
        return self._origin_ns + time_ns(sample, rate_hz)

    # -- log_time order --------------------------------------------------------------------------
    def _push(self, cid: int, t: int, payload: bytes | dict, load_n: int | None = None) -> None:
        if t < self._written_ns:
            raise IfprocError(
                f"recorder: {self._topics[cid]}: a message at log_time {t} ns after one at {self._written_ns} ns was "
                "written (a register load must not lie before the next output sample)"
            )
        heapq.heappush(self._queue, (t, next(self._arrival), cid, payload, load_n))

    def _write_until(self, t_ns: int | None) -> None:
        """Write every queued message with log_time <= `t_ns` (all of them for None), in order."""
        q = self._queue
        while q and (t_ns is None or q[0][0] <= t_ns):
            t, _, cid, payload, _ = heapq.heappop(q)
            data = json.dumps(payload).encode() if isinstance(payload, dict) else payload
            self._w.add_message(cid, t, data, t, self._next_seq(cid))
            self._written_ns = t

    def _write_description(
        self, compression: str, scenario: dict, seed: int | None, start_sample: int, run_id: str | None
    ) -> None:
        cfg = self.config
        self._w.add_metadata(
            FORMAT_NAME,
            {
                "format_version": str(FORMAT_VERSION),
                "software": f"ifproc {__version__}",
                "warp": importlib.metadata.version("warp-lang"),
                "python": platform.python_version(),
                "stages": ",".join(self.stages),
                "compression": compression,
                "seed": "" if seed is None else str(seed),
                "scenario": json.dumps(scenario, sort_keys=True),
                "fs_in_hz": str(cfg.rates.fs_in_hz),
                "fs_out_hz": str(cfg.rates.fs_out_hz),
                "start_sample": str(start_sample),
                "run_id": run_id or "",
            },
        )
        self._w.add_attachment(0, 0, "config.toml", "application/toml", cfg.to_toml().encode())
        fir = {
            "n_phases": cfg.fir.n_phases,
            "tap_bits": cfg.fir.tap_bits,
            "tap_frac": cfg.fir.tap_frac,
            "layout": "taps[phase][k]; tap k multiplies x[m - 3 + k]",
            "taps": [list(row) for row in cfg.fir_table],
        }
        self._w.add_attachment(0, 0, "fir_table.json", "application/json", json.dumps(fir).encode())

    # -- register traffic ---------------------------------------------------------------------
    def _load(self, cid: int, n: int, msg: dict) -> None:
        self._push(cid, self._time(n, self.config.rates.fs_out_hz), msg, n)

    def _next_seq(self, cid: int) -> int:
        self._seq[cid] = self._seq.get(cid, -1) + 1
        return self._seq[cid]

    def _path_fields(self, path: int, n: int) -> dict:
        ident = self._paths[path]
        return {
            "path": path,
            "antenna": ident.antenna,
            "pol": ident.pol,
            "tuning": ident.tuning,
            "beam": ident.beam,
            "n": n,
        }

    def load_delay(self, path: int, n: int, tau0: int, tau1: int = 0) -> None:
        """Record a delay load (after the emulator accepted it): the emulator's call, with `path` the path
        index, so that one tee (host.blocks.Tee) feeds both."""
        d = self.config.delay
        scale = float(1 << d.frac_bits)
        self._load(
            self._reg_channels["delay"][path],
            n,
            {
                **self._path_fields(path, n),
                "tau0": tau0,
                "tau1": tau1,
                "tau0_samples": tau0 / scale,
                "tau1_samples_per_s": tau1 / scale / (1 << d.rate_shift) * self.config.rates.fs_out_hz,
            },
        )

    def load_coeff(self, path: int, n: int, a0: int, a1: int, b0: int, b1: int) -> None:
        """Record a coefficient load (after the emulator accepted it): the emulator's call, `path` the index."""
        scale = float(1 << self.config.coeff.reg_frac)
        self._load(
            self._reg_channels["coeff"][path],
            n,
            {**self._path_fields(path, n), "a0": a0, "a1": a1, "b0": b0, "b1": b1, "a": a0 / scale, "b": b0 / scale},
        )
        self._summarizer.load_coeff(path, n, (a0, a1, b0, b1))

    # -- sample traffic -----------------------------------------------------------------------
    def _rows(self, stage: str, raw: memoryview, size: int, first: int, n: int, rate: int) -> None:
        fmt = stage_requant(self.config, stage)[0]
        row_bytes = 2 * n * size
        t = self._time(first, rate)
        for index, (ident, cid) in self._channels[stage].items():
            data = encode_block(
                ident, fmt.signed, fmt.bits, fmt.frac, first, n, raw[index * row_bytes : (index + 1) * row_bytes], size
            )
            self._push(cid, t, data)

    def input_block(self, first_sample: int, samples: Any) -> None:
        """Record the input block (n_streams, n, 2) that starts at input sample `first_sample`."""
        n = samples.shape[1]
        if n and "adc" in self.stages:
            self._rows("adc", *host_bytes(samples), first_sample, n, self.config.rates.fs_in_hz)
        self.input_samples += n
        self._next_input_sample = first_sample + n

    def output_block(self, result: BlockResult) -> None:
        """Record the recorded stages and the summaries of one BlockResult; completes a block."""
        n, first = result.n_samples, result.first_sample
        fs = self.config.rates.fs_out_hz
        if n:
            for stage in self.stages:
                if stage in TAP_STAGES:
                    if stage not in result.taps:
                        raise IfprocError(
                            f"recorder: stage {stage} is recorded but the block has no taps "
                            "(call process(..., taps=True))"
                        )
                    self._rows(stage, *host_bytes(result.taps[stage]), first, n, fs)
                elif stage == "beam":
                    raw, size = host_bytes(result.beams)
                    self._rows(stage, raw, size, first, n, fs)
                    if self.summaries:
                        self._summaries(result, raw, size)
        self.blocks += 1
        self.output_samples += n
        self.next_output_sample = first + n
        # Nothing recorded later is earlier than the next output (or, recording it, input) sample.
        bound = self._time(self.next_output_sample, fs)
        if "adc" in self.stages:
            bound = min(bound, self._time(self._next_input_sample, self.config.rates.fs_in_hz))
        self._write_until(bound)

    def _summaries(self, result: BlockResult, raw: memoryview, size: int) -> None:
        n, first = result.n_samples, result.first_sample
        t = self._time(first, self.config.rates.fs_out_hz)
        row = 2 * n * size
        summ = self._summarizer
        for beam, cid in enumerate(self._beam_summary):
            self._push(
                cid, t, summ.beam_message(beam, first, n, raw[beam * row : (beam + 1) * row], size, result.saturation)
            )
        for path, cid in enumerate(self._path_summary):
            self._push(cid, t, summ.path_message(path, first, n, result.saturation))

    def finish(
        self, stop_reason: str = "complete", saturation: dict | None = None, coverage: dict | None = None
    ) -> None:
        """Write the end metadata, summary and footer; rename the temporary to FILE (or leave it
        staged in the output set).  If that fails (a full disk), the temporary is removed.

        Parameters
        ----------
        stop_reason : str
            ``'complete'``, or why the run stopped early (``'SIGINT'``, ``'SIGTERM'``).
        saturation : dict, optional
            The saturation counters per stage, per path or beam (``Emulator.saturation_totals``).
        coverage : dict, optional
            Measured corner coverage (plain data, ``host.vectors.coverage.Coverage.to_dict``), written as
            the metadata record ``ifproc-golden-coverage`` before the end record.
        """
        if self._finished:
            return
        try:
            self._end(stop_reason, saturation, coverage)
        except BaseException:
            self.abort()
            raise
        self._finished = True
        if self._own_set:  # (in a caller's set, its commit renames the file)
            self._set.commit()

    def _end(self, stop_reason: str, saturation: dict | None, coverage: dict | None) -> None:
        # Loads queued for output samples the run did not produce never acted: marked, then written.
        beyond = 0
        for _, _, _, payload, load_n in self._queue:
            if load_n is not None and load_n >= self.next_output_sample:
                payload["beyond_run"] = True
                beyond += 1
        self._write_until(None)
        if coverage is not None:
            self._w.add_metadata(COVERAGE_RECORD, {"version": "1", "coverage": json.dumps(coverage, sort_keys=True)})
        self._w.add_metadata(
            FORMAT_NAME + "-end",
            {
                "complete": "true" if stop_reason == "complete" else "false",
                "stop_reason": stop_reason,
                "blocks": str(self.blocks),
                "input_samples_per_stream": str(self.input_samples),
                "output_samples": str(self.output_samples),
                "next_output_sample": str(self.next_output_sample),
                "register_loads_beyond_run": str(beyond),
                "log_time_origin_ns": str(self._origin_ns),
                "saturation": json.dumps(saturation or {}, sort_keys=True),
            },
        )
        self._w.finish()
        self._file.close()

    def abort(self) -> None:
        """Drop the partial file (an error, not an interruption: nothing valid to keep)."""
        if not self._finished:
            self._finished = True
            try:
                if self._file is not None:
                    self._file.close()
            except IfprocError:  # the disk is full: the buffer is lost with the file
                pass
            finally:
                with contextlib.suppress(FileNotFoundError):  # an interrupt before it was made
                    os.remove(self._part)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.finish()
        else:
            self.abort()
