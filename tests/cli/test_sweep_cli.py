"""ifproc sweep (host.sweep): validation before work, metrics, resume, CSV/JSON/PNG, the Dask path.

Tiny scenarios: 8 antennas, one pol, 0.5 ms, coefficient epochs of 10,300 samples (the 0.4 ms window
holds several whole epochs); a point costs well under a second."""

from __future__ import annotations

import json

import pytest

from host import sweep as sw
from ifproc.cli import main

TINY = {"window_ms": 0.4, "settle_ms": 0.1, "coeff_period_samples": 10300}


def test_unknown_parameter_and_bad_ranges_rejected(capsys):
    for arg, msg in (
        ("coeff.reg_bitz=8:12", "coeff.reg_bitz: unknown parameter"),
        ("coeff.reg_bits=12:8", "start <= stop"),
        ("coeff.reg_bits=8:x", "not a range"),
        ("coeff.reg_bits", "expected NAME=VALUES"),
    ):
        assert main(["sweep", "--param", arg, "--out", "/nonexistent/never"]) == 2
        assert msg in capsys.readouterr().err


def test_bad_grid_point_rejected_before_any_work(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(sw, "evaluate_point", lambda p: calls.append(p))
    # coeff.reg_bits=1 is outside Config's [2, 32]; the other points are fine, but nothing runs.
    with pytest.raises(sw.SweepError, match=r"point \(coeff.reg_bits=1, fir.n_phases=8\).*coeff.reg_bits"):
        sw.sweep({"coeff.reg_bits": [12, 1], "fir.n_phases": [8]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    # int64 safety: a 32-bit FIR output and 32-bit coefficients overflow the complex product.
    with pytest.raises(sw.SweepError, match=r"point \(fir.out.bits=32, coeff.out.bits=32\).*complex product"):
        sw.sweep({"fir.out.bits": [18, 32], "coeff.out.bits": [32]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    with pytest.raises(sw.SweepError, match=r"adc.bits 10 exceeds 8"):
        sw.sweep({"adc.bits": [8, 10]}, out_dir=str(tmp_path / "o"), scenario=TINY)
    with pytest.raises(sw.SweepError, match="unknown requirement"):
        sw.sweep({"adc.bits": [8]}, thresholds={"phase": 1}, out_dir=str(tmp_path / "o"), scenario=TINY)
    assert not calls and not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def reg_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    res = sw.sweep({"coeff.reg_bits": [8, 10, 18]}, out_dir=str(out), scenario=TINY, workers=1, quiet=True)
    return out, res


def test_phase_error_halves_per_coefficient_bit(reg_sweep):
    # a0/b0 (and, through reg_frac, a1/b1) rounding errors scale exactly with the LSB 2**-(reg_bits-2);
    # the coeff.out (2**-16) and the float model (~1e-7) are far below at 8 and 10 bits.  The RMS comes
    # from ~16 paths x 2 components x ~5 epochs ~ 160 independent register roundings: relative standard
    # error ~ 1/sqrt(2*160) ~ 6 % per RMS, ~8 % on the ratio of two; 4 sigma on the 2-bit ratio of 4
    # gives [2.7, 5.3], i.e. a per-bit factor in [1.64, 2.3].  We allow [1.6, 2.5].
    _, res = reg_sweep
    m = {r["params"]["coeff.reg_bits"]: r["metrics"] for r in res["records"]}
    per_bit = (m[8]["phase_rms_deg"] / m[10]["phase_rms_deg"]) ** 0.5
    assert 1.6 <= per_bit <= 2.5, per_bit
    per_bit_amp = (m[8]["amp_rms_pct"] / m[10]["amp_rms_pct"]) ** 0.5
    assert 1.6 <= per_bit_amp <= 2.5, per_bit_amp
    # the default 18 bits: far inside the paper's +-1 deg, +-1 %; delay within the phase grid's 1/64
    assert m[18]["phase_max_deg"] < 0.1 and m[18]["amp_max_pct"] < 0.2
    assert m[18]["delay_max_samples"] <= 1 / 64 + 2**-16 + 1e-9
    assert m[18]["null_depth_db"] < -50 and m[18]["snr_db"] > 40 and m[18]["sat_datapath"] == 0
    assert m[8]["snr_db"] < m[18]["snr_db"]
    assert res["minimum"]["coeff.reg_bits"] in (10, 18)


def test_outputs_written(reg_sweep):
    out, _res = reg_sweep
    for name in ("sweep.csv", "sweep.json", "sweep_coeff_reg_bits.png", "points.jsonl"):
        assert (out / name).stat().st_size > 0
    doc = json.loads((out / "sweep.json").read_text())
    assert len(doc["points"]) == 3 and doc["thresholds"]["phase_deg"] == 1.0
    assert (out / "sweep.csv").read_text().splitlines()[0].startswith("coeff.reg_bits,phase_max_deg")


def test_resume_skips_finished_points(reg_sweep, tmp_path, monkeypatch, capsys):
    out, res = reg_sweep
    lines = (out / "points.jsonl").read_text().splitlines()
    d = tmp_path / "resume"
    d.mkdir()
    (d / "points.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:30])  # interrupted mid-line
    done = []
    real = sw.evaluate_point
    monkeypatch.setattr(sw, "evaluate_point", lambda p: done.append(p.params) or real(p))
    res2 = sw.sweep({"coeff.reg_bits": [8, 10, 18]}, out_dir=str(d), scenario=TINY, workers=1, quiet=True)
    finished = {json.loads(x)["params"]["coeff.reg_bits"] for x in lines[:2]}
    assert done == [{"coeff.reg_bits": v} for v in (8, 10, 18) if v not in finished]
    assert [r["metrics"]["phase_max_deg"] for r in res2["records"]] == [
        r["metrics"]["phase_max_deg"] for r in res["records"]
    ]
    # a changed scenario is a different key: nothing is reused
    done.clear()
    sw.sweep({"coeff.reg_bits": [18]}, out_dir=str(d), scenario={**TINY, "seed": 2}, workers=1, quiet=True)
    assert done == [{"coeff.reg_bits": 18}]


def test_cli_table_and_minimum(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text(
        "[sweep.params]\nfir.n_phases = [4, 32]\n[sweep.scenario]\nwindow_ms = 0.4\nsettle_ms = 0.1\n"
        "coeff_period_samples = 10300\n"
    )
    assert (
        main(["sweep", "--toml", str(cfg), "--out", str(tmp_path / "o"), "--workers", "1", "--require", "null_db=off"])
        == 0
    )
    text = capsys.readouterr().out
    assert "minimum fir.n_phases: 32" in text and "delay_max_samples" in text
    rec = {r["params"]["fir.n_phases"]: r for r in json.loads((tmp_path / "o" / "sweep.json").read_text())["points"]}
    assert rec[4]["metrics"]["delay_max_samples"] > 0.1 and not rec[4]["pass"]  # 1/8-sample rounding


@pytest.mark.slow  # starts a two-process dask cluster
def test_dask_scheduler(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        res = sw.sweep(
            {"coeff.slope_shift": [11, 15]},
            out_dir=str(tmp_path),
            scenario=TINY,
            scheduler=cl.scheduler_address,
            quiet=True,
        )
    assert len(res["records"]) == 2 and len((tmp_path / "points.jsonl").read_text().splitlines()) == 2
    # the workers' figures equal a local run's (the emulator is bit-exact and the scenario seeded)
    pt = sw.build_points({"coeff.slope_shift": [15]}, scenario=TINY)[0]
    local = sw.evaluate_point(pt)
    far = next(r for r in res["records"] if r["key"] == pt.key)["metrics"]
    for k in ("phase_max_deg", "amp_rms_pct", "delay_max_samples", "snr_db", "null_depth_db"):
        assert far[k] == local[k], k
