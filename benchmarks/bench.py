"""Throughput of the ifproc emulator on the CPU: full chain, where the time goes, NumPy and reference baselines.

    python benchmarks/bench.py [--json out/bench.json] [--quick]

Units.  One output sample (103 MS/s) of one signal path is a "path-sample"; MS/s are millions of
them per second of wall time (the realtime target for one path is 103 MS/s).  Section 5 also gives
the fused kernel per beam-output sample.  ns/sample is the inverse of MS/s per path-sample.

Noise.  The machine may be shared, so every section runs its variants interleaved in rounds (order
rotated every round) so that a burst of foreign load hits all variants alike.  Each round calls a
variant twice and times the second call: a streaming emulator finds its buffers in the caches, but
the first call after another variant (NumPy's temporaries, the reference's lists) pays for what
that variant evicted.  The first two rounds (WARMUP) are dropped (first-touch page faults, the
Emulator's two alternating buffers); each figure is the median and the best over the remaining
rounds (11; --quick: 5 rounds of 2.5 ms blocks, about 15 s in all).  Ratios are per-round ratios
(median) and ratios of bests, always between figures of this run.  The exit status is 1 if any
bit-exactness check fails (NumPy, reference, stepping == closed form, micro-kernels == Emulator).

Sections (default widths and modes, ``Config()`` apart from the topology):

1. Full chain: ``Emulator.process`` end to end on steady-state blocks of 10 ms of input (1.03M
   outputs per path; the same input array every block), with fresh delay and coefficient loads at
   every 1 ms epoch, for 1 path and for 16 paths (4 antennas x 2 pols x 1 tuning x 2 beams),
   n_threads=1 and n_threads=os.cpu_count().
2a. In place: during the n_threads=1 calls of section 1, ``wp.launch`` is wrapped by a timer (CPU
   launches are synchronous), giving append_kernel (input -> packed history) and the fused
   path_kernel (stages b1-e, beam sum included: ``ifproc.datapath.fused_kernel.PATH_KERNELS``) of the very same
   calls; "host" is the rest of ``process`` (register tables, buffers, read-back of counters).
   These rows add up to the chain.
2b. Micro-kernels (defined below, one host thread, a run of CHUNK_SAMPLES outputs per kernel
   thread as in path_kernel, 1-D arrays and launches as there): each calls the stage wp.funcs alone
   and stores its result.  "position closed form" evaluates wp_position (two divisions) at every
   sample; "position stepping" does so once per run and then advances with wp_advance, as path_kernel
   does; "position + FIR" adds the FIR on the packed history (eight loads per sample from a flat
   int64 array, wp_fir_packed_sum + wp_unpack_iq or wp_fir_sums as ``ifproc.datapath.fir.swar_ok`` says, then wp_fir);
   "coefficient" is the accumulator form (wp_coeff_start where a run or epoch starts, += a1 per
   sample, wp_coeff); "complex multiply" is wp_cmul over precomputed FIR/coefficient arrays.  How
   to read them: each is the cost of a stage in isolation, paying its own loop and its own stores
   (and, for the multiply, loads of what the FIR and coefficient stages produced); the FIR alone is
   roughly "position + FIR" minus "position, stepping".  They are not additive: the fused
   path_kernel slides the FIR window through registers (one or two new loads per sample instead of
   eight) and runs everything after the FIR sums eight outputs at a time in SIMD lanes (its pass
   2), which these scalar micro-kernels do not; it also carries bookkeeping that no micro-kernel
   has (delay-segment and epoch events, the window bounds check, saturation counts, the beam mode
   branch, the beam store, a scratch round trip between its two passes).  Compare the fused
   kernel in place (2a) with the sum "position + FIR" + "coefficient" + "complex multiply"
   printed below the micro rows: the same order, not the same number.  The micro-kernels' outputs
   are checked against the Emulator's taps (the FIR over the first delay segment, which is all
   the micro-kernel models).
3. NumPy: the same chain vectorized by a user in int64 NumPy (benchmarks/numpy_chain.py), one path,
   one steady-state block, checked ``==`` against the Emulator's fir/coeff/product taps and
   saturation counts.
4. Reference: ``ReferenceEmulator.process`` on blocks of a few thousand outputs of one path, checked
   against an Emulator on the same blocks.
5. Beams of many paths: the beam sum has no kernel of its own any more (path_kernel adds each
   path's products into an exact int64 sum per output, path by path over a run, and requantizes
   the sum at the end of the run).  Its cost is measured as ``Emulator.process`` (1 host thread,
   kernels timed in place as in 2a) on one beam of 42 and one of 350 antennas (one pol, one
   tuning) against one beam of 1 antenna, whose products go straight to the beam output: the
   fused kernel's path-samples/s, and the extra ns per path-sample that a beam of many paths
   costs over a one-path beam, in the same run.  That difference is the sum's int64 store or
   read-modify-write per path-sample plus the final pass (one load and one wp_beam per beam-sample,
   i.e. divided by the number of paths), minus what the one-path beam spends per path-sample on
   its own wp_beam (two requantizations, the pair stores, a saturation count).  It can be negative:
   on the development machine (2 cores, Xeon) the one-path beam ran about 4 ns per path-sample
   slower, so the read-modify-write is cheaper than requantizing every product.
6. Memory: peak RSS of a fresh process (``python -c``, all cores) that streams 10 ms and 1 s
   (quick: 100 ms) of one path in 1 ms blocks generated on the fly: bounded if the two are close.
   The figure is VmHWM from /proc/self/status; ru_maxrss is printed too, but in a child on Linux it
   also counts the parent's resident set at the fork, so these children run first, while the
   benchmark process is still small.
7. Sweep (``--sweep``; ``--sweep-only`` runs just this, ~2-3 min on the 2-core machine, most of it
   the input simulation): one full-array paper-11ghz point as ``ifproc sweep --scenario paper-11ghz
   --antennas all --ms 2.6`` runs it (350 antennas, one pol, 0.1 ms settle + 2.5 ms window, default
   widths, 1 kHz updates), each stage in a fresh process (host.sweep): the ADC input simulated once
   into the cache (every core), then the point twice on one emulator thread with the input cached:
   the first also computes and caches the wide-width reference of the beam SNR (as the first point
   of a width sweep, and every point of an update-rate sweep, do), the second reads it (every other
   point of a width sweep).  Per stage: wall seconds and VmHWM.  Warp compiles a kernel variant the
   first time a machine meets it (cached in warp's kernel cache afterwards); a first-ever run pays
   that in the first point.
8. The full ATA configuration: 42 antennas x 2 pols x 4 tunings x 4 beams (1,344 paths, 336
   streams; default widths), in a fresh process (all cores) so that its peak RSS (VmHWM) is its
   own: ``Emulator.process`` on steady-state blocks of 1 ms of input (103,000 outputs per path),
   with a host's register traffic: at every 1 ms epoch one delay load per stream, the same for the
   4 beams of a tuning, and one coefficient load per path (each beam steered by its own).  The
   same emulator runs alternately with ``share_fir`` on (one position/FIR computation per stream:
   336 for 1,344 paths) and off (one per path), in path-MS/s and as a fraction of real time
   (103 MS/s for each of the 1,344 paths).  Then the same on one host thread, timed by that
   thread's CPU time (``time.thread_time``) in blocks of 0.1 ms: the work the shared FIR saves,
   which a neighbour busy on the other vCPU of a shared machine does not blur as it does the wall
   time of two threads (only the ATA-42).  The ATA-350 (350 antennas, 11,200 paths, 2,800
   streams) follows with blocks of 0.1 ms, which keep its history near 1 GiB.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np
import warp as wp

from ifproc import Config, Emulator, ReferenceEmulator, Topology, __version__
from ifproc.datapath.cmul import wp_cmul
from ifproc.datapath.coeff import wp_coeff, wp_coeff_start
from ifproc.datapath.config import TAP_STAGES
from ifproc.datapath.emulator import CHUNK_SAMPLES
from ifproc.datapath.fir import swar_ok, vec8l, wp_fir, wp_fir_packed_sum, wp_fir_sums, wp_unpack_iq
from ifproc.datapath.fused_kernel import PATH_KERNELS, PathParams, path_params
from ifproc.datapath.resampler import wp_advance, wp_delay_register, wp_position, wp_segment_steps, wp_state_at

sys.path.insert(0, str(Path(__file__).resolve().parent))
from numpy_chain import path_chain

WARMUP = 2
SEED = 1
REALTIME_MSPS = 103.0
# block input samples (10 ms / 2.5 ms), timed rounds, reference block input samples, section 5's one-beam
# topologies (antennas, outputs per block; the first, of 1 antenna, is the baseline), streaming durations.
FULL = {
    "block_in": 1_550_000,
    "rounds": 11,
    "ref_in": 4_650,
    "beam": ((1, 1 << 18), (42, 1 << 16), (350, 1 << 13)),
    "rss_s": (0.01, 1.0),
    # section 8: (antennas, input samples per block, timed rounds, input samples per block of the
    # one-thread CPU-time measurement or 0 for none): the ATA-42 and the ATA-350
    "ata": ((42, 155_000, 7, 15_500), (350, 15_500, 5, 0)),
}
QUICK = {
    "block_in": 387_500,
    "rounds": 5,
    "ref_in": 1_550,
    "beam": ((1, 1 << 17), (42, 1 << 15), (350, 1 << 12)),
    "rss_s": (0.01, 0.1),
    "ata": ((42, 155_000, 3, 15_500),),
}
# Tiny sizes for tests/benchmarks/test_bench_smoke.py: every section but the streaming children, figures meaningless.
SMOKE = {
    "block_in": 15_500,
    "rounds": 1,
    "ref_in": 310,
    "beam": ((1, 1 << 12), (42, 1 << 10), (350, 1 << 9)),
    "rss_s": (),
    "ata": ((42, 1_550, 1, 1_550),),
}
TAU0_SAMPLES = 1000.5  # delays of about 1000 input samples (the paper's tau_max)
# What Emulator.process launches, in order: warp kernel key -> the name used in rows and JSON keys.
# The four variants of the fused kernel (ifproc.datapath.fused_kernel.PATH_KERNELS) share one key.
KERNELS = {"append_kernel": "append_kernel", **{k.key: "path_kernel" for k in PATH_KERNELS.values()}}
PARTS = ("append_kernel", "path_kernel")  # the names, in launch order
KERNEL_LABELS = {
    "append_kernel": "append_kernel",
    "path_kernel": "path_kernel (b1-e fused, incl. beam sum)",
    "host": "host (rest of process)",
}


# -- scenario --------------------------------------------------------------------------------------
def make_config(n_antennas: int = 1, pols: tuple[str, ...] = ("X",), beams_per_tuning: int = 1) -> Config:
    return Config(topology=Topology(n_antennas=n_antennas, pols=pols, n_tunings=1, beams_per_tuning=beams_per_tuning))


def epoch_loads(cfg: Config, rng: np.random.Generator) -> tuple[tuple[int, int], tuple[int, int, int, int]]:
    """One epoch's registers of one path, as a host would load them: ((tau0, tau1), (a0, a1, b0, b1)).

    Delay 1000.5 +- 4 input samples changing by up to +-6 samples/s; coefficient of amplitude 0.9
    at a random phase, rotating at up to +-50 Hz (linearized over the epoch, so |c| stays < 2).
    """
    d, c = cfg.delay, cfg.coeff
    tau0 = round((TAU0_SAMPLES + rng.uniform(-4.0, 4.0)) * (1 << d.frac_bits))
    tau1 = int(rng.integers(-65_000, 65_001))  # LSB 2**-40 sample/sample: 65,000 ~ 6 samples/s
    phi = rng.uniform(0.0, 2 * math.pi)
    w = 2 * math.pi * rng.uniform(-50.0, 50.0) / cfg.rates.fs_out_hz  # rad per output sample
    one, one_slope = 0.9 * (1 << c.reg_frac), 0.9 * (1 << (c.reg_frac + c.slope_shift))
    coeff = (
        round(one * math.cos(phi)),
        round(-one_slope * w * math.sin(phi)),
        round(one * math.sin(phi)),
        round(one_slope * w * math.cos(phi)),
    )
    return (tau0, tau1), coeff


def make_loads(cfg: Config, n_until: int) -> tuple[list[list[tuple]], list[list[tuple]]]:
    """Per path: a delay load and a coefficient load at every epoch boundary in [0, n_until)."""
    rng = np.random.default_rng(SEED)
    period = cfg.rates.coeff_period_samples
    delays, coeffs = [], []
    for _ in cfg.topology.paths:
        per_epoch = [(n, *epoch_loads(cfg, rng)) for n in range(0, n_until, period)]
        delays.append([(n, *d) for n, d, _ in per_epoch])
        coeffs.append([(n, *c) for n, _, c in per_epoch])
    return delays, coeffs


def make_shared_loads(cfg: Config, n_until: int) -> tuple[list[list[tuple]], list[list[tuple]]]:
    """As make_loads, but the paths of one stream (the beams of a tuning) share each epoch's delay
    load, as a host that steers its beams by their coefficients alone loads them."""
    rng = np.random.default_rng(SEED)
    topo = cfg.topology
    period = cfg.rates.coeff_period_samples
    delays, coeffs = [[] for _ in topo.paths], [[] for _ in topo.paths]
    for n in range(0, n_until, period):
        by_stream = {}
        for p, (a, pol, t, _) in enumerate(topo.paths):
            delay, coeff = epoch_loads(cfg, rng)
            delays[p].append((n, *by_stream.setdefault(topo.stream_index(a, pol, t), delay)))
            coeffs[p].append((n, *coeff))
    return delays, coeffs


def queue_loads(emu, loads: tuple[list[list[tuple]], list[list[tuple]]]) -> None:
    delays, coeffs = loads
    for p, (dl, cl) in enumerate(zip(delays, coeffs)):
        for ld in dl:
            emu.load_delay(p, *ld)
        for ld in cl:
            emu.load_coeff(p, *ld)


def make_input(cfg: Config, n_in: int, rng: np.random.Generator) -> np.ndarray:
    """int8 ADC samples, Gaussian with sigma = 40 codes (clipped at the rails: some FIR saturation),
    drawn stream by stream: the float temporaries of one stream, not of all 336 of the ATA."""
    x = np.empty((cfg.topology.n_streams, n_in, 2), np.int8)
    for row in x:
        row[:] = np.clip(np.rint(rng.normal(0.0, 40.0, row.shape)), cfg.adc.min_int, cfg.adc.max_int)
    return x


def outputs_per_block(cfg: Config, block_in: int) -> int:
    r_num, r_den = cfg.rates.ratio
    return block_in * r_den // r_num


# -- timing machinery ------------------------------------------------------------------------------
Variant = Callable[[], tuple[int, dict[str, float]]]  # one call: (samples, {part: seconds})


def interleave(variants: dict[str, Variant], rounds: int) -> dict[str, dict]:
    """Call every variant twice per round (order rotated each round) and time the second call;
    keep the rounds after WARMUP.  Returns name -> {"samples": [per round], "seconds": {part: [...]}}."""
    names = list(variants)
    out = {name: {"samples": [], "seconds": defaultdict(list)} for name in names}
    for r in range(WARMUP + rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            variants[name]()  # the caches as a stream finds them: hot with this variant's buffers
            samples, parts = variants[name]()
            if r >= WARMUP:
                out[name]["samples"].append(samples)
                for part, t in parts.items():
                    out[name]["seconds"][part].append(t)
    return out


def timed(fn: Callable[[], object]) -> tuple[float, object]:
    t0 = time.perf_counter()
    result = fn()
    return time.perf_counter() - t0, result


@contextlib.contextmanager
def launch_timer():
    """While active, wp.launch adds its wall time to the yielded dict under the kernel's name.
    CPU launches are synchronous, so the wall time of the call is the kernel's run time."""
    seconds: dict[str, float] = defaultdict(float)
    launch = wp.launch

    def timed_launch(kernel, *args, **kwargs):
        t0 = time.perf_counter()
        result = launch(kernel, *args, **kwargs)
        seconds[kernel.key] += time.perf_counter() - t0
        return result

    wp.launch = timed_launch
    try:
        yield seconds
    finally:
        wp.launch = launch


