"""host.paper.analysis: Fig. 2's statistics over draws against sigma^2/N, the spectrum's edge against
Eq. 9, the paper's iterated point nulls, and the null depth against the update rate."""

import math

import numpy as np
import pytest

from host.model import geometry as geo
from host.model import weights as W
from host.model.sky import PolarLeo
from host.paper import analysis as A

LEO = PolarLeo()
T50 = LEO.time_at_elevation_s(50.0)
F0, BW = 1420e6, 3e6


@pytest.fixture(scope="module")
def arrays():
    return {"ATA-42": geo.ata42(), "ATA-350": geo.ata350()}


def _nulled(array):
    """Fig. 2's weights: the default (delay-spread, regularized) null over 3 MHz, LEO at 50 deg."""
    _, dg = A.pass_geometry(array, [T50], LEO, A.ZENITH)
    return W.null_weights(np.ones((1, len(array))), dg, W.NullBand(F0, BW)).weights[0, 0], dg[0]


def test_the_source_stays_at_zenith_by_default():
    # fixed: the same direction at every time, to the float64 rounding of cos(90 deg) (6e-17)
    assert np.allclose(A.ZENITH.direction_enu([0.0, T50]), [[0.0, 0.0, 1.0]] * 2, rtol=0, atol=1e-15)


def test_fig2_reports_the_mean_over_draws_not_one_draw(arrays):
    """With zero-mean, independent amplitude errors the expected power is exact at every frequency:
    E|B(f)|^2 = |B_ideal(f)|^2 + a^2 sum|w|^2 / |sum w|^2 (|exp(-2 pi i f dg)| = 1)."""
    w, dg = _nulled(arrays["ATA-42"])
    f = np.linspace(F0 - BW / 2, F0 + BW / 2, 61)
    draws, amp = 400, 0.1
    resp = A.perturbed_responses(w, dg, f, amp_rms=amp, trials=draws)
    assert resp.shape == (draws, len(f)) and not np.allclose(resp[0], resp[1])
    ideal = A.perturbed_responses(w, dg, f)[0]
    expected = np.abs(ideal) ** 2 + amp**2 * np.sum(np.abs(w) ** 2) / abs(np.sum(w)) ** 2
    # The power at one frequency is exponential over draws (a complex Gaussian sum): the mean of D
    # draws has a relative rms of 1 / sqrt(D), 5 % here, and 4 of those are 0.8 dB.  A single draw
    # stays within 0.8 dB of the expectation at one frequency with probability ~0.13, and over the
    # ~3 independent frequency cells of 3 MHz (1 / S = 1.6 MHz) with ~0.002: it fails.
    tol_db = 10 * math.log10(1 + 4 / math.sqrt(draws))
    curve = np.mean(np.abs(resp) ** 2, axis=0)  # the figure's line
    assert np.max(np.abs(10 * np.log10(curve / expected))) < tol_db
    assert np.max(np.abs(10 * np.log10(np.abs(resp[0]) ** 2 / expected))) > tol_db  # this seed's draw 0
    stats = A.draw_statistics(resp, ideal, np.ones(len(f), bool))
    assert stats["draws"] == draws
    assert stats["worst_of_mean_db"] == pytest.approx(10 * math.log10(curve.max()), abs=1e-9)
    # the band and draw mean of what the errors add, within 4 of its standard errors (~0.15 dB each)
    added_db = 10 * math.log10(np.mean(expected - np.abs(ideal) ** 2))
    assert stats["error_db"] == pytest.approx(added_db, abs=4 * stats["error_stderr_db"])
    lo, mid, hi = stats["draw_mean_db"]
    assert lo < mid < hi  # the spread over draws is reported, not collapsed


@pytest.mark.parametrize("name", ["ATA-42", "ATA-350"])
@pytest.mark.parametrize("phase_deg, amp", [(1, 0), (5, 0), (0, 0.01), (0, 0.1)])
def test_fig2_errors_follow_sigma2_over_n(arrays, name, phase_deg, amp):
    array = arrays[name]
    w, dg = _nulled(array)
    f = np.linspace(F0 - BW / 2, F0 + BW / 2, 31)
    resp = A.perturbed_responses(w, dg, f, phase_deg, amp, trials=100)
    stats = A.draw_statistics(resp, A.perturbed_responses(w, dg, f)[0], np.ones(len(f), bool))
    sigma2 = math.radians(phase_deg) ** 2 + amp**2
    # sigma^2/N takes |w_j| = 1; the nulls raise sum|w|^2 / |sum w|^2 above 1/N by their gain cost
    # (<= 1 dB here), and 100 draws leave ~0.1 dB of noise: the 2 dB holds with margin.
    assert stats["error_db"] == pytest.approx(10 * math.log10(sigma2 / len(array)), abs=2.0)
    # ... and the exact expectation, E|e - 1|^2 sum|w|^2 / |sum w|^2, within 4 standard errors
    exact_db = 10 * math.log10(A.error_variance(phase_deg, amp) * np.sum(np.abs(w) ** 2) / abs(np.sum(w)) ** 2)
    assert stats["error_db"] == pytest.approx(exact_db, abs=4 * stats["error_stderr_db"])


