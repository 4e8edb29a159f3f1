"""`ifproc golden / export / verify / info`: the issue's "Done when" and the bad-input contract."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ifproc import IfprocError
from ifproc.cli import main
from ifproc.formats.reader import GoldenFile


@pytest.fixture(scope="module")
def golden(tmp_path_factory) -> str:
    """A short run of the default scenario (4 ATA-42 antennas, beams only), through the CLI."""
    path = str(tmp_path_factory.mktemp("golden") / "g.mcap")
    assert main(["golden", "--out", path, "--ms", "0.1"]) == 0
    return path


def _words(path: Path) -> list[str]:
    return path.read_text().splitlines()


def test_golden_export_verify_round_trip_and_a_flipped_bit(golden, tmp_path, capsys):
    assert main(["export", golden, "--format", "hex", "--stage", "beam", "--out", str(tmp_path)]) == 0
    hexes = sorted(tmp_path.glob("beam_*.hex"))
    assert [p.name for p in hexes] == ["beam_X_t0_b0.hex", "beam_X_t0_b1.hex", "beam_Y_t0_b0.hex", "beam_Y_t0_b1.hex"]
    hx = tmp_path / "beam_Y_t0_b1.hex"
    capsys.readouterr()
    assert main(["verify", golden, str(hx), "--stage", "beam", "--beam", "Y/0/1"]) == 0
    assert "bit-exact" in capsys.readouterr().out

    lines = _words(hx)
    header = sum(ln.startswith("//") for ln in lines)
    k = 9000  # a sample in the delay-aligned part, where the beam is non-zero
    word = int(lines[header + k], 16) ^ (1 << 20)  # one bit of I
    lines[header + k] = f"{word:08x}"
    bad = tmp_path / "flipped.hex"
    bad.write_text("\n".join(lines) + "\n")
    assert main(["verify", golden, str(bad), "--stage", "beam", "--beam", "Y/0/1"]) == 1
    out = capsys.readouterr().out
    assert f"sample {k} ({bad}:{header + k + 1})" in out and "1 of " in out
    assert "expected I=0x" in out and "got I=0x" in out and "stage beam" in out


def test_verify_a_tap_stage_and_an_mcap_result(ci_mcap, tmp_path, capsys):
    assert (
        main(["export", ci_mcap, "--format", "hex", "--stage", "coeff", "--path", "1/Y/0/0", "--out", str(tmp_path)])
        == 0
    )
    hx = tmp_path / "coeff_a1_Y_t0_b0.hex"
    assert len(_words(hx)[2]) == 9  # 2 x 18 bits = 36 bits = 9 hex digits
    assert main(["verify", ci_mcap, str(hx), "--stage", "coeff", "--path", "1/Y/0/0"]) == 0
    assert main(["verify", ci_mcap, ci_mcap, "--stage", "product"]) == 0
    assert "8 channels" in capsys.readouterr().out


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda ls: ls[:-1], "wrong word count: 8236 words"),
        (lambda ls: ls + ["00000000"], "wrong word count: more than 8237 words (word 8238 at line 8240)"),
        (lambda ls: ls[:40] + ["00x10000"] + ls[41:], ":41: '00x10000' has a non-hex character 'x' (an X or Z"),
        (lambda ls: ls[:40] + ["1000000000"] + ls[41:], ":41: word '1000000000' is wider than 32 bits"),
        (lambda ls: ls[:40] + ["@10"] + ls[41:], ":41: address record '@10'"),
    ],
)
def test_bad_hex_is_refused_naming_file_and_line(ci_mcap, tmp_path, capsys, edit, message):
    assert (
        main(["export", ci_mcap, "--format", "hex", "--stage", "beam", "--beam", "X/0/0", "--out", str(tmp_path)]) == 0
    )
    hx = tmp_path / "beam_X_t0_b0.hex"
    hx.write_text("\n".join(edit(_words(hx))) + "\n")
    capsys.readouterr()
    assert main(["verify", ci_mcap, str(hx), "--stage", "beam", "--beam", "X/0/0"]) == 2
    err = capsys.readouterr().err
    assert str(hx) in err and message in err and "Traceback" not in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--stage", "fir"], "holds no stage 'fir' (it holds: adc, beam"),
        (["--stage", "beam", "--beam", "X/0/7"], "stage beam holds no channel 'X/0/7'"),
        (["--stage", "beam"], "a hex file holds one channel; stage beam"),
        (["--stage", "beam", "--path", "0/X/0/0"], "stage beam is per beam; use --beam"),
    ],
)
def test_stage_or_channel_not_in_the_file(golden, tmp_path, capsys, argv, message):
    hx = tmp_path / "r.hex"
    hx.write_text("0\n")
    assert main(["verify", golden, str(hx), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def _damaged(tmp_path, data: bytes, name: str) -> str:
    p = tmp_path / name
    p.write_bytes(data)
    return str(p)


@pytest.mark.parametrize("cut", [0.999, 0.9, 0.5, 0.01])
def test_a_file_cut_short_is_refused(ci_mcap, tmp_path, capsys, cut):
    data = Path(ci_mcap).read_bytes()
    path = _damaged(tmp_path, data[: int(len(data) * cut)], "cut.mcap")
    assert main(["info", path]) == 2
    err = capsys.readouterr().err
    assert "cut.mcap: truncated" in err and "Traceback" not in err


@pytest.mark.parametrize("where", [0.003, 0.01, 0.3, 0.7, 0.97, 0.9995])
def test_one_corrupted_byte_is_refused(ci_mcap, tmp_path, capsys, where):
    """Positions span the header/metadata/attachments, chunks and the summary at the end."""
    data = bytearray(Path(ci_mcap).read_bytes())
    pos = int(len(data) * where)
    data[pos] ^= 0x40
    path = _damaged(tmp_path, bytes(data), "bad.mcap")
    with pytest.raises(IfprocError) as e:
        GoldenFile(path)
    assert str(e.value).startswith(path + ": ") and (
        "corrupt" in str(e.value) or "truncated" in str(e.value) or "not" in str(e.value)
    )
    assert main(["verify", path, path, "--stage", "beam"]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_exports_coe_csv_sigmf(ci_mcap, tmp_path):
    g = GoldenFile(ci_mcap)
    assert main(["export", ci_mcap, "--format", "coe", "--out", str(tmp_path)]) == 0
    coe = (tmp_path / "fir_table.coe").read_text()
    body = coe.split("memory_initialization_vector=\n", 1)[1].rstrip(";\n").split(",\n")
    bits = g.config.fir.tap_bits
    taps = [int(w, 16) - (1 << bits) * (int(w, 16) >> (bits - 1)) for w in body]
    assert "memory_initialization_radix=16;" in coe
    assert taps == [h for row in g.config.fir_table for h in row]

    assert (
        main(["export", ci_mcap, "--format", "csv", "--stage", "fir", "--path", "0/X/0/1", "--out", str(tmp_path)]) == 0
    )
    rows = [ln for ln in (tmp_path / "fir_a0_X_t0_b1.csv").read_text().splitlines() if not ln.startswith("#")]
    ident = g.select("fir", "0/X/0/1")[0]
    assert rows[0] == "sample,I,Q"
    assert [tuple(map(int, r.split(","))) for r in rows[1:]] == list(g.samples(ident))

    for stage, sel, dtype, name in (
        ("adc", "1/Y/0", "ci8", "adc_a1_Y_t0"),
        ("beam", "X/0/1", "ci16_le", "beam_X_t0_b1"),
        ("product", "1/X/0/0", "ci32_le", "product_a1_X_t0_b0"),
    ):
        flag = "--beam" if stage == "beam" else "--path"
        assert main(["export", ci_mcap, "--format", "sigmf", "--stage", stage, flag, sel, "--out", str(tmp_path)]) == 0
        meta = json.loads((tmp_path / f"{name}.sigmf-meta").read_text())
        assert meta["global"]["core:datatype"] == dtype and meta["captures"][0]["core:global_index"] == 0
        np_type = {"ci8": "<i1", "ci16_le": "<i2", "ci32_le": "<i4"}[dtype]
        got = np.fromfile(tmp_path / f"{name}.sigmf-data", dtype=np_type).reshape(-1, 2)
        want = np.array([(i, q) for _, i, q in g.samples(g.select(stage, sel)[0])])
        np.testing.assert_array_equal(got, want)


def test_info_lists_channels_and_configuration(ci_mcap, capsys):
    assert main(["info", ci_mcap]) == 0
    out = capsys.readouterr().out
    assert "format version 2" in out and "  complete; scenario seed" in out
    assert "/beam/X/t0/b0" in out and "/regs/coeff/a0/X/t0/b0" in out and "[beam]" in out


@pytest.mark.slow  # a 200 ms recording in a subprocess, interrupted
@pytest.mark.parametrize("sig, rc", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_run_leaves_a_readable_file(tmp_path, sig, rc):
    out = tmp_path / "long.mcap"
    script = Path(sys.executable).with_name("ifproc")
    proc = subprocess.Popen(
        [str(script), "golden", "--out", str(out), "--ms", "200"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30
    while not any(p.stat().st_size >= 3_000_000 for p in tmp_path.glob(".long.mcap.*.part")):
        assert time.monotonic() < deadline
        time.sleep(0.05)  # until a few blocks are written
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == rc, err
    assert "interrupted by" in err and os.listdir(tmp_path) == ["long.mcap"]  # no temporary left
    g = GoldenFile(str(out))
    assert not g.complete and g.stop_reason == signal.Signals(sig).name
    counts = {c.samples for c in g.channels.values() if c.kind == "beam" and c.ident}
    assert len(counts) == 1 and 0 < counts.pop() < 200e-3 * 103e6  # every beam up to the same block
    end = g.metadata["ifproc-golden-end"]
    assert int(end["output_samples"]) == g.channels["/beam/X/t0/b0"].samples
    assert os.path.getsize(out) > 0


def test_scenario_file_and_bad_scenario_input(tmp_path, capsys):
    sc = tmp_path / "mine.toml"
    sc.write_text(
        '[scenario]\nkind = "tone"\nantennas = ["2b", "3c"]\nduration_ms = 0.02\nseed = 5\n'
        "[beam]\nbits = 12\nfrac = 6\n"
    )
    out = tmp_path / "mine.mcap"
    assert main(["golden", "--out", str(out), "--scenario", str(sc), "--taps", "fir"]) == 0
    g = GoldenFile(str(out))
    assert g.stages == ("adc", "fir", "beam") and g.config.beam.format.bits == 12
    assert json.loads(g.metadata["ifproc-golden"]["scenario"])["antennas"] == ["2b", "3c"]
    for text, message in (
        ('[scenario]\nkind = "tone"\nduraton_ms = 1.0\n', "unknown key scenario.duraton_ms for kind 'tone'"),
        ('[scenario]\nkind = "tone"\nantennas = ["9z"]\n', "scenario.antennas: ['9z'] are not ATA-42 names"),
        ("[topology]\nn_antennas = 3\n", "[topology] is set by the [scenario] table"),
    ):
        sc.write_text(text)
        capsys.readouterr()
        assert main(["golden", "--out", str(out), "--scenario", str(sc)]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert main(["golden", "--out", str(out), "--taps", "fir,beem"]) == 2
    assert "'beem' is not a tap stage" in capsys.readouterr().err
