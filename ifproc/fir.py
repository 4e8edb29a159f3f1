"""Stage b2: the 8-tap polyphase FIR that delays and decimates each path, 155 -> 103 MS/s.

y[n] = sum_{k=0..7} h[phase(n)][k] * x[m(n) - 3 + k]  (I and Q alike, real taps), accumulated in
full precision (adc.frac + fir.tap_frac fractional bits), then requantized to fir.out.
m(n) and phase(n) come from :mod:`ifproc.resampler`.
"""
from __future__ import annotations

import warp as wp

from .config import N_TAPS, TAP_OFFSET, Config
from .fixed import RequantParams, requantize, wp_requantize
from .resampler import wp_delay_register, wp_position


# -- reference ------------------------------------------------------------------------------------
def fir_output(window: list[tuple[int, int]], phase: int, table, cfg: Config) -> tuple[tuple[int, int], int]:
    """FIR output for the 8 input samples x[m-3 .. m+4]: ((I, Q), number of saturated components)."""
    row = table[phase]
    frac_in = cfg.adc.frac + cfg.fir.tap_frac
    out, sats = [], 0
    for comp in (0, 1):
        acc = sum(row[k] * window[k][comp] for k in range(N_TAPS))
        v, s = requantize(acc, frac_in, cfg.fir.out)
        out.append(v)
        sats += s
    return (out[0], out[1]), sats


# -- kernel ------------------------------------------------------------------------------------------
@wp.kernel(enable_backward=False)
def delay_fir_kernel(
    x: wp.array3d(dtype=wp.int32),  # [stream, m - x_base, iq]
    x_base: wp.int64,
    path_stream: wp.array(dtype=wp.int32),
    seg_ptr: wp.array(dtype=wp.int32),  # CSR over paths: delay segments overlapping the block
    seg_n: wp.array(dtype=wp.int64),
    seg_regs: wp.array2d(dtype=wp.int64),  # [segment, (tau0, tau1)]
    taps: wp.array2d(dtype=wp.int32),
    n_lo: wp.int64,
    n_out: wp.int32,
    chunk: wp.int32,
    r_num: wp.int64,
    r_den: wp.int64,
    frac_bits: wp.int64,
    n_phases: wp.int64,
    rate_shift: wp.int64,
    rq: RequantParams,
    out: wp.array3d(dtype=wp.int32),  # [path, n - n_lo, iq]
    sat: wp.array(dtype=wp.int32),  # [path]
    index_error: wp.array(dtype=wp.int32),  # [1]: set if an input index fell outside x (a bug, never data)
):
    p, c = wp.tid()
    i0 = c * chunk
    i1 = wp.min(i0 + chunk, n_out)
    s = path_stream[p]
    k = seg_ptr[p]
    k_end = seg_ptr[p + 1]
    n_x = wp.int64(x.shape[1])
    n_sat = wp.int32(0)
    for i in range(i0, i1):
        n = n_lo + wp.int64(i)
        while k + 1 < k_end and seg_n[k + 1] <= n:
            k = k + 1
        tau = wp_delay_register(n, seg_n[k], seg_regs[k, 0], seg_regs[k, 1], rate_shift)
        m, ph = wp_position(n, tau, r_num, r_den, frac_bits, n_phases)
        j0 = m - wp.int64(3) - x_base
        if j0 < wp.int64(0) or j0 + wp.int64(8) > n_x:
            index_error[0] = 1
        else:
            acc_i = wp.int64(0)
            acc_q = wp.int64(0)
            for t in range(8):
                h = wp.int64(taps[int(ph), t])
                acc_i = acc_i + h * wp.int64(x[s, int(j0) + t, 0])
                acc_q = acc_q + h * wp.int64(x[s, int(j0) + t, 1])
            yi, si = wp_requantize(acc_i, rq)
            yq, sq = wp_requantize(acc_q, rq)
            out[p, i, 0] = wp.int32(yi)
            out[p, i, 1] = wp.int32(yq)
            n_sat = n_sat + si + sq
    if n_sat > 0:
        wp.atomic_add(sat, p, n_sat)


assert N_TAPS == 8 and TAP_OFFSET == 3  # the kernel's window x[m-3 .. m+4] is written for these
