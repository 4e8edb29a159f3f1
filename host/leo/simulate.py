"""Antenna voltages for the end-to-end run: a noise-like sky source, a LEO comb and receiver noise.

Signal model (every antenna j, pol p, tuning at LO frequency f_LO; complex baseband at fs_in):

    x_jp(t) = sum_k a_k exp(2 pi i [f_k (t - D_j(t)) - f_LO D_j(t)])         LEO comb
            + s_p(t - E_j) exp(-2 pi i f_LO E_j(t))                         sky source
            + n_jp(t)                                                        receiver noise

quantized to the ADC format (round to nearest, saturate; clipped samples are counted).

* D_j(t) = g_j(t) + F_j: the LEO's exact near-field delay at antenna j (host.model.delays.spherical_wave_delay_s
  toward its position at t, relative to the array reference point) plus the fibre delay.  The common
  range term is left out: the comb is defined as received at the reference point (no common Doppler).
  D_j is evaluated every NODE_STEP input samples and interpolated linearly (the curvature over
  10 us is below 1e-20 s).  Each tone carries the LO phase: its sky frequency is f_LO + f_k.
* E_j(t) = g_src,j(t) + F_j: the source's plane-wave delay.  The source s_p is a band-limited complex
  Gaussian process, periodic over the measurement window: independent complex Gaussian amplitudes
  on the window's DFT bins within +-bandwidth/2, none within host.scenario.guard_bins of a comb tone (so the tones
  and the source occupy disjoint bins, and the noise floor next to each tone can be measured).  Its
  envelope is delayed by E_j at mid-run (E_j changes by < 1e-12 s over a run: < 1e-5 rad at
  5 MHz); the LO phase uses E_j(t).  Pols X and Y get independent sources (unpolarized) and
  independent receiver noise; the LEO comb is the same in both.
* n_jp: independent complex Gaussian noise per antenna, pol and sample (noise_rms per component),
  a counter-based function of (seed, stream, sample): deterministic from the seed whatever the
  thread count or the order of evaluation.

Two evaluations of the same model:

* :func:`simulate` (the product): one warp kernel thread per delay segment of NODE_STEP samples
  of one antenna, both pols in the same thread (the comb, the carriers and the source's delay
  are shared).  Inside a segment every delay is linear in the sample index, so every phase is
  linear: the carriers are phasor recurrences restarted from the float64 closed form at each
  segment start (relative error < NODE_STEP * 8 eps ~ 3e-12).  The comb is
  exp(2 pi i [f_c u - f_LO D]) Q(u), u = t - D, with f_c the centre tone and
  Q(u) = sum_k a_k exp(2 pi i (k - k_c) df u) periodic in 1/df: Q and dQ/du are tabulated over
  one period and interpolated by cubic Hermite (:func:`comb_table`; error bound
  :func:`hermite_bound`).  The source is one IFFT per pol (not per antenna and pol); antenna j's
  delay E_j fs = q + phi is a circular shift by q and an N-tap Lagrange fractional delay by phi
  (:func:`lagrange_weights`; error bound :func:`lagrange_bound`; N from :func:`source_taps`: 8
  for the default +-5 MHz source).  Both approximations are sized so that their worst-case error
  is at most INTERP_ERR_LSB of the ADC LSB per component; a source band too wide for
  MAX_LAGRANGE_TAPS taps is delayed exactly instead (one IFFT per antenna, as the direct form
  does).  The noise: the direct form's draws (warp's Box-Muller ``randn`` on its PCG hash, keyed
  by :func:`host.leo.noise.noise_key`), eight samples at a time in vector lanes: the PCG steps and
  uniforms bit-identical, the log and the cosine float64 series rounded to float32 instead of the
  C library's logf and cosf (:mod:`host.leo.noise`).
* :func:`simulate_direct` (the reference evaluation: the oracle of tests/host/leo/test_simulate.py
  and the baseline of benchmarks/bench_simulate.py; the simulator before issue 15): every sample
  from the closed form, the comb as a sum over the tones, one exact frequency-domain delay (IFFT)
  per antenna and pol, warp's Box-Muller ``randn`` per component.  Both forms take the same
  :class:`SimInputs` and return the same :class:`Stimulus`.

What the fast form changes in the ADC codes, and why it does not matter: the values before
rounding differ from the direct form's by at most the approximations' bounds above plus a few
float32 ulps of the noise (the default scenario: 5.4e-6 LSB measured; 1.04e-5 LSB the bound of
the approximations), so a code can differ only where a value lies that close to a rounding
boundary: 103 of the default scenario's 117,181,344 components (8.8e-7), noise included
(tests/host/leo/test_simulate.py checks that every one of them is such a value).  That is far below
the ADC's own rounding (1/sqrt(12) LSB rms), and `ifproc run`'s figures are those of the direct
form to 0.01 dB.
"""

