"""Throughput of the register streams: one second of loads for the ATA-350, 16 beams x 2 pols.

    python benchmarks/bench_streams.py [--seconds 1] [--json out.json]

Worst case of the paper: every tuning nulls a 10 MHz band on a 350 km LEO near 50 deg elevation,
at 1.42, 4, 8 and 11.2 GHz, four beams per tuning steered to different points in the primary
beam, 1 kHz coefficient epochs.  Reports wall and CPU time; real time is `seconds`.  Run as a
script it pins BLAS to one thread (the CPU time is the one-core figure either way).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # effective only if numpy is not imported yet

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402


def measure(seconds: float = 1.0) -> dict:
    from host.model.geometry import ata350
    from host.model.sky import CelestialSource, PolarLeo
    from host.model.streams import Tracking, register_streams
    from ifproc import Config, Topology

    cfg = Config(topology=Topology(n_antennas=350, pols=("X", "Y"), n_tunings=4, beams_per_tuning=4))
    leo = PolarLeo()
    beams = tuple(CelestialSource(az, 89.95) for az in (0.0, 90.0, 180.0, 270.0))
    sc = Tracking(
        array=ata350(),
        leo=leo,
        t0_s=leo.time_at_elevation_s(50.0),
        beams=beams,
        tuning_freqs_hz=(1.42e9, 4.0e9, 8.0e9, 11.2e9),
        null_bandwidth_hz=10e6,
    )
    n_epochs = round(seconds * cfg.rates.fs_out_hz / cfg.rates.coeff_period_samples)
    wall, cpu = time.perf_counter(), time.process_time()
    st = register_streams(cfg, sc, 0, n_epochs)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {
        "stream_s": seconds,
        "paths": len(cfg.topology.paths),
        "epochs": n_epochs,
        "coefficient_loads": n_epochs * len(cfg.topology.paths),
        "wall_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "real_time_factor_cpu": round(seconds / cpu, 2),
        "saturations": st.saturations,
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args(argv)
    r = measure(args.seconds)
    print(
        f"{r['stream_s']} s of streams, {r['paths']} paths x {r['epochs']} epochs: wall {r['wall_s']} s, "
        f"CPU {r['cpu_s']} s ({r['real_time_factor_cpu']}x real time on one core); saturations {r['saturations']}"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
