"""The figures of one emulated LEO run (host.leo.run): null depth, in-band RFI, source gain, float model.

Measurements, all from DFTs over the measurement window (the last `window_ms` of the run; the
first `settle_ms` are skipped: filter history, and the source is periodic over the window so every
source line and every tone falls exactly on a DFT bin; no taper needed):

* RFI response per tone k: P_k = |X(f_k)|^2 - noise_k, X the beam's DFT (normalized by the window
  length) at the tone's bin and noise_k the mean |X|^2 of the guard bins beside it (bins 3 ... 39
  away: no source, no tone there), i.e. the coherent tone power with the noise floor's expectation
  removed.  Quoted relative to the beam maximum |a_k|^2 (N w)^2 (N antennas of weight w: the tone
  as it would come through the un-nulled beam pointed at it) and, for the null depth, relative to
  the un-nulled beam: depth = 10 log10(sum_in-band P_k(on) / sum_in-band P_k(off)).  Pols summed.
* Source gain: the least-squares complex gain of the beam against the known source waveform,
  G = sum_b X_b conj(R_b) / sum_b |R_b|^2 over the source's bins, R the source as the ideal aligned
  beam would deliver it; quoted as 20 log10 |G| / (N w): 0 dB is a perfect sum of N antennas.
* Float model: the same path with the ideal (unquantized, continuous) c_j(t) of host.model.streams at
  the exact set delays tau_j(t) (no registers, no FIR, no rounding), fed the same comb and source:
  H(f, t) = sum_j c_j(t) exp(-2 pi i [f tau_j(t) + (f_LO + f) D_j(t - tau_j(t))]), averaged over the
  window on a fine time grid (the DFT bin of a slowly modulated tone is the mean of its envelope).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.delays import bulk_delay_s, set_delay_s
from ..model.geometry import C_M_S
from ..model.sky import CelestialSource, PolarLeo
from ..model.streams import coefficients
from ..scenario import GUARD_BINS

FLOAT_TIMES = 64  # float-model time samples over the window
NOISE_BINS = (3, GUARD_BINS)  # guard bins [3, 40) either side of a tone: the noise floor estimate


def _leo_delay_at(leo: PolarLeo, enu, t_s) -> np.ndarray:
    """Near-field delay g_j of antenna j at times t_s[..., j] (any shape ending in N)."""
    t = np.asarray(t_s, dtype=float)
    e = leo.position_enu_m(t.ravel()).reshape(t.shape + (3,))
    r = np.broadcast_to(enu, t.shape + (3,))
    num = np.sum(r * r, axis=-1) - 2 * np.sum(e * r, axis=-1)
    return num / (np.linalg.norm(e - r, axis=-1) + np.linalg.norm(e, axis=-1)) / C_M_S


def _src_delay_at(src: CelestialSource, enu, t_s) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    s = src.direction_enu(t.ravel()).reshape(t.shape + (3,))
    return -np.sum(s * np.broadcast_to(enu, t.shape + (3,)), axis=-1) / C_M_S


def measure(prep, beams: np.ndarray, sat: dict, float_fig: dict | None = None) -> tuple[dict, dict]:
    """The figures of one emulated run: null depth, in-band RFI, source gain, fixed point and float model.

    Parameters
    ----------
    prep : host.leo.run.Prepared
        What was emulated.
    beams : ndarray
        (n_beams, n_total, 2) beam output codes, as :func:`emulate` returns them.
    sat : dict
        Saturation totals per requantization point, as :func:`emulate` returns them.
    float_fig : dict, optional
        :func:`float_model`'s result for this scenario, if already computed (it depends on the
        geometry alone, not on widths or update rate: host.sweep computes it once per input).

    Returns
    -------
    figures : dict
        What ``results.json`` holds (without timing and files).  The null in two references:
        ``null_re_max_db``, the nulled beam's in-band power re the beam maximum (the paper's
        reference: "nulls 50 dB below the synthetic beam maximum"), and ``null_depth_db``, re the
        un-nulled beam toward the LEO (the rejection the nulling adds: the first minus the
        un-nulled sidelobe).  ``fixed.null_depth_floor_limited`` says that the nulled residual lies
        below the noise floor of its bins: both figures are then the floor's
        (``fixed.null_re_max_floor_db``, ``fixed.null_floor_db``), upper bounds, not measurements.
    curves : dict
        Per-tone responses re beam max for the plot.
    """
    rs, cfg, array, leo, src, comb = prep.scenario, prep.config, prep.array, prep.leo, prep.source, prep.comb
    sc_on, sc_off = prep.tracking_on, prep.tracking_off
    n_w0, n_w, n_total = prep.n_w0, prep.n_w, prep.n_total
    fs_out = float(cfg.rates.fs_out_hz)
    window_s = n_w / fs_out
    n_ant = len(array)
    t0_s = sc_on.t0_s
    fx = measure_fixed(cfg, rs, beams, n_w0, n_w, comb, prep.src_bins, prep.src_spec, window_s, bulk_delay_s(array))
    fl = float_fig or float_model(rs, sc_on, sc_off, array, leo, src, comb, n_w0, n_w, fs_out)
    inband, norm = inband_and_max(prep)
    topo2 = cfg.topology

    def depth(p_on, p_ref, floor_on=None):
        # A residual below the measurement's noise floor is not measured: claim only the floor.
        resid = np.sum(p_on[inband]) if floor_on is None else max(np.sum(p_on[inband]), np.sum(floor_on[inband]))
        return 10 * math.log10(max(resid, 1e-30) / np.sum(p_ref[inband]))

    fig = {
        "scenario": rs.name,
        "array": rs.array,
        "antennas": n_ant,
        "pols": list(rs.pols),
        "paths": len(topo2.paths),
        "null_points": len(rs.null_band.frequencies_hz(1e-6)) if rs.null_points else None,
        "freq_hz": rs.freq_hz,
        "null_bandwidth_hz": rs.null_bandwidth_hz,
        "emulated_ms": n_total / fs_out * 1e3,
        "window_ms": rs.window_ms,
        "output_samples": n_total,
        "coeff_epochs": prep.n_epochs,
        "leo_elevation_deg": float(leo.elevation_deg(t0_s + (n_w0 + n_w / 2) / fs_out)[0]),
        "adc_clipped_components": prep.stimulus.clips,
        "saturation_total": {k: int(sum(v)) for k, v in sat.items()},
        "register_saturations": {b: s.saturations for b, s in prep.streams.items()},
        "fixed": {
            "null_re_max_db": depth(fx["p"][0], norm, fx["noise"][0]),
            "null_re_max_floor_db": depth(fx["noise"][0], norm),
            "null_depth_db": depth(fx["p"][0], fx["p"][1], fx["noise"][0]),
            "null_depth_floor_limited": bool(np.sum(fx["p"][0][inband]) < np.sum(fx["noise"][0][inband])),
            "null_floor_db": 10 * math.log10(np.sum(fx["noise"][0][inband]) / np.sum(fx["p"][1][inband])),
            "inband_on_re_max_db": 10 * math.log10(max(np.mean(fx["p"][0][inband] / norm[inband]), 1e-30)),
            "inband_off_re_max_db": 10 * math.log10(np.mean(fx["p"][1][inband] / norm[inband])),
            "worst_inband_on_re_max_db": 10 * math.log10(max(np.max(fx["p"][0][inband] / norm[inband]), 1e-30)),
            "noise_floor_re_max_db": 10 * math.log10(np.mean(fx["noise"][0][inband] / norm[inband])),
            "source_gain_on_db": fx["gain_db"][0],
            "source_gain_off_db": fx["gain_db"][1],
        },
        "float": {
            "null_re_max_db": depth(fl["p"][0], norm),
            "null_depth_db": depth(fl["p"][0], fl["p"][1]),
            "inband_on_re_max_db": 10 * math.log10(np.mean(fl["p"][0][inband] / norm[inband])),
            "inband_off_re_max_db": 10 * math.log10(np.mean(fl["p"][1][inband] / norm[inband])),
            "worst_inband_on_re_max_db": 10 * math.log10(np.max(fl["p"][0][inband] / norm[inband])),
            "source_gain_on_db": fl["gain_db"][0],
            "source_gain_off_db": fl["gain_db"][1],
        },
    }
    for k in ("fixed", "float"):
        fig[k]["null_cost_db"] = fig[k]["source_gain_on_db"] - fig[k]["source_gain_off_db"]
    curves = {
        "tone_hz": comb.freqs_hz,
        "inband": inband,
        "fixed_on": fx["p"][0] / norm,
        "fixed_off": fx["p"][1] / norm,
        "noise_on": fx["noise"][0] / norm,
        "float_on": fl["p"][0] / norm,
        "float_off": fl["p"][1] / norm,
        "dense_hz": fl["dense_hz"],
        "dense_on": fl["dense"][0],
        "dense_off": fl["dense"][1],
    }
    return fig, curves


def inband_and_max(prep) -> tuple[np.ndarray, np.ndarray]:
    """The comb's in-band tones (mask) and each tone's power through the beam maximum, pols summed:
    n_pols |a_k|^2 (N w)^2, N antennas of weight w (the tone as the un-nulled beam pointed at it
    would deliver it): the reference of every "re beam max" figure."""
    rs, comb = prep.scenario, prep.comb
    inband = np.abs(comb.freqs_hz) <= rs.null_bandwidth_hz / 2 + 1e-6
    norm = len(rs.pols) * (len(prep.array) * prep.tracking_on.weight_scale) ** 2 * np.abs(comb.amps) ** 2
    return inband, norm


def measure_fixed(cfg, rs, beams, n_w0, n_w, comb, src_bins, src_spec, window_s, t0_bulk_s):
    """Per beam (0 on, 1 off): tone powers P_k and noise floors (summed over pols), source gain in dB."""
    topo = cfg.topology
    scale = 2.0**-cfg.beam.format.frac
    tone_bins = np.rint(comb.freqs_hz * window_s).astype(int)
    off = np.concatenate([np.arange(-NOISE_BINS[1] + 1, -NOISE_BINS[0] + 1), np.arange(NOISE_BINS[0], NOISE_BINS[1])])
    t_w0 = n_w0 / cfg.rates.fs_out_hz
    f_b = src_bins / window_s
    n_ant = topo.n_antennas
    p = {0: np.zeros(len(tone_bins)), 1: np.zeros(len(tone_bins))}
    noise = {0: np.zeros(len(tone_bins)), 1: np.zeros(len(tone_bins))}
    gains = {0: [], 1: []}
    for pol in range(len(topo.pols)):
        ref = src_spec[pol] * np.exp(2j * np.pi * (f_b * (t_w0 - t0_bulk_s) - rs.freq_hz * t0_bulk_s))
        for b in (0, 1):
            z = beams[topo.beam_index(pol, 0, b), n_w0 : n_w0 + n_w]
            x = np.fft.fft((z[:, 0] + 1j * z[:, 1]) * scale) / n_w
            pw = np.abs(x) ** 2
            nz = np.mean(pw[(tone_bins[:, None] + off[None, :]) % n_w], axis=1)
            p[b] += pw[tone_bins % n_w] - nz
            noise[b] += nz
            xs = x[src_bins % n_w]
            g = np.sum(xs * ref.conj()) / np.sum(np.abs(ref) ** 2)
            gains[b].append(abs(g) / n_ant)
    return {"p": p, "noise": noise, "gain_db": {b: 20 * math.log10(np.mean(gains[b])) for b in (0, 1)}}


def float_model(rs, sc_on, sc_off, array, leo, src, comb, n_w0, n_w, fs_out, n_dense: int = 321):
    """Tone powers |a_k|^2 |<H(f_k, t)>|^2 (pols summed), the dense response re beam max, source gain."""
    n_pols = len(rs.pols)
    t_rel = (n_w0 + (np.arange(FLOAT_TIMES) + 0.5) * n_w / FLOAT_TIMES) / fs_out
    t_abs = sc_on.t0_s + t_rel
    t0_bulk = bulk_delay_s(array)
    tau = set_delay_s(array, src.direction_enu(t_abs), t0_bulk)  # (T, N) exact set delays
    t_arr = t_abs[:, None] - tau
    fib = array.fibre_delay_s[None, :]
    d_leo = _leo_delay_at(leo, array.enu_m, t_arr) + fib
    d_src = _src_delay_at(src, array.enu_m, t_arr) + fib
    ants = np.arange(len(array))
    n_ant = len(array)
    span = max(rs.tone_span_hz, 2 * rs.null_bandwidth_hz) / 2
    dense = np.linspace(-span, span, n_dense)
    out_p, out_d, gain = {}, {}, {}
    for b, sc in ((0, sc_on), (1, sc_off)):
        c = coefficients(sc, t_abs, ants, [(0, 0)], tau)[:, 0, :].astype(complex)  # (T, N)

        def mean_h(f_bb, d):
            ph = f_bb[:, None, None] * tau[None] + (rs.freq_hz + f_bb[:, None, None]) * d[None]
            ph = ph - np.rint(ph)
            return np.mean(np.sum(c[None] * np.exp(-2j * np.pi * ph), axis=-1), axis=-1)  # (F,)

        h = mean_h(comb.freqs_hz, d_leo)
        out_p[b] = n_pols * np.abs(comb.amps) ** 2 * np.abs(h) ** 2
        out_d[b] = np.abs(mean_h(dense, d_leo)) ** 2 / (n_ant * sc.weight_scale) ** 2
        gain[b] = 20 * math.log10(abs(mean_h(np.zeros(1), d_src)[0]) / (n_ant * sc.weight_scale))
    return {"p": out_p, "dense_hz": dense, "dense": out_d, "gain_db": gain}
