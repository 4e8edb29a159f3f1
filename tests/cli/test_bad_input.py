"""Every subcommand refuses bad input with one line naming the flag, file or field and the value.

One table per subcommand, one test id per case (``pytest --co -q tests/cli/test_bad_input.py``
lists them).  Each case runs in-process through ifproc.cli.main (``testbench``: the cocotb kit's
``python -m ifproc.testbench``, ifproc.testbench.__main__.main) and must exit 2 (docs/errors.md)
with exactly one line on standard error, ``ifproc COMMAND: error: ...``, holding the case's
fragment (the name and the value), no traceback, and nothing new under the test's directory.
Scenario files get their own table: every float field of both kinds with NaN, infinity and a huge
value.  The flags of export, verify and sweep have further tables beside their tests; the library
API has tests/test_bad_input_api.py.

In argv, fragment and file texts, ``{tmp}`` is the test's directory, which holds ``a_dir/``,
``a_file`` and the case's files; ``{ci}`` is fixtures/golden/ci.mcap.  A file given as a function
is an edit: it gets the file's text (of the testbench copied to ``{tmp}/tb``) and returns the new one
(bytes: written as they are); one given as a Path is a copy of that file.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

import pytest

from ifproc.cli import main
from ifproc.errors import EXIT_BAD_INPUT
from ifproc.testbench.__main__ import main as kit_main

LEO = "[scenario]\nkind = 'leo'\n"
TONE = "[scenario]\nkind = 'tone'\n"
ADC17 = "[adc]\nbits = 17\nfrac = 16\n"  # wider than the LEO simulator's int16 codes
BEAM_HEX = ["verify", "{ci}", "{tmp}/r.hex", "--stage", "beam", "--beam", "X/0/0"]
REG = ["sweep", "--param", "coeff.reg_bits=18", "--out", "{tmp}/o"]


def case(id: str, argv: list[str], fragment: str, files: dict | None = None):
    """One refused command line; `files` maps names under {tmp} to their text (str, bytes or an edit)."""
    return pytest.param(argv, fragment, files or {}, id=id)


def scen(id: str, body: str, fragment: str, head: str = TONE):
    """A scenario file (a [scenario] table of kind tone unless `head` says otherwise) given to run."""
    return case(id, ["run", "--scenario", "{tmp}/s.toml"], fragment, {"s.toml": head + body})


def cfg(id: str, body: str, fragment: str, command: str = "config"):
    """A configuration file given to `command`'s --config."""
    return case(id, [command, "--config", "{tmp}/c.toml"], fragment, {"c.toml": body})


def manifest(edit):
    """An edit of the exported manifest.json: `edit(m)` changes the manifest `m` in place."""

    def apply(text: str) -> str:
        m = json.loads(text)
        edit(m)
        return json.dumps(m)

    return apply


RUN = [
    *(
        case(f"ms-{ms}-{sc}", ["run", "--scenario", sc, f"--ms={ms}"], f"--ms: {float(ms)!r}")
        for sc in ("ci", "default")
        for ms in ("nan", "inf", "-inf", "0", "-1")
    ),
    case("ms-huge-ci", ["run", "--scenario", "ci", "--ms=1e9"], "--ms: 1000000000.0 must be"),
    case("ms-huge-default", ["run", "--ms=1e9"], "--ms: 1000000000.0 must be"),
    case("ms-beyond-memory", ["run", "--ms=900"], "would hold 26.0 GiB of samples in memory"),
    case("ms-no-samples", ["run", "--scenario", "ci", "--ms", "1e-9"], "duration_ms = 1e-09 gives no input samples"),
    case("seed-negative", ["run", "--seed", "-1"], "seed: -1 must be"),
    case("seed-huge", ["run", "--seed", str(2**40)], f"seed: {2**40} must be"),
    case("scenario-unknown", ["run", "--scenario", "nope"], "nope: neither a built-in scenario"),
    case("scenario-a-dir", ["run", "--scenario", "{tmp}/a_dir"], "a_dir: neither a built-in scenario"),
    case("scenario-missing-toml", ["run", "--scenario", "{tmp}/none.toml"], "none.toml: no such file"),
    case("scenario-empty", ["run", "--scenario", ""], "--scenario '': empty"),
    case("scenario-positional-empty", ["run", " "], "SCENARIO ' ': empty"),
    case("scenario-twice", ["run", "ci", "--scenario", "rtl"], "given twice ('ci' and --scenario 'rtl')"),
    case("config-missing", ["run", "--config", "{tmp}/missing.toml"], "missing.toml: cannot read"),
    case("config-a-dir", ["run", "--config", "{tmp}/a_dir"], "a_dir: cannot read"),
    cfg(
        "config-designed-fir",
        "[fir]\ntap_bits = 4\ntap_frac = 15\n",
        "fir.tap_frac: 15 must be an integer in [0, 11] (for the designed table",
        "run",
    ),
    cfg("config-topology", "[topology]\nn_antennas = 3\n", "c.toml: [topology] is set by the scenario", "run"),
    cfg("config-adc-17-leo", ADC17, "--config {tmp}/c.toml: adc.bits 17 exceeds 16, the host simulator's int16", "run"),
    cfg(
        "config-update-period",
        "[rates]\ncoeff_period_samples = 103000000\n",
        "rates.coeff_period_samples: 103000000 must be an integer in [1, 16777216]",
        "run",
    ),
    case("json-a-dir", ["run", "--json", "{tmp}/a_dir"], "--json {tmp}/a_dir: is a directory"),
    case("json-no-parent", ["run", "--json", "{tmp}/no/x.json"], "--json {tmp}/no/x.json: the directory"),
    case("json-empty", ["run", "--json", ""], "--json '': empty"),
    case("out-a-file", ["run", "--out", "{tmp}/a_file"], "--out {tmp}/a_file: exists and is not a directory"),
    case("out-empty", ["run", "--out", ""], "--out '': empty"),
    case("device-unknown", ["run", "--scenario", "ci", "--device", "tpu:7"], "device: 'tpu:7' is not available"),
]

