"""SIGINT and SIGTERM at several moments of golden, run, paper, export, verify and sweep (golden
and sweep mid-run also in test_mcap_cli.py and test_sweep_cli.py): exit 130 / 143, no traceback,
the previous outputs as they were (docs/errors.md, Outputs), no process of the command's group left.

Moments: "spawn", right after the process starts (before Python's own handlers: the signal's
default action ends it, which a shell reports as 130 / 143); "start-up", as soon as `ifproc`'s
main has its SIGTERM handler (read from /proc: nothing is parsed or loaded yet); "work", in the
middle of the command's work (a temporary of its outputs exists).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from ifproc.cli import main

IFPROC = Path(sys.executable).with_name("ifproc")
SIGNALS = [signal.SIGINT, signal.SIGTERM]
MOMENTS = ["spawn", "start-up", "work"]


@pytest.fixture
def interrupt():
    """``interrupt(argv, moment, sig, working)``: start ifproc with `argv` in a process group of
    its own, signal it at `moment` (`working()` true: its work is under way), return (exit code,
    stderr); every process of the group is gone afterwards (killed, and the test failed, if not)."""
    groups = []

    def run(argv: list[str], moment: str, sig: signal.Signals, working: Callable[[], bool]) -> tuple[int, str]:
        proc = subprocess.Popen(
            [str(IFPROC), *argv],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
            env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        )
        groups.append(proc.pid)
        if moment != "spawn":
            ready = _handler_installed if moment == "start-up" else lambda pid: working()
            deadline = time.monotonic() + 60
            while not ready(proc.pid):
                assert proc.poll() is None and time.monotonic() < deadline, f"{argv} ended before the {moment}"
                time.sleep(0.002)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        assert not _group_alive(proc.pid), f"a process of {argv} survived"
        return proc.returncode, err

    yield run
    for pgid in groups:
        if _group_alive(pgid):
            os.killpg(pgid, signal.SIGKILL)


def _handler_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM (ifproc.cli.main's first line)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt:")), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a member that is not ours: alive
        pass
    return True


def check_stopped(rc: int, err: str, sig: signal.Signals, moment: str) -> None:
    """128 + signal (or, before Python's handlers, killed by it), no traceback, the message said."""
    assert "Traceback" not in err, err
    if moment == "spawn" and rc == -sig:
        assert err == ""
        return
    assert rc == 128 + sig, err
    assert f"interrupted ({sig.name})" in err, err


def _temporary(root: Path, pattern: str) -> Callable[[], bool]:
    return lambda: any(root.glob(pattern))


@pytest.mark.slow  # a LEO run started and stopped, 6 times
@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_run(interrupt, previous_run, tiny_leo, snapshot, tmp_path, sig, moment):
    from host.leo.results import load_results

    out = tmp_path / "run"
    shutil.copytree(previous_run, out)
    before = snapshot(out)
    argv = ["run", "--scenario", tiny_leo, "--seed", "2", "--out", str(out), "--json", str(tmp_path / "r.json")]
    rc, err = interrupt(argv, moment, sig, _temporary(out, ".run.mcap.*.part"))  # recording: after the simulation
    check_stopped(rc, err, sig, moment)
    assert snapshot(out) == before and load_results(str(out))["seed"] == 1
    assert not (tmp_path / "r.json").exists() and os.listdir(tmp_path) == ["run"]


@pytest.mark.slow  # ifproc paper --quick started and stopped, 6 times
@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_paper(interrupt, snapshot, tmp_path, sig, moment):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "summary.json").write_text('{"previous": true}\n')  # the previous set's files
    (out / "fig2.png").write_bytes(b"previous")
    before = snapshot(out)
    rc, err = interrupt(["paper", "--quick", "--out", str(out)], moment, sig, _temporary(out, ".fig2.png.*.part"))
    check_stopped(rc, err, sig, moment)
    assert snapshot(out) == before


