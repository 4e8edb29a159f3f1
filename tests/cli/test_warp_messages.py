"""Warp's own messages (ifproc.datapath._warp): none on a plain run, all of them with --debug.

On a machine without the NVIDIA CUDA driver warp's native library writes "Warp CUDA warning: Could
not find or load the NVIDIA CUDA driver ..." when warp initializes, and warp greets with its
version and devices at log level INFO; `make run` printed both before its table.
"""

from __future__ import annotations

import ctypes
import os
import re
import subprocess
import sys

import pytest

from ifproc.cli import main
from ifproc.datapath._warp import DRIVER_WARNING


def _cuda_driver_loads() -> bool:
    """Whether this machine has the CUDA driver library (warp looks for the same names)."""
    for name in ("libcuda.so", "libcuda.so.1", "nvcuda.dll"):
        try:
            ctypes.CDLL(name)
        except OSError:
            continue
        return True
    return False


NO_DRIVER = not _cuda_driver_loads()
GREETING = re.compile(r"^Warp \S+ initialized:", re.M)


def _run_ci(tmp_path, *flags: str) -> str:
    """`ifproc [flags] run ci` in a fresh process (warp initializes there); its stdout and stderr."""
    env = {k: v for k, v in os.environ.items() if k != "IFPROC_DEBUG"}
    out = subprocess.run(
        [sys.executable, "-m", "ifproc.cli", *flags, "run", "ci", "--out", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    return out.stdout + out.stderr


def test_a_run_prints_no_warp_message(tmp_path):
    said = _run_ci(tmp_path)
    assert not GREETING.search(said), said
    assert not [ln for ln in said.splitlines() if "CUDA" in ln or ln.startswith("Warp ")], said
    assert "bit-exact" in said  # the run's own report is there


def test_debug_shows_warp_messages(tmp_path):
    said = _run_ci(tmp_path, "--debug")
    assert GREETING.search(said), said
    if NO_DRIVER:
        assert DRIVER_WARNING in said, said


@pytest.mark.skipif(not NO_DRIVER, reason="this machine has the CUDA driver")
@pytest.mark.parametrize("device", ["cuda", "cuda:0"])
def test_a_cuda_device_without_the_driver_says_so(device, tmp_path, capfd):
    assert main(["run", "ci", "--out", str(tmp_path / "run"), "--device", device]) == 2
    out, err = capfd.readouterr()
    why = "warp could not load the NVIDIA CUDA driver"
    assert err == f"ifproc run: error: device: {device!r} is not available ({why})\n"  # no native lines
    assert not out


ADC17 = "[adc]\nbits = 17\nfrac = 16\n"  # refused on a LEO scenario (wider than its int16 codes), after warp has loaded


@pytest.mark.parametrize(
    "argv, said",
    [
        (["run", "--config", "{tmp}/c.toml", "--out", "{tmp}/o"], "ifproc run: error: --config {tmp}/c.toml: adc.bits"),
        (["run", "ci", "--device", "cuda:1", "--out", "{tmp}/o"], "ifproc run: error: device: 'cuda:1' is not"),
        (["golden", "--scenario", "ci", "--device", "cuda", "--out", "{tmp}/g.mcap"], "ifproc golden: error: device:"),
    ],
    ids=["run-config", "run-device", "golden-device"],
)
def test_an_error_after_warp_loads_is_one_line(argv, said, tmp_path):
    """In a fresh process, where warp initializes (and, without the driver, its native library
    warns): the error is the only line on stderr, no warp line before it.  (golden refuses every
    other bad input before it loads warp.)"""
    (tmp_path / "c.toml").write_text(ADC17)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code = f"import sys; from ifproc.cli import main; rc = main({argv!r}); print('warp' in sys.modules); sys.exit(rc)"
    env = {k: v for k, v in os.environ.items() if k != "IFPROC_DEBUG"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 2 and out.stdout == "True\n", (out.stdout, out.stderr)  # warp was loaded
    assert out.stderr.count("\n") == 1 and out.stderr.startswith(said.replace("{tmp}", str(tmp_path))), out.stderr