SCENARIO_FILES = [
    case(
        "latin-1", ["run", "--scenario", "{tmp}/s.toml"], "s.toml: not UTF-8 text", {"s.toml": b"[scenario]\n#\xe9\n"}
    ),
    scen("not-toml", "kind = [\n", "s.toml: invalid TOML"),
    scen("no-scenario-table", "", "s.toml: needs a [scenario] table", head="scenario = 3\n"),
    scen("kind-missing", "seed = 3\n", "scenario.kind is missing", head="[scenario]\n"),
    scen("kind-unknown", "kind = 'sun'\n", "scenario.kind = 'sun' must be one of leo, tone", head="[scenario]\n"),
    scen("unknown-key", "colour = 'red'\n", "unknown key scenario.colour for kind 'tone'"),
    scen("unknown-table", "[bogus]\n", "unknown table or key 'bogus'"),
    scen("rates-table", "[rates]\nfs_in_hz = 1\n", "s.toml: [rates] is set by the [scenario] table"),
    scen("topology-table", "[topology]\nn_antennas = 3\n", "s.toml: [topology] is set by the [scenario] table"),
    scen("seed-float", "seed = 1.5\n", "scenario.seed = 1.5 must be an integer"),
    scen("freq-string", "freq_hz = 'high'\n", "scenario.freq_hz = 'high' must be a number", head=LEO),
    scen("name-empty", "name = ''\n", "scenario.name: '' must be a non-empty string"),
    scen("pols-empty", "pols = []\n", "scenario.pols: [] must be distinct names from X, Y"),
    scen("pols-twice", "pols = ['X', 'X']\n", "scenario.pols: ['X', 'X'] must be distinct"),
    scen("pols-not-list", "pols = 'X'\n", "scenario.pols must be a list, got 'X'"),
    scen("coeff-period-zero", "coeff_period_samples = 0\n", "scenario.coeff_period_samples: 0 must be an integer"),
    scen("seed-negative", "seed = -3\n", "scenario.seed: -3 must be an integer in [0, 2147483647]"),
    scen("traffic-unknown", "traffic = 'x'\n", "scenario.traffic: 'x' must be one of 'rtl', 'corners'"),
    scen("tunings-zero", "tunings = 0\n", "scenario.tunings: 0 must be an integer in [1, 16]"),
    scen("start-sample-negative", "start_sample = -1\n", "scenario.start_sample: -1 must be an integer"),
    scen("beams-65", "beams_per_tuning = 65\n", "scenario.beams_per_tuning: 65 must be an integer in [1, 64]"),
    scen("antennas-empty", "antennas = []\n", "scenario.antennas: [] must be a non-empty list"),
    scen("antennas-unknown", "antennas = ['zz']\n", "scenario.antennas: ['zz'] are not ATA-42 names"),
    scen("antennas-twice", "antennas = ['1a', '1a']\n", "scenario.antennas: '1a' is listed twice"),
    scen("subsets-bools", "subsets = [[true]]\n", "scenario.subsets: ([True],) must be a list of lists"),
    scen("subsets-count", "subsets = [[0, 1]]\n", "s.toml: topology.subsets: 1 subsets given, need one per"),
    scen("subsets-range", "subsets = [[0], [1, 5]]\n", "s.toml: topology.subsets[1]: 5 must be an integer in [0, 3]"),
    scen("tone-blocks", "duration_ms = 60000.0\nblock_ms = 0.001\n", "scenario.block_ms: 0.001 cuts duration_ms"),
    scen("leo-method", "method = 'bogus'\n", "scenario.method: 'bogus' is not one of ('tikhonov'", head=LEO),
    scen(
        "leo-null-band",
        "null_bandwidth_hz = 1e8\n",
        "scenario.null_bandwidth_hz: the null band 100 MHz is wider",
        head=LEO,
    ),
    scen("leo-depth-zero", "depth_db = 0.0\n", "scenario.depth_db: 0.0 must be a positive number of dB", head=LEO),
    scen("leo-antennas", "n_antennas = 400\n", "s.toml: scenario.n_antennas: 400 must be in [1, 42]", head=LEO),
    scen("leo-array", "array = 'vla'\n", "scenario.array: 'vla' must be 'ata42' or 'ata350'", head=LEO),
    scen("leo-window-us", "window_ms = 4.0005\n", "scenario.window_ms: 4.0005 must be a positive whole", head=LEO),
    scen("leo-spacing-bin", "tone_spacing_hz = 250100.0\n", "scenario.tone_spacing_hz: 250100.0 must be", head=LEO),
    scen("leo-window-bins", "window_ms = 0.2\n", "scenario.window_ms: 0.2 gives tone spacings of 50", head=LEO),
    scen("fir-phases", "[fir]\nn_phases = 0\n", "s.toml: fir.n_phases: 0 must be an integer in [1, 4096]"),
    scen("fir-passband-nan", "[fir]\npassband_fraction = nan\n", "s.toml: fir.passband_fraction: nan must be"),
    scen("fir-taps-rows", "[fir]\ntaps = [[1]]\n", "s.toml: fir.taps: need fir.n_phases = 32 rows, got 1"),
    scen("beam-quantization", "[beam]\nquantization = 'X'\n", "s.toml: beam.quantization: 'X' is not a"),
    scen("adc-bits-nan", "[adc]\nbits = nan\n", "s.toml: adc.bits: nan must be an integer in [2, 32]"),
    scen("leo-adc-17", ADC17, "s.toml: adc.bits 17 exceeds 16, the host simulator's int16 ADC codes", head=LEO),
]


def _float_fields(kind: str) -> list[str]:
    import host.scenario

    cls = host.scenario.KINDS[kind]
    return [f.name for f in dataclasses.fields(cls) if isinstance(f.default, float)]


# Every float field of both kinds: NaN, infinity and a huge value, each refused naming the field.
SCENARIO_FLOATS = [
    scen(
        f"{kind}-{name}-{value}",
        f"{name} = {value}\n",
        f"scenario.{name}: {float(value)!r} must be a finite number",
        head,
    )
    for kind, head in (("leo", LEO), ("tone", TONE))
    for name in _float_fields(kind)
    for value in ("nan", "inf", "1e300")
]

