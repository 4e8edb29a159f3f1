"""host.sweep.optimize: the joint search finds what an exhaustive grid finds, proves its local
minimality, writes a design that loads as --config, and refuses bad requests before any work.

The scenario is the sweep tests' TINY (8 antennas, one pol, 0.4 ms window, 10 kHz epochs): a point
costs a few tenths of a second.  The start is a narrow --config so that the grid stays small.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from host import sweep as sw
from host.sweep import optimize as opt
from ifproc.cli import main
from ifproc.datapath.config import Config

FIELDS = ["coeff.reg_bits", "fir.n_phases"]
START = "[coeff]\nreg_bits = 12\nreg_frac = 10\n[fir]\nn_phases = 16\n"
SCENARIO = "[scenario]\nkind = 'leo'\nsettle_ms = 0.1\nwindow_ms = 0.4\ncoeff_period_samples = 10300\n"


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    d = tmp_path_factory.mktemp("opt")
    (d / "start.toml").write_text(START)
    doc = opt.optimize(FIELDS, out_dir=str(d / "out"), config_path=str(d / "start.toml"), workers=2, quiet=True)
    return d, doc


def test_the_search_finds_the_cheapest_passing_design_of_the_exhaustive_grid(searched):
    d, doc = searched
    lad = doc["ladders"]
    assert lad == {"coeff.reg_bits": list(range(4, 13)), "fir.n_phases": [2, 4, 8, 16]}
    grid = sw.sweep(
        {f: lad[f] for f in FIELDS}, out_dir=str(d / "grid"), config_path=str(d / "start.toml"), workers=2,
        quiet=True,
    )  # fmt: skip
    th = sw.parse_thresholds([])
    passing = [r["params"] for r in grid["records"] if sw.judge.status(sw.judge.check(r, th)) == "pass"]
    search = opt.Search(grid["plan"], th, d / "grid", None, "xilinx-dsp48e2", 42)
    cheapest = min(passing, key=lambda v: (opt.objective(search.cost(v)), tuple(v.values())))
    assert doc["design"] == cheapest
    # ... with fewer evaluations than the grid's points
    assert doc["evaluations"] < len(grid["records"])


def test_each_field_one_step_below_fails_the_requirement_it_names(searched):
    _, doc = searched
    for f, p in doc["proof"].items():
        assert not p["edge"] and p["status"] == "fail", (f, p)
        failing = [k for k, m in p["margins"].items() if m["status"] == "fail"]
        assert failing and all(m["margin"] < 0 for k, m in p["margins"].items() if k in failing)
        assert all(k in p["text"] for k in failing)
    assert all(m["status"] == "pass" and m["margin"] >= 0 for m in doc["margins"].values())


def test_the_design_loads_as_a_config_and_the_report_names_its_references(searched):
    d, doc = searched
    cfg = Config.from_toml(doc["files"]["design"])
    assert (cfg.coeff.reg_bits, cfg.fir.n_phases) == (doc["design"]["coeff.reg_bits"], doc["design"]["fir.n_phases"])
    assert cfg.topology == Config().topology  # the scenario's, not the search's 8 antennas
    assert json.loads((d / "out" / "optimize.json").read_text())["design"] == doc["design"]
    report = (d / "out" / "report.md").read_text()
    assert "re the synthetic beam maximum" in report and "## Proof of local minimality" in report
    assert doc["command"] in report and "## Null error budget" in report and "(margins.png)" in report
    assert (d / "out" / "margins.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_null_budget_splits_the_designs_residual_by_stage(searched):
    """Each stage's row: that stage as chosen, the others fine, minus all fine.  On this start the
    coefficient registers and the FIR phases are both at their minimum: each costs a resolved share."""
    _, doc = searched
    b = doc["null_budget"]
    rows = {r["name"]: r for r in b["rows"]}
    assert b["fine"] == {"coeff.reg_bits": 28, "fir.n_phases": 256}
    assert b["total_db"] == doc["metrics"]["null_re_max_db"]
    assert rows["ideal weights (float model)"]["db"] == doc["metrics"]["float_null_re_max_db"]
    for name in ("coefficient quantization", "FIR taps, phases and output"):
        assert rows[name]["resolved"] and rows[name]["db"] > b["floor_db"], rows[name]
    # the rows add up to the total in power (the last row is what the others leave)
    assert sum(r["power"] for r in b["rows"]) == pytest.approx(10 ** (b["total_db"] / 10), rel=1e-9)
    assert "delay fraction" not in rows  # not searched here
    # the budget's designs are not the search's candidates
    assert all(c["design"] != b["fine"] for c in doc["candidates"])


def test_a_rerun_resumes_without_evaluating(searched, monkeypatch):
    d, doc = searched
    calls = []
    real = sw.metrics.evaluate_point
    monkeypatch.setattr(sw.metrics, "evaluate_point", lambda *a: calls.append(1) or real(*a))
    again = opt.optimize(FIELDS, out_dir=str(d / "out"), config_path=str(d / "start.toml"), workers=1, quiet=True)
    assert again["design"] == doc["design"] and not calls


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(fields=["coeff.nope"]), "--fields coeff.nope: not a field the optimizer searches"),
        (dict(fields=["fir.n_phases", "fir.n_phases"]), "--fields: fir.n_phases is listed twice"),
        (dict(min_rate_hz=300), "--min-rate-hz 300: must be one of 250, 500"),
        (dict(target="altera-cyclone"), "--target altera-cyclone: is not a known target (one of intel-agilex"),
        (dict(workers=0), "--workers 0: must be a whole number >= 1"),
        (dict(curve_steps=9), "--curve-steps 9: must be a whole number from 0 to 8"),
    ],
)
def test_bad_requests_are_refused_before_any_work(tmp_path, kw, msg):
    with pytest.raises(sw.SweepError, match=msg.replace("(", r"\(")):
        opt.optimize(out_dir=str(tmp_path / "out"), quiet=True, **kw)
    assert not (tmp_path / "out").exists()


def test_a_start_that_fails_is_refused_naming_what_fails(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO)
    (tmp_path / "c.toml").write_text("[coeff]\nreg_bits = 6\nreg_frac = 4\n")
    with pytest.raises(
        sw.SweepError, match=r"the start design \(coeff.reg_bits=6\) does not pass: .*against the limit"
    ):
        opt.optimize(["coeff.reg_bits"], out_dir=str(tmp_path / "out"), config_path=str(tmp_path / "c.toml"),
                     scenario_name=str(tmp_path / "s.toml"), workers=1, quiet=True)  # fmt: skip


def test_the_cli_refuses_an_unknown_field_in_one_line(tmp_path, capsys):
    assert main(["optimize", "--fields", "coeff.nope", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--fields coeff.nope" in err and "Traceback" not in err


def test_every_candidate_carries_its_answer_and_cost(searched):
    _, doc = searched
    assert len(doc["candidates"]) == doc["evaluations"]
    assert {c["result"] for c in doc["candidates"]} >= {"pass", "fail"}
    chosen = next(c for c in doc["candidates"] if c["design"] == doc["design"])
    assert chosen["result"] == "pass" and chosen["cost"] == doc["cost"]["array"]


def test_the_margin_table_holds_each_fields_evaluated_values(searched):
    _, doc = searched
    for f, rows in doc["curves"].items():
        values = [x["value"] for x in rows]
        assert doc["design"][f] in values and doc["proof"][f]["below"] in values and values == sorted(values)
        at = next(x for x in rows if x["value"] == doc["design"][f])
        assert at["result"] == "pass" and at["margin"] >= 0
        below = next(x for x in rows if x["value"] == doc["proof"][f]["below"])
        assert below["result"] == "fail" and below["margin"] < 0
    assert "## Margin against each field" in (Path(doc["files"]["report"])).read_text()


def test_curve_steps_add_the_values_above_each_chosen_one(searched):
    d, doc = searched
    again = opt.optimize(
        FIELDS, out_dir=str(d / "out"), config_path=str(d / "start.toml"), workers=2, quiet=True, curve_steps=2
    )
    assert again["design"] == doc["design"]
    for f, rows in again["curves"].items():
        lad, values = again["ladders"][f], [x["value"] for x in rows]
        i = lad.index(again["design"][f])
        assert set(lad[i + 1 : i + 3]) <= set(values), (f, values)
