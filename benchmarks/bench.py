"""Throughput of the ifproc warp kernels, stage by stage, and of the pure-Python reference model.

    python benchmarks/bench.py [--json out/bench.json] [--quick]

Figures are output mega-samples per second (MS/s): one output sample of one signal path is one
"path-sample"; the beam summer is also given per beam-output sample.  Every figure comes from the
same run, and in each warp round the stages and the full chain are timed in the same call, so
ratios between rows hold even on a shared, noisy machine.  Each timing is repeated over several
blocks; the median and the best are reported.

How the stages are timed: each timed block goes through ``Emulator.process`` while ``wp.launch``
is wrapped by a timer that synchronizes the device, launches, synchronizes again and records the
kernel, its launch dimensions and the wall time; the wrapper is removed when the block is done.  So
each stage is timed in place, with exactly the arguments ``Emulator._compute`` builds, and the
stage times and the end-to-end time of the same call add up (the rest is host-side work).  The
wrapper costs a few microseconds per launch, against blocks of hundreds of milliseconds.  Two
alternatives were rejected: copying the argument construction of ``_compute`` into this file would
drift out of date, and replaying recorded launches would time kernels writing into output arrays
that are already paged in, whereas ``process`` allocates fresh arrays for every block and pays
their first-touch page faults inside the kernels.

"Full chain" is ``Emulator.process`` end to end on a fresh input block: the input copy and
append_kernel, the host-side register tables, the four stage kernels and the read-back of the
saturation counts.  The reference model (``ReferenceEmulator``) runs the same configuration and
register loads on small blocks, and those blocks are then run through a fresh Emulator to confirm
that both give the same bits, so the warp/reference ratio compares equal work.

Scenario: 4 antennas x 2 pols x 1 tuning x 2 beams (16 paths, 8 input streams, 4 beams), a
coefficient epoch of 10,300 output samples with fresh random registers loaded at every epoch
(about 19 loads per path inside each 200k-sample block), delays of 1000.5 +- 4 input samples
with small random rates, and seeded random samples over the full 8-bit ADC range.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import warp as wp

from ifproc import Config, Emulator, Rates, ReferenceEmulator, Topology, __version__
from ifproc.beam import beam_kernel
from ifproc.cmul import cmul_kernel
from ifproc.coeff import coeff_kernel
from ifproc.emulator import CHUNK_SAMPLES, append_kernel
from ifproc.fir import delay_fir_kernel
from ifproc.stream import StreamCore

DEVICE = "cpu"
COEFF_PERIOD = 10_300
LOAD_SEED = 1
INPUT_SEED = 2

# (output samples per warp block, warp rounds, output samples per reference block, reference rounds)
FULL = (200_000, 7, 1_500, 5)
QUICK = (50_000, 3, 300, 3)

# Stage rows: key, label, kernel, unit.  The beam summer gets a second row per path-sample summed.
STAGES = (
    ("delay_fir", "delay + FIR", delay_fir_kernel, "path-sample"),
    ("coeff", "coefficients", coeff_kernel, "path-sample"),
    ("cmul", "complex multiply", cmul_kernel, "path-sample"),
    ("beam", "beam summer", beam_kernel, "beam-sample"),
    ("append", "input append", append_kernel, "stream input sample"),
)


def make_config() -> Config:
    topology = Topology(n_antennas=4, pols=("X", "Y"), n_tunings=1, beams_per_tuning=2)
    return Config(topology=topology, rates=Rates(coeff_period_samples=COEFF_PERIOD))


def queue_loads(emu: StreamCore, n_until: int) -> None:
    """One delay load per path and random coefficient registers at every epoch in [0, n_until).

    The registers depend only on LOAD_SEED and n_until, so two emulators get identical loads.
    """
    cfg = emu.config
    rng = np.random.default_rng(LOAD_SEED)
    scale = 1 << cfg.delay.frac_bits
    c0, c1 = cfg.coeff.c0_format, cfg.coeff.c1_format
    for p in range(len(cfg.topology.paths)):
        tau0 = round((1000.5 + rng.uniform(-4.0, 4.0)) * scale)
        # tau1 LSB is 2**-40 input samples per output sample: rates of ~1e-10 .. 5e-9
        tau1 = int(rng.choice((-1, 1)) * rng.integers(100, 5_000))
        emu.load_delay(p, 0, tau0, tau1)
        for n in range(0, n_until, cfg.rates.coeff_period_samples):
            a0, b0 = (int(v) for v in rng.integers(c0.min_int, c0.max_int + 1, 2))
            a1, b1 = (int(v) for v in rng.integers(c1.min_int, c1.max_int + 1, 2))
            emu.load_coeff(p, n, a0, a1, b0, b1)


def input_blocks(cfg: Config, n_blocks: int, n_outputs: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Blocks of int8 ADC samples, each long enough for about n_outputs output samples."""
    r_num, r_den = cfg.rates.ratio
    shape = (cfg.topology.n_streams, -(-n_outputs * r_num // r_den), 2)
    return [rng.integers(cfg.adc.min_int, cfg.adc.max_int + 1, shape, dtype=np.int8) for _ in range(n_blocks)]


@contextlib.contextmanager
def launch_timer():
    """While active, every wp.launch records (kernel, dim, wall seconds) in the yielded list."""
    records = []
    launch = wp.launch

    def timed_launch(kernel, *args, **kwargs):
        wp.synchronize_device(DEVICE)
        t0 = time.perf_counter()
        result = launch(kernel, *args, **kwargs)
        wp.synchronize_device(DEVICE)
        records.append((kernel, kwargs["dim"] if "dim" in kwargs else args[0], time.perf_counter() - t0))
        return result

    wp.launch = timed_launch
    try:
        yield records
    finally:
        wp.launch = launch


def one_launch(records: list, kernel) -> tuple[tuple[int, ...], float]:
    """(dim, seconds) of the single launch of `kernel` in one block."""
    found = [(dim, t) for k, dim, t in records if k is kernel]
    if len(found) != 1:
        raise RuntimeError(f"expected one {kernel.key} launch per block, saw {len(found)}: "
                           "Emulator._compute has changed; update benchmarks/bench.py")
    return found[0]


def timed(fn):
    """(wall seconds, result) of fn(), with the device idle before and after."""
    wp.synchronize_device(DEVICE)
    t0 = time.perf_counter()
    result = fn()
    wp.synchronize_device(DEVICE)
    return time.perf_counter() - t0, result


def summarize(label: str, unit: str, runs: list[tuple[int, float]], chain: list[float] | None = None) -> dict:
    """Median and best of (samples, seconds) runs, as seconds and MS/s; with the chain's seconds of the
    same rounds, also the median share of the chain's time."""
    seconds = [t for _, t in runs]
    msps = [n / t / 1e6 for n, t in runs]
    row = {"label": label, "unit": unit, "samples": runs[0][0], "runs": len(runs),
           "seconds": {"median": statistics.median(seconds), "best": min(seconds)},
           "msps": {"median": statistics.median(msps), "best": max(msps)}}
    if chain is not None:
        row["share_of_chain_median"] = statistics.median(t / tc for t, tc in zip(seconds, chain))
    return row


def bench_warp(cfg: Config, block_outputs: int, rounds: int, rng: np.random.Generator) -> tuple[dict, float]:
    """Stage rows, the full chain and its host-side part over `rounds` blocks; also the set-up time."""
    topo = cfg.topology
    n_paths = len(topo.paths)
    blocks = input_blocks(cfg, rounds + 1, block_outputs, rng)
    t_init, emu = timed(functools.partial(Emulator, cfg, device=DEVICE))  # loads (or compiles) the kernels
    queue_loads(emu, (rounds + 2) * block_outputs)
    emu.process(blocks[0])  # warm-up: first-call costs

    runs = {key: [] for key in (*(key for key, *_ in STAGES), "beam_paths", "chain", "host")}
    for block in blocks[1:]:
        with launch_timer() as records:
            t_chain, result = timed(functools.partial(emu.process, block))
        n = result.n_samples
        t_launches = 0.0
        for key, _, kernel, _ in STAGES:
            dim, t = one_launch(records, kernel)
            t_launches += t
            samples = {"beam": topo.n_beams * n, "append": dim[0] * dim[1]}.get(key, n_paths * n)
            runs[key].append((samples, t))
        runs["beam_paths"].append((n_paths * n, runs["beam"][-1][1]))
        runs["chain"].append((n_paths * n, t_chain))
        runs["host"].append((n_paths * n, t_chain - t_launches))

    chain = [t for _, t in runs["chain"]]
    rows = {key: summarize(label, unit, runs[key], chain) for key, label, _, unit in STAGES}
    rows["beam_paths"] = summarize("beam summer", "path-sample summed", runs["beam_paths"])
    rows["host"] = summarize("host side of process", "path-sample", runs["host"], chain)
    rows["chain"] = summarize("full chain (process)", "path-sample", runs["chain"])
    return rows, t_init


def bench_reference(cfg: Config, block_outputs: int, rounds: int, rng: np.random.Generator) -> tuple[dict, bool]:
    """ReferenceEmulator.process per path-sample, and whether a fresh Emulator gives the same bits."""
    n_paths = len(cfg.topology.paths)
    blocks = input_blocks(cfg, 1, 16, rng) + input_blocks(cfg, rounds, block_outputs, rng)
    n_until = (rounds + 1) * block_outputs
    ref = ReferenceEmulator(cfg)
    queue_loads(ref, n_until)
    ref_results = [ref.process(blocks[0])]  # warm-up: first-call costs
    runs = []
    for block in blocks[1:]:
        t, result = timed(functools.partial(ref.process, block))
        runs.append((n_paths * result.n_samples, t))
        ref_results.append(result)

    emu = Emulator(cfg, device=DEVICE)
    queue_loads(emu, n_until)
    same = True
    for block, want in zip(blocks, ref_results):
        got = emu.process(block)
        same &= (got.n_samples == want.n_samples and got.saturation == want.saturation
                 and np.array_equal(got.beams.numpy(), np.array(want.beams, dtype=np.int64).reshape(got.beams.shape)))
    return summarize("reference (process)", "path-sample", runs), same


def machine() -> dict:
    return {"processor": platform.processor(), "machine": platform.machine(), "cpu_count": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version(), "warp": wp.config.version,
            "numpy": np.__version__, "ifproc": __version__, "device": DEVICE}


def print_report(report: dict) -> None:
    m, s = report["machine"], report["scenario"]
    print(f"machine: processor {m['processor'] or '?'} ({m['machine']}), {m['cpu_count']} CPUs, {m['platform']}")
    print(f"python {m['python']}, warp {m['warp']}, numpy {m['numpy']}, ifproc {m['ifproc']}, device {m['device']}")
    print(f"scenario: {s['n_paths']} paths, {s['n_beams']} beams, {s['n_streams']} input streams; "
          f"warp block {s['warp_block_outputs']:,} outputs x {s['warp_rounds']} rounds, "
          f"reference block {s['reference_block_outputs']:,} outputs x {s['reference_rounds']} rounds; "
          f"coefficient period {s['coeff_period_samples']:,}; CHUNK_SAMPLES {s['chunk_samples']}; "
          f"Emulator set-up {report['emulator_init_s']:.2f} s")
    print()
    header = (f"{'stage':<22} {'per':<19} {'samples':>10} {'median ms':>10} {'best ms':>9} {'% chain':>8} "
              f"{'median MS/s':>12} {'best MS/s':>10}")
    print(header)
    print("-" * len(header))
    rows = {**report["warp"], "reference": report["reference"]}
    for key in ("delay_fir", "coeff", "cmul", "beam", "beam_paths", "append", "host", "chain", "reference"):
        r = rows[key]
        share = f"{100 * r['share_of_chain_median']:>7.1f}%" if "share_of_chain_median" in r else ""
        rate = f"{r['msps']['median']:>12.4f} {r['msps']['best']:>10.4f}" if key != "host" else ""
        print(f"{r['label']:<22} {r['unit']:<19} {r['samples']:>10,} {r['seconds']['median'] * 1e3:>10.2f} "
              f"{r['seconds']['best'] * 1e3:>9.2f} {share:>8} {rate}")
    print()
    ratio = report["warp_over_reference"]
    print(f"full chain, warp / reference: {ratio['median']:,.0f}x (medians), {ratio['best']:,.0f}x (bests)")
    print(f"reference and warp agree bit for bit on the reference blocks: {report['reference_matches_warp']}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    parser.add_argument("--quick", action="store_true", help="smaller blocks and fewer rounds")
    args = parser.parse_args(argv)

    warp_block, warp_rounds, ref_block, ref_rounds = QUICK if args.quick else FULL
    wp.init()
    cfg = make_config()
    rng = np.random.default_rng(INPUT_SEED)
    t0 = time.perf_counter()
    warp_rows, t_init = bench_warp(cfg, warp_block, warp_rounds, rng)
    ref_row, same = bench_reference(cfg, ref_block, ref_rounds, rng)
    topo = cfg.topology
    report = {
        "machine": machine(),
        "scenario": {"n_antennas": topo.n_antennas, "pols": list(topo.pols), "n_tunings": topo.n_tunings,
                     "beams_per_tuning": topo.beams_per_tuning, "n_paths": len(topo.paths),
                     "n_beams": topo.n_beams, "n_streams": topo.n_streams,
                     "coeff_period_samples": cfg.rates.coeff_period_samples, "chunk_samples": CHUNK_SAMPLES,
                     "warp_block_outputs": warp_rows["chain"]["samples"] // len(topo.paths),
                     "warp_rounds": warp_rounds, "reference_block_outputs": ref_row["samples"] // len(topo.paths),
                     "reference_rounds": ref_rounds, "quick": args.quick},
        "emulator_init_s": t_init,
        "warp": warp_rows,
        "reference": ref_row,
        "warp_over_reference": {s: warp_rows["chain"]["msps"][s] / ref_row["msps"][s] for s in ("median", "best")},
        "reference_matches_warp": bool(same),
    }
    report["benchmark_wall_s"] = time.perf_counter() - t0
    print_report(report)
    print(f"benchmark wall time: {report['benchmark_wall_s']:.1f} s")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
