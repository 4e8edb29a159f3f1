"""Stage b2: the 8-tap polyphase FIR that delays and decimates each path, 155 -> 103 MS/s.

y[n] = sum_{k=0..7} h[phase(n)][k] * x[m(n) - 3 + k]  (I and Q alike, real taps), accumulated in
full precision (adc.frac + fir.tap_frac fractional bits), then requantized to fir.out.
m(n) and phase(n) come from :mod:`ifproc.datapath.resampler`.
"""

from __future__ import annotations

import warp as wp

from .config import N_TAPS, TAP_OFFSET, Config
from .fixed import requantize
from .requant import RequantParams, clamps, requant_params, vec8l, wp_requantize8_pair, wp_requantize_pair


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


def sum_bound(cfg: Config) -> int:
    """The largest |sum_k h[k] * x[k]| over every tap row and every ADC window."""
    x_max = 1 << (cfg.adc.bits - 1)  # |min_int|, the largest ADC magnitude
    return max(sum(abs(h) for h in row) for row in cfg.fir_table) * x_max


def swar_ok(cfg: Config) -> bool:
    """True when |sum_k h[k] * x[k]| < 2**31 for every tap row and every ADC window."""
    return sum_bound(cfg) < 1 << 31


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


# The FIR of a run in int32 SIMD lanes (CPU), sums and requantization: where swar_ok holds, every
# partial sum of I and of Q fits an int32 lane, and AVX2 multiplies eight of them at once (int64
# multiplies stay scalar); where also the FIR point clamps, its shift is below 32 and no sum plus
# its rounding bias reaches 2**31 (fir_lanes_ok), its requantization fits the same lanes.  The
# history word x = I + Q * 2**32 is, as two int32 words, (I, Q - [I < 0]): the high word is
# corrected by the low word's sign, then a window of 8 samples is 16 words, two 256-bit loads,
# multiplied by the tap row with each tap twice (dup_taps).  The eight products of an output hold 4
# partial (I, Q) pairs; four outputs' partials are summed by a transposition (64-bit unpacks, then
# 128-bit halves), which leaves their (S_I, S_Q) pairs in order, requantized in place
# (requant.wp_requantize8's arithmetic on int32 lanes, in the lambda `four`): the (I, Q) int32 pairs
# of the FIR output, the layout of fused_kernel's _pair.  A run's last outputs that do not fill
# eight lanes take the same steps with the first position repeated, and only theirs are stored and
# counted.  Positions come from the stepping (ifproc.datapath.fused_kernel) as pos = jj + phase *
# 2**32, jj the history index of x[m - 3]. Returns the saturated components.  Clang's vector
# extensions (no header, no intrinsics): on CUDA there is no such pass (the kernel takes the scalar
# form there), so the body is left empty.
_FIR_LANES_SNIPPET = """
#if !defined(__CUDA_ARCH__)
    typedef int v8si __attribute__((vector_size(32)));
    typedef int v8si_u __attribute__((vector_size(32), aligned(4)));
    typedef unsigned long long v4du __attribute__((vector_size(32)));
    typedef long long v4di_u __attribute__((vector_size(32), aligned(8)));
    const int32_t* xw = (const int32_t*)x.data;
    const int32_t* h2 = taps2.data;
    int64_t* s = scr.data;
    const int shift = (int)rq.shift, parity = (int)rq.parity;
    const int bias_pos = (int)rq.bias_pos, bias_d = (int)(rq.bias_neg - rq.bias_pos);
    const v8si lo = v8si{} + (int)rq.lo, hi = v8si{} + (int)rq.hi;
    v8si sat = {};
    auto pair_sums = [&](int64_t pos0, int64_t pos1) -> v4du {  // two outputs' four partial pairs
        v4du q[2];
        const int64_t pos[2] = {pos0, pos1};
        for (int e = 0; e < 2; e++) {
            const int32_t* w = xw + 2 * (int64_t)(uint32_t)pos[e];
            const int32_t* h = h2 + 16 * (pos[e] >> 32);
            v8si a = *(const v8si_u*)w;
            v8si b = *(const v8si_u*)(w + 8);
            a -= (v8si)(((v4du)(a >> 31)) << 32);
            b -= (v8si)(((v4du)(b >> 31)) << 32);
            q[e] = (v4du)(a * *(const v8si_u*)h + b * *(const v8si_u*)(h + 8));
        }
        return (v4du)((v8si)__builtin_shufflevector(q[0], q[1], 0, 4, 2, 6)
                      + (v8si)__builtin_shufflevector(q[0], q[1], 1, 5, 3, 7));
    };
    auto four = [&](const int64_t* pos, v8si keep) {  // four outputs' FIR output pairs; keep: lanes counted
        v4du a = pair_sums(pos[0], pos[1]), b = pair_sums(pos[2], pos[3]);
        v8si v = (v8si)__builtin_shufflevector(a, b, 0, 1, 4, 5) + (v8si)__builtin_shufflevector(a, b, 2, 3, 6, 7);
        v8si y = (v + bias_pos + ((v < 0) & bias_d) + ((v >> shift) & parity)) >> shift;
        v8si c = __builtin_elementwise_max(__builtin_elementwise_min(y, hi), lo);
        sat += (c != y) & keep;
        return c;
    };
    const v8si all = v8si{} - 1;
    int r = 0;
    for (; r + 8 <= n_run; r += 8) {
        *(v8si_u*)(s + r_out + r) = four(s + r_pos + r, all);
        *(v8si_u*)(s + r_out + r + 4) = four(s + r_pos + r + 4, all);
    }
    if (r < n_run) {
        int64_t pos[8];
        for (int k = 0; k < 8; k++)
            pos[k] = s[r_pos + (r + k < n_run ? r + k : r)];
        const v8si lane = {0, 0, 1, 1, 2, 2, 3, 3};
        v8si y[2];
        for (int half = 0; half < 2; half++)
            y[half] = four(pos + 4 * half, lane + 4 * half < n_run - r);
        for (int k = r; k < n_run; k++)
            s[r_out + k] = ((const int64_t*)y)[k - r];
    }
    int n_sat = 0;
    for (int k = 0; k < 8; k++)
        n_sat -= sat[k];
    return n_sat;
#else
    return 0;
#endif
"""


