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


# The FIR sums of a run in int32 SIMD lanes (CPU): where swar_ok holds, every partial sum of I and
# of Q fits an int32 lane, and AVX2 multiplies eight of them at once (int64 multiplies stay scalar).
# The history word x = I + Q * 2**32 is, as two int32 words, (I, Q - [I < 0]): the high word is
# corrected by the low word's sign, then a window of 8 samples is 16 words, two 256-bit loads,
# multiplied by the tap row with each tap twice (dup_taps).  The eight products of an output
# hold 4 partial (I, Q) pairs; eight outputs' partials are summed by a transposition (64-bit
# unpacks, then 128-bit halves), which leaves the eight (S_I, S_Q) pairs in order; the high words
# get the low words' borrow back, giving S_I + S_Q * 2**32, the word wp_fir_packed_sum makes.  A
# run's outputs that do not fill eight lanes take the same sum one at a time.  Positions come from
# the scalar stepping (ifproc.datapath.fused_kernel) as pos = jj + phase * 2**32, jj the history
# index of x[m - 3].  Clang's vector extensions (no header, no intrinsics): on CUDA there is no
# such pass (the kernel takes the scalar form there), so the body is left empty.
_FIR_LANES_SNIPPET = """
#if !defined(__CUDA_ARCH__)
    typedef int v8si __attribute__((vector_size(32)));
    typedef int v8si_u __attribute__((vector_size(32), aligned(4)));
    typedef unsigned long long v4du __attribute__((vector_size(32)));
    typedef long long v4di_u __attribute__((vector_size(32), aligned(8)));
    const int32_t* xw = (const int32_t*)x.data;
    const int32_t* h2 = taps2.data;
    int64_t* s = scr.data;
    int r = 0;
    for (; r + 8 <= n_run; r += 8) {
        v4du u[4];
        for (int p = 0; p < 4; p++) {
            v4du q[2];
            for (int e = 0; e < 2; e++) {
                int64_t pos = s[r_pos + r + 2 * p + e];
                const int32_t* w = xw + 2 * (int64_t)(uint32_t)pos;
                const int32_t* h = h2 + 16 * (pos >> 32);
                v8si a = *(const v8si_u*)w;
                v8si b = *(const v8si_u*)(w + 8);
                a -= (v8si)(((v4du)(a >> 31)) << 32);
                b -= (v8si)(((v4du)(b >> 31)) << 32);
                q[e] = (v4du)(a * *(const v8si_u*)h + b * *(const v8si_u*)(h + 8));
            }
            u[p] = (v4du)((v8si)__builtin_shufflevector(q[0], q[1], 0, 4, 2, 6)
                          + (v8si)__builtin_shufflevector(q[0], q[1], 1, 5, 3, 7));
        }
        for (int half = 0; half < 2; half++) {
            v4du a = u[2 * half], b = u[2 * half + 1];
            v8si t = (v8si)__builtin_shufflevector(a, b, 0, 1, 4, 5) + (v8si)__builtin_shufflevector(a, b, 2, 3, 6, 7);
            t += (v8si)(((v4du)(t >> 31)) << 32);
            *(v4di_u*)(s + r_out + r + 4 * half) = (v4di_u)t;
        }
    }
    for (; r < n_run; r++) {
        int64_t pos = s[r_pos + r];
        const int64_t* w = x.data + (int64_t)(uint32_t)pos;
        const int32_t* h = h2 + 16 * (pos >> 32);
        int64_t acc = 0;
        for (int k = 0; k < 8; k++)
            acc += (int64_t)h[2 * k] * w[k];
        s[r_out + r] = acc;
    }
#endif
"""


@wp.func_native(_FIR_LANES_SNIPPET)
def wp_fir_lanes_run(
    x: wp.array(dtype=wp.int64),  # the packed history (wp_pack_iq)
    taps2: wp.array(dtype=wp.int32),  # [phase * 16 + 2 * k + iq]: tap k (dup_taps)
    scr: wp.array(dtype=wp.int64),  # positions at [r_pos + r], the packed sums go to [r_out + r]
    r_pos: int,
    r_out: int,
    n_run: int,
): ...


def dup_taps(cfg: Config) -> list[int]:
    """The tap table for :func:`wp_fir_lanes_run`: per phase, each tap twice (for I and Q)."""
    return [h for row in cfg.fir_table for tap in row for h in (tap, tap)]


# The FIR output is its two exact sums requantized to fir.out: (I, Q, saturations), one output or eight.
wp_fir = wp_requantize_pair
wp_fir8 = wp_requantize8_pair


assert N_TAPS == 8 and TAP_OFFSET == 3  # the kernels' window x[m-3 .. m+4] is written for these
