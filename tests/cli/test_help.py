"""The help texts list the names their modules define (one source for each fact), and the help and
the configuration commands start without loading host, the file formats or warp."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from host.scenario import KINDS, builtin_names, load_scenario
from host.sweep.judge import REQUIREMENTS
from host.sweep.params import PARAMS
from ifproc.cli import main
from ifproc.datapath.config import TAP_STAGES
from ifproc.formats.export import FORMATS
from ifproc.formats.recorder import COMPRESSIONS, DEFAULT_COMPRESSION
from ifproc.formats.schema import SAMPLE_STAGES


def _help(argv: list[str], capsys, monkeypatch) -> str:
    """`ifproc ARGV --help` on one long line per option (argparse wraps at COLUMNS)."""
    monkeypatch.setenv("COLUMNS", "1000")
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


def _listed_scenarios(text: str) -> dict[str, list[str]]:
    listed = re.search(r"a built-in scenario \((.*?)\) or a TOML file", text).group(1)
    return {kind: names.split(", ") for kind, names in (part.split(": ") for part in listed.split("; "))}


@pytest.mark.parametrize("command, kinds", [("run", tuple(KINDS)), ("golden", tuple(KINDS)), ("sweep", ("leo",))])
def test_scenario_help_lists_the_builtin_scenarios_by_kind(command, kinds, capsys, monkeypatch):
    kind_of = {name: load_scenario(name).kind for name in builtin_names()}
    want = {k: [n for n in builtin_names() if kind_of[n] == k] for k in kinds}
    assert _listed_scenarios(_help([command], capsys, monkeypatch)) == want
    assert "corners" in want.get("tone", ["corners"])  # the one the hand-written list left out


def test_golden_help_lists_the_taps_and_compressions(capsys, monkeypatch):
    text = _help(["golden"], capsys, monkeypatch)
    assert f"all ({', '.join(TAP_STAGES)})" in text
    assert f"{', '.join(COMPRESSIONS)} (default {DEFAULT_COMPRESSION})" in text


@pytest.mark.parametrize("command", ["export", "verify"])
def test_stage_and_format_help_lists_the_datapath_stages(command, capsys, monkeypatch):
    text = _help([command], capsys, monkeypatch)
    assert f"--stage STAGE {', '.join(SAMPLE_STAGES)}" in " ".join(text.split())
    if command == "export":
        assert ", ".join(("testbench", *FORMATS, "coe")) in text


def test_sweep_help_lists_the_requirements_and_their_defaults(capsys, monkeypatch):
    text = _help(["sweep"], capsys, monkeypatch)
    for name, req in REQUIREMENTS.items():
        assert (f"{name}={req.default:g}" if req.default is not None else name) in text


@pytest.mark.parametrize(
    "argv, choices",
    [
        (["export", "g.mcap", "--out", "d", "--format", "nope"], ("testbench", *FORMATS, "coe")),
        (["verify", "g", "r", "--stage", "nope"], SAMPLE_STAGES),
        (["golden", "--out", "g.mcap", "--compression", "nope"], tuple(COMPRESSIONS)),
    ],
    ids=["format", "stage", "compression"],
)
def test_a_value_outside_the_names_is_refused_naming_them(argv, choices, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"(choose from {', '.join(map(repr, choices))})" in err


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["config"]])
def test_the_help_and_config_load_no_host_formats_or_warp(argv):
    code = (
        "import contextlib, io, sys\n"
        "from ifproc.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        f"    main({argv!r})\n"
        "print(sorted({m.split('.')[0] if m.split('.')[0] != 'ifproc' else '.'.join(m.split('.')[:2])"
        " for m in sys.modules} & {'host', 'warp', 'numpy', 'mcap', 'ifproc.formats'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = {"host", "numpy"} if argv == ["run", "--help"] else set()  # run's help lists host's scenarios
    assert out.stdout.strip() == str(sorted(loaded)), out.stderr


def test_sweep_help_lists_every_parameter_with_its_values(capsys, monkeypatch):
    text = " ".join(_help(["sweep"], capsys, monkeypatch).split())
    for name, p in PARAMS.items():
        assert f"{name} {p.domain.text(p.unit)}" in text, name
    assert "fir.passband_fraction (0, 1) of Nyquist" in text and "host.fit endpoint, lsq, minimax" in text
