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
        ({"rates.coeff_rate_hz": [0]}, r"rates.coeff_rate_hz: 0 must be an integer >= 1 \(dividing fs_out\)"),
        ({"rates.coeff_rate_hz": [206_000_000]}, r"rates.coeff_rate_hz = 206000000: must be at most fs_out"),
        ({"rates.coeff_rate_hz": [1000], "rates.coeff_period_samples": [103000]}, "sweep one of"),
        ({"rates.coeff_period_samples": [1 << 25]}, "coeff_period_samples"),
        ({"adc.bits": [17]}, "adc.bits 17 exceeds 16"),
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


MODES = [n for n in sw.PARAMS if n.endswith((".quantization", ".overflow"))]


@pytest.mark.parametrize(
    ("name", "spec", "msg"),
    [
        ("coeff.reg_frac", "49", r"coeff.reg_frac: 49 must be an integer in \[0, 48\]"),
        ("coeff.out.frac", "-1", r"coeff.out.frac: -1 must be an integer in \[0, 48\]"),
        ("fir.tap_frac", "50", r"fir.tap_frac: 50 must be an integer in \[0, 48\]"),
        ("fir.out.frac", "8,x", "not a range start:stop.* of integers"),
        ("product.frac", "99", r"product.frac: 99 must be an integer in \[0, 48\]"),
        ("beam.frac", "49", r"beam.frac: 49 must be an integer in \[0, 48\]"),
        ("beam.bits", "7", r"beam.bits: 7 must be an integer in \[8, 32\]"),
        ("fir.passband_fraction", "1", r"fir.passband_fraction: 1.0 must be a finite number in \(0, 1\)"),
        ("fir.passband_fraction", "0", r"fir.passband_fraction: 0.0 must be a finite number in \(0, 1\)"),
        ("fir.passband_fraction", "0.5,wide", "not a range start:stop.* of numbers"),
        ("fir.passband_fraction", "0.5,0.5", "repeated values"),
        ("delay.rate_bits", "1", r"delay.rate_bits: 1 must be an integer in \[2, 32\]"),
        ("delay.rate_shift", "41", r"delay.rate_shift: 41 must be an integer in \[0, 40\]"),
        *((n, f"{sw.PARAMS[n].domain.choices[0].lower()},NEAREST", f"{n}: 'NEAREST' must be one of ") for n in MODES),
        ("fir.out.quantization", "TRN:RND", "takes names .*: give a list a,b,c"),
        ("fir.out.overflow", ["SAT", 3], "fir.out.overflow: 3 must be one of WRAP, SAT_ZERO, SAT, SAT_SYM"),
        ("host.fit", "lsq,cubic", "host.fit: 'cubic' must be one of endpoint, lsq, minimax"),
        ("null.method", "qr", "null.method: 'qr' must be one of tikhonov, svd, iterated"),
        ("null.depth_db", "0", r"null.depth_db: 0.0 must be a finite number in \(0, 200\]"),
        ("null.depth_db", "201", r"null.depth_db: 201.0 must be a finite number in \(0, 200\]"),
        ("null.points", "0", r"null.points: 0 must be an integer in \[1, 1000\]"),
        ("null.points", "1001", r"null.points: 1001 must be an integer in \[1, 1000\]"),
    ],
)
def test_new_parameters_refuse_values_outside_their_domain(name, spec, msg):
    with pytest.raises(sw.SweepError, match=msg) as e:
        sw.parse_values(name, spec)
    assert "\n" not in str(e.value) and str(e.value).startswith(f"--param {name}=")


def test_values_in_canonical_form_and_float_ranges():
    assert sw.parse_values("fir.out.quantization", "trn, rnd_conv") == ["TRN", "RND_CONV"]
    assert sw.parse_values("host.fit", "MiniMax") == ["minimax"]
    assert sw.parse_values("fir.passband_fraction", "0.5:0.9:0.2") == [0.5, 0.7, 0.9]
    assert sw.parse_values("null.depth_db", [40, 60.5]) == [40.0, 60.5]
    p = sw.PARAMS
    assert sorted(["SAT", "WRAP", "SAT_SYM"], key=p["beam.overflow"].rank) == ["WRAP", "SAT", "SAT_SYM"]
    assert sorted([0.5, 0.9, 0.7], key=p["fir.passband_fraction"].rank) == [0.9, 0.7, 0.5]  # widest is coarsest
    assert sorted(["minimax", "endpoint", "lsq"], key=p["host.fit"].rank) == ["endpoint", "lsq", "minimax"]