@wp.func_native(_FIR_LANES_SNIPPET)
def wp_fir_lanes_run(
    x: wp.array(dtype=wp.int64),  # the packed history (wp_pack_iq)
    taps2: wp.array(dtype=wp.int32),  # [phase * 16 + 2 * k + iq]: tap k (dup_taps)
    scr: wp.array(dtype=wp.int64),  # positions at [r_pos + r], the FIR output pairs go to [r_out + r]
    r_pos: int,
    r_out: int,
    n_run: int,
    rq: RequantParams,  # the FIR point (fir_lanes_ok)
) -> int: ...


def fir_lanes_ok(cfg: Config) -> bool:
    """True when :func:`wp_fir_lanes_run` computes the FIR output: swar_ok, the FIR point clamps, its
    shift is below 32 (an int32 shift by 32 or more is undefined, and its biases, below 2**shift,
    must fit an int32), and the largest sum plus the largest bias added before the shift stays
    below 2**31 (a negative sum plus its bias, 0 to 2**shift - 1, stays above -2**31 and below
    2**31)."""
    pt = cfg.requant_points.fir
    rq = requant_params(pt.frac_in, pt.requant)
    return swar_ok(cfg) and clamps(rq) and rq.shift < 32 and sum_bound(cfg) + rq.bias_pos + rq.parity < 1 << 31


def dup_taps(cfg: Config) -> list[int]:
    """The tap table for :func:`wp_fir_lanes_run`: per phase, each tap twice (for I and Q)."""
    return [h for row in cfg.fir_table for tap in row for h in (tap, tap)]


# The FIR output is its two exact sums requantized to fir.out: (I, Q, saturations), one output or eight.
wp_fir = wp_requantize_pair
wp_fir8 = wp_requantize8_pair


assert N_TAPS == 8 and TAP_OFFSET == 3  # the kernels' window x[m-3 .. m+4] is written for these
