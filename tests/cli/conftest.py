"""Fixtures of the fault and signal tests: a small LEO scenario, one complete run of it, and a
snapshot of a directory's files (what an interrupted or failed command must leave as it was)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

# The default scenario cut to 8 antennas, one pol, 0.3 ms: `ifproc run` in ~3 s (tests/host/test_scenario.py's).
TINY_LEO = """[scenario]
kind = "leo"
name = "tiny"
n_antennas = 8
pols = ["X"]
settle_ms = 0.1
window_ms = 0.2
tone_spacing_hz = 1e6
tone_span_hz = 4e6
"""


@pytest.fixture(scope="session")
def tiny_leo(tmp_path_factory) -> str:
    """A TOML file of the tiny LEO scenario."""
    p = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    p.write_text(TINY_LEO)
    return str(p)


@pytest.fixture(scope="session")
def previous_run(tiny_leo, tmp_path_factory) -> Path:
    """A directory with one complete `ifproc run` of the tiny scenario (seed 1): copy it, do not
    change it."""
    from ifproc.cli import main

    out = tmp_path_factory.mktemp("previous") / "run"
    assert main(["run", "--scenario", tiny_leo, "--out", str(out)]) == 0
    return out


@pytest.fixture
def snapshot():
    """``snapshot(dir)``: every file under `dir` (hidden ones too) and a hash of its content;
    ``ignore`` names files to leave out."""

    def take(root: Path, ignore: tuple[str, ...] = ()) -> dict[str, str]:
        files = {}
        for d, _, names in os.walk(root):
            for n in names:
                p = Path(d) / n
                if n not in ignore:
                    files[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
        return files

    return take