GOLDEN = [
    *(
        case(f"ms-{ms}", ["golden", "--out", "{tmp}/g.mcap", f"--ms={ms}"], f"--ms: {float(ms)!r}")
        for ms in ("nan", "inf", "-inf", "0", "-1", "1e9")
    ),
    case("seed-negative", ["golden", "--out", "{tmp}/g.mcap", "--seed", "-5"], "--seed -5: seed: -5 must be"),
    case("seed-2-31", ["golden", "--out", "{tmp}/g.mcap", "--seed", str(2**31)], f"seed: {2**31} must be"),
    case("out-a-dir", ["golden", "--out", "{tmp}/a_dir"], "golden file {tmp}/a_dir: is a directory"),
    case("out-no-parent", ["golden", "--out", "{tmp}/no/x.mcap"], "the directory {tmp}/no does not exist"),
    case("out-empty", ["golden", "--out", ""], "--out '': empty"),
    case("taps-unknown", ["golden", "--out", "{tmp}/g.mcap", "--taps", "bogus"], "taps: 'bogus' is not a tap stage"),
    case("taps-beam", ["golden", "--out", "{tmp}/g.mcap", "--taps", "fir,beam"], "taps: 'beam' is not a tap stage"),
    case("taps-empty", ["golden", "--out", "{tmp}/g.mcap", "--taps", ""], "taps: '' is not a tap stage"),
    case(
        "taps-twice", ["golden", "--out", "{tmp}/g.mcap", "--taps", "fir,fir"], "--taps fir,fir: 'fir' is listed twice"
    ),
    case("device-unknown", ["golden", "--out", "{tmp}/g.mcap", "--device", "cuda:9"], "device: 'cuda:9' is not"),
    case("scenario-unknown", ["golden", "--out", "{tmp}/g.mcap", "--scenario", "nope"], "nope: neither a built-in"),
    case(
        "scenario-kind-missing",
        ["golden", "--out", "{tmp}/g.mcap", "--scenario", "{tmp}/s.toml"],
        "s.toml: scenario.kind is missing",
        {"s.toml": "[scenario]\nseed = 3\n"},
    ),
    case(
        "config-latin-1",
        ["golden", "--out", "{tmp}/g.mcap", "--config", "{tmp}/c.toml"],
        "c.toml: not UTF-8 text",
        {"c.toml": b"[fir]\n#\xe9\n"},
    ),
    case(
        "config-topology",
        ["golden", "--out", "{tmp}/g.mcap", "--config", "{tmp}/c.toml"],
        "c.toml: [topology] is set by the scenario",
        {"c.toml": "[topology]\nn_tunings = 2\n"},
    ),
    case(
        "config-adc-17-leo",
        ["golden", "--out", "{tmp}/g.mcap", "--scenario", "default", "--config", "{tmp}/c.toml"],
        "--config {tmp}/c.toml: adc.bits 17 exceeds 16, the host simulator's int16 ADC codes",
        {"c.toml": ADC17},
    ),
    case(
        "config-rates",
        ["golden", "--out", "{tmp}/g.mcap", "--config", "{tmp}/c.toml"],
        "c.toml: rates.fs_out_hz: 103000000 must be an integer in [1, 1]",
        {"c.toml": "[rates]\nfs_in_hz = 1\n"},
    ),
]

CONFIG = [
    cfg(
        "designed-fir",
        "[fir]\ntap_bits = 4\ntap_frac = 15\n",
        "c.toml: fir.tap_frac: 15 must be an integer in [0, 11] (for the designed",
    ),
    case("latin-1", ["config", "--config", "{tmp}/c.toml"], "c.toml: not UTF-8 text", {"c.toml": b"[a]\nb='\xe9'\n"}),
    case("a-dir", ["config", "--config", "{tmp}/a_dir"], "a_dir: cannot read"),
    case("empty", ["config", "--config", ""], "--config '': empty"),
    cfg("not-toml", "[fir\n", "c.toml: not valid TOML"),
    cfg("unknown-key", "[fir]\nn_phase = 3\n", "c.toml: unknown key 'fir.n_phase'"),
    cfg("unknown-section", "[firr]\n", "c.toml: unknown key 'firr'"),
    cfg("passband-nan", "[fir]\npassband_fraction = nan\n", "c.toml: fir.passband_fraction: nan must be a finite"),
    cfg("passband-inf", "[fir]\npassband_fraction = inf\n", "c.toml: fir.passband_fraction: inf must be a finite"),
    cfg("passband-one", "[fir]\npassband_fraction = 1.0\n", "c.toml: fir.passband_fraction: 1.0 must be a finite"),
    cfg("passband-string", "[fir]\npassband_fraction = '0.9'\n", "fir.passband_fraction: '0.9' must be a finite"),
    cfg("signed-int", "[adc]\nsigned = 1\n", "c.toml: adc.signed: 1 is not a boolean"),
    cfg("bits-float", "[adc]\nbits = 1.5\n", "c.toml: adc.bits: 1.5 must be an integer in [2, 32]"),
    cfg("bits-bool", "[fir.out]\nbits = true\n", "c.toml: fir.out.format.bits: True must be an integer"),
    cfg("pols-string", "[topology]\npols = 'X'\n", "c.toml: topology.pols: 'X' must be one or two distinct names"),
    cfg(
        "pols-slash",
        "[topology]\npols = ['X/1']\n",
        "c.toml: topology.pols: ('X/1',) must be one or two distinct names of",
    ),
    cfg("pols-ints", "[topology]\npols = [1, 2]\n", "c.toml: topology.pols: (1, 2) must be one or two"),
    cfg("subsets-count", "[topology]\nsubsets = [[0]]\n", "c.toml: topology.subsets: 1 subsets given, need one per"),
    cfg("subsets-int", "[topology]\nsubsets = 3\n", "c.toml: topology.subsets must be a list of lists, got 3"),
    cfg("taps-rows", "[fir]\ntaps = [[1, 2]]\n", "c.toml: fir.taps: need fir.n_phases = 32 rows, got 1"),
    cfg("requant-int", "[fir]\nout = 3\n", "c.toml: fir.out must be a table, got 3"),
    cfg("quantization-int", "[fir.out]\nquantization = 3\n", "c.toml: fir.out.quantization: 3 is not a quantization"),
    cfg("overflow-unknown", "[fir.out]\noverflow = 'x'\n", "c.toml: fir.out.overflow: 'x' is not a"),
    cfg("section-int", "rates = 3\n", "c.toml: [rates] must be a table, got 3"),
    cfg("rate-float", "[rates]\nfs_in_hz = 1e9\n", "c.toml: rates.fs_in_hz: 1000000000.0 must be an integer"),
    cfg("rate-huge", f"[rates]\nfs_in_hz = {2**70}\n", f"c.toml: rates.fs_in_hz: {2**70} must be an integer"),
    cfg("rate-ratio", "[rates]\nfs_in_hz = 1021\nfs_out_hz = 1\n", "c.toml: rates: fs_in_hz/fs_out_hz = 1021/1"),
    cfg("int-bits-negative", "[delay]\nint_bits = -1\n", "c.toml: delay.int_bits: -1 must be an integer in [1, 16]"),
    cfg("beam-unsigned", "[beam]\nsigned = false\n", "c.toml: product/beam: formats must be signed"),
    cfg("reg-bits-100", "[coeff]\nreg_bits = 100\n", "c.toml: coeff.reg_bits: 100 must be an integer in [2, 32]"),
    cfg("beam-bits-99", "[beam]\nbits = 99\n", "c.toml: beam.format.bits: 99 must be an integer in [2, 32]"),
    cfg("int64-widths", "[coeff]\nreg_bits = 32\nslope_shift = 40\n", "c.toml: coeff.reg_bits, coeff.slope_bits"),
]

