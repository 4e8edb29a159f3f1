"""`make run` timed per stage: the default end-to-end run as a user starts it, a fresh process each round.

Each round runs ``ifproc run --out DIR`` (the console script beside this Python; the embedded
default scenario: ATA-42, both pols, 168 paths, 4.5 ms) in a new process, as `make run` does, and
reads the per-stage times the run
records in its results.json (``timing_s``): simulate (the antenna voltages, host.leo.simulate),
registers (the delay and coefficient streams), emulate (the bit-exact emulator, MCAP recording
included), measure (the analysis).  "rest" is the wall time less those: interpreter start-up,
imports, warp's start-up and kernel loading, the plot and the output files.  The first round
also compiles the kernels where warp's cache is cold; it is reported and left out of the medians.

Usage: ``python benchmarks/bench_run.py [--rounds 3] [--json out/bench_run.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ifproc.errors import IfprocError
from ifproc.files import check_output_file, write_text_atomic

STAGES = ("simulate_s", "registers_s", "emulate_s", "measure_s")
FIGURES = ("null_depth_db", "null_cost_db")  # results.json "fixed" keys printed beside the times


def check_json(ap: argparse.ArgumentParser, path: str | None) -> None:
    """--json: its folder made (out/ on a fresh clone), the file checked writable before any work."""
    if path:
        try:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            check_output_file(path, "--json")
        except (OSError, IfprocError) as e:
            ap.error(str(e))


def one_round(work: Path, k: int) -> dict:
    out = work / f"run{k}"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    t = time.perf_counter()
    subprocess.run(
        [str(Path(sys.executable).with_name("ifproc")), "run", "--out", str(out)],  # `make run`'s console script
        check=True,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t
    res = json.loads((out / "results.json").read_text())
    row = {s: res["timing_s"][s] for s in STAGES}
    row["rest_s"] = wall - sum(row.values())
    row["wall_s"] = wall
    row["fixed"] = {f: res["fixed"].get(f) for f in FIGURES}
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="timed rounds after the first (default 3)")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds: {args.rounds} must be at least 1")
    check_json(ap, args.json)
    with tempfile.TemporaryDirectory(prefix="bench_run_") as tmp:
        rows = [one_round(Path(tmp), k) for k in range(args.rounds + 1)]
    first, timed_rows = rows[0], rows[1:]
    cols = (*STAGES, "rest_s", "wall_s")
    med = {c: statistics.median(r[c] for r in timed_rows) for c in cols}
    best = {c: min(r[c] for r in timed_rows) for c in cols}
    print(f"make run (ifproc run, default scenario), {args.rounds} rounds in fresh processes: median [best] s")
    for c in cols:
        print(f"  {c[:-2]:<10} {med[c]:7.2f} [{best[c]:.2f}]")
    print(f"  first round (may compile kernels): {first['wall_s']:.2f} s wall")
    print(f"  figures: {timed_rows[-1]['fixed']}")
    if args.json:
        write_text_atomic(args.json, json.dumps({"median": med, "best": best, "rounds": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
