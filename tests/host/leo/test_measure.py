"""host.leo.measure's tone power: a tone's power over its fringe spread and update sidebands, so that
long windows (slow update rates) are judged on the power the beam passes, not on one DFT bin."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from host.leo.measure import MIN_NOISE_BINS, NOISE_GAP_BINS, ToneBins, band_power, measure, tone_bins
from host.leo.run import _array, emulate, prepare
from host.scenario import guard_bins, load_scenario, replace
from host.sweep.plan import select_antennas


def _bins(spread: int, step: int, harmonics: int, guard: int = 40) -> ToneBins:
    power = {d for d in range(-spread, spread + 1)}
    for h in range(1, harmonics + 1):
        power |= {s * h * step + d for s in (-1, 1) for d in range(-spread, spread + 1)}
    power = np.array(sorted(power))
    side = np.arange(int(np.max(np.abs(power))) + NOISE_GAP_BINS, guard)
    return ToneBins(power, np.concatenate([-side[::-1], side]), 0.0, spread, 0.0, harmonics, True)


def _spectrum(x: np.ndarray) -> np.ndarray:
    return np.abs(np.fft.fft(x) / len(x)) ** 2


def test_a_rotating_tone_with_update_sidebands_keeps_its_power():
    """A tone whose phase sweeps by 1.5 bins over the window (a fringe) and whose amplitude carries an
    update-rate ripple: the bins hold its mean power; one bin would lose several dB."""
    n, k, u = 4096, 700, 4  # window samples, tone bin, update sideband spacing (bins)
    t = np.arange(n) / n
    fringe = 2 * np.pi * (k * t + 0.75 * t**2)  # instantaneous frequency k ... k + 1.5 bins
    ripple = 1 + 0.3 * np.cos(2 * np.pi * u * t) + 0.1 * np.cos(2 * np.pi * 2 * u * t + 1)
    x = ripple * np.exp(1j * fringe)
    mean_power = np.mean(np.abs(x) ** 2)
    bins = _bins(spread=2, step=u, harmonics=2)
    p, nz = band_power(_spectrum(x), np.array([k]), bins)
    # The sweep is not periodic over the window: its sinc^2 tails beyond +-2 bins of each line
    # (falling as 1/offset^2) hold 2-3 % of the power, the measure's stated limit is 5 % (0.2 dB).
    assert -0.05 < p[0] / mean_power - 1 < 0
    one_bin = _spectrum(x)[k]
    assert 10 * math.log10(mean_power / one_bin) > 3  # what the single-bin measure lost
    assert nz[0] < 1e-3 * mean_power  # no noise: the noise bins hold leakage only (1/offset^2 tails)


def test_the_noise_expectation_is_removed_unbiased():
    rng = np.random.default_rng(5)
    n, k, sigma2 = 4096, 700, 1.0  # noise power per sample; per bin sigma2 / n
    bins = _bins(spread=1, step=4, harmonics=2)
    est = []
    for _ in range(200):
        x = 0.05 * np.exp(2j * np.pi * k * np.arange(n) / n)
        x = x + math.sqrt(sigma2 / 2) * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
        p, _ = band_power(_spectrum(x), np.array([k]), bins)
        est.append(p[0])
    # The estimate's variance: |B| (1 + |B|/M) N^2 from the noise alone (N the noise of one bin) and
    # 2 |a|^2 N from the tone beating with the noise in its bin; the mean of 200 is within 4
    # standard errors of the tone's power.
    nb, m, noise, tone = len(bins.power), len(bins.noise), sigma2 / n, 0.05**2
    sd = math.sqrt(nb * (1 + nb / m) * noise**2 + 2 * tone * noise)
    assert abs(np.mean(est) - tone) < 4 * sd / math.sqrt(len(est))
    assert nb * noise > 3 * 4 * sd / math.sqrt(len(est))  # the bias it removes is resolved by the test


def test_the_bins_of_the_default_scenario():
    prep = prepare(load_scenario("default"), simulate=False)
    b = tone_bins(prep)
    # ATA-42 at 1420 MHz: the fringe moves < 0.1 bin over 4 ms (8 Hz); 1 kHz updates: sidebands 4 bins out
    assert b.fringe_bins == 0 and 5 < b.fringe_hz < 12
    assert list(b.power) == [-8, -4, 0, 4, 8] and b.harmonics == 2
    assert b.noise.min() == -(guard_bins(4.0) - 1) and np.abs(b.noise).min() == 8 + NOISE_GAP_BINS


def test_sidebands_that_do_not_fit_the_guard_are_left_out():
    """4 kHz updates in a 4 ms window: sidebands 16 bins out, the second would leave too few noise bins."""
    rs = replace(load_scenario("default"), coeff_period_samples=103000 // 4)  # 4 kHz
    b = tone_bins(prepare(rs, simulate=False))
    assert b.harmonics == 1
    assert np.max(np.abs(b.power)) + NOISE_GAP_BINS + MIN_NOISE_BINS <= guard_bins(rs.window_ms)


@pytest.mark.slow  # 64 ATA-350 antennas, 8.5 ms
def test_a_long_window_at_11ghz_measures_the_float_models_power(monkeypatch):
    """paper-11ghz on its 64 outermost antennas, 250 Hz updates, an 8 ms window (125 Hz bins): the
    un-nulled beam's response toward the LEO rotates by ~1.5 bins over the window.  The fixed point
    and the float model agree on it (before: -25.8 dB from one bin against -20.2 dB)."""
    rs0 = load_scenario("paper-11ghz")
    ants = select_antennas(_array(rs0), "outer:64")[0]
    rs = replace(rs0, n_antennas=64, window_ms=8.0, coeff_period_samples=412000)
    prep = prepare(rs, antennas=ants)
    beams, sat, _ = emulate(prep)
    fig, _ = measure(prep, beams, sat)
    assert fig["tone_measure"]["fringe_bins"] == 2 and fig["tone_measure"]["update_harmonics"] == 2
    fx, fl = fig["fixed"], fig["float"]
    # The un-nulled beam's in-band response is ~60 dB above every quantization step: fixed and float
    # agree within the leakage beyond the counted bins (< 2 %) and the noise estimate's spread.
    assert abs(fx["inband_off_re_max_db"] - fl["inband_off_re_max_db"]) < 0.3
    # The nulled beam is resolved (not floor-limited) and no deeper than the float model.
    assert not fx["null_depth_floor_limited"] and fx["null_re_max_db"] > fl["null_re_max_db"]
    one_bin = dataclasses.replace(tone_bins(prep), power=np.array([0]))
    monkeypatch.setattr("host.leo.measure.tone_bins", lambda _prep: one_bin)
    fig1, _ = measure(prep, beams, sat)
    assert fig1["fixed"]["inband_off_re_max_db"] < fx["inband_off_re_max_db"] - 3  # what one bin lost
