"""Stage e: the beam summer.

Beam (pol, tuning, beam) = sum of the products of its antenna subset, exact (product.frac
fractional bits), then requantized to `beam`.  Paths are stored grouped by beam, so the paths
of beam j are the contiguous range [beam_ptr[j], beam_ptr[j+1]).
"""
from __future__ import annotations

import warp as wp

from .config import Config
from .fixed import RequantParams, requantize, wp_requantize


# -- reference ------------------------------------------------------------------------------------
def beam_sum(products: list[tuple[int, int]], cfg: Config) -> tuple[tuple[int, int], int]:
    frac_in = cfg.product.format.frac
    re, s_re = requantize(sum(p[0] for p in products), frac_in, cfg.beam)
    im, s_im = requantize(sum(p[1] for p in products), frac_in, cfg.beam)
    return (re, im), s_re + s_im


# -- kernel ------------------------------------------------------------------------------------------
@wp.kernel(enable_backward=False)
def beam_kernel(
    prod: wp.array3d(dtype=wp.int32),  # [path, i, iq]
    beam_ptr: wp.array(dtype=wp.int32),
    n_out: wp.int32,
    chunk: wp.int32,
    chunk_offset: wp.int32,
    rq: RequantParams,
    out: wp.array3d(dtype=wp.int32),  # [beam, i, iq]
    sat: wp.array(dtype=wp.int32),
):
    j, ch = wp.tid()
    i0 = (ch + chunk_offset) * chunk
    i1 = wp.min(i0 + chunk, n_out)
    p0 = beam_ptr[j]
    p1 = beam_ptr[j + 1]
    n_sat = wp.int32(0)
    for i in range(i0, i1):
        acc_re = wp.int64(0)
        acc_im = wp.int64(0)
        for p in range(p0, p1):
            acc_re = acc_re + wp.int64(prod[p, i, 0])
            acc_im = acc_im + wp.int64(prod[p, i, 1])
        re, s_re = wp_requantize(acc_re, rq)
        im, s_im = wp_requantize(acc_im, rq)
        out[j, i, 0] = wp.int32(re)
        out[j, i, 1] = wp.int32(im)
        n_sat = n_sat + s_re + s_im
    if n_sat > 0:
        wp.atomic_add(sat, j, n_sat)
