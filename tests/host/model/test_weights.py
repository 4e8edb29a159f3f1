"""host weights: wideband null depth over the whole band, the gain cost's closed form, nu_max scaling."""

import numpy as np
import pytest

from host.model import geometry as geo
from host.model import sky
from host.model import weights as W
from host.paper import analysis

LEO = sky.PolarLeo()
T50 = LEO.time_at_elevation_s(50.0)


def _geometry(array, t=T50):
    return analysis.pass_geometry(array, np.atleast_1d(t), LEO, sky.CelestialSource())


@pytest.fixture(scope="module")
def ata350():
    return geo.ata350()


@pytest.mark.parametrize("freq_hz, bw_hz", [(1420e6, 3e6), (11.2e9, 10e6)])
def test_ideal_weights_null_the_whole_band_50_db(ata350, freq_hz, bw_hz):
    _, dg = _geometry(ata350)
    nl = W.null_weights(np.ones((1, 350)), dg, W.NullBand(freq_hz, bw_hz))
    f = np.linspace(freq_hz - bw_hz / 2, freq_hz + bw_hz / 2, 3001)  # ~100 points between null points
    resp = np.abs(W.beam_response(nl.weights, dg, f))[0, 0]
    src = np.abs(W.beam_response(nl.weights, np.zeros((1, 350)), [freq_hz]))[0, 0, 0]
    assert 20 * np.log10(resp.max() / src) < -50.0


def test_nine_point_nulls_leave_gaps_at_11_ghz(ata350):
    """The issue's measurement: 9 points hold ~-50 dB for 3 MHz at 1.42 GHz, not for 10 MHz at 11.2 GHz."""
    _, dg = _geometry(ata350)
    depth = {}
    for f0, bw in ((1420e6, 3e6), (11.2e9, 10e6)):
        nl = W.null_weights(np.ones((1, 350)), dg, W.NullBand(f0, bw, n_points=9, method="svd"))
        resp = np.abs(W.beam_response(nl.weights, dg, np.linspace(f0 - bw / 2, f0 + bw / 2, 2001)))[0, 0]
        depth[f0] = 20 * np.log10(resp.max() / (350 * nl.source_gain[0, 0]))
    assert -53 < depth[1420e6] < -45 and -25 < depth[11.2e9] < -15


@pytest.mark.parametrize("method", W.METHODS)
def test_gain_cost_equals_the_closed_form(ata350, method):
    _, dg = _geometry(ata350)
    nl = W.null_weights(np.ones((1, 350)), dg, W.NullBand(11.2e9, 10e6, method=method))
    measured = W.beam_response(nl.weights, np.zeros((1, 350)), [11.2e9])[0, 0, 0] / 350
    assert measured.real == pytest.approx(nl.source_gain[0, 0], rel=1e-9) and abs(measured.imag) < 1e-9
    if method == "svd":  # a projection: gain = |P w0|^2 / |w0|^2 = |w|^2 / |w0|^2
        assert np.sum(np.abs(nl.weights) ** 2) / 350 == pytest.approx(nl.source_gain[0, 0], rel=1e-9)


def test_gain_cost_tenths_of_db_for_ata350_over_1_db_for_ata42_with_9_nulls(ata350):
    cost = {}
    for name, arr in (("350", ata350), ("42", geo.ata42())):
        _, dg = _geometry(arr)
        exact9 = W.NullBand(1420e6, 3e6, n_points=9, method="svd", depth_db=250)  # plain projection
        cost[name] = -W.null_weights(np.ones((1, len(arr))), dg, exact9).source_gain_db[0, 0]
        cost[name + " tol"] = -W.null_weights(np.ones((1, len(arr))), dg, W.NullBand(1420e6, 3e6)).source_gain_db[0, 0]
    assert 0.1 < cost["350"] < 0.5 and cost["42"] > 1.0
    assert cost["42 tol"] < cost["42"]  # dropping insignificant constraints buys gain back


