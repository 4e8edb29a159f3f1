"""The figures of one emulated LEO run (host.leo.run): null depth, in-band RFI, source gain, float model.

Measurements, all from DFTs over the measurement window (the last `window_ms` of the run; the
first `settle_ms` are skipped: filter history, and the source is periodic over the window so every
source line and every tone falls exactly on a DFT bin; no taper needed):

* RFI response per tone k: the tone's power through the beam, P_k = sum_{o in B} |X(f_k + o/T)|^2
  - |B| noise_k, X the beam's DFT (normalized by the window length T) and noise_k the mean |X|^2 of
  the noise bins beside the tone (beyond B, within host.scenario.guard_bins: no source, no tone
  there), i.e. the tone's power with the noise floor's expectation removed.  B (:func:`tone_bins`)
  holds the bins a moving LEO and piecewise-linear coefficients spread the tone into: its fringe
  spread, +-S bins with S = ceil(nu_max T - 0.1) for the fastest fringe nu_max of the LEO against
  the tracked source on any antenna at the comb's highest sky frequency (:func:`fringe_rate_hz`),
  around the tone and around each of its first :data:`UPDATE_HARMONICS` coefficient-update
  sidebands f_k +- h f_update.  A single bin (|mean H|^2) would lose the power that the fringe
  rotation and the update-rate error put beside it: 2-5 dB on paper-11ghz in an 8 ms window at
  250 Hz updates.  Quoted relative to the beam maximum |a_k|^2 (N w)^2 (N antennas of weight w:
  the tone as it would come through the un-nulled beam pointed at it) and, for the null depth,
  relative to the un-nulled beam: depth = 10 log10(sum_in-band P_k(on) / sum_in-band P_k(off)).
  Pols summed.
* Resolution floor: :data:`FLOOR_SIGMAS` standard deviations of the noise-subtracted in-band sum
  (each bin's noise power is exponentially distributed: var = |B| noise_k^2 (1 + |B|/M) per tone, M
  noise bins).  A residual below it is not measured: the figure is the floor, an upper bound
  (``null_depth_floor_limited``).
* Source gain: the least-squares complex gain of the beam against the known source waveform,
  G = sum_b X_b conj(R_b) / sum_b |R_b|^2 over the source's bins, R the source as the ideal aligned
  beam would deliver it; quoted as 20 log10 |G| / (N w): 0 dB is a perfect sum of N antennas.
* Float model: the same path with the ideal (unquantized, continuous) c_j(t) of host.model.streams at
  the exact set delays tau_j(t) (no registers, no FIR, no rounding), fed the same comb and source:
  H(f, t) = sum_j c_j(t) exp(-2 pi i [f tau_j(t) + (f_LO + f) D_j(t - tau_j(t))]); a tone's power is
  the window's mean of |H(f_k, t)|^2 on a fine time grid (the power the bins B hold), the source
  gain the mean of H(0, t) (its lines are the window's bins).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.delays import bulk_delay_s, set_delay_s
from ..model.geometry import C_M_S
from ..model.sky import CelestialSource, PolarLeo
from ..model.streams import coefficients
from ..scenario import guard_bins

FLOAT_TIMES = 64  # float-model time samples over the window
UPDATE_HARMONICS = 2  # coefficient-update sidebands counted either side of a tone (h = 1, 2)
FLOOR_SIGMAS = 3.0  # the resolution floor, in standard deviations of the noise-subtracted sum
NOISE_GAP_BINS = 3  # bins left out between a tone's power bins and its noise bins (leakage)
MIN_NOISE_BINS = 8  # noise bins each side of a tone, at least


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


def fringe_rate_hz(prep) -> float:
    """The fastest fringe of the LEO against the tracked source, |d/dt (f_hi (D_j - E_j))| in Hz, over
    the antennas and the window (its start, middle and end), at the comb's highest sky frequency
    f_hi: how fast a tone's response through any beam can rotate (the fibre delays cancel)."""
    rs, fs_out = prep.scenario, float(prep.config.rates.fs_out_hz)
    t_s = prep.tracking_on.t0_s + (prep.n_w0 + np.array([0.0, 0.5, 1.0]) * prep.n_w) / fs_out
    dt_s = 1e-6
    enu = prep.array.enu_m
    t = np.stack([t_s - dt_s, t_s + dt_s])[..., None] + np.zeros(len(enu))  # (2, 3, N)
    d = _leo_delay_at(prep.leo, enu, t) - _src_delay_at(prep.source, enu, t)
    f_hi = abs(rs.freq_hz) + rs.tone_span_hz / 2
    return float(np.max(np.abs(d[1] - d[0])) / (2 * dt_s) * f_hi)


