"""Speed of the antenna simulator (host.leo.simulate): the fast form against the direct form, in one run.

    python benchmarks/bench_simulate.py [--json out/bench_simulate.json] [--rounds 3] [--quick]

Both forms get the same inputs, those `ifproc run` gives the simulator for the default scenario
(host.leo.run.run_inputs: ATA-42, both pols, 4.5 ms: 84 streams of ~697,500 input samples, 33
tones), and both use every core (host threads over antennas).  --quick: an 8-antenna, 0.6 ms
version of it (the smoke test's size).  Each round times the direct form, the fast form on every
core and the fast form on one thread, the order rotated every round so that a burst of foreign
load on a shared machine hits all alike; the figures are medians (bests in brackets) over the
rounds, the ratio is the median of the per-round ratios.  A first call of each form on the quick
inputs loads the kernels before any timing.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # effective only if numpy is not imported yet

import argparse
import dataclasses
import json
import platform
import statistics
import time

from bench_run import check_json  # benchmarks/ is on sys.path: the scripts run from there

from ifproc.files import write_text_atomic

QUICK = {"n_antennas": 8, "window_ms": 0.5, "tone_spacing_hz": 500e3, "settle_ms": 0.1}


def _inputs(quick: bool):
    from host.leo.run import run_inputs
    from host.scenario import load_scenario

    sc = load_scenario("default")
    return run_inputs(dataclasses.replace(sc, **QUICK) if quick else sc)


def measure(rounds: int = 3, quick: bool = False) -> dict:
    """Time both forms over `rounds` rounds; returns the figures (seconds, ns per sample and pol)."""
    from host.leo import simulate as sim

    warm = _inputs(True)
    sim.simulate_direct(warm)
    sim.simulate(warm)
    inputs = _inputs(quick)
    cfg, n_in = inputs.config, inputs.n_in
    n_values = cfg.topology.n_streams * n_in  # complex samples, all streams
    variants = {
        "direct": lambda: sim.simulate_direct(inputs),
        "fast": lambda: sim.simulate(inputs),
        "fast_1thread": lambda: sim.simulate(inputs, n_threads=1),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    names = list(variants)
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            t = time.perf_counter()
            variants[name]()
            times[name].append(time.perf_counter() - t)
    ratios = [d / f for d, f in zip(times["direct"], times["fast"], strict=True)]
    return {
        "scenario": "default" + (" (quick: 8 antennas, 0.6 ms)" if quick else ""),
        "streams": cfg.topology.n_streams,
        "samples_per_stream": n_in,
        "tones": len(inputs.comb.amps),
        "threads": os.cpu_count(),
        "rounds": rounds,
        "seconds": {
            k: {"median": round(statistics.median(v), 3), "best": round(min(v), 3), "all": [round(x, 3) for x in v]}
            for k, v in times.items()
        },
        "ns_per_sample": {k: round(statistics.median(v) / n_values * 1e9, 2) for k, v in times.items()},
        "ratio_direct_over_fast": {"median": round(statistics.median(ratios), 2), "best": round(max(ratios), 2)},
        "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
    }


def print_report(rep: dict) -> None:
    s = rep["seconds"]
    print(
        f"antenna simulator, scenario {rep['scenario']}: {rep['streams']} streams x {rep['samples_per_stream']} "
        f"samples, {rep['tones']} tones, {rep['threads']} threads, {rep['rounds']} rounds (median [best])"
    )
    for k, label in (("direct", "direct form"), ("fast", "fast form"), ("fast_1thread", "fast form, 1 thread")):
        print(
            f"  {label:<22} {s[k]['median']:8.2f} s [{s[k]['best']:.2f}]  "
            f"{rep['ns_per_sample'][k]:7.1f} ns per complex sample (all streams)"
        )
    r = rep["ratio_direct_over_fast"]
    print(f"  direct / fast: {r['median']:.1f}x median of the rounds [{r['best']:.1f}x best]")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    ap.add_argument("--rounds", type=int, default=3, help="timed rounds of each form (default 3)")
    ap.add_argument("--quick", action="store_true", help="the 8-antenna, 0.6 ms version of the scenario")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds: {a.rounds} must be at least 1")
    check_json(ap, a.json)
    rep = measure(a.rounds, a.quick)
    print_report(rep)
    if a.json:
        write_text_atomic(a.json, json.dumps(rep, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