from __future__ import annotations

import functools
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import warp as wp

from ifproc.datapath import _warp  # noqa: F401  (compiler flags and log level before any kernel loads)

from ..scenario import guard_bins
from .noise import LANES, noise_groups, noise_key, receiver_noise

NODE_STEP = 1550  # input samples between delay nodes (10 us at 155 MS/s)
INTERP_ERR_LSB = 1e-5  # worst-case error of each approximation of simulate(), ADC LSB per component
MAX_LAGRANGE_TAPS = 32  # beyond: the source band is too wide for a short interpolator (exact IFFTs)

TWO_PI = wp.constant(wp.float64(2.0 * math.pi))  # `2.0 * wp.pi` in a kernel is float32


def adc_code_type(bits: int):
    """The (warp, NumPy) integer types of the simulator's ADC codes for an ADC of `bits`: int8 up to
    8 bits, int16 up to host.scenario.SIM_ADC_MAX_BITS."""
    return (wp.int8, np.int8) if bits <= 8 else (wp.int16, np.int16)


@wp.func
def adc_quantize(x: wp.float64, lo: wp.float64, hi: wp.float64):
    """The ADC on one component of x LSB: (its code as a float64, 1 if it clipped else 0).  The code
    is x rounded to nearest (halves away from zero) and saturated to [lo, hi] (the kernel stores it
    in its code type)."""
    y = wp.round(x)
    clipped = wp.int32(0)
    if y < lo or y > hi:
        clipped = wp.int32(1)
    return wp.clamp(y, lo, hi), clipped


@wp.func
def hermite_q(table: wp.array(dtype=wp.float64), x: wp.float64):
    """(Re Q, Im Q) at table coordinate 0 <= x < n_tab: the cubic Hermite interpolation between
    nodes k = floor(x) and k + 1 of :func:`comb_table` (rows [Re Q, Im Q, Re dQ/dy, Im dQ/dy])."""
    k = wp.int32(x)
    t = x - wp.float64(k)
    t2 = t * t
    t3 = t2 * t
    h01 = wp.float64(3.0) * t2 - wp.float64(2.0) * t3  # the basis: values h00, h01, slopes h10, h11
    h00 = wp.float64(1.0) - h01
    h10 = t3 - wp.float64(2.0) * t2 + t
    h11 = t3 - t2
    k4 = 4 * k
    qr = h00 * table[k4] + h10 * table[k4 + 2] + h01 * table[k4 + 4] + h11 * table[k4 + 6]
    qi = h00 * table[k4 + 1] + h10 * table[k4 + 3] + h01 * table[k4 + 5] + h11 * table[k4 + 7]
    return qr, qi


