"""Antenna voltages for the end-to-end run: a noise-like sky source, a LEO comb and receiver noise.

Signal model (every antenna j, pol p, tuning at LO frequency f_LO; complex baseband at fs_in):

    x_jp(t) = sum_k a_k exp(2 pi i [f_k (t - D_j(t)) - f_LO D_j(t)])         LEO comb
            + s_p(t - E_j) exp(-2 pi i f_LO E_j(t))                         sky source
            + n_jp(t)                                                        receiver noise

quantized to the ADC format (round to nearest, saturate; clipped samples are counted).

* D_j(t) = g_j(t) + F_j: the LEO's exact near-field delay at antenna j (host.delays.spherical_wave_delay_s
  toward its position at t, relative to the array reference point) plus the fibre delay.  The common
  range term is left out: the comb is defined as received at the reference point (no common Doppler).
  D_j is evaluated every NODE_STEP input samples and interpolated linearly (the curvature over
  10 us is below 1e-20 s).  Each tone carries the LO phase: its sky frequency is f_LO + f_k.
* E_j(t) = g_src,j(t) + F_j: the source's plane-wave delay.  The source s_p is a band-limited complex
  Gaussian process, periodic over the measurement window: independent complex Gaussian amplitudes
  on the window's DFT bins within +-bandwidth/2, none within GUARD_BINS of a comb tone (so the tones
  and the source occupy disjoint bins, and the noise floor next to each tone can be measured).  Its
  envelope is delayed by E_j at mid-run, exactly, in the frequency domain (E_j changes by < 1e-12 s
  over a run: < 1e-5 rad at 5 MHz); the LO phase uses E_j(t).  Pols X and Y get independent sources
  (unpolarized) and independent receiver noise; the LEO comb is the same in both.
* The noise comes from warp's per-sample counter-based generator: deterministic from the seed.

Hot loop: one warp kernel (float64) per antenna over (pol, sample).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import warp as wp

from ifproc.datapath import _warp  # noqa: F401  (compiler flags and log level before any kernel loads)

NODE_STEP = 1550  # input samples between delay nodes (10 us at 155 MS/s)
GUARD_BINS = 40  # source-free bins on either side of each tone


@wp.kernel(enable_backward=False)
def antenna_kernel(
    fs_in: wp.float64,
    node_step: wp.int32,
    leo_d: wp.array(dtype=wp.float64),
    src_d: wp.array(dtype=wp.float64),
    f_lo: wp.float64,
    f0: wp.float64,
    df: wp.float64,
    tone_re: wp.array(dtype=wp.float64),
    tone_im: wp.array(dtype=wp.float64),
    src_env: wp.array3d(dtype=wp.float64),
    n_period: wp.int32,
    noise: wp.float64,
    seed: wp.int32,
    stream0: wp.int32,
    stream_step: wp.int32,
    scale: wp.float64,
    lo: wp.float64,
    hi: wp.float64,
    out: wp.array3d(dtype=wp.int8),
    clips: wp.array(dtype=wp.int32),
):
    p, m = wp.tid()
    two_pi = wp.float64(2.0 * wp.pi)
    i = m // node_step
    fr = wp.float64(m - i * node_step) / wp.float64(node_step)
    d_leo = leo_d[i] + fr * (leo_d[i + 1] - leo_d[i])
    d_src = src_d[i] + fr * (src_d[i + 1] - src_d[i])
    t = wp.float64(m) / fs_in
    u = t - d_leo
    # Whole cycles first, then the fraction: phases stay accurate at any t and f_LO.
    c0 = f0 * u - f_lo * d_leo
    c0 = c0 - wp.floor(c0)
    c1 = df * u
    c1 = c1 - wp.floor(c1)
    br = wp.cos(two_pi * c0)
    bi = wp.sin(two_pi * c0)
    sr = wp.cos(two_pi * c1)
    si = wp.sin(two_pi * c1)
    xr = wp.float64(0.0)
    xi = wp.float64(0.0)
    for k in range(tone_re.shape[0]):
        xr = xr + tone_re[k] * br - tone_im[k] * bi
        xi = xi + tone_re[k] * bi + tone_im[k] * br
        nr = br * sr - bi * si
        bi = br * si + bi * sr
        br = nr
    cs = f_lo * d_src
    cs = cs - wp.floor(cs)
    lr = wp.cos(two_pi * cs)
    li = -wp.sin(two_pi * cs)
    j = m % n_period
    er = src_env[p, j, 0]
    ei = src_env[p, j, 1]
    xr = xr + er * lr - ei * li
    xi = xi + er * li + ei * lr
    s = stream0 + p * stream_step
    rng = wp.rand_init(seed + s * 7919, m)
    xr = (xr + noise * wp.float64(wp.randn(rng))) * scale
    xi = (xi + noise * wp.float64(wp.randn(rng))) * scale
    qr = wp.round(xr)
    qi = wp.round(xi)
    n_clip = wp.int32(0)
    if qr < lo or qr > hi:
        n_clip = n_clip + 1
    if qi < lo or qi > hi:
        n_clip = n_clip + 1
    if n_clip > 0:
        wp.atomic_add(clips, 0, n_clip)
    out[s, m, 0] = wp.int8(wp.clamp(qr, lo, hi))
    out[s, m, 1] = wp.int8(wp.clamp(qi, lo, hi))


@dataclass(frozen=True)
class Comb:
    """LEO comb: baseband tones f0 + k df (k < n), complex amplitudes `amps` (random phases)."""

    f0_hz: float
    df_hz: float
    amps: np.ndarray

    @property
    def freqs_hz(self) -> np.ndarray:
        return self.f0_hz + self.df_hz * np.arange(len(self.amps))


@dataclass
class Stimulus:
    samples: np.ndarray  # (n_streams, n_in, 2) int8 ADC codes
    comb: Comb
    src_spectrum: np.ndarray  # (n_pols, n_window_bins) complex: the source's amplitude per window bin
    src_bins: np.ndarray  # signed bin numbers (baseband frequency = bin / window_s) of the source
    clips: int


def make_comb(span_hz: float, spacing_hz: float, amplitude: float, rng) -> Comb:
    n = int(round(span_hz / spacing_hz)) + 1
    f0 = -spacing_hz * (n - 1) / 2
    amps = amplitude * np.exp(2j * np.pi * rng.random(n))
    return Comb(f0, spacing_hz, amps)


def source_spectrum(n_pols: int, window_s: float, bandwidth_hz: float, rms: float, comb: Comb, rng):
    """Complex Gaussian amplitudes on the window's bins within +-bandwidth/2, away from the tones.
    rms: per component of the source's time series."""
    kmax = int(bandwidth_hz / 2 * window_s)
    bins = np.arange(-kmax, kmax + 1)
    tone_bins = np.rint(comb.freqs_hz * window_s).astype(int)
    keep = np.min(np.abs(bins[:, None] - tone_bins[None, :]), axis=1) > GUARD_BINS
    bins = bins[keep]
    spec = rng.standard_normal((n_pols, len(bins))) + 1j * rng.standard_normal((n_pols, len(bins)))
    spec *= rms / np.sqrt(len(bins))  # E|s|^2 = 2 rms^2 (rms per component)
    return bins, spec


