"""The library API refuses bad input with the documented exception, naming the field and the value.

One table per part of the API, one test id per case (``pytest --co -q tests/test_bad_input_api.py``
lists them): the configuration (``Config`` and its sections), both emulators (constructors, path
keys, register loads, ``process``), the MCAP reader and ``verify``, ``host.scenario`` and
``host.sweep``.  Each case raises the table's ``IfprocError`` subclass with a one-line message that
holds the case's fragment; NumPy integers are taken wherever Python ints are, and legitimate input
once refused is accepted (the last tests).
The command line has tests/cli/test_bad_input.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ifproc import (
    CoeffConfig,
    Config,
    ConfigError,
    DelayConfig,
    Emulator,
    FirConfig,
    Format,
    IfprocError,
    InputError,
    Rates,
    ReferenceEmulator,
    Requant,
    Topology,
)

NAN, INF = math.nan, math.inf
ONE_BEAM = {"n_antennas": 2, "n_tunings": 1, "beams_per_tuning": 1}
SMALL = Config(topology=Topology(**ONE_BEAM), rates=Rates(coeff_period_samples=100))
NS = SMALL.topology.n_streams  # 4 streams: antennas 0, 1 x pols X, Y
ADC17 = Config(adc=Format(True, 17, 16))  # wider than the LEO simulator's int16 codes


def case(id: str, call, fragment: str):
    return pytest.param(call, fragment, id=id)


def raises(error: type[IfprocError], call, fragment: str) -> None:
    with pytest.raises(error) as e:
        call()
    assert fragment in str(e.value) and "\n" not in str(e.value), str(e.value)


CONFIG = [
    case("antennas-zero", lambda: Topology(n_antennas=0).validate(), "topology.n_antennas: 0 must be an integer"),
    case("antennas-bool", lambda: Topology(n_antennas=True).validate(), "topology.n_antennas: True must be"),
    case("antennas-float", lambda: Topology(n_antennas=2.0).validate(), "topology.n_antennas: 2.0 must be"),
    case("antennas-numpy-bool", lambda: Topology(n_antennas=np.bool_(True)).validate(), "topology.n_antennas: "),
    case("antennas-4097", lambda: Topology(n_antennas=4097).validate(), "topology.n_antennas: 4097 must be"),
    case("pols-empty-name", lambda: Topology(pols=("X", "")).validate(), "topology.pols: ('X', '') must be"),
    case("pols-three", lambda: Topology(pols=("X", "Y", "Z")).validate(), "topology.pols: ('X', 'Y', 'Z')"),
    case("pols-twice", lambda: Config(topology=Topology(pols=("X", "X"))), "topology.pols: ('X', 'X')"),
    case("tunings-17", lambda: Topology(n_tunings=17).validate(), "topology.n_tunings: 17 must be an integer"),
    case("beams-zero", lambda: Topology(beams_per_tuning=0).validate(), "topology.beams_per_tuning: 0 must be"),
    case("subsets-int", lambda: Topology(**ONE_BEAM, subsets=5).validate(), "topology.subsets: 5 given, need one"),
    case("subsets-count", lambda: Topology(**ONE_BEAM, subsets=((0,), (1,))).validate(), "2 subsets given"),
    case("subsets-row-int", lambda: Topology(**ONE_BEAM, subsets=(0,)).validate(), "topology.subsets[0]: 0 is not"),
    case("subsets-row-empty", lambda: Topology(**ONE_BEAM, subsets=((),)).validate(), "topology.subsets[0]: empty"),
    case("subsets-unsorted", lambda: Topology(**ONE_BEAM, subsets=((1, 0),)).validate(), "[1, 0] must list distinct"),
    case("subsets-twice", lambda: Topology(**ONE_BEAM, subsets=((1, 1),)).validate(), "[1, 1] must list distinct"),
    case("subsets-bool", lambda: Topology(**ONE_BEAM, subsets=((True,),)).validate(), "subsets[0]: True must be"),
    case("subsets-range", lambda: Topology(**ONE_BEAM, subsets=((0, 5),)).validate(), "subsets[0]: 5 must be"),
    case("fs-in-nan", lambda: Rates(fs_in_hz=NAN).validate(), "rates.fs_in_hz: nan must be an integer"),
    case("fs-in-float", lambda: Rates(fs_in_hz=155e6).validate(), "rates.fs_in_hz: 155000000.0 must be"),
    case("fs-out-above-in", lambda: Rates(fs_in_hz=100, fs_out_hz=155).validate(), "rates.fs_out_hz: 155 must be"),
    case("period-zero", lambda: Rates(coeff_period_samples=0).validate(), "rates.coeff_period_samples: 0 must be"),
    case("period-bool", lambda: Rates(coeff_period_samples=True).validate(), "rates.coeff_period_samples: True"),
    case("rate-ratio", lambda: Rates(fs_in_hz=1021, fs_out_hz=1).validate(), "rates: fs_in_hz/fs_out_hz = 1021/1"),
    case("int-bits-17", lambda: DelayConfig(int_bits=17).validate(), "delay.int_bits: 17 must be an integer"),
    case("frac-bits-float", lambda: DelayConfig(frac_bits=16.0).validate(), "delay.frac_bits: 16.0 must be"),
    case("rate-bits-one", lambda: DelayConfig(rate_bits=1).validate(), "delay.rate_bits: 1 must be an integer"),
    case("rate-shift-41", lambda: DelayConfig(rate_shift=41).validate(), "delay.rate_shift: 41 must be"),
    case("phases-zero", lambda: FirConfig(n_phases=0).validate(), "fir.n_phases: 0 must be an integer"),
    case("tap-bits-one", lambda: FirConfig(tap_bits=1).validate(), "fir.tap_bits: 1 must be an integer"),
    case("tap-frac-49", lambda: FirConfig(tap_frac=49).validate(), "fir.tap_frac: 49 must be an integer"),
    case("passband-nan", lambda: FirConfig(passband_fraction=NAN).validate(), "fir.passband_fraction: nan must be"),
    case("passband-inf", lambda: FirConfig(passband_fraction=INF).validate(), "fir.passband_fraction: inf must be"),
    case("passband-bool", lambda: FirConfig(passband_fraction=True).validate(), "fir.passband_fraction: True"),
    case("passband-string", lambda: FirConfig(passband_fraction="0.9").validate(), "fir.passband_fraction: '0.9'"),
    case("passband-zero", lambda: FirConfig(passband_fraction=0.0).validate(), "fir.passband_fraction: 0.0 must"),
    case("taps-rows", lambda: FirConfig(taps=((1,) * 8,)).validate(), "fir.taps: need fir.n_phases = 32 rows"),
    case("taps-list", lambda: FirConfig(n_phases=1, taps=[[1] * 8]).validate(), "fir.taps: need fir.n_phases = 1"),
    case("taps-short-row", lambda: FirConfig(n_phases=1, taps=((1,) * 7,)).validate(), "fir.taps[0]: need 8 taps"),
    case("taps-float", lambda: FirConfig(n_phases=1, taps=((0.5,) * 8,)).validate(), "fir.taps[0][0]: 0.5 does"),
    case("taps-bool", lambda: FirConfig(n_phases=1, taps=((True,) * 8,)).validate(), "fir.taps[0][0]: True does"),
    case("taps-wide", lambda: FirConfig(n_phases=1, taps=((1 << 17,) * 8,)).validate(), "131072 does not fit"),
    case("fir-out-unsigned", lambda: FirConfig(out=Requant(Format(False, 18, 16))).validate(), "fir.out.format.signed"),
    case(
        "fir-out-quantization",
        lambda: FirConfig(out=Requant(Format(True, 18, 16), "RND_UP")).validate(),
        "fir.out.quantization: 'RND_UP'",
    ),
    case("reg-bits-one", lambda: CoeffConfig(reg_bits=1).validate(), "coeff.reg_bits: 1 must be an integer"),
    case("slope-shift-41", lambda: CoeffConfig(slope_shift=41).validate(), "coeff.slope_shift: 41 must be"),
    case("coeff-out-unsigned", lambda: CoeffConfig(out=Requant(Format(False, 18, 16))).validate(), "coeff.out"),
    case("section-type", lambda: Config(rates=3), "rates: 3 is not a Rates"),
    case("adc-unsigned", lambda: Config(adc=Format(False, 8, 7)), "adc.signed: false"),
    case("adc-bits-40", lambda: Config(adc=Format(True, 40, 7)), "adc.bits: 40 must be an integer in [2, 32]"),
    case("int64-widths", lambda: Config(coeff=CoeffConfig(reg_bits=32, slope_shift=40)), "coeff.reg_bits, coeff"),
    case("from-dict-list", lambda: Config.from_dict([1]), "config: expected a table, got list"),
    case("from-dict-unknown", lambda: Config.from_dict({"firr": {}}), "config: unknown key 'firr'"),
    case("from-dict-format", lambda: Config.from_dict({"adc": 3}), "config: adc must be a table"),
    case("from-dict-field", lambda: Config.from_dict({"fir": {"n_phases": "many"}}), "fir.n_phases: 'many'"),
    case("from-toml-fd", lambda: Config.from_toml(3), "path: 3 is not a file name"),
    case("replace-unknown", lambda: SMALL.replace(nope=1), "nope: not a section of Config"),
    case("requant-format", lambda: Config(beam=Requant(3)), "beam.format: 3 is not a Format"),
    case("requant-type", lambda: Config(product=Format(True, 18, 16)), "product: Format("),
    case("fir-out-type", lambda: FirConfig(out=3).validate(), "fir.out: 3 is not a Requant"),
    case("from-toml-missing", lambda: Config.from_toml("/nonexistent/c.toml"), "/nonexistent/c.toml: cannot read"),
]


def _two_loads(emu):
    emu.load_delay(0, 100, 5)
    emu.load_delay(0, 100, 6)


def _past(emu):
    emu.process(np.zeros((NS, 400, 2), np.int16))
    emu.load_delay(0, 10, 0)


def _one(dtype, value):
    """A block of zeros with one component `value` (stream 2, sample 3, Q)."""
    x = np.zeros((NS, 5, 2), dtype)
    x[2, 3, 1] = value
    return x


ragged = [[[0, 0]] * 5] * 3 + [[[0, 0]] * 4]
EMULATOR = [
    case("config-int", lambda cls: cls(3), "config: expected an ifproc.Config, got int"),
    case("start-negative", lambda cls: cls(SMALL, start_sample=-1), "start_sample: -1 must be an integer"),
    case("start-bool", lambda cls: cls(SMALL, start_sample=True), "start_sample: True must be an integer"),
    case("start-float", lambda cls: cls(SMALL, start_sample=1.5), "start_sample: 1.5 must be an integer"),
    case("start-huge", lambda cls: cls(SMALL, start_sample=2**53), f"start_sample: {2**53} must be"),
    case("samples-ragged", lambda cls: cls(SMALL).process(ragged), "stream 3 holds 4 samples, stream 0 5"),
    case("samples-row-int", lambda cls: cls(SMALL).process([[[0, 0]] * 5] * 3 + [5]), "stream 3: 5 is not a list"),
    case("samples-not-pair", lambda cls: cls(SMALL).process([[[0, 0]] * 5] * 3 + [[[0, 0]] * 4 + [7]]), "7 is not"),
    case("samples-triple", lambda cls: cls(SMALL).process([[[1, 2, 3]] * 5] * NS), "samples: shape (4, 5, 3)"),
    case("samples-bool", lambda cls: cls(SMALL).process([[[True, 0]] * 5] * NS), "value True is outside the ADC"),
    case("samples-float", lambda cls: cls(SMALL).process([[[0.5, 1]] * 5] * NS), "value 0.5 is outside the ADC"),
    case("samples-string", lambda cls: cls(SMALL).process("abc"), "samples: expected an array"),
    case("samples-streams", lambda cls: cls(SMALL).process(np.zeros((3, 10, 2), np.int16)), "samples: shape (3, 10"),
    case("samples-2d", lambda cls: cls(SMALL).process(np.zeros((NS, 10), np.int16)), "samples: shape (4, 10)"),
    case("samples-f8", lambda cls: cls(SMALL).process(np.zeros((NS, 5, 2))), "samples: dtype '<f8'"),
    case("samples-big-endian", lambda cls: cls(SMALL).process(np.zeros((NS, 5, 2), ">i2")), "dtype '>i2'"),
    case(
        "samples-128",
        lambda cls: cls(SMALL).process(_one(np.int16, 128)),
        "stream 2 (antenna 1, pol X, tuning 0), input sample 3",
    ),
    case(
        "samples-2-32",
        lambda cls: cls(SMALL).process(_one(np.int64, 2**32)),
        "stream 2 (antenna 1, pol X, tuning 0), input sample 3",
    ),
    case("path-float", lambda cls: cls(SMALL).load_delay((0.0, "X", 0, 0), 0, 0), "the antenna 0.0 is not an"),
    case("path-bools", lambda cls: cls(SMALL).load_delay((True, "X", False, False), 0, 0), "the antenna True is"),
    case("path-numpy-bool", lambda cls: cls(SMALL).load_delay((0, "X", 0, np.bool_(False)), 0, 0), "the beam "),
    case("path-index-float", lambda cls: cls(SMALL).load_delay(1.0, 0, 0), "path: 1.0 must be an index or"),
    case("path-index-bool", lambda cls: cls(SMALL).load_delay(np.bool_(True), 0, 0), "must be an index or"),
    case("path-string", lambda cls: cls(SMALL).load_delay("X", 0, 0), "path: 'X' must be an index or"),
    case("path-three", lambda cls: cls(SMALL).load_delay((0, "X", 0), 0, 0), "path: (0, 'X', 0) must be an index"),
    case("path-pol", lambda cls: cls(SMALL).load_delay((0, "Z", 0, 0), 0, 0), "path: pol 'Z' is not one of"),
    case("path-antenna", lambda cls: cls(SMALL).load_delay((5, "X", 0, 0), 0, 0), "path: (5, 'X', 0, 0) does not"),
    case("path-index-99", lambda cls: cls(SMALL).load_delay(99, 0, 0), "path: index 99 is outside [0, 3]"),
    case("path-index-negative", lambda cls: cls(SMALL).load_delay(-1, 0, 0), "path: index -1 is outside"),
    case("n-bool", lambda cls: cls(SMALL).load_delay(0, True, 0), "delay load sample index True must be"),
    case("n-float", lambda cls: cls(SMALL).load_delay(0, 1.5, 0), "delay load sample index 1.5 must be"),
    case("n-negative", lambda cls: cls(SMALL).load_coeff(0, -100, 0, 0, 0, 0), "coefficient load sample index -100"),
    case("n-huge", lambda cls: cls(SMALL).load_delay(0, 2**53, 0), f"delay load sample index {2**53} must be"),
    case("tau0-float", lambda cls: cls(SMALL).load_delay(0, 0, 1.5), "tau0 = 1.5 does not fit u27.16"),
    case("tau0-bool", lambda cls: cls(SMALL).load_delay(0, 0, True), "tau0 = True does not fit u27.16"),
    case("tau0-negative", lambda cls: cls(SMALL).load_delay(0, 0, -1), "tau0 = -1 does not fit u27.16"),
    case("tau0-huge", lambda cls: cls(SMALL).load_delay(0, 0, 1 << 27), "tau0 = 134217728 does not fit"),
    case("tau1-wide", lambda cls: cls(SMALL).load_delay(0, 0, 0, 1 << 17), "tau1 = 131072 does not fit s18.40"),
    case("a1-wide", lambda cls: cls(SMALL).load_coeff(0, 0, 0, 1 << 17, 0, 0), "a1 = 131072 does not fit s18.31"),
    case("b1-numpy-float", lambda cls: cls(SMALL).load_coeff(0, 0, 0, 0, 0, np.float64(1)), "b1 = np.float64(1.0)"),
    case("coeff-off-epoch", lambda cls: cls(SMALL).load_coeff(0, 150, 0, 0, 0, 0), "next boundary 200"),
    case("taps-string", lambda cls: cls(SMALL).process(np.zeros((NS, 5, 2), np.int16), taps="no"), "taps: 'no'"),
    case("outputs-ready-float", lambda cls: cls(SMALL).outputs_ready(1.5), "m_end: 1.5 must be an integer"),
    case("outputs-ready-string", lambda cls: cls(SMALL).outputs_ready("x"), "m_end: 'x' must be an integer"),
    case("delay-out-of-order", lambda cls: _two_loads(cls(SMALL)), "out of order (previous load at 100"),
    case("delay-in-the-past", lambda cls: _past(cls(SMALL)), "in the past (next output sample is 263)"),
]


def _golden(tmp_path, name: str, data: bytes):
    from ifproc.formats.reader import GoldenFile

    p = tmp_path / name
    p.write_bytes(data)
    return GoldenFile(str(p))


def _verify(ci: str, **kw):
    from ifproc.formats.verify import verify

    return verify(ci, ci, "beam", **kw)


def _verify_hex(tmp, ci: str, data: bytes):
    from ifproc.formats.verify import verify

    (tmp / "r.hex").write_bytes(data)
    return verify(ci, str(tmp / "r.hex"), "beam", "X/0/0")


def _ci_golden(ci: str):
    from ifproc.formats.reader import GoldenFile

    return GoldenFile(ci)


FILES = [
    case("missing", lambda tmp, ci: _ci_golden(str(tmp / "none.mcap")), "none.mcap: cannot read"),
    case("path-int", lambda tmp, ci: _ci_golden(3), "path: 3 is not a file name"),
    case("path-none", lambda tmp, ci: _ci_golden(None), "path: None is not a file name"),
    case("a-dir", lambda tmp, ci: _ci_golden(str(tmp)), ": cannot read"),
    case("empty", lambda tmp, ci: _golden(tmp, "e.mcap", b""), "e.mcap: not an MCAP file (no MCAP magic"),
    case("text", lambda tmp, ci: _golden(tmp, "t.mcap", b"hello"), "t.mcap: not an MCAP file"),
    case("cut", lambda tmp, ci: _golden(tmp, "c.mcap", open(ci, "rb").read()[:50_000]), "c.mcap: truncated"),
    case("no-version", lambda tmp, ci: _stripped(tmp, ci, "format_version"), "ifproc-golden format version None"),
    case("select-stage", lambda tmp, ci: _ci_golden(ci).select("bogus"), "holds no stage 'bogus'"),
    case("select-channel", lambda tmp, ci: _ci_golden(ci).select("beam", "X/0/7"), "holds no channel 'X/0/7'"),
    case("verify-max-report", lambda tmp, ci: _verify(ci, max_report=-1), "max_report: -1 must be an integer"),
    case("verify-skip-bool", lambda tmp, ci: _verify(ci, skip_words=True), "skip_words: True must be an integer"),
    case("verify-latency-skip", lambda tmp, ci: _verify(ci, find_latency=3, skip_words=2), "give one"),
    case(
        "verify-hex-not-utf8", lambda tmp, ci: _verify_hex(tmp, ci, b"0\n\xe9\n"), "r.hex:2: not UTF-8 text (byte 0xe9)"
    ),
    case("export-no-stage", lambda tmp, ci: _export(tmp, ci, "hex"), "stage: needed for format hex"),
    case("export-format", lambda tmp, ci: _export(tmp, ci, "vcd", "beam"), "format: 'vcd' is not one of"),
    case("export-channel", lambda tmp, ci: _export(tmp, ci, "hex", "beam", "X/0/7"), "holds no channel 'X/0/7'"),
    case("export-coe-stage", lambda tmp, ci: _export(tmp, ci, "coe", "beam"), "format coe is the FIR table"),
]


def _export(tmp, ci, fmt, stage=None, selector=None):
    """export() refuses before it makes out_dir (test_golden_file checks that nothing is there)."""
    from ifproc.formats.export import export

    return export(_ci_golden(ci), fmt, str(tmp / "o"), stage, selector)


def _scenario(name: str = "ci"):
    from host.scenario import load_scenario

    return load_scenario(name)


def _sc():
    import host.scenario

    return host.scenario


SCENARIO = [
    case("unknown-name", lambda: _sc().load_scenario("nope"), "nope: neither a built-in scenario"),
    case("name-int", lambda: _sc().load_scenario(3), "scenario: 3 is not a name or a file name"),
    case("from-dict-list", lambda: _sc().from_dict([1]), "scenario: expected a table, got list"),
    case("configure-base-int", lambda: _scenario().configure(3), "base: expected an ifproc.Config, got int"),
    case("missing-toml", lambda: _sc().load_scenario("/nonexistent/s.toml"), "/nonexistent/s.toml: no such file"),
    case("a-dir", lambda: _sc().load_scenario("/"), "/: neither a built-in scenario"),
    case("replace-unknown", lambda: _sc().replace(_scenario(), nope=1), "scenario ci: "),
    case("replace-seed-bool", lambda: _sc().replace(_scenario(), seed=True), "seed: True must be an integer"),
    case("replace-seed-numpy-bool", lambda: _sc().replace(_scenario(), seed=np.bool_(True)), "seed: "),
    case("replace-freq-nan", lambda: _sc().replace(_scenario("default"), freq_hz=NAN), "freq_hz: nan must be"),
    case("replace-duration-inf", lambda: _sc().replace(_scenario(), duration_ms=INF), "duration_ms: inf must be"),
    case("replace-amplitude-string", lambda: _sc().replace(_scenario(), tone_amplitude="1"), "tone_amplitude: '1'"),
    case("ms-nan", lambda: _scenario().with_duration_ms(NAN), "--ms: nan must be a finite number"),
    case("ms-bool", lambda: _scenario("default").with_duration_ms(True), "--ms: True must be a finite number"),
    case("ms-before-settle", lambda: _scenario("default").with_duration_ms(0.4), "--ms 0.4 must exceed"),
    case("from-dict-kind", lambda: _sc().from_dict({"kind": "x"}), "scenario.kind = 'x' must be one of leo, tone"),
    case("from-dict-no-kind", lambda: _sc().from_dict({}), "scenario.kind is missing"),
    case("from-dict-tuple", lambda: _sc().from_dict({"kind": "tone", "pols": "X"}), "scenario.pols must be a list"),
    case("leo-antennas", lambda: _sc().LeoScenario(n_antennas=43), "n_antennas: 43 must be in [1, 42] for ata42"),
    case("leo-method", lambda: _sc().LeoScenario(method="x"), "method: 'x' is not one of ('tikhonov'"),
    case("tone-antennas", lambda: _sc().ToneScenario(antennas=("1a", "zz")), "antennas: ['zz'] are not ATA-42"),
    case("tone-subsets", lambda: _sc().ToneScenario(subsets=((0, 1.5),)), "subsets: ((0, 1.5),) must be a list"),
    case("tone-blocks", lambda: _sc().ToneScenario(duration_ms=1000.0, block_ms=0.001), "1000000 blocks, more"),
    case("replace-pols", lambda: _sc().replace(_scenario(), pols=("X", "Z")), "pols: ['X', 'Z'] must be distinct"),
    case("name-empty", lambda: _sc().load_scenario(""), "scenario: '' is empty; give a name or a file name"),
    case("name-blank", lambda: _sc().load_scenario("  "), "scenario: '  ' is empty"),
    case("leo-adc-17", lambda: _scenario("default").configure(ADC17), "scenario default: adc.bits 17 exceeds 16"),
]


def _sweep(tmp_path, params=None, **kw):
    from host.sweep import sweep

    return sweep(params or {"coeff.reg_bits": [18]}, out_dir=str(tmp_path / "o"), quiet=True, **kw)


def _values(spec):
    from host.sweep.params import parse_values

    return parse_values("coeff.reg_bits", spec)


SWEEP = [
    case(
        "grid",
        lambda tmp: _sweep(tmp, {"coeff.reg_bits": list(range(2, 33)), "fir.n_phases": list(range(1, 1001))}),
        "31 x 1000 = 31000 points",
    ),
    case("range", lambda tmp: _values("1:100000"), "--param coeff.reg_bits=1:100000: 100000 values"),
    case("values-bool", lambda tmp: _values([True]), "coeff.reg_bits: True must be an integer in [2, 32]"),
    case("values-spec", lambda tmp: _values(1.5), "coeff.reg_bits=1.5: coeff.reg_bits: 1.5 must be an integer"),
    case("values-long", lambda tmp: _values(list(range(40))), "=[0, 1, 2, ... (40 values)]: coeff.reg_bits: 0 must"),
    case("workers-zero", lambda tmp: _sweep(tmp, workers=0), "--workers 0: must be a whole number >= 1"),
    case("workers-bool", lambda tmp: _sweep(tmp, workers=True), "--workers True: must be a whole number"),
    case("scheduler", lambda tmp: _sweep(tmp, scheduler="a b"), "--scheduler 'a b': expected"),
    case("thresholds-nan", lambda tmp: _sweep(tmp, thresholds={"phase_deg": NAN}), "phase_deg=nan: not a finite"),
    case("thresholds-unknown", lambda tmp: _sweep(tmp, thresholds={"phase": 1}), "--require phase: unknown"),
    case("seeds-zero", lambda tmp: _sweep(tmp, seeds=0), "--seeds 0: must be a whole number in [1, 16]"),
    case("ms-inf", lambda tmp: _sweep(tmp, ms=INF), "--ms: inf must be a finite number"),
    case("scenario-key", lambda tmp: _sweep(tmp, scenario={"window": 1.0}), "[sweep.scenario]: unknown key 'window'"),
    case("phase-negative", lambda tmp: _sweep(tmp, thresholds=["phase_deg=-1"]), "phase_deg=-1: must be >= 0"),
    case("delay-negative", lambda tmp: _sweep(tmp, thresholds={"delay_samples": -0.1}), "delay_samples=-0.1: must"),
    case("saturations-half", lambda tmp: _sweep(tmp, thresholds=["saturations=0.5"]), "saturations=0.5: must be a"),
    case("saturations-negative", lambda tmp: _sweep(tmp, thresholds={"register_saturations": -1}), "a whole number"),
    case("base-adc-17", lambda tmp: _sweep(tmp, base=ADC17), "--config: adc.bits 17 exceeds 16, the host simulator"),
]

OUT_DIRS = [  # ifproc.files.check_output_dir, as sweep() calls it (an IfprocError, not a SweepError)
    case("out-empty", lambda tmp: _sweep_out(""), "--out '': an empty name"),
    case("out-under-a-file", lambda tmp: _sweep_out(str(_a_file(tmp) / "o")), "a_file is a file, not a directory"),
]


def _sweep_out(out_dir: str):
    from host.sweep import sweep

    return sweep({"coeff.reg_bits": [18]}, out_dir=out_dir, quiet=True)


def _a_file(tmp):
    (tmp / "a_file").write_text("x")
    return tmp / "a_file"


@pytest.mark.parametrize("call, fragment", CONFIG)
def test_config(call, fragment):
    raises(ConfigError, call, fragment)


@pytest.mark.parametrize("cls", [Emulator, ReferenceEmulator], ids=["warp", "reference"])
@pytest.mark.parametrize("call, fragment", EMULATOR)
def test_emulator(cls, call, fragment):
    raises(InputError, lambda: call(cls), fragment)


def test_emulator_device():
    raises(InputError, lambda: Emulator(SMALL, device="tpu"), "device: 'tpu'")


@pytest.mark.parametrize("value", [1, 0, "yes", None], ids=repr)
def test_emulator_share_fir_is_a_bool(value):
    raises(InputError, lambda: Emulator(SMALL, share_fir=value), f"share_fir: {value!r} must be True or False")
    emu = Emulator(SMALL)
    raises(InputError, lambda: setattr(emu, "share_fir", value), f"share_fir: {value!r} must be True or False")
    assert emu.share_fir is True and emu.fast_paths["share_fir"] is True


def test_reference_observer():
    raises(InputError, lambda: ReferenceEmulator(SMALL, observer=3), "observer: int has no requant() and position()")


def _stripped(tmp_path, ci: str, key: str):
    from ifproc.formats.reader import GoldenFile

    path = str(tmp_path / "stripped.mcap")
    without_metadata_key(ci, path, "ifproc-golden", key)
    return GoldenFile(path)


@pytest.mark.parametrize("call, fragment", FILES)
def test_golden_file(call, fragment, tmp_path, ci_mcap):
    raises(IfprocError, lambda: call(tmp_path, ci_mcap), fragment)
    assert not (tmp_path / "o").exists()  # nothing made for a refused export


@pytest.mark.parametrize("call, fragment", SCENARIO)
def test_scenario(call, fragment):
    from host.scenario import ScenarioError

    raises(ScenarioError, call, fragment)


@pytest.mark.parametrize("call, fragment", SWEEP)
def test_sweep(call, fragment, tmp_path):
    from host.sweep import SweepError

    raises(SweepError, lambda: call(tmp_path), fragment)
    assert not (tmp_path / "o").exists()  # refused before any work


@pytest.mark.parametrize("call, fragment", OUT_DIRS)
def test_output_dir(call, fragment, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an empty name would be the current directory
    raises(IfprocError, lambda: call(tmp_path), fragment)
    assert sorted(p.name for p in tmp_path.iterdir()) in ([], ["a_file"])


def without_metadata_key(src: str, dst: str, record: str, key: str) -> None:
    """Copy an MCAP file, leaving `key` out of its metadata record `record`."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as g:
        r, w = make_reader(f), Writer(g)
        w.start(profile=r.get_header().profile, library=r.get_header().library)
        summary = r.get_summary()
        schemas = {i: w.register_schema(s.name, s.encoding, s.data) for i, s in summary.schemas.items()}
        channels = {
            i: w.register_channel(c.topic, c.message_encoding, schemas.get(c.schema_id, 0), c.metadata)
            for i, c in summary.channels.items()
        }
        for m in r.iter_metadata():
            w.add_metadata(m.name, {k: v for k, v in m.metadata.items() if (m.name, k) != (record, key)})
        for a in r.iter_attachments():
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for _, c, msg in r.iter_messages(log_time_order=False):
            w.add_message(channels[c.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()


def test_info_without_the_software_key(ci_mcap, tmp_path, capsys):
    """A golden file whose metadata lacks 'software' still reads; ifproc info says it is not recorded."""
    from ifproc.cli import main

    path = str(tmp_path / "g.mcap")
    without_metadata_key(ci_mcap, path, "ifproc-golden", "software")
    assert main(["info", path]) == 0
    assert "written by (software not recorded)" in capsys.readouterr().out


@pytest.mark.parametrize("cls", [Emulator, ReferenceEmulator], ids=["warp", "reference"])
def test_numpy_integers_in_nested_lists_give_the_same_bits(cls):
    x = np.random.default_rng(5).integers(-128, 128, size=(NS, 300, 2))
    as_python, as_numpy = x.tolist(), [[[np.int16(i), np.int64(q)] for i, q in row] for row in x]
    a, b = cls(SMALL).process(as_python), cls(SMALL).process(as_numpy)
    rows = (lambda v: v.numpy().tolist()) if hasattr(a.beams, "numpy") else list
    assert a.n_samples > 0 and rows(a.beams) == rows(b.beams)


def test_numpy_integers_in_a_format_become_ints():
    fmt = Format(True, np.int64(18), np.uint8(16))
    assert fmt == Format(True, 18, 16) and type(fmt.bits) is int and type(fmt.frac) is int
    Config(fir=FirConfig(out=Requant(fmt)))  # validates


def test_numpy_integers_in_the_configuration_become_ints():
    topo = Topology(n_antennas=np.int64(2), n_tunings=np.int32(1), beams_per_tuning=1, subsets=((np.int64(0),),))
    cfg = Config(topology=topo, rates=Rates(coeff_period_samples=np.uint16(100)))
    plain = Config(topology=Topology(**ONE_BEAM, subsets=((0,),)), rates=Rates(coeff_period_samples=100))
    assert cfg == plain and cfg.to_toml() == plain.to_toml()
    assert type(cfg.topology.n_antennas) is int and type(cfg.topology.subsets[0][0]) is int


def test_numpy_integers_in_a_scenario_become_ints():
    import json

    from host.scenario import replace

    sc = replace(_scenario(), seed=np.int64(7), tunings=np.int8(1))
    assert sc.seed == 7 and type(sc.seed) is int and json.dumps(sc.to_dict())


def test_numpy_integers_in_sweep_values_become_ints():
    from host.sweep.params import parse_values

    vals = parse_values("coeff.reg_bits", [np.int64(8), np.int32(10)])
    assert vals == [8, 10] and all(type(v) is int for v in vals)


def test_a_scenario_file_given_as_a_path_object():
    from pathlib import Path

    from host.scenario import builtin_names, load_scenario

    path = Path(__file__).resolve().parents[1] / "host" / "scenarios" / "ci.toml"
    assert "ci" in builtin_names() and load_scenario(path).to_dict() == load_scenario(str(path)).to_dict()
    assert load_scenario(None).name == load_scenario("default").name  # None, not '', is the default


def test_numpy_integers_in_from_dict_become_ints():
    from host.scenario import from_dict

    sc = from_dict({"kind": "tone", "seed": np.int64(3), "tunings": np.int8(1)})
    cfg = Config.from_dict({"fir": {"n_phases": np.int64(16)}, "coeff": {"reg_bits": np.uint8(12)}})
    assert (sc.seed, type(sc.seed)) == (3, int) and (cfg.fir.n_phases, type(cfg.coeff.reg_bits)) == (16, int)


@pytest.mark.parametrize("cls", [Emulator, ReferenceEmulator], ids=["warp", "reference"])
@pytest.mark.parametrize("dtype", [np.int8, np.int16, np.int64])
def test_a_memoryview_of_samples_gives_the_same_bits(cls, dtype):
    x = np.random.default_rng(7).integers(-128, 128, size=(NS, 300, 2)).astype(dtype)
    a, b = cls(SMALL).process(x), cls(SMALL).process(memoryview(x))
    rows = (lambda v: v.numpy().tolist()) if hasattr(a.beams, "numpy") else list
    assert a.n_samples > 0 and rows(a.beams) == rows(b.beams)


@pytest.mark.parametrize("cls", [Emulator, ReferenceEmulator], ids=["warp", "reference"])
@pytest.mark.parametrize("dtype", ["<u2", ">i2", "<f4"])
def test_a_memoryview_of_another_type_is_refused(cls, dtype):
    view = memoryview(np.zeros((NS, 5, 2), dtype))
    raises(InputError, lambda: cls(SMALL).process(view), f"samples: memoryview format {view.format!r} is not a")