FIR = [
    case("csv-a-dir", ["fir", "--csv", "{tmp}/a_dir"], "--csv {tmp}/a_dir: is a directory"),
    case("csv-no-parent", ["fir", "--csv", "{tmp}/no/x.csv"], "--csv {tmp}/no/x.csv: the directory {tmp}/no"),
    case("csv-empty", ["fir", "--csv", " "], "--csv ' ': empty"),
    case("config-not-toml", ["fir", "--config", "{tmp}/a_file"], "a_file: not valid TOML"),
    cfg("config-phases", "[fir]\nn_phases = 0\n", "c.toml: fir.n_phases: 0 must be an integer in [1, 4096]", "fir"),
    cfg("config-passband", "[fir]\npassband_fraction = -0.5\n", "c.toml: fir.passband_fraction: -0.5", "fir"),
]

PAPER = [
    case("out-a-file", ["paper", "--out", "{tmp}/a_file", "--quick"], "--out {tmp}/a_file: exists and is not"),
    case("out-under-a-file", ["paper", "--out", "{tmp}/a_file/sub", "--quick"], "{tmp}/a_file/sub"),
    case("out-empty", ["paper", "--out", "", "--quick"], "--out '': empty"),
]

EXPORT = [
    case(
        "path-empty",
        ["export", "{ci}", "--format", "hex", "--stage", "beam", "--path", "", "--out", "{tmp}/e"],
        "--path '': empty",
    ),
    case(
        "beam-blank",
        ["export", "{ci}", "--format", "hex", "--stage", "fir", "--beam", " ", "--out", "{tmp}/e"],
        "--beam ' ': empty",
    ),
    case(
        "beam-unknown-pol",
        ["export", "{ci}", "--format", "hex", "--stage", "beam", "--beam", "Q/0/0", "--out", "{tmp}/e"],
        "holds no channel 'Q/0/0' (--beam POL/T/B; held: X/0/0",
    ),
    case(
        "beam-unknown-tuning",
        ["export", "{ci}", "--format", "hex", "--stage", "beam", "--beam", "X/9/0", "--out", "{tmp}/e"],
        "holds no channel 'X/9/0'",
    ),
    case(
        "path-garbage",
        ["export", "{ci}", "--format", "sigmf", "--stage", "coeff", "--path", "x", "--out", "{tmp}/e"],
        "stage coeff holds no channel 'x' (--path A/POL/T/B; held: 0/X/0/0",
    ),
    case(
        "path-on-beam",
        ["export", "{ci}", "--format", "hex", "--stage", "beam", "--path", "0/X/0/0", "--out", "{tmp}/e"],
        "--path 0/X/0/0: stage beam is per beam",
    ),
    case(
        "path-and-beam",
        [
            "export",
            "{ci}",
            "--format",
            "hex",
            "--stage",
            "beam",
            "--path",
            "0/X/0/0",
            "--beam",
            "X/0/0",
            "--out",
            "{tmp}/e",
        ],
        "--path and --beam: give one",
    ),
    case(
        "coe-stage",
        ["export", "{ci}", "--format", "coe", "--stage", "beam", "--out", "{tmp}/e"],
        "--stage: --format coe exports the FIR table",
    ),
    case(
        "testbench-stage",
        ["export", "{ci}", "--format", "testbench", "--stage", "beam", "--out", "{tmp}/e"],
        "--stage: --format testbench exports every",
    ),
    case("stage-missing", ["export", "{ci}", "--format", "csv", "--out", "{tmp}/e"], "stage: needed for format csv"),
    case(
        "force-hex",
        ["export", "{ci}", "--format", "hex", "--force", "--out", "{tmp}/e"],
        "--force: only for --format testbench",
    ),
    case(
        "golden-missing", ["export", "{tmp}/nope.mcap", "--format", "hex", "--out", "{tmp}/e"], "nope.mcap: cannot read"
    ),
    case(
        "golden-not-mcap", ["export", "{tmp}/a_file", "--format", "hex", "--out", "{tmp}/e"], "a_file: not an MCAP file"
    ),
    case(
        "out-a-file",
        ["export", "{ci}", "--format", "testbench", "--out", "{tmp}/a_file"],
        "--out {tmp}/a_file: exists and is not a directory",
    ),
    case("out-empty", ["export", "{ci}", "--format", "hex", "--stage", "beam", "--out", ""], "--out '': empty"),
    case(
        "testbench-no-parent",
        ["export", "{ci}", "--format", "testbench", "--out", "{tmp}/no/tb"],
        "--out {tmp}/no/tb: the directory {tmp}/no does not exist",
    ),
    # --force replaces a testbench export, and nothing else: a person's files are never removed.
    case(
        "testbench-force-not-an-export",
        ["export", "{ci}", "--format", "testbench", "--out", "{tmp}/a_dir", "--force"],
        "--out {tmp}/a_dir: not a testbench export (no manifest.json of ifproc-testbench); it holds 1 entry: "
        "notes.txt; --force replaces only an export",
        {"a_dir/notes.txt": "mine"},
    ),
    case(
        "testbench-force-other-manifest",
        ["export", "{ci}", "--format", "testbench", "--out", "{tmp}/tb", "--force"],
        "--out {tmp}/tb: not a testbench export (no manifest.json of ifproc-testbench); it holds 6 entries: "
        "config, manifest.json, regs, ...",
        {"tb/manifest.json": manifest(lambda m: m.update(format="my-notes"))},
    ),
    case(
        "testbench-force-unlisted-files",
        ["export", "{ci}", "--format", "testbench", "--out", "{tmp}/tb", "--force"],
        "--out {tmp}/tb: holds what its manifest.json does not list, 2 entries: notes.txt, samples/beam/mine.hex; "
        "--force replaces only an export's own files",
        {"tb/notes.txt": "mine", "tb/samples/beam/mine.hex": "0\n"},
    ),
    case(
        "testbench-force-holds-the-input",
        ["export", "{tmp}/tb/g.mcap", "--format", "testbench", "--out", "{tmp}/tb", "--force"],
        "--out {tmp}/tb: holds the golden file {tmp}/tb/g.mcap, the input; give another directory",
        {"tb/g.mcap": Path("{ci}")},
    ),
]

