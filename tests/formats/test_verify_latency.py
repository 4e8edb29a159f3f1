"""`ifproc verify` on RTL output with pipeline latency: --skip-words and --first-sample."""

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


def test_latency_words_skipped_and_an_early_end_accepted(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, ["deadbeef"] * 5 + words[:-20])  # 5 cycles of latency, stops early
    assert main(["verify", ci_mcap, rtl, *BEAM]) == 2  # without options the word count must match
    capsys.readouterr()
    assert main(["verify", ci_mcap, rtl, *BEAM, "--skip-words", "5"]) == 0
    assert f"samples [0, {len(words) - 20}): {len(words) - 20} samples bit-exact" in capsys.readouterr().out
    assert main(["verify", ci_mcap, rtl, *BEAM, "--skip-words", "4"]) == 1  # one word off: mismatches


def test_result_starting_later(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, words[100:])
    assert main(["verify", ci_mcap, rtl, *BEAM, "--first-sample", "100"]) == 0
    assert main(["verify", ci_mcap, rtl, *BEAM, "--first-sample", "99"]) == 1
    capsys.readouterr()
    assert main(["verify", ci_mcap, rtl, *BEAM, "--first-sample", str(10**9)]) == 2
    assert "first_sample: 1000000000 is outside" in capsys.readouterr().err


def test_more_words_than_the_golden_holds_is_an_error(ci_mcap, exported, tmp_path, capsys):
    header, words = exported
    rtl = _write(tmp_path, header, words + ["00000000"])
    assert main(["verify", ci_mcap, rtl, *BEAM, "--first-sample", "0"]) == 2
    assert "wrong word count" in capsys.readouterr().err
