"""The scenario vocabulary (host.scenario): built-ins, the TOML form, one loader, one error type."""

from __future__ import annotations

import numpy as np
import pytest

from host.scenario import (
    KINDS,
    LeoScenario,
    ScenarioError,
    ToneScenario,
    builtin_names,
    from_dict,
    load_scenario,
    replace,
)
from host.vectors.golden import recorded_scenario, run_golden
from ifproc import Config, Emulator, IfprocError
from ifproc.cli import main
from ifproc.formats.reader import GoldenFile


def test_builtins_are_the_documented_names_and_kinds():
    assert builtin_names() == ["ata350", "ci", "corners", "default", "paper-11ghz", "rtl"]
    kinds = {n: load_scenario(n).kind for n in builtin_names()}
    assert kinds == {
        "ata350": "leo",
        "ci": "tone",
        "corners": "tone",
        "default": "leo",
        "paper-11ghz": "leo",
        "rtl": "tone",
    }
    for n in builtin_names():  # a built-in's name is its file's name: one name, one scenario
        assert load_scenario(n).name == n


@pytest.mark.parametrize("name", ["ata350", "ci", "corners", "default", "paper-11ghz", "rtl"])
def test_plain_data_round_trip(name):
    sc = load_scenario(name)
    assert from_dict(sc.to_dict()) == sc
    assert isinstance(sc, KINDS[sc.to_dict()["kind"]])


def test_scenario_error_is_the_project_error():
    assert issubclass(ScenarioError, IfprocError)


@pytest.mark.parametrize(
    "text, message",
    [
        ("[scenario]\nname = 'x'\n", "scenario.kind is missing (one of leo, tone)"),
        ("[scenario]\nkind = 'fm'\n", "scenario.kind = 'fm' must be one of leo, tone"),
        ("[scenario]\nkind = 'tone'\nwindow_ms = 1.0\n", "unknown key scenario.window_ms for kind 'tone'"),
        ("[scenario]\nkind = 'leo'\nfreq_hz = 'high'\n", "scenario.freq_hz = 'high' must be a number"),
        ("[scenario]\nkind = 'leo'\nfreq_hz = nan\n", "scenario.freq_hz: nan must be a finite number"),
        ("[scenario]\nkind = 'leo'\nsource_el_deg = 200.0\n", "scenario.source_el_deg: 200.0 must be a finite"),
        ("[scenario]\nkind = 'tone'\nduration_ms = inf\n", "scenario.duration_ms: inf must be a finite number"),
        ("[scenario]\nkind = 'tone'\nantennas = ['1a', '1a']\n", "scenario.antennas: '1a' is listed twice"),
        ("[scenario]\nkind = 'tone'\nnoise_rms = -0.5\n", "scenario.noise_rms: -0.5 must be a finite number"),
        ("[scenario]\nkind = 'tone'\nseed = -1\n", "scenario.seed: -1 must be an integer"),
        ("[scenario]\nkind = 'tone'\npols = ['X', 'X']\n", "scenario.pols: ['X', 'X'] must be distinct"),
        ("[scenario]\nkind = 'tone'\n[rates]\nfs_in_hz = 1\n", "[rates] is set by the [scenario] table"),
        ("[scenario]\nkind = 'tone'\n[extra]\n", "unknown table or key 'extra'"),
        ("[scenario]\nkind = 'tone'\n[beam]\nbits = 99\n", "beam.format.bits: 99"),
        ("[scenario\n", "invalid TOML"),
        ("title = 1\n", "unknown table or key 'title'"),
        ("[scenari]\nkind = 'tone'\n", "unknown table or key 'scenari'"),
        ("[beam]\nbits = 12\nfrac = 4\n", "needs a [scenario] table"),
        ("[scenario]\nkind = 'tone'\nantennas = ['zz']\n", "scenario.antennas: ['zz'] are not ATA-42 names"),
        ("[scenario]\nkind = 'tone'\nantennas = []\n", "scenario.antennas: [] must be a non-empty list"),
        ("[scenario]\nkind = 'leo'\nwindow_ms = 0.2\n", "scenario.window_ms: 0.2 gives tone spacings of 50 DFT bins"),
    ],
)
def test_bad_files_are_refused_naming_file_and_key(tmp_path, text, message):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(p))
    assert "s.toml" in str(e.value) and message in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "cls, kw, field",
    [
        (ToneScenario, {"name": ""}, "name"),
        (ToneScenario, {"pols": ("Z",)}, "pols"),
        (ToneScenario, {"seed": True}, "seed"),
        (ToneScenario, {"traffic": "x"}, "traffic"),
        (ToneScenario, {"tunings": 0}, "tunings"),
        (ToneScenario, {"subsets": ((1.5,),)}, "subsets"),
        (ToneScenario, {"antennas": ()}, "antennas"),
        (ToneScenario, {"antennas": ("1a", "1a")}, "antennas"),
        (ToneScenario, {"antennas": ("zz",)}, "antennas"),
        (ToneScenario, {"duration_ms": 60_000.0, "block_ms": 0.001}, "block_ms"),
        (LeoScenario, {"array": "vla"}, "array"),
        (LeoScenario, {"n_antennas": 43}, "n_antennas"),
        (LeoScenario, {"freq_hz": float("nan")}, "freq_hz"),
        (LeoScenario, {"window_ms": 4.0005}, "window_ms"),
        (LeoScenario, {"window_ms": 0.2}, "window_ms"),
        (LeoScenario, {"tone_spacing_hz": 250_001.0}, "tone_spacing_hz"),
        # host.model.weights.NullBand's checks, named by the scenario's fields
        (LeoScenario, {"null_bandwidth_hz": 200e6}, "null_bandwidth_hz"),
        (LeoScenario, {"depth_db": 0.0}, "depth_db"),
        (LeoScenario, {"method": "x"}, "method"),
        (LeoScenario, {"coeff_fit": "cubic"}, "coeff_fit"),
    ],
)
def test_each_field_check_names_its_field_as_an_attribute(cls, kw, field):
    with pytest.raises(ScenarioError) as e:  # from_dict names the file's key scenario.FIELD by it
        cls(**kw)
    assert e.value.field == field and str(e.value).startswith(f"{field}: "), str(e.value)


