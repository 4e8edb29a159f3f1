"""A full disk, per command that writes: one error line naming the file, exit 2, and no file under
a final name that is truncated: the previous complete files stay as they were, no temporary is
left (docs/errors.md, Outputs).

The disk is a 2 MiB tmpfs (mounted as root, unmounted after), filled up to the space a test
leaves; where mounting is refused, a plain directory whose writes fail with ENOSPC past that
space, injected at Python's file layer.

Other faults of the outputs: two writers of one output started together (the output is the whole
output of one of them), and an INCOMPLETE golden file exported (every file says so).
"""

from __future__ import annotations

import builtins
import errno
import hashlib
import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from ifproc.cli import main

FILLER = ".filler"
ENOSPC = os.strerror(errno.ENOSPC)


SIZE = 2 << 20  # bytes


class SmallDisk:
    """A directory on a disk of SIZE bytes that `fill` fills, leaving `leave` bytes."""

    def __init__(self, path: Path, mounted: bool, monkeypatch):
        self.path = path
        self.mounted = mounted
        self.budget = SIZE  # injected: the bytes left to write under `path`
        if not mounted:
            real = io.open

            def open_(file, mode="r", *args, **kwargs):
                f = real(file, mode, *args, **kwargs)
                name = os.readlink(f"/proc/self/fd/{file}") if isinstance(file, int) else os.path.abspath(file)
                writing = any(c in mode for c in "wax+")
                return _Budgeted(f, self) if writing and name.startswith(str(path)) else f

            monkeypatch.setattr(io, "open", open_)  # os.fdopen too
            monkeypatch.setattr(builtins, "open", open_)

    def fill(self, leave: int = 0) -> None:
        if not self.mounted:
            self.budget = leave
            return
        chunk = b"\0" * (1 << 16)
        with open(self.path / FILLER, "wb", buffering=0) as f:
            try:
                while True:
                    f.write(chunk)
            except OSError as e:
                assert e.errno == errno.ENOSPC
            f.truncate(max(0, f.tell() - leave))

    def free(self) -> None:
        """Make room again."""
        self.budget = SIZE
        (self.path / FILLER).unlink(missing_ok=True)


class _Budgeted:
    """A file whose writes fail with ENOSPC once the disk's budget is spent."""

    def __init__(self, f, disk: SmallDisk):
        self._f, self._disk = f, disk

    def write(self, data):
        if len(data) > self._disk.budget:
            raise OSError(errno.ENOSPC, ENOSPC)
        self._disk.budget -= len(data)
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __iter__(self):
        return iter(self._f)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return self._f.__exit__(*exc)


@pytest.fixture
def disk(tmp_path, monkeypatch):
    """A 2 MiB tmpfs at tmp_path/disk, or the injected form where mounting is refused (not root, no
    mount(8)) or IFPROC_FAULTS_INJECT=1 asks for it."""
    path = tmp_path / "disk"
    path.mkdir()
    mounted = False
    if shutil.which("mount") and os.environ.get("IFPROC_FAULTS_INJECT", "") in ("", "0"):
        cmd = ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(path)]
        mounted = subprocess.run(cmd, capture_output=True).returncode == 0
    try:
        yield SmallDisk(path, mounted, monkeypatch)
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(path)], check=True)


def check_failed(capsys, rc: int, file: str) -> None:
    """Exit 2 and one error line naming `file` and the full disk, no traceback."""
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("Warp ")]
    assert rc == 2, err
    assert len(err) == 1 and file in err[0] and ENOSPC in err[0] and "error:" in err[0], err


def no_temporaries(root: Path) -> None:
    left = [str(p) for p in root.rglob("*") if ".part" in p.name or p.name.endswith(".tmp")]
    assert not left, left


def test_the_small_disk_is_full(disk):
    disk.fill(leave=0)
    with pytest.raises(OSError, match=ENOSPC), open(disk.path / "x", "wb") as f:
        f.write(b"x" * 8192)
        f.flush()


def test_golden(disk, ci_mcap, snapshot, capsys):
    out = disk.path / "g.mcap"
    shutil.copy(ci_mcap, out)  # the previous complete file
    before = snapshot(disk.path)
    disk.fill(leave=0)
    check_failed(capsys, main(["golden", "--scenario", "ci", "--seed", "2", "--out", str(out)]), str(out))
    assert snapshot(disk.path, ignore=(FILLER,)) == before  # neither a truncated g.mcap nor g.mcap.part


