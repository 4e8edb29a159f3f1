"""`ifproc verify` on RTL output with pipeline latency: the whole golden range by default,
--allow-partial, --skip-words, --first-sample, --find-latency and the shift hint."""

from __future__ import annotations

from pathlib import Path

import pytest

from ifproc.cli import main

BEAM = ["--stage", "beam", "--beam", "X/0/0"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory, ci_mcap) -> tuple[list[str], list[str]]:
    out = tmp_path_factory.mktemp("hex")
    assert main(["export", ci_mcap, "--format", "hex", "--stage", "beam", "--beam", "X/0/0", "--out", str(out)]) == 0
    lines = (out / "beam_X_t0_b0.hex").read_text().splitlines()
    return [ln for ln in lines if ln.startswith("//")], [ln for ln in lines if not ln.startswith("//")]


def _write(tmp_path: Path, header, words) -> str:
    p = tmp_path / "rtl.hex"
    p.write_text("\n".join([*header, *words]) + "\n")
    return str(p)


def _run(capsys, *argv) -> tuple[int, str, str]:
    capsys.readouterr()
    rc = main(["verify", *argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


def test_a_truncated_dump_fails_without_allow_partial(ci_mcap, exported, tmp_path, capsys):
    """The issue's corner: with --first-sample 0, a dump cut to 100 words passed."""
    header, words = exported
    rtl = _write(tmp_path, header, words[:100])
    for extra in ([], ["--first-sample", "0"], ["--skip-words", "0"]):
        rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM, *extra)
        assert rc == 2 and "wrong word count: 100 words (ends at line 102)" in err and "--allow-partial" in err
    rc, out, _ = _run(capsys, ci_mcap, rtl, *BEAM, "--allow-partial")
    assert rc == 0
    assert f"samples [0, 100) of [0, {len(words)}) (PARTIAL: --allow-partial): 100 samples bit-exact" in out


def test_latency_words_skipped_and_an_early_end(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, ["deadbeef"] * 5 + words[:-20])  # 5 cycles of latency, stops early
    assert _run(capsys, ci_mcap, rtl, *BEAM)[0] == 2  # without options the word count must match
    rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM, "--skip-words", "5")
    assert rc == 2 and f"wrong word count: {len(words) - 20} words" in err
    rc, out, _ = _run(capsys, ci_mcap, rtl, *BEAM, "--skip-words", "5", "--allow-partial")
    assert rc == 0 and f"samples [0, {len(words) - 20}) of [0, {len(words)}) (PARTIAL" in out
    rc, out, _ = _run(capsys, ci_mcap, rtl, *BEAM, "--skip-words", "4", "--allow-partial")  # one word off
    assert rc == 1 and "matches if shifted by -1 words (the result has more leading words: skip more)" in out


def test_skipping_one_word_too_many_is_hinted(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, ["0"] * 3 + words)
    rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM, "--skip-words", "4")
    assert rc == 2 and "matches if shifted by +1 words (the result starts later" in err
    rc, out, _ = _run(capsys, ci_mcap, rtl, *BEAM, "--skip-words", "4", "--allow-partial")
    assert rc == 1 and "samples differ" in out and "shifted by +1 words" in out


def test_a_3_word_latency_is_found(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, ["0001ffff", "0", "0"] + words)
    rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM)
    assert rc == 2 and "more than" in err and "shifted by -3 words" in err
    rc, out, _ = _run(capsys, ci_mcap, rtl, *BEAM, "--find-latency", "16")
    assert rc == 0
    assert "latency: the result matches from its word 3: 3 words precede golden sample 0 (--skip-words 3)" in out
    assert f"samples [0, {len(words)}): {len(words)} samples bit-exact" in out
    rc, out, _ = _run(capsys, ci_mcap, rtl, *BEAM, "--find-latency", "2")
    assert rc == 1 and "no offset in [0, 2] words matches; matches if shifted by -3 words" in out


def test_result_starting_later(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, words[100:])
    rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM, "--first-sample", "100")
    assert rc == 2 and "the first 100 are not compared (--allow-partial accepts that)" in err
    assert _run(capsys, ci_mcap, rtl, *BEAM, "--first-sample", "100", "--allow-partial")[0] == 0
    assert _run(capsys, ci_mcap, rtl, *BEAM, "--first-sample", "99", "--allow-partial")[0] == 1
    rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM, "--first-sample", str(10**9))
    assert rc == 2 and "first_sample: 1000000000 is outside" in err


def test_more_words_than_the_golden_holds_is_an_error(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, words + ["00000000"])
    for extra in ([], ["--allow-partial"]):
        rc, _, err = _run(capsys, ci_mcap, rtl, *BEAM, "--first-sample", "0", *extra)
        assert rc == 2 and "wrong word count" in err