def row(label: str, unit: str, samples: list[int], seconds: list[float], chain: list[float] | None = None) -> dict:
    """Median and best of per-round (samples, seconds): seconds, MS/s, ns per sample, share of chain."""
    msps = [n / t / 1e6 for n, t in zip(samples, seconds)]
    r = {
        "label": label,
        "unit": unit,
        "samples_per_round": samples[-1],
        "rounds": len(seconds),
        "seconds": {"median": statistics.median(seconds), "best": min(seconds)},
        "msps": {"median": statistics.median(msps), "best": max(msps)},
        "ns_per_sample": {"median": 1e3 / statistics.median(msps), "best": 1e3 / max(msps)},
        "seconds_per_round": seconds,
        "msps_per_round": msps,
    }
    if chain is not None:
        r["share_of_chain"] = statistics.median(t / c for t, c in zip(seconds, chain))
    return r


def ratio(a: dict, b: dict) -> dict:
    """a's rate over b's: median of the per-round ratios, and the ratio of the bests."""
    per_round = [ra / rb for ra, rb in zip(a["msps_per_round"], b["msps_per_round"])]
    return {"median": statistics.median(per_round), "best": a["msps"]["best"] / b["msps"]["best"]}


# -- 1, 2a, 3, 4: the chain, in place, NumPy and reference -----------------------------------------
def emulator_variant(cfg: Config, loads, block: np.ndarray, n_threads: int, in_place: bool) -> Variant:
    emu = Emulator(cfg, n_threads=n_threads)
    queue_loads(emu, loads)
    n_paths = len(cfg.topology.paths)

    def call():
        if not in_place:
            t, result = timed(lambda: emu.process(block))
            return n_paths * result.n_samples, {"chain": t}
        with launch_timer() as launched:
            t, result = timed(lambda: emu.process(block))
        return n_paths * result.n_samples, {"chain": t, **kernel_parts(launched, t)}

    return call


