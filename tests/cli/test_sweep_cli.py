"""ifproc sweep end to end on small real scenarios: honest answers, the input simulated once, resume,
SIGTERM, Dask.

TINY: the default scenario reduced to 8 antennas, one pol, 0.5 ms, with 10 kHz coefficient epochs;
a point costs a few tenths of a second.  The full array is for make bench and docs/sweep.md."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import host.leo.simulate
from host import sweep as sw
from ifproc.cli import main

TINY = {"window_ms": 0.4, "settle_ms": 0.1, "coeff_period_samples": 10300}
REG = {"coeff.reg_bits": [8, 10, 18]}


class Counter:
    """Counts host.leo.simulate.simulate calls (this process)."""

    def __init__(self, mp):
        self.calls = 0
        real = host.leo.simulate.simulate

        def counted(*a, **k):
            self.calls += 1
            return real(*a, **k)

        mp.setattr(host.leo.simulate, "simulate", counted)


@pytest.fixture(scope="module")
def reg_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    with pytest.MonkeyPatch.context() as mp:
        sims = Counter(mp)
        res = sw.sweep(REG, out_dir=str(out), scenario=TINY, workers=1, quiet=True)
    return out, res, sims.calls


def metrics_of(res) -> dict:
    return {r["key"]: r["metrics"] for r in res["records"]}


def test_input_simulated_once_per_sweep_and_resume_does_no_work(reg_sweep, monkeypatch):
    out, res, calls = reg_sweep
    assert calls == 1  # three points and their wide-width reference read one cached input
    assert len(list((out / "inputs").glob("adc-*.json"))) == 1 and len(list((out / "refs").glob("ref-*.json"))) == 1
    sims = Counter(monkeypatch)
    evaluated = []
    real = sw.metrics.evaluate_point
    monkeypatch.setattr(sw.metrics, "evaluate_point", lambda *a: evaluated.append(1) or real(*a))
    again = sw.sweep(REG, out_dir=str(out), scenario=TINY, workers=1, quiet=True)
    assert sims.calls == 0 and not evaluated
    assert metrics_of(again) == metrics_of(res)


def test_floor_limited_null_passes_when_the_floor_meets_the_limit_else_is_unresolved(reg_sweep, capsys):
    _, res, _ = reg_sweep
    by = {r["params"]["coeff.reg_bits"]: r for r in res["records"]}
    m18 = by[18]["metrics"]
    # 18 bits: the residual is below the 0.4 ms window's noise floor; the figure quoted is that floor
    assert m18["null_floor_limited"] and m18["null_depth_db"] == m18["null_floor_db"]
    assert m18["null_re_max_db"] == m18["null_re_max_floor_db"]  # the same floor, re beam max
    # The floor is an upper bound: below -50 it proves the pass; below a stricter limit it cannot.
    assert sw.judge.check(by[18], res["thresholds"])["null_db"] == "pass"
    strict = sw.judge.parse_thresholds([f"null_db={m18['null_re_max_db'] - 1:.1f}"])
    c = sw.judge.check(by[18], strict)
    assert c["null_db"] == "unresolved" and sw.judge.status(c) == "unresolved"
    assert by[8]["metrics"]["null_re_max_db"] > -50 and not by[10]["metrics"]["null_floor_limited"]
    mins = res["minimum"]["coeff.reg_bits"]
    assert mins["value"] == 10 and mins["statuses"] == {"8": "fail", "10": "pass", "18": "pass"}
    text = sw.report.table(res["records"], ["coeff.reg_bits"], strict)
    assert f"<={m18['null_re_max_db']:.1f} (floor)" in text and "unresolved: null_db" in text
    # the paper's reference sits below the rejection by the un-nulled sidelobe level (8 antennas)
    assert all(r["metrics"]["null_re_max_db"] < r["metrics"]["null_depth_db"] - 3 for r in res["records"])


def test_coefficient_errors_halve_per_bit(reg_sweep):
    # a0/b0 rounding errors scale with the LSB 2**-(reg_bits-2); coeff.out (2**-16) and the float model
    # (~1e-7) are far below at 8 and 10 bits.  The RMS comes from ~16 columns x 2 components x 5 epochs
    # ~ 160 independent roundings: relative standard error ~ 1/sqrt(2*160) ~ 6 % per RMS, ~8 % on the
    # ratio of two; 4 sigma on the 2-bit ratio of 4 gives a per-bit factor in [1.64, 2.3]: allow [1.6, 2.5].
    _, res, _ = reg_sweep
    m = {r["params"]["coeff.reg_bits"]: r["metrics"] for r in res["records"]}
    for k in ("phase_rms_deg", "amp_rms_pct"):
        per_bit = (m[8][k] / m[10][k]) ** 0.5
        assert 1.6 <= per_bit <= 2.5, (k, per_bit)
    # the delay grid: 1/32 phase rounding is at most 1/64 sample, plus the register LSB 2**-16
    assert m[18]["delay_max_samples"] <= 1 / 64 + 2**-16 + 1e-9
    assert m[8]["snr_db"] < m[18]["snr_db"] and m[18]["snr_db"] > 40 and m[18]["sat_datapath"] == 0


def test_outputs_carry_every_width_requirement_and_version(reg_sweep):
    out, res, _ = reg_sweep
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["code_version"] == sw.code_version() and doc["plan"]["antennas"] == list(res["plan"].antennas)
    assert doc["plan"]["scenario"]["window_ms"] == 0.4 and doc["thresholds"]["snr_db"] == 40
    assert "8-bit ADC" in doc["requirements"]["snr_db"]["why"]
    assert [p["config"]["coeff"]["reg_bits"] for p in doc["points"]] == [8, 10, 18]
    assert doc["points"][0]["checks"]["null_db"] == "fail" and doc["points"][2]["result"] == "pass"
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [r["coeff.reg_bits"] for r in rows] == ["8", "10", "18"]
    for col in ("coeff.slope_bits", "fir.out.bits", "beam.frac", "coeff_rate_hz", "code_version"):
        assert col in rows[0]
    assert {k for k in rows[0] if k.startswith("pass_")} == {f"pass_{k}" for k in sw.REQUIREMENTS}
    assert rows[2]["pass_null_db"] == "pass" and rows[0]["pass_null_db"] == "fail" and rows[1]["result"] == "pass"
    assert (out / "sweep_coeff_reg_bits.png").stat().st_size > 10_000


def test_resume_after_an_interruption_mid_line(reg_sweep, tmp_path, monkeypatch):
    out, res, _ = reg_sweep
    lines = (out / "points.jsonl").read_text().splitlines()
    d = tmp_path / "resume"
    shutil.copytree(out / "inputs", d / "inputs")
    (d / "points.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:30])  # cut mid-line
    sims = Counter(monkeypatch)
    again = sw.sweep(REG, out_dir=str(d), scenario=TINY, workers=1, quiet=True)
    assert sims.calls == 0 and metrics_of(again) == metrics_of(res)  # bit-exact: equal figures, ==
    assert len(sw.store.Store(d).done()) == 3


def test_a_null_the_ideal_weights_miss_is_refused_before_simulating(tmp_path, monkeypatch):
    sims = Counter(monkeypatch)
    with pytest.raises(sw.SweepError, match=r"null_db=-120: the ideal weights .* only -\d+\.\d dB re beam max"):
        sw.sweep(REG, out_dir=str(tmp_path), scenario=TINY, thresholds=["null_db=-120"], quiet=True)
    with pytest.raises(sw.SweepError, match=r"null_rejection_db=-100: the ideal .* only -\d+\.\d dB re nulling off"):
        sw.sweep(REG, out_dir=str(tmp_path), scenario=TINY, thresholds=["null_rejection_db=-100"], quiet=True)
    assert sims.calls == 0 and not (tmp_path / "points.jsonl").exists()
    res = sw.sweep(
        {"coeff.reg_bits": [8, 12]}, out_dir=str(tmp_path), scenario=TINY, workers=1, quiet=True,
        thresholds=["null_db=off", "null_loss_db=3"],
    )  # fmt: skip
    m = {r["params"]["coeff.reg_bits"]: r["metrics"] for r in res["records"]}
    assert m[8]["null_loss_db"] == m[8]["null_re_max_db"] - m[8]["float_null_re_max_db"] > 3  # 8 bits: the null is lost
    assert res["minimum"]["coeff.reg_bits"]["statuses"]["8"] == "fail"


def test_confirmation_point_of_a_grid(tmp_path):
    res = sw.sweep(
        {"coeff.reg_bits": [10, 18], "fir.n_phases": [4, 32]},
        out_dir=str(tmp_path),
        scenario=TINY,
        thresholds={"null_db": "off"},
        workers=1,
        quiet=True,
    )
    mins = {n: m["value"] for n, m in res["minimum"].items()}
    assert mins == {"coeff.reg_bits": 10, "fir.n_phases": 32}  # 4 phases: 1/8-sample rounding > 0.1 sample
    conf = res["confirmation"]
    assert conf["params"] == mins and sw.judge.status(sw.judge.check(conf, res["thresholds"])) == "pass"
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert doc["confirmation"]["result"] == "pass" and doc["confirmation"]["params"] == mins


def test_fit_and_null_design_sweep_each_on_its_own_ideal_weights(tmp_path, capsys):
    """A grid over the host's fit (from the file, a name in any case) and the null design (a number on the
    command line): one ADC input, one float model per null design, one reference per point."""
    toml = tmp_path / "s.toml"
    toml.write_text(
        '[sweep.params]\nhost.fit = ["endpoint", "MINIMAX"]\n[sweep.scenario]\n'
        + "".join(f"{k} = {v}\n" for k, v in TINY.items())
    )
    out = tmp_path / "o"
    argv = ["sweep", "--toml", str(toml), "--param", "null.depth_db=30,60", "--out", str(out), "--workers", "1"]
    assert main(argv) == 0
    text = capsys.readouterr().out  # the design the ideal weights miss is a warning, not a refusal
    assert "null design depth_db = 30.0): the points of this null design cannot pass" in text
    cached = (("inputs", "adc"), ("inputs", "ideal"), ("refs", "ref"))
    assert [len(list((out / d).glob(f"{k}-*.json"))) for d, k in cached] == [1, 2, 4]
    doc = json.loads((out / "sweep.json").read_text())
    m = {(p["params"]["host.fit"], p["params"]["null.depth_db"]): p["metrics"] for p in doc["points"]}
    assert doc["points"][-1]["scenario"] == {"coeff_fit": "minimax", "depth_db": 60.0}
    # the ideal weights are the null design's (measured -49.8 and -81.4 dB re beam max), whatever the fit
    for fit in ("endpoint", "minimax"):
        assert m[fit, 30.0]["float_null_re_max_db"] > m[fit, 60.0]["float_null_re_max_db"] + 20
    assert m["endpoint", 30.0]["float_null_re_max_db"] == m["minimax", 30.0]["float_null_re_max_db"]
    # the fit changes the registers: the deep design's weights move fast, the minimax line follows them
    # closer than the endpoint line (measured 0.22 % and 0.27 %)
    assert m["minimax", 60.0]["amp_max_pct"] < 0.9 * m["endpoint", 60.0]["amp_max_pct"]
    # 60 dB: below the window's noise floor, whose upper bound meets -50: a pass
    assert doc["minimum"]["null.depth_db"]["statuses"] == {"30.0": "fail", "60.0": "pass"}
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [(r["host.fit"], r["null.depth_db"]) for r in rows][:2] == [("endpoint", "30.0"), ("endpoint", "60.0")]
    assert (out / "sweep_host_fit.png").stat().st_size > 10_000


@pytest.mark.slow  # the reduced default with a 2 ms window, 6 points (~10 s)
def test_slopes_and_rates_on_the_reduced_default_warn_and_flag(tmp_path, capsys):
    args = ["sweep", "--param", "coeff.slope_bits=4,8,18", "--param", "rates.coeff_rate_hz=1000,2000"]
    assert main([*args, "--out", str(tmp_path), "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "window lengthened from 1 ms to 2 ms" in text
    assert "warning: coeff.slope_bits: no figure changes" in text and "cannot judge rates.coeff_rate_hz" in text
    doc = json.loads((tmp_path / "sweep.json").read_text())
    for name in ("coeff.slope_bits", "rates.coeff_rate_hz"):
        assert "unexercised" in [f["flag"] for f in doc["minimum"][name]["flags"]]
    four = [p for p in doc["points"] if p["params"]["coeff.slope_bits"] == 4]
    # 4-bit slopes clip register loads: the point fails although every figure is within its limit
    assert all(p["metrics"]["sat_registers"] > 0 and p["checks"]["register_saturations"] == "fail" for p in four)
    assert all(p["result"] == "fail" and p["checks"]["null_db"] == "pass" for p in four)
    assert doc["minimum"]["rates.coeff_rate_hz"]["rate_hz"] == 1000.0
    assert "lowest passing update rate: 1000 Hz" in text


@pytest.mark.parametrize(
    ("args", "msg"),
    [
        (["--param", "coeff.reg_bitz=8:12"], "--param coeff.reg_bitz: unknown parameter"),
        (["--param", "coeff.reg_bits=12:8"], "--param coeff.reg_bits=12:8: a range start:stop:step needs"),
        (["--param", "coeff.reg_bits"], "--param coeff.reg_bits: expected NAME=VALUES"),
        (["--param", "rates.coeff_rate_hz=333"], "rates.coeff_rate_hz = 333: 103000000 / 333 is not a whole"),
        (["--antennas", "outer:x"], "--antennas outer:x: expected all, N or outer:N"),
        (["--antennas", "43"], r"--antennas 43: N = 43 must be in [1, 42]"),
        (["--pols", "Q"], "--pols Q: expected X, Y or X,Y"),
        (["--seeds", "0"], "--seeds 0: must be a whole number in [1, 16]"),
        (["--ms", "0.05"], "--ms"),
        (["--require", "phase=1"], "--require phase: unknown requirement"),
        (["--require", "snr_db=loud"], "--require snr_db=loud: not a number"),
        (["--scenario", "rtl"], "--scenario rtl: kind 'tone'"),
        (["--workers", "0"], "--workers 0: must be a whole number >= 1"),
        (["--param", "rates.coeff_rate_hz=250", "--ms", "2.1"], "--ms 2.1: the 2 ms window holds 0.5 update"),
    ],
)
def test_bad_input_is_one_clear_line(args, msg, tmp_path, capsys):
    argv = ["sweep", *(["--param", "coeff.reg_bits=18"] if "--param" not in args else []), *args]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ifproc sweep: error: ") and msg in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_is_one_clear_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sw.execute, "SCHEDULER_TIMEOUT_S", 1)
    argv = ["sweep", "--param", "coeff.reg_bits=18", "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--scheduler tcp://127.0.0.1:1: cannot connect" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # refused before any work


def test_bad_files_are_named(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert main(["sweep", "--param", "coeff.reg_bits=18", "--out", str(tmp_path / "file")]) == 2
    assert "--out " + str(tmp_path / "file") + ": exists and is not a directory" in capsys.readouterr().err
    (tmp_path / "topo.toml").write_text("[topology]\nn_antennas = 4\n")
    (tmp_path / "s.toml").write_text("[sweep]\nparamz = 1\n")
    (tmp_path / "sc.toml").write_text("[sweep.params]\ncoeff.reg_bits = [18]\n[sweep.scenario]\nwindow = 1.0\n")
    for argv, msg in (
        (["--param", "coeff.reg_bits=18", "--config", str(tmp_path / "topo.toml")], r"[topology] is set by the sweep"),
        (["--toml", str(tmp_path / "s.toml")], "unknown key sweep.paramz"),
        (["--toml", str(tmp_path / "sc.toml")], "[sweep.scenario]: unknown key 'window'"),
        (["--toml", str(tmp_path / "none.toml")], "none.toml: cannot read"),
    ):
        assert main(["sweep", *argv, "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, err


def _descendants(pid: int) -> set[int]:
    kids: dict[int, list[int]] = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(p.name))
    out, todo = set(), [pid]
    while todo:
        for k in kids.get(todo.pop(), []):
            out.add(k)
            todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow  # starts two worker processes (~10 s)
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_stops_every_worker_and_the_sweep_resumes(reg_sweep, tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(
        "[sweep.params]\ncoeff.reg_bits = [8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18]\n[sweep.scenario]\n"
        + "".join(f"{k} = {v}\n" for k, v in TINY.items())
    )
    cmd = [sys.executable, "-m", "ifproc.cli", "sweep", "--toml", str(toml), "--out", str(tmp_path / "o")]
    proc = subprocess.Popen([*cmd, "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = tmp_path / "o" / "points.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and not (log.exists() and log.read_text().count("\n") >= 1):
        time.sleep(0.05)
    workers = _descendants(proc.pid)
    assert len(workers) >= 2, "the local workers did not start"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "interrupted (SIGTERM): every worker stopped" in err and "Traceback" not in err
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not [p for p in workers if _alive(p)], "orphaned workers"
    finished = log.read_text().count("\n")
    assert 1 <= finished < 11
    # the same command again finishes the rest; the figures equal an uninterrupted run's, bit for bit
    done = subprocess.run([*cmd, "--workers", "1"], capture_output=True, text=True, timeout=300, env=os.environ)
    assert done.returncode == 0, done.stderr
    resumed = {json.loads(x)["key"]: json.loads(x)["metrics"] for x in log.read_text().splitlines() if x}
    assert len(resumed) == 11
    _, res, _ = reg_sweep
    for key, m in metrics_of(res).items():
        assert resumed[key] == m


def _count_simulations():
    import host.leo.simulate

    if not hasattr(host.leo.simulate.simulate, "calls"):
        real = host.leo.simulate.simulate

        def counted(*a, **k):
            counted.calls += 1
            return real(*a, **k)

        counted.calls = 0
        host.leo.simulate.simulate = counted


def _simulations() -> int:
    import host.leo.simulate

    return getattr(host.leo.simulate.simulate, "calls", 0)


@pytest.mark.slow  # starts a two-worker dask cluster (~15 s)
def test_dask_workers_share_the_cached_input(reg_sweep, tmp_path, monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the test's helpers travel by value
    _, res, _ = reg_sweep
    here = Counter(monkeypatch)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1"
        ) as cl,
        distributed.Client(cl) as client,
    ):
        client.run(_count_simulations)
        far = sw.sweep(REG, out_dir=str(tmp_path), scenario=TINY, scheduler=cl.scheduler_address, quiet=True)
        assert sum(client.run(_simulations).values()) == 1 and here.calls == 0  # one worker simulated, once
        again = sw.sweep(REG, out_dir=str(tmp_path), scenario=TINY, scheduler=cl.scheduler_address, quiet=True)
        assert sum(client.run(_simulations).values()) == 1  # the resumed sweep simulated nothing
    assert metrics_of(far) == metrics_of(res) == metrics_of(again)  # the workers' figures are the local ones
