"""`ifproc verify` for CI: a directory of RTL output against a golden file, one table,
saturation counters, JUnit XML in every outcome, exit codes, bad flag values, undecodable input
and channel files the golden side lacks."""

from __future__ import annotations

import json
import os
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from ifproc.cli import main
from ifproc.formats.reader import GoldenFile


@pytest.fixture(scope="module")
def exported(tmp_path_factory, ci_mcap) -> Path:
    """ci.mcap's FIR and beam channels as `ifproc export --format hex` writes them, in the testbench
    layout (samples/<stage>/), with saturation.json in the testbench export's form."""
    out = tmp_path_factory.mktemp("exported")
    for stage in ("fir", "beam"):
        assert (
            main(["export", ci_mcap, "--format", "hex", "--stage", stage, "--out", str(out / "samples" / stage)]) == 0
        )
    g = GoldenFile(ci_mcap)
    sat = json.loads(g.metadata["ifproc-golden-end"]["saturation"])
    totals = {s: [{"index": i, "count": n} for i, n in enumerate(counts)] for s, counts in sat.items()}
    (out / "saturation.json").write_text(json.dumps({"totals": totals}))
    return out


@pytest.fixture
def rtl(tmp_path, exported) -> Path:
    """RTL output laid out as the export: beams and FIR outputs, and the saturation counters."""
    out = tmp_path / "rtl"
    shutil.copytree(exported, out)
    return out