def kernel_parts(launched: dict[str, float], chain: float) -> dict[str, float]:
    """Seconds per kernel name (KERNELS) of one process() call, and "host", the rest of the call."""
    unknown = set(launched) - set(KERNELS)
    names = {KERNELS[k] for k in launched if k in KERNELS}
    if unknown or names != set(PARTS):
        raise RuntimeError(
            f"Emulator.process launched {sorted(launched)}, not {sorted(KERNELS)} "
            f"(one of each of {list(PARTS)}): the emulator has changed; update benchmarks/bench.py"
        )
    parts = dict.fromkeys(PARTS, 0.0)
    for key, t in launched.items():
        parts[KERNELS[key]] += t
    return {**parts, "host": chain - sum(parts.values())}


def chain_rows(name: str, timings: dict, threads: int) -> dict:
    unit = "path-sample"
    one, many = timings[f"{name}_1"], timings[f"{name}_all"]
    chain = one["seconds"]["chain"]
    rows = {
        f"{name}_1": row(f"{name}, n_threads=1", unit, one["samples"], chain),
        f"{name}_all": row(f"{name}, n_threads={threads}", unit, many["samples"], many["seconds"]["chain"]),
    }
    for part in (*PARTS, "host"):
        rows[f"{name}_1_{part}"] = row(f"  {KERNEL_LABELS[part]}", unit, one["samples"], one["seconds"][part], chain)
    return rows


def check_numpy(cfg: Config, loads, block: np.ndarray) -> tuple[bool, np.ndarray, int, int, dict]:
    """Two blocks through an Emulator with taps; NumPy on the same outputs must match them bit for bit.
    Returns (match, x history with its reset zeros, x_base, first output of block 2, block-2 taps)."""
    emu = Emulator(cfg)
    queue_loads(emu, loads)
    results = [emu.process(block, taps=True) for _ in range(2)]
    pad = (1 << cfg.delay.int_bits) + 8  # reset zeros before input sample 0
    x = np.concatenate([np.zeros((pad, 2), np.int64), block[0], block[0]])
    ok = True
    for res in results:
        n_lo, n_hi = res.first_sample, res.first_sample + res.n_samples
        taps, sat = path_chain(cfg, x, -pad, n_lo, n_hi, loads[0][0], loads[1][0])
        ok &= all(np.array_equal(taps[k], res.taps[k].numpy()[0]) for k in taps)
        ok &= all(sat[k] == res.saturation[k][0] for k in sat)
    last = results[-1]
    return ok, x, -pad, last.first_sample, {k: v.numpy()[0] for k, v in last.taps.items()}


def numpy_variant(cfg: Config, loads, x: np.ndarray, x_base: int, n_lo: int, n_out: int) -> Variant:
    def call():
        t, _ = timed(lambda: path_chain(cfg, x, x_base, n_lo, n_lo + n_out, loads[0][0], loads[1][0]))
        return n_out, {"chain": t}

    return call


def reference_variant(cfg: Config, loads, block: np.ndarray, ref_in: int, record: list) -> Variant:
    ref = ReferenceEmulator(cfg)
    queue_loads(ref, loads)
    state = {"m": 0}

    def call():
        piece = block[:, state["m"] : state["m"] + ref_in]
        state["m"] += ref_in
        t, result = timed(lambda: ref.process(piece, taps=True))
        record.append((piece, result))
        return result.n_samples, {"chain": t}

    return call


def check_reference(cfg: Config, loads, record: list) -> bool:
    emu = Emulator(cfg)
    queue_loads(emu, loads)
    ok = True
    for piece, want in record:
        got = emu.process(piece, taps=True)
        ok &= got.n_samples == want.n_samples and got.saturation == want.saturation
        pairs = [(got.taps[k], want.taps[k]) for k in TAP_STAGES] + [(got.beams, want.beams)]
        ok &= all(np.array_equal(g.numpy(), np.array(w, dtype=np.int64).reshape(g.shape)) for g, w in pairs)
    return ok


