"""Tests of the polyphase delay/decimation FIR design (ifproc.datapath.fir_design)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ifproc.datapath.fir_design import (
    DEFAULT_STOPBAND_WEIGHT,
    N_TAPS,
    TAP_OFFSET,
    _quantize_row,
    design_row,
    design_table,
    table_report,
)

FS_IN, FS_OUT, P = 155_000_000, 103_000_000, 0.9
FP = P * (FS_OUT / 2) / FS_IN
FSB = (FS_OUT - P * FS_OUT / 2) / FS_IN
OFFSETS = np.arange(N_TAPS) - TAP_OFFSET


@pytest.fixture(scope="module")
def default_table():
    return design_table(32, 18, 16)


def test_constants_and_bands():
    assert N_TAPS == 8 and TAP_OFFSET == 3
    assert DEFAULT_STOPBAND_WEIGHT > 0
    assert round(FP, 4) == 0.2990 and round(FSB, 4) == 0.3655


def test_table_shape_and_range(default_table):
    assert isinstance(default_table, tuple) and len(default_table) == 32
    for row in default_table:
        assert isinstance(row, tuple) and len(row) == N_TAPS
        assert all(type(v) is int and -(1 << 17) <= v < (1 << 17) for v in row)


def test_saturation_respected():
    # tap_frac = tap_bits + 3: every tap of magnitude >= 1/32 overflows 6 bits.
    t = design_table(8, 6, 9)
    assert all(-32 <= v <= 31 for row in t for v in row)
    assert any(abs(v) in (31, 32) for row in t for v in row)


def test_quantization_within_one_lsb():
    # Rounding gives <= 1/2 LSB; the float rows already sum to 1, so the DC
    # correction is a few LSB, spread one LSB per tap in the direction of each
    # tap's own rounding residual.
    n, frac = 32, 16
    t = design_table(n, 18, frac)
    for p, row in enumerate(t):
        h = np.array(design_row(p / n, FS_IN, FS_OUT)) * 2.0**frac
        assert np.max(np.abs(np.array(row) - h)) <= 1.0


@pytest.mark.parametrize("n,bits,frac", [(32, 18, 16), (16, 12, 10), (64, 16, 14), (5, 10, 8)])
def test_dc_gain_exact(n, bits, frac):
    t = design_table(n, bits, frac)
    assert all(sum(row) == 1 << frac for row in t)
    assert table_report(t, frac)["dc_gain_error"] == 0.0


def test_float_rows_mirror():
    # Offsets -3..4 map onto themselves under o -> 1 - o (o_k -> o_{7-k}), and
    # the ideal response for delay d maps onto the one for 1 - d, so the LS
    # problems are identical up to relabelling: h_d[k] == h_{1-d}[7-k].  Only
    # rounding in sin/cos and the 8x8 solve differs (cond(Q) ~ 200, entries
    # ~1e-16 rel.), hence 1e-9 is a generous yet meaningful tolerance (taps are O(0.1..1)).
    for d in (0.0625, 0.2, 0.25, 0.375, 0.5, 0.71875):
        a = np.array(design_row(d, FS_IN, FS_OUT))
        b = np.array(design_row(1.0 - d, FS_IN, FS_OUT))
        np.testing.assert_allclose(a, b[::-1], rtol=0, atol=1e-9)


def test_quantized_rows_mirror(default_table):
    # Row p (d = p/n) mirrors row n - p.  Float taps agree to 1e-9 but a value
    # right at a rounding boundary, or the DC-correction tie-break, can move a
    # tap by one LSB, hence the +-1 LSB tolerance.
    n = len(default_table)
    for p in range(1, n):
        a = np.array(default_table[p])
        b = np.array(default_table[n - p])[::-1]
        assert np.max(np.abs(a - b)) <= 1


def test_row0_not_trivially_a_delta():
    # d = 0 is still the anti-alias filter; it peaks at the tap sitting at m.
    h = design_row(0.0, FS_IN, FS_OUT)
    assert int(np.argmax(np.abs(h))) == TAP_OFFSET
    assert 0.5 < h[TAP_OFFSET] < 1.0


def _brute_force_ls(d, w_stop, unity_dc, n_pts=20000):
    # Midpoint-rule discretisation of the same weighted LS cost, solved by
    # lstsq on the stacked real/imag parts (taps are real); the DC-constrained
    # variant solves the KKT system of the discretised normal equations.
    def band(f1, f2, weight, want_delay):
        df = (f2 - f1) / n_pts
        f = f1 + (np.arange(n_pts) + 0.5) * df
        s = math.sqrt(weight * df)
        a = s * np.exp(2j * np.pi * np.outer(f, OFFSETS))
        y = s * np.exp(2j * np.pi * f * d) if want_delay else np.zeros(n_pts, complex)
        return a, y

    a1, y1 = band(0.0, FP, 1.0, True)
    a2, y2 = band(FSB, 0.5, w_stop, False)
    a = np.vstack([a1, a2])
    y = np.concatenate([y1, y2])
    a_r = np.vstack([a.real, a.imag])
    y_r = np.concatenate([y.real, y.imag])
    if not unity_dc:
        return np.linalg.lstsq(a_r, y_r, rcond=None)[0]
    kkt = np.zeros((N_TAPS + 1, N_TAPS + 1))
    kkt[:N_TAPS, :N_TAPS] = a_r.T @ a_r
    kkt[N_TAPS, :N_TAPS] = kkt[:N_TAPS, N_TAPS] = 1.0
    rhs = np.append(a_r.T @ y_r, 1.0)
    return np.linalg.solve(kkt, rhs)[:N_TAPS]


@pytest.mark.parametrize("unity_dc", [True, False])
@pytest.mark.parametrize("w_stop", [DEFAULT_STOPBAND_WEIGHT, 0.1, 3.0])
@pytest.mark.parametrize("d", [0.0, 0.15625, 0.5, 0.8])
def test_closed_form_matches_brute_force(d, w_stop, unity_dc):
    # The midpoint rule's error on each Q/b entry is ~ (2 pi * 7 * df)^2 / 24
    # relative, df = 0.3/20000 -> ~5e-9; cond(Q) <= ~200 amplifies that to at
    # most ~1e-6 in the taps.  A wrong closed form (sign, factor 2, missing
    # band) shows up at the 1e-2 level.
    h = np.array(design_row(d, FS_IN, FS_OUT, stopband_weight=w_stop, unity_dc=unity_dc))
    ref = _brute_force_ls(d, w_stop, unity_dc)
    np.testing.assert_allclose(h, ref, rtol=0, atol=2e-6)


def test_no_stopband_when_nothing_aliases():
    # fs_out == fs_in: fsb = 0.55 > 0.5, so the design is passband-only and
    # stopband_weight must have no effect.
    a = design_row(0.3, 100, 100, stopband_weight=0.0)
    b = design_row(0.3, 100, 100, stopband_weight=50.0)
    assert a == b
    rep = table_report(design_table(8, 18, 16, 100, 100), 16, 100, 100)
    assert rep["stopband_rejection_db"] is None and rep["stopband_edge_hz"] is None


def _np_response(table, frac, f):
    h = np.array(table, dtype=float) / 2.0**frac  # (phases, taps)
    e = np.exp(2j * np.pi * np.outer(OFFSETS, f))  # (taps, freqs)
    return h @ e  # (phases, freqs)


def test_report_defaults(default_table):
    rep = table_report(default_table, 16)
    print("\ndefault table report:", {k: (round(v, 4) if isinstance(v, float) else v) for k, v in rep.items()})
    # Achieved: ripple 0.453 dB, rejection 2.60 dB, delay error 0.0436 sample,
    # phase error 0.854 deg.
    assert rep["passband_ripple_db"] < 0.5
    assert rep["stopband_rejection_db"] > 2.60 - 1.0
    assert rep["max_delay_error_samples"] < 0.05
    assert rep["max_phase_error_deg"] < 1.0
    assert rep["phase_grid_error_samples"] == 1 / 64
    assert rep["worst_delay_error_samples"] == pytest.approx(rep["max_delay_error_samples"] + 1 / 64)
    assert rep["passband_edge_hz"] == pytest.approx(46.35e6)
    assert rep["stopband_edge_hz"] == pytest.approx(56.65e6)
    assert rep["dc_gain_error"] == 0.0
    assert rep["n_phases"] == 32 and rep["tap_frac"] == 16
    biggest = max(abs(v) for row in default_table for v in row)
    assert biggest < (1 << 16) and rep["tap_bits_used"] == 17  # |tap| < 1.0


def test_report_matches_numpy(default_table):
    n = 256
    rep = table_report(default_table, 16, n_freq=n)
    fpass = np.linspace(0.0, FP, n)
    fstop = np.linspace(FSB, 0.5, n)
    hp = _np_response(default_table, 16, fpass)
    hs = _np_response(default_table, 16, fstop)
    ripple = np.max(np.abs(20 * np.log10(np.abs(hp))))
    reject = np.min(-20 * np.log10(np.abs(hs)))
    d = np.arange(len(default_table))[:, None] / len(default_table)
    err = hp[:, 1:] * np.exp(-2j * np.pi * fpass[1:] * d)
    delay = np.max(np.abs(np.angle(err)) / (2 * np.pi * fpass[1:]))
    assert rep["passband_ripple_db"] == pytest.approx(ripple, abs=1e-9)
    assert rep["stopband_rejection_db"] == pytest.approx(reject, abs=1e-9)
    assert rep["max_delay_error_samples"] == pytest.approx(delay, abs=1e-9)


def test_unconstrained_design():
    # Free LS: DC gain is off by ~1 %, rows are merely rounded (no correction).
    rows = [design_row(p / 32, FS_IN, FS_OUT, unity_dc=False) for p in range(32)]
    assert max(abs(sum(h) - 1) for h in rows) > 1e-3
    t = design_table(32, 18, 16, unity_dc=False)
    assert t == tuple(tuple(round(x * 2**16) for x in h) for h in rows)
    # ...while the constrained float design has unit DC gain to rounding.
    for p in range(32):
        assert abs(sum(design_row(p / 32, FS_IN, FS_OUT)) - 1) < 1e-12


def test_stronger_weight_trades_ripple_for_rejection():
    lo = table_report(design_table(16, 18, 16), 16)
    hi = table_report(design_table(16, 18, 16, stopband_weight=3.0), 16)
    assert hi["stopband_rejection_db"] > lo["stopband_rejection_db"] + 5
    assert hi["passband_ripple_db"] > lo["passband_ripple_db"]


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(n_phases=0, tap_bits=18, tap_frac=16), "n_phases"),
        (dict(n_phases=2.0, tap_bits=18, tap_frac=16), "n_phases"),
        (dict(n_phases=32, tap_bits=1, tap_frac=0), "tap_bits"),
        (dict(n_phases=32, tap_bits=33, tap_frac=16), "tap_bits"),
        (dict(n_phases=32, tap_bits=18, tap_frac=-1), "tap_frac"),
        (dict(n_phases=32, tap_bits=18, tap_frac=26), "tap_frac"),
        (dict(n_phases=32, tap_bits=18, tap_frac=16, fs_in_hz=100, fs_out_hz=200), "fs_out_hz"),
        (dict(n_phases=32, tap_bits=18, tap_frac=16, fs_in_hz=0), "fs_in_hz"),
        (dict(n_phases=32, tap_bits=18, tap_frac=16, passband_fraction=0.0), "passband_fraction"),
        (dict(n_phases=32, tap_bits=18, tap_frac=16, passband_fraction=1.0), "passband_fraction"),
        (dict(n_phases=32, tap_bits=18, tap_frac=16, stopband_weight=-1.0), "stopband_weight"),
    ],
)
def test_design_table_bad_args(kwargs, name):
    with pytest.raises(ValueError, match=name):
        design_table(**kwargs)


@pytest.mark.parametrize("d", [-0.1, 1.0, 1.5, float("nan")])
def test_design_row_bad_delay(d):
    with pytest.raises(ValueError, match=r"\bd\b"):
        design_row(d, FS_IN, FS_OUT)


def test_tap_frac_upper_limit_ok():
    design_table(4, 18, 25)  # tap_bits + 7 is the largest legal tap_frac


def test_report_bad_args(default_table):
    with pytest.raises(ValueError, match="n_freq"):
        table_report(default_table, 16, n_freq=1)
    with pytest.raises(ValueError, match="table"):
        table_report([(1, 2, 3)], 16)
    with pytest.raises(ValueError, match="tap_frac"):
        table_report(default_table, -1)


def _one_step_at_a_time(h, tap_bits, tap_frac):
    """The unity-DC correction as the module docstring states it: one step at a time."""
    lo, hi = -(1 << (tap_bits - 1)), (1 << (tap_bits - 1)) - 1
    scaled = [math.ldexp(x, tap_frac) for x in h]
    q = [min(hi, max(lo, round(s))) for s in scaled]
    diff = (1 << tap_frac) - sum(q)
    while diff:
        step = 1 if diff > 0 else -1
        movable = [k for k in range(N_TAPS) if lo <= q[k] + step <= hi]
        if not movable:
            break
        k = max(movable, key=lambda i: ((scaled[i] - q[i]) * step, -i))  # lowest index on ties
        q[k] += step
        diff -= step
    return tuple(q)


@given(
    h=st.lists(
        st.one_of(st.floats(-2, 2), st.sampled_from([0.5, -0.25, 0.125, 1.0, 0.0])), min_size=N_TAPS, max_size=N_TAPS
    ),
    tap_bits=st.integers(2, 12),
    extra_frac=st.integers(-2, 7),
)
def test_bulk_dc_correction_equals_one_step_at_a_time(h, tap_bits, extra_frac):
    """The correction counts its steps by bisection (saturating formats need billions): the same
    taps as taking them one by one, ties included."""
    tap_frac = max(0, tap_bits + extra_frac)
    assert _quantize_row(h, tap_bits, tap_frac, True) == _one_step_at_a_time(h, tap_bits, tap_frac)


def test_a_saturating_designed_format_does_not_hang():
    table = design_table(7, 30, 37, passband_fraction=0.99)  # unity DC out of reach: every tap saturates
    assert all(sum(row) == 8 * ((1 << 29) - 1) for row in table)