VERIFY = [
    case(
        "max-report-negative",
        ["verify", "{ci}", "{ci}", "--stage", "beam", "--max-report", "-1"],
        "--max-report: -1 is outside",
    ),
    case(
        "max-report-float",
        ["verify", "{ci}", "{ci}", "--max-report", "1e3"],
        "--max-report: '1e3' is not a whole number",
    ),
    case(
        "max-report-nan", ["verify", "{ci}", "{ci}", "--max-report", "nan"], "--max-report: 'nan' is not a whole number"
    ),
    case(
        "skip-words-inf", ["verify", "{ci}", "{ci}", "--skip-words", "inf"], "--skip-words: 'inf' is not a whole number"
    ),
    case(
        "first-sample-beyond",
        ["verify", "{ci}", "{ci}", "--stage", "beam", "--first-sample", "99999"],
        "skip_words/first_sample/find_latency apply to hex results only",
    ),
    case(
        "result-missing", ["verify", "{ci}", "{tmp}/none.hex", "--stage", "beam"], "RESULT {tmp}/none.hex: no such file"
    ),
    case("golden-missing", ["verify", "{tmp}/none.mcap", "{ci}"], "GOLDEN {tmp}/none.mcap: no such file"),
    case("golden-not-mcap", ["verify", "{tmp}/a_file", "{ci}"], "a_file: not an MCAP file"),
    case("junit-empty", ["verify", "{ci}", "{ci}", "--junit", ""], "--junit '': empty"),
    case(
        "junit-under-a-file", ["verify", "{ci}", "{ci}", "--junit", "{tmp}/a_file/j.xml"], "--junit {tmp}/a_file/j.xml"
    ),
    case(
        "beam-four-fields",
        ["verify", "{ci}", "{ci}", "--stage", "beam", "--beam", "X/0/0/0"],
        "stage beam holds no channel 'X/0/0/0' (--beam POL/T/B; held: X/0/0, X/0/1",
    ),
    case(
        "path-unknown-antenna",
        ["verify", "{ci}", "{ci}", "--stage", "fir", "--path", "9/X/0/0"],
        "holds no channel '9/X/0/0' (--path A/POL/T/B; held: 0/X/0/0",
    ),
    case(
        "path-garbage", ["verify", "{ci}", "{ci}", "--stage", "fir", "--path", "a/b/c/d"], "holds no channel 'a/b/c/d'"
    ),
    case(
        "path-on-beam",
        ["verify", "{ci}", "{ci}", "--stage", "beam", "--path", "0/X/0/0"],
        "--path 0/X/0/0: stage beam is per beam",
    ),
    case("hex-non-hex", BEAM_HEX, "r.hex:1: 'zz' has a non-hex character 'z'", {"r.hex": "zz\n"}),
    case("hex-not-utf8", BEAM_HEX, "r.hex:2: not UTF-8 text (byte 0xe9)", {"r.hex": b"0\n// caf\xe9\n0\n"}),
    case(
        "hex-x-bits", BEAM_HEX, "r.hex:2: '0000x000' has a non-hex character 'x' (an X or Z", {"r.hex": "0\n0000x000\n"}
    ),
    case("hex-wider", BEAM_HEX, "r.hex:1: word '100000000' is wider than 32 bits", {"r.hex": "100000000\n"}),
    case("hex-address", BEAM_HEX, "r.hex:1: address record '@10'", {"r.hex": "@10\n"}),
    case("hex-two-words", BEAM_HEX, "r.hex:1: 2 words on one line", {"r.hex": "0 0\n"}),
    case("hex-empty", BEAM_HEX, "r.hex: wrong word count: no words after the 0 skipped", {"r.hex": "// nothing\n"}),
    case("hex-short", BEAM_HEX, "r.hex: wrong word count: 1 words (ends at line 1)", {"r.hex": "0\n"}),
    case(
        "hex-long",
        BEAM_HEX,
        "r.hex: wrong word count: more than 8237 words (word 8238 at line 8238)",
        {"r.hex": "0\n" * 8238},
    ),
    pytest.param(
        BEAM_HEX,
        "r.hex:1: word '000000000000' is wider than 32 bits",
        {"r.hex": "000000000000\n"},
        id="hex-zero-padded-wider",
    ),
    case("hex-no-stage", ["verify", "{ci}", "{tmp}/r.hex"], "--stage: needed for a hex result", {"r.hex": "0\n"}),
    case(
        "hex-several-channels",
        ["verify", "{ci}", "{tmp}/r.hex", "--stage", "beam"],
        "a hex file holds one channel; stage beam",
        {"r.hex": "0\n"},
    ),
    case(
        "latency-and-skip",
        ["verify", "{ci}", "{ci}", "--find-latency", "3", "--skip-words", "2"],
        "--find-latency and --skip-words: give one",
    ),
]

TB = ["verify", "{tmp}/tb", "{tmp}/tb"]  # a testbench directory as the golden side


def _first_beam(m: dict) -> dict:
    return next(e for e in m["files"] if e["kind"] == "samples" and e["stage"] == "beam")


VERIFY_TESTBENCH = [
    case("manifest-not-json", TB, "tb/manifest.json: not JSON", {"tb/manifest.json": "{"}),
    case(
        "manifest-version",
        TB,
        "tb/manifest.json: format 'ifproc-testbench' version 2; ifproc reads ifproc-testbench version 1",
        {"tb/manifest.json": manifest(lambda m: m.update(version=2))},
    ),
    case(
        "manifest-no-files",
        TB,
        "tb/manifest.json: no 'files' list",
        {"tb/manifest.json": manifest(lambda m: m.pop("files"))},
    ),
    case(
        "manifest-files-string",
        TB,
        "tb/manifest.json: no 'files' list",
        {"tb/manifest.json": manifest(lambda m: m.update(files="x"))},
    ),
    case(
        "manifest-no-samples",
        TB,
        "its 'files' list holds no sample channel",
        {"tb/manifest.json": manifest(lambda m: m.update(files=[e for e in m["files"] if e["kind"] != "samples"]))},
    ),
    case(
        "manifest-path-int",
        TB,
        "tb/manifest.json: files[0]: not an entry with a 'path' and a 'kind'",
        {"tb/manifest.json": manifest(lambda m: m["files"][0].update(path=3))},
    ),
    case(
        "manifest-topic",
        TB,
        "samples/beam/beam_X_t0_b0.hex: unknown channel '/beam/Q' (channel 0 of stage beam is /beam/X/t0/b0)",
        {"tb/manifest.json": manifest(lambda m: _first_beam(m)["channel"].update(topic="/beam/Q"))},
    ),
    case(
        "golden-hex-bad",
        TB,
        "tb/samples/beam/beam_X_t0_b0.hex:1: 'zz' has a non-hex character",
        {"tb/samples/beam/beam_X_t0_b0.hex": "zz\n"},
    ),
    case(
        "golden-hex-short",
        TB,
        "tb/samples/beam/beam_X_t0_b0.hex: 1 words; the manifest says 8237",
        {"tb/samples/beam/beam_X_t0_b0.hex": "0\n"},
    ),
    case(
        "golden-hex-not-utf8",
        TB,
        "tb/samples/beam/beam_X_t0_b0.hex:1: not UTF-8 text (byte 0xff)",
        {"tb/samples/beam/beam_X_t0_b0.hex": b"\xff\n"},
    ),
    case(
        "manifest-not-utf8",
        TB,
        "tb/manifest.json:2: not UTF-8 text (byte 0xe9)",
        {"tb/manifest.json": lambda text: text.encode().replace(b'"', b'"\xe9', 1)},  # its first key, line 2
    ),
    case(
        "saturation-not-utf8",
        TB,
        "tb/saturation.json:1: not UTF-8 text (byte 0xe9)",
        {"tb/saturation.json": b'{"what": "\xe9"}'},
    ),
    case("no-manifest", ["verify", "{tmp}/a_dir", "{tmp}/a_dir"], "a_dir: no readable manifest.json"),
    case("result-a-file", ["verify", "{tmp}/tb", "{ci}"], "a file where a directory is expected"),
]

