"""The command line and the default emulation behind `make run`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from host.scenario import load_scenario
from host.vectors.tone import run_tone
from ifproc import Config, __version__
from ifproc.cli import main


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"ifproc {__version__}"
    assert main([]) == 0
    assert "run" in capsys.readouterr().out


def test_console_script_is_installed():
    script = Path(sys.executable).with_name("ifproc")  # the venv's entry point, as `make test` installs it
    out = subprocess.run([str(script), "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "config" in out.stdout


def test_config_command_round_trips(tmp_path, capsys):
    assert main(["config"]) == 0
    p = tmp_path / "c.toml"
    p.write_text(capsys.readouterr().out)
    assert Config.from_toml(str(p)) == Config()


def test_bad_config_file_exits_2_naming_the_file(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text("[beam]\nbits = 99\n")
    assert main(["config", "--config", str(p)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "beam.format.bits: 99" in err and "Traceback" not in err


def test_fir_command(tmp_path, capsys):
    csv = tmp_path / "taps.csv"
    assert main(["fir", "--csv", str(csv)]) == 0
    assert "stopband_rejection_db" in capsys.readouterr().out
    rows = [ln for ln in csv.read_text().splitlines() if not ln.startswith("#")]
    assert len(rows) == 1 + Config().fir.n_phases
    assert [int(v) for v in rows[1].split(",")[1:]] == list(Config().fir_table[0])


def test_tone_run_report_and_reference_check():
    lines = []
    sc = load_scenario("rtl").with_duration_ms(0.3)
    fig = run_tone(sc, out=lines.append)
    assert fig["reference_bit_exact"]
    assert all(fig["stages"][s]["saturations"] == 0 for s in fig["stages"])
    beam0, beam1 = fig["tone_db"][0], fig["tone_db"][1]
    # Beam 0 adds the tone with weights 1/4 at delays aligned to whole samples only (the traffic
    # leaves up to 1/2 sample of residual delay on purpose, and a rate carries it across a sample):
    # a phase error of at most pi * 12.5/155 = 0.25 rad per antenna costs at most 0.3 dB, the FIR
    # ripple up to 0.45 dB more.  Beam 1's weights sum the aligned tone to zero; the residual
    # delays leave at most |sum_j exp(i phi_j) / 4| <= 0.25 rad of it: below -12 dB, and the
    # measured -34 dB is far below; 20 dB under beam 0 is asserted.
    assert -0.8 < beam0 < 0.5
    assert beam1 < beam0 - 20
    assert any("bit-exact" in ln for ln in lines)


@pytest.mark.parametrize(
    "argv, msg", [(["run", "--ms", "0"], "--ms: 0"), (["run", "--device", "tpu:7"], "device: 'tpu:7'")]
)
def test_run_refuses_bad_options(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err
