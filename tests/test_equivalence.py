"""CI equivalence suite: warp kernels == pure-Python reference, bit for bit (== on integers).

Randomized over configurations (widths, rounding and overflow modes, phases, rates, topology),
inputs (including full scale), delay loads that cross integer-sample boundaries and change
direction, coefficient epochs inside blocks and saturating coefficients; the warp side is fed in
random block sizes and the reference in one block, so this also proves block-size invariance.
"""
from __future__ import annotations

import random

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from ifproc import (CoeffConfig, Config, ConfigError, DelayConfig, FirConfig, Format, Overflow, Quantization,
                    Rates, Requant, Topology)

from helpers import apply_loads, both, random_loads, random_samples, run_blocks

modes_q = st.sampled_from(list(Quantization))
modes_o = st.sampled_from(list(Overflow))


@st.composite
def requants(draw, max_bits=24):
    bits = draw(st.integers(2, max_bits))
    return Requant(Format(True, bits, draw(st.integers(0, 24))), draw(modes_q), draw(modes_o))


@st.composite
def configs(draw):
    n_ant = draw(st.integers(1, 3))
    n_tun = draw(st.integers(1, 2))
    bpt = draw(st.integers(1, 2))
    subsets = None
    if draw(st.booleans()):
        subsets = tuple(tuple(sorted(draw(st.sets(st.integers(0, n_ant - 1), min_size=1, max_size=n_ant))))
                        for _ in range(n_tun * bpt))
    topo = Topology(n_antennas=n_ant, pols=draw(st.sampled_from([("X",), ("X", "Y")])), n_tunings=n_tun,
                    beams_per_tuning=bpt, subsets=subsets)
    fs_in, fs_out = draw(st.sampled_from([(155, 103), (155, 103), (2, 1), (5, 4), (1, 1), (7, 3)]))
    rates = Rates(fs_in_hz=fs_in * 1_000_000, fs_out_hz=fs_out * 1_000_000,
                  coeff_period_samples=draw(st.integers(1, 150)))
    adc_bits = draw(st.integers(2, 16))
    adc = Format(True, adc_bits, draw(st.integers(0, adc_bits - 1)))
    tap_bits = draw(st.integers(4, 20))
    fir = FirConfig(n_phases=draw(st.sampled_from([1, 2, 3, 8, 32, 64])), tap_bits=tap_bits,
                    tap_frac=tap_bits - 2, out=draw(requants()))
    coeff = CoeffConfig(reg_bits=draw(st.integers(4, 20)), reg_frac=draw(st.integers(0, 18)),
                        slope_bits=draw(st.integers(4, 20)), slope_shift=draw(st.integers(0, 16)),
                        out=draw(requants()))
    delay = DelayConfig(int_bits=draw(st.integers(1, 11)), frac_bits=draw(st.integers(0, 16)),
                        rate_bits=draw(st.integers(4, 18)), rate_shift=draw(st.integers(0, 24)))
    try:
        return Config(rates=rates, topology=topo, adc=adc, delay=delay, fir=fir, coeff=coeff,
                      product=draw(requants()), beam=draw(requants(max_bits=28)))
    except ConfigError:
        assume(False)


@given(cfg=configs(), seed=st.integers(0, 2**32 - 1), start=st.sampled_from([0, 1, 12345, 2**41 + 7]),
       n_in=st.integers(0, 400), saturating=st.booleans())
def test_warp_equals_reference(cfg, seed, start, n_in, saturating):
    rng = random.Random(seed)
    emu, ref = both(cfg, start)
    n_hi = emu.outputs_ready(emu.next_input_sample + n_in)
    delays, coeffs = random_loads(cfg, start, n_hi, rng, saturating=saturating)
    for e in (emu, ref):
        apply_loads(e, delays, coeffs)
    x = random_samples(cfg, n_in, rng)
    splits = sorted(rng.sample(range(n_in + 1), k=min(3, n_in + 1)))
    got = run_blocks(emu, x, splits)
    want = run_blocks(ref, x, [])
    assert got["beams"].shape[1] == n_hi - start
    for k in ("fir", "coeff", "product", "beams"):
        assert np.array_equal(got[k], want[k]), k
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k]), k
