"""The resampler tap (issue 28 item 2, docs/mcap.md "The resampler tap"): read back, exported, and
compared by verify where a result directory holds it, silently skipped where it does not."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ifproc import ReferenceEmulator
from ifproc.formats.export import write_csv
from ifproc.formats.reader import GoldenFile
from ifproc.formats.schema import resampler_state
from ifproc.formats.testbench import write_testbench
from ifproc.formats.verify import verify


@pytest.fixture(scope="module")
def tb(fixtures_dir, tmp_path_factory) -> tuple[str, Path]:
    golden = str(fixtures_dir / "golden" / "ci.mcap")
    out = tmp_path_factory.mktemp("tap") / "tb"
    write_testbench(GoldenFile(golden), str(out))
    return golden, out


def _result(tb_dir: Path, dest: Path, resampler: bool = True) -> Path:
    """A DUT result directory: the export's output samples, with or without the resampler tap."""
    shutil.copytree(tb_dir / "samples", dest / "samples")
    shutil.rmtree(dest / "samples" / "adc")
    if not resampler:
        shutil.rmtree(dest / "samples" / "resampler")
    return dest


def test_read_back_and_decoded(tb):
    g = GoldenFile(tb[0])
    assert g.stages[:2] == ("adc", "resampler")
    ident = g.select("resampler", "0/X/0/0")[0]
    assert (g.channels[ident.topic].bits, g.channels[ident.topic].frac) == (32, 0)
    rows = list(g.samples(ident))
    assert len(rows) == 8237
    n, u, tau = rows[0]
    m, phase, tau = resampler_state(g.config, n, u, tau)
    assert 0 <= phase < g.config.fir.n_phases and tau >= 0 and m == (u // g.config.fir.n_phases)


def test_exported_csv_and_manifest(tb, tmp_path):
    g = GoldenFile(tb[0])
    ident = g.select("resampler", "1/Y/0/1")[0]
    path = tmp_path / "r.csv"
    assert write_csv(g, ident, str(path)) == 8237
    assert "sample,u,tau" in path.read_text().splitlines()
    manifest = (tb[1] / "manifest.json").read_text()
    assert '"samples/resampler/resampler_a0_X_t0_b0.hex"' in manifest


def test_verify_with_and_without_the_tap(tb, tmp_path):
    golden, tb_dir = tb
    with_tap = verify(golden, str(_result(tb_dir, tmp_path / "a")))
    assert with_tap.ok and {r.ident.stage for r in with_tap.results} >= {"resampler", "fir"}
    without = verify(golden, str(_result(tb_dir, tmp_path / "b", resampler=False)))
    assert without.ok and "resampler" not in {r.ident.stage for r in without.results}
    assert not any("resampler" in note for note in without.notes)  # optional: as before the tap


def test_a_delay_bug_shows_at_the_resampler_first(tb, tmp_path):
    """tau one LSB high from sample 3000 of one path: the first line is the resampler's, decoded."""
    golden, tb_dir = tb
    res = _result(tb_dir, tmp_path / "c")
    f = res / "samples" / "resampler" / "resampler_a1_X_t0_b0.hex"
    lines = f.read_text().splitlines()
    head = sum(1 for ln in lines if ln.startswith("//"))
    for k in range(head + 3000, len(lines)):
        lines[k] = f"{int(lines[k], 16) + 1:016x}"
    f.write_text("\n".join(lines) + "\n")
    rep = verify(golden, str(res), reference=ReferenceEmulator)
    assert not rep.ok
    first = rep.first[0]
    assert (first.stage, first.sample) == ("resampler", 3000) and "antenna 1, pol X" in first.channel
    text = first.describe()
    assert "expected m " in text and ", tau " in text and "guess: " in text
