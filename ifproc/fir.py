"""Stage b2: the 8-tap polyphase FIR that delays and decimates each path, 155 -> 103 MS/s.

y[n] = sum_{k=0..7} h[phase(n)][k] * x[m(n) - 3 + k]  (I and Q alike, real taps), accumulated in
full precision (adc.frac + fir.tap_frac fractional bits), then requantized to fir.out.
m(n) and phase(n) come from :mod:`ifproc.resampler`.
"""
from __future__ import annotations

import warp as wp

from .config import N_TAPS, TAP_OFFSET, Config
from .fixed import RequantParams, requantize, wp_requantize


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


# -- kernel twin ---------------------------------------------------------------------------------
@wp.func
def wp_fir(x: wp.array3d(dtype=wp.int32), s: int, j0: int, taps: wp.array2d(dtype=wp.int32), ph: int,
           rq: RequantParams):
    """FIR output for the window x[s, j0 .. j0+7] (j0 = m - 3 - base) and row ph: (I, Q, saturations)."""
    acc_i = wp.int64(0)
    acc_q = wp.int64(0)
    for t in range(8):
        h = wp.int64(taps[ph, t])
        acc_i = acc_i + h * wp.int64(x[s, j0 + t, 0])
        acc_q = acc_q + h * wp.int64(x[s, j0 + t, 1])
    yi, si = wp_requantize(acc_i, rq)
    yq, sq = wp_requantize(acc_q, rq)
    return yi, yq, si + sq


assert N_TAPS == 8 and TAP_OFFSET == 3  # wp_fir's window x[m-3 .. m+4] is written for these
