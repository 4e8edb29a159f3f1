"""Coefficient design for the 8-tap polyphase delay / decimation FIR.

The IF processor delays each complex stream by a fraction of an input sample
and decimates it (155 MS/s -> 103 MS/s by default) with one real 8-tap FIR
whose taps are selected per output sample from a table of ``n_phases`` rows:

    y = sum_{k=0..7} h[phase][k] * x[m - TAP_OFFSET + k],   d = phase / n_phases

so tap ``k`` sits at offset ``o_k = k - 3`` input samples and row ``phase``
should reproduce ``x(m + d)``.  The same filter is the anti-alias filter of
the decimator, hence each row is designed by weighted least squares against
an ideal fractional delay over the passband ``[0, fp]`` and against zero over
the band ``[fsb, 1/2]`` that aliases into the passband after decimation
(frequencies in cycles per input sample)::

    fp  = p * (fs_out / 2) / fs_in              (0.2990 for the defaults)
    fsb = (fs_out - p * fs_out / 2) / fs_in     (0.3655 for the defaults)

The integrals of the LS cost are closed form (see ``_cosint``), so a design is
one or two 8x8 symmetric positive definite solves done in plain Python: no
numpy, no numerical quadrature, nothing random, so a table is reproducible
from its parameters alone.

Stopband weight.  ``table_report`` figures of the default table
(n_phases=32, tap_bits=18, tap_frac=16, 155 -> 103 MS/s, p = 0.9, unity DC)
against the weight; "edge" is the worst-case rejection (always at f = fsb),
"mean" the rejection of the stopband power averaged over [fsb, 1/2]:

    w_stop  ripple dB  reject edge / mean dB  delay err  phase err deg
    0         0.057       0.00 /  2.11         0.0011      0.12
    0.003     0.373       1.91 /  7.10         0.0434      1.09
    0.005     0.425       2.38 /  7.73         0.0438      0.93
    0.006     0.453       2.60 /  8.01         0.0436      0.85
    0.007     0.500       2.81 /  8.27         0.0432      0.78
    0.01      0.633       3.37 /  8.98         0.0417      0.58
    0.1       1.641       6.31 / 15.24         0.0142      0.81
    1         2.785      11.46 / 20.21         0.2270      6.84
    3         3.701      12.91 / 22.24         0.3140      9.56
    10        4.778      15.11 / 24.78         0.3500      8.03

An 8-tap filter cannot make the 0.0665 cycle/sample (10.3 MHz) transition
between fp and fsb (its transition width is ~1/8 cycle/sample), so any real
stopband weight buys rejection by drooping the passband edge.  Under the
requirement of passband ripple within about +-0.5 dB the largest weight that
meets it with some margin is ``DEFAULT_STOPBAND_WEIGHT = 0.006`` (0.45 dB
ripple, 2.6 dB rejection at the stopband edge, 8.0 dB on average; the same
to +-0.01 dB for 16..128 phases and 12..17 fractional bits).  Pass a larger
``stopband_weight`` if aliasing matters more than flatness.  The delay errors
are phase-delay errors, largest at the lowest passband frequencies, where
they correspond to tiny phase errors (see max_phase_error_deg).

Quantization.  Taps are rounded half-to-even to ``tap_frac`` fractional bits
and saturated to ``tap_bits`` signed bits.  With ``unity_dc`` (default) the
float design is already constrained to unit DC gain and each quantized row is
then corrected so that its sum is exactly ``2**tap_frac`` (a DC signal passes
bit-exactly at every phase): the integer difference (a few LSB) is applied
one LSB at a time, each time to the tap whose residual ``h*2**tap_frac - q``
points furthest in the needed direction (lowest index on ties), which keeps
every tap within 1 LSB of its float value.  If saturation makes the exact sum
unreachable the correction stops at the closest reachable sum.  Results rely
only on IEEE double arithmetic and libm sin/cos, so tables are reproducible.
"""

import math

from ..errors import ConfigError, as_int, need_int, need_number

N_TAPS = 8  # FIR taps per phase (the datapath's fixed structure, docs/fixed-point.md)
TAP_OFFSET = 3  # tap k multiplies x[m - TAP_OFFSET + k]

DEFAULT_STOPBAND_WEIGHT = 0.006

_OFFSETS = tuple(k - TAP_OFFSET for k in range(N_TAPS))


# ---------------------------------------------------------------- validation