@pytest.mark.parametrize(
    ("values", "want"),
    [
        ({"coeff.reg_bits": 12}, {"reg_bits": 12, "reg_frac": 10}),  # the tie
        ({"coeff.reg_bits": 12, "coeff.reg_frac": 11}, {"reg_bits": 12, "reg_frac": 11}),
        ({"coeff.reg_frac": 11, "coeff.reg_bits": 12}, {"reg_bits": 12, "reg_frac": 11}),  # whatever the order
        ({"coeff.reg_frac": 14}, {"reg_bits": 18, "reg_frac": 14}),
    ],
)
def test_fraction_bits_apart_from_widths(values, want):
    plan = _plan({n: [v] for n, v in values.items()})
    assert {k: plan.points[0].config["coeff"][k] for k in want} == want


def test_every_config_field_a_parameter_names_is_set():
    values = {
        "fir.out.bits": 16, "fir.out.frac": 15, "fir.out.quantization": "TRN", "fir.out.overflow": "WRAP",
        "coeff.out.frac": 15, "coeff.out.quantization": "RND", "product.frac": 14, "product.overflow": "SAT_SYM",
        "beam.bits": 12, "beam.frac": 2, "beam.quantization": "RND_ZERO", "fir.passband_fraction": 0.8,
        "fir.tap_frac": 15, "delay.rate_bits": 20, "delay.rate_shift": 20,
    }  # fmt: skip
    cd = _plan({n: [v] for n, v in values.items()}).points[0].config
    for name, v in values.items():
        body = cd
        for k in name.split("."):
            body = body[k]
        assert body == v, name


def test_host_fit_and_null_design_are_scenario_fields_of_the_point():
    plan = _plan({"host.fit": ["endpoint", "minimax"], "null.depth_db": [40, 60], "null.method": ["svd"]})
    pt = plan.points[-1]
    assert pt.scenario == {"coeff_fit": "minimax", "depth_db": 60.0, "method": "svd"}
    assert pt.null_design == {"depth_db": 60.0, "method": "svd"}
    sc = plan.scenario_for(pt.period_samples, plan.realizations[0], **pt.scenario)
    assert (sc.coeff_fit, sc.depth_db, sc.method) == ("minimax", 60.0, "svd")
    assert len(plan.null_designs(plan.points)) == 2 and len({p.key for p in plan.points}) == 4
    # the input does not depend on them: one ADC input for every point
    assert len({plan.input_key(plan.realizations[0], p.config["adc"]) for p in plan.points}) == 1


@pytest.mark.parametrize(
    ("params", "msg"),
    [
        # a designed FIR table takes at most tap_bits + 7 fraction bits: the field is named
        ({"fir.tap_bits": [8], "fir.tap_frac": [16]}, r"point \(fir.tap_bits=8, fir.tap_frac=16\): .*fir.tap_frac: 16"),
        ({"delay.rate_shift": [40]}, r"point \(delay.rate_shift=40\): .*delay.rate_shift: the delay accumulator"),
        ({"coeff.out.bits": [32], "coeff.out.frac": [30], "fir.out.bits": [32]}, "the complex product needs"),
        (
            {"null.depth_db": [200], "null.points": [100]},
            r"source gain .* with the null design depth_db = 200.0, "
            "null_points = 100 cannot null this band",
        ),
    ],
)
def test_bad_combinations_refused_before_any_work_with_the_field_named(params, msg):
    with pytest.raises(sw.SweepError, match=msg):
        _plan(params)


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
    with pytest.raises(sw.SweepError, match=r"--param coeff.reg_bits=\[12, 1\]: coeff.reg_bits: 1 must be"):
        sw.sweep({"coeff.reg_bits": [12, 1], "fir.n_phases": [8]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    with pytest.raises(sw.SweepError, match=r"point \(fir.out.bits=32, coeff.out.bits=32\).*complex product"):
        sw.sweep({"fir.out.bits": [18, 32], "coeff.out.bits": [32]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    with pytest.raises(sw.SweepError, match="--workers 0"):
        sw.sweep({"coeff.reg_bits": [12]}, out_dir=str(tmp_path / "o"), scenario=TINY, workers=0)
    assert not (tmp_path / "o").exists()


def test_the_snr_reference_takes_the_widest_swept_adc():
    """Where adc.bits is swept every point's reference has the widest ADC (its own quantization
    counts in its SNR); elsewhere the point's own ADC (the SNR is the datapath's own error)."""
    plan = _plan({"adc.bits": [6, 12]})
    for p in plan.points:
        assert plan.reference(p.config)["adc"] == {"signed": True, "bits": 12, "frac": 11}
    plan = _plan()
    (p,) = plan.points
    ref = plan.reference(p.config)
    assert ref["adc"] == p.config["adc"] and ref["coeff"]["reg_bits"] == 32 and p.config["coeff"]["reg_bits"] == 18
