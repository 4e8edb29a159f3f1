"""benchmarks/bench.py still runs against the kernels: every section at tiny sizes (bench.SMOKE), its
bit-exactness checks true and its report complete.  No timing is asserted."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
bench = pytest.importorskip("bench")


def test_bench_smoke(capsys):
    report = bench.run_bench(bench.SMOKE)
    assert report["checks"] == {
        "numpy_matches_emulator": True,
        "reference_matches_emulator": True,
        "position_step_matches_closed_form": True,
        "micro_kernels_match_emulator": True,
    }
    parts = [f"{name}_1_{part}" for name in ("1path", "16path") for part in (*bench.PARTS, "host")]
    assert set(report["chain"]) == {"1path_1", "1path_all", "16path_1", "16path_all", *parts}
    assert set(report["micro"]) == {"position_closed", "position_step", "position_fir", "coeff", "cmul"}
    assert set(report["beam"]) == {"beam_1", "beam_42", "beam_42_beam", "beam_350", "beam_350_beam"}
    assert set(report["beam_extra_ns_per_path_sample"]) == {"42 antennas", "350 antennas"}
    for r in (
        *report["chain"].values(),
        *report["micro"].values(),
        *report["beam"].values(),
        report["numpy"],
        report["reference"],
    ):
        assert r["rounds"] == bench.SMOKE["rounds"] and r["samples_per_round"] > 0 and r["msps"]["best"] > 0
    assert {"machine", "scenario", "ratios", "rss", "benchmark_wall_s"} <= set(report)
    bench.print_report(report)
    assert "checks: numpy == Emulator taps: True" in capsys.readouterr().out