def _run(capsys, *argv) -> tuple[int, str, str]:
    capsys.readouterr()
    rc = main(["verify", *argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


def test_a_directory_of_rtl_output_passes_with_one_table(ci_mcap, rtl, capsys):
    rc, out, _ = _run(capsys, ci_mcap, str(rtl))
    assert rc == 0
    rows = [ln.split() for ln in out.splitlines() if ln.startswith("  ") and "bit-exact" in ln]
    assert sorted(r[1] for r in rows if r[0] == "beam") == ["X/0/0", "X/0/1", "Y/0/0", "Y/0/1"]
    assert sum(r[0] == "fir" for r in rows) == 8
    assert "saturation fir 8 8 counters equal" in " ".join(out.split())
    assert "stage coeff: no file in" in out and "(not compared)" in out
    assert (
        "verify: stages fir, beam, 12 channels: 98844 samples bit-exact; saturation counters of 4 points equal" in out
    )


def test_complete_fails_a_directory_without_a_recorded_stage_or_the_counters(ci_mcap, rtl, capsys):
    """--complete: the coefficient and product stages the golden file records and the RTL did not
    dump are error rows (exit 2), and so are missing counters."""
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--complete")
    assert rc == 2 and "(not compared)" not in out
    assert sum(" ERROR missing: no coeff_" in ln for ln in out.splitlines()) == 8
    (rtl / "saturation.json").unlink()
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--complete", "--stage", "fir")
    assert rc == 2 and "ERROR missing: no saturation.json (--complete)" in out


@pytest.fixture(scope="module")
def testbench(tmp_path_factory, ci_mcap) -> Path:
    """ci.mcap exported as a testbench directory (ifproc export --format testbench)."""
    out = tmp_path_factory.mktemp("tb") / "ci"
    assert main(["export", ci_mcap, "--format", "testbench", "--out", str(out)]) == 0
    return out


def test_a_testbench_directory_as_the_golden_side(testbench, capsys):
    """RTL output laid out as the export, checked against the export itself: every channel file
    of the stages it dumps, and the counters."""
    result = testbench.parent / "rtl"
    for stage in ("coeff", "beam"):
        shutil.copytree(testbench / "samples" / stage, result / "samples" / stage)
    shutil.copy(testbench / "saturation.json", result / "saturation.json")
    rc, out, _ = _run(capsys, str(testbench), str(result))
    assert rc == 0 and "stages coeff, beam, 12 channels: 98844 samples bit-exact" in out
    assert "stage adc" not in out and "stage fir: no file in" in out
    hx = result / "samples" / "beam" / "beam_X_t0_b0.hex"
    lines = hx.read_text().splitlines()
    hx.write_text("\n".join(lines[:2] + lines[3:]) + "\n")  # one word lost
    rc, out, _ = _run(capsys, str(testbench), str(result), "--allow-partial")
    assert rc == 1 and "matches if shifted by +1 words" in out


def test_a_flipped_word_a_short_file_and_a_missing_one_in_one_table(ci_mcap, rtl, tmp_path, capsys):
    beam = rtl / "samples" / "beam" / "beam_Y_t0_b1.hex"
    lines = beam.read_text().splitlines()
    lines[2 + 500] = f"{int(lines[2 + 500], 16) ^ 1:08x}"
    beam.write_text("\n".join(lines) + "\n")
    fir = rtl / "samples" / "fir" / "fir_a0_X_t0_b0.hex"
    fir.write_text("\n".join(fir.read_text().splitlines()[:-7]) + "\n")
    (rtl / "samples" / "fir" / "fir_a1_Y_t0_b1.hex").unlink()
    junit = tmp_path / "report.xml"
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--junit", str(junit))
    assert rc == 2  # an error row (short, missing) outweighs a mismatch
    assert "MISMATCH stage beam, beam (pol Y, tuning 0, beam 1), sample 500 (" in out
    assert "1 of 8237 differ, first at sample 500" in out
    assert "ERROR " in out and "wrong word count: 8230 words" in out and "missing: no fir_a1_Y_t0_b1.hex" in out
    assert "[9 bit-exact, 1 differ, 2 error]" in out

    suite = ET.parse(junit).getroot().find("testsuite")
    cases = suite.findall("testcase")
    assert len(cases) == 12 + 4 and suite.get("tests") == "16"  # 12 channels, 4 saturation points
    assert (suite.get("failures"), suite.get("errors")) == ("1", "2")
    names = {(c.get("classname"), c.get("name")) for c in cases}
    assert ("ifproc.verify.beam", "Y/0/1") in names and ("ifproc.verify.saturation", "beam") in names
    failed = next(c for c in cases if c.get("name") == "Y/0/1")
    assert "sample 500" in failed.find("failure").text
    assert not list(tmp_path.glob(".report.xml.*"))  # no temporary file left beside it


def test_saturation_counters_are_checked(ci_mcap, rtl, capsys):
    sat = json.loads((rtl / "saturation.json").read_text())
    sat["totals"]["fir"][3]["count"] += 1
    (rtl / "saturation.json").write_text(json.dumps(sat))
    rc, out, _ = _run(capsys, ci_mcap, str(rtl))
    assert rc == 1 and "1 of 8 counters differ, first 1/X/0/1: expected" in out
    (rtl / "saturation.json").write_text('{"totals": {"beam": [{"index": 0, "count": -1}]}}')
    rc, out, _ = _run(capsys, ci_mcap, str(rtl))
    assert rc == 2 and "totals.beam[0].count = -1 is not a non-negative integer" in out
    (rtl / "saturation.json").unlink()
    rc, out, _ = _run(capsys, ci_mcap, str(rtl))
    assert rc == 0 and "no saturation.json in" in out and "(counters not checked)" in out


def test_latency_is_found_per_channel_file(ci_mcap, rtl, capsys):
    for hx in (rtl / "samples" / "beam").glob("*.hex"):
        lines = hx.read_text().splitlines()
        hx.write_text("\n".join(lines[:2] + ["0"] * 3 + lines[2:]) + "\n")
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--stage", "beam")
    assert rc == 2 and out.count("shifted by -3 words") == 4
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--stage", "beam", "--find-latency", "8")
    assert rc == 0 and out.count("bit-exact, latency 3 words") == 4


def test_an_mcap_result_is_compared_on_every_stage_and_its_counters(ci_mcap, capsys):
    rc, out, _ = _run(capsys, ci_mcap, ci_mcap)
    assert rc == 0
    assert "stages resampler, fir, coeff, product, beam, 36 channels" in out
    assert "saturation counters of 4 points equal" in out


def test_junit_is_written_when_the_comparison_cannot_run(ci_mcap, tmp_path, capsys):
    bad = tmp_path / "r.hex"
    bad.write_text("zz\n")
    junit = tmp_path / "j.xml"
    rc, _, err = _run(capsys, ci_mcap, str(bad), "--stage", "beam", "--beam", "X/0/0", "--junit", str(junit))
    assert rc == 2 and "non-hex character" in err
    case = ET.parse(junit).getroot().find("testsuite/testcase")
    assert case.find("error") is not None and "non-hex" in case.find("error").get("message")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--find-latency", "-1"], "--find-latency: -1 is outside [0, 1048576]"),
        (["--find-latency", "1.5"], "--find-latency: '1.5' is not a whole number"),
        (["--find-latency", "1e3"], "--find-latency: '1e3' is not a whole number"),
        (["--find-latency", str(10**30)], "--find-latency: 1000000000000000000000000000000 is outside"),
        (["--skip-words", "-2"], "--skip-words: -2 is outside [0, "),
        (["--skip-words", "three"], "--skip-words: 'three' is not a whole number"),
        (["--first-sample", "-1"], "--first-sample: -1 is outside [0, "),
        (["--first-sample", str(2**60)], f"--first-sample: {2**60} is outside [0, "),
        (["--max-report", "-5"], "--max-report: -5 is outside [0, "),
        (["--find-latency", "3", "--skip-words", "2"], "--find-latency and --skip-words: give one"),
        (["--junit", "DIR"], "--junit DIR: is a directory; give a file name"),
        (["--junit", "DIR/no/such/j.xml"], "--junit DIR/no/such/j.xml: the directory DIR/no/such does not exist"),
    ],
)
def test_bad_flag_values_give_one_line_naming_flag_and_value(ci_mcap, tmp_path, capsys, argv, message):
    argv = [a.replace("DIR", str(tmp_path)) for a in argv]
    message = message.replace("DIR", str(tmp_path))
    rc, _, err = _run(capsys, ci_mcap, ci_mcap, "--stage", "beam", *argv)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("ifproc verify: error: ") and message in err, err