INFO = [
    case("empty-name", ["info", ""], "FILE '': empty; give a path"),
    case(
        "a-dir",
        ["info", "{tmp}/a_dir"],
        "a_dir/suite.json: cannot read (No such file or directory); `ifproc golden --suite DIR` writes it",
    ),
    case("not-mcap", ["info", "{tmp}/a_file"], "a_file: not an MCAP file"),
    case("empty-file", ["info", "{tmp}/e.mcap"], "e.mcap: not an MCAP file (no MCAP magic", {"e.mcap": ""}),
    case("missing", ["info", "{tmp}/missing.mcap"], "missing.mcap: cannot read"),
]

SWEEP = [
    case("scenario-tone", ["sweep", "--scenario", "rtl", "--param", "coeff.reg_bits=10"], "needs a 'leo' scenario"),
    case("param-unknown-field", ["sweep", "--param", "coeff.nope=3"], "--param coeff.nope: unknown parameter"),
    case("workers-negative", [*REG, "--workers", "-1"], "--workers -1: must be a whole number >= 1"),
    case("require-nan", [*REG, "--require", "phase_deg=nan"], "--require phase_deg=nan: not a finite number"),
    case("require-inf", [*REG, "--require", "phase_deg=inf"], "--require phase_deg=inf: not a finite number"),
    case("require-no-limit", [*REG, "--require", "phase_deg"], "--require phase_deg: expected NAME=LIMIT"),
    case("require-phase-negative", [*REG, "--require", "phase_deg=-1"], "--require phase_deg=-1: must be >= 0"),
    case("require-amp-negative", [*REG, "--require", "amp_pct=-0.5"], "--require amp_pct=-0.5: must be >= 0"),
    case("require-sat-half", [*REG, "--require", "saturations=0.5"], "--require saturations=0.5: must be a whole"),
    case("require-sat-negative", [*REG, "--require", "register_saturations=-1"], "register_saturations=-1: must"),
    case(
        "scheduler-malformed",
        [*REG, "--scheduler", "not a url"],
        "--scheduler 'not a url': expected [PROTOCOL://]HOST:PORT",
    ),
    case(
        "scheduler-port-range",
        [*REG, "--scheduler", "tcp://127.0.0.1:99999"],
        "--scheduler 'tcp://127.0.0.1:99999': expected",
    ),
    case("scheduler-protocol", [*REG, "--scheduler", "http://h:8786"], "--scheduler 'http://h:8786': expected"),
    case("scheduler-empty", [*REG, "--scheduler", ""], "--scheduler '': expected"),
    case("scheduler-closed-port", [*REG, "--scheduler", "127.0.0.1:1"], "--scheduler 127.0.0.1:1: cannot connect"),
    *(
        case(f"ms-{ms}", [*REG, "--ms", ms], f"--ms: {float(ms)!r} must be a finite number")
        for ms in ("nan", "inf", "-1", "1e300")
    ),
    case("seeds-negative", [*REG, "--seeds", "-1"], "--seeds -1: must be a whole number in [1, 16]"),
    case("seeds-huge", [*REG, "--seeds", "100000"], "--seeds 100000: must be a whole number in [1, 16]"),
    case("antennas-zero", [*REG, "--antennas", "0"], "--antennas 0: N = 0 must be in [1, 42]"),
    case("antennas-negative", [*REG, "--antennas", "-3"], "--antennas -3: N = -3 must be in [1, 42]"),
    case("antennas-outer-zero", [*REG, "--antennas", "outer:0"], "--antennas outer:0: N = 0 must be in [1, 42]"),
    case("pols-twice", [*REG, "--pols", "X,X"], "--pols X,X: expected X, Y or X,Y"),
    case("pols-empty", [*REG, "--pols", ""], "--pols : expected X, Y or X,Y"),
    case("value-zero", ["sweep", "--param", "coeff.reg_bits=0"], "--param coeff.reg_bits=0: coeff.reg_bits: 0 must be"),
    case("value-negative", ["sweep", "--param", "coeff.reg_bits=-5"], "coeff.reg_bits: -5 must be an integer"),
    case("value-huge", ["sweep", "--param", "coeff.reg_bits=1000"], "coeff.reg_bits: 1000 must be an integer"),
    case("values-repeated", ["sweep", "--param", "coeff.reg_bits=8,8"], "--param coeff.reg_bits=8,8: repeated values"),
    case("values-empty", ["sweep", "--param", "coeff.reg_bits="], "--param coeff.reg_bits=: not a range"),
    case("range-step-zero", ["sweep", "--param", "coeff.reg_bits=8:18:0"], "--param coeff.reg_bits=8:18:0: a range"),
    case(
        "range-huge",
        ["sweep", "--param", "coeff.reg_bits=8:2000000000"],
        "coeff.reg_bits=8:2000000000: 1999999993 values; a sweep has at most 10000 points",
    ),
    case(
        "grid-huge",
        ["sweep", "--param", "coeff.reg_bits=3:32", "--param", "fir.n_phases=1:400"],
        "--param: 30 x 400 = 12000 points; a sweep has at most",
    ),
    case(
        "param-twice",
        ["sweep", "--param", "coeff.reg_bits=8", "--param", "coeff.reg_bits=9"],
        "--param coeff.reg_bits: given twice",
    ),
    case(
        "rate-zero",
        ["sweep", "--param", "rates.coeff_rate_hz=0"],
        "rates.coeff_rate_hz: 0 must be an integer >= 1 (dividing fs_out)",
    ),
    case("rate-negative", ["sweep", "--param", "rates.coeff_rate_hz=-1000"], "rates.coeff_rate_hz: -1000 must be an"),
    case(
        "rate-huge",
        ["sweep", "--param", "rates.coeff_rate_hz=200000000"],
        "rates.coeff_rate_hz = 200000000: must be at most fs_out = 103000000 Hz",
    ),
    case("phases-zero", ["sweep", "--param", "fir.n_phases=0"], "fir.n_phases: 0 must be an integer in [1, 4096]"),
    case("mode-unknown", ["sweep", "--param", "beam.quantization=ROUND"], "beam.quantization: 'ROUND' must be one of"),
    case("fit-unknown", ["sweep", "--param", "host.fit=spline"], "host.fit: 'spline' must be one of endpoint, lsq"),
    case(
        "passband-one",
        ["sweep", "--param", "fir.passband_fraction=0.5,1"],
        "fir.passband_fraction: 1.0 must be a finite number in (0, 1)",
    ),
    case("frac-range", ["sweep", "--param", "fir.tap_frac=8:60:4"], "fir.tap_frac: 52 must be an integer in [0, 48]"),
    case("phases-huge", ["sweep", "--param", "fir.n_phases=100000"], "fir.n_phases: 100000 must be an integer"),
    case("no-params", ["sweep", "--out", "{tmp}/o"], "no parameters to sweep: give --param NAME=VALUES"),
    case("out-empty", ["sweep", "--param", "coeff.reg_bits=18", "--out", " "], "--out ' ': empty"),
    case("toml-empty", ["sweep", "--toml", ""], "--toml '': empty"),
    *(
        case(f"toml-{id}", ["sweep", "--toml", "{tmp}/s.toml", "--out", "{tmp}/o"], fragment, {"s.toml": text})
        for id, text, fragment in (
            (
                "range-huge",
                "[sweep.params]\ncoeff.reg_bits = '8:2000000000'\n",
                "s.toml: sweep.params coeff.reg_bits=8:2000000000: 1999999993 values",
            ),
            (
                "ms-nan",
                "[sweep]\nms = nan\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "--ms: nan must be a finite number",
            ),
            (
                "ms-bool",
                "[sweep]\nms = true\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "--ms: True must be a finite number",
            ),
            (
                "seeds-string",
                "[sweep]\nseeds = 'a'\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "--seeds a: must be a whole number",
            ),
            (
                "seeds-float",
                "[sweep]\nseeds = 1.5\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "--seeds 1.5: must be a whole number",
            ),
            (
                "antennas-float",
                "[sweep]\nantennas = 3.5\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "--antennas 3.5: expected all, N or outer:N",
            ),
            (
                "pols-int",
                "[sweep]\npols = 3\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "--pols 3: expected X, Y or X,Y",
            ),
            (
                "threshold-nan",
                "[sweep.thresholds]\nphase_deg = nan\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "sweep.thresholds.phase_deg=nan: not a finite number",
            ),
            (
                "threshold-bool",
                "[sweep.thresholds]\nphase_deg = true\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "sweep.thresholds.phase_deg=True: not a number",
            ),
            (
                "threshold-unknown",
                "[sweep.thresholds]\nbogus = 1\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "sweep.thresholds.bogus: unknown requirement",
            ),
            (
                "scenario-nan",
                "[sweep.scenario]\nfreq_hz = nan\n[sweep.params]\ncoeff.reg_bits = [18]\n",
                "[sweep.scenario]: freq_hz: nan must be a finite number",
            ),
            (
                "values-bool",
                "[sweep.params]\ncoeff.reg_bits = [true]\n",
                "s.toml: sweep.params coeff.reg_bits=[True]: coeff.reg_bits: True must be an integer in [2, 32]",
            ),
            (
                "values-float",
                "[sweep.params]\ncoeff.reg_bits = [1.5]\n",
                "s.toml: sweep.params coeff.reg_bits=[1.5]: coeff.reg_bits: 1.5 must be an integer in [2, 32]",
            ),
            (
                "values-empty",
                "[sweep.params]\ncoeff.reg_bits = []\n",
                "s.toml: sweep.params coeff.reg_bits=[]: need at least one value",
            ),
        )
    ),
    cfg(
        "config-phases",
        "[fir]\nn_phases = 0\n",
        "--config {tmp}/c.toml: {tmp}/c.toml: fir.n_phases: 0",
        "sweep",
    ),
    case(
        "config-adc-17",
        [*REG, "--config", "{tmp}/c.toml"],
        "--config: adc.bits 17 exceeds 16, the host simulator's int16 ADC codes",
        {"c.toml": ADC17},
    ),
    case("param-adc-17", ["sweep", "--param", "adc.bits=17"], "point (adc.bits=17): adc.bits 17 exceeds 16, the host"),
    case(
        "scenario-freq-negative",
        [*REG, "--scenario", "{tmp}/s.toml"],
        "--scenario: {tmp}/s.toml: scenario.freq_hz: -1.0 must be",
        {"s.toml": LEO + "freq_hz = -1.0\n"},
    ),
]