@pytest.fixture(scope="module")
def testbench_dir(ci_mcap, tmp_path_factory) -> Path:
    """The testbench export of ci.mcap (verify's result directory)."""
    out = tmp_path_factory.mktemp("tb") / "tb"
    assert main(["export", ci_mcap, "--format", "testbench", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_export_testbench(interrupt, testbench_dir, fixtures_dir, snapshot, tmp_path, sig, moment):
    out = tmp_path / "tb"
    shutil.copytree(testbench_dir, out)
    before = snapshot(tmp_path)
    other = str(fixtures_dir / "golden" / "corners.mcap")
    argv = ["export", other, "--format", "testbench", "--out", str(out), "--force"]
    rc, err = interrupt(argv, moment, sig, _temporary(tmp_path, ".tb.*.part/samples"))
    check_stopped(rc, err, sig, moment)
    assert snapshot(tmp_path) == before and os.listdir(tmp_path) == ["tb"]  # the temporary directory is gone


@pytest.mark.parametrize("fmt", ["hex", "csv", "sigmf"])
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_export_is_all_or_none(interrupt, ci_mcap, fixtures_dir, snapshot, tmp_path, sig, fmt):
    """Stopped mid-export, once channel fir_a0_X_t0_b1 is begun (files written one by one would have
    finished the channels before it): the previous export's 8 channels stay as they were, none of
    this one's is renamed in (docs/errors.md: all or none)."""
    out = tmp_path / "x"
    argv = ["export", "--format", fmt, "--stage", "fir", "--out", str(out)]
    assert main([*argv[:1], str(fixtures_dir / "golden" / "ci_modes.mcap"), *argv[1:]]) == 0
    before = snapshot(tmp_path)
    assert len(before) == 8 * (2 if fmt == "sigmf" else 1)
    rc, err = interrupt([*argv[:1], ci_mcap, *argv[1:]], "work", sig, _temporary(out, ".fir_a0_X_t0_b1.*.part"))
    check_stopped(rc, err, sig, "work")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_verify(interrupt, testbench_dir, ci_mcap, snapshot, tmp_path, sig, moment):
    report = tmp_path / "report.xml"
    report.write_text("<previous/>\n")
    before = snapshot(tmp_path)
    started = time.monotonic()
    # Comparing every channel file of the directory takes ~1 s after a ~0.3 s start: 0.6 s is in it.
    argv = ["verify", ci_mcap, str(testbench_dir), "--junit", str(report)]
    rc, err = interrupt(argv, moment, sig, lambda: time.monotonic() - started > 0.6)
    check_stopped(rc, err, sig, moment)
    assert snapshot(tmp_path) == before


@pytest.mark.slow  # the rtl recording (~3 s) started and stopped, 6 times
@pytest.mark.parametrize("moment", MOMENTS)
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_golden(interrupt, ci_mcap, snapshot, tmp_path, sig, moment):
    from ifproc.formats.reader import GoldenFile

    out = tmp_path / "g.mcap"
    shutil.copy(ci_mcap, out)
    before = snapshot(tmp_path)

    def recording() -> bool:  # a first MCAP chunk (1 MiB) is written: blocks are done
        return any(p.stat().st_size > 1 << 20 for p in tmp_path.glob(".g.mcap.*.part"))

    rc, err = interrupt(["golden", "--scenario", "rtl", "--out", str(out)], moment, sig, recording)
    assert "Traceback" not in err and os.listdir(tmp_path) == ["g.mcap"], err
    if moment == "work":  # the blocks recorded so far, finalized and marked
        assert rc == 128 + sig and "interrupted by" in err, err
        g = GoldenFile(str(out))
        assert not g.complete and g.stop_reason == sig.name
    else:  # before the first block: nothing recorded, the previous file stays
        check_stopped(rc, err, sig, moment)
        assert snapshot(tmp_path) == before


@pytest.mark.parametrize("moment", ["spawn", "start-up"])  # mid-sweep: test_sweep_cli.py
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_sweep_start_up(interrupt, tmp_path, sig, moment):
    argv = ["sweep", "--param", "coeff.reg_bits=14", "--antennas", "8", "--out", str(tmp_path / "sweep")]
    rc, err = interrupt(argv, moment, sig, lambda: False)
    check_stopped(rc, err, sig, moment)
    assert os.listdir(tmp_path) == []


def test_sigterm_stops_in_process_as_sigint_does(monkeypatch, capsys):
    """In-process, too: SIGTERM raises where the command is, so its cleanups run, and main restores
    the handler it found."""

    def stopped(args):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises at once
        raise AssertionError("SIGTERM did not stop the command")

    import ifproc.cli as cli
    import ifproc.commands as commands

    monkeypatch.setattr(commands, "cmd_config", stopped)
    before = signal.getsignal(signal.SIGTERM)
    assert main(["config"]) == cli.EXIT_SIGTERM
    assert "ifproc config: interrupted (SIGTERM)" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before