def test_integers_are_taken_numpy_s_too_and_bools_are_not():
    sc = from_dict({"kind": "leo", "seed": np.int64(3), "freq_hz": np.int32(10**9), "null_points": np.uint8(5)})
    assert (sc.seed, sc.freq_hz, sc.null_points) == (3, 1e9, 5) and type(sc.seed) is int
    assert type(sc.freq_hz) is float and from_dict(sc.to_dict()) == sc
    for key in ("seed", "freq_hz"):
        with pytest.raises(ScenarioError, match=rf"scenario\.{key} = True must be an? (integer|number)"):
            from_dict({"kind": "leo", key: True})


def test_non_utf8_and_missing_files(tmp_path):
    p = tmp_path / "latin.toml"
    p.write_bytes(b"[scenario]\nkind = 'tone'\nname = '\xe9'\n")
    with pytest.raises(ScenarioError, match=r"latin\.toml: not UTF-8 text"):
        load_scenario(str(p))
    for spec in ("nope", str(tmp_path)):
        with pytest.raises(ScenarioError, match="neither a built-in scenario"):
            load_scenario(spec)
    with pytest.raises(ScenarioError, match=r"absent\.toml: no such file"):
        load_scenario(str(tmp_path / "absent.toml"))


@pytest.mark.parametrize("ms", [float("nan"), float("inf"), 0.0, -1.0])
def test_bad_durations_are_refused(ms):
    for name in ("rtl", "default"):
        with pytest.raises(ScenarioError, match="--ms"):
            load_scenario(name).with_duration_ms(ms)


