"""The datapath tests' shared scenario tools, as the session fixture `chain`.

Random scenarios fed identically to the warp emulator and the pure-Python reference: tests take
`chain` as a parameter and call chain.random_samples, chain.random_loads, chain.apply_loads,
chain.run_blocks and chain.both; chain.cfg is the small configuration the streaming and device
tests share.  (Session scope: hypothesis @given tests may use it.)
"""

from __future__ import annotations

import itertools
import random
from types import SimpleNamespace

import numpy as np
import pytest

from ifproc import Config, Emulator, Rates, ReferenceEmulator, Topology

# ATA default widths on a small topology with short epochs: several loads inside each run.
SMALL_CFG = Config(
    topology=Topology(
        n_antennas=3, pols=("X", "Y"), n_tunings=2, beams_per_tuning=2, subsets=((0, 1, 2), (1, 2), (0,), (0, 2))
    ),
    rates=Rates(coeff_period_samples=517),
)


def random_samples(cfg: Config, n: int, rng: random.Random, full_scale: float = 0.3) -> np.ndarray:
    """int16 samples in the ADC range; a fraction `full_scale` of them at the extremes."""
    lo, hi = cfg.adc.min_int, cfg.adc.max_int
    gen = np.random.default_rng(rng.getrandbits(32))
    x = gen.integers(lo, hi + 1, size=(cfg.topology.n_streams, n, 2), dtype=np.int64)
    ext = gen.random(x.shape) < full_scale
    x[ext] = np.where(gen.random(x.shape) < 0.5, lo, hi)[ext]
    return x.astype(np.int16)