# -- 2b: stage micro-kernels ------------------------------------------------------------------------
# Every array is 1-D and every launch has a 1-D dim, as in ifproc.datapath.fused_kernel: warp then specializes the
# kernels for unit strides.  Struct fields read in the loops are copied to locals first (otherwise
# the compiler reloads them after every int64 store), and the loops are while loops, as in
# ifproc.datapath.fused_kernel (a range() loop also carries a test of the step's sign).
@wp.kernel(enable_backward=False)
def position_closed_kernel(
    prm: PathParams, n_eff: wp.int64, tau0: wp.int64, tau1: wp.int64, out: wp.array(dtype=wp.int64)
):
    c = wp.tid()
    i0 = c * prm.chunk
    n_lo = prm.n_lo
    r_num = prm.r_num
    r_den = prm.r_den
    frac_bits = prm.frac_bits
    n_ph = prm.n_phases
    rate_shift = prm.rate_shift
    i = i0
    i1 = wp.min(i0 + prm.chunk, prm.n_out)
    while i < i1:
        n = n_lo + wp.int64(i)
        tau = wp_delay_register(n, n_eff, tau0, tau1, rate_shift)
        m, ph, _rem = wp_position(n, tau, r_num, r_den, frac_bits, n_ph)
        out[i] = m * n_ph + ph
        i = i + 1


@wp.func
def run_start(prm: PathParams, n: wp.int64, n_eff: wp.int64, tau0: wp.int64, tau1: wp.int64):
    """The fused kernel's stepping state at the first output n of a run and its steps
    (ifproc.datapath.resampler.wp_state_at, wp_segment_steps)."""
    m, ph, rem, tacc = wp_state_at(
        n, n_eff, tau0, tau1, prm.r_num, prm.r_den, prm.frac_bits, prm.n_phases, prm.rate_shift
    )
    t1_lo, dm0, dph0, drem0, dm1, dph1, drem1 = wp_segment_steps(
        tau1, prm.r_num, prm.r_den, prm.frac_bits, prm.n_phases, prm.rate_shift
    )
    return m, ph, rem, tacc, t1_lo, dm0, dph0, drem0, dm1, dph1, drem1


@wp.kernel(enable_backward=False)
def position_step_kernel(
    prm: PathParams, n_eff: wp.int64, tau0: wp.int64, tau1: wp.int64, out: wp.array(dtype=wp.int64)
):
    c = wp.tid()
    i0 = c * prm.chunk
    m, ph, rem, tacc, t1_lo, dm0, dph0, drem0, dm1, dph1, drem1 = run_start(
        prm, prm.n_lo + wp.int64(i0), n_eff, tau0, tau1
    )
    n_ph = prm.n_phases
    one_rs = wp.int64(1) << prm.rate_shift
    two_s = prm.r_den * (wp.int64(2) << prm.frac_bits)
    i = i0
    i1 = wp.min(i0 + prm.chunk, prm.n_out)
    while i < i1:
        out[i] = m * n_ph + ph
        m, ph, rem, tacc = wp_advance(m, ph, rem, tacc, t1_lo, one_rs, two_s, n_ph, dm0, dph0, drem0, dm1, dph1, drem1)
        i = i + 1


def _make_position_fir_kernel(swar: bool):
    """Position stepping + FIR on the packed history (ifproc.datapath.fir.wp_pack_iq), one variant per sums function."""

    @wp.kernel(enable_backward=False)
    def position_fir_kernel(
        prm: PathParams,
        n_eff: wp.int64,
        tau0: wp.int64,
        tau1: wp.int64,
        x: wp.array(dtype=wp.int64),
        taps: wp.array(dtype=vec8l),
        out: wp.array(dtype=wp.int32),
        sat: wp.array(dtype=wp.int32),
    ):
        c = wp.tid()
        i0 = c * prm.chunk
        m, ph, rem, tacc, t1_lo, dm0, dph0, drem0, dm1, dph1, drem1 = run_start(
            prm, prm.n_lo + wp.int64(i0), n_eff, tau0, tau1
        )
        n_ph = prm.n_phases
        one_rs = wp.int64(1) << prm.rate_shift
        two_s = prm.r_den * (wp.int64(2) << prm.frac_bits)
        x_base = prm.x_base
        rq_fir = prm.rq_fir
        n_sat = wp.int32(0)
        i = i0
        i1 = wp.min(i0 + prm.chunk, prm.n_out)
        while i < i1:
            jj = int(m - wp.int64(3) - x_base)
            if wp.static(swar):
                s_i, s_q = wp_unpack_iq(
                    wp_fir_packed_sum(
                        taps[int(ph)],
                        x[jj],
                        x[jj + 1],
                        x[jj + 2],
                        x[jj + 3],
                        x[jj + 4],
                        x[jj + 5],
                        x[jj + 6],
                        x[jj + 7],
                    )
                )
            else:
                s_i, s_q = wp_fir_sums(
                    taps[int(ph)], x[jj], x[jj + 1], x[jj + 2], x[jj + 3], x[jj + 4], x[jj + 5], x[jj + 6], x[jj + 7]
                )
            yi, yq, sf = wp_fir(s_i, s_q, rq_fir)
            out[2 * i] = wp.int32(yi)
            out[2 * i + 1] = wp.int32(yq)
            n_sat = n_sat + sf
            m, ph, rem, tacc = wp_advance(
                m, ph, rem, tacc, t1_lo, one_rs, two_s, n_ph, dm0, dph0, drem0, dm1, dph1, drem1
            )
            i = i + 1
        sat[c] = n_sat

    return position_fir_kernel


POSITION_FIR_KERNELS = {swar: _make_position_fir_kernel(swar) for swar in (False, True)}


@wp.kernel(enable_backward=False)
def coeff_only_kernel(
    prm: PathParams,
    regs: wp.array(dtype=wp.int64),
    first_epoch: wp.int64,
    out: wp.array(dtype=wp.int32),
    sat: wp.array(dtype=wp.int32),
):
    """regs: [4 * (epoch - first_epoch) + (a0, a1, b0, b1)], one row past the last epoch of the block."""
    c = wp.tid()
    i0 = c * prm.chunk
    period = prm.period
    scale = prm.slope_scale
    rq_coeff = prm.rq_coeff
    n0 = prm.n_lo + wp.int64(i0)
    e = int(n0 / period - first_epoch)
    t = n0 - (n0 / period) * period
    ra1 = regs[4 * e + 1]
    rb1 = regs[4 * e + 3]
    acc_a = wp_coeff_start(regs[4 * e], ra1, t, scale)
    acc_b = wp_coeff_start(regs[4 * e + 2], rb1, t, scale)
    n_sat = wp.int32(0)
    i = i0
    i1 = wp.min(i0 + prm.chunk, prm.n_out)
    while i < i1:
        a, b, sc = wp_coeff(acc_a, acc_b, rq_coeff)
        out[2 * i] = wp.int32(a)
        out[2 * i + 1] = wp.int32(b)
        n_sat = n_sat + sc
        acc_a = acc_a + ra1
        acc_b = acc_b + rb1
        t = t + wp.int64(1)
        if t == period:
            t = wp.int64(0)
            e = e + 1
            ra1 = regs[4 * e + 1]
            rb1 = regs[4 * e + 3]
            acc_a = wp_coeff_start(regs[4 * e], ra1, t, scale)
            acc_b = wp_coeff_start(regs[4 * e + 2], rb1, t, scale)
        i = i + 1
    sat[c] = n_sat