@pytest.mark.parametrize("name, duration_s", [("ATA-42", 0.5), ("ATA-42", 1.0), ("ATA-350", 0.5)])
def test_the_spectrum_ends_at_eq9_with_d_along_the_track(arrays, name, duration_s):
    array, rate = arrays[name], 2000.0
    t = T50 + np.arange(int(duration_s * rate)) / rate - duration_s / 2
    c, _ = A.coefficient_series(array, 11.2e9, 10e6, t, LEO)
    f, p = A.power_spectrum(c, rate)
    edge = A.edge_frequency_hz(f, p)
    eq9 = A.eq9_nu_hz(A.track_half_extent_m(array), 11.2e9, LEO, 50.0, exact=True)
    # The Hann main lobe widens a line by 2 / duration; over the window the elevation moves by
    # +-theta_dot T / 2, and Eq. 9 ~ sin^5(theta) by 5 cot(theta) dtheta relative.
    dtheta = math.radians(float(LEO.angular_rate_deg_s(T50)[0])) * duration_s / 2
    tol_hz = 2 / duration_s + eq9 * 5 * dtheta / math.tan(math.radians(50.0))
    assert edge.max() == pytest.approx(eq9, abs=tol_hz)
    # the 99.9 %-power statistic sits below the edge (it is a different statistic)
    assert np.median(A.enclosing_frequency_hz(f, p, 0.999)) < np.median(edge)


def test_eq9_exact_rate_is_higher_than_flat_earth_at_50_deg():
    ratio = A.eq9_nu_hz(500, 11.2e9, LEO, 50.0, exact=True) / A.eq9_nu_hz(500, 11.2e9, LEO, 50.0)
    assert 1.04 < ratio < 1.07  # the 5.4 %: the Earth's curvature at 350 km


def test_iterated_point_nulls_reach_the_depth_and_converge_to_the_projection(arrays):
    array = arrays["ATA-350"]
    _, dg = A.pass_geometry(array, [T50], LEO, A.ZENITH)
    ones = np.ones((1, len(array)))
    it = W.null_weights(ones, dg, W.NullBand(F0, BW, n_points=9, method="iterated", depth_db=50))
    resp = np.abs(W.beam_response(it.weights, dg, it.freqs_hz))[0, 0]
    assert np.all(20 * np.log10(resp / abs(np.sum(it.weights))) <= -50.0) and it.sweeps[0, 0] >= 1
    # Iterated deep, the point nulls converge to the plain projection (the minimum-norm change): at
    # 160 dB the points' residuals are 1e-8 of the beam maximum and the weights agree to ~1e-6.
    deep = W.null_weights(ones, dg, W.NullBand(F0, BW, n_points=9, method="iterated", depth_db=160))
    plain = W.null_weights(ones, dg, W.NullBand(F0, BW, n_points=9, method="svd", depth_db=250))
    assert np.max(np.abs(deep.weights - plain.weights)) < 1e-5


def test_iterated_nulls_step_where_the_regularized_are_smooth(arrays):
    """Fig. 3's difference: the iteration stops at a sweep count that changes from one time to the
    next, and each change moves the weights by a finite step."""
    t = T50 + np.arange(200) / 2000.0
    rough = {}
    for method, kw in (("regularized", {}), ("iterated", dict(method="iterated", depth_db=50))):
        c, nl = A.coefficient_series(arrays["ATA-350"], F0, 10e6, t, LEO, **kw)
        rough[method] = np.max(np.abs(c[2:] - 2 * c[1:-1] + c[:-2]))
    assert len(np.unique(nl.sweeps)) > 1
    assert rough["iterated"] > 10 * rough["regularized"]


def test_the_linear_term_buys_the_null_at_half_the_update_rate(arrays):
    """The paper's a = a0 + a1 t against a0 alone: at 11.2 GHz on the ATA-350 the slope gains more
    than 10 dB of null at 500 Hz and 1 kHz; at 500 Hz only the two-term form holds -50 dB (with the
    regularization of host.model.weights, one term holds it at 1 kHz by ~1 dB: the paper's "two
    terms at 1 kHz" is met with margin by the two-term form, -69 dB)."""
    from ifproc import Config

    rows = A.update_rate_study(arrays["ATA-350"], 11.2e9, 10e6, T50, 0.01, (500, 1e3, 8e3), Config())
    r = {(x["update_hz"], x["terms"], x["registers"]): x for x in rows}
    assert r[500, 2, "float"]["null_worst_db"] < -50 < r[500, 1, "float"]["null_worst_db"]
    assert r[1e3, 2, "float"]["null_worst_db"] < -60
    for rate in (500, 1e3):
        assert r[rate, 1, "float"]["null_worst_db"] - r[rate, 2, "float"]["null_worst_db"] > 10
    # The register codes: a1's LSB, 2^-31 per sample, grows to 2.4e-5 of |c| over the P = 103000
    # samples of a 1 kHz epoch (a0's LSB is 2^-16); that puts their error ~55 dB under these nulls
    # in power, and it moves them by at most 20 log10(1 + 10^(-55/20)) ~ 0.02 dB: 0.1 dB holds.
    for key, x in r.items():
        if key[2] == "quantized":
            assert x["null_worst_db"] == pytest.approx(r[key[0], key[1], "float"]["null_worst_db"], abs=0.1)
            assert x["saturations"] == 0
    assert r[8e3, 2, "float"]["floor_limited"] and not r[1e3, 1, "float"]["floor_limited"]


def test_update_rates_must_tile_the_interval(arrays):
    from ifproc import Config

    with pytest.raises(ValueError, match="update_rates_hz"):
        A.update_rate_study(arrays["ATA-42"], F0, BW, T50, 0.01, (3e3,), Config())