@pytest.mark.slow  # three small LEO runs
def test_run_keeps_the_previous_set_and_refuses_a_mix(disk, previous_run, tiny_leo, snapshot, capsys):
    from host.leo.results import load_results
    from ifproc.errors import IfprocError

    out = disk.path / "run"
    shutil.copytree(previous_run, out)
    before = snapshot(disk.path)
    mcap = (out / "run.mcap").stat().st_size
    for leave, file in ((0, "run.mcap"), (mcap + 16_384, "rfi_response.png")):  # the MCAP fits, the plot not
        disk.fill(leave)
        argv = ["run", "--scenario", tiny_leo, "--seed", "2", "--out", str(out), "--json", str(disk.path / "r.json")]
        check_failed(capsys, main(argv), str(out / file))
        assert snapshot(disk.path, ignore=(FILLER,)) == before  # no new run.mcap beside the old results
        assert load_results(str(out))["seed"] == 1
        disk.free()
    # A mix of two runs (as a crash between two renames could leave) is refused and said.
    other = disk.path / "other"
    assert main(["run", "--scenario", tiny_leo, "--seed", "2", "--out", str(other)]) == 0
    assert main(["info", str(other / "run.mcap")]) == 0 and "warning" not in capsys.readouterr().err
    shutil.copy(other / "run.mcap", out / "run.mcap")
    ids = [json.loads((d / "results.json").read_text())["run_id"] for d in (other, out)]
    with pytest.raises(IfprocError, match=rf"run\.mcap is of run {ids[0]}, .*results\.json of run {ids[1]} \(seed 1\)"):
        load_results(str(out))
    capsys.readouterr()
    assert main(["info", str(out / "run.mcap")]) == 0
    assert "warning: " in capsys.readouterr().err
    # Without a recording, the previous run's run.mcap goes with its set.
    assert main(["run", "--scenario", tiny_leo, "--no-record", "--out", str(out)]) == 0
    assert not (out / "run.mcap").exists() and load_results(str(out))["seed"] == 1
    no_temporaries(disk.path)


@pytest.fixture(scope="module")
def two_goldens(tmp_path_factory) -> list[str]:
    """Two short recordings of the ci scenario, seeds 1 and 2: other contents under the same names."""
    d = tmp_path_factory.mktemp("goldens")
    paths = [str(d / f"seed{seed}.mcap") for seed in (1, 2)]
    for seed, p in zip((1, 2), paths):
        assert main(["golden", "--scenario", "ci", "--ms", "0.02", "--seed", str(seed), "--out", p]) == 0
    return paths


@pytest.mark.parametrize("fmt", ["hex", "csv", "sigmf", "coe", "testbench"])
def test_export(disk, fmt, two_goldens, snapshot, capsys):
    out = disk.path / "x"
    stage = [] if fmt in ("coe", "testbench") else ["--stage", "beam"]
    assert main(["export", two_goldens[0], "--format", fmt, *stage, "--out", str(out)]) == 0
    before = snapshot(disk.path)
    disk.fill(leave=0)
    force = ["--force"] if fmt == "testbench" else []
    check_failed(capsys, main(["export", two_goldens[1], "--format", fmt, *stage, "--out", str(out), *force]), str(out))
    assert snapshot(disk.path, ignore=(FILLER,)) == before
    no_temporaries(disk.path)


@pytest.fixture(scope="module")
def cut_golden(tmp_path_factory) -> str:
    """A recording of the ci scenario stopped after 2 blocks (by SIGINT): INCOMPLETE."""
    from host.scenario import load_scenario
    from host.vectors.golden import run_golden

    polls = []

    def stop_after_two_blocks():
        polls.append(1)
        return "SIGINT" if len(polls) > 2 else None

    path = str(tmp_path_factory.mktemp("cut") / "cut.mcap")
    run_golden(path, load_scenario("ci"), should_stop=stop_after_two_blocks)
    return path


