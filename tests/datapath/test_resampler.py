"""The delay register and the exact 155/103 resampler position."""

from __future__ import annotations

import random
from fractions import Fraction

import warp as wp
from hypothesis import given
from hypothesis import strategies as st

from ifproc import Config, DelayConfig, FirConfig, Rates
from ifproc.datapath.resampler import delay_register, input_floor, position, wp_delay_register, wp_position


@wp.kernel(enable_backward=False)
def _position_kernel(
    n: wp.array(dtype=wp.int64),
    tau: wp.array(dtype=wp.int64),
    r_num: wp.int64,
    r_den: wp.int64,
    frac_bits: wp.int64,
    n_phases: wp.int64,
    m_out: wp.array(dtype=wp.int64),
    ph_out: wp.array(dtype=wp.int64),
):
    i = wp.tid()
    m, ph, _rem = wp_position(n[i], tau[i], r_num, r_den, frac_bits, n_phases)
    m_out[i] = m
    ph_out[i] = ph


@wp.kernel(enable_backward=False)
def _delay_kernel(
    n: wp.array(dtype=wp.int64),
    n_eff: wp.int64,
    tau0: wp.int64,
    tau1: wp.int64,
    shift: wp.int64,
    out: wp.array(dtype=wp.int64),
):
    i = wp.tid()
    out[i] = wp_delay_register(n[i], n_eff, tau0, tau1, shift)


def kernel_positions(cfg: Config, ns: list[int], taus: list[int]):
    r_num, r_den = cfg.rates.ratio
    m = wp.zeros(len(ns), dtype=wp.int64)
    ph = wp.zeros(len(ns), dtype=wp.int64)
    wp.launch(
        _position_kernel,
        dim=len(ns),
        inputs=[
            wp.array(ns, dtype=wp.int64),
            wp.array(taus, dtype=wp.int64),
            r_num,
            r_den,
            cfg.delay.frac_bits,
            cfg.fir.n_phases,
            m,
            ph,
        ],
    )
    return list(zip(m.list(), ph.list()))


def test_no_drift_beyond_2_to_the_40():
    """With zero delay, output n = 103 k sits exactly on input sample 155 k, phase 0, at any k."""
    cfg = Config()
    ks = [2**40 + 1, 2**41 + 12345, 2**45, (2**53 - 1) // 103 - 1]
    ns = [103 * k for k in ks]
    assert kernel_positions(cfg, ns, [0] * len(ns)) == [(155 * k, 0) for k in ks]
    assert [position(n, 0, cfg) for n in ns] == [(155 * k, 0) for k in ks]


@given(
    seed=st.integers(0, 2**32 - 1),
    n_phases=st.sampled_from([1, 3, 16, 32, 64, 4096]),
    frac_bits=st.integers(0, 24),
    ratio=st.sampled_from([(155, 103), (7, 3), (1, 1), (511, 2)]),
)
def test_kernel_position_equals_exact_rational(seed, n_phases, frac_bits, ratio):
    rng = random.Random(seed)
    cfg = Config(
        rates=Rates(fs_in_hz=ratio[0], fs_out_hz=ratio[1], coeff_period_samples=1),
        fir=FirConfig(n_phases=n_phases),
        delay=DelayConfig(frac_bits=frac_bits),
    )
    tau_max = cfg.delay.tau0_format.max_int
    ns = [rng.choice([rng.randrange(0, 2**20), rng.randrange(2**40, 2**53 - 1) // ratio[0]]) for _ in range(500)]
    taus = [
        rng.choice(
            [0, tau_max, rng.randrange(0, tau_max + 1), (rng.randrange(0, 2048) << frac_bits) + (1 << frac_bits) // 2]
        )
        for _ in ns
    ]
    taus = [min(t, tau_max) for t in taus]
    assert kernel_positions(cfg, ns, taus) == [position(n, t, cfg) for n, t in zip(ns, taus)]


def test_position_definition():
    """P = n*155/103 - tau rounded to the nearest 1/n_phases, ties up."""
    cfg = Config()
    one = 1 << cfg.delay.frac_bits
    # n = 1: P = 155/103 = 1.50485..; *32 = 48.155 -> U = 48: m = 1, phase 16
    assert position(1, 0, cfg) == (1, 16)
    # a delay of exactly 1.5 samples at n = 1: P = 0.00485 -> U = 0
    assert position(1, one + one // 2, cfg) == (0, 0)
    # a tie: tau = 155/103 - 1/64 is not representable, so build one: n = 0, tau = 1/64 sample
    assert position(0, one // 64, cfg) == (0, 0)  # P*32 = -1/2 exactly -> floor(0) = 0: ties go up
    p = Fraction(5 * 155, 103) - Fraction(one * 3 + 5, one)
    m, ph = position(5, one * 3 + 5, cfg)
    assert Fraction(m) + Fraction(ph, 32) - p <= Fraction(1, 64) and p - (Fraction(m) + Fraction(ph, 32)) < Fraction(
        1, 64
    )
    assert input_floor(103, cfg) == 155 and input_floor(102, cfg) == 153


@given(
    n_eff=st.integers(0, 2**45),
    dn=st.integers(0, 2**30),
    tau0=st.integers(0, 2**27 - 1),
    tau1=st.integers(-(2**17), 2**17 - 1),
)
def test_kernel_delay_register_equals_reference(n_eff, dn, tau0, tau1):
    cfg = Config()
    ns = [n_eff + dn, n_eff, n_eff + dn // 3]
    out = wp.zeros(len(ns), dtype=wp.int64)
    wp.launch(
        _delay_kernel, dim=len(ns), inputs=[wp.array(ns, dtype=wp.int64), n_eff, tau0, tau1, cfg.delay.rate_shift, out]
    )
    assert out.list() == [delay_register(n, n_eff, tau0, tau1, cfg) for n in ns]
    # the accumulator an RTL engineer would build: acc = tau0 << shift, acc += tau1 per sample
    acc = (tau0 << cfg.delay.rate_shift) + tau1 * dn
    assert acc >> cfg.delay.rate_shift == delay_register(n_eff + dn, n_eff, tau0, tau1, cfg)


@given(
    tau0=st.integers(0, 2**12),
    tau1=st.integers(-(2**10), 2**10),
    shift=st.integers(0, 8),
    n_eff=st.integers(0, 50),
    start_off=st.integers(0, 30),
    length=st.integers(0, 300),
)
def test_first_out_of_range_matches_a_scan(tau0, tau1, shift, n_eff, start_off, length):
    from ifproc.datapath.stream import DelayLoad, _first_out_of_range

    tau_max = 2**12 - 1
    ld = DelayLoad(n_eff, tau0, tau1)
    start = n_eff + start_off
    scan = next(
        (n for n in range(start, start + length + 1) if not 0 <= tau0 + ((tau1 * (n - n_eff)) >> shift) <= tau_max),
        None,
    )
    assert _first_out_of_range(ld, start, start + length, tau_max, shift) == scan
