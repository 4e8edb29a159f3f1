"""The embedded default emulation behind ``ifproc run`` (and ``make run``).

Four antennas, both pols, one tuning, two beams; 2 ms of data with 10 kHz coefficient epochs.
Each antenna sees the same complex tone (a stand-in for a source) at its own geometric delay, plus
independent receiver noise.  The delay registers align the antennas; beam 0 weights them equally
with a slowly rotating phase (exercising a1, b1), beam 1 with phases 2*pi*a/4 so that the aligned
tone cancels (a null).  The run prints per-stage statistics, saturation counters, the tone power in
each beam, and checks a prefix against the pure-Python reference.
"""
from __future__ import annotations

import cmath
import math
import time
from dataclasses import dataclass

import warp as wp

from ifproc.datapath.config import Config, Rates, Topology
from ifproc.datapath.emulator import Emulator
from ifproc.errors import InputError
from ifproc.datapath.reference import ReferenceEmulator


@dataclass(frozen=True)
class DemoScenario:
    duration_ms: float = 2.0
    block_ms: float = 0.5
    tone_hz: float = 12.5e6  # baseband offset of the tone
    tone_amplitude: float = 0.25  # of ADC full scale
    noise_rms: float = 0.15  # per component, of ADC full scale
    geometric_delays_samples: tuple[float, ...] = (0.0, 250.3, 517.77, 803.125)
    delay_center_samples: float = 1000.0
    beam0_rotation_hz: float = 1000.0
    seed: int = 1
    reference_check_samples: int = 1550  # input samples per stream checked against the reference

    def __post_init__(self) -> None:
        for name, lo, hi in (("duration_ms", 0.01, 60_000.0), ("block_ms", 0.01, 1000.0)):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not lo <= v <= hi:
                raise InputError(f"{name}: {v!r} must be a number of milliseconds in [{lo}, {hi}]")


def demo_config(base: Config | None = None) -> Config:
    base = base or Config()
    n_ant = len(DemoScenario.geometric_delays_samples)
    return base.replace(topology=Topology(n_antennas=n_ant, pols=("X", "Y"), n_tunings=1, beams_per_tuning=2),
                        rates=Rates(base.rates.fs_in_hz, base.rates.fs_out_hz, coeff_period_samples=10_300))


@wp.kernel(enable_backward=False)
def stimulus_kernel(m_first: wp.int64, n_tunings: wp.int32, n_pols: wp.int32, delays: wp.array(dtype=wp.float64),
                    f_norm: wp.float64, amp: wp.float64, noise: wp.float64, seed: wp.int32, scale: wp.float64,
                    lo: wp.float64, hi: wp.float64, out: wp.array3d(dtype=wp.int16)):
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
def tone_kernel(x: wp.array3d(dtype=wp.int32), n0: wp.int64, f_norm: wp.float64,
                re: wp.array(dtype=wp.float64), im: wp.array(dtype=wp.float64)):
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


def _loads(emu, cfg: Config, sc: DemoScenario, n_end: int) -> None:
    topo = cfg.topology
    one = 1 << cfg.delay.frac_bits
    period = cfg.rates.coeff_period_samples
    c0 = 1 << cfg.coeff.reg_frac
    c1 = 1 << (cfg.coeff.reg_frac + cfg.coeff.slope_shift)
    n_ant = topo.n_antennas
    for p, (a, pol, t, b) in enumerate(topo.paths):
        tau = sc.delay_center_samples - sc.geometric_delays_samples[a]
        emu.load_delay(p, 0, round(tau * one), 0)

        def weight(n: int) -> complex:
            if b == 0:
                return cmath.exp(2j * math.pi * sc.beam0_rotation_hz * n / cfg.rates.fs_out_hz) / n_ant
            return cmath.exp(2j * math.pi * a / n_ant) / n_ant

        for n in range(0, n_end, period):
            w0, w1 = weight(n), weight(n + period)  # endpoint interpolation over the epoch
            emu.load_coeff(p, n, round(w0.real * c0), round((w1.real - w0.real) / period * c1),
                           round(w0.imag * c0), round((w1.imag - w0.imag) / period * c1))


def stimulus(cfg: Config, sc: DemoScenario, m_first: int, n: int, device: str) -> wp.array:
    topo = cfg.topology
    out = wp.empty((topo.n_streams, n, 2), dtype=wp.int16, device=device)
    delays = wp.array(list(sc.geometric_delays_samples), dtype=wp.float64, device=device)
    wp.launch(stimulus_kernel, dim=(topo.n_streams, n), device=device,
              inputs=[m_first, topo.n_tunings, len(topo.pols), delays, sc.tone_hz / cfg.rates.fs_in_hz,
                      sc.tone_amplitude, sc.noise_rms, sc.seed, float(1 << cfg.adc.frac),
                      float(cfg.adc.min_int), float(cfg.adc.max_int), out])
    return out


