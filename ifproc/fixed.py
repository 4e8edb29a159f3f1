"""Fixed-point formats and requantization, as FPGA engineers name them.

A :class:`Format` is (signed, bits, frac): the integer ``v`` stands for ``v * 2**-frac``.
Every requantization in the datapath is one :class:`Requant` = (format, quantization, overflow):
first the quantization drops fractional bits (Vitis HLS ``AP_*`` rounding names), then the
overflow mode maps values outside the format's range.  The pure-Python :func:`requantize` is
the executable specification; :func:`wp_requantize` is the same arithmetic for the warp kernels.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import warp as wp

from . import _warp  # noqa: F401  (compiler flags before any kernel loads)

from .errors import ConfigError

MAX_BITS = 32  # every datapath word is stored in an int32 container


class Quantization(enum.IntEnum):
    """How fractional bits are dropped (names and semantics of Vitis HLS ``ap_fixed``)."""

    TRN = 0  # toward -inf (floor): just drop the bits
    TRN_ZERO = 1  # toward zero
    RND = 2  # to nearest, ties toward +inf
    RND_ZERO = 3  # to nearest, ties toward zero
    RND_INF = 4  # to nearest, ties away from zero
    RND_MIN_INF = 5  # to nearest, ties toward -inf
    RND_CONV = 6  # to nearest, ties to even (convergent, unbiased)


class Overflow(enum.IntEnum):
    """What happens to a quantized value outside the format's range."""

    SAT = 0  # clamp to the nearest end of the range
    SAT_ZERO = 1  # replace by zero
    SAT_SYM = 2  # clamp to [-max, +max]: the most negative code is never produced (signed only)
    WRAP = 3  # keep the low `bits` bits, two's complement


def _parse_enum(enum_cls, value, field: str):
    if isinstance(value, enum_cls):
        return value
    if isinstance(value, str):
        name = value.strip().upper()
        for prefix in ("AP_",):  # accept the C++ spellings AP_RND_CONV, AP_SAT
            if name.startswith(prefix):
                name = name[len(prefix):]
        if name in enum_cls.__members__:
            return enum_cls[name]
    names = ", ".join(enum_cls.__members__)
    raise ConfigError(f"{field}: {value!r} is not a {enum_cls.__name__.lower()} mode (one of {names})")