def _delay_segment(cfg: Config, rng: random.Random, seg_len: int, sign: int) -> tuple[int, int]:
    """(tau0, tau1) of a delay load close to an integer sample, its rate carrying it across the
    boundary in the direction `sign` while tau stays in [0, tau_max] for seg_len samples."""
    d = cfg.delay
    tau_max = d.tau0_format.max_int
    one = 1 << d.frac_bits
    whole = rng.randrange(0, max(1, tau_max // one + 1))
    tau0 = min(tau_max, max(0, whole * one + rng.randrange(-one // 8 - 1, one // 8 + 2)))
    room = min(tau0, tau_max - tau0)
    lim = min(d.tau1_format.max_int, (room << d.rate_shift) // seg_len)
    return tau0, rng.randrange(-lim, lim + 1) * sign


def _delay_loads(cfg: Config, n_lo: int, n_hi: int, rng: random.Random, n_loads: int) -> list[tuple[int, int, int]]:
    """One path's delay loads (n, tau0, tau1): the first at n_lo, alternating in direction."""
    span = max(1, n_hi - n_lo)
    starts = sorted({n_lo} | {rng.randrange(n_lo, n_lo + span) for _ in range(n_loads - 1)})
    out = []
    for i, n in enumerate(starts):
        seg_len = (starts[i + 1] if i + 1 < len(starts) else n_hi) - n + 1
        out.append((n, *_delay_segment(cfg, rng, seg_len, 1 if i % 2 else -1)))
    return out


SHARING = ("none", "stream", "diverge")  # random_loads' delay-load patterns


def random_loads(
    cfg: Config,
    n_lo: int,
    n_hi: int,
    rng: random.Random,
    n_delay_loads: int = 3,
    saturating: bool = False,
    sharing: str = "none",
):
    """Per path: delay loads that cross integer-sample boundaries and change direction, and
    coefficient loads on every epoch boundary in [n_lo, n_hi).  `sharing` (SHARING): "none", every
    path its own delay loads; "stream", the paths of one stream (the beams of a tuning) the same
    loads, as a host that steers the beams by their coefficients loads them; "diverge", as
    "stream", but about half the paths replace the shared loads from a random sample on with one
    of their own (a timeline that diverges in the middle of a block).  Returns (delay_loads,
    coeff_loads), lists of (path, n, *regs)."""
    if sharing not in SHARING:
        raise ValueError(f"sharing: {sharing!r} is not one of {SHARING}")
    topo = cfg.topology
    delays, coeffs = [], []
    by_stream: dict[int, list] = {}
    for p, (a, pol, t, _) in enumerate(topo.paths):
        s = topo.stream_index(a, pol, t)
        if sharing == "none" or s not in by_stream:
            by_stream[s] = _delay_loads(cfg, n_lo, n_hi, rng, n_delay_loads)
        own = by_stream[s]
        if sharing == "diverge" and n_hi - n_lo > 1 and rng.random() < 0.5:
            n_div = rng.randrange(n_lo + 1, n_hi)
            own = [ld for ld in own if ld[0] < n_div] + [(n_div, *_delay_segment(cfg, rng, n_hi - n_div + 1, 1))]
        delays.extend((p, *ld) for ld in own)
        period = cfg.rates.coeff_period_samples
        c0, c1 = cfg.coeff.c0_format, cfg.coeff.c1_format
        first = -(-n_lo // period) * period
        for n in range(first, n_hi, period):
            if saturating and rng.random() < 0.5:
                regs = [
                    rng.choice((c0.min_int, c0.max_int)),
                    rng.choice((c1.min_int, c1.max_int)),
                    rng.choice((c0.min_int, c0.max_int)),
                    rng.choice((c1.min_int, c1.max_int)),
                ]
            else:
                regs = [
                    rng.randint(c0.min_int, c0.max_int),
                    rng.randint(c1.min_int, c1.max_int) >> rng.randrange(0, 8),
                    rng.randint(c0.min_int, c0.max_int),
                    rng.randint(c1.min_int, c1.max_int) >> rng.randrange(0, 8),
                ]
            coeffs.append((p, n, *regs))
    return delays, coeffs


def apply_loads(emu, delays, coeffs) -> None:
    for p, n, tau0, tau1 in delays:
        emu.load_delay(p, n, tau0, tau1)
    for p, n, a0, a1, b0, b1 in coeffs:
        emu.load_coeff(p, n, a0, a1, b0, b1)


def run_blocks(emu, samples: np.ndarray, splits: list[int], taps: bool = True) -> dict[str, np.ndarray]:
    """Feed `samples` cut at `splits`; return the concatenated beams and taps as int arrays."""
    out: dict[str, list] = {"beams": [], "resampler": [], "fir": [], "coeff": [], "product": []}
    sat = None
    bounds = [0, *splits, samples.shape[1]]
    for a, b in itertools.pairwise(bounds):
        r = emu.process(samples[:, a:b, :], taps=taps)
        if isinstance(emu, Emulator):
            conv = lambda v: v.numpy()  # noqa: E731
        else:
            conv = lambda v: np.asarray(v, dtype=np.int64).reshape(len(v), -1, 2)  # noqa: E731
        out["beams"].append(conv(r.beams))
        for k in ("resampler", "fir", "coeff", "product") if taps else ():
            out[k].append(conv(r.taps[k]))
        if sat:
            sat = {k: np.add(sat[k], v) for k, v in r.saturation.items()}
        else:
            sat = {k: np.array(v) for k, v in r.saturation.items()}
    res = {k: np.concatenate(v, axis=1).astype(np.int64) for k, v in out.items() if v}
    res["saturation"] = sat
    return res


def both(cfg: Config, start_sample: int = 0, **options):
    """An Emulator (with `options`, e.g. n_threads) and a ReferenceEmulator on the same reset."""
    return Emulator(cfg, start_sample, **options), ReferenceEmulator(cfg, start_sample)


@pytest.fixture(scope="session")
def chain() -> SimpleNamespace:
    """The scenario helpers above and the shared configuration, as attributes."""
    return SimpleNamespace(
        random_samples=random_samples,
        random_loads=random_loads,
        apply_loads=apply_loads,
        run_blocks=run_blocks,
        both=both,
        cfg=SMALL_CFG,
    )
