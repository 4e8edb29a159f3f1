"""host.sweep.plan and params: what is swept on, and every bad request refused before any work.

No emulation here: a plan computes register streams at most (the null check), in well under a
second per test."""

from __future__ import annotations

import numpy as np
import pytest

from host import sweep as sw
from host.model.geometry import ata42, ata350
from host.sweep import plan as pl

TINY = {"window_ms": 0.4, "settle_ms": 0.1, "coeff_period_samples": 10300}


def _plan(params=None, **kw):
    return sw.build_plan({"coeff.reg_bits": [18]} if params is None else params, **{"scenario": TINY, **kw})


def test_reduced_default_says_what_it_sweeps_on():
    plan = sw.build_plan({"coeff.reg_bits": [18]})
    sc = plan.scenario
    assert (len(plan.antennas), sc.pols, sc.settle_ms, sc.window_ms) == (8, ("X",), 0.1, 1.0)
    assert plan.antennas == ata42().names[:8]
    assert "8 antennas (the first 8), pol X" in plan.describe() and "0.1 ms settle + 1 ms window" in plan.describe()
    d = plan.to_dict()
    assert d["antennas"] == list(plan.antennas) and d["scenario"]["n_antennas"] == 8


def test_outer_antennas_are_the_longest_baselines():
    arr = ata350()
    names, label = pl.select_antennas(arr, "outer:40")
    r = dict(zip(arr.names, np.hypot(arr.enu_m[:, 0], arr.enu_m[:, 1])))
    chosen = [r[n] for n in names]
    rest = [r[n] for n in arr.names if n not in names]
    assert len(names) == 40 and min(chosen) >= max(rest)
    assert list(names) == [n for n in arr.names if n in names]  # array order kept
    assert "40 outermost" in label
    assert pl.select_antennas(arr, "all")[0] == arr.names and pl.select_antennas(arr, "350")[1] == "all"
    assert pl.select_antennas(arr, "5")[0] == arr.names[:5]


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"antennas": "x"}, "--antennas x: expected all, N or outer:N"),
        ({"antennas": "0"}, r"--antennas 0: N = 0 must be in \[1, 42\]"),
        ({"antennas": "outer:43"}, r"--antennas outer:43: N = 43 must be in \[1, 42\]"),
        ({"pols": "Z"}, "--pols Z: expected X, Y or X,Y"),
        ({"pols": "X,X"}, "--pols X,X"),
        ({"seeds": 0}, r"--seeds 0: must be a whole number in \[1, 16\]"),
        ({"seeds": 99}, "--seeds 99"),
        ({"ms": 0.05}, "--ms.*must exceed the scenario's settle_ms"),
        ({"ms": -1.0}, "--ms"),
        ({"scenario": {"windw_ms": 1.0}}, r"\[sweep.scenario\]: unknown key 'windw_ms'"),
        ({"scenario": {"window_ms": -1.0}}, "window_ms: -1.0 must be a finite number"),
        ({"scenario_name": "rtl"}, "--scenario rtl: kind 'tone'"),
        ({"scenario_name": "nosuch"}, "--scenario: nosuch: neither a built-in scenario"),
    ],
)
def test_bad_scenario_requests_name_flag_and_value(kw, msg):
    with pytest.raises(sw.SweepError, match=msg):
        _plan(**kw)


@pytest.mark.parametrize(
    ("params", "msg"),
    [
        ({"coeff.reg_bitz": [8]}, "--param coeff.reg_bitz: unknown parameter"),
        ({"rates.coeff_rate_hz": [333]}, r"rates.coeff_rate_hz = 333: 103000000 / 333 is not a whole number"),
        ({"rates.coeff_rate_hz": [0]}, r"rates.coeff_rate_hz = 0: must be in \[1, 103000000\] Hz"),
        ({"rates.coeff_rate_hz": [1000], "rates.coeff_period_samples": [103000]}, "sweep one of"),
        ({"rates.coeff_period_samples": [1 << 25]}, "coeff_period_samples"),
        ({"adc.bits": [10]}, "adc.bits 10 exceeds 8"),
        ({}, "no parameters to sweep"),
    ],
)
def test_bad_parameters_name_the_point(params, msg):
    with pytest.raises(sw.SweepError, match=msg):
        _plan(params)


@pytest.mark.parametrize(
    ("spec", "msg"),
    [
        ("12:8", "start <= stop"),
        ("8:x", "not a range"),
        ("8,8", "repeated values"),
        ("8:9:0", "step > 0"),
        ("8:9:1:2", "start:stop or start:stop:step"),
    ],
)
def test_bad_ranges(spec, msg):
    with pytest.raises(sw.SweepError, match=msg):
        sw.parse_values("coeff.reg_bits", spec)


def test_bad_requirements():
    for items, msg in (
        (["phase=1"], "--require phase: unknown requirement"),
        (["phase_deg=abc"], "--require phase_deg=abc: not a number"),
        (["phase_deg"], "--require phase_deg: expected NAME=LIMIT"),
        (["null_db=nan"], "not a finite number"),
    ):
        with pytest.raises(sw.SweepError, match=msg):
            sw.parse_thresholds(items)
    th = sw.parse_thresholds(["saturations=off", "snr_db=30"])
    assert th["saturations"] is None and th["snr_db"] == 30 and th["register_saturations"] == 0


