"""host streams: register codes in range, the emulator accepts them, fits and fringe terms are right."""

import numpy as np
import pytest

from host.model import geometry as geo
from host.model import sky
from host.model import streams as S
from ifproc import Config, Emulator, Rates, Topology

LEO = sky.PolarLeo()
SMALL = Config(
    topology=Topology(n_antennas=8, pols=("X", "Y"), n_tunings=1, beams_per_tuning=2),
    rates=Rates(coeff_period_samples=1030),
)


def _scenario(**kw):
    kw.setdefault("null_bandwidth_hz", 1e6)
    kw.setdefault("t0_s", LEO.time_at_elevation_s(50.0))
    return S.Tracking(array=geo.ata42(), **kw)


def test_streams_feed_the_emulator():
    st = S.register_streams(SMALL, _scenario(), 0, 4)
    emu = Emulator(SMALL)
    st.load_into(emu)
    x = np.zeros((SMALL.topology.n_streams, 4 * 1030 * 155 // 103, 2), np.int16)
    x[:, :, 0] = 20  # a DC input: the beams then carry sum_j c_j
    r = emu.process(x)
    assert r.n_samples > 3 * 1030 and all(v == 0 for v in r.saturation["beam"])
    assert st.saturations == {"tau0": 0, "tau1": 0, "a0": 0, "a1": 0, "b0": 0, "b1": 0}


def test_codes_fit_the_register_formats_and_loads_fall_on_epochs():
    st = S.register_streams(SMALL, _scenario(), 3, 5)
    c = SMALL.coeff
    for arr, fmt in (
        (st.a0, c.c0_format),
        (st.b0, c.c0_format),
        (st.a1, c.c1_format),
        (st.b1, c.c1_format),
        (st.tau0, SMALL.delay.tau0_format),
        (st.tau1, SMALL.delay.tau1_format),
    ):
        assert arr.min() >= fmt.min_int and arr.max() <= fmt.max_int
    assert np.array_equal(st.coeff_n, np.arange(3, 8) * 1030) and np.array_equal(st.delay_n, st.coeff_n)
    delay, coeff = st.path_loads(5)
    assert all(isinstance(v, int) for row in delay + coeff for v in row)


def test_endpoint_stream_is_continuous_and_matches_ideal_at_boundaries():
    st = S.register_streams(SMALL, _scenario(), 0, 6)
    n = st.coeff_n
    at_start = S.stream_value(st, SMALL, n)
    ideal = st.ideal_c[:-1][:, st.path_row]
    assert np.max(np.abs(at_start - ideal)) <= 2**-16  # rounding of a0, b0 only
    end_prev = S.stream_value(st, SMALL, n[1:] - 1)
    assert np.max(np.abs(end_prev - at_start[1:])) < 1e-3  # the line meets the next epoch's start


def test_least_squares_fit_beats_endpoint_in_mid_epoch():
    cfg = SMALL.replace(rates=Rates(coeff_period_samples=103_000 * 4))  # 250 Hz epochs: curvature shows
    sc = _scenario(tuning_freqs_hz=(11.2e9,))
    ep = S.register_streams(cfg, sc, 0, 3)
    ls = S.register_streams(cfg, sc, 0, 3, fit="lsq")
    from host.model.delays import bulk_delay_s, set_delay_s

    n = np.arange(0, 3 * 412_000, 4_000)
    t_s = sc.t0_s + n / 103e6
    model_s = set_delay_s(sc.array.subset(sc.array.names[:8]), sc.source.direction_enu(t_s), bulk_delay_s(sc.array))
    truth = S.coefficients(sc, t_s, np.arange(8), [(0, 0)], model_s)[:, 0, :]
    err = {
        k: np.sqrt(np.mean(np.abs(S.stream_value(s, cfg, n)[:, :8] - truth) ** 2)) for k, s in (("ep", ep), ("ls", ls))
    }
    assert err["ls"] < err["ep"]


def _levelled_errors(t, y):
    """The levelled error |h| of the line through every reference of three nodes (K choose 3, per column):
    on a finite set the best line's largest error is the largest of them (de la Vallee Poussin)."""
    import itertools

    best = np.zeros(y.shape[1])
    for a, b, c in itertools.combinations(range(len(t)), 3):
        c1 = (y[c] - y[a]) / (t[c] - t[a])
        best = np.maximum(best, np.abs(0.5 * ((y[a] - c1 * t[a]) - (y[b] - c1 * t[b]))))
    return best


def test_minimax_line_is_the_best_line_on_its_nodes():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1030.0, 9)
    smooth = np.cos(2 * np.pi * rng.uniform(0.2, 1.5, 40) * t[:, None] / 1030 + rng.uniform(0, 6, 40))
    for y in (smooth, rng.normal(size=(9, 200))):  # a rotating coefficient, and data with no shape at all
        c0, c1 = S.minimax_line(t, y)
        peak = np.max(np.abs(y - c0 - c1 * t[:, None]), axis=0)
        assert np.allclose(peak, _levelled_errors(t, y), rtol=1e-9, atol=1e-15)
        a = np.stack([np.ones_like(t), t], axis=1)
        lsq = np.max(np.abs(y - a @ np.linalg.lstsq(a, y, rcond=None)[0]), axis=0)
        ends = np.max(np.abs(y - y[0] - (y[-1] - y[0]) * (t[:, None] - t[0]) / (t[-1] - t[0])), axis=0)
        assert np.all(peak <= lsq * (1 + 1e-12)) and np.all(peak <= ends * (1 + 1e-12))
        assert np.mean(peak) < 0.9 * np.mean(lsq)  # and strictly better where the data are not a line
    line = 0.25 - 3e-4 * t[:, None] + np.zeros((1, 3))
    c0, c1 = S.minimax_line(t, line)
    assert np.allclose(c0, 0.25, rtol=0, atol=1e-15) and np.allclose(c1, -3e-4, rtol=0, atol=1e-18)


def test_minimax_fit_has_the_smallest_peak_error():
    cfg = SMALL.replace(rates=Rates(coeff_period_samples=103_000 * 4))  # 250 Hz epochs: curvature shows
    sc = _scenario(tuning_freqs_hz=(11.2e9,))
    from host.model.delays import bulk_delay_s, set_delay_s

    n = np.arange(0, 3 * 412_000, 1_000)
    t_s = sc.t0_s + n / 103e6
    model_s = set_delay_s(sc.array.subset(sc.array.names[:8]), sc.source.direction_enu(t_s), bulk_delay_s(sc.array))
    truth = S.coefficients(sc, t_s, np.arange(8), [(0, 0)], model_s)[:, 0, :]
    peak = {}
    for fit in S.FITS:
        err = S.stream_value(S.register_streams(cfg, sc, 0, 3, fit=fit), cfg, n)[:, :8] - truth
        peak[fit] = max(np.abs(err.real).max(), np.abs(err.imag).max())  # per register: a and b lines
    assert peak["minimax"] < 0.8 * peak["lsq"] and peak["lsq"] < peak["endpoint"]  # measured 0.0052, 0.0072, 0.0103
    with pytest.raises(ValueError, match="fit: 'cubic' is not one of"):
        S.register_streams(cfg, sc, 0, 1, fit="cubic")


def test_fringe_term_rotates_with_the_model_delay():
    """Without a LEO, c_j = exp(-2 pi i f_LO tau_j) with the model (unquantized) set delay: the LO
    phase of the physical path, which the register line only approximates to its LSB."""
    from host.model.delays import bulk_delay_s, set_delay_s

    sc = _scenario(leo=None, source=sky.CelestialSource(az_deg=90.0, el_deg=45.0))
    st = S.register_streams(SMALL, sc, 0, 2)
    sub = sc.array.subset(sc.array.names[: SMALL.topology.n_antennas])
    tau_s = set_delay_s(sub, sc.source.direction_enu(np.array([sc.t0_s])), bulk_delay_s(sc.array))[0]
    expected = np.exp(-2j * np.pi * 1420e6 * tau_s)[st.path_antenna]
    assert np.allclose(st.ideal_c[0][st.path_row], expected, atol=1e-6)
    register_s = st.tau0[0] / 2**16 / 155e6  # and the register line is within its LSB of it
    assert np.max(np.abs(register_s - tau_s)) <= 0.5 / 2**16 / 155e6 * (1 + 1e-9)


def test_saturation_is_counted_not_wrapped():
    st = S.register_streams(SMALL, _scenario(weight_scale=3.0, leo=None), 0, 2)
    assert st.saturations["a0"] + st.saturations["b0"] > 0
    assert st.a0.max() <= SMALL.coeff.c0_format.max_int and st.a0.min() >= SMALL.coeff.c0_format.min_int


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(tuning_freqs_hz=(float("inf"),)), "tuning_freqs_hz"),
        (dict(null_bandwidth_hz=500e6), "bandwidth_hz"),
        (dict(t0_s=float("nan")), "t0_s"),
    ],
)
def test_bad_scenario(kw, match):
    with pytest.raises(ValueError, match=match):
        _scenario(**kw)


def test_topology_larger_than_the_array_is_refused():
    cfg = SMALL.replace(topology=Topology(n_antennas=50, pols=("X",), n_tunings=1, beams_per_tuning=1))
    with pytest.raises(ValueError, match=r"topology\.n_antennas: 50"):
        S.register_streams(cfg, _scenario(), 0, 1)