def test_a_file_where_a_directory_is_expected(ci_mcap, tmp_path, capsys):
    rc, _, err = _run(capsys, str(tmp_path), ci_mcap, "--stage", "beam")  # GOLDEN a testbench directory
    assert rc == 2 and err.count("\n") == 1
    assert f"{ci_mcap}: a file where a directory is expected (the golden side {tmp_path} is a testbench" in err


def test_a_directory_without_channel_files(ci_mcap, tmp_path, capsys):
    rc, _, err = _run(capsys, ci_mcap, str(tmp_path))
    assert rc == 2 and "no channel file of stages" in err and "samples/fir/fir_a0_X_t0_b0.hex" in err


def _junit_cases(path: Path) -> list:
    return ET.parse(path).getroot().findall("testsuite/testcase")


def test_a_byte_that_is_not_utf8_is_an_error_row_naming_file_and_line(ci_mcap, rtl, tmp_path, capsys):
    beam = rtl / "samples" / "beam" / "beam_X_t0_b1.hex"
    lines = beam.read_bytes().splitlines(keepends=True)
    lines[4] = b"0000\xe900\n"
    beam.write_bytes(b"".join(lines))
    junit = tmp_path / "j.xml"
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--junit", str(junit))
    assert rc == 2 and f"ERROR {beam}:5: not UTF-8 text (byte 0xe9)" in out
    error = next(c for c in _junit_cases(junit) if c.get("name") == "X/0/1").find("error")
    assert error is not None and "beam_X_t0_b1.hex:5: not UTF-8 text" in error.get("message")
    rc, _, err = _run(capsys, ci_mcap, str(beam), "--stage", "beam", "--beam", "X/0/1", "--junit", str(junit))
    assert rc == 2 and err == f"ifproc verify: error: {beam}:5: not UTF-8 text (byte 0xe9)\n"
    (case,) = _junit_cases(junit)
    assert case.find("error").get("type") == "bad-input" and ":5: not UTF-8 text" in case.find("error").get("message")


