"""Regression fixtures and build settings that the bits depend on."""

from __future__ import annotations

import warp as wp

import ifproc  # noqa: F401  (sets the compiler flags)
from ifproc import Config


def test_default_fir_table_is_reproduced(fixtures_dir):
    """The design is float code (libm sin/cos): a platform that rounds differently shows up here."""
    rows = [ln for ln in (fixtures_dir / "fir_table_default.csv").read_text().splitlines() if not ln.startswith("#")]
    table = tuple(tuple(int(v) for v in ln.split(",")[1:]) for ln in rows[1:])
    assert Config().fir_table == table


def test_kernels_compile_with_fwrapv():
    assert "-fwrapv" in wp.config.cpu_compiler_flags.split()
