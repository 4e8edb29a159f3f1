"""The sweep's resume log: every record signed and checked on reading; a damaged one is named by
line, set aside in points.damaged.jsonl and its point computed again (docs/sweep.md, the output
directory).  One case per kind of damage, on a copy of one small sweep's log."""

from __future__ import annotations

import json
import shutil

import pytest

from host import sweep as sw
from host.sweep import metrics
from host.sweep.store import DAMAGED_LOG, Store, sign

TINY = {"window_ms": 0.4, "settle_ms": 0.1, "coeff_period_samples": 10300}
GRID = {"coeff.reg_bits": [8, 18]}


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A finished sweep of two points: its directory and records."""
    out = tmp_path_factory.mktemp("sweep")
    res = sw.sweep(GRID, out_dir=str(out), scenario=TINY, workers=1, quiet=True)
    return out, res["records"]


def _edit(field: str, value):
    """An edit of the first record: set (or with value None, delete) a dotted field, keep the signature."""

    def apply(rec: dict) -> bytes:
        *path, last = field.split(".")
        node = rec
        for k in path:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if value is None:
            del node[last]
        else:
            node[last] = value
        return json.dumps(rec).encode()

    return apply


CASES = [
    pytest.param(
        lambda rec: b'{"key": "' + rec["key"].encode() + b'", "x": "\xe9"}', "not UTF-8 text (byte 0xe9)", id="latin-1"
    ),
    pytest.param(lambda rec: json.dumps(rec).encode()[:200], "not a complete JSON record (cut short", id="cut-short"),
    pytest.param(lambda rec: b"[1, 2]", "not a point record (no 'key')", id="not-a-record"),
    pytest.param(_edit("spread", None), "spread: missing", id="field-missing"),
    pytest.param(_edit("metrics.snr_db", None), "metrics.snr_db: missing", id="figure-missing"),
    pytest.param(_edit("metrics.phase_max_deg", 1e9), "its signature does not match its content", id="figure-edited"),
    pytest.param(
        _edit("metrics.phase_max_deg", -1.0), "metrics.phase_max_deg: -1.0 must be a finite number >= 0", id="negative"
    ),
    pytest.param(
        _edit("metrics.sat_datapath", 0.5), "metrics.sat_datapath: 0.5 must be an integer >= 0", id="count-float"
    ),
    pytest.param(
        _edit("realizations.0.seed", "1"), "realizations[0].seed: '1' must be an integer >= 0", id="seed-string"
    ),
    pytest.param(
        _edit("config.adc.bits", 99), "config: adc.bits: 99 must be an integer in [2, 32]", id="config-invalid"
    ),
    pytest.param(_edit("sig", None), "no signature (edited, or written by another version)", id="unsigned"),
]


@pytest.mark.parametrize("damage, why", CASES)
def test_a_damaged_record_is_named_by_line_set_aside_and_recomputed(damage, why, swept, tmp_path, capsys, monkeypatch):
    out, records = swept
    d = tmp_path / "resume"
    shutil.copytree(out / "inputs", d / "inputs")
    shutil.copytree(out / "refs", d / "refs")
    lines = (out / "points.jsonl").read_bytes().splitlines()
    bad = damage(json.loads(lines[0]))
    (d / "points.jsonl").write_bytes(lines[1] + b"\n" + bad + b"\n")  # the damaged record on line 2
    evaluated = []
    real = metrics.evaluate_point
    monkeypatch.setattr(metrics, "evaluate_point", lambda *a: evaluated.append(a[1].key) or real(*a))
    again = sw.sweep(GRID, out_dir=str(d), scenario=TINY, workers=1)
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("Warp ")]
    assert len(err) == 1 and err[0].startswith(f"ifproc sweep: warning: {d / 'points.jsonl'}:2: "), err
    assert why in err[0], err
    assert f"moved to {d / DAMAGED_LOG}, its point is computed again" in err[0]
    assert evaluated == [records[0]["key"]]  # that point alone, computed again
    assert [r["metrics"] for r in again["records"]] == [r["metrics"] for r in records]  # bit-exact
    assert (d / DAMAGED_LOG).read_bytes() == bad + b"\n"  # kept as it was
    assert len(Store(d).done(metrics.check_record)) == 2  # the log is whole again: nothing more to say
    sw.sweep(GRID, out_dir=str(d), scenario=TINY, workers=1)
    assert "warning" not in capsys.readouterr().err and len(evaluated) == 1


def test_every_record_is_signed_and_passes_its_own_checks(swept):
    out, records = swept
    logged = [json.loads(x) for x in (out / "points.jsonl").read_text().splitlines()]
    assert [r["sig"] for r in logged] == [sign({k: v for k, v in r.items() if k != "sig"})["sig"] for r in logged]
    for r in logged:
        metrics.check_record(r)
    assert {k: v for k, v in logged[0].items() if k != "sig"} == records[0]


def test_many_damaged_lines_are_said_in_a_few(swept, tmp_path):
    out, _ = swept
    (tmp_path / "points.jsonl").write_bytes(b"x\n" * 8 + (out / "points.jsonl").read_bytes())
    said = []
    assert len(Store(tmp_path).done(metrics.check_record, said.append)) == 2
    assert (
        len(said) == 6
        and said[-1] == f"{tmp_path / 'points.jsonl'}: 3 more damaged lines moved to {tmp_path / DAMAGED_LOG}"
    )
    assert (tmp_path / DAMAGED_LOG).read_bytes() == b"x\n" * 8