@pytest.mark.parametrize("fmt", ["hex", "csv", "sigmf"])
def test_an_incomplete_golden_file_is_said_by_every_export(fmt, cut_golden, ci_mcap, tmp_path, capsys):
    """On the terminal (one warning line, as the testbench export gives) and in every file: a header
    line (hex, CSV) or ifproc:incomplete (SigMF); an export of a complete file says nothing."""
    for golden, out in ((ci_mcap, tmp_path / "whole"), (cut_golden, tmp_path / "cut")):
        assert main(["export", golden, "--format", fmt, "--stage", "beam", "--out", str(out)]) == 0
        err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("Warp ")]
        if golden == ci_mcap:
            assert err == []
            assert all("INCOMPLETE" not in p.read_text() for p in out.iterdir() if p.suffix != ".sigmf-data")
            continue
        warning = (
            f"{cut_golden} is INCOMPLETE (stop reason: SIGINT): the exported files hold the 2 recorded blocks only"
        )
        assert err == [f"ifproc export: warning: {warning}"]
        files = sorted(out.iterdir())
        assert len(files) == 4 * (2 if fmt == "sigmf" else 1)
        for p in files:
            if p.suffix == ".sigmf-meta":
                assert json.loads(p.read_text())["global"]["ifproc:incomplete"] == "SIGINT"
            elif p.suffix != ".sigmf-data":
                mark = "//" if fmt == "hex" else "#"
                line = f"{mark} INCOMPLETE golden file (stop reason: SIGINT): the recorded blocks only"
                assert p.read_text().splitlines()[2] == line
    if fmt == "hex":  # the third header line is a comment: verify reads the file as before
        assert main(["verify", cut_golden, str(out / "beam_X_t0_b0.hex"), "--stage", "beam", "--beam", "X/0/0"]) == 0


def test_verify_junit(disk, ci_mcap, fixtures_dir, snapshot, capsys):
    report = disk.path / "report.xml"
    assert main(["verify", ci_mcap, ci_mcap, "--junit", str(report)]) == 0
    before = snapshot(disk.path)
    disk.fill(leave=0)
    other = str(fixtures_dir / "golden" / "ci_modes.mcap")
    check_failed(capsys, main(["verify", ci_mcap, other, "--junit", str(report)]), str(report))
    assert snapshot(disk.path, ignore=(FILLER,)) == before


def test_fir_csv(disk, tmp_path, snapshot, capsys):
    csv = disk.path / "taps.csv"
    assert main(["fir", "--csv", str(csv)]) == 0
    before = snapshot(disk.path)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[fir]\nn_phases = 32\n")  # twice the rows
    disk.fill(leave=0)
    check_failed(capsys, main(["fir", "--config", str(cfg), "--csv", str(csv)]), str(csv))
    assert snapshot(disk.path, ignore=(FILLER,)) == before


def test_paper(disk, snapshot, capsys):
    out = disk.path / "paper"
    out.mkdir()
    (out / "summary.json").write_text('{"previous": true}\n')  # a previous run's file
    before = snapshot(disk.path)
    disk.fill(leave=0)
    check_failed(capsys, main(["paper", "--quick", "--out", str(out)]), str(out / "equations.csv"))
    assert snapshot(disk.path, ignore=(FILLER,)) == before
    no_temporaries(disk.path)


SWEEP = ["sweep", "--param", "coeff.reg_bits=14", "--antennas", "8", "--ms", "0.5", "--workers", "1"]


def test_sweep(disk, capsys):
    out = disk.path / "sweep"  # its input cache (3.4 MB) overflows the disk
    rc = main([*SWEEP, "--out", str(out)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("Warp ")]
    assert rc == 2 and len(err) == 1 and ENOSPC in err[0], err
    no_temporaries(disk.path)
    log = out / "points.jsonl"
    for line in log.read_text().splitlines() if log.exists() else ():  # what is there is complete
        json.loads(line)


def test_sweep_names_the_file(disk, capsys):
    out = disk.path / "sweep"
    check_failed(capsys, main([*SWEEP, "--out", str(out)]), str(out))


# -- two writers of one output at once -------------------------------------------------------------
def _digest(path: Path) -> dict[str, str]:
    """Every file of `path` (a file, or a directory with its hidden files) and a hash of its content."""
    if path.is_file():
        return {path.name: hashlib.sha256(path.read_bytes()).hexdigest()}
    return {
        str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest() for p in path.rglob("*") if p.is_file()
    }


def _together(argvs: list[list[str]], errs: list[Path]) -> list[int]:
    """Run `ifproc` with each of `argvs` at once, in children forked from this process (ifproc is
    imported: they start within microseconds of each other); their exit codes."""
    pids = []
    for argv, err in zip(argvs, errs):
        pid = os.fork()
        if pid == 0:  # the child: never returns into pytest
            rc = 3
            try:
                fd = os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
                os.dup2(fd, 2)
                os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
                rc = main(argv)
            finally:
                os._exit(rc)
        pids.append(pid)
    return [os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) for pid in pids]


