"""Stage d: complex multiply of the FIR output x by the coefficient c = a + ib.

p = x * c: Re = xI*a - xQ*b, Im = xI*b + xQ*a, exact (fir.out.frac + coeff.out.frac fractional bits),
then requantized to `product`.
"""
from __future__ import annotations

import warp as wp

from .config import Config
from .fixed import RequantParams, requantize, wp_requantize


# -- reference ------------------------------------------------------------------------------------
def cmul(x: tuple[int, int], c: tuple[int, int], cfg: Config) -> tuple[tuple[int, int], int]:
    (xi, xq), (a, b) = x, c
    frac_in = cfg.fir.out.format.frac + cfg.coeff.out.format.frac
    re, s_re = requantize(xi * a - xq * b, frac_in, cfg.product)
    im, s_im = requantize(xi * b + xq * a, frac_in, cfg.product)
    return (re, im), s_re + s_im


# -- kernel ------------------------------------------------------------------------------------------
@wp.kernel(enable_backward=False)
def cmul_kernel(
    x: wp.array3d(dtype=wp.int32),  # [path, i, iq] FIR output
    c: wp.array3d(dtype=wp.int32),  # [path, i, (a, b)]
    n_out: wp.int32,
    chunk: wp.int32,
    rq: RequantParams,
    out: wp.array3d(dtype=wp.int32),
    sat: wp.array(dtype=wp.int32),
):
    p, ch = wp.tid()
    i0 = ch * chunk
    i1 = wp.min(i0 + chunk, n_out)
    n_sat = wp.int32(0)
    for i in range(i0, i1):
        xi = wp.int64(x[p, i, 0])
        xq = wp.int64(x[p, i, 1])
        a = wp.int64(c[p, i, 0])
        b = wp.int64(c[p, i, 1])
        re, s_re = wp_requantize(xi * a - xq * b, rq)
        im, s_im = wp_requantize(xi * b + xq * a, rq)
        out[p, i, 0] = wp.int32(re)
        out[p, i, 1] = wp.int32(im)
        n_sat = n_sat + s_re + s_im
    if n_sat > 0:
        wp.atomic_add(sat, p, n_sat)
