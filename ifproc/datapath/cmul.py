"""Stage d: complex multiply of the FIR output x by the coefficient c = a + ib.

p = x * c: Re = xI*a - xQ*b, Im = xI*b + xQ*a, exact (fir.out.frac + coeff.out.frac fractional bits),
then requantized to `product`.
"""

from __future__ import annotations

import warp as wp

from .config import Config
from .fixed import requantize
from .requant import RequantParams, wp_requantize_pair


# -- reference ------------------------------------------------------------------------------------
def cmul(x: tuple[int, int], c: tuple[int, int], cfg: Config) -> tuple[tuple[int, int], int]:
    (xi, xq), (a, b) = x, c
    point = cfg.requant_points.product
    re, s_re = requantize(xi * a - xq * b, point.frac_in, point.requant)
    im, s_im = requantize(xi * b + xq * a, point.frac_in, point.requant)
    return (re, im), s_re + s_im


# -- kernel twins ---------------------------------------------------------------------------------
@wp.func
def wp_cmul(xi: wp.int64, xq: wp.int64, a: wp.int64, b: wp.int64, rq: RequantParams):
    """(Re, Im, saturations) of x * c (eight at a time: ifproc.datapath.fused_kernel.wp_product_lanes_run)."""
    return wp_requantize_pair(xi * a - xq * b, xi * b + xq * a, rq)
