"""CI equivalence suite: warp kernels == pure-Python reference, bit for bit (== on integers).

Randomized over configurations (widths, rounding and overflow modes, phases, rates, topology),
inputs (including full scale), delay loads that cross integer-sample boundaries and change
direction, coefficient epochs inside blocks and saturating coefficients; the warp side is fed in
random block sizes and the reference in one block, so this also proves block-size invariance.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import ifproc.datapath.emulator as emulator_mod
import ifproc.datapath.fused_kernel as fused_kernel_mod
from ifproc import (
    CoeffConfig,
    Config,
    ConfigError,
    DelayConfig,
    Emulator,
    FirConfig,
    Format,
    Overflow,
    Quantization,
    Rates,
    Requant,
    Topology,
)
from ifproc.datapath.fir import fir_lanes_ok, swar_ok

modes_q = st.sampled_from(list(Quantization))
modes_o = st.sampled_from(list(Overflow))
# delay loads per path, shared by the paths of a stream, or shared then diverging mid-block (chain.random_loads)
sharings = st.sampled_from(["none", "stream", "diverge"])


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
        subsets = tuple(
            tuple(sorted(draw(st.sets(st.integers(0, n_ant - 1), min_size=1, max_size=n_ant))))
            for _ in range(n_tun * bpt)
        )
    topo = Topology(
        n_antennas=n_ant,
        pols=draw(st.sampled_from([("X",), ("X", "Y")])),
        n_tunings=n_tun,
        beams_per_tuning=bpt,
        subsets=subsets,
    )
    fs_in, fs_out = draw(st.sampled_from([(155, 103), (155, 103), (2, 1), (5, 4), (1, 1), (7, 3)]))
    rates = Rates(
        fs_in_hz=fs_in * 1_000_000, fs_out_hz=fs_out * 1_000_000, coeff_period_samples=draw(st.integers(1, 150))
    )
    adc_bits = draw(st.integers(2, 16))
    adc = Format(True, adc_bits, draw(st.integers(0, adc_bits - 1)))
    tap_bits = draw(st.integers(4, 20))
    fir = FirConfig(
        n_phases=draw(st.sampled_from([1, 2, 3, 8, 32, 64])),
        tap_bits=tap_bits,
        tap_frac=tap_bits - 2,
        out=draw(requants()),
    )
    coeff = CoeffConfig(
        reg_bits=draw(st.integers(4, 20)),
        reg_frac=draw(st.integers(0, 18)),
        slope_bits=draw(st.integers(4, 20)),
        slope_shift=draw(st.integers(0, 16)),
        out=draw(requants()),
    )
    delay = DelayConfig(
        int_bits=draw(st.integers(1, 11)),
        frac_bits=draw(st.integers(0, 16)),
        rate_bits=draw(st.integers(4, 18)),
        rate_shift=draw(st.integers(0, 24)),
    )
    try:
        return Config(
            rates=rates,
            topology=topo,
            adc=adc,
            delay=delay,
            fir=fir,
            coeff=coeff,
            product=draw(requants()),
            beam=draw(requants(max_bits=28)),
        )
    except ConfigError:
        assume(False)


@given(
    cfg=configs(),
    seed=st.integers(0, 2**32 - 1),
    start=st.sampled_from([0, 1, 12345, 2**41 + 7]),
    n_in=st.integers(0, 400),
    saturating=st.booleans(),
    taps=st.booleans(),
    sharing=sharings,
    n_threads=st.integers(1, 3),
    share_fir=st.booleans(),
)
def test_warp_equals_reference(chain, cfg, seed, start, n_in, saturating, taps, sharing, n_threads, share_fir):
    assume(sharing == "none" or cfg.topology.beams_per_tuning > 1)  # else no two paths read one stream
    rng = random.Random(seed)
    emu, ref = chain.both(cfg, start, n_threads=n_threads, share_fir=share_fir)
    n_hi = emu.outputs_ready(emu.next_input_sample + n_in)
    delays, coeffs = chain.random_loads(cfg, start, n_hi, rng, saturating=saturating, sharing=sharing)
    for e in (emu, ref):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, n_in, rng)
    splits = sorted(rng.sample(range(n_in + 1), k=min(3, n_in + 1)))
    got = chain.run_blocks(emu, x, splits, taps=taps)  # taps or not: different kernel variants
    want = chain.run_blocks(ref, x, [], taps=taps)
    assert got["beams"].shape[1] == n_hi - start
    for k in ("resampler", "fir", "coeff", "product", "beams") if taps else ("beams",):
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
        subsets = tuple(
            tuple(sorted(draw(st.sets(st.integers(0, n_ant - 1), min_size=1, max_size=n_ant)))) for _ in range(2)
        )
    topo = Topology(n_antennas=n_ant, pols=("X",), n_tunings=1, beams_per_tuning=2, subsets=subsets)
    fs_in, fs_out = draw(st.sampled_from([(155, 103), (155, 103), (2, 1), (7, 3)]))
    rates = Rates(
        fs_in_hz=fs_in * 1_000_000, fs_out_hz=fs_out * 1_000_000, coeff_period_samples=draw(st.integers(1, 150))
    )
    adc_bits = draw(st.integers(2, 16))
    adc = Format(True, adc_bits, draw(st.integers(0, adc_bits - 1)))
    tap_bits = draw(st.integers(4, 20))
    clamp = st.sampled_from([Overflow.SAT, Overflow.SAT_SYM])

    def rq(frac_in, max_bits=24):
        bits = draw(st.integers(2, max_bits))
        return Requant(Format(True, bits, draw(st.integers(0, frac_in))), draw(modes_q), draw(clamp))

    fir = FirConfig(
        n_phases=draw(st.sampled_from([1, 8, 32])),
        tap_bits=tap_bits,
        tap_frac=tap_bits - 2,
        out=rq(adc.frac + tap_bits - 2),
    )
    reg_frac, shift = draw(st.integers(0, 18)), draw(st.integers(0, 16))
    coeff = CoeffConfig(
        reg_bits=draw(st.integers(4, 20)),
        reg_frac=reg_frac,
        slope_bits=draw(st.integers(4, 20)),
        slope_shift=shift,
        out=rq(reg_frac + shift),
    )
    product = rq(fir.out.format.frac + coeff.out.format.frac)
    try:
        return Config(
            rates=rates,
            topology=topo,
            adc=adc,
            fir=fir,
            coeff=coeff,
            product=product,
            beam=rq(product.format.frac, max_bits=28),
        )
    except ConfigError:
        assume(False)


@given(
    cfg=clamping_configs(),
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(0, 600),
    chunk=st.sampled_from([4096, 1, 8, 13, 64]),
    taps=st.booleans(),
    sharing=sharings,
)
def test_simd_lanes_equal_reference(chain, cfg, seed, n_in, chunk, taps, sharing):
    """The requantizations in lanes and pass 3 in int64 lanes (fused_kernel.wp_product_lanes_run),
    with their scalar fall-back around epochs and run ends (runs of every length: chunks of 1, 8,
    13, 64 and 4096 outputs, epochs of 1 to 150, random block splits), with and without taps, into
    beams of one path and into beam sums: == the reference, and == pass 3's scalar form (the GPU's)."""
    rng = random.Random(seed)
    saved = emulator_mod.CHUNK_SAMPLES
    emulator_mod.CHUNK_SAMPLES = chunk
    try:
        emu, ref = chain.both(cfg, 0)
        scalar = Emulator(cfg)
    finally:
        emulator_mod.CHUNK_SAMPLES = saved
    for prm in scalar._part_params:  # pass 3 one output at a time on this CPU
        prm.product_lanes = 0
    assert emu.fast_paths["lanes"] and emu.fast_paths["product_lanes"]
    n_hi = emu.outputs_ready(n_in)
    delays, coeffs = chain.random_loads(cfg, 0, n_hi, rng, saturating=rng.random() < 0.5, sharing=sharing)
    for e in (emu, scalar, ref):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, n_in, rng)
    splits = sorted(rng.sample(range(n_in + 1), k=min(2, n_in + 1)))
    got = chain.run_blocks(emu, x, splits, taps=taps)
    form = chain.run_blocks(scalar, x, splits, taps=taps)
    want = chain.run_blocks(ref, x, [], taps=taps)
    for k in ("resampler", "fir", "coeff", "product", "beams") if taps else ("beams",):
        assert np.array_equal(got[k], want[k]), k
        assert np.array_equal(form[k], want[k]), k
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k]), k
        assert np.array_equal(form["saturation"][k], want["saturation"][k]), k


def test_product_lanes_are_exact_at_the_widest_products(chain):
    """The widest formats validation lets through (FIR output s32, coefficient s31: products up to
    2**62), full-scale FIR outputs, coefficients saturating at both ends: pass 3 in lanes multiplies
    32 x 32 -> 64 bits exactly and equals the reference (beams, taps, saturation counts)."""
    cfg = _one_row_config((-(2**15 - 1), -(2**15), 0, 0, 0, 0, 0, 0)).replace(
        coeff=CoeffConfig(
            reg_bits=32,
            reg_frac=30,
            slope_bits=32,
            slope_shift=0,
            out=Requant(Format(True, 31, 29), Quantization.RND_CONV, Overflow.SAT_SYM),
        ),
        product=Requant(Format(True, 32, 28), Quantization.RND_INF, Overflow.SAT),
        beam=Requant(Format(True, 32, 20), Quantization.TRN_ZERO, Overflow.SAT),
        rates=Rates(coeff_period_samples=203),
    )
    rng = random.Random(11)
    emu, ref = chain.both(cfg, 0)
    assert emu.fast_paths["product_lanes"]
    for e in (emu, ref):  # a0 swings over the whole range inside the epochs; b0 at the ends
        for k, (a0, b0) in enumerate([(-(2**31), 2**31 - 1), (2**31 - 1, -(2**31)), (-(2**31), -(2**31))]):
            e.load_coeff(0, 203 * k, a0, 2**24 + 12345, b0, -(2**23))
    x = chain.random_samples(cfg, 1000, rng, full_scale=1.0)
    got, want = chain.run_blocks(emu, x, [333]), chain.run_blocks(ref, x, [])
    for k in ("resampler", "fir", "coeff", "product", "beams"):
        assert np.array_equal(got[k], want[k]), k
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k]), k
    y, c = want["fir"][0].astype(object), want["coeff"][0].astype(object)
    re = y[:, 0] * c[:, 0] - y[:, 1] * c[:, 1]
    assert max(abs(v) for v in re) > 2**61  # products near the 2**62 that validation allows


@given(
    cfg=configs(),
    seed=st.integers(0, 2**32 - 1),
    n_in=st.integers(0, 200),
    n_threads=st.integers(1, 2),
    full_scale=st.booleans(),
)
def test_fir_lanes_equal_scalar_form_and_reference(chain, cfg, seed, n_in, n_threads, full_scale):
    """Pass 1 on the CPU (positions stepped without a branch, fir.wp_fir_lanes_run's sums and FIR
    requantization in int32 lanes, eight outputs at a time and the rest padded) == the scalar
    packed form (the GPU's) == the reference, with and without taps (the taps take the scalar
    stepping), on runs of every length (random block splits), with full-scale inputs too."""
    assume(fir_lanes_ok(cfg))
    rng = random.Random(seed)
    emu, ref = chain.both(cfg, 0, n_threads=n_threads)
    plain = Emulator(cfg, n_threads=n_threads)
    scalar = Emulator(cfg, n_threads=n_threads)
    for prm in scalar._part_params:  # the scalar packed form on this CPU
        prm.fir_lanes = 0
    assert emu.fast_paths["fir_lanes"] and emu.fast_paths["swar"]
    n_hi = emu.outputs_ready(emu.next_input_sample + n_in)
    delays, coeffs = chain.random_loads(cfg, 0, n_hi, rng)
    for e in (emu, plain, scalar, ref):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, n_in, rng, full_scale=1.0 if full_scale else 0.5)
    splits = sorted(rng.sample(range(n_in + 1), k=min(3, n_in + 1)))
    got = chain.run_blocks(emu, x, splits, taps=True)
    untapped = chain.run_blocks(plain, x, splits, taps=False)
    form = chain.run_blocks(scalar, x, splits, taps=True)
    want = chain.run_blocks(ref, x, [], taps=True)
    for k in ("fir", "beams"):
        assert np.array_equal(got[k], want[k]), k
        assert np.array_equal(form[k], want[k]), k
    assert np.array_equal(untapped["beams"], want["beams"])
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k]), k
        assert np.array_equal(untapped["saturation"][k], want["saturation"][k]), k


@settings(deadline=None)
@given(
    cfg=configs(),
    seed=st.integers(0, 2**32 - 1),
    start=st.sampled_from([0, 12345, 2**41 + 7]),
    n_in=st.integers(1000, 12000),
    n_delay_loads=st.integers(1, 8),
    chunk=st.sampled_from([4096, 97, 128, 1000]),
    n_threads=st.integers(1, 2),
)
def test_position_lanes_equal_scalar_stepping(chain, cfg, seed, start, n_in, n_delay_loads, chunk, n_threads):
    """The positions in eight lanes of L outputs (resampler.wp_positions_run: each lane from its
    closed form, the rest one at a time; runs long enough for lanes of 16 outputs and more, delay
    segments of every length, runs of 97 to 4096 outputs, far sample indices, launch parts that
    append overlapping columns) == the scalar stepping of the kernel on one thread (the GPU's form,
    which the other tests prove equal to the reference): beams and saturation counts."""
    assume(fir_lanes_ok(cfg))
    rng = random.Random(seed)
    saved = emulator_mod.CHUNK_SAMPLES
    emulator_mod.CHUNK_SAMPLES = chunk
    try:
        emu = Emulator(cfg, start, n_threads=n_threads)
        scalar = Emulator(cfg, start, n_threads=1)  # one launch part: no column ranges to split
    finally:
        emulator_mod.CHUNK_SAMPLES = saved
    for prm in scalar._part_params:
        prm.fir_lanes = 0
    n_hi = emu.outputs_ready(emu.next_input_sample + n_in)
    delays, coeffs = chain.random_loads(cfg, start, n_hi, rng, n_delay_loads=n_delay_loads)
    for e in (emu, scalar):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, n_in, rng)
    splits = sorted(rng.sample(range(n_in + 1), k=2))
    got, want = chain.run_blocks(emu, x, splits, taps=False), chain.run_blocks(scalar, x, splits, taps=False)
    assert np.array_equal(got["beams"], want["beams"])
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k]), k


def test_default_config_takes_both_shortcuts_and_wrap_takes_neither_lane():
    assert Emulator(
        Config(topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1))
    ).fast_paths == {"swar": True, "fir_lanes": True, "lanes": True, "product_lanes": True, "share_fir": True}
    wrap = Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
        beam=Requant(Format(True, 16, 8), Quantization.RND_CONV, Overflow.WRAP),
    )
    assert Emulator(wrap).fast_paths["lanes"] is Emulator(wrap).fast_paths["product_lanes"] is False


WIDE_FIR_OUT = Requant(Format(True, 32, 30), Quantization.RND_CONV, Overflow.SAT)  # shift 0 from frac 30


def _one_row_config(row, out=WIDE_FIR_OUT):
    return Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
        adc=Format(True, 16, 15),
        fir=FirConfig(
            n_phases=1,
            tap_bits=17,
            tap_frac=15,
            taps=(tuple(row),),
            out=out,
        ),
    )


@pytest.mark.parametrize("mode", [Quantization.TRN, Quantization.TRN_ZERO])
def test_fir_lanes_refuse_a_shift_of_32(chain, mode):
    """A FIR shift of 32 (ADC s8.7, taps of 25 fraction bits, output s18.0) takes the scalar form:
    an int32 shift by 32 is undefined and TRN_ZERO's bias 2**32 - 1 does not fit an int32 (forced,
    the lanes round negative sums to -1).  Equal to the reference with taps and without."""
    cfg = Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
        adc=Format(True, 8, 7),
        fir=FirConfig(tap_bits=18, tap_frac=25, out=Requant(Format(True, 18, 0), mode, Overflow.SAT)),
    )
    assert swar_ok(cfg) and not fir_lanes_ok(cfg)
    rng = random.Random(1)
    emu, ref = chain.both(cfg, 0)
    untapped, forced = Emulator(cfg), _forced_emulator(cfg, fused_kernel_mod, "fir_lanes_ok")
    n_hi = emu.outputs_ready(3000)
    delays, coeffs = chain.random_loads(cfg, 0, n_hi, rng)
    for e in (emu, ref, untapped, forced):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, 3000, rng)
    want = chain.run_blocks(ref, x, [])
    got = chain.run_blocks(emu, x, [1000])
    for k in ("fir", "beams"):
        assert np.array_equal(got[k], want[k]), k
    assert np.array_equal(chain.run_blocks(untapped, x, [1000], taps=False)["beams"], want["beams"])
    if mode == Quantization.TRN_ZERO:
        assert not np.array_equal(chain.run_blocks(forced, x, [1000])["fir"], want["fir"])


def _forced_emulator(cfg, module, check: str) -> Emulator:
    """An Emulator of cfg built while module.<check> (a shortcut's bound) answers True."""
    saved = getattr(module, check)
    setattr(module, check, lambda cfg: True)
    try:
        return Emulator(cfg)
    finally:
        setattr(module, check, saved)


def test_swar_bound_is_exact_at_the_edge(chain):
    """sum |h| * 2**(adc.bits - 1) = 2**31 - 2**15 still packs I and Q in one word; 2**31 does not
    (and packing there anyway is wrong).  Full-scale inputs reach the largest sums: both equal the
    reference."""
    fits = _one_row_config((-(2**15 - 1), -(2**15), 0, 0, 0, 0, 0, 0))
    over = _one_row_config((-(2**15), -(2**15), 0, 0, 0, 0, 0, 0))  # two samples of -2**15 sum to +2**31
    assert swar_ok(fits) and not swar_ok(over)
    _swar_forced_on_the_over_table_differs(chain, over)
    for cfg in (fits, over):
        rng = random.Random(5)
        emu, ref = chain.both(cfg, 0)
        assert emu.fast_paths["swar"] == emu.fast_paths["fir_lanes"] == swar_ok(cfg)  # the lanes at the edge
        x = chain.random_samples(cfg, 3000, rng, full_scale=1.0)
        got, want = chain.run_blocks(emu, x, [1234]), chain.run_blocks(ref, x, [])
        for k in ("fir", "beams"):
            assert np.array_equal(got[k], want[k]), k
        assert np.abs(got["fir"]).max() > 2**29  # the sums came near the edge (FIR output has 15 frac bits less)


@pytest.mark.parametrize("mode", [Quantization.RND, Quantization.RND_CONV])
def test_fir_lanes_requantization_bound_is_exact_at_the_edge(chain, mode):
    """The FIR's requantization in int32 lanes: shift 17 with RND adds 2**16 before the shift
    (RND_CONV: 2**16 - 1 and the parity bit), so sum |h| * 2**15 + 2**16 = 2**31 - 2**15 takes the
    lanes and 2**31 does not (the scalar form instead; forcing the lanes there wraps).  Full-scale
    inputs reach the largest sum: FIR output and beams equal the reference, with taps and without."""
    out = Requant(Format(True, 19, 13), mode, Overflow.SAT)  # frac 30 in: shift 17
    fits = _one_row_config((-(2**15 - 3), -(2**15), 0, 0, 0, 0, 0, 0), out)
    over = _one_row_config((-(2**15 - 2), -(2**15), 0, 0, 0, 0, 0, 0), out)
    assert fir_lanes_ok(fits) and swar_ok(over) and not fir_lanes_ok(over)
    x = np.concatenate(
        [np.full((1, 500, 2), -(2**15), np.int16), chain.random_samples(fits, 2000, random.Random(3))], 1
    )

    def run(emu, splits, taps):
        emu.load_coeff(0, 0, 1 << (emu.config.coeff.reg_frac - 1), 0, 0, 0)  # 1/2: the beams follow the FIR
        return chain.run_blocks(emu, x, splits, taps=taps)

    for cfg in (fits, over):
        want = run(chain.both(cfg, 0)[1], [], True)
        assert want["fir"].max() == (2**31 - 2**15 * (3 if cfg is fits else 2) + 2**16) >> 17  # the largest sum
        for taps in (True, False):
            emu = Emulator(cfg)
            assert emu.fast_paths["fir_lanes"] == fir_lanes_ok(cfg)
            got = run(emu, [777], taps)
            for k in ("fir", "beams") if taps else ("beams",):
                assert np.array_equal(got[k], want[k]), k
    forced = _forced_emulator(over, fused_kernel_mod, "fir_lanes_ok")
    assert forced.fast_paths["fir_lanes"]
    assert not np.array_equal(run(forced, [777], True)["fir"], want["fir"])


def _swar_forced_on_the_over_table_differs(chain, over):
    """The bound is needed: packing anyway past it gives wrong bits."""
    forced = _forced_emulator(over, emulator_mod, "swar_ok")
    assert forced.fast_paths["swar"]
    x = chain.random_samples(over, 3000, random.Random(5), full_scale=1.0)
    ref = chain.run_blocks(chain.both(over, 0)[1], x, [])
    assert not np.array_equal(chain.run_blocks(forced, x, [])["fir"], ref["fir"])


def test_beam_saturation_count_at_the_largest_run():
    """Runs of MAX_CHUNK_SAMPLES outputs, every beam component saturating, scalar stage 2 (WRAP):
    the per-run 16-bit count fields hold 2 * MAX_CHUNK_SAMPLES without reading as negative."""
    from ifproc.datapath.fused_kernel import MAX_CHUNK_SAMPLES

    cfg = Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
        beam=Requant(Format(True, 2, 4), Quantization.TRN, Overflow.WRAP),
    )
    saved = emulator_mod.CHUNK_SAMPLES
    emulator_mod.CHUNK_SAMPLES = MAX_CHUNK_SAMPLES
    try:
        emu = Emulator(cfg, n_threads=1)
    finally:
        emulator_mod.CHUNK_SAMPLES = saved
    assert not emu.fast_paths["lanes"]
    emu.load_coeff(0, 0, 2**16 - 1, 0, 0, 0)  # c = 1: every product ~0.78 against a range of +-0.1
    x = np.full((1, 2 * MAX_CHUNK_SAMPLES, 2), 100, np.int8)
    r = emu.process(x, taps=True)
    beam = r.beams.numpy().astype(np.int64)
    product = r.taps["product"].numpy().astype(np.int64)[0]
    # the reference count, straight from the definition: components whose product (frac 16) is
    # outside [-2, 1] after truncation to frac 4
    q = product >> 12
    assert r.saturation["beam"][0] == int(((q < -2) | (q > 1)).sum()) > 2 * MAX_CHUNK_SAMPLES
    assert beam.shape[1] == r.n_samples


