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

import ifproc.emulator as emulator_mod
from ifproc import (CoeffConfig, Config, ConfigError, DelayConfig, Emulator, FirConfig, Format, Overflow,
                    Quantization, Rates, Requant, Topology)
from ifproc.fir import swar_ok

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


@st.composite
def clamping_configs(draw):
    """Configurations whose every requantization point clamps (SAT, SAT_SYM) without growing the
    fraction: the kernel runs stage 2 in SIMD lanes (Emulator.fast_paths["lanes"])."""
    n_ant = draw(st.integers(1, 3))
    subsets = None
    if draw(st.booleans()):
        subsets = tuple(tuple(sorted(draw(st.sets(st.integers(0, n_ant - 1), min_size=1, max_size=n_ant))))
                        for _ in range(2))
    topo = Topology(n_antennas=n_ant, pols=("X",), n_tunings=1, beams_per_tuning=2, subsets=subsets)
    fs_in, fs_out = draw(st.sampled_from([(155, 103), (155, 103), (2, 1), (7, 3)]))
    rates = Rates(fs_in_hz=fs_in * 1_000_000, fs_out_hz=fs_out * 1_000_000,
                  coeff_period_samples=draw(st.integers(1, 150)))
    adc_bits = draw(st.integers(2, 16))
    adc = Format(True, adc_bits, draw(st.integers(0, adc_bits - 1)))
    tap_bits = draw(st.integers(4, 20))
    clamp = st.sampled_from([Overflow.SAT, Overflow.SAT_SYM])

    def rq(frac_in, max_bits=24):
        bits = draw(st.integers(2, max_bits))
        return Requant(Format(True, bits, draw(st.integers(0, frac_in))), draw(modes_q), draw(clamp))

    fir = FirConfig(n_phases=draw(st.sampled_from([1, 8, 32])), tap_bits=tap_bits, tap_frac=tap_bits - 2,
                    out=rq(adc.frac + tap_bits - 2))
    reg_frac, shift = draw(st.integers(0, 18)), draw(st.integers(0, 16))
    coeff = CoeffConfig(reg_bits=draw(st.integers(4, 20)), reg_frac=reg_frac, slope_bits=draw(st.integers(4, 20)),
                        slope_shift=shift, out=rq(reg_frac + shift))
    product = rq(fir.out.format.frac + coeff.out.format.frac)
    try:
        return Config(rates=rates, topology=topo, adc=adc, fir=fir, coeff=coeff, product=product,
                      beam=rq(product.format.frac, max_bits=28))
    except ConfigError:
        assume(False)


@given(cfg=clamping_configs(), seed=st.integers(0, 2**32 - 1), n_in=st.integers(0, 600),
       chunk=st.sampled_from([4096, 1, 8, 13, 64]), taps=st.booleans())
def test_simd_lanes_equal_reference(cfg, seed, n_in, chunk, taps):
    """The lane-wise stage 2, its scalar fall-back around epochs and run ends, with and without taps."""
    rng = random.Random(seed)
    saved = emulator_mod.CHUNK_SAMPLES
    emulator_mod.CHUNK_SAMPLES = chunk
    try:
        emu, ref = both(cfg, 0)
    finally:
        emulator_mod.CHUNK_SAMPLES = saved
    assert emu.fast_paths["lanes"]
    n_hi = emu.outputs_ready(n_in)
    delays, coeffs = random_loads(cfg, 0, n_hi, rng, saturating=rng.random() < 0.5)
    for e in (emu, ref):
        apply_loads(e, delays, coeffs)
    x = random_samples(cfg, n_in, rng)
    got = run_blocks(emu, x, sorted(rng.sample(range(n_in + 1), k=min(2, n_in + 1))), taps=taps)
    want = run_blocks(ref, x, [], taps=taps)
    for k in ("fir", "coeff", "product", "beams") if taps else ("beams",):
        assert np.array_equal(got[k], want[k]), k
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k]), k


def test_default_config_takes_both_shortcuts_and_wrap_takes_neither_lane():
    assert Emulator(Config(topology=Topology(n_antennas=1, pols=("X",), n_tunings=1,
                                             beams_per_tuning=1))).fast_paths == {"swar": True, "lanes": True}
    wrap = Config(topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
                  beam=Requant(Format(True, 16, 8), Quantization.RND_CONV, Overflow.WRAP))
    assert Emulator(wrap).fast_paths["lanes"] is False


def _one_row_config(row):
    return Config(topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
                  adc=Format(True, 16, 15),
                  fir=FirConfig(n_phases=1, tap_bits=17, tap_frac=15, taps=(tuple(row),),
                                out=Requant(Format(True, 32, 30), Quantization.RND_CONV, Overflow.SAT)))


def test_swar_bound_is_exact_at_the_edge():
    """sum |h| * 2**(adc.bits - 1) = 2**31 - 2**15 still packs I and Q in one word; 2**31 does not.
    Full-scale inputs reach sums of -(2**31) + 2**16 on the packed side: both equal the reference."""
    fits = _one_row_config((2**15 - 1, -(2**15), 0, 0, 0, 0, 0, 0))
    over = _one_row_config((2**15, -(2**15), 0, 0, 0, 0, 0, 0))
    assert swar_ok(fits) and not swar_ok(over)
    for cfg in (fits, over):
        rng = random.Random(5)
        emu, ref = both(cfg, 0)
        assert emu.fast_paths["swar"] == swar_ok(cfg)
        x = random_samples(cfg, 3000, rng, full_scale=1.0)
        got, want = run_blocks(emu, x, [1234]), run_blocks(ref, x, [])
        for k in ("fir", "beams"):
            assert np.array_equal(got[k], want[k]), k
        assert np.abs(got["fir"]).max() > 2**29  # the sums came near the edge (FIR output has 15 frac bits less)
