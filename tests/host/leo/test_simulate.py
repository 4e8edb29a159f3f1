"""host.leo.simulate: the fast form against the direct form (the oracle), the approximations' bounds, the noise.

The inputs are those `ifproc run` gives the simulator (host.leo.run.run_inputs) for a small
version of the default scenario (8 antennas, both pols, 0.6 ms: ~93,000 input samples per stream).
"""

from __future__ import annotations

import dataclasses
import math
from statistics import NormalDist

import numpy as np
import pytest
import warp as wp

from host.leo import noise
from host.leo import simulate as sim
from host.leo.run import run_inputs
from host.scenario import load_scenario
from ifproc.datapath.fixed import Format

EPS = np.finfo(np.float64).eps
SMALL = {"n_antennas": 8, "window_ms": 0.5, "tone_spacing_hz": 500e3, "settle_ms": 0.1}


def _inputs(**scenario) -> sim.SimInputs:
    """The simulator's inputs for the small default scenario with `scenario`'s fields replaced."""
    return run_inputs(dataclasses.replace(load_scenario("default"), **{**SMALL, **scenario}))


@pytest.fixture(scope="module")
def small():
    return _inputs()


def _bound_lsb(inputs: sim.SimInputs) -> tuple[float, float]:
    """The worst-case difference |simulate - simulate_direct| per component before rounding, in LSB.

    Returns (approximations, floating point).  The approximations: the comb table's Hermite bound
    plus the source interpolator's Lagrange bound (each at most INTERP_ERR_LSB by construction;
    0 for the exact fallback).  Floating point, both forms: a phasor recurrence step adds at most
    ~4 eps relative error and runs NODE_STEP steps; every closed-form phase of up to
    f_LO max|D| cycles is exact to ~2 eps of that (2 pi times, in radians); the direct form's tone
    recurrence adds ~4 eps per tone.  Both scale the amplitude they multiply: sum |a_k| + sum |X_b|.
    """
    cfg, comb, src_spec = inputs.config, inputs.comb, inputs.src_spec
    scale = float(1 << cfg.adc.frac)
    fs = float(cfg.rates.fs_in_hz)
    n_tab, _ = sim.comb_table(comb, scale)
    f_bins = np.asarray(inputs.src_bins) / inputs.window_s
    n_taps = sim.source_taps(f_bins, src_spec, fs, scale)
    approx = sim.hermite_bound(comb, n_tab) + (sim.lagrange_bound(n_taps, f_bins, src_spec, fs) if n_taps else 0.0)
    amp = np.sum(np.abs(comb.amps)) + np.max(np.sum(np.abs(src_spec), axis=1))
    cycles = inputs.f_lo_hz * max(np.max(np.abs(inputs.leo_delay_s)), np.max(np.abs(inputs.src_delay_s)))
    fp = 2 * amp * EPS * (4 * sim.NODE_STEP + 2 * 2 * np.pi * cycles + 4 * len(comb.amps))
    return approx * scale, fp * scale


@pytest.mark.parametrize("bandwidth_hz", [10e6, 140e6])  # the Lagrange delay; too wide for it: exact IFFTs
def test_fast_form_equals_direct_form_without_noise(bandwidth_hz):
    inputs = dataclasses.replace(_inputs(source_bandwidth_hz=bandwidth_hz), noise_rms=0.0)
    fast = sim.simulate(inputs, analog=True)
    direct = sim.simulate_direct(inputs, analog=True)
    approx, fp = _bound_lsb(inputs)
    f_bins = np.asarray(inputs.src_bins) / inputs.window_s
    fs, scale = float(inputs.config.rates.fs_in_hz), float(1 << inputs.config.adc.frac)
    assert (sim.source_taps(f_bins, inputs.src_spec, fs, scale) is None) == (bandwidth_hz > 100e6)  # the exact fallback
    diff = np.abs(fast.analog - direct.analog)
    # The approximations' bounds (derived in host.leo.simulate's docstrings) plus floating point.
    assert diff.max() <= approx + fp
    # A code can differ only where the direct value lies within that bound of a rounding boundary
    # (x.5 LSB; clamping is monotone, so it keeps equal codes equal).
    differs = fast.samples != direct.samples
    near = np.abs(np.abs(direct.analog - np.trunc(direct.analog)) - 0.5) <= approx + fp
    assert not np.any(differs & ~near)
    print(f"codes differing: {differs.sum()} of {differs.size} ({differs.mean():.2e}); max |diff| {diff.max():.2e} LSB")
    assert fast.clips == direct.clips == 0


