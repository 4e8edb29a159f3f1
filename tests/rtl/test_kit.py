"""The kit outside the simulator: the runner's errors, the report (tests/formats/test_tbdir.py reads
the testbench directory)."""

from __future__ import annotations

import json

import pytest

from ifproc.formats.tbdir import TestbenchError
from ifproc.testbench import runner
from ifproc.testbench.__main__ import main as kit_main
from ifproc.testbench.report import Report


def test_the_runner_says_what_is_missing(testbench, tmp_path, monkeypatch, capsys):
    with pytest.raises(TestbenchError, match=r"files.f: cannot read \(No such file or directory\); --rtl names"):
        runner.rtl_sources(str(tmp_path))
    (tmp_path / "files.f").write_text("# sources\nnope.sv\n")
    with pytest.raises(TestbenchError, match=r"names .*nope.sv, which is missing"):
        runner.rtl_sources(str(tmp_path))
    monkeypatch.setattr(runner.shutil, "which", lambda _name: None)
    assert kit_main([testbench("ci"), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.startswith("ifproc testbench: error: iverilog: not found on PATH (Debian: apt-get")


def test_a_report_reads_back_and_says_the_first_mismatch():
    rep = Report(
        ok=False,
        outputs_expected=10,
        outputs_seen=10,
        cycles=40,
        stages={
            "beam": {"channels": 1, "compared": 10, "mismatches": 2, "first": "stage beam, beam ... sample 3: ..."}
        },
        first_stage="beam",
        saturation={"beam": {"compared": 1, "mismatches": ["beam X/0/0 (index 0): expected 1, got 0"]}},
        errors=["err_late_load: a register load was still pending after its n_eff (driver too late)"],
        golden={"file": "g.mcap"},
    )
    back = Report.from_json(json.loads(json.dumps(rep.to_json())))
    assert back == rep
    assert back.summary().splitlines() == [
        "ifproc testbench: g.mcap: the DUT differs from the golden file (first at stage beam)",
        "  MISMATCH stage beam, beam ... sample 3: ...; 2 channel samples of stage beam differ",
        "  SATURATION beam: beam X/0/0 (index 0): expected 1, got 0",
        "  ERROR err_late_load: a register load was still pending after its n_eff (driver too late)",
    ]
