"""The per-path chain written the way a user would in vectorized NumPy int64: the baseline for bench.py.

One signal path, stages b1-d of docs/fixed-point.md over a whole block of outputs at once, each
stage one array expression:

* b1: the active delay load of every output by ``searchsorted``, tau(n) by a shift, the position
  by the integer closed form (no Fraction): q, r from n*R_num, e = r*2**frac_bits - R_den*tau,
  U = floor((2*e*n_phases + S) / 2S), m = q + U // n_phases, phase = U mod n_phases;
* b2: the 8-sample windows x[m-3 .. m+4] gathered by fancy indexing, the table rows h[phase]
  likewise, the 8-tap sums as a batched integer matmul (n, 1, 8) @ (n, 8, 2);
* c: the active coefficient load by ``searchsorted``, A = a0*2**slope_shift + a1*t, t = n mod P;
* d: the complex multiply;

with every requantization done by :func:`requantize` (RND_CONV and SAT only, the default modes).
The bits equal the Emulator's taps (bench.py checks ``==``); the speed is what the warp kernels
are compared with.  Memory: a few (n_out, 8, 2) int64 temporaries, ~130 MB per million outputs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ifproc import Config, Overflow, Quantization, Requant
from ifproc.datapath.config import N_TAPS, TAP_OFFSET


def requantize(v: np.ndarray, frac_in: int, rq: Requant) -> tuple[np.ndarray, int]:
    """Round to nearest, ties to even, then saturate: (int64 codes, number of saturated elements)."""
    if rq.quantization != Quantization.RND_CONV or rq.overflow != Overflow.SAT:
        raise ValueError(f"numpy_chain implements RND_CONV/SAT only, not {rq.describe()}")
    s = frac_in - rq.format.frac
    if s <= 0:
        x = v * (1 << -s)
    else:
        q = v >> s  # arithmetic shift: floor
        r = v - (q << s)
        h = 1 << (s - 1)
        x = q + ((r > h) | ((r == h) & ((q & 1) == 1)))
    lo, hi = rq.format.min_int, rq.format.max_int
    n_sat = int(np.count_nonzero((x < lo) | (x > hi)))
    return np.clip(x, lo, hi), n_sat


def _active(loads: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Rows of the load active at each n: the last with n_eff <= n."""
    k = np.searchsorted(loads[:, 0], n, side="right") - 1
    if k[0] < 0:
        raise ValueError(f"no load is active at output sample {n[0]}")
    return loads[k]


def path_chain(
    cfg: Config,
    x: np.ndarray,
    x_base: int,
    n_lo: int,
    n_hi: int,
    delay_loads: Sequence[tuple[int, int, int]],
    coeff_loads: Sequence[tuple[int, int, int, int, int]],
) -> tuple[dict, dict]:
    """Outputs n_lo .. n_hi-1 of one path: ({'fir', 'coeff', 'product'}: (n, 2) int64, saturations).

    x: (n_in, 2) integer samples of the path's stream, x[j] being input sample x_base + j; it must
    cover every window, including the reset zeros before the first input sample (x_base < 0).
    delay_loads: (n_eff, tau0, tau1), coeff_loads: (n_eff, a0, a1, b0, b1), both sorted by n_eff,
    the first active at n_lo.
    """
    d, c = cfg.delay, cfg.coeff
    r_num, r_den = cfg.rates.ratio
    n_ph = cfg.fir.n_phases
    n = np.arange(n_lo, n_hi, dtype=np.int64)

    # b1: delay register and resampler position
    dl = _active(np.asarray(delay_loads, dtype=np.int64), n)
    tau = dl[:, 1] + ((dl[:, 2] * (n - dl[:, 0])) >> d.rate_shift)
    nr = n * r_num
    q = nr // r_den
    s = r_den << d.frac_bits
    e = ((nr - q * r_den) << d.frac_bits) - r_den * tau
    u = (2 * n_ph * e + s) // (2 * s)
    m = q + u // n_ph
    phase = u % n_ph

    # b2: FIR
    j = m - TAP_OFFSET - x_base
    if j.min() < 0 or j.max() + N_TAPS > len(x):
        raise ValueError("x does not cover the FIR windows of this block")
    windows = np.asarray(x, dtype=np.int64)[j[:, None] + np.arange(N_TAPS)]  # (n, 8, 2)
    rows = np.asarray(cfg.fir_table, dtype=np.int64)[phase]  # (n, 8)
    acc = (rows[:, None, :] @ windows)[:, 0]  # (n, 1, 8) @ (n, 8, 2): exact in int64
    points = cfg.requant_points
    fir, s_fir = requantize(acc, points.fir.frac_in, points.fir.requant)

    # c: coefficient
    cl = _active(np.asarray(coeff_loads, dtype=np.int64), n)
    t = n % cfg.rates.coeff_period_samples
    scale = 1 << c.slope_shift
    regs = np.stack([cl[:, 1] * scale + cl[:, 2] * t, cl[:, 3] * scale + cl[:, 4] * t], axis=-1)
    coeff, s_coeff = requantize(regs, points.coeff.frac_in, points.coeff.requant)

    # d: complex multiply
    yi, yq, a, b = fir[:, 0], fir[:, 1], coeff[:, 0], coeff[:, 1]
    prod = np.stack([yi * a - yq * b, yi * b + yq * a], axis=-1)
    product, s_prod = requantize(prod, points.product.frac_in, points.product.requant)
    return {"fir": fir, "coeff": coeff, "product": product}, {"fir": s_fir, "coeff": s_coeff, "product": s_prod}
