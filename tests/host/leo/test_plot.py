"""host.leo.plot: the RFI response plot, drawn in a helper process or here, the same bytes either way."""

from __future__ import annotations

import os
import signal
import subprocess

import numpy as np
import pytest

from host.leo import plot


@pytest.fixture(autouse=True)
def several_cores(monkeypatch):
    """The helper is started only where there are several cores: as if there were, also on one."""
    monkeypatch.setattr(plot, "_several_cores", lambda: True)


@pytest.fixture(scope="module")
def data() -> dict:
    f = np.linspace(-5e6, 5e6, 9)
    dense = np.linspace(-5e6, 5e6, 41)
    curves = {
        "tone_hz": f,
        "dense_hz": dense,
        "dense_off": 1.0 / (1.0 + (dense / 3e6) ** 2),
        "dense_on": 1e-6 + 0 * dense,
        "fixed_off": 1.0 / (1.0 + (f / 3e6) ** 2),
        "fixed_on": 2e-6 + 0 * f,
        "noise_on": 1e-8 + 0 * f,
    }
    text = {"ifproc:run_id": "test-run", "ifproc:seed": "3", "ifproc:scenario": "unit"}
    return {"curves": curves, "title": "a title", "xlabel": "MHz", "null_bandwidth_hz": 2e6, "text": text}


@pytest.fixture(scope="module")
def png(data) -> bytes:
    return plot.render_png(data)


def _gone(proc: subprocess.Popen) -> bool:
    return proc.returncode is not None and proc.stdout.closed


def test_render_png_is_a_png_with_the_run_text(png):
    import io

    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        assert im.format == "PNG" and im.size == (900, 500)
        assert im.text["ifproc:run_id"] == "test-run" and im.text["ifproc:scenario"] == "unit"


def test_helper_draws_the_same_bytes(data, png):
    with plot.PlotHelper() as helper:
        proc = helper._proc
        assert proc is not None  # this machine has several cores
        assert helper.png(data) == png
    assert _gone(proc)


def test_a_dead_helper_falls_back_to_drawing_here(data, png):
    with plot.PlotHelper() as helper:
        helper._proc.kill()
        helper._proc.wait()
        assert helper.png(data) == png


def test_a_failing_helper_falls_back_to_drawing_here(data, png, monkeypatch):
    monkeypatch.setattr(plot, "_HELPER", "import sys; sys.stdout.write('not a png'); sys.exit(0)")
    with plot.PlotHelper() as helper:
        assert helper.png(data) == png


def test_leaving_the_block_ends_the_helper():
    with plot.PlotHelper() as helper:
        proc = helper._proc
    assert _gone(proc) and helper._proc is None
    with pytest.raises(RuntimeError), plot.PlotHelper() as helper:
        proc = helper._proc
        raise RuntimeError("the run failed")
    assert _gone(proc)


def test_one_core_starts_no_helper(data, png, monkeypatch):
    monkeypatch.setattr(plot, "_several_cores", lambda: False)
    with plot.PlotHelper() as helper:
        assert helper._proc is None
        assert helper.png(data) == png


def test_a_signal_while_the_helper_starts_ends_it(monkeypatch):
    """A signal held while the helper starts is delivered when it has started: the helper is
    ended before the interrupt leaves the constructor (no block to end it yet)."""
    started = []
    real = subprocess.Popen

    def popen(*args, **kwargs):
        proc = real(*args, **kwargs)
        started.append(proc)
        os.kill(os.getpid(), signal.SIGINT)  # held: delivered when the helper's start is done
        return proc

    monkeypatch.setattr(subprocess, "Popen", popen)
    with pytest.raises(KeyboardInterrupt):
        plot.PlotHelper()
    assert len(started) == 1 and _gone(started[0])


def test_the_helper_imports_this_package_not_a_namesake_here(data, png, tmp_path, monkeypatch):
    """A folder named host in the current directory is not what the helper imports."""
    fake = tmp_path / "host"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('the namesake')\n")
    monkeypatch.chdir(tmp_path)
    with plot.PlotHelper() as helper:
        proc = helper._proc
        out, err = proc.communicate(__import__("pickle").dumps(data), timeout=120)
        helper._proc = None
    assert proc.returncode == 0 and out == png, err


def test_the_helper_passes_on_what_it_says_and_cleans_up(data, png, tmp_path, monkeypatch, capsys):
    """matplotlib's warnings reach this process's stderr, and its exit handlers run: with an
    unwritable config folder it makes a temporary one, which is gone when the helper has ended."""
    monkeypatch.setenv("MPLCONFIGDIR", "/proc/not-writable")
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    with plot.PlotHelper() as helper:
        assert helper.png(data) == png
    assert "matplotlib" in capsys.readouterr().err.lower()
    assert list(tmp_path.iterdir()) == []