def test_a_file_sets_widths_and_the_scenario_topology_and_rates(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text(
        "[scenario]\nkind = 'tone'\nantennas = ['2b', '3c', '4e']\ncoeff_period_samples = 2060\n"
        "[coeff]\nreg_bits = 14\nreg_frac = 12\n"
    )
    sc = load_scenario(str(p))
    assert isinstance(sc, ToneScenario) and sc.name == "mine"
    cfg = sc.configure()
    assert cfg.coeff.reg_bits == 14 and cfg.topology.n_antennas == 3 and cfg.rates.coeff_period_samples == 2060


def test_a_file_s_table_overlays_the_base_key_by_key(tmp_path):
    """The scenario's [coeff] slope_bits over a base with other coefficient widths: both kept."""
    p = tmp_path / "mine.toml"
    p.write_text("[scenario]\nkind = 'tone'\nantennas = ['2b', '3c']\n[coeff]\nslope_bits = 12\n[fir.out]\nbits = 17\n")
    base = Config.from_dict({"coeff": {"reg_bits": 14, "reg_frac": 12}, "fir": {"tap_bits": 16}})
    cfg = load_scenario(str(p)).configure(base)
    assert (cfg.coeff.reg_bits, cfg.coeff.reg_frac, cfg.coeff.slope_bits) == (14, 12, 12)
    assert cfg.fir.tap_bits == 16 and cfg.fir.out.format.bits == 17


def test_nulls_the_array_cannot_form_are_a_scenario_error(tmp_path, capsys, small_leo_toml):
    p = tmp_path / "tiny.toml"
    p.write_text(small_leo_toml.replace("n_antennas = 8", "n_antennas = 4"))
    assert main(["run", "--scenario", str(p), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "scenario small: rfi_rel_delay_s: nulling this emitter would cut the source gain" in err
    assert "Traceback" not in err


def test_cli_run_and_golden_share_names(tmp_path, capsys):
    assert main(["run", "--scenario", "ci", "--out", str(tmp_path / "r")]) == 0
    assert "tone scenario ci" in capsys.readouterr().out
    assert main(["run", "ci", "--scenario", "rtl"]) == 2
    assert "given twice" in capsys.readouterr().err
    assert main(["sweep", "--scenario", "rtl", "--param", "coeff.reg_bits=10"]) == 2
    assert "needs a 'leo' scenario" in capsys.readouterr().err


def test_golden_of_a_leo_scenario_replays_bit_exact(tmp_path, tiny_leo):
    """A LEO scenario recorded as golden vectors: its ADC input and register loads, fed back
    through the emulator, give the recorded beams again, bit for bit."""
    sc = load_scenario(tiny_leo)
    assert isinstance(sc, LeoScenario)
    path = str(tmp_path / "leo.mcap")
    run = run_golden(path, sc, taps=("coeff",))
    g = GoldenFile(path)
    assert g.complete and run.stop_reason == "complete" and g.stages == ("adc", "coeff", "beam")
    assert recorded_scenario(g) == sc
    emu = Emulator(g.config)
    g.load_registers(emu)
    beams = [emu.process(x).beams.numpy() for _, x in g.input_blocks()]
    got = np.concatenate(beams, axis=1)
    for ident in g.select("beam"):
        want = np.concatenate([np.asarray(b.values).reshape(-1, 2) for b in g.blocks(ident)])
        assert np.array_equal(got[ident.index, : len(want)], want), ident.topic


def test_a_leo_run_that_cannot_fit_in_memory_is_refused_before_work(monkeypatch):
    import host.scenario as scenario_mod

    monkeypatch.setattr(scenario_mod, "_memory_bytes", lambda: 4.0 * 2**30)
    sc = load_scenario("default").with_duration_ms(100.0)  # 84 streams x 15.5 M samples: 2.9 GiB
    with pytest.raises(ScenarioError, match=r"100 ms of 84 streams would hold 2\.9 GiB .* half this machine's 4 GiB"):
        sc.configure()
    load_scenario("default").configure()  # the built-in's 4.5 ms (0.1 GiB) fits


def test_the_scenario_s_fit_makes_the_coefficient_registers():
    from host.leo.run import prepare
    from host.model.streams import register_streams

    base = LeoScenario(n_antennas=8, pols=("X",), settle_ms=0.1, window_ms=0.4, coeff_period_samples=10300)
    preps = {fit: prepare(replace(base, coeff_fit=fit), simulate=False) for fit in ("endpoint", "minimax")}
    assert not np.array_equal(preps["endpoint"].streams[0].a1, preps["minimax"].streams[0].a1)
    p = preps["minimax"]
    again = register_streams(p.config1, p.tracking_on, 0, p.n_epochs, fit="minimax")
    assert np.array_equal(again.a0, p.streams[0].a0) and np.array_equal(again.b1, p.streams[0].b1)
