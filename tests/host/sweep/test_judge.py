"""host.sweep.judge on hand-made records: pass / fail / unresolved, the minimum rule and its flags."""

from __future__ import annotations

import pytest

from host.sweep import judge

FS_OUT = 103_000_000
GOOD = {
    "phase_max_deg": 0.1,
    "amp_max_pct": 0.1,
    "delay_max_samples": 0.02,
    "snr_db": 50.0,
    "null_re_max_db": -55.0,
    "null_depth_db": -40.0,
    "null_floor_limited": False,
    "sat_datapath": 0,
    "sat_registers": 0,
}


def rec(params: dict, *per: dict) -> dict:
    ms = [{**GOOD, **m} for m in (per or ({},))]
    return {"params": params, "realizations": [{"metrics": m} for m in ms], "metrics": ms[0]}


TH = judge.parse_thresholds([])


def test_defaults_fail_saturations_and_need_snr():
    assert TH == {
        "phase_deg": 1.0,
        "amp_pct": 1.0,
        "null_db": -50.0,
        "null_rejection_db": None,
        "delay_samples": 0.1,
        "null_loss_db": None,
        "snr_db": 40.0,
        "saturations": 0,
        "register_saturations": 0,
    }
    assert judge.status(judge.check(rec({}, {"sat_registers": 18}), TH)) == "fail"
    assert judge.check(rec({}, {"sat_datapath": 1}), TH)["saturations"] == "fail"
    assert judge.check(rec({}, {"snr_db": 20.8}), TH)["snr_db"] == "fail"
    allowed = judge.parse_thresholds(["register_saturations=off"])
    assert judge.status(judge.check(rec({}, {"sat_registers": 18}), allowed)) == "pass"


def test_floor_limited_null_is_unresolved_and_worst_realization_counts():
    c = judge.check(rec({}, {"null_re_max_db": -45.0, "null_floor_limited": True}), TH)
    assert c["null_db"] == "unresolved" and judge.status(c) == "unresolved"
    two = rec({}, {}, {"null_re_max_db": -45.0})  # one realization of two fails
    assert judge.check(two, TH)["null_db"] == "fail"


def test_null_db_is_re_beam_max_and_the_rejection_is_its_own_requirement():
    """The paper's null (re the synthetic beam maximum) and the rejection (re the un-nulled beam) are
    two requirements on two figures: a null 55 dB below the beam maximum passes null_db although the
    nulling adds only 40 dB to the un-nulled sidelobe (-15 dB re max on the ATA-42)."""
    assert judge.REQUIREMENTS["null_db"].metric == "null_re_max_db"
    assert judge.REQUIREMENTS["null_rejection_db"].metric == "null_depth_db"
    assert "re beam max" in judge.REQUIREMENTS["null_db"].why
    assert judge.check(rec({}), TH)["null_db"] == "pass" and "null_rejection_db" not in judge.check(rec({}), TH)
    strict = judge.parse_thresholds(["null_rejection_db=-50"])
    c = judge.check(rec({}), strict)
    assert c["null_db"] == "pass" and c["null_rejection_db"] == "fail"
    # Below the noise floor a figure is the floor, an upper bound: a floor that meets the limit
    # proves a pass (-55 <= -50), one that does not leaves it unresolved (-40 > -50).
    floor = judge.check(rec({}, {"null_floor_limited": True}), strict)
    assert floor["null_db"] == "pass" and floor["null_rejection_db"] == "unresolved"


def test_null_loss_against_the_ideal_weights():
    th = judge.parse_thresholds(["null_db=off", "null_loss_db=1"])
    assert judge.check(rec({}, {"null_loss_db": 0.4}), th)["null_loss_db"] == "pass"
    assert judge.check(rec({}, {"null_loss_db": 2.5}), th)["null_loss_db"] == "fail"
    floor = {"null_loss_db": 1.5, "null_floor_limited": True}  # an upper bound above the limit: unmeasured
    assert judge.check(rec({}, floor), th)["null_loss_db"] == "unresolved"


def line(values, per_value, name="coeff.reg_bits"):
    return [rec({name: v}, per_value.get(v, {})) for v in values]


def test_minimum_is_the_coarsest_value_with_no_finer_failure():
    fail = {"amp_max_pct": 2.0}
    m = judge.minimum(line([8, 10, 12, 14], {8: fail}), {"coeff.reg_bits": [8, 10, 12, 14]}, TH, {}, FS_OUT)
    assert m["coeff.reg_bits"]["value"] == 10 and [f["flag"] for f in m["coeff.reg_bits"]["flags"]] == ["step"]
    assert "8 fails and 10 passes" in m["coeff.reg_bits"]["flags"][0]["text"]  # 9 was not swept
    m = judge.minimum(line([8, 9, 10], {8: fail}), {"coeff.reg_bits": [8, 9, 10]}, TH, {}, FS_OUT)
    assert m["coeff.reg_bits"]["value"] == 9 and m["coeff.reg_bits"]["flags"] == []  # no value between
    # the widest value fails: no minimum, although narrower ones pass ... and the flags say why
    m = judge.minimum(line([8, 10, 12], {12: fail}), {"coeff.reg_bits": [8, 10, 12]}, TH, {}, FS_OUT)["coeff.reg_bits"]
    assert m["value"] is None and m["flags"][0]["flag"] == "none"
    assert m["flags"][0]["text"].startswith("the finer value 12 fails although 8, 10 pass: not monotone")
    # passes, fails, passes: the minimum is above the failure, and the coarse pass is flagged
    m = judge.minimum(line([8, 10, 12], {10: fail}), {"coeff.reg_bits": [8, 10, 12]}, TH, {}, FS_OUT)["coeff.reg_bits"]
    assert m["value"] == 12 and [f["flag"] for f in m["flags"]] == ["finest_only", "not_monotone", "not_improving"]


