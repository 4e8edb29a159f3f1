"""The golden-vector file format ("ifproc-golden 2", and the version 1 it still reads): MCAP topics,
the sample blocks, the JSON schemas of the register loads, and time.  docs/mcap.md is the prose form.

A sample message is one block of one channel: in version 2 a protobuf message
``ifproc.SampleBlock`` (:data:`BLOCK_FIELDS`; the MCAP schema record holds its FileDescriptorSet,
so that Foxglove, Lichtblick or any protobuf decoder reads it from the file alone), in version 1 a
binary layout of encoding ``ifproc-block`` (:data:`BLOCK_HEADER`, read only).  Both are
self-describing (stage, identity, fixed-point format, first sample index and count) and carry the
exact integer codes: I and Q (a, b for stage 'coeff') as two's complement, little-endian.
Nothing here imports numpy: payloads are packed and unpacked with the standard `array` module.
"""

from __future__ import annotations

import array
import datetime
import json
import struct
import sys
from dataclasses import dataclass

from ..datapath.config import STAGES, TAP_STAGES
from ..datapath.fixed import Format
from ..errors import IfprocError
from . import protobuf
from .protobuf import Field
from .tbdir import describe_channel

FORMAT_NAME = "ifproc-golden"
FORMAT_VERSION = 2  # what the recorder writes
READ_VERSIONS = (1, 2)  # what the reader reads: version 1's sample channels are ifproc-block
PROFILE = FORMAT_NAME  # the MCAP header's profile field
BLOCK_ENCODING = "protobuf"  # message and schema encoding of the sample channels (version 2)
BLOCK_PACKAGE = "ifproc"
BLOCK_MESSAGE = "SampleBlock"
BLOCK_SCHEMA_NAME = f"{BLOCK_PACKAGE}.{BLOCK_MESSAGE}"  # the fully qualified name protobuf readers look up
LEGACY_BLOCK_ENCODING = "ifproc-block"  # version 1's binary sample blocks (read only)
BLOCK_MAGIC = b"IFPB"  # version 1's first bytes; a SampleBlock starts with field 1's key 0x0a
BLOCK_LAYOUT_VERSION = 1
COVERAGE_RECORD = FORMAT_NAME + "-coverage"  # metadata: measured corner coverage (docs/mcap.md)

# Version 1 (read only): magic, layout version, stage code, signed, bits, frac, bytes per component, index, antenna,
# pol, tuning, beam, 3 reserved, n samples, first sample index.
BLOCK_HEADER = struct.Struct("<4sBBBBBBHHBBB3xIQ")
assert BLOCK_HEADER.size == 32

# The sample stages in datapath order: 'adc' is the input (indexed by input sample m), the rest by
# output n; 'resampler' (ifproc 0.3, format version 2 only) is the position tap, before the FIR.
# The stages are the datapath's (TAP_STAGES: per path).  Stage codes are those of the version 1
# header, the file format's, never renumbered; version 1 has no resampler stage.
SAMPLE_STAGES = ("adc", TAP_STAGES[0], *STAGES)
STAGE_CODES = {"adc": 0, "fir": 1, "coeff": 2, "product": 3, "beam": 4}
assert set(STAGE_CODES) | {"resampler"} == set(SAMPLE_STAGES), "every datapath stage needs a stage code"
assert TAP_STAGES[0] == "resampler" and set(TAP_STAGES) <= set(SAMPLE_STAGES)
# The resampler tap's two components per output n (docs/fixed-point.md section 4, docs/mcap.md):
# u = (m - q(n)) * n_phases + phase, q(n) = floor(n * R_num / R_den), and tau(n), the delay in force
# as a code of delay.tau0_format.  Both are integers, recorded as s32.0.
RESAMPLER_FORMAT = Format(True, 32, 0)
NONE_U16, NONE_U8 = 0xFFFF, 0xFF  # identity fields a stage does not have (antenna of a beam, ...)
_TYPECODES = {1: "b", 2: "h", 4: "i"}
for _b, _t in _TYPECODES.items():  # the array module's sizes are platform C sizes: check them once
    assert array.array(_t).itemsize == _b


def container_bytes(bits: int) -> int:
    """Bytes per component for a `bits`-wide two's-complement word: 1, 2 or 4."""
    return 1 if bits <= 8 else 2 if bits <= 16 else 4


