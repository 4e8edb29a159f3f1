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
from .fixed import RequantParams, requantize, wp_requantize


# -- reference ------------------------------------------------------------------------------------
def coeff_value(n: int, regs: tuple[int, int, int, int], cfg: Config) -> tuple[tuple[int, int], int]:
    """((a, b), saturated components) at output sample n for registers (a0, a1, b0, b1)."""
    a0, a1, b0, b1 = regs
    t = n % cfg.rates.coeff_period_samples
    shift = cfg.coeff.slope_shift
    frac_in = cfg.coeff.reg_frac + shift
    a, sa = requantize((a0 << shift) + a1 * t, frac_in, cfg.coeff.out)
    b, sb = requantize((b0 << shift) + b1 * t, frac_in, cfg.coeff.out)
    return (a, b), sa + sb


def accumulator_epoch(regs: tuple[int, int, int, int], n_samples: int, cfg: Config) -> list[tuple[int, int]]:
    """The hardware form for one epoch: running accumulators instead of the product a1 * t."""
    a0, a1, b0, b1 = regs
    shift = cfg.coeff.slope_shift
    frac_in = cfg.coeff.reg_frac + shift
    acc_a, acc_b = a0 << shift, b0 << shift
    out = []
    for _ in range(n_samples):
        out.append((requantize(acc_a, frac_in, cfg.coeff.out)[0], requantize(acc_b, frac_in, cfg.coeff.out)[0]))
        acc_a += a1
        acc_b += b1
    return out


# -- kernel ------------------------------------------------------------------------------------------
@wp.kernel(enable_backward=False)
def coeff_kernel(
    upd_ptr: wp.array(dtype=wp.int32),  # CSR over paths: register loads overlapping the block
    upd_n: wp.array(dtype=wp.int64),
    upd_regs: wp.array2d(dtype=wp.int64),  # [load, (a0, a1, b0, b1)]
    n_lo: wp.int64,
    n_out: wp.int32,
    chunk: wp.int32,
    period: wp.int64,
    slope_shift: wp.int64,
    rq: RequantParams,
    out: wp.array3d(dtype=wp.int32),  # [path, n - n_lo, (a, b)]
    sat: wp.array(dtype=wp.int32),
):
    p, c = wp.tid()
    i0 = c * chunk
    i1 = wp.min(i0 + chunk, n_out)
    k = upd_ptr[p]
    k_end = upd_ptr[p + 1]
    n_sat = wp.int32(0)
    scale = wp.int64(1) << slope_shift  # a0 * 2**shift as a product: << of negatives is undefined in C
    for i in range(i0, i1):
        n = n_lo + wp.int64(i)
        while k + 1 < k_end and upd_n[k + 1] <= n:
            k = k + 1
        t = n - (n / period) * period  # n >= 0
        a, sa = wp_requantize(upd_regs[k, 0] * scale + upd_regs[k, 1] * t, rq)
        b, sb = wp_requantize(upd_regs[k, 2] * scale + upd_regs[k, 3] * t, rq)
        out[p, i, 0] = wp.int32(a)
        out[p, i, 1] = wp.int32(b)
        n_sat = n_sat + sa + sb
    if n_sat > 0:
        wp.atomic_add(sat, p, n_sat)