KIT = [
    case("out-a-file", ["testbench", "{tmp}/tb", "--out", "{tmp}/a_file"], "--out {tmp}/a_file: exists and is not"),
    case("out-under-a-file", ["testbench", "{tmp}/tb", "--out", "{tmp}/a_file/o"], "{tmp}/a_file is a file"),
    case("out-empty", ["testbench", "{tmp}/tb", "--out", " "], "--out ' ': an empty name"),
    case("define-empty", ["testbench", "{tmp}/tb", "--out", "{tmp}/o", "--define", "="], "--define: '' is not a"),
    case("define-space", ["testbench", "{tmp}/tb", "--out", "{tmp}/o", "--define", "A B=1"], "--define: 'A B' is not"),
    case("define-digit", ["testbench", "{tmp}/tb", "--out", "{tmp}/o", "--define", "1X"], "--define: '1X' is not"),
    case("tb-missing", ["testbench", "{tmp}/none", "--out", "{tmp}/o"], "none: no readable manifest.json"),
    case("rtl-no-files", ["testbench", "{tmp}/tb", "--out", "{tmp}/o", "--rtl", "{tmp}/a_dir"], "files.f: cannot read"),
]


@pytest.fixture(scope="module")
def testbench(tmp_path_factory, ci_mcap) -> str:
    """fixtures/golden/ci.mcap exported as a testbench directory (cases copy it under {tmp}/tb)."""
    out = str(tmp_path_factory.mktemp("tb") / "tb")
    assert main(["export", ci_mcap, "--format", "testbench", "--out", out]) == 0
    return out


