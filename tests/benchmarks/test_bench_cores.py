"""benchmarks/bench_cores.py at tiny sizes: the C model compiles and equals the reference and the
Emulator, and the table prints.  No timing is asserted."""

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
bench_cores = pytest.importorskip("bench_cores")


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on this machine")
def test_bench_cores_smoke(capsys):
    report = bench_cores.run(bench_cores.SMOKE)
    assert report["checks"] == {"c_matches_reference": True, "c_matches_emulator": True}
    assert {"c", "1path_1", "1path_2"} <= set(report["rows"])
    bench_cores.print_report(report)
    assert "1 path, 1 thread / C" in capsys.readouterr().out