def _rates(fs_in_hz, fs_out_hz, passband_fraction):
    """(fs_in_hz, fs_out_hz, passband_fraction) as checked Python numbers."""
    fs_in = need_int(fs_in_hz, "fs_in_hz", 1)
    fs_out = need_int(fs_out_hz, "fs_out_hz", 1, fs_in)
    return fs_in, fs_out, need_number(passband_fraction, "passband_fraction", 0, 1, lo_open=True, hi_open=True)


def _bands(fs_in_hz, fs_out_hz, passband_fraction):
    """(fp, fsb) in cycles per input sample; fsb is None when nothing aliases."""
    fp = passband_fraction * (fs_out_hz / 2) / fs_in_hz
    fsb = (fs_out_hz - passband_fraction * fs_out_hz / 2) / fs_in_hz
    return fp, (fsb if fsb < 0.5 else None)


# ---------------------------------------------------------------- LS design


def _cosint(u, f1, f2):
    """Integral of cos(2 pi f u) df over [f1, f2].

    Written as cos(mid) * sin(half-width) / (pi u) instead of a difference of
    two sines, so there is no cancellation when u is tiny (d close to an
    integer offset)."""
    if u == 0.0:
        return f2 - f1
    return math.cos(math.pi * (f1 + f2) * u) * math.sin(math.pi * (f2 - f1) * u) / (math.pi * u)


def _solve(a, b):
    """Solve a x = b by Gaussian elimination with partial pivoting (copies inputs)."""
    n = len(b)
    m = [list(row) + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(m[r][col]))
        if m[piv][col] == 0.0:
            raise ValueError("singular least-squares system")
        m[col], m[piv] = m[piv], m[col]
        for r in range(col + 1, n):
            f = m[r][col] / m[col][col]
            if f:
                for c in range(col, n + 1):
                    m[r][c] -= f * m[col][c]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        s = m[r][n] - sum(m[r][c] * x[c] for c in range(r + 1, n))
        x[r] = s / m[r][r]
    return x


def design_row(d, fs_in_hz, fs_out_hz, passband_fraction=0.9, stopband_weight=DEFAULT_STOPBAND_WEIGHT, unity_dc=True):
    """Float taps for fractional delay d in [0,1).

    Weighted least-squares fit of sum_k h_k exp(j 2 pi f o_k) to the ideal
    delay exp(j 2 pi f d) on [0, fp] and to 0 on [fsb, 1/2] (weight
    ``stopband_weight``); only the cosine integrals survive because the taps
    are real and the bands symmetric about f = 0.

    With ``unity_dc`` (default) the fit is constrained to sum(h) == 1.  The
    free LS optimum has a DC gain error of up to ~1 % at the default weight
    (3.5 % at w_stop = 0.1: the LS error is spread over the band and f = 0 is
    no exception), which is hundreds of LSBs at 16 fractional bits: far too
    much to fix by nudging rounded taps.  The constrained optimum (Lagrange multiplier, two solves with the same Q)
    costs almost nothing in ripple or rejection and leaves only rounding-level
    DC errors for ``design_table`` to correct."""
    d = need_number(d, "d", 0, 1, hi_open=True)
    fs_in_hz, fs_out_hz, passband_fraction = _rates(fs_in_hz, fs_out_hz, passband_fraction)
    stopband_weight = need_number(stopband_weight, "stopband_weight", 0)
    fp, fsb = _bands(fs_in_hz, fs_out_hz, passband_fraction)

    def c_total(u):
        c = _cosint(u, 0.0, fp)
        if fsb is not None:
            c += stopband_weight * _cosint(u, fsb, 0.5)
        return c

    # Q depends only on integer offset differences: compute each lag once, which
    # also makes Q exactly symmetric.
    lag = {u: c_total(float(u)) for u in range(N_TAPS)}
    q = [[lag[abs(ok - ol)] for ol in _OFFSETS] for ok in _OFFSETS]
    b = [_cosint(ok - d, 0.0, fp) for ok in _OFFSETS]
    h = _solve(q, b)
    if unity_dc:
        # minimise h'Qh - 2b'h s.t. 1'h = 1  ->  h = h0 + g (1 - 1'h0) / 1'g,  Q g = 1
        g = _solve(q, [1.0] * N_TAPS)
        lam = (1.0 - sum(h)) / sum(g)
        h = [x + lam * y for x, y in zip(h, g)]
    return h


# ---------------------------------------------------------------- quantization