@dataclass(frozen=True)
class Format:
    """Two's-complement (signed) or unsigned fixed-point word of `bits` bits, `frac` of them fractional."""

    signed: bool
    bits: int
    frac: int

    def validate(self, field: str) -> None:
        if not isinstance(self.signed, bool):
            raise ConfigError(f"{field}.signed: {self.signed!r} is not a boolean")
        lo_bits = 2 if self.signed else 1
        if not isinstance(self.bits, int) or isinstance(self.bits, bool) or not lo_bits <= self.bits <= MAX_BITS:
            raise ConfigError(f"{field}.bits: {self.bits!r} is outside [{lo_bits}, {MAX_BITS}]")
        if not isinstance(self.frac, int) or isinstance(self.frac, bool) or not 0 <= self.frac <= 48:
            raise ConfigError(f"{field}.frac: {self.frac!r} is outside [0, 48]")

    @property
    def min_int(self) -> int:
        return -(1 << (self.bits - 1)) if self.signed else 0

    @property
    def max_int(self) -> int:
        return (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1

    @property
    def magnitude_bits(self) -> int:
        """Bits b such that every code satisfies |v| <= 2**b (bounds for intermediate widths)."""
        return self.bits - 1 if self.signed else self.bits

    def contains(self, v: int) -> bool:
        return self.min_int <= v <= self.max_int

    def describe(self) -> str:
        return f"{'s' if self.signed else 'u'}{self.bits}.{self.frac}"


@dataclass(frozen=True)
class Requant:
    """One requantization point: target format plus the quantization and overflow modes."""

    format: Format
    quantization: Quantization = Quantization.RND_CONV
    overflow: Overflow = Overflow.SAT

    def validate(self, field: str) -> None:
        self.format.validate(f"{field}.format")
        object.__setattr__(self, "quantization", _parse_enum(Quantization, self.quantization, f"{field}.quantization"))
        object.__setattr__(self, "overflow", _parse_enum(Overflow, self.overflow, f"{field}.overflow"))

    def describe(self) -> str:
        return f"{self.format.describe()} {self.quantization.name}/{self.overflow.name}"


def quantize(v: int, shift: int, mode: Quantization) -> int:
    """Drop `shift` fractional bits of the integer `v` (shift <= 0 scales up exactly)."""
    if shift <= 0:
        return v << -shift
    q = v >> shift  # Python's >> floors, like an arithmetic shift
    r = v - (q << shift)  # 0 <= r < 2**shift
    half = 1 << (shift - 1)
    if mode == Quantization.TRN:
        up = False
    elif mode == Quantization.TRN_ZERO:
        up = v < 0 and r != 0
    elif mode == Quantization.RND:
        up = r >= half
    elif mode == Quantization.RND_ZERO:
        up = r > half or (r == half and v < 0)
    elif mode == Quantization.RND_INF:
        up = r > half or (r == half and v >= 0)
    elif mode == Quantization.RND_MIN_INF:
        up = r > half
    elif mode == Quantization.RND_CONV:
        up = r > half or (r == half and (q & 1) == 1)
    else:
        raise ValueError(f"unknown quantization mode {mode!r}")
    return q + 1 if up else q


def overflow(v: int, fmt: Format, mode: Overflow) -> tuple[int, bool]:
    """Map `v` into `fmt`'s range; the flag says whether it was out of range (a saturation event)."""
    lo, hi = fmt.min_int, fmt.max_int
    if mode == Overflow.SAT_SYM and fmt.signed:
        lo = -hi
    if lo <= v <= hi:
        return v, False
    if mode in (Overflow.SAT, Overflow.SAT_SYM):
        return (lo if v < lo else hi), True
    if mode == Overflow.SAT_ZERO:
        return 0, True
    if mode == Overflow.WRAP:
        return ((v - fmt.min_int) % (1 << fmt.bits)) + fmt.min_int, True
    raise ValueError(f"unknown overflow mode {mode!r}")


def requantize(v: int, frac_in: int, rq: Requant) -> tuple[int, bool]:
    """Reference requantization of `v` (with `frac_in` fractional bits) to `rq`: (code, saturated)."""
    return overflow(quantize(v, frac_in - rq.format.frac, rq.quantization), rq.format, rq.overflow)


# ---------------------------------------------------------------------------------------------
# The same arithmetic for the kernels, without branches on the mode: every quantization mode is
# floor((v + bias) / 2**shift) with a bias chosen by the sign of v, plus the parity bit of
# floor(v / 2**shift) for RND_CONV (ties go up exactly when q is odd).  The host precomputes the
# biases, so a kernel does one add, one select and one shift, and compares for overflow.


@wp.struct
class RequantParams:
    mul: wp.int64  # 2**max(0, frac_out - frac_in): growing the fraction is exact
    shift: wp.int64  # max(0, frac_in - frac_out)
    bias_pos: wp.int64  # added before the shift when v >= 0
    bias_neg: wp.int64  # ... when v < 0
    parity: wp.int64  # 1 for RND_CONV: add bit 0 of floor(v / 2**shift)
    overflow: wp.int32
    lo: wp.int64  # lowest code not counted as saturation (-max for SAT_SYM)
    hi: wp.int64
    wrap_lo: wp.int64  # format minimum, for WRAP
    wrap_mask: wp.int64  # 2**bits - 1


def _biases(shift: int, mode: Quantization) -> tuple[int, int, int]:
    """(bias for v >= 0, bias for v < 0, parity flag) such that quantize = (v + bias [+ parity]) >> shift."""
    if shift == 0:
        return 0, 0, 0
    h = 1 << (shift - 1)
    one = (1 << shift) - 1  # rounds any nonzero remainder up
    return {
        Quantization.TRN: (0, 0, 0),
        Quantization.TRN_ZERO: (0, one, 0),
        Quantization.RND: (h, h, 0),
        Quantization.RND_ZERO: (h - 1, h, 0),
        Quantization.RND_INF: (h, h - 1, 0),
        Quantization.RND_MIN_INF: (h - 1, h - 1, 0),
        Quantization.RND_CONV: (h - 1, h - 1, 1),
    }[mode]


def requant_params(frac_in: int, rq: Requant) -> RequantParams:
    fmt = rq.format
    shift = frac_in - fmt.frac
    p = RequantParams()
    p.mul = 1 << max(0, -shift)
    p.shift = max(0, shift)
    p.bias_pos, p.bias_neg, p.parity = _biases(p.shift, rq.quantization)
    p.overflow = int(rq.overflow)
    p.hi = fmt.max_int
    p.lo = -fmt.max_int if (rq.overflow == Overflow.SAT_SYM and fmt.signed) else fmt.min_int
    p.wrap_lo = fmt.min_int
    p.wrap_mask = (1 << fmt.bits) - 1
    return p


@wp.func
def wp_requantize(v: wp.int64, p: RequantParams):
    """(code, 1 if out of range else 0): the kernel twin of :func:`requantize`."""
    w = v * p.mul
    bias = wp.where(w < wp.int64(0), p.bias_neg, p.bias_pos) + ((w >> p.shift) & p.parity)
    x = (w + bias) >> p.shift
    if x >= p.lo and x <= p.hi:
        return x, wp.int32(0)
    if p.overflow == 1:
        return wp.int64(0), wp.int32(1)
    if p.overflow == 3:
        return ((x - p.wrap_lo) & p.wrap_mask) + p.wrap_lo, wp.int32(1)
    if x < p.lo:
        return p.lo, wp.int32(1)
    return p.hi, wp.int32(1)


# Eight lanes at once, for the modes that clamp (SAT, SAT_SYM) where the fraction does not grow
# (mul == 1): the same bias and shift, then min/max instead of the range branches, so the compiler
# emits SIMD code.  Saturation comes back as a mask, -1 in each lane that was clamped.
LANES = 8
vec8l = wp.types.vector(length=LANES, dtype=wp.int64)


def clamps(p: RequantParams) -> bool:
    """True when :func:`wp_requantize8` computes what :func:`wp_requantize` does for p."""
    return p.mul == 1 and p.overflow in (Overflow.SAT, Overflow.SAT_SYM)


@wp.func
def wp_requantize8(v: vec8l, p: RequantParams):
    """(codes, saturation mask) of eight values: the lane-wise twin of :func:`wp_requantize`."""
    shift = vec8l(p.shift)
    sign = v >> vec8l(wp.int64(63))  # -1 where v < 0
    x = (v + vec8l(p.bias_pos) + (sign & vec8l(p.bias_neg - p.bias_pos)) + ((v >> shift) & vec8l(p.parity))) >> shift
    c = wp.max(wp.min(x, vec8l(p.hi)), vec8l(p.lo))
    d = x - c
    return c, (d | (vec8l() - d)) >> vec8l(wp.int64(63))


@wp.func
def wp_requantize_pair(a: wp.int64, b: wp.int64, p: RequantParams):
    """Both components of a complex value (or I and Q) at one requantization point:
    (code a, code b, saturations)."""
    ca, sa = wp_requantize(a, p)
    cb, sb = wp_requantize(b, p)
    return ca, cb, sa + sb


@wp.func
def wp_requantize8_pair(a: vec8l, b: vec8l, p: RequantParams):
    """:func:`wp_requantize_pair` of eight values each: (codes a, codes b, sum of the masks)."""
    ca, sa = wp_requantize8(a, p)
    cb, sb = wp_requantize8(b, p)
    return ca, cb, sa + sb
