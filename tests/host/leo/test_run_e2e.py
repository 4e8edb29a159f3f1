"""End to end (issue 5): a simulated LEO nulled in the bit-exact beam output of the default scenario.

The real default (fixtures/scenarios/default.toml: ATA-42, both pols, 1420 MHz, 9 point nulls over
3 MHz, LEO at 50 deg, 4 ms window) runs once per session here, in ~12 s on the 2-core machine;
the MCAP record and the plot are written to a temporary directory and checked too.
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from host.leo.run import run_scenario
from host.scenario import LeoScenario, ScenarioError, load_scenario
from ifproc.cli import main
from ifproc.formats.reader import GoldenFile


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    return run_scenario(load_scenario("default"), out_dir=str(out)), out


def test_default_is_the_issue_scenario():
    sc = load_scenario("default")
    assert (sc.array, sc.n_antennas, sc.freq_hz, sc.null_points, sc.null_bandwidth_hz, sc.leo_elevation_deg) == (
        "ata42",
        0,
        1420e6,
        9,
        3e6,
        50.0,
    )


@pytest.mark.slow  # the default scenario, end to end
def test_rfi_suppressed_40_db_in_fixed_point(default_run):
    fx = default_run[0].figures["fixed"]
    # In-band tone power of the nulled beam relative to the un-nulled beam, same ADC samples.
    assert fx["null_depth_db"] <= -40.0
    # The measurement is not noise-limited: the noise floor of one bin (subtracted) lies well below
    # the nulled residual.
    assert fx["noise_floor_re_max_db"] < fx["inband_on_re_max_db"] - 6


@pytest.mark.slow  # the default scenario, end to end
def test_source_gain_matches_float_model(default_run):
    f = default_run[0].figures
    assert abs(f["fixed"]["source_gain_on_db"] - f["float"]["source_gain_on_db"]) <= 0.2
    assert abs(f["fixed"]["source_gain_off_db"] - f["float"]["source_gain_off_db"]) <= 0.2
    # The nulls cost gain.  The issue quotes "over 1 dB for the ATA-42 with 9 nulls"; the host's
    # minimum-norm (Tikhonov, 60 dB) weights for this geometry cost 0.81 dB, in the float model
    # (host.model.weights' closed form gives the same) and in fixed point alike, so the test asserts what
    # the physics gives: a real cost, between 0.3 and 1.5 dB.
    assert -1.5 < f["fixed"]["null_cost_db"] < -0.3


@pytest.mark.slow  # the default scenario, end to end
def test_null_meets_the_paper_with_margin_and_the_ideal_weights_bound_it(default_run):
    f = default_run[0].figures
    # The paper's requirement, nulls 50 dB below the synthetic beam maximum, with a 20 dB margin.
    assert f["fixed"]["null_re_max_db"] <= -70.0
    # The ideal weights (float model: continuous coefficients, no registers, no FIR) reach below
    # what the datapath gives (0.5 dB: the measurement's scatter over the in-band tones) and at
    # least 30 dB below the requirement: the null design is not what decides a width or a rate.
    assert f["float"]["null_re_max_db"] <= f["fixed"]["null_re_max_db"] + 0.5
    assert f["float"]["null_re_max_db"] <= -80.0
    # The two references differ by the un-nulled sidelobe toward the LEO (-15 dB re max here).
    side = f["fixed"]["inband_off_re_max_db"]
    assert f["fixed"]["null_re_max_db"] == pytest.approx(f["fixed"]["null_depth_db"] + side, abs=0.05)
    # Outside the null, nulled or not, the bit-exact beam follows the float model closely.
    assert abs(f["fixed"]["inband_off_re_max_db"] - f["float"]["inband_off_re_max_db"]) <= 0.2


def test_outputs_written(default_run):
    run, out = default_run
    assert (out / "rfi_response.png").stat().st_size > 10_000
    assert json.loads((out / "results.json").read_text())["fixed"]["null_depth_db"] == pytest.approx(
        run.figures["fixed"]["null_depth_db"]
    )
    g = GoldenFile(str(out / "run.mcap"))
    assert g.complete
    assert "beam" in g.stages and "adc" not in g.stages
    topics = [c.topic for c in g.channels.values()]
    assert sum(t.startswith("/regs/coeff/") for t in topics) == len(run.config.topology.paths)
    assert run.figures["saturation_total"]["beam"] == 0 and run.figures["adc_clipped_components"] == 0


def test_deterministic_and_small_run_consistent():
    # An 8-antenna, one-pol, 0.5 ms run twice: the same seed gives the same bits and figures.
    sc = dataclasses.replace(
        load_scenario("default"), n_antennas=8, pols=("X",), window_ms=0.5, tone_spacing_hz=500e3, settle_ms=0.1
    )
    a = run_scenario(sc, out_dir=None).figures
    b = run_scenario(sc, out_dir=None).figures
    assert a["fixed"] == b["fixed"]


def test_scenario_files_refuse_unknown_keys(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[scenario]\nkind = 'leo'\nname = 'x'\nnul_points = 9\n")
    with pytest.raises(ScenarioError, match=r"s\.toml: unknown key scenario\.nul_points"):
        load_scenario(str(p))
    p.write_text("[scenario]\n[extra]\n")
    with pytest.raises(ScenarioError, match=r"s\.toml: unknown table or key 'extra'"):
        load_scenario(str(p))
    p.write_text("[scenario]\nkind = 'leo'\nwindow_ms = 'long'\n")
    with pytest.raises(ScenarioError, match="window_ms"):
        load_scenario(str(p))


@pytest.mark.parametrize("name", ["default", "ata350", "paper-11ghz"])
def test_builtin_scenarios_load(name):
    assert isinstance(load_scenario(name), LeoScenario)


def test_cli_run_refuses_bad_scenario(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text("[scenario]\nkind = 'leo'\nfrequency = 1\n")
    assert main(["run", str(p), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: unknown key scenario.frequency" in err and "Traceback" not in err


def test_a_null_below_the_resolution_floor_prints_as_its_bound(tmp_path, capsys):
    """12 antennas and a 0.32 ms window: the nulled residual is below the floor, so the nulling-on
    rows print the floor as an upper bound, uncompared, and the plot's title says so."""
    from host.leo.results import plot_data, print_table

    toml = tmp_path / "leo12.toml"
    toml.write_text('[scenario]\nkind = "leo"\nn_antennas = 12\npols = ["X"]\n')
    run = run_scenario(load_scenario(str(toml)).with_duration_ms(0.824), out_dir=None)
    assert run.figures["fixed"]["null_depth_floor_limited"]
    print_table(run)
    out = capsys.readouterr().out
    for label in ("null depth in band (dB re nulling off)", "in-band RFI, nulling on (dB re beam max)"):
        row = next(line for line in out.splitlines() if label in line)
        assert row.split()[-4] == "<=" and row.split()[-1] == "-", row
    assert "marked <= are that floor" in out
    title = plot_data(run)["title"]
    assert "null depth <= " in title and "re nulling off" in title and "re N antennas" in title