def _quantize_row(h, tap_bits, tap_frac, unity_dc):
    lo, hi = -(1 << (tap_bits - 1)), (1 << (tap_bits - 1)) - 1
    scaled = [math.ldexp(x, tap_frac) for x in h]  # exact power-of-two scaling
    q = [min(hi, max(lo, round(s))) for s in scaled]  # round(): half-to-even
    diff = (1 << tap_frac) - sum(q) if unity_dc else 0
    if diff:
        step = 1 if diff > 0 else -1
        for k, c in enumerate(_dc_steps(q, scaled, lo, hi, step, abs(diff))):
            q[k] += step * c
    return tuple(q)


def _dc_steps(q, scaled, lo, hi, step, need):
    """How many unit steps (+1 or -1: `step`) each tap takes to move the row sum by `need`.

    The rule: one step at a time, to the tap with room whose residual (scaled - q) * step is
    largest, the lowest index on ties, until the sum is reached or every tap is saturated.  Each
    tap's residuals fall with every step it takes, so the steps taken are the `need` best of all
    (tap, j) units in the order (residual desc, tap asc); this counts them by bisection instead of
    taking them one by one (a saturating format can need billions of steps).
    """
    room = [hi - q[k] if step > 0 else q[k] - lo for k in range(N_TAPS)]
    if need >= sum(room):  # the target is out of reach: every tap saturates toward it
        return room

    def val(k, j):  # the residual of tap k after j steps, as the one-at-a-time rule computes it
        return (scaled[k] - (q[k] + j * step)) * step

    def before(i, v, k):  # units of tap i that come before a unit of value v of tap k (i != k), at most `need`
        lo_j, hi_j = 0, min(room[i], need)  # val(i, .) falls with j: bisect the first unit not before
        while lo_j < hi_j:
            mid = (lo_j + hi_j) // 2
            w = val(i, mid)
            if w > v or (w == v and i < k):
                lo_j = mid + 1
            else:
                hi_j = mid
        return lo_j

    def rank(k, j):  # units taken before unit (k, j); exact below `need` (all rank() is compared with)
        v = val(k, j)
        return j + sum(before(i, v, k) for i in range(N_TAPS) if i != k)

    counts = []
    for k in range(N_TAPS):
        lo_j, hi_j = 0, min(room[k], need)  # the number of units of tap k among the first `need`
        while lo_j < hi_j:
            mid = (lo_j + hi_j) // 2
            if rank(k, mid) < need:
                lo_j = mid + 1
            else:
                hi_j = mid
        counts.append(lo_j)
    return counts


def check_design(
    n_phases, tap_bits, tap_frac, fs_in_hz, fs_out_hz, passband_fraction, stopband_weight=DEFAULT_STOPBAND_WEIGHT
):
    """The arguments as Python numbers, in order; ConfigError (naming the argument and its value)
    where :func:`design_table` would refuse them."""
    n_phases = need_int(n_phases, "n_phases", 1)
    tap_bits = need_int(tap_bits, "tap_bits", 2, 32)
    tap_frac = need_int(tap_frac, "tap_frac", 0, tap_bits + 7)
    return (
        n_phases,
        tap_bits,
        tap_frac,
        *_rates(fs_in_hz, fs_out_hz, passband_fraction),
        need_number(stopband_weight, "stopband_weight", 0),
    )


def design_table(
    n_phases,
    tap_bits,
    tap_frac,
    fs_in_hz=155_000_000,
    fs_out_hz=103_000_000,
    passband_fraction=0.9,
    stopband_weight=DEFAULT_STOPBAND_WEIGHT,
    unity_dc=True,
):
    """n_phases rows of N_TAPS signed integer taps (tap_frac fractional bits). Row p realizes d = p / n_phases.

    Rows are rounded half-to-even and saturated to tap_bits; with ``unity_dc``
    (default) they come from the DC-constrained design and are corrected so
    each sums to exactly 2**tap_frac (see the module docstring).  With
    ``unity_dc=False`` the rows are the plain LS design, merely rounded."""
    n_phases, tap_bits, tap_frac, fs_in_hz, fs_out_hz, passband_fraction, stopband_weight = check_design(
        n_phases, tap_bits, tap_frac, fs_in_hz, fs_out_hz, passband_fraction, stopband_weight
    )
    return tuple(
        _quantize_row(
            design_row(p / n_phases, fs_in_hz, fs_out_hz, passband_fraction, stopband_weight, unity_dc),
            tap_bits,
            tap_frac,
            unity_dc,
        )
        for p in range(n_phases)
    )


# ---------------------------------------------------------------- figures of merit