def test_weights_are_smooth_in_time_with_regularization(ata350):
    t = T50 + np.arange(200) * 1e-4  # 10 kHz samples: c changes little between samples
    _, dg = _geometry(ata350, t)
    w = W.null_weights(np.ones((1, 350)), dg, W.NullBand(1420e6, 10e6)).weights[:, 0, :]
    step = np.max(np.abs(np.diff(w, axis=0)))
    assert step < 0.02


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(centre_hz=1420e6, bandwidth_hz=200e6), "bandwidth_hz: the null band"),
        (dict(centre_hz=-1.0, bandwidth_hz=1e6), "centre_hz"),
        (dict(centre_hz=1420e6, bandwidth_hz=1e6, method="lms"), "method"),
    ],
)
def test_bad_null_band(kw, match):
    with pytest.raises(ValueError, match=match):
        W.NullBand(**kw)


def test_rfi_in_the_main_beam_is_refused():
    a = geo.ata42()
    dg = np.zeros((1, len(a))) + 1e-12 * np.arange(len(a))  # the emitter sits on the source
    with pytest.raises(ValueError, match="constraints are singular"):
        W.null_weights(np.ones((1, len(a))), dg, W.NullBand(1420e6, 1e6))


def _nu(array, freq_hz):
    rate, n = 2000.0, 1000
    t = T50 + (np.arange(n) - n / 2) / rate
    c, _ = analysis.coefficient_series(array, freq_hz, 3e6, t, LEO)
    return analysis.nu_max_hz(c, rate)


def test_nu_max_doubles_with_frequency_and_with_array_scale():
    a = geo.ata42()
    base = _nu(a, 5.6e9)
    assert _nu(a, 11.2e9) / base == pytest.approx(2.0, rel=0.15)
    assert _nu(a.scaled(2.0), 5.6e9) / base == pytest.approx(2.0, rel=0.15)
    # and it stays below Eq. 9's bound for the longest baseline at this elevation
    assert base < analysis.eq9_nu_hz(a.radius_m, 5.6e9, LEO, 50.0)


def test_many_null_points_make_the_constraints_rank_deficient(ata350):
    """Why a plain projection fails: 44 points across 10 MHz at 11.2 GHz leave a third of the Gram
    matrix's eigenvalues at rounding level (the response over a band B from delays within a spread S
    has only ~B*S + a few degrees of freedom), while 9 points over 3 MHz at 1420 MHz stay well
    conditioned."""
    _, dg = _geometry(ata350)
    dense = W.constraint_spectrum(dg, W.NullBand(11.2e9, 10e6, n_points=44))
    sparse = W.constraint_spectrum(dg, W.NullBand(1420e6, 3e6, n_points=9))
    assert dense[0] == sparse[0] == 1.0
    dof = 10e6 * W.delay_spread_s(dg)
    significant = int(np.sum(dense > 1e-10))
    assert dof < significant < dof + 12 and len(dense) - significant >= 10
    assert np.min(sparse) > 1e-3


@pytest.mark.parametrize("scale", [1.0, 0.25])
def test_regularized_nulls_meet_their_documented_depth_like_the_iterated_ones(scale):
    """The regularization's promise (host.model.weights, docs/host.md): every constraint's residual at
    least depth_db below the beam maximum, whatever the weights' scale; the paper's iterated point
    nulls stop at the same depth by construction.  Both then sit well below the paper's requirement
    (-50 dB re the synthetic beam maximum): the null design is not what a width or a rate is judged by."""
    arr = geo.ata42()
    _, dg = _geometry(arr)
    w0 = np.full((1, len(arr)), scale, complex)
    depth = 60.0
    worst = {}
    for method in ("tikhonov", "iterated"):
        nl = W.null_weights(w0, dg, W.NullBand(1420e6, 3e6, depth_db=depth, n_points=9, method=method))
        points = np.abs(W.beam_response(nl.weights, dg, nl.freqs_hz))[0, 0]
        beam_max = np.sum(np.abs(w0)) * nl.source_gain[0, 0]  # the beam maximum of these weights
        worst[method] = 20 * np.log10(points.max() / beam_max)
    assert worst["tikhonov"] <= -depth and worst["iterated"] <= -depth
    assert max(worst.values()) <= -50.0 - 10.0
    assert W.regularization(W.NullBand(1420e6, 3e6, depth_db=depth), len(arr)) == pytest.approx(4 * 42 * 1e-6)
