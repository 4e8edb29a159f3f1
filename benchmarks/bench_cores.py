"""Per core and per thread: a scalar C model against one path on 1 and 2 threads, and the full ATA topologies.

    python benchmarks/bench_cores.py [--quick] [--json out/bench_cores.json]

What it times, in one run (the machine may be shared: ratios within this run are the figures):

* **C**: benchmarks/c_chain.c, compiled here by ``gcc -O3 -march=native`` with the formats of
  ``Config()`` as -D constants: one path, scalar, what an FPGA team would write as its own bit-true
  model.  Checked ``==`` against ifproc's reference model on a short block, and against the
  Emulator on the timed block (delay and coefficient loads every 1 ms epoch included).
* **1 path, 1 thread / 2 threads**: ``Emulator.process`` end to end (append, path kernel, host) on
  the same steady-state blocks as benchmarks/bench.py section 1 (10 ms; --quick: 2.5 ms).
  The three variants alternate in rounds (bench.interleave: order rotated every round, the second
  of two calls timed, two warm-up rounds dropped).
* **ATA-42** (1,344 paths, 336 streams, shared FIR, fresh delay loads per stream and coefficient
  loads per path every 1 ms epoch) on 1 and on 2 threads, alternated, blocks of 0.5 ms; **ATA-350**
  (11,200 paths) on all threads, blocks of 0.1 ms; each topology in a fresh process.

Figures are medians over the rounds with the spread (lowest - highest) and the best; ratios are
medians of per-round ratios, with their spread.  The exit status is 1 if a bit-exactness check fails.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench  # noqa: E402  (the scenario and the timing machinery)
from bench import (  # noqa: E402
    REALTIME_MSPS,
    SEED,
    emulator_variant,
    interleave,
    make_config,
    make_input,
    make_loads,
    make_shared_loads,
    outputs_per_block,
    queue_loads,
)

from ifproc import Config, Emulator, ReferenceEmulator, Topology  # noqa: E402
from ifproc.datapath.fir import swar_ok  # noqa: E402
from ifproc.datapath.requant import clamps, requant_params  # noqa: E402
from ifproc.datapath.resampler import input_floor  # noqa: E402

C_SOURCE = HERE / "c_chain.c"
# (1-path block input samples, rounds, ATA-42 rounds, ATA-350 rounds)
FULL = {"block_in": 1_550_000, "rounds": 9, "ata42_rounds": 5, "ata350_rounds": 3}
QUICK = {"block_in": 387_500, "rounds": 5, "ata42_rounds": 1, "ata350_rounds": 1}
SMOKE = {"block_in": 15_500, "rounds": 1, "ata42_rounds": 0, "ata350_rounds": 0}  # tests: no ATA
ATA42_BLOCK_IN, ATA350_BLOCK_IN = 77_500, 15_500  # 0.5 ms, 0.1 ms
REF_BLOCK_IN = 3_100  # the C's check against the reference: 2,060 outputs


# -- the C model ---------------------------------------------------------------------------------
def c_defines(cfg: Config) -> list[str]:
    """-D constants of c_chain.c for `cfg`; SystemExit where the C model does not cover its formats."""
    points = cfg.requant_points
    rq = {
        name: requant_params(pt.frac_in, pt.requant)
        for name, pt in (("FIR", points.fir), ("COEFF", points.coeff), ("PROD", points.product), ("BEAM", points.beam))
    }
    if not swar_ok(cfg) or not all(clamps(p) for p in rq.values()):
        raise SystemExit("bench_cores: the C model covers 32-bit FIR sums and clamping requantization only")
    r_num, r_den = cfg.rates.ratio
    consts = {
        "R_NUM": r_num,
        "R_DEN": r_den,
        "FRAC_BITS": cfg.delay.frac_bits,
        "RATE_SHIFT": cfg.delay.rate_shift,
        "N_PHASES": cfg.fir.n_phases,
        "COEFF_PERIOD": cfg.rates.coeff_period_samples,
        "SLOPE_SHIFT": cfg.coeff.slope_shift,
    }
    for name, p in rq.items():
        for field in ("shift", "bias_pos", "bias_neg", "parity", "lo", "hi"):
            consts[f"{name}_{field.upper()}"] = getattr(p, field)
    return [f"-D{k}={v}LL" for k, v in consts.items()]


def build_c(cfg: Config, work: Path):
    """c_chain.c compiled with gcc -O3 -march=native for `cfg`, loaded: (chain function, gcc version)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        raise SystemExit("bench_cores: no C compiler (gcc) on PATH")
    lib = work / "c_chain.so"
    cmd = [gcc, "-O3", "-march=native", "-shared", "-fPIC", *c_defines(cfg), str(C_SOURCE), "-o", str(lib)]
    subprocess.run(cmd, check=True)
    fn = ctypes.CDLL(str(lib)).chain
    p64, i64 = ctypes.POINTER(ctypes.c_int64), ctypes.c_int64
    fn.argtypes = [ctypes.c_void_p, i64, i64, i64, p64, i64, p64, i64, ctypes.c_void_p, ctypes.c_void_p, p64]
    fn.restype = None
    version = subprocess.run([gcc, "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    return fn, version


class CModel:
    """One path's registers and input for c_chain.c; call() computes outputs [n_lo, n_lo + n_out)."""

    def __init__(self, fn, cfg: Config, loads, x: np.ndarray, x_base: int):
        self.fn, self.x, self.x_base = fn, np.ascontiguousarray(x, np.int8), x_base
        (delays,), (coeffs,) = loads
        self.dly = np.array(delays, np.int64).ravel()
        self.cof = np.array(coeffs, np.int64).ravel()
        self.taps = np.array(cfg.fir_table, np.int32).ravel()

    def __call__(self, n_lo: int, n_out: int) -> tuple[np.ndarray, list[int]]:
        out = np.empty((n_out, 2), np.int32)
        sat = np.zeros(4, np.int64)
        p64 = ctypes.POINTER(ctypes.c_int64)
        self.fn(
            self.x.ctypes.data,
            self.x_base,
            n_lo,
            n_out,
            self.dly.ctypes.data_as(p64),
            len(self.dly) // 3,
            self.cof.ctypes.data_as(p64),
            len(self.cof) // 5,
            self.taps.ctypes.data,
            out.ctypes.data,
            sat.ctypes.data_as(p64),
        )
        return out, sat.tolist()


def history_base(cfg: Config, n: int) -> int:
    """Lowest input sample that output n can touch (the Emulator's history base)."""
    return input_floor(n, cfg) - (1 << cfg.delay.int_bits) - 8


def check_c_reference(fn, cfg: Config, loads) -> bool:
    """The C model == the reference model, beams and saturation counts, on a first block."""
    block = make_input(cfg, REF_BLOCK_IN, np.random.default_rng(SEED + 1))
    ref = ReferenceEmulator(cfg)
    queue_loads(ref, loads)
    res = ref.process(block)
    x_base = history_base(cfg, 0)
    x = np.concatenate([np.zeros((-x_base, 2), np.int8), block[0]])  # reset zeros before sample 0
    out, sat = CModel(fn, cfg, loads, x, x_base)(res.first_sample, res.n_samples)
    ref_sat = [sum(res.saturation[s]) for s in ("fir", "coeff", "product", "beam")]
    return [tuple(v) for v in out.tolist()] == list(res.beams[0]) and sat == ref_sat


# -- 1 path -----------------------------------------------------------------------------------------
def bench_one_path(fn, p: dict) -> tuple[dict, dict]:
    """C, one path on 1 thread and on 2 threads, alternated; the C's check against the Emulator."""
    cfg = make_config()
    block_out = outputs_per_block(cfg, p["block_in"])
    n_until = (bench.WARMUP + p["rounds"] + 2) * 2 * block_out + 1
    loads = make_loads(cfg, n_until)
    block = make_input(cfg, p["block_in"], np.random.default_rng(SEED))
    # The C computes one steady-state block again and again: outputs [n0, n0 + block_out) of a
    # stream whose input is `block` repeated, as the Emulator's calls see it.
    n0 = 2 * block_out
    x_base = history_base(cfg, n0)
    m_end = input_floor(n0 + block_out, cfg) + 8
    reps = -(-(m_end - x_base) // p["block_in"])
    x = np.tile(block[0], (reps + 1, 1))
    x = x[(x_base % p["block_in"]) :][: m_end - x_base]
    c = CModel(fn, cfg, loads, x, x_base)

    emu = Emulator(cfg, n_threads=1)
    queue_loads(emu, loads)
    res = None
    while res is None or res.first_sample + res.n_samples <= n0:
        res = emu.process(block)
    lo = n0 - res.first_sample
    c_out, _ = c(n0, res.first_sample + res.n_samples - n0)
    exact = bool(np.array_equal(c_out, res.beams.numpy()[0, lo:]))
    emu.close()

    def c_call():
        t0 = time.perf_counter()
        c(n0, block_out)
        return block_out, {"chain": time.perf_counter() - t0}

    threads = max(2, os.cpu_count() or 1)
    t = interleave(
        {
            "c": c_call,
            "1path_1": emulator_variant(cfg, loads, block, 1, in_place=False),
            "1path_2": emulator_variant(cfg, loads, block, 2, in_place=False),
            **({f"1path_{threads}": emulator_variant(cfg, loads, block, threads, False)} if threads > 2 else {}),
        },
        p["rounds"],
    )
    return {name: rates(tm["samples"], tm["seconds"]["chain"]) for name, tm in t.items()}, {"c_matches_emulator": exact}


# -- the ATA topologies -----------------------------------------------------------------------------
def ata_child(n_antennas: int, block_in: int, rounds: int, threads: list[int]) -> None:
    """In a fresh process: the full topology of `n_antennas` antennas with the shared FIR, one
    Emulator per thread count in `threads`, alternated; print the per-round rates as JSON."""
    cfg = Config(topology=Topology(n_antennas=n_antennas))
    n_paths = len(cfg.topology.paths)
    block = make_input(cfg, block_in, np.random.default_rng(SEED))
    loads = make_shared_loads(cfg, (2 * (bench.WARMUP + rounds) * 2 + 1) * outputs_per_block(cfg, block_in) + 1)
    variants, emus = {}, []
    for n in threads:
        emu = Emulator(cfg, n_threads=n)
        queue_loads(emu, loads)
        emus.append(emu)

        def call(emu=emu):
            t0 = time.perf_counter()
            res = emu.process(block)
            return n_paths * res.n_samples, {"chain": time.perf_counter() - t0}

        variants[f"threads_{n}"] = call
    t = interleave(variants, rounds)
    print(json.dumps({name: rates(tm["samples"], tm["seconds"]["chain"]) for name, tm in t.items()}))


def bench_ata(n_antennas: int, block_in: int, rounds: int, threads: list[int]) -> dict:
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); from bench_cores import ata_child; "
    code += f"ata_child({n_antennas}, {block_in}, {rounds}, {threads!r})"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"ata_child({n_antennas}) failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


# -- figures --------------------------------------------------------------------------------------
def rates(samples: list[int], seconds: list[float]) -> dict:
    """Per-round MS/s and their median, spread and best."""
    msps = [n / t / 1e6 for n, t in zip(samples, seconds)]
    return {"msps_per_round": msps, **summary(msps)}


def summary(values: list[float]) -> dict:
    return {"median": statistics.median(values), "lo": min(values), "hi": max(values)}


def ratio(a: dict, b: dict) -> dict:
    """a's rate over b's, round by round (they alternate): median and spread."""
    return summary([x / y for x, y in zip(a["msps_per_round"], b["msps_per_round"])])


def run(p: dict) -> dict:
    t_start = time.perf_counter()
    load0 = os.getloadavg()
    cfg = make_config()
    with tempfile.TemporaryDirectory() as work:
        fn, gcc = build_c(cfg, Path(work))
        loads = make_loads(cfg, 2 * cfg.rates.coeff_period_samples)
        checks = {"c_matches_reference": check_c_reference(fn, cfg, loads)}
        one, more_checks = bench_one_path(fn, p)
    checks.update(more_checks)
    rows = dict(one)
    ratios = {
        "1 path, 1 thread / C": ratio(one["1path_1"], one["c"]),
        "1 path, 2 threads / 1 thread": ratio(one["1path_2"], one["1path_1"]),
        "1 path, 2 threads / real time": summary([v / REALTIME_MSPS for v in one["1path_2"]["msps_per_round"]]),
    }
    if p["ata42_rounds"]:
        ata = bench_ata(42, ATA42_BLOCK_IN, p["ata42_rounds"], [1, 2])
        rows["ata42_1"], rows["ata42_2"] = ata["threads_1"], ata["threads_2"]
        ratios["ATA-42, 2 threads / 1 thread"] = ratio(rows["ata42_2"], rows["ata42_1"])
    if p["ata350_rounds"]:
        threads = os.cpu_count() or 1
        rows["ata350"] = bench_ata(350, ATA350_BLOCK_IN, p["ata350_rounds"], [threads])[f"threads_{threads}"]
    return {
        "machine": {
            "cpu": bench.machine()["cpu_model"],
            "cpus": os.cpu_count(),
            "gcc": gcc,
            "load_average": [load0[0], os.getloadavg()[0]],
        },
        "sizes": p,
        "rows": rows,
        "ratios": ratios,
        "checks": checks,
        "wall_s": time.perf_counter() - t_start,
    }


LABELS = {
    "c": "C model (benchmarks/c_chain.c, gcc -O3 -march=native), 1 path",
    "1path_1": "Emulator, 1 path, 1 thread",
    "1path_2": "Emulator, 1 path, 2 threads",
    "ata42_1": "ATA-42 (1,344 paths), 1 thread, path-MS/s",
    "ata42_2": "ATA-42 (1,344 paths), 2 threads, path-MS/s",
    "ata350": "ATA-350 (11,200 paths), all threads, path-MS/s",
}


def print_report(rep: dict) -> None:
    m = rep["machine"]
    print(
        f"bench_cores: {m['cpus']} CPUs, {m['cpu']}, gcc {m['gcc']}; load average {m['load_average'][0]:.2f} "
        f"at start, {m['load_average'][1]:.2f} at end; {rep['sizes']['rounds']} rounds"
    )
    print(f"  {'':<66} {'median':>9} {'lo - hi':>17}  MS/s")
    for name, r in rep["rows"].items():
        label = LABELS.get(name, name)
        print(f"  {label:<66} {r['median']:>9.2f} {r['lo']:>8.2f} -{r['hi']:>8.2f}")
    print(f"  {'ratio (median of per-round ratios)':<66} {'median':>9} {'lo - hi':>17}")
    for name, q in rep["ratios"].items():
        print(f"  {name:<66} {q['median']:>9.3f} {q['lo']:>8.3f} -{q['hi']:>8.3f}")
    print("  checks: " + ", ".join(f"{k}: {v}" for k, v in rep["checks"].items()))
    print(f"  wall time {rep['wall_s']:.1f} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="2.5 ms blocks, fewer rounds (under 2 minutes)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    args = parser.parse_args(argv)
    rep = run(QUICK if args.quick else FULL)
    print_report(rep)
    return bench.finish(rep, args.json, "bench_cores")


if __name__ == "__main__":
    sys.exit(main())