def test_minimum_flags_edge_unresolved_and_no_effect():
    floor = {"null_re_max_db": -45.0, "null_floor_limited": True}
    vals = [10, 12, 14]
    m = judge.minimum(line(vals, {14: floor}), {"coeff.reg_bits": vals}, TH, {}, FS_OUT)["coeff.reg_bits"]
    flags = [f["flag"] for f in m["flags"]]
    assert m["value"] == 10 and flags[:2] == ["edge", "unresolved_finer"]
    assert m["statuses"] == {"10": "pass", "12": "pass", "14": "unresolved"}
    m = judge.minimum(line(vals, {}), {"coeff.reg_bits": vals}, TH, {}, FS_OUT)["coeff.reg_bits"]
    assert [f["flag"] for f in m["flags"]] == ["edge", "unexercised"]  # identical figures
    assert "cannot judge coeff.reg_bits" in m["flags"][1]["text"]
    # a value that fails on a figure exercises the parameter, even where the passing ones agree
    sat = {"sat_registers": 600, "phase_max_deg": 2.0}
    m = judge.minimum(line(vals, {10: sat}), {"coeff.reg_bits": vals}, TH, {}, FS_OUT)["coeff.reg_bits"]
    assert m["value"] == 12 and "unexercised" not in [f["flag"] for f in m["flags"]]
    only_sat = {"sat_registers": 48}  # ... but one that fails on clipped loads alone does not
    m = judge.minimum(line(vals, {10: only_sat}), {"coeff.reg_bits": vals}, TH, {}, FS_OUT)["coeff.reg_bits"]
    assert "unexercised" in [f["flag"] for f in m["flags"]]
    all_floor = judge.minimum(line(vals, dict.fromkeys(vals, floor)), {"coeff.reg_bits": vals}, TH, {}, FS_OUT)
    assert "every value is unresolved" in all_floor["coeff.reg_bits"]["flags"][0]["text"]
    mixed = judge.minimum(line(vals, {10: {"snr_db": 20.0}, 12: floor, 14: floor}), {"coeff.reg_bits": vals}, TH, {},
                          FS_OUT)["coeff.reg_bits"]  # fmt: skip
    assert mixed["flags"][0]["text"].startswith("no swept value passes; 12, 14 unresolved")


def test_rate_minimum_and_knee_in_hz():
    name = "rates.coeff_rate_hz"
    vals = [250, 500, 1000, 2000, 4000]
    null = {250: -35.0, 500: -41.5, 1000: -50.1, 2000: -50.2, 4000: -52.0}
    recs = [rec({name: v}, {"null_re_max_db": null[v], "phase_max_deg": 2.0 if v <= 1000 else 0.5}) for v in vals]
    m = judge.minimum(recs, {name: vals}, TH, {}, FS_OUT)[name]
    assert m["value"] == 2000 and m["rate_hz"] == 2000.0 and [f["flag"] for f in m["flags"]] == ["step"]
    assert "the minimum lies in (1000, 2000]" in m["flags"][0]["text"]
    assert m["knee"] == 1000 and m["knee_hz"] == 1000.0  # -50.1 is within 3 dB of -52.0; -41.5 is not
    per = "rates.coeff_period_samples"
    recs = [rec({per: FS_OUT // v}, {"null_re_max_db": null[v]}) for v in vals]
    m = judge.minimum(recs, {per: [FS_OUT // v for v in vals]}, TH, {}, FS_OUT)[per]
    assert m["value"] == FS_OUT // 1000 and m["rate_hz"] == 1000.0  # finer is the smaller period


def test_only_the_finest_passing_says_where_the_minimum_lies():
    vals = [1000, 2000, 4000]
    recs = [rec({"rates.coeff_rate_hz": v}, {} if v == 4000 else {"phase_max_deg": 1.5}) for v in vals]
    m = judge.minimum(recs, {"rates.coeff_rate_hz": vals}, TH, {}, FS_OUT)["rates.coeff_rate_hz"]
    assert m["value"] == 4000 and m["flags"][0]["flag"] == "finest_only"
    assert "the minimum lies in (2000, 4000]" in m["flags"][0]["text"]


@pytest.mark.parametrize("bad", ["NaN", "x", ""])
def test_bad_limits(bad):
    with pytest.raises(judge.SweepError, match="--require null_db="):
        judge.parse_thresholds([f"null_db={bad}"])


def test_a_missing_minimum_names_what_fails_and_what_else_moves_it():
    vals = [10, 12, 14]
    slow = {"phase_max_deg": 2.5}  # the update rate, not the width, is what fails
    m = judge.minimum(line(vals, dict.fromkeys(vals, slow)), {"coeff.reg_bits": vals}, TH, {}, FS_OUT)
    text = m["coeff.reg_bits"]["flags"][0]["text"]
    assert m["coeff.reg_bits"]["value"] is None
    assert "at the finest, coeff.reg_bits = 14, phase_deg (phase_max_deg 2.5 against the limit 1" in text
    assert "moved also by" in text and "rates.coeff_rate_hz" in text and "coeff.reg_bits," not in text
