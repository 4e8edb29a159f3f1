"""The paper's analysis from this package's own simulations: coefficient time series, their
spectra and cutoff nu_max, the closed forms of Eqs. 1-3, 6, 8, 9, beam responses with errors,
data rates and stream fidelity.  host.paper turns these into figures and tables."""

from __future__ import annotations

import math

import numpy as np

from .delays import plane_wave_delay_s, set_delay_s, spherical_wave_delay_s
from .geometry import C_M_S, Array
from .sky import CelestialSource, PolarLeo, eq1_angular_rate_deg_s
from .weights import NullBand, beam_response, null_weights

FS_IN_HZ = 155e6
PHASE_STEP_DEG = 1.0  # the paper's digital phase accuracy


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
    """Ideal c_j(t) (T, N) tracking `source` (default zenith) and nulling `leo` (default 350 km)
    over the band, fringe term included; returns (c, Nulled)."""
    leo = PolarLeo() if leo is None else leo
    source = CelestialSource() if source is None else source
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


def nu_max_hz(c, rate_hz: float, fraction: float = 0.999) -> float:
    """The robust cutoff: median over antennas of the frequency enclosing `fraction` of |c_j| power."""
    f, p = power_spectrum(c, rate_hz)
    return float(np.median(enclosing_frequency_hz(f, p, fraction)))


def eq9_nu_hz(radius_m: float, freq_hz: float, leo: PolarLeo, el_deg: float) -> float:
    """Eq. 9: nu = 2 d f v sin^3(theta) / (c h)."""
    return 2 * radius_m * freq_hz * leo.speed_m_s / (C_M_S * leo.altitude_m) * math.sin(math.radians(el_deg)) ** 3


def equations_table(array: Array, leo: PolarLeo, f_max_hz: float = 11.2e9) -> list[dict]:
    """Eqs. 1-3, 6, 8, 9 for this geometry beside the paper's values (d = array radius)."""
    d, h, v = array.radius_m, leo.altitude_m, leo.speed_m_s
    w = 2 * math.pi * f_max_hz
    phi1, phi2, phi3 = w * d * v / (C_M_S * h), 2 * w * d * v**2 / (C_M_S * h**2), 6 * w * d * v**3 / (C_M_S * h**3)
    dphi = math.radians(PHASE_STEP_DEG)
    t_set = np.max(set_delay_s(array, np.array([[0.0, 0.0, 1.0]])))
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
        ("Eq. 9", "nu_max at zenith = 2 d f v / (c h)", eq9_nu_hz(d, f_max_hz, leo, 90.0), "Hz", 900),
        ("Eq. 9", "nu at 50 deg elevation", eq9_nu_hz(d, f_max_hz, leo, 50.0), "Hz", 600),
    ]
    return [{"equation": e, "quantity": q, "value": val, "unit": u, "paper": p} for e, q, val, u, p in rows]


def perturbed_response_db(
    w, dg, freqs_hz, phase_rms_deg: float = 0.0, amp_rms: float = 0.0, seed: int = 2, trials: int = 1
) -> np.ndarray:
    """Beam response (dB re the unperturbed response toward the source) with Gaussian phase and
    amplitude errors on the weights (Fig. 2); w (N,), dg (N,); mean power over `trials` draws."""
    rng = np.random.default_rng(seed)
    w = np.asarray(w)
    ref = abs(np.sum(w))
    err = (1 + amp_rms * rng.standard_normal((trials, len(w)))) * np.exp(
        1j * np.radians(phase_rms_deg) * rng.standard_normal((trials, len(w)))
    )
    resp = beam_response(w[None, :] * err, dg, freqs_hz)[:, 0, :]  # (trials, F)
    return 10 * np.log10(np.mean(np.abs(resp) ** 2, axis=0) / ref**2)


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


def stream_fidelity(
    array: Array,
    freq_hz: float,
    null_bandwidth_hz: float,
    t0_s: float,
    duration_s: float,
    update_hz: float,
    cfg,
    dense_hz: float = 32e3,
    n_freqs: int = 64,
) -> dict:
    """Piecewise-linear (endpoint-fitted, register-quantized) c_j against the ideal one at dense times:
    phase and amplitude errors and the worst null depth over the band and the interval."""
    from .streams import quantize

    leo, src = PolarLeo(), CelestialSource()
    n_up = max(1, round(dense_hz / update_hz))
    t_dense = t0_s + np.arange(round(duration_s * update_hz) * n_up + 1) / (update_hz * n_up)
    c, _ = coefficient_series(array, freq_hz, null_bandwidth_hz, t_dense, leo, src)
    sats: dict[str, int] = {}
    f0, f1 = cfg.coeff.c0_format, cfg.coeff.c1_format
    period = cfg.rates.fs_out_hz / update_hz  # output samples per epoch
    ends = c[::n_up]
    slope = (ends[1:] - ends[:-1]) / period
    q = lambda x, fmt: quantize(x, fmt, "fidelity", sats) * 2.0**-fmt.frac  # noqa: E731
    a0 = q(ends[:-1].real, f0) + 1j * q(ends[:-1].imag, f0)
    a1 = q(slope.real, f1) + 1j * q(slope.imag, f1)
    dn = (np.arange(n_up) * period / n_up)[None, :, None]
    lin = (a0[:, None, :] + a1[:, None, :] * dn).reshape(-1, c.shape[1])
    ideal = c[:-1]
    ratio = lin / ideal
    _, dg = pass_geometry(array, t_dense[:-1], leo, src)
    fr = np.linspace(freq_hz - null_bandwidth_hz / 2, freq_hz + null_bandwidth_hz / 2, n_freqs)
    # The fringe factor is common to the beam sum's phase reference only per antenna: undo it first.
    tau = set_delay_s(array, src.direction_enu(t_dense[:-1]))
    fringe = np.exp(-2j * np.pi * freq_hz * tau)
    resp = np.abs(beam_response((lin / fringe)[:, None, :], dg, fr)[:, 0, :])
    src_resp = np.abs(np.sum(ideal / fringe, axis=1))
    return {
        "update_hz": update_hz,
        "phase_rms_deg": float(np.degrees(np.sqrt(np.mean(np.angle(ratio) ** 2)))),
        "phase_max_deg": float(np.degrees(np.max(np.abs(np.angle(ratio))))),
        "amp_rms_pct": float(100 * np.sqrt(np.mean((np.abs(ratio) - 1) ** 2))),
        "null_depth_worst_db": float(20 * np.log10(np.max(resp / src_resp[:, None]))),
        "null_depth_median_db": float(20 * np.log10(np.median(np.max(resp, axis=1) / src_resp))),
        "saturations": sats.get("fidelity", 0),
    }