@functools.cache
def segment_kernel(n_taps: int, n_pols: int, code_t=wp.int8):
    """The kernel of :func:`simulate` for an n_taps-point source interpolator, n_pols pols and ADC
    codes of warp type `code_t` (:func:`adc_code_type`).

    All are compile-time constants (the loops over them unroll): one kernel each, cached.
    Kernel thread i computes delay segment i, input samples [m0, m1) of one antenna, both pols:
    it sets up the segment's phasors from the closed form at m0, then for each sample m

    1. the comb, shared by the pols: Q from the table (:func:`hermite_q`) times the centre tone's
       carrier;
    2. for each pol, the source: its envelope delayed by the Lagrange interpolator (the kernel's
       ``lagrange``), times the LO phasor of -f_LO E; plus the comb and the receiver noise, scaled
       to LSB;
    3. the ADC (:func:`adc_quantize`): the codes and the clipped components;

    and steps the carrier and LO phasors by one sample.

    Names in the kernel code (phases in cycles; a phasor is exp(2 pi i phase)):

    =================  =========================================================================
    i, m0, m1          the segment, its input samples [m0, m1) (NODE_STEP of them, fewer at the end)
    m, j               input sample, and m - m0
    dl, ds             slopes of D (leo_d_s) and E (src_d_s) inside the segment, s per sample
    u0                 u = t - D at m0: the comb's time argument (its retarded time), s
    c0, dc             phase of the comb's centre tone (f_c u - f_LO D) at m0, its step per sample
    pr, pim / rr, ri   that tone's phasor at m (re, im) / its step's phasor
    e0, de             the source's LO phase -f_LO E at m0, its step per sample
    lr, li / sr, si    the LO phasor at m / its step's phasor
    x0, dx, x          table coordinate of Q: the fraction of the comb's period at m0, its step per
                       sample; at m, in table steps (n_tab per period)
    qr, qi / cr, ci    Q at m / the comb: Q times the centre tone's phasor
    b0                 index in `src` of the first tap at m0 (circular shift `shift`, half the taps back)
    er, ei             the source's envelope at m, delayed
    xr, xi             the sample of pol p before rounding, LSB (full-scale units before scaling)
    s, g, at           stream of pol p, index of its noise (I; Q one plane on), of its codes (I; Q next)
    n_clip             the segment's clipped components (added to clips[0] once)
    =================  =========================================================================
    """

    # One per kernel: n_taps is a compile-time constant (the loop unrolls).  A module of its own: in
    # this module's, a later definition would replace the other kernels' and reload antenna_kernel.
    @wp.func(module="unique")
    def lagrange(src: wp.array(dtype=wp.float64), lag_w: wp.array(dtype=wp.float64), base: wp.int32):
        """The delayed envelope: the n_taps-point Lagrange interpolator `lag_w` on the complex source
        samples base .. base + n_taps - 1 of `src` (re, im interleaved)."""
        er = wp.float64(0.0)
        ei = wp.float64(0.0)
        for o in range(n_taps):
            w = lag_w[o]
            er = er + w * src[2 * (base + o)]
            ei = ei + w * src[2 * (base + o) + 1]
        return er, ei

    @wp.kernel(enable_backward=False, module="unique")
    def kernel(
        fs_in_hz: wp.float64,  # input sample rate
        node_step: wp.int32,  # input samples per delay segment (NODE_STEP)
        n_in: wp.int32,  # input samples per stream
        leo_d_s: wp.array(dtype=wp.float64),  # [i]: D of the antenna at input sample i node_step
        src_d_s: wp.array(dtype=wp.float64),  # [i]: E of the antenna at the same nodes
        f_lo_hz: wp.float64,  # the tuning's LO frequency
        f_c_hz: wp.float64,  # the comb's centre tone (baseband)
        df_hz: wp.float64,  # the comb's tone spacing: Q's period is 1 / df_hz
        n_tab: wp.int32,  # table nodes per period of Q (a power of two)
        table: wp.array(dtype=wp.float64),  # [4 k + c]: comb_table's row k, column c
        src: wp.array(dtype=wp.float64),  # [2 (p src_len + b) + c]: the source envelope, extended periodically
        src_len: wp.int32,  # samples per pol in src
        n_period: wp.int32,  # the source's period, input samples
        shift: wp.int32,  # the antenna's whole-sample source delay q mod n_period
        lag_w: wp.array(dtype=wp.float64),  # [o]: Lagrange weights of its fractional delay
        noise: wp.array(dtype=wp.float32),  # [(2 p + c) * noise_len + m]: receiver_noise, standard normal
        noise_len: wp.int32,  # samples per plane of `noise`
        noise_rms: wp.float64,  # receiver noise per component, full-scale units
        stream0: wp.int32,  # the antenna's stream of pol 0; pol p is stream0 + p stream_step
        stream_step: wp.int32,
        scale: wp.float64,  # LSB per full-scale unit: 2**adc.frac
        lo: wp.float64,  # the ADC's smallest and largest code
        hi: wp.float64,
        out: wp.array(dtype=code_t),  # [2 (s n_in + m) + c]: the codes, c = 0 (I), 1 (Q)
        want_analog: wp.int32,  # 1: also store the values before rounding in `analog`
        analog: wp.array(dtype=wp.float64),  # laid out as `out`, LSB
        clips: wp.array(dtype=wp.int32),  # [0]: the count of clipped components, atomically added to
    ):
        i = wp.tid()  # one delay segment [m0, m1) of one antenna, both pols
        m0 = i * node_step
        m1 = wp.min(m0 + node_step, n_in)
        step = wp.float64(node_step)
        dl = (leo_d_s[i + 1] - leo_d_s[i]) / step  # delay slopes per sample inside the segment
        ds = (src_d_s[i + 1] - src_d_s[i]) / step
        u0 = wp.float64(m0) / fs_in_hz - leo_d_s[i]
        # Carrier of the comb's centre tone, f_c_hz u - f_LO D: whole cycles first, then the fraction.
        c0 = f_c_hz * u0 - f_lo_hz * leo_d_s[i]
        c0 = c0 - wp.floor(c0)
        dc = f_c_hz / fs_in_hz - (f_c_hz + f_lo_hz) * dl
        dc = dc - wp.round(dc)  # the step in [-1/2, 1/2] cycle: its angle carries no whole turns
        pr = wp.cos(TWO_PI * c0)
        pim = wp.sin(TWO_PI * c0)
        rr = wp.cos(TWO_PI * dc)
        ri = wp.sin(TWO_PI * dc)
        # The source's LO phase -f_LO E.
        e0 = -f_lo_hz * src_d_s[i]
        e0 = e0 - wp.floor(e0)
        de = -f_lo_hz * ds
        de = de - wp.round(de)
        lr = wp.cos(TWO_PI * e0)
        li = wp.sin(TWO_PI * e0)
        sr = wp.cos(TWO_PI * de)
        si = wp.sin(TWO_PI * de)
        # Table coordinate of Q: the fraction of the comb's period, in table steps.
        x0 = df_hz * u0
        x0 = x0 - wp.floor(x0)
        dx = df_hz * (wp.float64(1.0) / fs_in_hz - dl)
        tab_n = wp.float64(n_tab)
        half = n_taps // 2
        b0 = (m0 - shift - half) % n_period
        if b0 < 0:
            b0 = b0 + n_period
        n_clip = wp.int32(0)
        m = m0
        while m < m1:
            j = m - m0
            x = x0 + wp.float64(j) * dx
            x = (x - wp.floor(x)) * tab_n  # < n_tab: n_tab is a power of two
            qr, qi = hermite_q(table, x)
            cr = pr * qr - pim * qi
            ci = pr * qi + pim * qr
            for p in range(n_pols):
                er, ei = lagrange(src, lag_w, p * src_len + b0 + j)
                xr = cr + er * lr - ei * li
                xi = ci + er * li + ei * lr
                s = stream0 + p * stream_step
                g = 2 * p * noise_len + m
                xr = (xr + noise_rms * wp.float64(noise[g])) * scale
                xi = (xi + noise_rms * wp.float64(noise[g + noise_len])) * scale
                at = 2 * (s * n_in + m)
                if want_analog != 0:
                    analog[at] = xr
                    analog[at + 1] = xi
                code_r, clip_r = adc_quantize(xr, lo, hi)
                code_i, clip_i = adc_quantize(xi, lo, hi)
                out[at] = code_t(code_r)
                out[at + 1] = code_t(code_i)
                n_clip = n_clip + clip_r + clip_i
            nr = pr * rr - pim * ri
            pim = pr * ri + pim * rr
            pr = nr
            nr = lr * sr - li * si
            li = lr * si + li * sr
            lr = nr
            m = m + 1
        if n_clip > 0:
            wp.atomic_add(clips, 0, n_clip)

    return kernel