@pytest.mark.parametrize("ratio", [(1, 1), (7, 3), (2, 1)])
def test_window_moves_of_zero_one_two_and_three_samples(chain, ratio):
    """Rates whose window moves by 0 (1/1 with a growing delay), 2 and 3 (7/3) samples per output,
    which take the full window reload instead of the slide."""
    fs_in, fs_out = ratio
    cfg = Config(
        topology=Topology(n_antennas=2, pols=("X",), n_tunings=1, beams_per_tuning=1),
        rates=Rates(fs_in_hz=fs_in * 1_000_000, fs_out_hz=fs_out * 1_000_000, coeff_period_samples=50),
    )
    rng = random.Random(sum(ratio))
    emu, ref = chain.both(cfg, 0)
    n_in = 1500
    n_hi = emu.outputs_ready(n_in)
    delays, coeffs = chain.random_loads(cfg, 0, n_hi, rng, n_delay_loads=4)
    for e in (emu, ref):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, n_in, rng)
    got, want = chain.run_blocks(emu, x, [700]), chain.run_blocks(ref, x, [])
    for k in ("resampler", "fir", "coeff", "product", "beams"):
        assert np.array_equal(got[k], want[k]), k


def test_shared_fir_regroups_every_block(chain):
    """The beams of a tuning share delay loads (4 FIR computations for 16 paths); one path leaves
    them in the middle of block 2 and returns with a load that all paths take in the middle of
    block 3: blocks 2 and 3 compute that path's FIR apart, block 4 shares again.  Beams, taps and
    saturation counts equal the reference's with and without sharing, on 1 and 3 threads."""
    cfg = Config(topology=Topology(n_antennas=2, pols=("X",), n_tunings=2, beams_per_tuning=4))
    n_paths, n_streams = len(cfg.topology.paths), cfg.topology.n_streams
    splits = [1550, 3100, 4650]  # four blocks of 1,030 outputs (the first a few less)
    rng = random.Random(3)
    x = chain.random_samples(cfg, 6200, rng)
    emus = [Emulator(cfg, share_fir=share, n_threads=t) for share, t in ((True, 1), (True, 3), (False, 2))]
    ref = chain.both(cfg, 0)[1]
    one = 1 << cfg.delay.frac_bits
    c0, c1 = cfg.coeff.c0_format, cfg.coeff.c1_format
    regs = [
        [rng.randint(f.min_int, f.max_int) >> s for f, s in ((c0, 0), (c1, 6), (c0, 0), (c1, 6))]
        for _ in range(n_paths)
    ]
    for e in (*emus, ref):
        for p, (a, _, t, _) in enumerate(cfg.topology.paths):
            tau = (3 + 2 * a + t) * one + one // 3
            e.load_delay(p, 0, tau, 40_000)
            if p == 5:  # antenna 1, tuning 0, beam 2
                e.load_delay(p, 1500, tau + one // 7, -30_000)  # mid block 2
            e.load_delay(p, 2500, tau + one, 0)  # mid block 3, common to all again
            e.load_coeff(p, 0, *regs[p])
    groups = {id(e): [] for e in emus}
    results = {
        id(e): {"beams": [], "resampler": [], "fir": [], "coeff": [], "product": [], "sat": []} for e in (*emus, ref)
    }
    for a, b in zip([0, *splits], [*splits, x.shape[1]]):
        for e in (*emus, ref):
            r = e.process(x[:, a:b], taps=True)
            res = results[id(e)]
            conv = (lambda v: v.numpy()) if e is not ref else (lambda v: np.asarray(v, dtype=np.int64))
            res["beams"].append(conv(r.beams))
            for k in ("resampler", "fir", "coeff", "product"):
                res[k].append(conv(r.taps[k]))
            res["sat"].append(r.saturation)
            if e is not ref:
                groups[id(e)].append(e.fir_groups)
    assert (
        groups[id(emus[0])]
        == groups[id(emus[1])]
        == [(n_streams, n_paths), *[(n_streams + 1, n_paths)] * 2, (n_streams, n_paths)]
    )
    assert groups[id(emus[2])] == [(n_paths, n_paths)] * 4
    want = results[id(ref)]
    for e in emus:
        got = results[id(e)]
        for k in ("beams", "resampler", "fir", "coeff", "product"):
            for g, w in zip(got[k], want[k]):
                assert np.array_equal(g.astype(np.int64).reshape(w.shape), w), k
        assert got["sat"] == want["sat"]


def test_resampler_tap_is_the_spec_position(chain):
    """The resampler tap (u, tau) of both emulators decodes to docs/fixed-point.md section 4's m,
    phase and tau(n), for delay loads that cross sample boundaries, at a reset that is not 0,
    in blocks of random sizes and on two threads (the same bits as one block)."""
    from ifproc.datapath.resampler import delay_register, input_floor, position

    cfg = chain.cfg
    rng = random.Random(28)
    start = 1234
    emu, ref = chain.both(cfg, start, n_threads=2)
    n_in = 700
    delays, coeffs = chain.random_loads(cfg, start, start + 400, rng, n_delay_loads=4, sharing="diverge")
    for e in (emu, ref):
        chain.apply_loads(e, delays, coeffs)
    x = chain.random_samples(cfg, n_in, rng)
    got = chain.run_blocks(emu, x, sorted(rng.sample(range(1, n_in), 5)))
    want = chain.run_blocks(ref, x, [])
    assert np.array_equal(got["resampler"], want["resampler"])
    n_ph = cfg.fir.n_phases
    by_path: dict[int, list] = {}
    for p, n, tau0, tau1 in delays:
        by_path.setdefault(p, []).append((n, tau0, tau1))
    n_out = want["resampler"].shape[1]
    assert n_out > 100
    moved = set()
    for p in range(len(cfg.topology.paths)):
        for i in range(n_out):
            n = start + i
            n_eff, tau0, tau1 = [ld for ld in [(start, 0, 0), *sorted(by_path.get(p, []))] if ld[0] <= n][-1]
            tau = delay_register(n, n_eff, tau0, tau1, cfg)
            m, phase = position(n, tau, cfg)
            u, got_tau = (int(v) for v in want["resampler"][p, i])
            assert (got_tau, input_floor(n, cfg) + u // n_ph, u % n_ph) == (tau, m, phase), (p, n)
            moved.add(u // n_ph)
    assert len(moved) > 2  # the window sat at several offsets from q(n)
