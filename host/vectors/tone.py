"""Tone scenarios (host.scenario.ToneScenario): stimulus, register traffic, and the tone run report.

A few ATA-42 antennas (host.model.geometry), both pols, one tuning, beams_per_tuning beams, fed a
complex tone from (az, el) at each antenna's plane-wave delay (host.model.delays) plus independent
receiver noise (a warp kernel).  The register traffic (:class:`Traffic`) exercises what RTL gets
wrong: coefficient loads at every epoch (beam 0 a rotating phase, so a1 and b1 are non-zero;
other beams phases 2 pi a / N that cancel the aligned tone: a null), a delay rate that carries
tau across an integer-sample boundary mid-run, and a delay load that steps tau back across one
and reverses the rate.  `ifproc golden` records it (host.vectors.golden); `ifproc run` on a tone
scenario prints per-stage statistics and the tone in each beam, and checks a prefix of the
output against the pure-Python reference (:func:`run_tone`).
"""

from __future__ import annotations

import cmath
import math
import time

import warp as wp

from ifproc.datapath import _warp  # noqa: F401  (compiler flags and log level before any kernel loads)
from ifproc.datapath.config import Config

from ..blocks import run_blocks
from ..model.streams import endpoint_registers
from ..scenario import ScenarioError, ToneScenario
from .corners import CornerTraffic

REFERENCE_CHECK_SAMPLES = 1550  # input samples per stream checked against the reference


@wp.kernel(enable_backward=False)
def stimulus_kernel(
    m_first: wp.int64,
    n_tunings: wp.int32,
    n_pols: wp.int32,
    delays: wp.array(dtype=wp.float64),
    f_norm: wp.float64,
    amp: wp.float64,
    noise: wp.float64,
    seed: wp.int32,
    scale: wp.float64,
    lo: wp.float64,
    hi: wp.float64,
    out: wp.array3d(dtype=wp.int16),
):
    s, j = wp.tid()
    a = s // (n_tunings * n_pols)
    m = m_first + wp.int64(j)
    ph = wp.float64(2.0 * wp.pi) * f_norm * (wp.float64(m) - delays[a])
    rng = wp.rand_init(seed + s * 7919, int(m % wp.int64(2147483647)))
    xi = (amp * wp.cos(ph) + noise * wp.float64(wp.randn(rng))) * scale
    xq = (amp * wp.sin(ph) + noise * wp.float64(wp.randn(rng))) * scale
    out[s, j, 0] = wp.int16(wp.clamp(wp.round(xi), lo, hi))
    out[s, j, 1] = wp.int16(wp.clamp(wp.round(xq), lo, hi))


@wp.kernel(enable_backward=False)
def stats_kernel(x: wp.array3d(dtype=wp.int32), sumsq: wp.array(dtype=wp.float64), peak: wp.array(dtype=wp.int32)):
    r = wp.tid()
    acc = wp.float64(0.0)
    pk = wp.int32(0)
    for i in range(x.shape[1]):
        for c in range(2):
            v = x[r, i, c]
            acc += wp.float64(v) * wp.float64(v)
            pk = wp.max(pk, wp.abs(v))
    sumsq[r] = acc
    peak[r] = pk


@wp.kernel(enable_backward=False)
def tone_kernel(
    x: wp.array3d(dtype=wp.int32),
    n0: wp.int64,
    f_norm: wp.float64,
    re: wp.array(dtype=wp.float64),
    im: wp.array(dtype=wp.float64),
):
    """Correlation of each row with the tone: its complex amplitude (a one-bin DFT)."""
    r = wp.tid()
    sr = wp.float64(0.0)
    si = wp.float64(0.0)
    for i in range(x.shape[1]):
        ph = wp.float64(-2.0 * wp.pi) * f_norm * wp.float64(n0 + wp.int64(i))
        c, s = wp.cos(ph), wp.sin(ph)
        xr, xi = wp.float64(x[r, i, 0]), wp.float64(x[r, i, 1])
        sr += xr * c - xi * s
        si += xr * s + xi * c
    re[r] = sr / wp.float64(x.shape[1])
    im[r] = si / wp.float64(x.shape[1])