@functools.cache
def antenna_kernel(code_t=wp.int8):
    """The direct form's kernel (simulate_direct) for ADC codes of warp type `code_t`."""

    @wp.kernel(enable_backward=False, module="unique")
    def kernel(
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
        out: wp.array3d(dtype=code_t),
        want_analog: wp.int32,
        analog: wp.array3d(dtype=wp.float64),
        clips: wp.array(dtype=wp.int32),
    ):
        """The direct form (simulate_direct): every sample from the closed form."""
        p, m = wp.tid()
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
        br = wp.cos(TWO_PI * c0)
        bi = wp.sin(TWO_PI * c0)
        sr = wp.cos(TWO_PI * c1)
        si = wp.sin(TWO_PI * c1)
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
        lr = wp.cos(TWO_PI * cs)
        li = -wp.sin(TWO_PI * cs)
        j = m % n_period
        er = src_env[p, j, 0]
        ei = src_env[p, j, 1]
        xr = xr + er * lr - ei * li
        xi = xi + er * li + ei * lr
        s = stream0 + p * stream_step
        rng = noise_key(seed, s, m)
        xr = (xr + noise * wp.float64(wp.randn(rng))) * scale
        xi = (xi + noise * wp.float64(wp.randn(rng))) * scale
        if want_analog != 0:
            analog[s, m, 0] = xr
            analog[s, m, 1] = xi
        code_r, clip_r = adc_quantize(xr, lo, hi)
        code_i, clip_i = adc_quantize(xi, lo, hi)
        if clip_r + clip_i > 0:
            wp.atomic_add(clips, 0, clip_r + clip_i)
        out[s, m, 0] = code_t(code_r)
        out[s, m, 1] = code_t(code_i)

    return kernel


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
    """What :func:`simulate` (or :func:`simulate_direct`) returns: the ADC codes and their model."""

    samples: np.ndarray  # (n_streams, n_in, 2) ADC codes, int8 or int16 (adc_code_type)
    comb: Comb
    src_spectrum: np.ndarray  # (n_pols, n_window_bins) complex: the source's amplitude per window bin
    src_bins: np.ndarray  # signed bin numbers (baseband frequency = bin / window_s) of the source
    clips: int
    analog: np.ndarray | None = None  # (n_streams, n_in, 2) float64: the values before rounding, in LSB