@pytest.mark.parametrize("where", ["samples/beam", "samples/bogus", "."])
def test_a_channel_file_the_golden_side_lacks_is_an_error_unless_allowed(where, ci_mcap, rtl, tmp_path, capsys):
    extra = rtl / where / "beam_Z_t9_b9.hex"
    extra.parent.mkdir(exist_ok=True)
    shutil.copy(rtl / "samples" / "beam" / "beam_X_t0_b0.hex", extra)
    junit = tmp_path / "j.xml"
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--junit", str(junit))
    assert rc == 2, out
    assert f"ERROR {os.path.normpath(extra)}: no channel of {ci_mcap} has this file name (--allow-extra" in out
    assert "1 file is no golden channel's (ERROR above; --allow-extra ignores them) [12 bit-exact" in out
    (case,) = [c for c in _junit_cases(junit) if c.get("classname") == "ifproc.verify.extra"]
    assert case.find("error") is not None and case.get("name") == os.path.relpath(extra, rtl)
    rc, out, _ = _run(capsys, ci_mcap, str(rtl), "--allow-extra")
    assert (
        rc == 0 and f"verify: note: {os.path.normpath(extra)}: no channel of {ci_mcap} (ignored: --allow-extra)" in out
    )


def test_a_file_that_only_looks_like_a_channel_name_is_not_one(ci_mcap, rtl, capsys):
    """Only channel names count at the top of a result directory: a memory image is no channel."""
    (rtl / "fir_table.hex").write_text("0\n")  # config/fir_table.hex in a testbench export
    (rtl / "beam_X_t0.hex").write_text("0\n")
    rc, out, _ = _run(capsys, ci_mcap, str(rtl))
    assert rc == 0 and "fir_table.hex" not in out and "beam_X_t0.hex" not in out, out


@pytest.mark.parametrize(
    "raised, rc, kind, message",
    [
        (RuntimeError("a bug"), 3, "internal-error", "internal error: RuntimeError: a bug"),
        (OSError(5, "Input/output error", "r.hex"), 2, "bad-input", "error: r.hex: Input/output error"),
    ],
    ids=["bug", "os-error"],
)
def test_junit_is_written_in_every_outcome_but_an_interrupt(
    raised, rc, kind, message, ci_mcap, tmp_path, capsys, monkeypatch
):
    import ifproc.formats.verify

    def fail(*args, **kwargs):
        raise raised

    monkeypatch.setattr(ifproc.formats.verify, "verify", fail)
    junit = tmp_path / "j.xml"
    assert _run(capsys, ci_mcap, ci_mcap, "--junit", str(junit))[0] == rc
    (case,) = _junit_cases(junit)
    assert case.find("error").get("type") == kind and message in case.find("error").get("message")
    before = junit.read_bytes()
    raised = KeyboardInterrupt()  # a signal stops it: the previous report stays (tests/cli/test_signals.py)
    assert _run(capsys, ci_mcap, ci_mcap, "--junit", str(junit))[0] == 130
    assert junit.read_bytes() == before


def test_junit_is_written_for_a_bad_flag_too(ci_mcap, tmp_path, capsys):
    junit = tmp_path / "j.xml"
    rc, _, err = _run(capsys, ci_mcap, ci_mcap, "--max-report", "-5", "--junit", str(junit))
    assert rc == 2 and "--max-report: -5 is outside" in err
    (case,) = _junit_cases(junit)
    assert "--max-report: -5 is outside" in case.find("error").get("message")