@dataclass(frozen=True)
class ToneBins:
    """The DFT bins of one tone's power and of its noise estimate, as offsets from the tone's bin."""

    power: np.ndarray  # offsets counted as the tone's power (B)
    noise: np.ndarray  # offsets whose mean power is the noise estimate (M bins)
    fringe_hz: float  # fastest fringe (fringe_rate_hz)
    fringe_bins: int  # S: the fringe spread counted either side of the tone and each sideband
    update_hz: float  # coefficient update rate
    harmonics: int  # update sidebands counted either side (UPDATE_HARMONICS, fewer where they do not fit)
    fringe_fits: bool  # False: the fringe spread is wider than the guard bins allow (the power is low)

    def describe(self) -> dict:
        return {
            "bins_per_tone": len(self.power),
            "noise_bins_per_tone": len(self.noise),
            "fringe_hz": self.fringe_hz,
            "fringe_bins": self.fringe_bins,
            "update_hz": self.update_hz,
            "update_harmonics": self.harmonics,
            "fringe_fits": self.fringe_fits,
        }


def tone_bins(prep) -> ToneBins:
    """The bins B of each tone's power (its fringe spread around the tone and its first update
    sidebands) and its noise bins beyond them, within the guard bins of the window."""
    rs, cfg = prep.scenario, prep.config
    window_s = prep.n_w / float(cfg.rates.fs_out_hz)
    guard = guard_bins(rs.window_ms)
    room = guard - NOISE_GAP_BINS - MIN_NOISE_BINS  # the largest offset the power bins may reach
    nu = fringe_rate_hz(prep)
    spread = max(0, math.ceil(nu * window_s - 0.1))
    fits = spread <= room
    spread = min(spread, room)
    update_hz = float(cfg.rates.fs_out_hz) / rs.coeff_period_samples
    u = update_hz * window_s  # bins per update sideband
    step, wide = round(u), int(abs(u - round(u)) > 1e-6)
    harmonics = 0
    while step >= 1 and harmonics < UPDATE_HARMONICS and (harmonics + 1) * step + spread + wide <= room:
        harmonics += 1
    power = {0 + d for d in range(-spread, spread + 1)}
    for h in range(1, harmonics + 1):
        for sign in (-1, 1):
            power |= {sign * h * step + d for d in range(-spread - wide, spread + wide + 1)}
    power = np.array(sorted(power))
    edge = int(np.max(np.abs(power))) + NOISE_GAP_BINS
    side = np.arange(edge, guard)
    return ToneBins(power, np.concatenate([-side[::-1], side]), nu, spread, update_hz, harmonics, fits)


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
    bins = tone_bins(prep)
    fx = measure_fixed(
        cfg, rs, beams, n_w0, n_w, comb, prep.src_bins, prep.src_spec, window_s, bulk_delay_s(array), bins
    )
    fl = float_fig or float_model(rs, sc_on, sc_off, array, leo, src, comb, n_w0, n_w, fs_out)
    inband, norm = inband_and_max(prep)
    topo2 = cfg.topology

    floor_on = FLOOR_SIGMAS * math.sqrt(np.sum(fx["var"][0][inband]))  # of the in-band sum, nulling on
    resid_on = np.sum(fx["p"][0][inband])
    floor_limited = bool(resid_on < floor_on)

    def depth(p_on, p_ref, floor=None):
        # A residual below the measurement's resolution floor is not measured: claim only the floor.
        resid = np.sum(p_on[inband]) if floor is None else max(np.sum(p_on[inband]), floor)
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
        "tone_measure": bins.describe(),
        "fixed": {
            "null_re_max_db": depth(fx["p"][0], norm, floor_on),
            "null_re_max_floor_db": 10 * math.log10(floor_on / np.sum(norm[inband])),
            "null_depth_db": depth(fx["p"][0], fx["p"][1], floor_on),
            "null_depth_floor_limited": floor_limited,
            "null_floor_db": 10 * math.log10(floor_on / np.sum(fx["p"][1][inband])),
            "inband_on_re_max_db": 10 * math.log10(max(np.mean(fx["p"][0][inband] / norm[inband]), 1e-30)),
            "inband_off_re_max_db": 10 * math.log10(np.mean(fx["p"][1][inband] / norm[inband])),
            "worst_inband_on_re_max_db": 10 * math.log10(max(np.max(fx["p"][0][inband] / norm[inband]), 1e-30)),
            "noise_floor_re_max_db": 10 * math.log10(np.mean(fx["bin_noise"][0][inband] / norm[inband])),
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
        "noise_on": fx["bin_noise"][0] / norm,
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


def band_power(pw: np.ndarray, tone_bins: np.ndarray, bins: ToneBins) -> tuple[np.ndarray, np.ndarray]:
    """Each tone's power over its bins with the noise's expectation removed, and the noise of one bin.

    Parameters
    ----------
    pw : ndarray
        |X|^2 of the window's DFT (normalized by its length), every bin.
    tone_bins : ndarray of int
        The tones' bins.
    bins : ToneBins
        Offsets of the power and noise bins (:func:`tone_bins`).
    """
    n = len(pw)
    nz = np.mean(pw[(tone_bins[:, None] + bins.noise[None, :]) % n], axis=1)
    return np.sum(pw[(tone_bins[:, None] + bins.power[None, :]) % n], axis=1) - len(bins.power) * nz, nz


def measure_fixed(cfg, rs, beams, n_w0, n_w, comb, src_bins, src_spec, window_s, t0_bulk_s, bins: ToneBins):
    """Per beam (0 on, 1 off), summed over pols: tone powers P_k over the bins `bins.power`, the noise
    they hold (|B| noise_k), the variance of P_k, the noise of one bin, and the source gain in dB."""
    topo = cfg.topology
    scale = 2.0**-cfg.beam.format.frac
    tone_bins = np.rint(comb.freqs_hz * window_s).astype(int)
    n_b, n_m = len(bins.power), len(bins.noise)
    t_w0 = n_w0 / cfg.rates.fs_out_hz
    f_b = src_bins / window_s
    n_ant = topo.n_antennas

    def zeros():
        return {0: np.zeros(len(tone_bins)), 1: np.zeros(len(tone_bins))}

    p, noise, var, bin_noise = zeros(), zeros(), zeros(), zeros()
    gains = {0: [], 1: []}
    for pol in range(len(topo.pols)):
        ref = src_spec[pol] * np.exp(2j * np.pi * (f_b * (t_w0 - t0_bulk_s) - rs.freq_hz * t0_bulk_s))
        for b in (0, 1):
            z = beams[topo.beam_index(pol, 0, b), n_w0 : n_w0 + n_w]
            x = np.fft.fft((z[:, 0] + 1j * z[:, 1]) * scale) / n_w
            pk, nz = band_power(np.abs(x) ** 2, tone_bins, bins)
            p[b] += pk
            noise[b] += n_b * nz
            var[b] += n_b * nz**2 * (1 + n_b / n_m)
            bin_noise[b] += nz
            xs = x[src_bins % n_w]
            g = np.sum(xs * ref.conj()) / np.sum(np.abs(ref) ** 2)
            gains[b].append(abs(g) / n_ant)
    return {
        "p": p,
        "noise": noise,
        "var": var,
        "bin_noise": bin_noise,
        "gain_db": {b: 20 * math.log10(np.mean(gains[b])) for b in (0, 1)},
    }


def float_model(rs, sc_on, sc_off, array, leo, src, comb, n_w0, n_w, fs_out, n_dense: int = 321):
    """Tone powers |a_k|^2 <|H(f_k, t)|^2> (pols summed), the dense response re beam max, source gain."""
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

        def h_of(f_bb, d):
            ph = f_bb[:, None, None] * tau[None] + (rs.freq_hz + f_bb[:, None, None]) * d[None]
            ph = ph - np.rint(ph)
            return np.sum(c[None] * np.exp(-2j * np.pi * ph), axis=-1)  # (F, T)

        def power(f_bb, d):  # the window's mean of |H|^2: what a tone's bins B hold
            return np.mean(np.abs(h_of(f_bb, d)) ** 2, axis=-1)

        out_p[b] = n_pols * np.abs(comb.amps) ** 2 * power(comb.freqs_hz, d_leo)
        out_d[b] = power(dense, d_leo) / (n_ant * sc.weight_scale) ** 2
        gain[b] = 20 * math.log10(abs(np.mean(h_of(np.zeros(1), d_src)[0])) / (n_ant * sc.weight_scale))
    return {"p": out_p, "dense_hz": dense, "dense": out_d, "gain_db": gain}
