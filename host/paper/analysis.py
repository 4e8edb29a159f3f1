"""The paper's analysis from this package's own simulations: coefficient time series, their
spectra and cutoff nu_max, the closed forms of Eqs. 1-3, 6, 8, 9, beam responses with errors
(statistics over draws), data rates and the null depth against the coefficient update rate.
host.paper.report turns these into figures and tables.

The paper's setting is every default here: the source fixed at zenith (:data:`ZENITH`; a sidereal
source is an argument away) and a 350 km polar LEO passing overhead.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.delays import plane_wave_delay_s, set_delay_s, spherical_wave_delay_s
from ..model.geometry import C_M_S, Array
from ..model.sky import CelestialSource, PolarLeo, eq1_angular_rate_deg_s
from ..model.weights import NullBand, beam_response, null_weights, phasor

FS_IN_HZ = 155e6
PHASE_STEP_DEG = 1.0  # the paper's digital phase accuracy
ZENITH = CelestialSource(sidereal=False)  # "the observation source is placed at telescope zenith"
# The spectrum's edge: the highest frequency within this many dB of the spectrum's peak.  Measured on
# the ATA-350 at 11.2 GHz, each antenna's edge then lies within -0.2 % and +2.1 % of the fringe of
# its longest baseline along the track (10-90 % of the antennas), for 0.5-2 s windows at 2-4 kHz;
# at 30 dB the tails of the lower lines decide it instead (a median 0.55-0.84 of that fringe).
EDGE_LEVEL_DB = 50.0
BEAM_CHUNK_ELEMENTS = 1 << 20  # complex elements of one (t, F, N) phasor block in update_rate_study


def pass_geometry(array: Array, t_s, leo: PolarLeo, source: CelestialSource):
    """(g_src (T, N), dg_leo (T, N)): the source's plane-wave delays and the LEO's residual delays."""
    g_src = plane_wave_delay_s(array.enu_m, source.direction_enu(t_s))
    return g_src, spherical_wave_delay_s(array.enu_m, leo.position_enu_m(t_s)) - g_src


def coefficient_series(
    array: Array,
    freq_hz: float,
    null_bandwidth_hz: float,
    t_s,
    leo: PolarLeo | None = None,
    source: CelestialSource | None = None,
    **band_kw,
):
    """Ideal coefficients c_j(t) tracking a source and nulling a LEO over a band, fringe term included.

    Parameters
    ----------
    array : Array
    freq_hz, null_bandwidth_hz : float
        Sky frequency (the LO, the null band's centre) and the null band's width.
    t_s : (T,) array_like
        Scenario times.
    leo : PolarLeo, optional
        Default a 350 km polar orbit.
    source : CelestialSource, optional
        Default :data:`ZENITH`, fixed (the paper's).
    **band_kw
        Further :class:`host.model.weights.NullBand` fields (``n_points``, ``method``, ``depth_db``, ...).

    Returns
    -------
    c : (T, N) complex ndarray
    nulled : host.model.weights.Nulled
    """
    leo = PolarLeo() if leo is None else leo
    source = ZENITH if source is None else source
    t_s = np.asarray(t_s, dtype=float)
    _g_src, dg = pass_geometry(array, t_s, leo, source)
    nl = null_weights(np.ones((1, len(array))), dg, NullBand(freq_hz, null_bandwidth_hz, **band_kw))
    tau = set_delay_s(array, source.direction_enu(t_s))
    return nl.weights[:, 0, :] * np.exp(-2j * np.pi * freq_hz * tau), nl


def power_spectrum(x, rate_hz: float):
    """(freqs (F,), power (F, N)) of each column, mean and linear trend removed, Hann window."""
    y = np.asarray(x).reshape(len(x), -1)
    design = np.column_stack([np.ones(len(y)), np.arange(len(y))])
    y = (y - design @ np.linalg.lstsq(design, y, rcond=None)[0]) * np.hanning(len(y))[:, None]
    spec = np.fft.fftshift(np.abs(np.fft.fft(y, axis=0)) ** 2, axes=0)
    return np.fft.fftshift(np.fft.fftfreq(len(x), 1.0 / rate_hz)), spec


def enclosing_frequency_hz(freqs, power, fraction: float = 0.999) -> np.ndarray:
    """Per column: the smallest |nu| such that |f| <= nu holds `fraction` of the power."""
    order = np.argsort(np.abs(freqs), kind="stable")
    cum = np.cumsum(power[order], axis=0)
    k = np.argmax(cum >= fraction * cum[-1], axis=0)
    return np.abs(freqs[order])[k]


def edge_frequency_hz(freqs, power, level_db: float = EDGE_LEVEL_DB) -> np.ndarray:
    """Per column: the spectrum's edge, as the paper reads Fig. 4.

    Parameters
    ----------
    freqs : (F,) ndarray
    power : (F, N) ndarray
        From :func:`power_spectrum`.
    level_db : float
        The edge is the highest |f| at which the power is within `level_db` of the column's peak.

    Returns
    -------
    (N,) ndarray of Hz
    """
    above = power >= np.max(power, axis=0) * 10 ** (-level_db / 10)
    return np.max(np.where(above, np.abs(freqs)[:, None], 0.0), axis=0)


def nu_max_hz(c, rate_hz: float, fraction: float = 0.999) -> float:
    """The robust cutoff: median over antennas of the frequency enclosing `fraction` of |c_j| power."""
    f, p = power_spectrum(c, rate_hz)
    return float(np.median(enclosing_frequency_hz(f, p, fraction)))


def track_half_extent_m(array: Array) -> float:
    """Half the array's extent along the LEO's track (north-south for host.model.sky.PolarLeo): Eq. 9's d.

    The fastest fringe in c_j is that of the antenna pair farthest apart along the track, whose
    residual delays change at (separation) x (the LEO's angular rate) x sin(elevation) / c.

    Parameters
    ----------
    array : Array

    Returns
    -------
    float, m
    """
    north = array.enu_m[:, 1]
    return float(north.max() - north.min()) / 2


def track_fringe_hz(array: Array, freq_hz: float, leo: PolarLeo, el_deg: float) -> np.ndarray:
    """The fastest fringe each antenna's coefficient carries: where its spectrum should end.

    Parameters
    ----------
    array : Array
    freq_hz : float
    leo : PolarLeo
    el_deg : float
        The LEO's elevation.

    Returns
    -------
    (N,) ndarray, Hz
        f theta_dot sin(theta) max_m |n_j - n_m| / c, with the exact angular rate and n the
        positions along the track: Eq. 9 with 2 d = antenna j's longest baseline along the track.
    """
    north = array.enu_m[:, 1]
    reach = np.maximum(north.max() - north, north - north.min())
    return reach * eq9_nu_hz(0.5, freq_hz, leo, el_deg, exact=True)  # Eq. 9 is linear in 2 d


def eq9_nu_hz(d_m: float, freq_hz: float, leo: PolarLeo, el_deg: float, exact: bool = False) -> float:
    """Eq. 9: nu = 2 d f theta_dot sin(theta) / c.

    Parameters
    ----------
    d_m : float
        Half the longest baseline along the track (the paper takes the array radius, 500 m).
    freq_hz : float
    leo : PolarLeo
    el_deg : float
        The LEO's elevation theta.
    exact : bool
        theta_dot of the spherical-Earth orbit (|v_perp| / range) instead of the paper's flat-Earth
        (v / h) sin^2(theta), which makes Eq. 9 the paper's 2 d f v sin^3(theta) / (c h).

    Returns
    -------
    float, Hz
    """
    if exact:
        rate_deg_s = float(leo.angular_rate_deg_s(leo.time_at_elevation_s(el_deg))[0])
    else:
        rate_deg_s = float(eq1_angular_rate_deg_s(leo.altitude_m, el_deg, leo.speed_m_s))
    return 2 * d_m * freq_hz * math.radians(rate_deg_s) * math.sin(math.radians(el_deg)) / C_M_S


def equations_table(array: Array, leo: PolarLeo, f_max_hz: float = 11.2e9) -> list[dict]:
    """Eqs. 1-3, 6, 8, 9 for this geometry beside the paper's values (d = array radius, except where
    Eq. 9 says the half extent along the track)."""
    d, h, v = array.radius_m, leo.altitude_m, leo.speed_m_s
    d_track = track_half_extent_m(array)
    w = 2 * math.pi * f_max_hz
    phi1, phi2, phi3 = w * d * v / (C_M_S * h), 2 * w * d * v**2 / (C_M_S * h**2), 6 * w * d * v**3 / (C_M_S * h**3)
    dphi = math.radians(PHASE_STEP_DEG)
    t_set = np.max(set_delay_s(array, np.array([[0.0, 0.0, 1.0]])))
    nu = lambda d_m, el, exact=False: eq9_nu_hz(d_m, f_max_hz, leo, el, exact)  # noqa: E731
    rows = [
        ("Eq. 1", "LEO speed v = sqrt(GM / r)", v, "m/s", 8e3),
        ("Eq. 1", "max angular rate v / h (flat Earth)", float(eq1_angular_rate_deg_s(h, 90.0)), "deg/s", 1.3),
        ("Eq. 1", "max angular rate, this orbit (exact)", float(leo.angular_rate_deg_s(0.0)[0]), "deg/s", 1.3),
        ("Eq. 2", "tau_max = d / c", d / C_M_S, "s", 1.6e-6),
        ("Eq. 3", "tau_max ~ 4 d / c", 4 * d / C_M_S * FS_IN_HZ, "samples", 1000),
        ("Eq. 3", "largest set delay, this array and fibres", float(t_set) * FS_IN_HZ, "samples", 1000),
        ("Eq. 3", "tau_dot_max = d v / (c h)", d * v / (C_M_S * h) * FS_IN_HZ, "samples/s", 6),
        ("Eq. 6", "phi_max = 2 pi f d / c", w * d / C_M_S, "rad", 1e5),
        ("Eq. 6", "phi_dot_max", phi1, "rad/s", 3e3),
        ("Eq. 6", "phi_ddot_max", phi2, "rad/s^2", 100),
        ("Eq. 6", "phi_dddot_max", phi3, "rad/s^3", 10),
        ("Eq. 8", "t_max, 1 term (1 deg)", dphi / phi1, "s", 7e-6),
        ("Eq. 8", "t_max, 2 terms", math.sqrt(2 * dphi / phi2), "s", 2e-2),
        ("Eq. 8", "t_max, 3 terms", (6 * dphi / phi3) ** (1 / 3), "s", 0.2),
        ("Eq. 9", "nu_max at zenith, d = radius, flat Earth", nu(d, 90.0), "Hz", 900),
        ("Eq. 9", "nu at 50 deg, d = radius, flat Earth", nu(d, 50.0), "Hz", 600),
        ("Eq. 9", "nu at 50 deg, d = half extent along the track, flat Earth", nu(d_track, 50.0), "Hz", 600),
        ("Eq. 9", "nu at 50 deg, d = half extent along the track, exact rate", nu(d_track, 50.0, True), "Hz", 600),
    ]
    return [{"equation": e, "quantity": q, "value": val, "unit": u, "paper": p} for e, q, val, u, p in rows]


def perturbed_responses(
    w, dg, freqs_hz, phase_rms_deg: float = 0.0, amp_rms: float = 0.0, trials: int = 1, seed: int = 2
) -> np.ndarray:
    """Beam responses with Gaussian phase and amplitude errors on the weights (Fig. 2), one per draw.

    Parameters
    ----------
    w : (N,) complex array_like
        The nulled weights.
    dg : (N,) array_like
        The emitter's residual delays, s.
    freqs_hz : (F,) array_like
    phase_rms_deg, amp_rms : float
        RMS of the phase error (deg) and of the fractional amplitude error: weight j becomes
        w_j (1 + amp_rms x_j) exp(i phase_rms y_j), x and y standard normal.
    trials : int
        Independent draws.
    seed : int

    Returns
    -------
    (trials, F) complex ndarray
        B(f) of each draw re the unperturbed response toward the source, sum(w): power in dB re
        the beam maximum is 20 log10 |.|.
    """
    rng = np.random.default_rng(seed)
    w = np.asarray(w)
    err = (1 + amp_rms * rng.standard_normal((trials, len(w)))) * np.exp(
        1j * np.radians(phase_rms_deg) * rng.standard_normal((trials, len(w)))
    )
    # One time, the draws as beams: beam_response gives (1, trials, F).
    return beam_response(w[None, :] * err, dg, freqs_hz)[0] / np.sum(w)


def error_variance(phase_rms_deg: float, amp_rms: float) -> float:
    """E|e - 1|^2 of one weight's error factor e (see :func:`perturbed_responses`).

    Parameters
    ----------
    phase_rms_deg, amp_rms : float

    Returns
    -------
    float
        2 (1 - exp(-p^2 / 2)) + a^2, p the phase rms in rad, a the amplitude rms: p^2 + a^2 (the
        sigma^2 of sigma^2 / N) to 0.2 % at 5 deg.
    """
    p = math.radians(phase_rms_deg)
    return 2 * (1 - math.exp(-(p**2) / 2)) + amp_rms**2


def draw_statistics(resp, ideal, inband) -> dict:
    """Fig. 2's statistics over the draws and the null band.

    Parameters
    ----------
    resp : (D, F) complex ndarray
        :func:`perturbed_responses`, D draws.
    ideal : (F,) complex ndarray
        The unperturbed response, same normalization.
    inband : (F,) bool ndarray
        The null band.

    Returns
    -------
    dict
        ``draws``; ``worst_of_mean_db``: the worst in band of the mean power over draws (the figure's
        line); ``mean_db``: the power averaged over draws and band; ``draw_mean_db`` and
        ``draw_worst_db``: the 10th, 50th, 90th percentiles over draws of each draw's band-mean and
        worst in-band power (the spread); ``error_db``: what the errors add, the mean over draws and
        band of |B - B_ideal|^2, and ``error_stderr_db`` its standard error from the spread over
        draws; ``ideal_mean_db``; ``limited_by``: "errors" where they add 10x the ideal null's power
        or more, "ideal null" where they add less than it, else "both".  Powers in dB re the beam
        maximum.
    """
    db = lambda x: 10 * np.log10(x)  # noqa: E731
    p = np.abs(resp[:, inband]) ** 2
    err = np.mean(np.abs(resp[:, inband] - ideal[inband]) ** 2, axis=1)  # per draw
    ideal_mean = float(np.mean(np.abs(ideal[inband]) ** 2))
    stderr = float(np.std(err, ddof=1) / math.sqrt(len(err))) if len(err) > 1 else math.inf
    ratio = float(np.mean(err)) / ideal_mean
    return {
        "draws": len(resp),
        "worst_of_mean_db": float(db(np.max(np.mean(p, axis=0)))),
        "mean_db": float(db(np.mean(p))),
        "draw_mean_db": [float(x) for x in db(np.percentile(np.mean(p, axis=1), (10, 50, 90)))],
        "draw_worst_db": [float(x) for x in db(np.percentile(np.max(p, axis=1), (10, 50, 90)))],
        "error_db": float(db(np.mean(err))),
        "error_stderr_db": float(db(1 + stderr / np.mean(err))),
        "ideal_mean_db": float(db(ideal_mean)),
        "limited_by": "errors" if ratio >= 10 else "ideal null" if ratio < 1 else "both",
    }


def data_rates(phi_dot_rad_s: float, n_paths_paper: int, n_paths_config: int, cfg) -> dict:
    """Direct phi(t) at 1 deg (updates at phi_dot / 1 deg, 8 bits as in the paper) vs the linear model
    at the configured epoch rate and register widths."""
    c = cfg.coeff
    epoch_hz = cfg.rates.fs_out_hz / cfg.rates.coeff_period_samples
    direct = phi_dot_rad_s / math.radians(PHASE_STEP_DEG) * 8
    linear = epoch_hz * (2 * c.reg_bits + 2 * c.slope_bits)
    return {
        "direct_phi_bit_s_per_path": direct,
        "direct_phi_aggregate_bit_s": direct * n_paths_paper,
        "linear_model_bit_s_per_path": linear,
        "linear_model_aggregate_bit_s_paper_paths": linear * n_paths_paper,
        "linear_model_aggregate_bit_s_config_paths": linear * n_paths_config,
        "paper_paths": n_paths_paper,
        "config_paths": n_paths_config,
        "paper_direct_bit_s_per_path": 1.6e6,
        "paper_direct_aggregate_bit_s": 9e9,
    }


def update_rate_study(
    array: Array,
    freq_hz: float,
    null_bandwidth_hz: float,
    t0_s: float,
    duration_s: float,
    update_rates_hz,
    cfg,
    leo: PolarLeo | None = None,
    source: CelestialSource | None = None,
    dense_hz: float = 32e3,
    n_freqs: int = 64,
    floor_margin_db: float = 1.0,
) -> list[dict]:
    """Null depth against the coefficient update rate: one term (hold) and two (a0 + a1 t), in float
    and from the register codes, against the ideal coefficients at dense times.

    At each update k (times t_k = t0 + k / rate) the stream loads a0 = c(t_k) and, with two terms,
    the slope a1 = (c(t_{k+1}) - c(t_k)) / P per output sample (P = fs_out / rate: the endpoint fit
    of host.model.streams); one term holds c(t_k) until the next update.  "quantized" rounds a0 to
    coeff.c0_format and a1 to c1_format (saturating, counted) and evaluates a0 + a1 n in float: the
    register formats, not the datapath's own rounding (ifproc sweep measures that).  Each epoch is
    evaluated at dense_hz / rate points and at its end, just before the next load, where the hold's
    error peaks.

    Parameters
    ----------
    array : Array
    freq_hz, null_bandwidth_hz : float
        Sky frequency and null band (points and method: host.model.weights.NullBand's defaults).
    t0_s, duration_s : float
        The interval; duration_s x rate must be a whole number of epochs for every rate.
    update_rates_hz : iterable of float
        Each must divide dense_hz.
    cfg : ifproc.Config
        Register formats (cfg.coeff) and the output rate (cfg.rates.fs_out_hz).
    leo, source : optional
        Default a 350 km polar LEO and :data:`ZENITH`.
    dense_hz : float
        Rate of the ideal reference series.
    n_freqs : int
        Frequencies across the null band.
    floor_margin_db : float
        A case whose worst null is within this of the ideal coefficients' worst is marked
        ``floor_limited``: the update model does not set it.

    Returns
    -------
    list of dict
        One row per (rate, terms, registers): ``null_worst_db`` (worst over time and band),
        ``null_mean_db`` (power mean over time and band), both in dB re the ideal response toward
        the source; ``floor_worst_db``, ``floor_mean_db`` (the ideal coefficients: the regularized
        null itself); ``floor_limited``; ``phase_rms_deg``, ``phase_max_deg``, ``amp_rms_pct`` of
        c_model / c_ideal; ``saturations``.

    Raises
    ------
    ValueError
        If a rate does not divide dense_hz or the interval is not a whole number of its epochs.
    """
    from ..model.streams import quantize

    leo = PolarLeo() if leo is None else leo
    source = ZENITH if source is None else source
    rates = [float(u) for u in update_rates_hz]
    for u in rates:
        if abs(dense_hz / u - round(dense_hz / u)) > 1e-9 or abs(duration_s * u - round(duration_s * u)) > 1e-9:
            raise ValueError(
                f"update_rates_hz: {u:g} Hz must divide dense_hz ({dense_hz:g}) and fit a whole number "
                f"of epochs in duration_s ({duration_s:g} s)"
            )
    t = t0_s + np.arange(round(duration_s * dense_hz) + 1) / dense_hz
    _, dg = pass_geometry(array, t, leo, source)
    # complex64 work: its rounding (~1e-7 of |c|) sits ~150 dB below the beam maximum, far under any
    # null here, and halves the phasor and product traffic.
    nl = null_weights(np.ones((1, len(array))), dg, NullBand(freq_hz, null_bandwidth_hz), dtype=np.complex64)
    fringe = phasor(-freq_hz * set_delay_s(array, source.direction_enu(t)), np.complex64)
    c = nl.weights[:, 0, :] * fringe  # as coefficient_series, in complex64
    src_resp = np.abs(np.sum(nl.weights[:, 0, :], axis=1))  # toward the source the residual delays are 0
    fr = np.linspace(freq_hz - null_bandwidth_hz / 2, freq_hz + null_bandwidth_hz / 2, n_freqs)
    f0, f1 = cfg.coeff.c0_format, cfg.coeff.c1_format

    sats: dict[str, int] = {}

    def registers(x, fmt, key):  # the values the codes of fmt stand for, saturations counted under key
        re, im = (quantize(part, fmt, key, sats) * 2.0**-fmt.frac for part in (x.real, x.imag))
        return (re + 1j * im).astype(np.complex64)

    cases = []
    for u in rates:
        m = round(dense_hz / u)  # dense samples per epoch
        period = cfg.rates.fs_out_hz / u  # output samples per epoch (P)
        ends = c[::m]
        for terms in (1, 2):
            slope = (ends[1:] - ends[:-1]) / period if terms == 2 else np.zeros_like(ends[1:])
            for regs in ("float", "quantized"):
                key = f"{u:g} Hz, {terms} terms"
                a0, a1 = ends[:-1], slope
                if regs == "quantized":
                    a0, a1 = registers(a0, f0, key), registers(a1, f1, key)
                cases.append(
                    {"rate_hz": u, "m": m, "period_samples": period, "terms": terms, "regs": regs, "a0": a0, "a1": a1}
                )
    # The band mean is a trapezoid integral: the hold's error crowds at the band edges (the LEO's
    # motion shifts the nulled band by f tan(theta) dtheta), and counting the edge frequencies in
    # full would move the mean with n_freqs (by 5 dB from 32 to 256 frequencies, measured).
    trapezoid = np.full(len(fr), 1.0 / (len(fr) - 1))
    trapezoid[[0, -1]] /= 2
    stats = [_Depth(trapezoid) for _ in range(len(cases) + 1)]  # the last: the ideal coefficients
    errs = [_Ratio() for _ in cases]

    # Every dense time: inside the epochs (all but the last time), and at each epoch's end, just
    # before the next load, the previous epoch's model at its full length: there the hold's error
    # peaks.  The ends of every rate are multiples of the smallest epoch's dense length.
    m_min, last = min(cs["m"] for cs in cases), len(t) - 1
    step = max(1, BEAM_CHUNK_ELEMENTS // (len(fr) * len(array)))
    for lo in range(0, len(t), step):
        rows = np.arange(lo, min(lo + step, len(t)))
        a = _band_phasors(dg[rows], fr)
        inside, ends = rows < last, (rows >= m_min) & (rows % m_min == 0)
        r_in, r_end = rows[inside], rows[ends]
        models = [_model(cs, r_in // cs["m"], r_in % cs["m"]) for cs in cases]
        p = _power(a[inside], [*models, c[r_in]], fringe[r_in], src_resp[r_in])
        for k, s in enumerate(stats):
            s.add(p[..., k], inside=True)
        for model, e in zip(models, errs):
            e.add(model / c[r_in], inside=True)
        if len(r_end):
            # (r - 1) // m: the epoch that ends at r where m divides r, else the one r lies in.
            epochs = [(r_end - 1) // cs["m"] for cs in cases]
            models = [_model(cs, ep, r_end - ep * cs["m"]) for cs, ep in zip(cases, epochs)]
            p = _power(a[ends], models, fringe[r_end], src_resp[r_end])
            for k, (cs, model) in enumerate(zip(cases, models)):
                stats[k].add(p[..., k], inside=False)
                errs[k].add((model / c[r_end])[r_end % cs["m"] == 0], inside=False)
    floor = stats[-1]
    return [
        {
            "array": f"ATA-{len(array)}",
            "freq_hz": freq_hz,
            "null_bandwidth_hz": null_bandwidth_hz,
            "null_points": len(nl.freqs_hz),
            "update_hz": cs["rate_hz"],
            "terms": cs["terms"],
            "registers": cs["regs"],
            "null_worst_db": s.worst_db,
            "null_mean_db": s.mean_db,
            "floor_worst_db": floor.worst_db,
            "floor_mean_db": floor.mean_db,
            "floor_limited": s.worst_db < floor.worst_db + floor_margin_db,
            **e.summary(),
            "saturations": sats.get(f"{cs['rate_hz']:g} Hz, {cs['terms']} terms", 0)
            if cs["regs"] == "quantized"
            else 0,
        }
        for cs, s, e in zip(cases, stats, errs)
    ]


def _model(case: dict, epoch, sub) -> np.ndarray:
    """a0 + a1 n of `case` (t, N): per dense time, its epoch and the dense samples since that load."""
    dn = sub * (case["period_samples"] / case["m"])  # output samples since the load
    return case["a0"][epoch] + case["a1"][epoch] * dn[:, None].astype(np.float32)


def _band_phasors(dg, freqs_hz) -> np.ndarray:
    """exp(-2 pi i f_k dg) (t, F, N) for equispaced f_k, by recurrence in k: one complex64 multiply
    per element instead of a sin and a cos.  The recurrence's rounding grows to ~F x 6e-8 of |a|,
    ~135 dB below the beam maximum for F = 64, N = 42: far under every null it measures."""
    a = np.empty((len(dg), len(freqs_hz), dg.shape[1]), np.complex64)
    a[:, 0] = phasor(-freqs_hz[0] * dg, np.complex64)
    if len(freqs_hz) > 1:
        z = phasor(-(freqs_hz[1] - freqs_hz[0]) * dg, np.complex64)
        for k in range(1, len(freqs_hz)):
            np.multiply(a[:, k - 1], z, out=a[:, k])
    return a


def _power(a, coefficients, fringe, src_resp) -> np.ndarray:
    """|B|^2 re the source (t, F, C) of C coefficient sets (each (t, N)), fringe term undone."""
    w = np.stack([x / fringe for x in coefficients], axis=-1)
    return np.abs(a @ w) ** 2 / src_resp[:, None, None] ** 2


class _Depth:
    """Running worst and mean of |B|^2 re the source (t, F): the mean over the uniform inside times,
    with `band_weights` (F,) summing to 1 across the band."""

    def __init__(self, band_weights) -> None:
        self.band_weights = band_weights
        self.worst, self.total, self.count = 0.0, 0.0, 0

    def add(self, p, inside: bool) -> None:
        self.worst = max(self.worst, float(np.max(p)))
        if inside:
            self.total += float(np.sum(p @ self.band_weights))
            self.count += len(p)

    @property
    def worst_db(self) -> float:
        return 10 * math.log10(self.worst)

    @property
    def mean_db(self) -> float:
        return 10 * math.log10(self.total / self.count)


class _Ratio:
    """Running phase and amplitude errors of c_model / c_ideal (RMS over the inside samples)."""

    def __init__(self) -> None:
        self.phase2, self.phase_max, self.amp2, self.count = 0.0, 0.0, 0.0, 0

    def add(self, ratio, inside: bool) -> None:
        if ratio.size == 0:
            return
        ph = np.angle(ratio)
        self.phase_max = max(self.phase_max, float(np.max(np.abs(ph))))
        if inside:  # the RMS over the uniform samples only
            self.phase2 += float(np.sum(ph**2))
            self.amp2 += float(np.sum((np.abs(ratio) - 1) ** 2))
            self.count += ratio.size

    def summary(self) -> dict:
        return {
            "phase_rms_deg": math.degrees(math.sqrt(self.phase2 / self.count)),
            "phase_max_deg": math.degrees(self.phase_max),
            "amp_rms_pct": 100 * math.sqrt(self.amp2 / self.count),
        }
