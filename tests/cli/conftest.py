"""Fixtures of the fault and signal tests: a small LEO scenario, one complete run of it, and a
snapshot of a directory's files (what an interrupted or failed command must leave as it was)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest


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
