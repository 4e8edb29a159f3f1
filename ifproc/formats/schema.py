"""The golden-vector file format ("ifproc-golden 1"): MCAP topics, the binary sample-block layout,
the JSON schemas of the register loads, and emulated time.  docs/mcap.md is the prose form.

Every sample message starts with a 32-byte little-endian header (BLOCK_HEADER) that makes it
self-describing: stage, path or beam identity, fixed-point format, first sample index and count.
The payload follows: n (I, Q) pairs (a, b for stage 'coeff'), interleaved, two's complement,
little-endian, each component in the smallest of 1, 2 or 4 bytes that holds the format's bits.
Nothing here imports numpy: payloads are packed and unpacked with the standard `array` module.
"""

from __future__ import annotations

import array
import json
import struct
import sys
from dataclasses import dataclass

from ..datapath.config import STAGES
from ..errors import IfprocError
from .tbdir import describe_channel

FORMAT_NAME = "ifproc-golden"
FORMAT_VERSION = 1
PROFILE = FORMAT_NAME  # the MCAP header's profile field
BLOCK_ENCODING = "ifproc-block"  # message encoding of the binary sample channels
BLOCK_SCHEMA_NAME = "ifproc.SampleBlock"
BLOCK_MAGIC = b"IFPB"
BLOCK_LAYOUT_VERSION = 1
COVERAGE_RECORD = FORMAT_NAME + "-coverage"  # metadata: measured corner coverage (docs/mcap.md)

# magic, layout version, stage code, signed, bits, frac, bytes per component, index, antenna,
# pol, tuning, beam, 3 reserved, n samples, first sample index.
BLOCK_HEADER = struct.Struct("<4sBBBBBBHHBBB3xIQ")
assert BLOCK_HEADER.size == 32

# Stage codes in the header; 'adc' is the input (indexed by input sample m), the rest by output n.
# The stages are the datapath's (TAP_STAGES: per path); the codes are the file format's, never renumbered.
SAMPLE_STAGES = ("adc", *STAGES)
STAGE_CODES = {"adc": 0, "fir": 1, "coeff": 2, "product": 3, "beam": 4}
assert tuple(STAGE_CODES) == SAMPLE_STAGES, "every datapath stage needs a stage code in the block header"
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
    fir/coeff/product, the beam index for 'beam' (docs/fixed-point.md section 2)."""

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
    """Header + payload.  `components` holds 2 * n_samples little-endian integers of
    `component_bytes` bytes each (the emulator's int32 or the stimulus' int16); they are narrowed
    to the container of `bits` here (values are in range by construction of the datapath)."""
    width = container_bytes(bits)
    raw = memoryview(components).cast("B")
    if len(raw) != 2 * n_samples * component_bytes:
        raise ValueError(f"{ident.topic}: {len(raw) // component_bytes} components for {n_samples} samples")
    if width == component_bytes:
        payload = raw.tobytes()
    elif width < component_bytes:
        payload = narrow(raw.tobytes(), component_bytes, width, ident.topic)
    else:  # a narrower input type (int8 samples of a 12-bit ADC): widen, every value fits
        payload = array.array(_TYPECODES[width], raw.cast(_TYPECODES[component_bytes])).tobytes()
    if sys.byteorder == "big" and width > 1:
        swapped = array.array(_TYPECODES[width], payload)
        swapped.byteswap()
        payload = swapped.tobytes()
    head = BLOCK_HEADER.pack(
        BLOCK_MAGIC,
        BLOCK_LAYOUT_VERSION,
        STAGE_CODES[ident.stage],
        int(signed),
        bits,
        frac,
        width,
        ident.index,
        NONE_U16 if ident.antenna is None else ident.antenna,
        ident.pol_index,
        ident.tuning,
        NONE_U8 if ident.beam is None else ident.beam,
        n_samples,
        first_sample,
    )
    return head + payload


def decode_block(data: bytes, ident: Identity, where: str) -> Block:
    """Check the header against the channel it came from and unpack the payload; `where` names
    the file and message in errors."""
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
    integer arithmetic (monotonic, no float rounding at any index < 2**53)."""
    return sample * 1_000_000_000 // rate_hz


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

BLOCK_LAYOUT_TEXT = """ifproc.SampleBlock layout 1 (all little-endian)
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