def _writers(tmp: Path, goldens: list[str]) -> dict[str, tuple[Path, list[list[str]]]]:
    """Per case, the output and the two command lines that write it with other contents."""
    g = tmp / "g.mcap"
    cases = {
        "golden": (g, [["golden", "--scenario", "ci", "--ms", "0.02", "--seed", s, "--out", str(g)] for s in "12"]),
        "run-tone": (
            tmp / "r.json",
            [["run", "--scenario", "ci", "--ms", "0.02", "--seed", s, "--json", str(tmp / "r.json")] for s in "12"],
        ),
    }
    for fmt in ("hex", "csv", "sigmf", "coe", "testbench"):
        extra = {"coe": [], "testbench": ["--force"]}.get(fmt, ["--stage", "beam"])
        out = tmp / fmt
        cases[f"export-{fmt}"] = (out, [["export", p, "--format", fmt, "--out", str(out), *extra] for p in goldens])
    return cases


ROUNDS = 20


@pytest.mark.parametrize(
    "case",
    [
        "golden",
        pytest.param("run-tone", marks=pytest.mark.slow),  # its reference check: ~1 s a run
        *(f"export-{f}" for f in ("hex", "csv", "sigmf", "coe", "testbench")),
    ],
)
def test_two_writers_at_once_leave_one_whole_output(case, two_goldens, tmp_path):
    """Two commands started together on one output, 20 times: both succeed and the output is the
    whole output of one of them (docs/errors.md: the last complete writer wins), no temporary left."""
    out, argvs = _writers(tmp_path, two_goldens)[case]
    whole = []
    for argv in argvs:  # each alone: what a whole output of each is
        assert main(argv) == 0
        whole.append(_digest(out))
    assert whole[0] != whole[1]
    errs = [tmp_path / f"err{k}" for k in (0, 1)]
    for k in range(ROUNDS):
        rcs = _together(argvs, errs)
        said = [e.read_text() for e in errs]
        assert rcs == [0, 0], (k, said)
        assert _digest(out) in whole, f"round {k}: a mix of two writers' outputs"
        left = [str(p) for p in tmp_path.rglob("*") if p.name.endswith(".part")]
        assert not left, (k, left)


@pytest.mark.slow  # two small LEO runs at once, 3 times
def test_two_runs_at_once_leave_one_whole_set(tiny_leo, tmp_path):
    from host.leo.results import load_results

    out = tmp_path / "run"
    argvs = [["run", "--scenario", tiny_leo, "--seed", s, "--out", str(out)] for s in "12"]
    errs = [tmp_path / f"err{k}" for k in (0, 1)]
    for k in range(3):
        rcs = _together(argvs, errs)
        assert rcs == [0, 0], (k, [e.read_text() for e in errs])
        assert load_results(str(out))["seed"] in (1, 2)  # one run's set: the run ids agree
        assert not [p for p in out.iterdir() if p.name.endswith(".part")]


@pytest.mark.slow  # a build and a whole simulation of ci
def test_kit(disk, ci_mcap, fixtures_dir, tmp_path, capsys):
    """The cocotb kit: nothing fits, then the build fits and the DUT's outputs do not (the simulator
    writes them, outside Python's file layer here: the mounted disk only)."""
    from ifproc.testbench.__main__ import main as kit_main

    if not disk.mounted or shutil.which("iverilog") is None:
        pytest.skip("needs the mounted tmpfs (root) and iverilog")
    tb = str(tmp_path / "tb")
    assert main(["export", ci_mcap, "--format", "testbench", "--out", tb]) == 0
    out = disk.path / "rtl"
    argv = [tb, "--rtl", str(fixtures_dir.parent / "rtl"), "--out", str(out)]
    for leave, file in ((0, "build.log"), (1_800_000, "sim.log")):  # sim.vvp is 1.6 MB, the outputs 2.3 MB
        disk.fill(leave)
        check_failed(capsys, kit_main(argv), str(out / file))
        assert not (out / "report.json").exists() and not list(out.rglob("*.hex"))  # no truncated output
        no_temporaries(disk.path)
        disk.free()
