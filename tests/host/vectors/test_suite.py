"""The golden suite (host.vectors.suite): every mode at every point, the delay accumulator's bugs
visible, loads on the reset sample; deterministic (the fixture regenerates bit for bit); printed by
`ifproc info DIR`."""

from __future__ import annotations

import filecmp
import json
import shutil

import pytest

from host.vectors.suite import SUITE_FILE, mode_file, read_suite, suite_files, write_suite
from ifproc.cli import main as cli_main
from ifproc.datapath.config import STAGES
from ifproc.datapath.fixed import Overflow, Quantization
from ifproc.errors import IfprocError


@pytest.fixture(scope="module")
def suite_dir(fixtures_dir):
    return fixtures_dir / "golden" / "suite"


def test_every_point_meets_every_mode_and_no_two_points_of_a_file_share_a_mode_pair():
    files = [mode_file(k) for k in range(7)]
    for s in STAGES:
        assert {f.modes()[s][0] for f in files} == {q.name for q in Quantization}, s
        assert {f.modes()[s][1] for f in files} == {o.name for o in Overflow}, s
    for f in files:
        assert len(set(f.modes().values())) == len(STAGES), f.name


def test_the_fixture_reaches_every_corner_the_suite_needs(suite_dir):
    data = read_suite(str(suite_dir))
    assert data["not_reached"] == []
    assert [r["file"] for r in data["files"]] == [f"{f.name}.mcap" for f in suite_files()]
    cov = data["coverage"]
    for s in STAGES:
        for q in Quantization:  # ties of both parities and signs under every quantization mode
            assert all(cov["modes"][s]["quantization"][q.name][k] for k in ("tie_even_pos", "tie_odd_neg")), (s, q)
        for o in Overflow:  # saturation at both ends under every overflow mode
            assert all(cov["modes"][s]["overflow"][o.name][k] for k in ("sat_low", "sat_high")), (s, o)
    assert all(cov["delay"][k] > 100 for k in ("round_visible", "shift_visible", "sign_visible"))
    assert cov["reset"] == {"off_zero": 4, "loads_at_reset": 4}
    corners = data["files"][0]
    assert corners["file"] == "corners.mcap" and corners["not_reached"] == []


@pytest.mark.slow  # ~10 s: every file recorded with the reference model in lockstep
def test_the_suite_regenerates_bit_identical(suite_dir, tmp_path):
    out = tmp_path / "suite"
    data = write_suite(str(out))
    names = [r["file"] for r in data["files"]] + [SUITE_FILE]
    _same, differ, missing = filecmp.cmpfiles(suite_dir, out, names, shallow=False)
    assert (differ, missing) == ([], []), "regenerate fixtures/golden/suite (docs/mcap.md) if intended"
    assert json.loads((out / SUITE_FILE).read_text())["coverage"] == data["coverage"]


def test_a_suite_replaces_only_a_suite_and_only_when_whole(suite_dir, tmp_path):
    """Without --force a non-empty directory is refused; with it only a suite holding nothing its
    suite.json does not list is replaced; an interrupt mid-way leaves the previous suite whole."""
    old = tmp_path / "suite"
    shutil.copytree(suite_dir, old)  # the fixture's corners.mcap link becomes a file
    names = sorted(p.name for p in old.iterdir())
    with pytest.raises(IfprocError, match=r"exists and is not empty \(give --force"):
        write_suite(str(old))

    def interrupt(name, run):
        if name == "modes_1":
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_suite(str(old), progress=interrupt, force=True)
    _same, differ, missing = filecmp.cmpfiles(suite_dir, old, names, shallow=False)
    assert (differ, missing) == ([], []) and sorted(p.name for p in tmp_path.iterdir()) == ["suite"]
    (old / "notes.txt").write_text("mine")
    with pytest.raises(IfprocError, match=r"holds what its suite\.json does not list \(notes\.txt\)"):
        write_suite(str(old), force=True)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(IfprocError, match="not a golden suite"):
        write_suite(str(other), force=True)


def test_info_prints_the_suite_and_golden_refuses_scenario_flags_with_suite(suite_dir, tmp_path, capsys):
    assert cli_main(["info", str(suite_dir)]) == 0
    out = capsys.readouterr().out
    assert "ifproc golden suite, 8 files" in out and "every mode reached at every point" in out
    assert "modes_0.mcap" in out and "TRN/SAT / RND/SAT_SYM / RND_INF/SAT_ZERO / RND_CONV/WRAP" in out
    assert cli_main(["golden", "--suite", str(tmp_path / "s"), "--scenario", "ci"]) == 2
    assert "--scenario: not with --suite" in capsys.readouterr().err
    with pytest.raises(IfprocError, match=r"suite\.json: cannot read"):
        read_suite(str(tmp_path))
