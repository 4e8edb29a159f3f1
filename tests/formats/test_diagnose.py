"""What verify says about a differing sample (ifproc.formats.diagnose): the corner the golden run is
there, a guess of the bug's class, the sample of a counter's first event."""

from __future__ import annotations

import json
import shutil

import pytest

from ifproc import Config, ReferenceEmulator
from ifproc.datapath.fixed import Format, Overflow, Quantization, Requant
from ifproc.formats.diagnose import Diagnosis, _mode_guess, golden_loads
from ifproc.formats.reader import GoldenFile
from ifproc.formats.tbdir import TestbenchDir, hex_word, pack_word
from ifproc.formats.testbench import write_testbench
from ifproc.formats.verify import verify


def _export(path, tmp_path_factory) -> str:
    out = str(tmp_path_factory.mktemp("diag") / "tb")
    write_testbench(GoldenFile(str(path)), out)
    return out


@pytest.fixture(scope="module")
def corners_tb(fixtures_dir, tmp_path_factory) -> str:
    return _export(fixtures_dir / "golden" / "corners.mcap", tmp_path_factory)


@pytest.fixture(scope="module")
def modes_tb(fixtures_dir, tmp_path_factory) -> str:
    """modes_0 of the golden suite: 6 paths, replayed in a second."""
    return _export(fixtures_dir / "golden" / "suite" / "modes_0.mcap", tmp_path_factory)


def _dut(tb_dir: str, tmp_path, edits: dict) -> str:
    """A DUT's output directory: the golden testbench directory with `edits` {(stem, n): (i, q)} applied."""
    out = tmp_path / "dut"
    shutil.copytree(tb_dir, out)
    tb = TestbenchDir(tb_dir)
    for (stem, n), (i, q) in edits.items():
        stage = stem.split("_")[0]
        entry = next(e for e in tb.channels(stage) if e["path"].endswith(f"/{stem}.hex"))
        path = out / entry["path"]
        lines = path.read_text().splitlines()
        head = sum(ln.startswith("//") for ln in lines)
        lines[head + n - entry["first_sample"]] = hex_word(pack_word(i, q, entry["bits"]), 2 * entry["bits"])
        path.write_text("\n".join(lines) + "\n")
    return str(out)


def test_a_rounding_tie_off_by_one_names_the_tie_and_the_mode(corners_tb, tmp_path):
    """The coefficient bug of docs/rtl.md: b at sample 769 of path 1/X/0/0 rounded up at a tie."""
    dut = _dut(corners_tb, tmp_path, {("coeff_a1_X_t0_b0", 769): (-36044, 29491)})
    rep = verify(corners_tb, dut, reference=ReferenceEmulator)
    assert rep.exit_code == 1 and len(rep.first) == 1
    line = rep.first[0].describe()
    assert "sample 769" in line and "b a tie (r = h, q even, v > 0) at s18.16 RND_CONV/SAT" in line, line
    assert line.endswith("guess: what quantization mode RND gives where the configuration says RND_CONV"), line


def test_a_sample_after_an_upstream_mismatch_points_there(modes_tb, tmp_path):
    dut = _dut(modes_tb, tmp_path, {("coeff_a1_X_t0_b0", 300): (5, 5), ("product_a1_X_t0_b0", 301): (0, 7)})
    lines = [m.describe() for m in verify(modes_tb, dut, reference=ReferenceEmulator).first]
    assert lines[1].startswith("stage product, path (antenna 1, pol X, tuning 0, beam 0), sample 301")
    assert lines[1].endswith("downstream of stage coeff's first mismatch (path 1, sample 300): look there first")


def test_every_failing_channel_gets_its_first_sample_whatever_max_report(modes_tb, tmp_path):
    stems = ("fir_a0_X_t0_b0", "fir_a1_X_t0_b0", "fir_a1_X_t0_b1")
    rep = verify(
        modes_tb,
        _dut(modes_tb, tmp_path, {(s, 500 + k): (1, 1) for k, s in enumerate(stems)}),
        max_report=1,
        reference=ReferenceEmulator,
    )
    assert [m.sample for m in rep.first] == [500, 501, 502]
    assert all("; corner: " in m.describe() for m in rep.first)


def test_value_relations_are_named():
    d = Diagnosis(
        Config(), 0, [], lambda: iter(()), ReferenceEmulator
    )  # not replayed: the relations need only the values
    cases = [
        ((5, -7), (-5, 7), "the golden value exactly negated"),
        ((5, -7), (5, 7), "the golden value conjugated"),
        ((5, -7), (-7, 5), "the golden value I and Q swapped"),
        ((5, -7), (7, 5), "rotated by +90 degrees"),
        ((40, -8), (20, -4), "the golden value halved"),
        ((5, -7), (6, -7), "off by one LSB"),
    ]
    for exp, got, words in cases:
        assert words in d.explain("product", 0, 3, exp, got), (exp, got)
    shifted = d.explain("beam", 0, 10, (3, 3), (9, 9), lambda s, r, n: (9, 9) if n == 9 else (3, 3))
    assert "guess: the golden value of sample 9 (late by 1)" in shifted


def test_the_overflow_guess_names_the_sat_zero_sat_sym_swap():
    rq = Requant(Format(True, 8, 0), Quantization.TRN, Overflow.SAT_ZERO)
    guess = _mode_guess([300, -300], 0, rq, (127, -127))  # SAT_SYM's clamp where SAT_ZERO gives 0
    assert guess.startswith("what overflow mode SAT_SYM gives where the configuration says SAT_ZERO")
    assert "a DUT that numbers SAT_ZERO and SAT_SYM the other way round swaps them" in guess
    rq = Requant(Format(True, 8, 0), Quantization.RND_CONV, Overflow.SAT)
    assert _mode_guess([10, 1], 2, rq, (3, 0)) == (  # 2.5 (q even) and 0.25
        "what quantization mode RND or RND_INF gives where the configuration says RND_CONV"
    )


def test_a_counter_that_counts_samples_is_named(fixtures_dir):
    g = GoldenFile(str(fixtures_dir / "golden" / "suite" / "modes_0.mcap"))
    d = Diagnosis(g.config, g.start_sample, golden_loads(g), g.input_blocks, ReferenceEmulator)
    d.replay([], g.start_sample + 1026)  # the whole run, for the counters
    want = dict(enumerate(json.loads(g.metadata["ifproc-golden-end"]["saturation"])["coeff"]))
    row = next(r for r, n in want.items() if n)
    c = d.obs.counters[("coeff", row)]
    assert c.events == want[row]
    note = d.explain_counter("coeff", row, want[row], c.samples)
    assert note.startswith(f"the golden's first event at sample {c.first[0]}")
    assert note.endswith("guess: counts samples with an event, not components")