def test_source_period_shorter_than_a_segment(small):
    # A source period of 1000 samples (< NODE_STEP + the taps): the kernel's source buffer wraps.
    n_period = 1000
    window_s = n_period / float(small.config.rates.fs_in_hz)
    bins = np.arange(-30, 31)  # +-4.65 MHz
    rng = np.random.default_rng(5)
    spec = 0.05 * (rng.standard_normal((2, len(bins))) + 1j * rng.standard_normal((2, len(bins)))) / 8
    inputs = dataclasses.replace(
        small, noise_rms=0.0, n_period=n_period, window_s=window_s, src_bins=bins, src_spec=spec
    )
    fast = sim.simulate(inputs, analog=True)
    direct = sim.simulate_direct(inputs, analog=True)
    approx, fp = _bound_lsb(inputs)
    assert np.abs(fast.analog - direct.analog).max() <= approx + fp


@pytest.mark.slow  # the default scenario in both forms (~30 s)
def test_default_scenario_codes_without_noise():
    inputs = dataclasses.replace(run_inputs(load_scenario("default")), noise_rms=0.0)
    fast = sim.simulate(inputs, analog=True)
    direct = sim.simulate_direct(inputs, analog=True)
    approx, fp = _bound_lsb(inputs)
    diff = np.abs(fast.analog - direct.analog).max()
    assert diff <= approx + fp
    differs = fast.samples != direct.samples
    near = np.abs(np.abs(direct.analog - np.trunc(direct.analog)) - 0.5) <= approx + fp
    assert not np.any(differs & ~near)
    print(
        f"default scenario, noise off: {differs.sum()} of {differs.size} codes differ ({differs.mean():.2e}); "
        f"max |diff| {diff:.2e} LSB, bound {approx + fp:.2e}"
    )