@dataclass(frozen=True)
class Identity:
    """Which signal a channel carries: stage plus antenna/pol/tuning/beam (None where not applicable).

    `index` is the row in the emulator's arrays: the stream index for 'adc', the path index for
    resampler/fir/coeff/product, the beam index for 'beam' (docs/fixed-point.md section 2)."""

    stage: str
    index: int
    antenna: int | None
    pol_index: int
    pol: str
    tuning: int
    beam: int | None

    @property
    def topic(self) -> str:
        if self.stage == "adc":
            return f"/adc/a{self.antenna}/{self.pol}/t{self.tuning}"
        if self.stage == "beam":
            return f"/beam/{self.pol}/t{self.tuning}/b{self.beam}"
        return f"/{self.stage}/a{self.antenna}/{self.pol}/t{self.tuning}/b{self.beam}"

    @property
    def selector(self) -> str:
        """The --path / --beam spelling: A/POL/T for adc, A/POL/T/B for a path, POL/T/B for a beam."""
        if self.stage == "adc":
            return f"{self.antenna}/{self.pol}/{self.tuning}"
        if self.stage == "beam":
            return f"{self.pol}/{self.tuning}/{self.beam}"
        return f"{self.antenna}/{self.pol}/{self.tuning}/{self.beam}"

    def describe(self) -> str:
        return describe_channel(self.stage, self.antenna, self.pol, self.tuning, self.beam)


def stage_identities(config, stage: str) -> list[Identity]:
    """Every channel of `stage` for this configuration, in the emulator's row order."""
    topo = config.topology
    if stage == "adc":
        return [
            Identity("adc", topo.stream_index(a, p, t), a, p, topo.pols[p], t, None)
            for a in range(topo.n_antennas)
            for p in range(len(topo.pols))
            for t in range(topo.n_tunings)
        ]
    if stage == "beam":
        return [
            Identity("beam", topo.beam_index(p, t, b), None, p, topo.pols[p], t, b)
            for p in range(len(topo.pols))
            for t in range(topo.n_tunings)
            for b in range(topo.beams_per_tuning)
        ]
    return [Identity(stage, i, a, p, topo.pols[p], t, b) for i, (a, p, t, b) in enumerate(topo.paths)]


def register_topic(kind: str, ident: Identity) -> str:
    """/regs/delay/... or /regs/coeff/... for a path identity."""
    return f"/regs/{kind}/a{ident.antenna}/{ident.pol}/t{ident.tuning}/b{ident.beam}"


def resampler_description(config) -> str:
    """The resampler channels' format text: what the two components are."""
    return f"u, tau: u = (m - q(n)) * {config.fir.n_phases} + phase; tau {config.delay.tau0_format.describe()}"


def check_resampler_tap(config) -> None:
    """Refuse a resampler tap whose tau would not fit its int32 component (delay.int_bits +
    delay.frac_bits above 31); u always fits (|u| < 2**30 for every valid configuration)."""
    bits = config.delay.int_bits + config.delay.frac_bits
    if bits > 31:
        raise IfprocError(
            f"taps: the resampler tap records tau in 32-bit words; delay.int_bits + delay.frac_bits = {bits} > 31"
        )


def resampler_state(config, n: int, u: int, tau: int) -> tuple[int, int, int]:
    """(m, phase, tau) of output `n` from its resampler tap (u, tau)."""
    r_num, r_den = config.rates.ratio
    whole, phase = divmod(u, config.fir.n_phases)
    return n * r_num // r_den + whole, phase, tau


@dataclass(frozen=True)
class Block:
    """One decoded sample message."""

    ident: Identity
    signed: bool
    bits: int
    frac: int
    first_sample: int
    n_samples: int
    values: array.array  # 2 * n_samples components: I0, Q0, I1, Q1, ...

    @property
    def format(self) -> str:
        return f"{'s' if self.signed else 'u'}{self.bits}.{self.frac}"


_SIGN_FILL = bytes(0xFF if b & 0x80 else 0 for b in range(256))  # a byte's sign, as a whole byte