def _row_stats(arr: wp.array, device: str) -> tuple[list[float], list[int]]:
    rows = arr.shape[0]
    sumsq = wp.zeros(rows, dtype=wp.float64, device=device)
    peak = wp.zeros(rows, dtype=wp.int32, device=device)
    if arr.shape[1]:
        wp.launch(stats_kernel, dim=rows, device=device, inputs=[arr, sumsq, peak])
    return sumsq.list(), peak.list()


def run_demo(base: Config | None = None, scenario: DemoScenario | None = None, device: str = "cpu",
             out=print) -> dict:
    """Run the default emulation; print a report through `out`; return its figures."""
    sc = scenario or DemoScenario()
    cfg = demo_config(base)
    topo = cfg.topology
    emu = Emulator(cfg, device=device)
    fs_in = cfg.rates.fs_in_hz
    n_in_total = round(sc.duration_ms * 1e-3 * fs_in)
    block = max(1, round(sc.block_ms * 1e-3 * fs_in))
    _loads(emu, cfg, sc, emu.outputs_ready(n_in_total) + cfg.rates.coeff_period_samples)

    stages = ("fir", "coeff", "product")
    sums = {s: [0.0] * len(topo.paths) for s in stages}
    sums["beam"] = [0.0] * topo.n_beams
    peaks = {s: [0] * len(v) for s, v in sums.items()}
    tone = [0j] * topo.n_beams
    n_out = 0
    first_block = None
    t0 = time.perf_counter()
    for m in range(0, n_in_total, block):
        x = stimulus(cfg, sc, m, min(block, n_in_total - m), device)
        r = emu.process(x, taps=True)
        if first_block is None:
            first_block = (x, r)
        for s, arr in (*((s, r.taps[s]) for s in stages), ("beam", r.beams)):
            ss, pk = _row_stats(arr, device)
            sums[s] = [a + b for a, b in zip(sums[s], ss)]
            peaks[s] = [max(a, b) for a, b in zip(peaks[s], pk)]
        re = wp.zeros(topo.n_beams, dtype=wp.float64, device=device)
        im = wp.zeros(topo.n_beams, dtype=wp.float64, device=device)
        if r.n_samples:
            for j in range(topo.n_beams):  # beam 0 rotates the tone by beam0_rotation_hz
                f = sc.tone_hz + (sc.beam0_rotation_hz if j % topo.beams_per_tuning == 0 else 0.0)
                wp.launch(tone_kernel, dim=1, device=device,
                          inputs=[r.beams[j:j + 1], r.first_sample, f / cfg.rates.fs_out_hz, re[j:j + 1], im[j:j + 1]])
        tone = [t + complex(a, b) * r.n_samples for t, a, b in zip(tone, re.list(), im.list())]
        n_out += r.n_samples
    elapsed = time.perf_counter() - t0

    fracs = {"fir": cfg.fir.out.format, "coeff": cfg.coeff.out.format, "product": cfg.product.format,
             "beam": cfg.beam.format}
    out(f"ifproc default emulation: {topo.n_antennas} antennas x {len(topo.pols)} pols x {topo.n_tunings} tuning x "
        f"{topo.beams_per_tuning} beams = {len(topo.paths)} paths, {topo.n_beams} beam outputs")
    out(f"  {sc.duration_ms:g} ms: {n_in_total} input samples per stream at {fs_in / 1e6:g} MS/s -> {n_out} output "
        f"samples at {cfg.rates.fs_out_hz / 1e6:g} MS/s, {n_out // cfg.rates.coeff_period_samples + 1} coefficient "
        f"epochs of {cfg.rates.coeff_period_samples} samples")
    out(f"  emulated in {elapsed:.2f} s on {device} ({len(topo.paths) * n_out / elapsed / 1e6:.1f} path-MS/s "
        "including stimulus synthesis and statistics)")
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
    out("")
    for j in range(topo.n_beams):
        amp = abs(tone[j]) / max(1, n_out) / (1 << cfg.beam.format.frac)
        db = 20 * math.log10(amp / sc.tone_amplitude) if amp > 0 else float("-inf")
        pol, rest = divmod(j, topo.n_tunings * topo.beams_per_tuning)
        out(f"  beam {j} (pol {topo.pols[pol]}, beam {rest % topo.beams_per_tuning}): tone amplitude {amp:.5f} FS "
            f"= {db:+.1f} dB re the tone at one antenna")
        figures.setdefault("tone_db", []).append(db)

    x, r = first_block
    n_chk = min(sc.reference_check_samples, x.shape[1])
    ref = ReferenceEmulator(cfg)
    _loads(ref, cfg, sc, ref.outputs_ready(n_chk) + cfg.rates.coeff_period_samples)
    rr = ref.process(x[:, :n_chk, :] if n_chk < x.shape[1] else x)
    flat, n_blk = r.beams.list(), r.n_samples
    got = [flat[2 * j * n_blk:2 * (j * n_blk + rr.n_samples)] for j in range(topo.n_beams)]
    want = [[v for iq in row for v in iq] for row in rr.beams]
    ok = got == want
    out("")
    out(f"  reference check: first {rr.n_samples} output samples of all beams "
        f"{'bit-exact with' if ok else 'DIFFER from'} the pure-Python reference")
    figures["reference_bit_exact"] = ok
    return figures
