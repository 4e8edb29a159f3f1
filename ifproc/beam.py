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
    acc: wp.array3d(dtype=wp.int64),  # [beam, i, iq] scratch for the exact sums
    out: wp.array3d(dtype=wp.int32),  # [beam, i, iq]
    sat: wp.array(dtype=wp.int32),
):
    j, ch = wp.tid()
    i0 = (ch + chunk_offset) * chunk
    i1 = wp.min(i0 + chunk, n_out)
    p0 = beam_ptr[j]
    p1 = beam_ptr[j + 1]
    # Path-major over a run of outputs: each path's products are read sequentially, not one
    # scattered cache line per path and output (what makes 350-antenna beams slow).
    for i in range(i0, i1):
        acc[j, i, 0] = wp.int64(prod[p0, i, 0])
        acc[j, i, 1] = wp.int64(prod[p0, i, 1])
    for p in range(p0 + 1, p1):
        for i in range(i0, i1):
            acc[j, i, 0] = acc[j, i, 0] + wp.int64(prod[p, i, 0])
            acc[j, i, 1] = acc[j, i, 1] + wp.int64(prod[p, i, 1])
    n_sat = wp.int32(0)
    for i in range(i0, i1):
        re, s_re = wp_requantize(acc[j, i, 0], rq)
        im, s_im = wp_requantize(acc[j, i, 1], rq)
        out[j, i, 0] = wp.int32(re)
        out[j, i, 1] = wp.int32(im)
        n_sat = n_sat + s_re + s_im
    if n_sat > 0:
        wp.atomic_add(sat, j, n_sat)
