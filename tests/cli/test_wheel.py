"""The installed package: build the wheel, install it into a fresh virtual environment and run the
command line from an empty directory, so that nothing can come from the checkout (the data files
must be in the wheel and found through importlib.resources, not beside the sources).

The new environment has no pip and no copies of the dependencies: a .pth file puts the project
venv's site-packages on its path.  That directory holds the editable install of ifproc and host
too, but only as an import hook that its own .pth file starts, and .pth files inside a directory
named by a .pth line are not read; the test checks that `ifproc` and `host` import from the new
environment.  The build runs on a copy of the sources so that build/ and *.egg-info stay out of
the checkout.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
BUILD_FILES = ("pyproject.toml", "README.md", "LICENSE", "LICENSE.txt", "MANIFEST.in", "setup.cfg", "setup.py")
PACKAGES = ("ifproc", "host")
DATA = ("host/model/data/ata42_enu.csv",)  # package data that the commands below need, at least


def _can_build_without_isolation() -> bool:
    """setuptools >= 70.1 has bdist_wheel; older ones need the `wheel` package beside them."""
    try:
        major, minor = (int(x) for x in importlib.metadata.version("setuptools").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return False
    return (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None


def _build_wheel(tmp: Path) -> Path:
    src = tmp / "src"
    src.mkdir()
    for name in BUILD_FILES:
        if (ROOT / name).is_file():
            shutil.copy2(ROOT / name, src / name)
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    dist = tmp / "dist"
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist), str(src)]
    if _can_build_without_isolation():
        cmd.insert(4, "--no-build-isolation")  # offline: the venv's own setuptools
    # Otherwise pip fetches setuptools into an isolated build environment from its configured index.
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        hint = (
            ""
            if "--no-build-isolation" in cmd
            else (
                " (the venv's setuptools cannot build wheels: install `wheel` or setuptools>=70.1 into it "
                "to build offline)"
            )
        )
        pytest.fail(f"wheel build failed{hint}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}")
    (wheel,) = dist.glob("ifproc-*.whl")
    return wheel


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("wheel")
    wheel = _build_wheel(tmp)
    names = set(zipfile.ZipFile(wheel).namelist())
    # Every file of the packages' source (data included: host/scenarios/*.toml, ...) is in the wheel.
    src = {
        p.relative_to(ROOT).as_posix()
        for pkg in PACKAGES
        for p in (ROOT / pkg).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    }
    missing = sorted((src | set(DATA)) - names)
    assert not missing, f"{wheel.name} lacks {missing} (declare them in [tool.setuptools.package-data])"

    env_dir = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True)
    python = env_dir / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    deps = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))  # the project venv's
    (site / "_ifproc_test_deps.pth").write_text("".join(f"{d}\n" for d in deps))
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "--quiet",
            "--no-index",
            str(wheel),
        ],
        check=True,
    )

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(
        PATH=f"{env_dir / 'bin'}{os.pathsep}{env.get('PATH', '')}",
        VIRTUAL_ENV=str(env_dir),
        MPLBACKEND="Agg",
        PYTHONDONTWRITEBYTECODE="1",
    )
    return {"dir": env_dir, "python": python, "site": site, "env": env}


def _ifproc(venv, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    out = subprocess.run(
        [str(venv["dir"] / "bin" / "ifproc"), *args],
        cwd=cwd,
        env=venv["env"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, (
        f"ifproc {' '.join(args)} exited {out.returncode}:\n{out.stdout[-2000:]}\n{out.stderr[-4000:]}"
    )
    return out


def test_the_new_environment_imports_the_wheel_not_the_checkout(venv, tmp_path):
    code = (
        "import json, ifproc, host, host.model.geometry as g; "
        "print(json.dumps([ifproc.__file__, host.__file__, str(g.ATA42_CSV), len(g.ata42())]))"
    )
    out = subprocess.run(
        [str(venv["python"]), "-c", code], cwd=tmp_path, env=venv["env"], capture_output=True, text=True, check=True
    )
    ifproc_file, host_file, csv, n = json.loads(out.stdout)
    for f in (ifproc_file, host_file, csv):
        assert Path(f).is_relative_to(venv["site"]), f"{f} is not from the new environment ({venv['site']})"
        assert not Path(f).resolve().is_relative_to(ROOT)
    assert n == 42


def test_golden_and_info(venv, tmp_path):
    _ifproc(venv, tmp_path, "golden", "--scenario", "ci", "--out", "g.mcap")
    assert (tmp_path / "g.mcap").stat().st_size > 0
    assert _ifproc(venv, tmp_path, "info", "g.mcap").stdout.strip()


def test_run(venv, tmp_path):
    # The shortest run the default scenario accepts: 0.5 ms settling plus a 0.324 ms window, the
    # shortest whose DFT bin (1/window) divides the 250 kHz tone spacing more than 80 times.
    _ifproc(venv, tmp_path, "run", "--ms", "0.824", "--no-record", "--out", "r")
    assert json.loads((tmp_path / "r" / "results.json").read_text())
    assert (tmp_path / "r" / "rfi_response.png").stat().st_size > 0


def test_sweep(venv, tmp_path):
    _ifproc(venv, tmp_path, "sweep", "--param", "coeff.reg_bits=10,12", "--out", "s", "--workers", "1")
    assert (tmp_path / "s" / "sweep.csv").stat().st_size > 0
    assert json.loads((tmp_path / "s" / "sweep.json").read_text())


def test_paper(venv, tmp_path):
    _ifproc(venv, tmp_path, "paper", "--quick", "--out", "p")
    assert json.loads((tmp_path / "p" / "summary.json").read_text())
    assert list((tmp_path / "p").glob("*.png"))
