"""benchmarks/bench.py section 7 (the sweep point) still runs: at the tiny SWEEP_SMOKE size, in its
three fresh processes.  No timing is asserted."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
bench = pytest.importorskip("bench")


@pytest.mark.slow  # three fresh processes (~10 s)
def test_bench_sweep_smoke(capsys):
    rep = bench.bench_sweep(bench.SWEEP_SMOKE)
    assert set(rep) >= {"input", "point_with_reference", "point", "plan", "wall_s"}
    assert rep["point"]["metrics"] == rep["point_with_reference"]["metrics"]  # the cached reference is the same
    assert "8 antennas" in rep["plan"] and rep["point"]["peak_rss_kib"]["ru_maxrss"] > 0
    bench.print_sweep(rep)
    assert "point, reference cached" in capsys.readouterr().out
