"""benchmarks/bench_simulate.py still runs: both forms on the quick inputs, its report complete.  No
timing is asserted."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
bench_simulate = pytest.importorskip("bench_simulate")


@pytest.mark.slow  # both forms on the quick inputs (~5-9 s)
def test_bench_simulate_smoke(capsys, tmp_path):
    out = tmp_path / "b.json"
    assert bench_simulate.main(["--quick", "--rounds", "1", "--json", str(out)]) == 0
    rep = __import__("json").loads(out.read_text())
    assert set(rep["seconds"]) == {"direct", "fast", "fast_1thread"}
    assert rep["rounds"] == 1 and rep["ratio_direct_over_fast"]["median"] > 0
    assert "direct / fast:" in capsys.readouterr().out
