"""Stage e: the beam summer.

Beam (pol, tuning, beam) = sum of the products of its antenna subset, exact (product.frac
fractional bits), then requantized to `beam`.  Paths are stored grouped by beam
(``Topology.paths``); the fused kernel sums them in the order of its FIR plan, exactly, so the
order does not matter.
"""

from __future__ import annotations

from .config import Config
from .fixed import requantize
from .requant import wp_requantize8_pair, wp_requantize_pair


# -- reference ------------------------------------------------------------------------------------
def beam_sum(products: list[tuple[int, int]], cfg: Config) -> tuple[tuple[int, int], int]:
    point = cfg.requant_points.beam
    re, s_re = requantize(sum(p[0] for p in products), point.frac_in, point.requant)
    im, s_im = requantize(sum(p[1] for p in products), point.frac_in, point.requant)
    return (re, im), s_re + s_im


# -- kernel twin -------------------------------------------------------------------------------------
# The sums themselves are accumulated by the fused kernel (ifproc.datapath.fused_kernel), path by path over a run of
# outputs, in int64 (Config validation bounds them).
# (re, im, saturations) of a beam from its exact sums requantized to `beam`, one output or eight.
wp_beam = wp_requantize_pair
wp_beam8 = wp_requantize8_pair