def test_update_rate_in_hz_lengthens_a_default_window():
    plan = sw.build_plan({"rates.coeff_rate_hz": [250, 1000]})
    assert plan.scenario.window_ms == 8.0  # 2 periods of 4 ms
    assert [p.period_samples for p in plan.points] == [412_000, 103_000]
    assert any("window lengthened from 1 ms to 8 ms" in n for n in plan.notes)


def test_a_window_set_too_short_for_the_rate_is_refused_or_flagged():
    with pytest.raises(sw.SweepError, match=r"--ms 2.1: the 2 ms window holds 0.5 update periods .* give --ms 8.1"):
        sw.build_plan({"rates.coeff_rate_hz": [250, 1000]}, ms=2.1)
    plan = sw.build_plan({"coeff.slope_bits": [12, 18]}, ms=1.6)  # 1.5 periods of 1 kHz: judged, with a warning
    assert plan.scenario.window_ms == 1.5 and plan.warnings
    assert plan.flags["coeff.slope_bits"][0]["flag"] == "unexercised"


def test_seeds_step_the_leo():
    plan = _plan(seeds=3)
    assert [(r.seed, r.leo_elevation_deg) for r in plan.realizations] == [(1, 50.0), (2, 51.0), (3, 49.0)]
    keys = {plan.input_key(r, plan.points[0].config["adc"]) for r in plan.realizations}
    assert len(keys) == 3


def test_input_key_ignores_what_does_not_change_the_samples():
    a = _plan({"coeff.reg_bits": [10, 18], "rates.coeff_period_samples": [10300, 20600]})
    adc = {p.config["adc"]["bits"] for p in a.points}
    keys = {a.input_key(a.realizations[0], p.config["adc"]) for p in a.points}
    assert adc == {8} and len(keys) == 1 and len({p.key for p in a.points}) == 4
    b = _plan({"adc.bits": [6, 8]})
    assert len({b.input_key(b.realizations[0], p.config["adc"]) for p in b.points}) == 2


def test_config_file_update_period_is_used_or_refused(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[rates]\ncoeff_period_samples = 51500\n[coeff]\nreg_bits = 16\nreg_frac = 14\n")
    base, tables = sw.config_file(str(f))
    plan = _plan(scenario={"window_ms": 1.0, "settle_ms": 0.1}, base=base, config_tables=tables)
    assert plan.points[0].period_samples == 51500
    assert plan.points[0].config["coeff"]["reg_bits"] == 18  # swept, replaced
    assert any("update period from --config: 51500 samples (2000 Hz)" in n for n in plan.notes)
    with pytest.raises(sw.SweepError, match=r"--config sets rates.coeff_period_samples = 51500 and --param"):
        _plan({"rates.coeff_rate_hz": [1000]}, base=base, config_tables=tables)
    sc = tmp_path / "sc.toml"
    sc.write_text('[scenario]\nkind = "leo"\n[coeff]\nreg_bits = 14\nreg_frac = 12\n')
    with pytest.raises(sw.SweepError, match=r"--config sets coeff.reg_bits = 16 and scenario .*sc.toml sets 14"):
        _plan(scenario_name=str(sc), base=base, config_tables=tables)
    (tmp_path / "t.toml").write_text("[topology]\nn_antennas = 4\n")
    with pytest.raises(sw.SweepError, match=r"--config .*t.toml: \[topology\] is set by the sweep"):
        sw.config_file(str(tmp_path / "t.toml"))
    (tmp_path / "b.toml").write_text("[coeff]\nreg_bits = 99\n")
    with pytest.raises(sw.SweepError, match=r"--config .*b.toml: .*coeff.reg_bits"):
        sw.config_file(str(tmp_path / "b.toml"))


def test_paper_11ghz_on_8_antennas_refused_before_any_work(tmp_path, monkeypatch):
    import host.leo.simulate

    calls = []
    monkeypatch.setattr(host.leo.simulate, "simulate", lambda *a, **k: calls.append(1))
    with pytest.raises(sw.SweepError, match=r"on 8 antennas \(the first 8\) cannot null this band: .*--antennas all"):
        sw.sweep({"coeff.reg_bits": [18]}, out_dir=str(tmp_path / "o"), scenario_name="paper-11ghz", quiet=True)
    assert not calls and not (tmp_path / "o").exists()


def test_bad_grid_point_rejected_before_any_work(tmp_path):
    with pytest.raises(sw.SweepError, match=r"point \(coeff.reg_bits=1, fir.n_phases=8\).*coeff.reg_bits"):
        sw.sweep({"coeff.reg_bits": [12, 1], "fir.n_phases": [8]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    with pytest.raises(sw.SweepError, match=r"point \(fir.out.bits=32, coeff.out.bits=32\).*complex product"):
        sw.sweep({"fir.out.bits": [18, 32], "coeff.out.bits": [32]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    with pytest.raises(sw.SweepError, match="--workers 0"):
        sw.sweep({"coeff.reg_bits": [12]}, out_dir=str(tmp_path / "o"), scenario=TINY, workers=0)
    assert not (tmp_path / "o").exists()
