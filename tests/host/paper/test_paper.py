"""host.paper.report quick run: every file is written, and the figures report what they say."""

import csv
import json
import math

import pytest

pytestmark = pytest.mark.slow

FILES = (
    "fig2.png",
    "fig3.png",
    "fig4.png",
    "update_rate.png",
    "equations.csv",
    "nu_max_scaling.csv",
    "update_rate.csv",
    "paper_vs_project.csv",
    "summary.json",
)


def test_paper_quick(tmp_path):
    from host.model.sky import PolarLeo
    from host.paper.report import FIG2_CHOICES, UPDATE_RATES_HZ, main

    n = main(str(tmp_path), quick=True)
    for name in FILES:
        assert (tmp_path / name).stat().st_size > 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["quick"] is True and summary["source"] == "zenith, fixed"

    # Fig. 2: both null-point choices, each error case a statistic over every draw, with its spread
    choices = n["fig2"]["choices"]
    assert list(choices) == list(FIG2_CHOICES) and choices[next(iter(FIG2_CHOICES))]["null_points"] == 9
    for choice in choices.values():
        assert len(choice["errors"]) == 4
        for stats in choice["errors"].values():
            assert stats["draws"] == n["fig2"]["trials"] > 1
            assert stats["draw_mean_db"][0] < stats["draw_mean_db"][2]
    spread = choices["delay-spread points, regularized (project)"]
    assert spread["ideal_worst_in_band_db"] < -50
    assert spread["errors"]["phase 5 deg"]["worst_of_mean_db"] > spread["errors"]["phase 1 deg"]["worst_of_mean_db"]

    # Fig. 3: the iterated nulls beside the regularized ones, rougher
    f3 = n["fig3"]
    assert f3["iterated to -50 dB (paper)"]["sweeps_range"][1] > f3["iterated to -50 dB (paper)"]["sweeps_range"][0]
    assert (
        f3["iterated to -50 dB (paper)"]["roughness_p50_p99_max"][2]
        > f3["regularized (project)"]["roughness_p50_p99_max"][2]
    )

    # Fig. 4 reports the edge of test_analysis: the worst antenna at Eq. 9 (d along the track, exact
    # rate) within the window's main lobe, 2 / T, plus Eq. 9's change over the window, 5 cot(50 deg)
    # times the elevation's +-theta_dot T / 2.
    f4 = n["fig4"]
    eq9 = f4["eq9_at_50deg_hz"]["d = half extent along the track, exact rate"]
    window_s, leo = f4["duration_s"], PolarLeo()
    theta_dot = math.radians(float(leo.angular_rate_deg_s(leo.time_at_elevation_s(50.0))[0]))
    tol_hz = 2 / window_s + eq9 * 5 / math.tan(math.radians(50)) * theta_dot * window_s / 2
    assert f4["nu_edge_worst_hz"] == pytest.approx(eq9, abs=tol_hz)

    # the update-rate CSV: 2 arrays x rates x (1, 2 terms) x (float, quantized)
    with open(tmp_path / "update_rate.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * len(UPDATE_RATES_HZ) * 2 * 2
    assert {r["array"] for r in rows} == {"ATA-42", "ATA-350"}

    table = n["paper_vs_project"]
    assert all(r["paper"] and r["project"] for r in table)
