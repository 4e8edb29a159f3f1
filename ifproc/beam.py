"""Stage e: the beam summer.

Beam (pol, tuning, beam) = sum of the products of its antenna subset, exact (product.frac
fractional bits), then requantized to `beam`.  Paths are stored grouped by beam, so the paths
of beam j are the contiguous range [beam_ptr[j], beam_ptr[j+1]).
"""
from __future__ import annotations

import warp as wp

from .config import Config
from .fixed import RequantParams, requantize, vec8l, wp_requantize, wp_requantize8


# -- reference ------------------------------------------------------------------------------------
def beam_sum(products: list[tuple[int, int]], cfg: Config) -> tuple[tuple[int, int], int]:
    frac_in = cfg.product.format.frac
    re, s_re = requantize(sum(p[0] for p in products), frac_in, cfg.beam)
    im, s_im = requantize(sum(p[1] for p in products), frac_in, cfg.beam)
    return (re, im), s_re + s_im


# -- kernel twin -------------------------------------------------------------------------------------
# The sums themselves are accumulated by the fused kernel (ifproc.path), path by path over a run of
# outputs, in int64 (Config validation bounds them).
@wp.func
def wp_beam(s_re: wp.int64, s_im: wp.int64, rq: RequantParams):
    """(re, im, saturations) of a beam from its exact sums."""
    re, s_r = wp_requantize(s_re, rq)
    im, s_i = wp_requantize(s_im, rq)
    return re, im, s_r + s_i


@wp.func
def wp_beam8(s_re: vec8l, s_im: vec8l, q: RequantParams):
    re, s_r = wp_requantize8(s_re, q)
    im, s_i = wp_requantize8(s_im, q)
    return re, im, s_r + s_i
