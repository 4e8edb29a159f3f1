"""`export --format coe` writes the FIR table, which has no stage or channel: a --stage, --path or
--beam is refused, not ignored."""

from __future__ import annotations

import os

import pytest

from ifproc.cli import main
from ifproc.errors import IfprocError
from ifproc.formats.export import export
from ifproc.formats.reader import GoldenFile


@pytest.mark.parametrize("flags", [["--stage", "beam"], ["--beam", "X/0/0"], ["--path", "0/X/0/0"]])
def test_coe_refuses_channel_flags(ci_mcap, tmp_path, capsys, flags):
    assert main(["export", ci_mcap, "--format", "coe", *flags, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{flags[0]}: --format coe exports the FIR table, no stage or channel; drop it" in err, err
    assert os.listdir(tmp_path) == []


def test_coe_library_refuses_a_stage(ci_mcap, tmp_path):
    with pytest.raises(IfprocError, match="format coe is the FIR table"):
        export(GoldenFile(ci_mcap), "coe", str(tmp_path), stage="beam")
    assert os.listdir(tmp_path) == []
    g = GoldenFile(ci_mcap)
    assert export(g, "coe", str(tmp_path))[0][1] == g.config.fir.n_phases * 8  # without: the table
