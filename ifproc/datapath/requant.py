"""Requantization for the warp kernels: the twin of :func:`ifproc.datapath.fixed.requantize`.

Kept apart from `fixed` so that the configuration and the file formats load without warp.
"""

from __future__ import annotations

import warp as wp

from . import _warp  # noqa: F401  (compiler flags before any kernel loads)
from .fixed import Overflow, Quantization, Requant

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


# The same lane-wise requantization for native snippets (C++ with clang's vector extensions, eight
# int64 lanes, the snippet's types v8di and v8du): a lambda rq8(v, p, sat) that returns the codes
# and adds -1 to sat in each lane that was clamped.  The parity bit is bit 0 of floor(v / 2**shift),
# which a logical shift gives as well (AVX2 has no 64-bit arithmetic shift: one emulation less).
C_REQUANTIZE8 = """
    auto rq8 = [](v8di v, const auto& p, v8di& sat) -> v8di {
        v8di x = (v + p.bias_pos + ((v < 0) & (p.bias_neg - p.bias_pos)) + ((v8di)((v8du)v >> p.shift) & p.parity))
                 >> p.shift;
        v8di c = __builtin_elementwise_max(__builtin_elementwise_min(x, v8di{} + p.hi), v8di{} + p.lo);
        sat += c != x;
        return c;
    };
"""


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