def simulate(
    cfg,
    n_in: int,
    n_period: int,
    window_s: float,
    leo_delay_s,
    src_delay_s,
    f_lo_hz: float,
    comb: Comb,
    src_bins,
    src_spec,
    noise_rms: float,
    seed: int,
    device: str = "cpu",
    n_threads: int | None = None,
) -> Stimulus:
    """ADC codes (n_streams, n_in, 2) int8 for tuning 0 of `cfg`.  leo_delay_s, src_delay_s: (nodes, N)
    delays at input samples 0, NODE_STEP, ... (at least n_in / NODE_STEP + 2 nodes).  The source is
    periodic with n_period input samples (the measurement window at fs_in)."""
    topo = cfg.topology
    if topo.n_tunings != 1:
        raise ValueError("simulate: one tuning per run (give each tuning its own run)")
    fs_in = float(cfg.rates.fs_in_hz)
    out = wp.empty((topo.n_streams, n_in, 2), dtype=wp.int8, device=device)
    n_pols = len(topo.pols)
    f_bins = src_bins / window_s
    freq_grid = np.fft.fftfreq(n_period, 1.0 / fs_in)  # the IFFT's bins: bin b is at b / window_s
    idx = np.asarray(src_bins) % n_period
    assert np.allclose(freq_grid[idx], f_bins)
    mid = len(src_delay_s) // 2
    tone_re = wp.array(comb.amps.real, dtype=wp.float64, device=device)
    tone_im = wp.array(comb.amps.imag, dtype=wp.float64, device=device)
    scale = float(1 << cfg.adc.frac)
    clips = [wp.zeros(1, dtype=wp.int32, device=device) for _ in range(topo.n_antennas)]

    def one(a: int) -> None:  # warp CPU launches release the GIL: antennas run on host threads
        env = np.zeros((n_pols, n_period), complex)
        env[:, idx] = src_spec * np.exp(-2j * np.pi * f_bins * src_delay_s[mid, a])[None, :]
        env = np.fft.ifft(env, axis=1) * n_period
        env_arr = wp.array(
            np.ascontiguousarray(np.stack([env.real, env.imag], axis=-1)), dtype=wp.float64, device=device
        )
        wp.launch(
            antenna_kernel,
            dim=(n_pols, n_in),
            device=device,
            inputs=[
                fs_in,
                NODE_STEP,
                wp.array(np.ascontiguousarray(leo_delay_s[:, a]), dtype=wp.float64, device=device),
                wp.array(np.ascontiguousarray(src_delay_s[:, a]), dtype=wp.float64, device=device),
                f_lo_hz,
                comb.f0_hz,
                comb.df_hz,
                tone_re,
                tone_im,
                env_arr,
                n_period,
                noise_rms,
                seed,
                topo.stream_index(a, 0, 0),
                topo.n_tunings,
                scale,
                float(cfg.adc.min_int),
                float(cfg.adc.max_int),
                out,
                clips[a],
            ],
        )

    wp.load_module(antenna_kernel.module, device=device)
    with ThreadPoolExecutor(n_threads or os.cpu_count() or 1) as pool:
        list(pool.map(one, range(topo.n_antennas)))
    return Stimulus(out.numpy(), comb, src_spec, np.asarray(src_bins), sum(int(c.numpy()[0]) for c in clips))
