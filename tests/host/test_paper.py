"""host.paper quick run: every file is written and the headline numbers hold."""

import json

import pytest

pytestmark = pytest.mark.slow


def test_paper_quick(tmp_path):
    from host.paper import main

    n = main(str(tmp_path), quick=True)
    for name in (
        "fig2.png",
        "fig3.png",
        "fig4.png",
        "equations.csv",
        "nu_max_scaling.csv",
        "fidelity.csv",
        "summary.json",
    ):
        assert (tmp_path / name).stat().st_size > 0
    assert json.loads((tmp_path / "summary.json").read_text())["quick"] is True
    assert n["fig2"]["worst_in_band_db"]["ideal"] < -50
    assert n["fig2"]["worst_in_band_db"]["phase 5 deg"] > n["fig2"]["worst_in_band_db"]["phase 1 deg"]
    fid = {r["update_hz"]: r for r in n["fidelity"]}
    assert fid[8000.0]["phase_rms_deg"] < fid[1000.0]["phase_rms_deg"] < fid[250.0]["phase_rms_deg"]