def _response(h, f):
    """H(f) = sum_k h_k exp(j 2 pi f o_k)."""
    w = 2.0 * math.pi * f
    re = sum(x * math.cos(w * o) for x, o in zip(h, _OFFSETS))
    im = sum(x * math.sin(w * o) for x, o in zip(h, _OFFSETS))
    return complex(re, im)


def _grid(f1, f2, n):
    return [f1 + (f2 - f1) * i / (n - 1) for i in range(n)]


def _bits_signed(v):
    return (v if v >= 0 else -v - 1).bit_length() + 1


def table_report(table, tap_frac, fs_in_hz=155_000_000, fs_out_hz=103_000_000, passband_fraction=0.9, n_freq=256):
    """Figures of merit of a quantized table, evaluated on n_freq evenly spaced
    frequencies per band, band edges included.

    passband_ripple_db        max over phases / passband f of |20 log10 |H(f)||
    passband_edge_hz          fp at the input rate, in Hz
    stopband_edge_hz          fsb in Hz (None if nothing aliases)
    stopband_rejection_db     min over phases / stopband f of -20 log10 |H(f)| (None if no stopband)
    max_delay_error_samples   max over phases / passband f > 0 of |phase delay - d|,
                              computed as |arg(H(f) exp(-j 2 pi f d))| / (2 pi f) so no unwrapping is needed
    max_phase_error_deg       the same phase error arg(H(f) exp(-j 2 pi f d)) in degrees
                              (extra figure: the delay error divides it by a small f near DC)
    phase_grid_error_samples  1 / (2 n_phases): rounding of the wanted delay to the phase grid
    worst_delay_error_samples sum of the two above
    dc_gain_error             max over rows of |sum(h) / 2**tap_frac - 1|
    n_phases, tap_frac, tap_bits_used (two's-complement bits of the largest tap, sign included)
    """
    given = [tuple(r) for r in table]
    if not given:
        raise ConfigError("table must have at least one row, got 0")
    rows = [tuple(as_int(v) for v in r) for r in given]  # NumPy's integers too, as Python ints
    for i, r in enumerate(rows):
        if len(r) != N_TAPS or None in r:
            raise ConfigError(f"table row {i} must hold {N_TAPS} integers, got {given[i]!r}")
    tap_frac = need_int(tap_frac, "tap_frac", 0)
    fs_in_hz, fs_out_hz, passband_fraction = _rates(fs_in_hz, fs_out_hz, passband_fraction)
    n_freq = need_int(n_freq, "n_freq", 2)
    fp, fsb = _bands(fs_in_hz, fs_out_hz, passband_fraction)
    n_phases = len(rows)
    pass_f = _grid(0.0, fp, n_freq)
    stop_f = _grid(fsb, 0.5, n_freq) if fsb is not None else []

    def db(mag):
        return 20.0 * math.log10(mag) if mag > 0.0 else -math.inf

    ripple, reject, delay_err, phase_err, dc_err = 0.0, math.inf, 0.0, 0.0, 0.0
    for p, r in enumerate(rows):
        h = [math.ldexp(v, -tap_frac) for v in r]
        d = p / n_phases
        dc_err = max(dc_err, abs(math.ldexp(sum(r), -tap_frac) - 1.0))
        for f in pass_f:
            hf = _response(h, f)
            ripple = max(ripple, abs(db(abs(hf))))
            if f > 0.0:
                err = hf * complex(math.cos(2 * math.pi * f * d), -math.sin(2 * math.pi * f * d))
                phi = abs(math.atan2(err.imag, err.real))
                phase_err = max(phase_err, phi)
                delay_err = max(delay_err, phi / (2 * math.pi * f))
        for f in stop_f:
            reject = min(reject, -db(abs(_response(h, f))))

    grid_err = 1.0 / (2 * n_phases)
    return {
        "passband_ripple_db": ripple,
        "passband_edge_hz": fp * fs_in_hz,
        "stopband_edge_hz": fsb * fs_in_hz if fsb is not None else None,
        "stopband_rejection_db": reject if fsb is not None else None,
        "max_delay_error_samples": delay_err,
        "max_phase_error_deg": math.degrees(phase_err),
        "phase_grid_error_samples": grid_err,
        "worst_delay_error_samples": delay_err + grid_err,
        "dc_gain_error": dc_err,
        "n_phases": n_phases,
        "tap_frac": tap_frac,
        "tap_bits_used": max(_bits_signed(v) for r in rows for v in r),
    }