def narrow(raw: bytes, wide: int, width: int, where: str) -> bytes:
    """Native-order signed integers of `wide` bytes narrowed to `width` < `wide` bytes, by byte slices (no
    per-element Python work: ~1 ns per byte against ~100 ns per element through array.array).
    Every value must fit: the dropped bytes must all repeat the kept part's sign, else ValueError
    (never a silent wrap)."""
    if not 0 < width < wide:
        raise ValueError(f"{where}: narrow from {wide} to {width} bytes")
    keep = range(width) if sys.byteorder == "little" else range(wide - width, wide)
    drop = range(width, wide) if sys.byteorder == "little" else range(wide - width)
    sign = raw[keep[-1] if sys.byteorder == "little" else keep[0] :: wide].translate(_SIGN_FILL)
    if any(raw[k::wide] != sign for k in drop):
        raise ValueError(f"{where}: a value does not fit in {8 * width} bits")
    out = bytearray(len(raw) // wide * width)
    for j, k in enumerate(keep):
        out[j::width] = raw[k::wide]
    return bytes(out)


def widen(raw: bytes, narrow_bytes: int, wide: int) -> bytes:
    """Native-order signed integers of `narrow_bytes` bytes widened to `wide` bytes by byte slices
    (the sign byte repeated), every value kept."""
    n = len(raw) // narrow_bytes
    out = bytearray(n * wide)
    if sys.byteorder == "little":
        for k in range(narrow_bytes):
            out[k::wide] = raw[k::narrow_bytes]
        sign = raw[narrow_bytes - 1 :: narrow_bytes].translate(_SIGN_FILL)
        for k in range(narrow_bytes, wide):
            out[k::wide] = sign
    else:
        sign = raw[::narrow_bytes].translate(_SIGN_FILL)
        for k in range(wide - narrow_bytes):
            out[k::wide] = sign
        for k in range(narrow_bytes):
            out[wide - narrow_bytes + k :: wide] = raw[k::narrow_bytes]
    return bytes(out)


BLOCK_FIELDS = (
    Field("stage", 1, "string", "adc (the input, indexed by input sample m), resampler, fir, coeff, product or beam"),
    Field("index", 2, "uint32", "emulator row: stream (adc), path (resampler, fir, coeff, product) or beam"),
    Field("antenna", 3, "int32", "antenna index; -1 for a beam"),
    Field("pol", 4, "string", "polarization name"),
    Field("tuning", 5, "uint32", "tuning index"),
    Field("beam", 6, "int32", "beam within the tuning; -1 for adc"),
    Field("signed", 7, "bool", "two's complement (true) or unsigned codes"),
    Field("bits", 8, "uint32", "B of the format sB.F"),
    Field("frac", 9, "uint32", "F of the format sB.F: value = code * 2^-F"),
    Field("first_sample", 10, "uint64", "sample index of the first sample (iq[0], iq[1]): input m (adc) or output n"),
    Field("n_samples", 11, "uint32", "samples in this block"),
    Field(
        "iq",
        12,
        "repeated sfixed32",
        "I0, Q0, I1, Q1, ... codes (a, b for stage coeff; u, tau for stage resampler), interleaved",
    ),
)
BLOCK_DESCRIPTOR = protobuf.file_descriptor_set(
    "ifproc/sample_block.proto", BLOCK_PACKAGE, {BLOCK_MESSAGE: BLOCK_FIELDS}
)
BLOCK_PROTO = protobuf.proto_source(BLOCK_PACKAGE, {BLOCK_MESSAGE: BLOCK_FIELDS})  # the same, as .proto text


def _int32_le(values: bytes) -> bytes:
    """Native int32s as little-endian bytes (protobuf's sfixed32), on any host."""
    if sys.byteorder == "little":
        return values
    swapped = array.array("i", values)
    swapped.byteswap()
    return swapped.tobytes()


def encode_block(
    ident: Identity,
    signed: bool,
    bits: int,
    frac: int,
    first_sample: int,
    n_samples: int,
    components: bytes | memoryview,
    component_bytes: int,
) -> bytes:
    """One SampleBlock message.  `components` holds 2 * n_samples native-order integers of
    `component_bytes` bytes each (the emulator's int32, the stimulus' int8 or int16), I and Q
    interleaved; they become the int32s of field iq (an int64 input is narrowed, and refused
    with ValueError if a value does not fit)."""
    raw = memoryview(components).cast("B").tobytes()
    w = component_bytes
    if len(raw) != 2 * n_samples * w:
        raise ValueError(f"{ident.topic}: {len(raw) // w} components for {n_samples} samples")
    if w < 4:
        raw = widen(raw, w, 4)
    elif w > 4:
        raw = narrow(raw, w, 4, ident.topic)
    return protobuf.encode(
        BLOCK_FIELDS,
        {
            "stage": ident.stage,
            "index": ident.index,
            "antenna": -1 if ident.antenna is None else ident.antenna,
            "pol": ident.pol,
            "tuning": ident.tuning,
            "beam": -1 if ident.beam is None else ident.beam,
            "signed": signed,
            "bits": bits,
            "frac": frac,
            "first_sample": first_sample,
            "n_samples": n_samples,
            "iq": _int32_le(raw),
        },
    )


def decode_block(data: bytes, ident: Identity, where: str) -> Block:
    """Check a sample message (a SampleBlock, or a version 1 block: it starts with
    :data:`BLOCK_MAGIC`) against the channel it came from and unpack its codes; `where` names the
    file and message in errors."""
    if bytes(data[:4]) == BLOCK_MAGIC:
        return _decode_legacy_block(data, ident, where)
    try:
        d = protobuf.decode(BLOCK_FIELDS, data, where)
    except (ValueError, UnicodeDecodeError) as e:
        raise IfprocError(f"{where}: not an {BLOCK_SCHEMA_NAME} message ({e})") from None
    want = (
        ident.stage,
        ident.index,
        -1 if ident.antenna is None else ident.antenna,
        ident.pol,
        ident.tuning,
        -1 if ident.beam is None else ident.beam,
    )
    got = tuple(d[k] for k in ("stage", "index", "antenna", "pol", "tuning", "beam"))
    if got != want:
        raise IfprocError(
            f"{where}: block (stage, index, antenna, pol, tuning, beam) = {got} does not match its channel's {want}"
        )
    n = d["n_samples"]
    if len(d["iq"]) != 8 * n or not 0 < d["bits"] <= 32:
        raise IfprocError(
            f"{where}: block of {n} samples holds {len(d['iq']) // 4} codes of {d['bits']} bits (expected {2 * n})"
        )
    values = array.array("i", d["iq"])
    if sys.byteorder == "big":
        values.byteswap()
    return Block(ident, d["signed"], d["bits"], d["frac"], d["first_sample"], n, values)


def _decode_legacy_block(data: bytes, ident: Identity, where: str) -> Block:
    """A version 1 block (encoding ifproc-block, :data:`BLOCK_LAYOUT_TEXT`)."""
    if len(data) < BLOCK_HEADER.size:
        raise IfprocError(
            f"{where}: sample message of {len(data)} bytes is shorter than its {BLOCK_HEADER.size}-byte header"
        )
    (magic, version, stage, signed, bits, frac, width, index, antenna, pol, tuning, beam, n, first) = (
        BLOCK_HEADER.unpack_from(data)
    )
    if magic != BLOCK_MAGIC or version != BLOCK_LAYOUT_VERSION:
        raise IfprocError(
            f"{where}: not an ifproc sample block (magic {magic!r}, layout version {version}; "
            f"expected {BLOCK_MAGIC!r} version {BLOCK_LAYOUT_VERSION})"
        )
    want = (
        STAGE_CODES[ident.stage],
        ident.index,
        NONE_U16 if ident.antenna is None else ident.antenna,
        ident.pol_index,
        ident.tuning,
        NONE_U8 if ident.beam is None else ident.beam,
    )
    if (stage, index, antenna, pol, tuning, beam) != want:
        raise IfprocError(
            f"{where}: block header (stage, index, antenna, pol, tuning, beam) = "
            f"{(stage, index, antenna, pol, tuning, beam)} does not match its channel's {want}"
        )
    if width != container_bytes(bits) or len(data) != BLOCK_HEADER.size + 2 * n * width:
        raise IfprocError(
            f"{where}: block of {len(data)} bytes does not hold {n} samples of {width}-byte components after the header"
        )
    values = array.array(_TYPECODES[width], data[BLOCK_HEADER.size :])
    if sys.byteorder == "big" and width > 1:
        values.byteswap()
    return Block(ident, bool(signed), bits, frac, first, n, values)


def time_ns(sample: int, rate_hz: int) -> int:
    """Emulated time of `sample` at `rate_hz` in integer ns: floor(sample * 1e9 / rate), exact
    integer arithmetic (monotonic, no float rounding at any index < 2**53).  A message's log_time
    is this plus the file's time origin (``GoldenFile.time_origin_ns``)."""
    return sample * 1_000_000_000 // rate_hz


def utc_text(ns: int) -> str:
    """A time in ns since the Unix epoch as RFC 3339 UTC to the microsecond (floored), as SigMF's
    core:datetime: ``2026-12-22T12:00:00.000000Z``."""
    t = datetime.datetime(1970, 1, 1, tzinfo=datetime.UTC) + datetime.timedelta(microseconds=ns // 1000)
    return t.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _int(description: str) -> dict:
    return {"type": "integer", "description": description}


def _num(description: str) -> dict:
    return {"type": "number", "description": description}


_IDENTITY_FIELDS = {
    "path": _int("path index (emulator row, docs/fixed-point.md section 2)"),
    "antenna": _int("antenna index"),
    "pol": {"type": "string", "description": "polarization name"},
    "tuning": _int("tuning index"),
    "beam": _int("beam index within the tuning"),
    "n": _int("output sample index at which the load takes effect"),
    "beyond_run": {
        "type": "boolean",
        "description": "present (true) only for a load at or after the first output sample the run did not "
        "produce: it never took effect",
    },
}

DELAY_SCHEMA = {
    "title": "ifproc.DelayLoad",
    "type": "object",
    "description": "Delay register load: tau(n') = tau0 + floor(tau1 * (n' - n) / 2**rate_shift) from n on",
    "properties": {
        **_IDENTITY_FIELDS,
        "tau0": _int("register code, delay.tau0_format (default u27.16), input samples"),
        "tau1": _int("register code, delay.tau1_format (default s18.40), input samples per output sample"),
        "tau0_samples": _num("tau0 in input samples (for plotting; the code is authoritative)"),
        "tau1_samples_per_s": _num("tau1 in input samples per second of emulated time (for plotting)"),
    },
    "required": ["path", "n", "tau0", "tau1"],
}

COEFF_SCHEMA = {
    "title": "ifproc.CoeffLoad",
    "type": "object",
    "description": "Coefficient register load for the epoch starting at output sample n: "
    "a = a0 + a1*t, b = b0 + b1*t, t = n' mod coeff_period_samples",
    "properties": {
        **_IDENTITY_FIELDS,
        "a0": _int("register code, coeff.c0_format (default s18.16)"),
        "a1": _int("register code, coeff.c1_format (default s18.31), per output sample"),
        "b0": _int("register code, coeff.c0_format"),
        "b1": _int("register code, coeff.c1_format, per output sample"),
        "a": _num("a0 as a value (for plotting)"),
        "b": _num("b0 as a value (for plotting)"),
    },
    "required": ["path", "n", "a0", "a1", "b0", "b1"],
}

BLOCK_LAYOUT_TEXT = """ifproc.SampleBlock layout 1 (all little-endian; format version 1, read only)
offset size field
0      4    magic "IFPB"
4      1    layout version (1)
5      1    stage: 0 adc, 1 fir, 2 coeff, 3 product, 4 beam
6      1    signed (1) / unsigned (0)
7      1    bits B of the format sB.F
8      1    fractional bits F
9      1    bytes per component W: 1 (B <= 8), 2 (B <= 16), 4
10     2    index: stream (adc), path (fir/coeff/product) or beam (beam) row
12     2    antenna (0xFFFF for beam)
14     1    pol index (its name is in the channel metadata and the configuration)
15     1    tuning
16     1    beam within the tuning (0xFF for adc)
17     3    reserved, 0
20     4    n: samples in this block
24     8    first sample index: input sample m (adc) or output sample n (others)
32     2nW  n pairs I, Q (a, b for coeff), interleaved, two's complement
"""


def schema_bytes(schema: dict) -> bytes:
    return json.dumps(schema, indent=None, sort_keys=True).encode()


class Samples:
    """A block of samples (n_streams, n, 2) in plain memory: native int32, C order.

    What :meth:`ifproc.formats.reader.GoldenFile.input_blocks` hands out: both emulators take it
    as input (through ``__array_interface__``, or ``tolist``), and so does NumPy
    (``numpy.asarray``), without this package importing either.
    """

    def __init__(self, n_streams: int, n: int):
        self.shape = (n_streams, n, 2)
        self.data = array.array("i", bytes(4 * n_streams * n * 2))

    @property
    def __array_interface__(self) -> dict:
        return {
            "data": (self.data.buffer_info()[0], False),
            "shape": self.shape,
            "typestr": "<i4",
            "strides": None,
            "version": 3,
        }

    def tolist(self) -> list:
        _, n, _ = self.shape
        v = self.data
        return [[[v[2 * (s * n + j)], v[2 * (s * n + j) + 1]] for j in range(n)] for s in range(self.shape[0])]
