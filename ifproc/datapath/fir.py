"""Stage b2: the 8-tap polyphase FIR that delays and decimates each path, 155 -> 103 MS/s.

y[n] = sum_{k=0..7} h[phase(n)][k] * x[m(n) - 3 + k]  (I and Q alike, real taps), accumulated in
full precision (adc.frac + fir.tap_frac fractional bits), then requantized to fir.out.
m(n) and phase(n) come from :mod:`ifproc.datapath.resampler`.
"""

from __future__ import annotations

import warp as wp

from .config import N_TAPS, TAP_OFFSET, Config
from .fixed import requantize
from .requant import vec8l, wp_requantize8_pair, wp_requantize_pair


# -- reference ------------------------------------------------------------------------------------
def fir_output(window: list[tuple[int, int]], phase: int, table, cfg: Config) -> tuple[tuple[int, int], int]:
    """FIR output for the 8 input samples x[m-3 .. m+4]: ((I, Q), number of saturated components)."""
    row = table[phase]
    point = cfg.requant_points.fir
    out, sats = [], 0
    for comp in (0, 1):
        acc = sum(row[k] * window[k][comp] for k in range(N_TAPS))
        v, s = requantize(acc, point.frac_in, point.requant)
        out.append(v)
        sats += s
    return (out[0], out[1]), sats


# -- kernel twin ---------------------------------------------------------------------------------
# The kernels keep input samples packed, x = I + Q * 2**32 in one int64 (I and Q are at most 32-bit
# signed codes), so a window is 8 words.  When every partial sum of a tap row fits 32 bits signed,
# one int64 multiply-accumulate yields both sums, S = S_I + S_Q * 2**32: S_I is the low word read as
# signed, S_Q = (S - S_I) / 2**32, both exact.  Otherwise I and Q accumulate separately.
PACK_SHIFT = 32


def swar_ok(cfg: Config) -> bool:
    """True when |sum_k h[k] * x[k]| < 2**31 for every tap row and every ADC window."""
    x_max = 1 << (cfg.adc.bits - 1)  # |min_int|, the largest ADC magnitude
    return max(sum(abs(h) for h in row) for row in cfg.fir_table) * x_max < 1 << 31


@wp.func
def wp_pack_iq(i: wp.int64, q: wp.int64) -> wp.int64:
    return i + q * (wp.int64(1) << wp.int64(PACK_SHIFT))


@wp.func
def wp_unpack_iq(v: wp.int64):
    # the low word, sign-extended without overflow (kernels on CUDA have no -fwrapv)
    i = ((v & wp.int64(0xFFFFFFFF)) ^ wp.int64(0x80000000)) - wp.int64(0x80000000)
    return i, (v - i) >> wp.int64(PACK_SHIFT)


@wp.func
def _mac(acc_i: wp.int64, acc_q: wp.int64, h: wp.int64, v: wp.int64):
    xi, xq = wp_unpack_iq(v)
    return acc_i + h * xi, acc_q + h * xq


@wp.func
def wp_fir_sums(
    h: vec8l,
    w0: wp.int64,
    w1: wp.int64,
    w2: wp.int64,
    w3: wp.int64,
    w4: wp.int64,
    w5: wp.int64,
    w6: wp.int64,
    w7: wp.int64,
):
    """(sum_I, sum_Q) for tap row h and the packed window w0..w7 = x[m-3 .. m+4], accumulating I and Q
    separately.  The window comes as scalars: a vector would be kept on the stack."""
    acc_i, acc_q = _mac(wp.int64(0), wp.int64(0), h[0], w0)
    acc_i, acc_q = _mac(acc_i, acc_q, h[1], w1)
    acc_i, acc_q = _mac(acc_i, acc_q, h[2], w2)
    acc_i, acc_q = _mac(acc_i, acc_q, h[3], w3)
    acc_i, acc_q = _mac(acc_i, acc_q, h[4], w4)
    acc_i, acc_q = _mac(acc_i, acc_q, h[5], w5)
    acc_i, acc_q = _mac(acc_i, acc_q, h[6], w6)
    return _mac(acc_i, acc_q, h[7], w7)


@wp.func
def wp_fir_packed_sum(
    h: vec8l,
    w0: wp.int64,
    w1: wp.int64,
    w2: wp.int64,
    w3: wp.int64,
    w4: wp.int64,
    w5: wp.int64,
    w6: wp.int64,
    w7: wp.int64,
) -> wp.int64:
    """Both sums in one word, S_I + S_Q * 2**32 (:func:`wp_unpack_iq` splits it), with one
    multiply-accumulate per tap, where :func:`swar_ok` holds."""
    return h[0] * w0 + h[1] * w1 + h[2] * w2 + h[3] * w3 + h[4] * w4 + h[5] * w5 + h[6] * w6 + h[7] * w7


@wp.func
def wp_unpack_iq8(v: vec8l):
    """:func:`wp_unpack_iq` of eight words."""
    i = ((v & vec8l(wp.int64(0xFFFFFFFF))) ^ vec8l(wp.int64(0x80000000))) - vec8l(wp.int64(0x80000000))
    return i, (v - i) >> vec8l(wp.int64(PACK_SHIFT))


# The FIR output is its two exact sums requantized to fir.out: (I, Q, saturations), one output or eight.
wp_fir = wp_requantize_pair
wp_fir8 = wp_requantize8_pair


assert N_TAPS == 8 and TAP_OFFSET == 3  # the kernels' window x[m-3 .. m+4] is written for these