@wp.kernel(enable_backward=False)
def cmul_only_kernel(
    prm: PathParams,
    fir: wp.array(dtype=wp.int32),
    coeff: wp.array(dtype=wp.int32),
    out: wp.array(dtype=wp.int32),
    sat: wp.array(dtype=wp.int32),
):
    c = wp.tid()
    i0 = c * prm.chunk
    rq_product = prm.rq_product
    n_sat = wp.int32(0)
    i = i0
    i1 = wp.min(i0 + prm.chunk, prm.n_out)
    while i < i1:
        re, im, sp = wp_cmul(
            wp.int64(fir[2 * i]),
            wp.int64(fir[2 * i + 1]),
            wp.int64(coeff[2 * i]),
            wp.int64(coeff[2 * i + 1]),
            rq_product,
        )
        out[2 * i] = wp.int32(re)
        out[2 * i + 1] = wp.int32(im)
        n_sat = n_sat + sp
        i = i + 1
    sat[c] = n_sat


MICRO_KERNELS = (
    position_closed_kernel,
    position_step_kernel,
    *POSITION_FIR_KERNELS.values(),
    coeff_only_kernel,
    cmul_only_kernel,
)


def micro_params(cfg: Config, n_lo: int, n_out: int, x_base: int, x_len: int) -> PathParams:
    """PathParams of one path (one stream, one beam) in one launch: the configuration's fields as the
    Emulator sets them (ifproc.datapath.fused_kernel.path_params), then this launch's."""
    prm = path_params(cfg, CHUNK_SAMPLES, swar_ok(cfg))
    prm.n_lo, prm.n_out, prm.chunk_offset = n_lo, n_out, 0
    prm.n_chunks = -(-n_out // CHUNK_SAMPLES)
    prm.x_base, prm.x_len = x_base, x_len
    return prm


def bench_micro(
    cfg: Config, loads, x: np.ndarray, x_base: int, n_lo: int, taps: dict, rounds: int
) -> tuple[dict, dict[str, bool]]:
    """Stage micro-kernels over the outputs of the NumPy check's second block; one delay segment
    (the delay load active at the block's first output), that block's coefficient loads.
    Returns (rows, checks): stepping == closed form at every sample, and the micro-kernels'
    outputs == the Emulator's taps (FIR up to the next delay load, coefficient and product all)."""
    n_out = len(taps["fir"])
    n_chunks = -(-n_out // CHUNK_SAMPLES)
    period = cfg.rates.coeff_period_samples
    first_epoch = n_lo // period
    coeffs = loads[1][0]
    epochs = [ld[1:] for ld in coeffs if first_epoch * period <= ld[0] <= n_lo + n_out - 1]
    assert len(epochs) == (n_lo + n_out - 1) // period - first_epoch + 1, "one coefficient load per epoch"
    regs = wp.array(np.array([*epochs, (0, 0, 0, 0)], dtype=np.int64).ravel(), dtype=wp.int64)  # + the row past
    delay_loads = loads[0][0]
    kd = max(i for i, ld in enumerate(delay_loads) if ld[0] <= n_lo)
    n_eff, tau0, tau1 = delay_loads[kd]
    n_seg = min(n_out, (delay_loads[kd + 1][0] if kd + 1 < len(delay_loads) else n_lo + n_out) - n_lo)
    seg = [wp.int64(n_eff), wp.int64(tau0), wp.int64(tau1)]
    x = np.asarray(x, dtype=np.int64)
    x_wp = wp.array(x[:, 0] + (x[:, 1] << 32), dtype=wp.int64)  # packed as ifproc.datapath.fir.wp_pack_iq
    prm = micro_params(cfg, n_lo, n_out, x_base, len(x))
    table = wp.array([list(r) for r in cfg.fir_table], dtype=vec8l)
    fir_in, coeff_in = (wp.array(taps[k].astype(np.int32).ravel(), dtype=wp.int32) for k in ("fir", "coeff"))
    u_closed, u_step = wp.empty(n_out, dtype=wp.int64), wp.empty(n_out, dtype=wp.int64)
    outs = {k: wp.empty(2 * n_out, dtype=wp.int32) for k in TAP_STAGES}
    sat = wp.empty(n_chunks, dtype=wp.int32)
    kernels = {
        "position_closed": (position_closed_kernel, [prm, *seg, u_closed]),
        "position_step": (position_step_kernel, [prm, *seg, u_step]),
        "position_fir": (POSITION_FIR_KERNELS[swar_ok(cfg)], [prm, *seg, x_wp, table, outs["fir"], sat]),
        "coeff": (coeff_only_kernel, [prm, regs, wp.int64(first_epoch), outs["coeff"], sat]),
        "cmul": (cmul_only_kernel, [prm, fir_in, coeff_in, outs["product"], sat]),
    }
    for kernel in MICRO_KERNELS:  # compile (or load) before timing
        wp.load_module(kernel.module, device="cpu")

    def variant(kernel, inputs) -> Variant:
        return lambda: (n_out, {"kernel": timed(lambda: wp.launch(kernel, dim=n_chunks, inputs=inputs))[0]})

    timings = interleave({k: variant(*v) for k, v in kernels.items()}, rounds)
    labels = {
        "position_closed": "position, closed form (wp_position)",
        "position_step": "position, stepping (wp_advance)",
        "position_fir": "position stepping + FIR (wp_fir)",
        "coeff": "coefficient (accumulator, wp_coeff)",
        "cmul": "complex multiply (wp_cmul)",
    }
    rows = {k: row(labels[k], "path-sample", timings[k]["samples"], timings[k]["seconds"]["kernel"]) for k in kernels}
    got = {k: v.numpy().reshape(n_out, 2) for k, v in outs.items()}
    checks = {
        "position_step_matches_closed_form": bool(np.array_equal(u_closed.numpy(), u_step.numpy())),
        "micro_kernels_match_emulator": bool(
            n_seg > 0
            and np.array_equal(got["fir"][:n_seg], taps["fir"][:n_seg])
            and all(np.array_equal(got[k], taps[k]) for k in ("coeff", "product"))
        ),
    }
    return rows, checks


# -- 5: beams of many paths --------------------------------------------------------------------------
def bench_beam(shapes: tuple[tuple[int, int], ...], rounds: int) -> tuple[dict, dict]:
    """Emulator (1 host thread, kernels in place) on one beam of each (antennas, outputs per block) in
    `shapes`, the first of which must have 1 antenna (the baseline).  Returns (rows, extra ns per
    path-sample of each many-path beam over the baseline: median of per-round differences, difference
    of bests)."""
    if shapes[0][0] != 1:
        raise ValueError("bench_beam: the first shape is the 1-antenna baseline")
    rng = np.random.default_rng(SEED)
    variants = {}
    for n_ant, n_out in shapes:
        cfg = make_config(n_antennas=n_ant)
        r_num, r_den = cfg.rates.ratio
        block_in = -(-n_out * r_num // r_den)
        block = make_input(cfg, block_in, rng)
        loads = make_loads(cfg, (WARMUP + rounds + 2) * outputs_per_block(cfg, block_in) + 1)
        variants[n_ant] = emulator_variant(cfg, loads, block, 1, in_place=True)
    timings = interleave(variants, rounds)
    rows = {}
    for n_ant, tm in timings.items():
        secs = tm["seconds"]["path_kernel"]
        what = "1 path" if n_ant == 1 else f"{n_ant} antennas"
        rows[f"beam_{n_ant}"] = row(f"path_kernel, 1 beam of {what}", "path-sample", tm["samples"], secs)
        if n_ant > 1:
            rows[f"beam_{n_ant}_beam"] = row(
                f"path_kernel, 1 beam of {what}", "beam-sample", [n // n_ant for n in tm["samples"]], secs
            )
    base = rows[f"beam_{shapes[0][0]}"]
    extra = {}
    for n_ant, _ in shapes[1:]:
        r = rows[f"beam_{n_ant}"]
        per_round = [1e3 / a - 1e3 / b for a, b in zip(r["msps_per_round"], base["msps_per_round"])]
        extra[f"{n_ant} antennas"] = {
            "median": statistics.median(per_round),
            "best": r["ns_per_sample"]["best"] - base["ns_per_sample"]["best"],
        }
    return rows, extra


# -- 6: memory -----------------------------------------------------------------------------------------
def peak_rss_kib() -> dict:
    """Peak resident set so far: VmHWM (Linux, None elsewhere) and ru_maxrss.  In a subprocess on Linux
    ru_maxrss also counts the parent's resident set at the fork (the kernel carries it across exec), so
    VmHWM is the figure that belongs to this process alone."""
    vmhwm = None
    with contextlib.suppress(OSError, StopIteration):
        vmhwm = int(
            next(ln.split()[1] for ln in Path("/proc/self/status").read_text().splitlines() if ln.startswith("VmHWM:"))
        )
    return {"vmhwm": vmhwm, "ru_maxrss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}


def stream_child(seconds: float) -> None:
    """Run in a fresh process: stream `seconds` of one path at 155 MS/s in 1 ms blocks generated on the
    fly, loading each epoch's registers ahead as a host would; print peak RSS and timings as JSON."""
    cfg = make_config()
    emu = Emulator(cfg, n_threads=os.cpu_count())
    rng = np.random.default_rng(SEED)
    block_in = cfg.rates.fs_in_hz // 1000
    period = cfg.rates.coeff_period_samples
    rss = {"setup": peak_rss_kib()}
    next_load, n_out = 0, 0
    t0 = time.perf_counter()
    for k in range(round(seconds * 1000)):
        while next_load < emu.next_output_sample + 2 * period:
            (tau0, tau1), regs = epoch_loads(cfg, rng)
            emu.load_delay(0, next_load, tau0, tau1)
            emu.load_coeff(0, next_load, *regs)
            next_load += period
        block = rng.integers(cfg.adc.min_int, cfg.adc.max_int + 1, (1, block_in, 2), dtype=np.int8)
        n_out += emu.process(block).n_samples
        if k == 0:
            rss["first_block"] = peak_rss_kib()
    wall = time.perf_counter() - t0
    rss["end"] = peak_rss_kib()
    print(
        json.dumps(
            {"seconds": seconds, "outputs": n_out, "wall_s": wall, "msps": n_out / wall / 1e6, "peak_rss_kib": rss}
        )
    )


def in_child(func: str, *args) -> dict:
    """Call this module's `func`(*args) in a fresh process (its own peak RSS, cold start) and
    return the JSON object it prints last."""
    here = str(Path(__file__).resolve().parent)
    call = ", ".join(repr(a) for a in args)
    code = f"import sys; sys.path.insert(0, {here!r}); from bench import {func}; {func}({call})"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{func}({call}) failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def bench_rss(durations: tuple[float, ...]) -> dict:
    return {f"{s:g}s": in_child("stream_child", s) for s in durations}


# -- 8: the full ATA configuration ------------------------------------------------------------------------
def ata_child(n_antennas: int, block_in: int, rounds: int, cpu_block_in: int) -> None:
    """Run in a fresh process: the full configuration of `n_antennas` antennas (2 pols, 4 tunings, 4
    beams per tuning), shared FIR on and off alternately (interleave): on all cores, wall time; then
    on one thread, its CPU time (``time.thread_time``: the work itself, which a neighbour busy on
    the other core does not inflate; host work included, so blocks of 0.1 ms or more) in blocks of
    `cpu_block_in` input samples (0: not measured).  Print the timings, the FIR computations per
    block and VmHWM as JSON."""
    cfg = Config(topology=Topology(n_antennas=n_antennas))
    n_paths = len(cfg.topology.paths)
    out, threads = {}, None
    modes = [("all", None, block_in, time.perf_counter)]
    if cpu_block_in:
        modes.append(("cpu1", 1, cpu_block_in, time.thread_time))
    for mode, n_threads, b_in, clock in modes:
        block = make_input(cfg, b_in, np.random.default_rng(SEED))
        emu = Emulator(cfg, n_threads=n_threads)
        queue_loads(emu, make_shared_loads(cfg, (2 * (WARMUP + rounds) * 2 + 1) * outputs_per_block(cfg, b_in) + 1))
        firs = {}

        def variant(share: bool, emu=emu, block=block, firs=firs, clock=clock) -> Variant:
            def call():
                emu.share_fir = share
                t0 = clock()
                result = emu.process(block)
                t = clock() - t0
                firs[share] = emu.fir_groups
                return n_paths * result.n_samples, {"chain": t}

            return call

        timings = interleave({"shared": variant(True), "unshared": variant(False)}, rounds)
        key = "" if mode == "all" else "_cpu1"
        for name, tm in timings.items():
            out[name + key] = {
                "samples": tm["samples"],
                "seconds": tm["seconds"]["chain"],
                "fir_groups": firs[name == "shared"],
            }
        threads = threads or emu.n_threads
        emu.close()
    print(json.dumps({"timings": out, "threads": threads, "peak_rss_kib": peak_rss_kib()}))


def bench_ata(configs: tuple[tuple[int, int, int, int], ...]) -> dict:
    """Section 8, one child process per (antennas, input samples per block, rounds, CPU-time block)."""
    out = {}
    for n_ant, block_in, rounds, cpu_block_in in configs:
        child = in_child("ata_child", n_ant, block_in, rounds, cpu_block_in)
        n_paths = n_ant * 32
        rows = {}
        for name, tm in child["timings"].items():
            r = row(f"{n_ant} antennas, {n_paths:,} paths, {name} FIR", "path-sample", tm["samples"], tm["seconds"])
            r["fir_groups"] = tm["fir_groups"]
            r["realtime"] = {k: r["msps"][k] / (n_paths * REALTIME_MSPS) for k in ("median", "best")}
            rows[name] = r
        out[f"ata{n_ant}"] = {
            "antennas": n_ant,
            "paths": n_paths,
            "block_in": block_in,
            "cpu_block_in": cpu_block_in,
            "threads": child["threads"],
            **rows,
            "shared_over_unshared": ratio(rows["shared"], rows["unshared"]),
            **(
                {"shared_over_unshared_cpu1": ratio(rows["shared_cpu1"], rows["unshared_cpu1"])} if cpu_block_in else {}
            ),
            "peak_rss_kib": child["peak_rss_kib"],
        }
    return out


def print_ata(rep: dict) -> None:
    for r in rep.values():
        pk = r["peak_rss_kib"]["vmhwm"] or r["peak_rss_kib"]["ru_maxrss"]
        print(
            f"\n8. full configuration, {r['antennas']} antennas x 2 pols x 4 tunings x 4 beams ({r['paths']:,} paths), "
            f"blocks of {r['block_in']:,} input samples, {r['threads']} host threads; peak RSS {pk / 1024:.0f} MiB"
        )
        for name in ("shared", "unshared"):
            x = r[name]
            firs, paths = x["fir_groups"]
            print(
                f"  {name + ' FIR':<13} {firs:>6,} FIRs for {paths:,} paths: {x['msps']['median']:8.1f} "
                f"[{x['msps']['best']:.1f}] path-MS/s = {x['realtime']['median']:.3g} [{x['realtime']['best']:.3g}] "
                f"of real time"
            )
        q = r["shared_over_unshared"]
        print(f"  shared / unshared: {q['median']:.2f} (median of per-round ratios) / {q['best']:.2f} (bests)")
        if not r["cpu_block_in"]:
            continue
        ns = {name: r[name + "_cpu1"]["ns_per_sample"]["median"] for name in ("shared", "unshared")}
        q = r["shared_over_unshared_cpu1"]
        print(
            f"  one thread, CPU time (blocks of {r['cpu_block_in']:,}): shared "
            f"{ns['shared']:.2f} ns, unshared {ns['unshared']:.2f} ns per "
            f"path-sample: {q['median']:.2f} (median of per-round ratios) / {q['best']:.2f} (bests)"
        )


# -- 7: the sweep ---------------------------------------------------------------------------------------
SWEEP_POINT = {"scenario": "paper-11ghz", "antennas": "all", "ms": 2.6}  # 350 antennas, 0.1 + 2.5 ms
SWEEP_SMOKE = {"scenario": "default", "antennas": "8", "ms": 0.5}  # tests/benchmarks: a few seconds


def sweep_child(stage: str, work: str) -> None:
    """Run in a fresh process: ``input`` plans the point of work/spec.json (pickled to work/plan.pkl)
    and simulates its ADC input into the cache in work/ on every core; ``point`` evaluates the point
    on one emulator thread.  Prints wall seconds, VmHWM and the point's figures as JSON."""
    import pickle

    from host import sweep as sw
    from host.sweep import metrics

    t0 = time.perf_counter()
    out: dict = {"stage": stage}
    if stage == "input":
        spec = json.loads(Path(work, "spec.json").read_text())
        plan = sw.build_plan(
            {"coeff.reg_bits": [18]},
            spec["scenario"],
            antennas=spec["antennas"],
            ms=spec["ms"],
            code_version=sw.store.code_version(),
        )
        Path(work, "plan.pkl").write_bytes(pickle.dumps(plan))
        for r in plan.realizations:
            metrics.make_ideal(plan, r, work)
        for _, (r, cfg) in sw.inputs_needed(plan, plan.points):
            metrics.make_input(plan, r, cfg, work, None)
        out["plan"] = plan.describe()
    else:
        plan = pickle.loads(Path(work, "plan.pkl").read_bytes())
        rec = metrics.evaluate_point(plan, plan.points[0], work)
        out["metrics"] = {k: v for k, v in rec["metrics"].items() if isinstance(v, (int, float))}
    out["wall_s"] = time.perf_counter() - t0
    out["peak_rss_kib"] = peak_rss_kib()
    print(json.dumps(out))


def bench_sweep(spec: dict) -> dict:
    """Section 7: the input simulation, the point computing its reference, the point reading it."""
    import tempfile

    rows = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ifproc-bench-sweep-") as work:
        Path(work, "spec.json").write_text(json.dumps(spec))
        for name, stage in (("input", "input"), ("point_with_reference", "point"), ("point", "point")):
            rows[name] = in_child("sweep_child", stage, work)
    return {"spec": spec, "plan": rows["input"]["plan"], **rows, "wall_s": time.perf_counter() - t0}


def print_sweep(rep: dict) -> None:
    print(f"\n7. sweep point ({rep['plan']}), one emulator thread, input cached")
    for name, label in (
        ("input", "input simulated once (every core)"),
        ("point_with_reference", "point, computing the wide-width reference"),
        ("point", "point, reference cached"),
    ):
        r = rep[name]
        pk = r["peak_rss_kib"]["vmhwm"] or r["peak_rss_kib"]["ru_maxrss"]
        print(f"  {label:<44} {r['wall_s']:7.1f} s   peak RSS {pk / 1024:7.1f} MiB")
    m = rep["point"]["metrics"]
    print(
        f"  figures: phase {m['phase_max_deg']:.3g} deg, amplitude {m['amp_max_pct']:.3g} %, null "
        f"{m['null_depth_db']:.1f} dB (floor {m['null_floor_db']:.1f} dB), beam SNR {m['snr_db']:.1f} dB"
    )


# -- report --------------------------------------------------------------------------------------------
def machine() -> dict:
    model = None
    with contextlib.suppress(OSError):
        model = next(
            (
                ln.split(":", 1)[1].strip()
                for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")
            ),
            None,
        )
    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": model,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "warp": wp.config.version,
        "numpy": np.__version__,
        "ifproc": __version__,
        "load_average_at_start": os.getloadavg(),
    }


def print_rows(title: str, rows: list[dict]) -> None:
    print(f"\n{title}")
    head = (
        f"  {'':<44} {'unit':<19} {'samples':>11} {'med ms':>9} {'best ms':>9} {'med MS/s':>9} "
        f"{'best MS/s':>9} {'ns/sample':>9} {'share':>6}"
    )
    print(head)
    for r in rows:
        share = f"{100 * r['share_of_chain']:5.1f}%" if "share_of_chain" in r else ""
        print(
            f"  {r['label']:<44} {r['unit']:<19} {r['samples_per_round']:>11,} "
            f"{r['seconds']['median'] * 1e3:>9.2f} {r['seconds']['best'] * 1e3:>9.2f} "
            f"{r['msps']['median']:>9.3f} {r['msps']['best']:>9.3f} "
            f"{r['ns_per_sample']['median']:>9.2f} {share:>6}"
        )


def print_report(rep: dict) -> None:
    m, ch, mic, ra = rep["machine"], rep["chain"], rep["micro"], rep["ratios"]
    print(
        f"machine: {m['cpu_count']} CPUs, {m['cpu_model'] or 'model unknown'}, {m['platform']}; "
        f"load average at start {m['load_average_at_start'][0]:.2f}"
    )
    print(f"python {m['python']}, warp {m['warp']}, numpy {m['numpy']}, ifproc {m['ifproc']}")
    s = rep["scenario"]
    print(
        f"default widths and modes; blocks of {s['block_in']:,} input samples "
        f"({s['block_outputs']:,} outputs per path), {s['warmup']} warm-up + {s['rounds']} timed rounds; "
        f"coefficient period {s['coeff_period']:,}; CHUNK_SAMPLES {s['chunk_samples']}; "
        f"all cores = {s['threads']} host threads"
    )
    for name, title in (
        ("1path", "1. full chain, 1 path (realtime: 103 MS/s)"),
        ("16path", "1. full chain, 16 paths (4 ant x 2 pol x 1 tuning x 2 beams)"),
    ):
        keys = [f"{name}_1", f"{name}_all", *(f"{name}_1_{part}" for part in (*PARTS, "host"))]
        print_rows(f"{title}; 2a. kernels in place (n_threads=1)", [ch[k] for k in keys])
    print_rows("2b. stage micro-kernels (1 host thread, 1 path)", list(mic.values()))
    fused = ch["1path_1_path_kernel"]["ns_per_sample"]["median"]
    parts = sum(mic[k]["ns_per_sample"]["median"] for k in ("position_fir", "coeff", "cmul"))
    print(
        f"  sum of position+FIR, coefficient and complex multiply: {parts:.2f} ns/sample; "
        f"fused path_kernel in place: {fused:.2f} ns/sample"
    )
    print_rows("3./4. baselines, 1 path", [rep["numpy"], rep["reference"]])
    print_rows(
        "5. one beam of many paths: fused path_kernel in place (Emulator, 1 host thread)", list(rep["beam"].values())
    )
    for key, r in rep["beam_extra_ns_per_path_sample"].items():
        print(
            f"  extra cost of a beam of {key} over a one-path beam: {r['median']:+.2f} ns per path-sample "
            f"(median of per-round differences; of bests: {r['best']:+.2f})"
        )
    print("\n6. peak RSS (VmHWM) of a fresh process streaming one path in 1 ms blocks (all cores)")
    for key, r in rep["rss"].items():
        pk = {k: v["vmhwm"] or v["ru_maxrss"] for k, v in r["peak_rss_kib"].items()}
        print(
            f"  {key:>6}: {r['outputs']:>12,} outputs in {r['wall_s']:6.2f} s ({r['msps']:6.2f} MS/s incl. input "
            f"generation); peak RSS {pk['end'] / 1024:6.1f} MiB (after set-up {pk['setup'] / 1024:.1f}, after the "
            f"first block {pk['first_block'] / 1024:.1f}); ru_maxrss "
            f"{r['peak_rss_kib']['end']['ru_maxrss'] / 1024:.1f} MiB"
        )
    print_ata(rep["ata"])
    print("\nratios (median of per-round ratios / ratio of bests):")
    for key, r in ra.items():
        print(f"  {key:<44} {r['median']:>10.2f} / {r['best']:.2f}")
    print(
        f"\nchecks: numpy == Emulator taps: {rep['checks']['numpy_matches_emulator']}; "
        f"reference == Emulator: {rep['checks']['reference_matches_emulator']}; "
        f"stepping == closed form: {rep['checks']['position_step_matches_closed_form']}; "
        f"micro-kernels == Emulator taps: {rep['checks']['micro_kernels_match_emulator']}"
    )


def run_bench(p: dict, quick: bool = False) -> dict:
    """Every section with the sizes of `p` (FULL, QUICK or SMOKE): the report that main prints."""
    t_start = time.perf_counter()
    wp.init()
    host = machine()
    rss = bench_rss(p["rss_s"])  # first, while this process is small (see peak_rss_kib)
    threads = os.cpu_count() or 1
    rng = np.random.default_rng(SEED)

    one, sixteen = make_config(), make_config(n_antennas=4, pols=("X", "Y"), beams_per_tuning=2)
    block_out = outputs_per_block(one, p["block_in"])
    n_until = (WARMUP + p["rounds"] + 2) * block_out
    loads1, loads16 = make_loads(one, n_until), make_loads(sixteen, n_until)
    block1, block16 = make_input(one, p["block_in"], rng), make_input(sixteen, p["block_in"], rng)

    numpy_ok, x, x_base, n_lo2, taps2 = check_numpy(one, loads1, block1)
    ref_record: list = []
    t1 = interleave(
        {
            "1path_1": emulator_variant(one, loads1, block1, 1, in_place=True),
            "1path_all": emulator_variant(one, loads1, block1, threads, in_place=False),
            "numpy": numpy_variant(one, loads1, x, x_base, n_lo2, len(taps2["fir"])),
            "reference": reference_variant(one, loads1, block1, p["ref_in"], ref_record),
        },
        p["rounds"],
    )
    t16 = interleave(
        {
            "16path_1": emulator_variant(sixteen, loads16, block16, 1, in_place=True),
            "16path_all": emulator_variant(sixteen, loads16, block16, threads, in_place=False),
        },
        p["rounds"],
    )
    ref_ok = check_reference(one, loads1, ref_record)
    chain = {**chain_rows("1path", t1, threads), **chain_rows("16path", t16, threads)}
    micro, micro_checks = bench_micro(one, loads1, x, x_base, n_lo2, taps2, p["rounds"])
    beam_rows, beam_extra = bench_beam(p["beam"], p["rounds"])
    ata = bench_ata(p["ata"])
    np_row = row(
        "numpy_chain (vectorized int64)", "path-sample", t1["numpy"]["samples"], t1["numpy"]["seconds"]["chain"]
    )
    ref_row = row(
        "ReferenceEmulator (pure Python)",
        "path-sample",
        t1["reference"]["samples"],
        t1["reference"]["seconds"]["chain"],
    )
    w1, wt = chain["1path_1"], chain["1path_all"]
    ratios = {
        "warp 1 thread / numpy (1 path)": ratio(w1, np_row),
        f"warp {threads} threads / numpy (1 path)": ratio(wt, np_row),
        "warp 1 thread / reference (1 path)": ratio(w1, ref_row),
        f"warp {threads} threads / reference (1 path)": ratio(wt, ref_row),
        f"warp {threads} threads / 1 thread (1 path)": ratio(wt, w1),
        f"warp {threads} threads / 1 thread (16 paths)": ratio(chain["16path_all"], chain["16path_1"]),
        f"warp {threads} threads, 1 path / realtime 103 MS/s": {
            k: wt["msps"][k] / REALTIME_MSPS for k in ("median", "best")
        },
    }
    report = {
        "machine": host,
        "scenario": {
            "block_in": p["block_in"],
            "block_outputs": block_out,
            "warmup": WARMUP,
            "rounds": p["rounds"],
            "reference_block_in": p["ref_in"],
            "coeff_period": one.rates.coeff_period_samples,
            "chunk_samples": CHUNK_SAMPLES,
            "threads": threads,
            "quick": quick,
        },
        "chain": chain,
        "micro": micro,
        "numpy": np_row,
        "reference": ref_row,
        "beam": beam_rows,
        "beam_extra_ns_per_path_sample": beam_extra,
        "rss": rss,
        "ata": ata,
        "ratios": ratios,
        "checks": {
            "numpy_matches_emulator": bool(numpy_ok),
            "reference_matches_emulator": bool(ref_ok),
            **micro_checks,
        },
    }
    report["machine"]["load_average_at_end"] = os.getloadavg()
    report["benchmark_wall_s"] = time.perf_counter() - t_start
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    parser.add_argument("--quick", action="store_true", help="smaller blocks, fewer rounds (~30 s)")
    parser.add_argument("--sweep", action="store_true", help="also section 7: a full-array sweep point (~2-3 min)")
    parser.add_argument("--sweep-only", action="store_true", help="only section 7")
    args = parser.parse_args(argv)
    if args.sweep_only:
        t0 = time.perf_counter()
        report = {"machine": machine(), "sweep": bench_sweep(SWEEP_POINT), "checks": {}}
        report["benchmark_wall_s"] = time.perf_counter() - t0
        report["machine"]["load_average_at_end"] = os.getloadavg()
        print_sweep(report["sweep"])
    else:
        report = run_bench(QUICK if args.quick else FULL, quick=args.quick)
        print_report(report)
        if args.sweep:
            report["sweep"] = bench_sweep(SWEEP_POINT)
            print_sweep(report["sweep"])
            report["benchmark_wall_s"] += report["sweep"]["wall_s"]
    print(
        f"\nbenchmark wall time {report['benchmark_wall_s']:.1f} s; load average at end "
        f"{report['machine']['load_average_at_end'][0]:.2f}"
    )
    return finish(report, args.json, "bench")


def finish(report: dict, json_path: str | None, tool: str) -> int:
    """Write `report` as JSON to `json_path` (if given); the exit status: 1 if a check failed."""
    if json_path:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path}")
    failed = [k for k, ok in report["checks"].items() if not ok]
    if failed:
        print(f"{tool}: FAILED checks: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