@dataclass(frozen=True, eq=False)  # eq=False: arrays have no truth value (identity compares)
class SimInputs:
    """What :func:`simulate` and :func:`simulate_direct` evaluate the model on (the module docstring).

    host.leo.run.prepare builds it from a scenario (host.leo.run.run_inputs returns it, so that the
    tests and the benchmark feed both forms exactly what ``ifproc run`` does).

    Attributes
    ----------
    config : ifproc.Config
        Topology (one tuning), rates and ADC format.
    n_in : int
        Input samples per stream.
    n_period : int
        The source's period in input samples: the measurement window.
    window_s : float
        The measurement window (n_period input samples), seconds.
    leo_delay_s, src_delay_s : ndarray (nodes, n_antennas)
        D_j and E_j at input samples 0, NODE_STEP, ... (at least n_in / NODE_STEP + 2 nodes).
    f_lo_hz : float
        The tuning's LO frequency.
    comb : Comb
        The LEO's tones (baseband).
    src_bins : ndarray of int
        The source's window bins: baseband frequency bin / window_s (:func:`source_spectrum`).
    src_spec : ndarray (n_pols, len(src_bins)) complex
        The source's amplitude per pol and bin, full-scale units.
    noise_rms : float
        Receiver noise per component, full-scale units.
    seed : int
        The receiver noise's seed (:func:`host.leo.noise.noise_key`).
    """

    config: object
    n_in: int
    n_period: int
    window_s: float
    leo_delay_s: np.ndarray
    src_delay_s: np.ndarray
    f_lo_hz: float
    comb: Comb
    src_bins: np.ndarray
    src_spec: np.ndarray
    noise_rms: float
    seed: int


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
    keep = np.min(np.abs(bins[:, None] - tone_bins[None, :]), axis=1) > guard_bins(window_s * 1e3)
    bins = bins[keep]
    spec = rng.standard_normal((n_pols, len(bins))) + 1j * rng.standard_normal((n_pols, len(bins)))
    spec *= rms / np.sqrt(len(bins))  # E|s|^2 = 2 rms^2 (rms per component)
    return bins, spec


def comb_centre(comb: Comb) -> int:
    """Index k_c of the tone the comb table is centred on (the middle one)."""
    return (len(comb.amps) - 1) // 2


def hermite_bound(comb: Comb, n_tab: int) -> float:
    """Worst-case error per component of the cubic Hermite interpolation of Q on n_tab nodes.

    With y = n_tab df u the table coordinate (nodes at the integers), Hermite interpolation of a
    smooth real function on a unit interval errs by at most max|f''''| / 384 (the remainder
    f''''(xi)/4! (t (1 - t))^2, t (1 - t) <= 1/4).  Each component of Q(y) = sum_k a_k
    exp(2 pi i (k - k_c) y / n_tab) has |d^4/dy^4| <= sum_k |a_k| (2 pi (k - k_c) / n_tab)^4.
    Full-scale units, like the amplitudes.
    """
    k = np.arange(len(comb.amps)) - comb_centre(comb)
    return float(np.sum(np.abs(comb.amps) * (2 * np.pi * k / n_tab) ** 4) / 384)


