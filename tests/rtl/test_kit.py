"""The kit outside the simulator: the testbench directory it reads, its errors, the runner's errors."""

from __future__ import annotations

import json
import shutil

import pytest

from ifproc.testbench import runner
from ifproc.testbench.__main__ import main as kit_main
from ifproc.testbench.report import Report
from ifproc.testbench.tbdir import TestbenchDir, TestbenchError


def _copy(testbench, tmp_path, name: str = "ci"):
    dst = tmp_path / name
    shutil.copytree(testbench(name), dst)
    return dst


def test_the_register_loads_are_sent_in_effect_order(testbench):
    tb = TestbenchDir(testbench("corners"))
    loads = tb.register_loads()
    keys = [(ld.n_eff, ld.kind != "delay", ld.path) for ld in loads]
    assert (
        keys == sorted(keys)
        and len(loads) == tb.manifest["counts"]["delay_loads"] + tb.manifest["counts"]["coeff_loads"]
    )
    assert min(ld.n_eff for ld in loads) >= tb.manifest["start_sample"]


def test_a_directory_that_is_not_a_testbench_is_refused(tmp_path):
    with pytest.raises(TestbenchError, match=r"manifest.json: cannot read \(No such file or directory\)"):
        TestbenchDir(str(tmp_path))


def test_another_manifest_version_is_refused(testbench, tmp_path):
    tb = _copy(testbench, tmp_path)
    m = json.loads((tb / "manifest.json").read_text())
    m["version"] = 2
    (tb / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(
        TestbenchError, match="format 'ifproc-testbench' version 2; this kit reads ifproc-testbench version 1"
    ):
        TestbenchDir(str(tb))


def test_a_missing_or_short_file_is_named(testbench, tmp_path):
    tb = _copy(testbench, tmp_path)
    (tb / "regs" / "delay" / "delay_a0_X_t0_b0.csv").unlink()
    with pytest.raises(TestbenchError, match=r"delay_a0_X_t0_b0.csv: listed in the manifest but missing"):
        TestbenchDir(str(tb))
    tb = _copy(testbench, tmp_path / "again")
    beam = tb / "samples" / "beam" / "beam_X_t0_b0.hex"
    beam.write_text("".join(beam.read_text().splitlines(keepends=True)[:-1]))
    entry = TestbenchDir(str(tb)).channels("beam")[0]
    with pytest.raises(TestbenchError, match=r"beam_X_t0_b0.hex: 8236 words; the manifest says 8237"):
        TestbenchDir(str(tb)).words(entry)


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