def test_hermite_bound_holds():
    # The table of comb_table, interpolated as the kernel does, at random points, against Q summed
    # exactly; finer tables for larger scales (the bound is sized in LSB).
    rng = np.random.default_rng(3)
    comb = sim.make_comb(8e6, 250e3, 0.04, rng)
    k = np.arange(len(comb.amps)) - sim.comb_centre(comb)
    sizes = set()
    for scale in (1.0, 128.0, 4096.0):
        n_tab, table = sim.comb_table(comb, scale)
        sizes.add(n_tab)
        rows = table.reshape(n_tab + 1, 4)
        q, dq = rows[:, 0] + 1j * rows[:, 1], rows[:, 2] + 1j * rows[:, 3]
        x = rng.random(20000) * n_tab
        j = x.astype(int)
        t = x - j
        h01 = 3 * t**2 - 2 * t**3
        h = (1 - h01) * q[j] + (t**3 - 2 * t**2 + t) * dq[j] + h01 * q[j + 1] + (t**3 - t**2) * dq[j + 1]
        exact = np.exp(2j * np.pi * np.outer(x, k) / n_tab) @ comb.amps
        err = max(np.max(np.abs(h.real - exact.real)), np.max(np.abs(h.imag - exact.imag)))
        bound = sim.hermite_bound(comb, n_tab)
        assert err <= bound  # the remainder bound (hermite_bound's docstring)
        assert err >= bound / 100  # and not loose by orders of magnitude
        assert bound * scale <= sim.INTERP_ERR_LSB < sim.hermite_bound(comb, n_tab // 2) * scale
    assert len(sizes) == 3


def test_lagrange_bound_holds():
    # The fractional delay on its own: a band-limited periodic signal delayed by phi, exactly vs Lagrange.
    rng = np.random.default_rng(4)
    n, fs = 4096, 155e6
    bins = np.arange(-130, 131)  # +-4.9 MHz at fs / n = 37.8 kHz
    amps = (rng.standard_normal(len(bins)) + 1j * rng.standard_normal(len(bins))) / len(bins)
    f = bins * fs / n
    m = np.arange(n)
    sig = np.exp(2j * np.pi * np.outer(m, bins) / n) @ amps
    for n_taps in (4, 6, 8):
        for phi in (0.0, 0.25, 0.5, 0.9):
            w = sim.lagrange_weights(n_taps, phi)
            got = sum(w[o] * np.roll(sig, -(o - n_taps // 2)) for o in range(n_taps))
            exact = np.exp(2j * np.pi * np.outer(m - phi, bins) / n) @ amps
            err = max(np.max(np.abs(got.real - exact.real)), np.max(np.abs(got.imag - exact.imag)))
            assert err <= sim.lagrange_bound(n_taps, f, amps, fs) + 1e3 * EPS * np.sum(np.abs(amps))
    assert np.allclose(sim.lagrange_weights(8, 0.0), np.eye(8)[4])  # phi = 0: the sample itself


@pytest.fixture(scope="module")
def noise_only():
    # No comb, no source: the values before rounding are the receiver noise alone (LSB units).
    inputs = _inputs(tone_amplitude=0.0, source_rms=0.0, noise_rms=0.05)
    st = sim.simulate(inputs, analog=True)
    return st.analog / float(1 << inputs.config.adc.frac) / 0.05, inputs.config  # unit variance per component


def test_noise_statistics(noise_only):
    z, cfg = noise_only  # (streams, samples, 2), standard normal if right
    n = z.size
    # Five standard errors: mean 1/sqrt(n); variance sqrt(2/n); kurtosis sqrt(24/n); correlations 1/sqrt(n).
    assert abs(z.mean()) <= 5 / math.sqrt(n)
    for c in (0, 1):
        assert abs(z[..., c].var() - 1) <= 5 * math.sqrt(2 / (n / 2))
    assert abs(np.mean(z**4) / np.mean(z**2) ** 2 - 3) <= 5 * math.sqrt(24 / n)
    # Distribution: Kolmogorov-Smirnov distance on a subsample, 1.95/sqrt(m) is the 0.1 % level.
    s = np.sort(z.ravel()[::17])
    cdf = np.array([NormalDist().cdf(x) for x in s[::97]])
    ecdf = (np.arange(0, len(s), 97) + 0.5) / len(s)
    assert np.max(np.abs(cdf - ecdf)) <= 1.95 / math.sqrt(len(s))
    # Tails: |z| > 3 and > 4 as often as a normal variable (five Poisson standard errors).
    for c in (3.0, 4.0):
        expect = n * 2 * (1 - NormalDist().cdf(c))
        assert abs(np.sum(np.abs(z) > c) - expect) <= 5 * math.sqrt(expect) + 1
    # Independence: I/Q, pols, antennas, neighbouring samples.
    topo = cfg.topology
    x0, y0, x1 = (topo.stream_index(a, p, 0) for a, p in ((0, 0), (0, 1), (1, 0)))
    m = z.shape[1]
    pairs = [
        (z[:, :, 0], z[:, :, 1]),
        (z[x0], z[y0]),
        (z[x0], z[x1]),
        (z[:, 1:, :], z[:, :-1, :]),
    ]
    for a, b in pairs:
        r = np.corrcoef(a.ravel(), b.ravel())[0, 1]
        assert abs(r) <= 5 / math.sqrt(a.size), r
    assert m > 50_000


def test_noise_deterministic_and_thread_invariant(small):
    one = sim.simulate(small, n_threads=1)
    for n_threads in (2, 3):
        other = sim.simulate(small, n_threads=n_threads)
        assert np.array_equal(other.samples, one.samples) and other.clips == one.clips
    again = sim.simulate(small, n_threads=1)
    assert np.array_equal(again.samples, one.samples)
    reseeded = sim.simulate(dataclasses.replace(small, seed=small.seed + 1))
    assert np.mean(reseeded.samples != one.samples) > 0.3  # another realization


NOISE_ULPS = (
    8  # receiver_noise vs warp's randn: float64 series rounded to float32 vs the C library's logf, cosf (3 measured)
)


def test_receiver_noise_is_warps_randn():
    """receiver_noise gives the values of wp.randn drawn at noise_key (I, then Q), to a few ulps."""

    @wp.kernel(enable_backward=False)
    def randn_at(seed: int, stream: int, out: wp.array(dtype=wp.float32)):
        m = wp.tid()
        key = noise.noise_key(seed, stream, m)
        rng = wp.rand_init(seed + stream * 7919, m)
        out[2 * m] = wp.randn(rng)
        out[2 * m + 1] = wp.randn(rng)
        if key != wp.rand_init(seed + stream * 7919, m):  # noise_key is warp's rand_init
            out[2 * m] = wp.float32(1.0e30)

    n_in, seed = 50_003, 11  # not a whole number of LANES-sample groups, nor of kernel threads
    planes = noise.receiver_noise(seed, 5, 3, 2, n_in).numpy().reshape(2, 2, -1)  # streams 5 and 8
    assert planes.shape[2] == noise.noise_groups(n_in) * noise.LANES >= n_in
    got = planes[:, :, :n_in].transpose(0, 2, 1)  # (pol, sample, component)
    reused = noise.receiver_noise(seed + 1, 5, 3, 2, n_in)  # another antenna's buffer, filled again
    assert noise.receiver_noise(seed, 5, 3, 2, n_in, out=reused) is reused
    assert np.array_equal(reused.numpy().reshape(2, 2, -1), planes)
    with pytest.raises(ValueError, match="receiver_noise: out is"):
        noise.receiver_noise(seed, 5, 3, 2, n_in + noise.LANES, out=reused)
    strided = wp.empty(2 * reused.shape[0], dtype=wp.float32)[::2]  # the right shape, not contiguous
    with pytest.raises(ValueError, match="not a contiguous"):
        noise.receiver_noise(seed, 5, 3, 2, n_in, out=strided)
    for p, stream in enumerate((5, 8)):
        want = wp.empty(2 * n_in, dtype=wp.float32)
        wp.launch(randn_at, dim=n_in, inputs=[seed, stream, want])
        want = want.numpy().reshape(n_in, 2)
        ulp = np.spacing(np.abs(want))
        assert np.all(np.abs(got[p] - want) <= NOISE_ULPS * ulp)
        assert np.mean(got[p] == want) > 0.95  # mostly the very same float32 (98.5 % measured)


@pytest.mark.parametrize("n_threads", [1, 2])
def test_fast_form_equals_direct_form_with_noise(small, n_threads):
    # The same draws in both forms: the values differ by the approximations' bounds plus NOISE_ULPS
    # float32 ulps of the noise value: noise_rms * scale * |g| LSB with |g| <= sqrt(-2 ln 5.96e-8) = 5.77,
    # randn's largest value (its log argument is at least RANDN_EPSILON).
    fast = sim.simulate(small, n_threads=n_threads, analog=True)
    direct = sim.simulate_direct(small, n_threads=n_threads, analog=True)
    approx, fp = _bound_lsb(small)
    noise_lsb = small.noise_rms * float(1 << small.config.adc.frac) * 6.0 * NOISE_ULPS * 2.0**-23
    bound = approx + fp + noise_lsb
    assert np.abs(fast.analog - direct.analog).max() <= bound
    differs = fast.samples != direct.samples
    near = np.abs(np.abs(direct.analog - np.trunc(direct.analog)) - 0.5) <= bound
    assert not np.any(differs & ~near) and differs.mean() < 1e-5
    assert fast.clips == direct.clips


def test_a_12_bit_adc_gets_int16_codes(small):
    """An ADC wider than 8 bits (to host.scenario.SIM_ADC_MAX_BITS) is simulated in int16 codes: the
    same analog input 16x the 8-bit LSB, rounded (halves away from zero) and clamped to 12 bits."""
    i12 = dataclasses.replace(small, config=small.config.replace(adc=Format(True, 12, 11)))
    fast = sim.simulate(i12, analog=True)
    direct = sim.simulate_direct(i12, analog=True)
    assert fast.samples.dtype == direct.samples.dtype == np.int16
    s8 = sim.simulate(small, analog=True)
    # the model is in full-scale units: 16x the LSB values, to the fast form's floating point
    assert np.abs(fast.analog - 16 * s8.analog).max() <= 16 * sum(_bound_lsb(small))
    a = fast.analog
    want = np.clip(np.sign(a) * np.floor(np.abs(a) + 0.5), -2048, 2047)
    assert np.array_equal(fast.samples, want.astype(np.int16))
    assert np.abs(fast.samples).max() > 127  # codes an int8 would have wrapped
    approx, fp = _bound_lsb(i12)
    near = np.abs(np.abs(direct.analog - np.trunc(direct.analog)) - 0.5) <= approx + fp
    assert not np.any((fast.samples != direct.samples) & ~near)