def comb_table(comb: Comb, scale: float) -> tuple[int, np.ndarray]:
    """The table of Q over one period of the comb: (n_tab, rows [Re Q, Im Q, Re dQ/dy, Im dQ/dy]).

    n_tab: the smallest power of two (>= 16) whose hermite_bound is at most INTERP_ERR_LSB / scale
    (the default comb: 1024 nodes, 9e-6 LSB).  Row n_tab repeats row 0 (the period), so the
    interpolation between nodes k and k + 1 never wraps.
    """
    n_tab = 16
    while hermite_bound(comb, n_tab) * scale > INTERP_ERR_LSB:
        n_tab *= 2
    k = np.arange(len(comb.amps)) - comb_centre(comb)
    ph = np.exp(2j * np.pi * np.outer(np.arange(n_tab + 1), k) / n_tab)
    q = ph @ comb.amps
    dq = ph @ (comb.amps * 2j * np.pi * k / n_tab)
    return n_tab, np.ascontiguousarray(np.stack([q.real, q.imag, dq.real, dq.imag], axis=1).ravel())


def lagrange_weights(n_taps: int, phi: float) -> np.ndarray:
    """Weights of the n_taps-point Lagrange interpolator at -phi on nodes -n_taps/2 ... n_taps/2 - 1.

    For phi in [0, 1) the point lies in the central interval [-1, 0] of the nodes.
    """
    nodes = np.arange(n_taps) - n_taps // 2
    w = np.ones(n_taps)
    for o in range(n_taps):
        others = np.delete(nodes, o)
        w[o] = np.prod((-phi - others) / (nodes[o] - others))
    return w


