"""Stage c: the complex coefficient c = a + ib, a = a0 + a1*t, b = b0 + b1*t.

Registers (a0, a1, b0, b1) load at epoch boundaries n = k * coeff_period_samples and hold until the
next load; t = n mod coeff_period_samples counts output samples since the epoch started.  a1 and b1
carry slope_shift more fractional bits than a0 and b0, so the exact value is
    A(n) = a0 * 2**slope_shift + a1 * t      (reg_frac + slope_shift fractional bits)
which is requantized to coeff.out.  An FPGA computes A with a running accumulator (A = a0 << shift
at t = 0, then A += a1 every sample); :func:`accumulator_epoch` is that form, equal bit for bit.
"""

from __future__ import annotations

import warp as wp

from .config import Config
from .fixed import requantize
from .requant import wp_requantize_pair


# -- reference ------------------------------------------------------------------------------------
def coeff_value(n: int, regs: tuple[int, int, int, int], cfg: Config) -> tuple[tuple[int, int], int]:
    """((a, b), saturated components) at output sample n for registers (a0, a1, b0, b1)."""
    a0, a1, b0, b1 = regs
    t = n % cfg.rates.coeff_period_samples
    shift = cfg.coeff.slope_shift
    point = cfg.requant_points.coeff
    a, sa = requantize((a0 << shift) + a1 * t, point.frac_in, point.requant)
    b, sb = requantize((b0 << shift) + b1 * t, point.frac_in, point.requant)
    return (a, b), sa + sb


def accumulator_epoch(regs: tuple[int, int, int, int], n_samples: int, cfg: Config) -> list[tuple[int, int]]:
    """The hardware form for one epoch: running accumulators instead of the product a1 * t."""
    a0, a1, b0, b1 = regs
    shift = cfg.coeff.slope_shift
    point = cfg.requant_points.coeff
    acc_a, acc_b = a0 << shift, b0 << shift
    out = []
    for _ in range(n_samples):
        out.append(
            (requantize(acc_a, point.frac_in, point.requant)[0], requantize(acc_b, point.frac_in, point.requant)[0])
        )
        acc_a += a1
        acc_b += b1
    return out


# -- kernel twin ---------------------------------------------------------------------------------
# The kernel uses the accumulator form: A = a0 * 2**slope_shift + a1 * t where an epoch (or a run of
# outputs) starts, then A += a1 per sample.
@wp.func
def wp_coeff_start(r0: wp.int64, r1: wp.int64, t: wp.int64, scale: wp.int64) -> wp.int64:
    """Accumulator at t samples into the epoch; scale = 2**slope_shift (a product, because << of
    negative values is undefined in C)."""
    return r0 * scale + r1 * t


# (a, b, saturations) from the two accumulators requantized to coeff.out (eight at a time:
# ifproc.datapath.fused_kernel.wp_product_lanes_run).
wp_coeff = wp_requantize_pair