class Traffic:
    """The scenario's register loads (``traffic = "rtl"``), sent to a sink up to a sample index.

    Loads are queued block by block (:meth:`queue`), so memory does not grow with the run; the
    traffic depends on the run's total output count `n_total` (where the delay crosses and steps).
    `sink` takes the emulator's load calls (an emulator or a host.blocks.Tee).
    """

    def __init__(self, cfg: Config, sc: ToneScenario, n_total: int, sink):
        self.cfg, self.sc, self.sink = cfg, sc, sink
        n0 = sc.start_sample
        n_total -= n0  # the traffic's times are relative to the reset
        d = cfg.delay
        tau1 = round(sc.delay_rate_samples_per_s / cfg.rates.fs_out_hz * (1 << (d.frac_bits + d.rate_shift)))
        if not d.tau1_format.contains(tau1) or not d.tau1_format.contains(-tau1):
            raise ScenarioError(
                f"scenario {sc.name}: delay_rate_samples_per_s = {sc.delay_rate_samples_per_s} "
                f"gives tau1 code {tau1}, outside {d.tau1_format.describe()}"
            )
        geo = sc.delays_samples(cfg.rates.fs_in_hz)
        one = 1 << d.frac_bits
        n_cross = int(sc.delay_cross_fraction * n_total)
        self.n_step = n0 + max(1, int(sc.delay_step_fraction * n_total))
        self.delays = []  # per path: (tau0 at 0, tau1)
        for a, *_ in cfg.topology.paths:
            # tau0 just below the integer nearest to the aligned delay: the rate crosses it at n_cross
            whole = round(sc.delay_center_samples - geo[a]) * one
            self.delays.append((whole - (tau1 * n_cross >> d.rate_shift) - 1, tau1))
        self.geo = geo
        self.n0 = n0
        period = cfg.rates.coeff_period_samples
        self.n_queued = -(-n0 // period) * period  # coefficient epochs below this sample are queued
        self.start_queued = self.step_queued = False

    def queue(self, n_until: int) -> None:
        """Queue every load with an effective sample below n_until."""
        cfg, sink, d = self.cfg, self.sink, self.cfg.delay
        if not self.start_queued:
            self.start_queued = True
            for p, (tau0, tau1) in enumerate(self.delays):
                sink.load_delay(p, self.n0, tau0, tau1)
        if not self.step_queued and self.n_step < n_until:
            self.step_queued = True
            step = round(self.sc.delay_step_samples * (1 << d.frac_bits))
            for p, (tau0, tau1) in enumerate(self.delays):
                tau = tau0 + (tau1 * (self.n_step - self.n0) >> d.rate_shift)
                sink.load_delay(p, self.n_step, tau + step, -tau1)
        period = cfg.rates.coeff_period_samples
        n_ant = cfg.topology.n_antennas
        fs = cfg.rates.fs_out_hz
        while self.n_queued < n_until:
            n = self.n_queued
            for p, (a, _pol, _t, b) in enumerate(cfg.topology.paths):

                def weight(k: int) -> complex:
                    if b == 0:
                        return cmath.exp(2j * math.pi * self.sc.beam0_rotation_hz * k / fs) / n_ant
                    return cmath.exp(2j * math.pi * a / n_ant) / n_ant

                # endpoint interpolation over the epoch
                sink.load_coeff(p, n, *endpoint_registers(weight(n), weight(n + period), period, cfg.coeff))
            self.n_queued += period

    def stimulus(self, m_first: int, n: int, device: str) -> wp.array:
        """Input samples [m_first, m_first + n) of every stream (:func:`stimulus`)."""
        return stimulus(self.cfg, self.sc, self.geo, m_first, n, device)


def make_traffic(cfg: Config, sc: ToneScenario, n_total: int, sink):
    """The scenario's traffic (host.blocks.Traffic): :class:`Traffic` (``traffic = "rtl"``) or
    :class:`host.vectors.corners.CornerTraffic` (``"corners"``), its loads sent to `sink`; `n_total`
    is one past the run's last output sample."""
    return (CornerTraffic if sc.traffic == "corners" else Traffic)(cfg, sc, n_total, sink)


def stimulus(
    cfg: Config, sc: ToneScenario, delays_samples: tuple[float, ...], m_first: int, n: int, device: str
) -> wp.array:
    """Input samples [m_first, m_first + n) of every stream: int16 (n_streams, n, 2)."""
    topo = cfg.topology
    out = wp.empty((topo.n_streams, n, 2), dtype=wp.int16, device=device)
    delays = wp.array(list(delays_samples), dtype=wp.float64, device=device)
    wp.launch(
        stimulus_kernel,
        dim=(topo.n_streams, n),
        device=device,
        inputs=[
            m_first,
            topo.n_tunings,
            len(topo.pols),
            delays,
            sc.tone_hz / cfg.rates.fs_in_hz,
            sc.tone_amplitude,
            sc.noise_rms,
            sc.seed,
            float(1 << cfg.adc.frac),
            float(cfg.adc.min_int),
            float(cfg.adc.max_int),
            out,
        ],
    )
    return out


def _row_stats(arr: wp.array, device: str) -> tuple[list[float], list[int]]:
    rows = arr.shape[0]
    sumsq = wp.zeros(rows, dtype=wp.float64, device=device)
    peak = wp.zeros(rows, dtype=wp.int32, device=device)
    if arr.shape[1]:
        wp.launch(stats_kernel, dim=rows, device=device, inputs=[arr, sumsq, peak])
    return sumsq.list(), peak.list()


def run_tone(sc: ToneScenario, base: Config | None = None, device: str = "cpu", out=print) -> dict:
    """Emulate a tone scenario; print per-stage statistics, the tone in each beam and a reference
    check of the first block through `out`; return the figures."""
    from ifproc import Emulator, ReferenceEmulator

    cfg = sc.configure(base)
    topo = cfg.topology
    emu = Emulator(cfg, sc.start_sample, device=device)
    fs_in = cfg.rates.fs_in_hz
    n_in_total, block = sc.input_extent(fs_in)
    m0 = emu.next_input_sample
    n_total = emu.outputs_ready(m0 + n_in_total)
    traffic = make_traffic(cfg, sc, n_total, emu)

    stages = ("fir", "coeff", "product")
    sums = {s: [0.0] * len(topo.paths) for s in stages}
    sums["beam"] = [0.0] * topo.n_beams
    peaks = {s: [0] * len(v) for s, v in sums.items()}
    tone = [0j] * topo.n_beams
    n_out = 0
    first_block = []
    t0 = time.perf_counter()

    def on_block(x, r) -> None:
        nonlocal tone, n_out
        if not first_block:
            first_block[:] = (x, r)
        for s, arr in (*((s, r.taps[s]) for s in stages), ("beam", r.beams)):
            ss, pk = _row_stats(arr, device)
            sums[s] = [a + b for a, b in zip(sums[s], ss)]
            peaks[s] = [max(a, b) for a, b in zip(peaks[s], pk)]
        re = wp.zeros(topo.n_beams, dtype=wp.float64, device=device)
        im = wp.zeros(topo.n_beams, dtype=wp.float64, device=device)
        if r.n_samples:
            for j in range(topo.n_beams):  # beam 0 rotates the tone by beam0_rotation_hz
                f = sc.tone_hz + (sc.beam0_rotation_hz if j % topo.beams_per_tuning == 0 else 0.0)
                wp.launch(
                    tone_kernel,
                    dim=1,
                    device=device,
                    inputs=[r.beams[j : j + 1], r.first_sample, f / cfg.rates.fs_out_hz, re[j : j + 1], im[j : j + 1]],
                )
        tone = [t + complex(a, b) * r.n_samples for t, a, b in zip(tone, re.list(), im.list())]
        n_out += r.n_samples

    run_blocks(emu, traffic, n_in_total, block, device, taps=True, on_block=on_block)
    elapsed = time.perf_counter() - t0
    emu.close()

    fracs = {
        "fir": cfg.fir.out.format,
        "coeff": cfg.coeff.out.format,
        "product": cfg.product.format,
        "beam": cfg.beam.format,
    }
    out(
        f"ifproc run: tone scenario {sc.name}: {topo.n_antennas} antennas x {len(topo.pols)} pols x "
        f"{topo.n_tunings} tuning x "
        f"{topo.beams_per_tuning} beams = {len(topo.paths)} paths, {topo.n_beams} beam outputs"
    )
    out(
        f"  {sc.duration_ms:g} ms: {n_in_total} input samples per stream at {fs_in / 1e6:g} MS/s -> {n_out} output "
        f"samples at {cfg.rates.fs_out_hz / 1e6:g} MS/s, {n_out // cfg.rates.coeff_period_samples + 1} coefficient "
        f"epochs of {cfg.rates.coeff_period_samples} samples"
    )
    out(
        f"  emulated in {elapsed:.2f} s on {device} ({len(topo.paths) * n_out / elapsed / 1e6:.1f} path-MS/s "
        "including stimulus synthesis and statistics)"
    )
    out("")
    out(f"  {'stage':<8} {'format':<24} {'rms (FS)':>9} {'peak code':>10} {'of max':>7} {'saturations':>12}")
    figures: dict = {"n_output_samples": n_out, "stages": {}}
    for s in ("fir", "coeff", "product", "beam"):
        fmt = fracs[s]
        n_vals = 2 * n_out * len(sums[s])
        rms = math.sqrt(sum(sums[s]) / max(1, n_vals)) / (1 << fmt.frac)
        pk = max(peaks[s])
        sat = sum(emu.saturation_totals[s])
        rq = {"fir": cfg.fir.out, "coeff": cfg.coeff.out, "product": cfg.product, "beam": cfg.beam}[s]
        out(f"  {s:<8} {rq.describe():<24} {rms:>9.4f} {pk:>10d} {pk / fmt.max_int:>7.1%} {sat:>12d}")
        figures["stages"][s] = {"rms_full_scale": rms, "peak_code": pk, "saturations": sat}
    tone_beams = range(topo.n_beams) if sc.traffic == "rtl" else ()  # corner traffic feeds no tone
    if tone_beams:
        out("")
    for j in tone_beams:
        amp = abs(tone[j]) / max(1, n_out) / (1 << cfg.beam.format.frac)
        db = 20 * math.log10(amp / sc.tone_amplitude) if amp > 0 else float("-inf")
        pol, rest = divmod(j, topo.n_tunings * topo.beams_per_tuning)
        out(
            f"  beam {j} (pol {topo.pols[pol]}, beam {rest % topo.beams_per_tuning}): tone amplitude {amp:.5f} FS "
            f"= {db:+.1f} dB re the tone at one antenna"
        )
        figures.setdefault("tone_db", []).append(db)

    x, r = first_block
    n_chk = min(REFERENCE_CHECK_SAMPLES, x.shape[1])
    ref = ReferenceEmulator(cfg, sc.start_sample)
    make_traffic(cfg, sc, n_total, ref).queue(ref.outputs_ready(m0 + n_chk) + 1)
    rr = ref.process(x[:, :n_chk, :] if n_chk < x.shape[1] else x)
    flat, n_blk = r.beams.list(), r.n_samples
    got = [flat[2 * j * n_blk : 2 * (j * n_blk + rr.n_samples)] for j in range(topo.n_beams)]
    want = [[v for iq in row for v in iq] for row in rr.beams]
    ok = got == want
    out("")
    out(
        f"  reference check: first {rr.n_samples} output samples of all beams "
        f"{'bit-exact with' if ok else 'DIFFER from'} the pure-Python reference"
    )
    figures["reference_bit_exact"] = ok
    return figures