def lagrange_bound(n_taps: int, freqs_hz: np.ndarray, amps: np.ndarray, fs_in_hz: float) -> float:
    """Worst-case error per component of the n_taps-point Lagrange delay of sum_b amps_b exp(i w_b n).

    Each component is a sum of sinusoids; the interpolation remainder of one, at w rad per sample,
    is at most w^N / N! max |prod_o (x - x_o)| (N = n_taps), the product largest at the middle of
    the central interval (x = -1/2): prod_{o < N/2} (o + 1/2)^2.  Full-scale units, like amps.
    """
    w = 2 * np.pi * np.abs(freqs_hz) / fs_in_hz
    node_prod = np.prod((np.arange(n_taps // 2) + 0.5) ** 2)
    return float(np.sum(np.abs(amps) * w**n_taps) * node_prod / math.factorial(n_taps))


def source_taps(freqs_hz: np.ndarray, amps: np.ndarray, fs_in_hz: float, scale: float) -> int | None:
    """The fewest (even) Lagrange taps whose lagrange_bound is at most INTERP_ERR_LSB LSB.

    The default scenario's source (+-5 MHz at 155 MS/s): 8 taps.  None: more than MAX_LAGRANGE_TAPS
    would be needed (a band near fs_in / 2), and :func:`simulate` delays the source exactly instead.
    """
    for n_taps in range(2, MAX_LAGRANGE_TAPS + 1, 2):
        if lagrange_bound(n_taps, freqs_hz, amps, fs_in_hz) * scale <= INTERP_ERR_LSB:
            return n_taps
    return None


def source_envelope(src_spec, idx, f_bins, n_period: int, delay_s: float) -> np.ndarray:
    """The source's envelope (n_pols, n_period) complex, delayed by `delay_s` exactly in the
    frequency domain: its amplitudes `src_spec` on the IFFT bins `idx` (frequencies `f_bins`)."""
    env = np.zeros((len(src_spec), n_period), complex)
    env[:, idx] = src_spec * np.exp(-2j * np.pi * f_bins * delay_s)[None, :]
    return np.fft.ifft(env, axis=1) * n_period


def _check(inputs: SimInputs) -> np.ndarray:
    """The source bins' indices in an n_period-point IFFT (bin b at b / window_s); one tuning."""
    if inputs.config.topology.n_tunings != 1:
        raise ValueError("simulate: one tuning per run (give each tuning its own run)")
    freq_grid = np.fft.fftfreq(inputs.n_period, 1.0 / float(inputs.config.rates.fs_in_hz))
    idx = np.asarray(inputs.src_bins) % inputs.n_period
    assert np.allclose(freq_grid[idx], np.asarray(inputs.src_bins) / inputs.window_s)
    return idx


def simulate(inputs: SimInputs, device: str = "cpu", n_threads: int | None = None, analog: bool = False) -> Stimulus:
    """ADC codes of every antenna and pol for tuning 0 of the inputs' configuration (the module
    docstring: the model and how this form evaluates it).

    Parameters
    ----------
    inputs : SimInputs
        The model's inputs.
    device : str, optional
        Warp device.
    n_threads : int, optional
        Host threads (antennas run in parallel; the result does not depend on it); default every core.
    analog : bool
        Also return the values before rounding (Stimulus.analog, LSB units).

    Returns
    -------
    Stimulus
        ``samples`` (n_streams, n_in, 2) ADC codes (:func:`adc_code_type`) and the count of clipped
        components.
    """
    cfg, n_in, n_period, comb, src_spec = inputs.config, inputs.n_in, inputs.n_period, inputs.comb, inputs.src_spec
    topo = cfg.topology
    fs_in = float(cfg.rates.fs_in_hz)
    idx = _check(inputs)
    n_pols, n_ant = len(topo.pols), topo.n_antennas
    if 2 * topo.n_streams * n_in >= 2**31:  # the kernel's flat indices are int32
        raise ValueError(f"simulate: {topo.n_streams} streams of {n_in} samples exceed the kernel's int32 index")
    scale = float(1 << cfg.adc.frac)
    shape = (topo.n_streams, n_in, 2)
    code_t = adc_code_type(cfg.adc.bits)[0]
    out_wp = wp.empty(math.prod(shape), dtype=code_t, device=device)  # flat: unit strides in the kernel
    ana_wp = wp.empty(math.prod(shape) if analog else 1, dtype=wp.float64, device=device)
    f_c = comb.f0_hz + comb_centre(comb) * comb.df_hz
    n_tab, table = comb_table(comb, scale)
    table_wp = wp.array(table, dtype=wp.float64, device=device)

    # The source: the shortest Lagrange interpolator within INTERP_ERR_LSB; one IFFT per pol,
    # extended periodically by a segment and the taps (no wrap inside a kernel thread).
    f_bins = np.asarray(inputs.src_bins) / inputs.window_s
    n_taps = source_taps(f_bins, src_spec, fs_in, scale)
    mid = len(inputs.src_delay_s) // 2
    src_len = n_period + NODE_STEP + MAX_LAGRANGE_TAPS

    def envelope(delay_s: float) -> np.ndarray:
        env = source_envelope(src_spec, idx, f_bins, n_period, delay_s)
        ext = env[:, np.arange(src_len) % n_period]  # periodic, also where n_period < src_len - n_period
        return np.ascontiguousarray(np.stack([ext.real, ext.imag], axis=-1).ravel())

    shared = wp.array(envelope(0.0), dtype=wp.float64, device=device) if n_taps else None
    clips = [wp.zeros(1, dtype=wp.int32, device=device) for _ in range(n_ant)]
    per_thread = threading.local()  # a noise buffer per host thread, not per antenna: ~2,700 fewer page faults each

    def one(a: int) -> None:  # warp CPU launches release the GIL: antennas run on host threads
        s0 = topo.stream_index(a, 0, 0)
        buf = getattr(per_thread, "noise", None)
        noise = receiver_noise(inputs.seed, s0, topo.n_tunings, n_pols, n_in, device, buf)
        per_thread.noise = noise  # a thread's launches run in order (on a GPU: one stream): reused after its kernel
        if n_taps:  # circular shift by q, Lagrange delay by phi
            y = inputs.src_delay_s[mid, a] * fs_in
            q = math.floor(y)
            src_wp, shift, w = shared, q % n_period, lagrange_weights(n_taps, y - q)
        else:  # a band too wide for a short interpolator: the exact delay (one IFFT per antenna and pol)
            env = envelope(inputs.src_delay_s[mid, a])
            src_wp, shift, w = wp.array(env, dtype=wp.float64, device=device), 0, np.ones(1)
        wp.launch(
            kernel,
            dim=-(-n_in // NODE_STEP),
            device=device,
            inputs=[
                fs_in,
                NODE_STEP,
                n_in,
                wp.array(np.ascontiguousarray(inputs.leo_delay_s[:, a]), dtype=wp.float64, device=device),
                wp.array(np.ascontiguousarray(inputs.src_delay_s[:, a]), dtype=wp.float64, device=device),
                inputs.f_lo_hz,
                f_c,
                comb.df_hz,
                n_tab,
                table_wp,
                src_wp,
                src_len,
                n_period,
                shift,
                wp.array(w, dtype=wp.float64, device=device),
                noise,
                noise_groups(n_in) * LANES,
                inputs.noise_rms,
                s0,
                topo.n_tunings,
                scale,
                float(cfg.adc.min_int),
                float(cfg.adc.max_int),
                out_wp,
                int(analog),
                ana_wp,
                clips[a],
            ],
        )

    kernel = segment_kernel(n_taps or 1, n_pols, code_t)
    wp.load_module(kernel.module, device=device)
    with ThreadPoolExecutor(n_threads or os.cpu_count() or 1) as pool:
        list(pool.map(one, range(n_ant)))
    wp.synchronize_device(device)
    n_clips = sum(int(c.numpy()[0]) for c in clips)
    ana = ana_wp.numpy().reshape(shape) if analog else None
    return Stimulus(out_wp.numpy().reshape(shape), comb, src_spec, np.asarray(inputs.src_bins), n_clips, ana)


def simulate_direct(
    inputs: SimInputs, device: str = "cpu", n_threads: int | None = None, analog: bool = False
) -> Stimulus:
    """The same model evaluated directly (the module docstring): the reference for :func:`simulate`.

    Same parameters and result as :func:`simulate`, the same noise (warp's ``randn`` per
    component).  4-5x slower on the default scenario (benchmarks/bench_simulate.py).
    """
    cfg, n_in, n_period, comb, src_spec = inputs.config, inputs.n_in, inputs.n_period, inputs.comb, inputs.src_spec
    topo = cfg.topology
    fs_in = float(cfg.rates.fs_in_hz)
    idx = _check(inputs)
    kernel = antenna_kernel(adc_code_type(cfg.adc.bits)[0])
    out = wp.empty((topo.n_streams, n_in, 2), dtype=adc_code_type(cfg.adc.bits)[0], device=device)
    ana = wp.empty((topo.n_streams, n_in, 2) if analog else (1, 1, 2), dtype=wp.float64, device=device)
    n_pols = len(topo.pols)
    f_bins = np.asarray(inputs.src_bins) / inputs.window_s
    mid = len(inputs.src_delay_s) // 2
    tone_re = wp.array(comb.amps.real, dtype=wp.float64, device=device)
    tone_im = wp.array(comb.amps.imag, dtype=wp.float64, device=device)
    scale = float(1 << cfg.adc.frac)
    clips = [wp.zeros(1, dtype=wp.int32, device=device) for _ in range(topo.n_antennas)]

    def one(a: int) -> None:  # warp CPU launches release the GIL: antennas run on host threads
        env = source_envelope(src_spec, idx, f_bins, n_period, inputs.src_delay_s[mid, a])
        env_arr = wp.array(
            np.ascontiguousarray(np.stack([env.real, env.imag], axis=-1)), dtype=wp.float64, device=device
        )
        wp.launch(
            kernel,
            dim=(n_pols, n_in),
            device=device,
            inputs=[
                fs_in,
                NODE_STEP,
                wp.array(np.ascontiguousarray(inputs.leo_delay_s[:, a]), dtype=wp.float64, device=device),
                wp.array(np.ascontiguousarray(inputs.src_delay_s[:, a]), dtype=wp.float64, device=device),
                inputs.f_lo_hz,
                comb.f0_hz,
                comb.df_hz,
                tone_re,
                tone_im,
                env_arr,
                n_period,
                inputs.noise_rms,
                inputs.seed,
                topo.stream_index(a, 0, 0),
                topo.n_tunings,
                scale,
                float(cfg.adc.min_int),
                float(cfg.adc.max_int),
                out,
                int(analog),
                ana,
                clips[a],
            ],
        )

    wp.load_module(kernel.module, device=device)
    with ThreadPoolExecutor(n_threads or os.cpu_count() or 1) as pool:
        list(pool.map(one, range(topo.n_antennas)))
    n_clips = sum(int(c.numpy()[0]) for c in clips)
    return Stimulus(out.numpy(), comb, src_spec, np.asarray(inputs.src_bins), n_clips, ana.numpy() if analog else None)
