"""The kit outside the simulator: the runner's errors, the report (tests/formats/test_tbdir.py reads
the testbench directory); and the kit under the command line's error path: a signal mid-simulation
stops the simulator too, an unwritable or full out directory is one line (tests/cli/test_bad_input.py
has the refused arguments)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ifproc.formats.tbdir import TestbenchError
from ifproc.testbench import runner
from ifproc.testbench.__main__ import main as kit_main
from ifproc.testbench.report import Report


def test_the_runner_says_what_is_missing(testbench, rtl_dir, tmp_path, monkeypatch, capsys):
    with pytest.raises(TestbenchError, match=r"files.f: cannot read \(No such file or directory\); --rtl names"):
        runner.rtl_sources(str(tmp_path))
    (tmp_path / "files.f").write_text("# sources\nnope.sv\n")
    with pytest.raises(TestbenchError, match=r"names .*nope.sv, which is missing"):
        runner.rtl_sources(str(tmp_path))
    monkeypatch.setattr(runner.shutil, "which", lambda _name: None)
    assert kit_main([testbench("ci"), "--rtl", str(rtl_dir), "--out", str(tmp_path / "out")]) == 2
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


def _processes_naming(path: Path) -> list[int]:
    """The processes whose command line names `path` (the simulator: ``vvp ... OUT/build/sim.vvp``)."""
    pids = []
    for d in Path("/proc").iterdir():
        try:
            cmdline = (d / "cmdline").read_bytes()
        except OSError:  # not a process, or one that just ended
            continue
        if d.name.isdigit() and str(path).encode() in cmdline:
            pids.append(int(d.name))
    return pids


@pytest.mark.slow  # a build and a few seconds of simulation
@pytest.mark.parametrize("sig, rc", [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_mid_simulation_stops_the_simulator_too(sig, rc, testbench, rtl_dir, iverilog, tmp_path):
    """The simulator runs in a process group of its own: the kit stops it, and no process is left."""
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    cmd = [sys.executable, "-m", "ifproc.testbench", testbench("ci"), "--rtl", str(rtl_dir), "--out", str(out)]
    kit = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not any(_processes_naming(out / "build" / "sim.vvp")) and time.monotonic() < deadline:
            assert kit.poll() is None, kit.communicate()
            time.sleep(0.05)
        assert _processes_naming(out / "build" / "sim.vvp"), "the simulator did not start"
        time.sleep(1.0)  # mid-simulation: the kit's test runs inside the simulator
        kit.send_signal(sig)
        _, err = kit.communicate(timeout=30)
    finally:
        kit.kill()
    assert kit.returncode == rc, err
    name = signal.Signals(sig).name
    assert err.startswith(f"ifproc testbench: interrupted ({name}): stopped;") and err.count("\n") == 1, err
    assert _processes_naming(out) == []  # neither the simulator nor anything it started
    assert not (out / "report.json").exists() and not list(out.rglob("*.part"))


@pytest.fixture
def read_only_dir(tmp_path):
    """A directory that cannot be written, even by root: a read-only tmpfs where root mounts one."""
    path = tmp_path / "ro"
    path.mkdir()
    mounted = (
        os.geteuid() == 0 and subprocess.run(["mount", "-t", "tmpfs", "-o", "ro", "tmpfs", str(path)]).returncode == 0
    )
    if not mounted:
        path.chmod(0o500)
        if os.access(path, os.W_OK):
            pytest.skip("root ignores permissions and mounting a read-only tmpfs was refused")
    try:
        yield path
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(path)], check=True)


@pytest.mark.parametrize("where", ["itself", "below"])
def test_a_read_only_out_directory_is_one_line(where, read_only_dir, testbench, capsys):
    out = read_only_dir if where == "itself" else read_only_dir / "o"
    assert kit_main([testbench("ci"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"ifproc testbench: error: --out {out}: {read_only_dir} is not a writable directory\n"
