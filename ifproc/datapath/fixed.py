"""Fixed-point formats and requantization, as FPGA engineers name them.

A :class:`Format` is (signed, bits, frac): the integer ``v`` stands for ``v * 2**-frac``.
Every requantization in the datapath is one :class:`Requant` = (format, quantization, overflow):
first the quantization drops fractional bits (Vitis HLS ``AP_*`` rounding names), then the
overflow mode maps values outside the format's range.  The pure-Python :func:`requantize` is
the executable specification; :func:`ifproc.datapath.requant.wp_requantize` is the same arithmetic for the warp kernels
(module `requant`: this one stays free of warp so that the configuration loads without it).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from ..errors import ConfigError, as_int, need_int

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
                name = name[len(prefix) :]
        if name in enum_cls.__members__:
            return enum_cls[name]
    names = ", ".join(enum_cls.__members__)
    kind = enum_cls.__name__.lower()
    raise ConfigError(f"{field}: {value!r} is not {'an' if kind[0] in 'aeiou' else 'a'} {kind} mode (one of {names})")


@dataclass(frozen=True)
class Format:
    """Two's-complement (signed) or unsigned fixed-point word of `bits` bits, `frac` of them fractional."""

    signed: bool
    bits: int
    frac: int

    def __post_init__(self) -> None:
        for name in ("bits", "frac"):  # NumPy integers are taken as Python ints; validate() refuses the rest
            i = as_int(getattr(self, name))
            if i is not None:
                object.__setattr__(self, name, i)

    def validate(self, field: str) -> None:
        if not isinstance(self.signed, bool):
            raise ConfigError(f"{field}.signed: {self.signed!r} is not a boolean")
        need_int(self.bits, f"{field}.bits", 2 if self.signed else 1, MAX_BITS)
        need_int(self.frac, f"{field}.frac", 0, 48)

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