@pytest.fixture
def refused(tmp_path, capsys, monkeypatch, ci_mcap, request):
    """Run one case and check the contract (module docstring)."""
    import host.scenario

    monkeypatch.setattr(host.scenario, "_memory_bytes", lambda: 24.0 * 2**30)  # the project's machine

    def fill(text: str) -> str:
        return text.replace("{tmp}", str(tmp_path)).replace("{ci}", ci_mcap)

    def listing() -> set[str]:
        return {os.path.join(d, n) for d, dirs, files in os.walk(tmp_path) for n in dirs + files}

    def check(argv: list[str], fragment: str, files: dict) -> None:
        (tmp_path / "a_dir").mkdir()
        (tmp_path / "a_file").write_text("x")
        if any("{tmp}/tb" in a for a in argv):  # a copy of the exported testbench, edited by `files`
            shutil.copytree(request.getfixturevalue("testbench"), tmp_path / "tb")
        for name, text in files.items():
            if isinstance(text, Path):  # a copy
                text = Path(fill(str(text))).read_bytes()
            elif callable(text):  # an edit of the copied testbench's file
                text = text((tmp_path / name).read_text())
            (tmp_path / name).write_bytes(text if isinstance(text, bytes) else fill(text).encode())
        argv, fragment = [fill(a) for a in argv], fill(fragment)
        before = listing()
        rc = kit_main(argv[1:]) if argv[0] == "testbench" else main(argv)
        err = capsys.readouterr().err
        assert rc == EXIT_BAD_INPUT, err
        assert err.startswith(f"ifproc {argv[0]}: error: ") and err.count("\n") == 1, err
        assert "Traceback" not in err and fragment in err, err
        assert listing() == before, sorted(listing() - before)

    return check


@pytest.mark.parametrize("argv, fragment, files", RUN)
def test_run(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", SCENARIO_FILES)
def test_scenario_file(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", SCENARIO_FLOATS)
def test_scenario_float(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", GOLDEN)
def test_golden(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", CONFIG)
def test_config(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", FIR)
def test_fir(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", PAPER)
def test_paper(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", EXPORT)
def test_export(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", VERIFY)
def test_verify(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", VERIFY_TESTBENCH)
def test_verify_testbench(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", INFO)
def test_info(refused, argv, fragment, files):
    refused(argv, fragment, files)


@pytest.mark.parametrize("argv, fragment, files", SWEEP)
def test_sweep(refused, argv, fragment, files):
    refused(argv, fragment, files)


def test_export_force_compares_real_paths(ci_mcap, testbench, tmp_path, capsys):
    """The golden file named through a symlink from outside --out is still in it: refused as the input."""
    tb = tmp_path / "tb"
    shutil.copytree(testbench, tb)
    shutil.copy(ci_mcap, tb / "g.mcap")
    (tmp_path / "link.mcap").symlink_to(tb / "g.mcap")
    argv = ["export", str(tmp_path / "link.mcap"), "--format", "testbench", "--out", str(tb), "--force"]
    assert main(argv) == EXIT_BAD_INPUT
    assert f"--out {tb}: holds the golden file {tmp_path}/link.mcap, the input" in capsys.readouterr().err
    assert (tb / "g.mcap").is_file() and (tb / "manifest.json").is_file()


@pytest.mark.parametrize("argv, fragment, files", KIT)
def test_kit(refused, argv, fragment, files):
    refused(argv, fragment, files)


# Legitimate input once refused: `made` is what the command writes there.
ACCEPTED = [
    pytest.param(["export", "{ci}", "--format", "testbench", "--out", "{tmp}/link"], "manifest.json", id="link-tb"),
    pytest.param(
        ["export", "{ci}", "--format", "hex", "--stage", "beam", "--out", "{tmp}/link"],
        "beam_X_t0_b0.hex",
        id="link-hex",
    ),
]


@pytest.mark.parametrize("argv, made", ACCEPTED)
def test_an_out_link_to_an_empty_directory_is_taken(argv, made, tmp_path, ci_mcap, capsys):
    """--out a symbolic link to an empty directory: written where it points, the link kept."""
    (tmp_path / "empty").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "empty")
    assert main([a.replace("{tmp}", str(tmp_path)).replace("{ci}", ci_mcap) for a in argv]) == 0, capsys.readouterr()
    assert (tmp_path / "link").is_symlink() and (tmp_path / "empty" / made).is_file()


@pytest.mark.parametrize(
    "argv",
    [["run", "--ms", "x"], ["golden"], ["export"], ["nope"], ["info", "a", "b"]],
    ids=["float-flag", "required-flag", "required-positional", "unknown-command", "extra-positional"],
)
def test_argparse_errors_exit_2_with_usage(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == EXIT_BAD_INPUT and "usage:" in capsys.readouterr().err


def test_verify_find_latency_without_a_match_says_so(ci_mcap, tmp_path, capsys):
    """No offset matches: the summary says the channel was not compared (not '0 of 0 samples differ')."""
    (tmp_path / "r.hex").write_text("12345678\n" * 8237)
    argv = ["verify", ci_mcap, str(tmp_path / "r.hex"), "--stage", "beam", "--beam", "X/0/0", "--find-latency", "3"]
    assert main(argv) == 1  # a negative answer
    out = capsys.readouterr().out
    assert "1 channel matches at no offset in [0, 3] words (--find-latency), not compared" in out
    assert "0 of 0" not in out


def test_verify_directory_where_no_channel_compares_says_so(ci_mcap, tmp_path, capsys):
    """Every channel file of the wrong length: exit 2, one ERROR row each, and the summary says that
    nothing was compared (not '0 of 0 samples differ')."""
    for pol in "XY":
        for b in (0, 1):
            (tmp_path / f"beam_{pol}_t0_b{b}.hex").write_text("0\n")
    assert main(["verify", ci_mcap, str(tmp_path), "--stage", "beam"]) == EXIT_BAD_INPUT
    out = capsys.readouterr().out
    assert out.count("  ERROR ") == 4 and "no channel could be compared (4 ERROR rows above)" in out
