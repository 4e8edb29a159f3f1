"""Requirements, pass/fail per point, and the minimum value per parameter with what limits it.

Each requirement gives one of three answers per point: ``pass``, ``fail``, or ``unresolved``: a
null whose residual lies below the noise floor of the window's DFT bins is not measured (the figure
is then the floor, an upper bound): it passes a null requirement when the floor itself meets the
limit, and is otherwise unresolved (it can neither pass nor fail); a longer window (``--ms``)
lowers the floor by 3 dB per doubling.  Over input realizations the worst answer
counts (fail, then unresolved, then pass).  A point passes when every requirement passes.

The minimum of a parameter P is read along P with the other parameters at their finest swept
values: the coarsest value that passes with no finer value failing (a finer unresolved value is
allowed, and flagged).  Flags say when it cannot be trusted as it stands (:func:`minimum`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from .metrics import figure_kind
from .params import PARAMS, RATE_PARAMS, SweepError


@dataclass(frozen=True)
class Requirement:
    """One requirement: ``metric <= limit`` (kind ``max``) or ``>=`` (``min``), with its reason."""

    metric: str
    kind: str
    default: float | None
    why: str


REQUIREMENTS = {
    "phase_deg": Requirement("phase_max_deg", "max", 1.0, "the paper: coefficient phase within +-1 deg"),
    "amp_pct": Requirement("amp_max_pct", "max", 1.0, "the paper: coefficient amplitude within +-1 %"),
    "null_db": Requirement(
        "null_re_max_db",
        "max",
        -50.0,
        "the paper (Fig. 2): nulls 50 dB below the synthetic beam maximum: the nulled beam's in-band "
        "response, dB re beam max",
    ),
    "null_rejection_db": Requirement(
        "null_depth_db",
        "max",
        None,
        "off by default: the nulled beam's in-band response re the un-nulled beam toward the LEO (dB re "
        "nulling off), stricter than null_db by the un-nulled sidelobe level (-15 dB re max on the ATA-42, "
        "-26 dB at 11.2 GHz on the ATA-350)",
    ),
    "delay_samples": Requirement("delay_max_samples", "max", 0.1, "the paper: delays within 0.1 sample"),
    "null_loss_db": Requirement(
        "null_loss_db",
        "max",
        None,
        "off by default: the null's loss against the ideal weights (float model) in the same window, dB "
        "(fixed point re beam max minus the float model's), for scenarios whose ideal weights miss null_db",
    ),
    "snr_db": Requirement(
        "snr_db",
        "min",
        40.0,
        "the datapath's own error at least 40 dB below the beam (1e-4 of its power): below the 8-bit "
        "ADC's quantization noise on the built-in scenarios' input levels (SQNR ~36 dB per antenna), so "
        "the widths add less noise than the ADC already does",
    ),
    "saturations": Requirement(
        "sat_datapath", "max", 0, "a saturated datapath word is a clipped signal: allowed only explicitly"
    ),
    "register_saturations": Requirement(
        "sat_registers", "max", 0, "a clipped register load is a wrong weight or delay: allowed only explicitly"
    ),
}
NULL_REQUIREMENTS = ("null_db", "null_rejection_db", "null_loss_db")  # unresolved below the noise floor
# The parameters that move each requirement's figure (for the text of a minimum that does not exist).
MOVED_BY = {
    "phase_deg": ("coeff.reg_bits", "coeff.slope_bits", "coeff.slope_shift", "coeff.out.bits", "rates.coeff_rate_hz"),
    "amp_pct": ("coeff.reg_bits", "coeff.slope_bits", "coeff.slope_shift", "coeff.out.bits", "rates.coeff_rate_hz"),
    "null_db": ("rates.coeff_rate_hz", "fir.n_phases", "coeff.reg_bits", "coeff.out.bits", "product.bits"),
    "null_rejection_db": ("rates.coeff_rate_hz", "fir.n_phases", "coeff.reg_bits", "coeff.out.bits", "product.bits"),
    "null_loss_db": ("rates.coeff_rate_hz", "fir.n_phases", "coeff.reg_bits", "coeff.out.bits", "product.bits"),
    "delay_samples": ("delay.frac_bits", "fir.n_phases"),
    "snr_db": ("fir.out.bits", "product.bits", "beam.bits", "fir.tap_bits", "coeff.out.bits"),
    "saturations": ("fir.out.bits", "product.bits", "beam.bits"),
    "register_saturations": ("coeff.reg_bits", "coeff.slope_bits"),
}
STATUS_ORDER = {"pass": 0, "unresolved": 1, "fail": 2}
# Figures compared for "no effect" and "does not improve": (metric, larger is worse, the requirement whose
# default limit scales its tolerance; None: a dB figure, absolute tolerance).  Scaled by the limit, not by
# the figure: a change of 0.02 % in a 0.05 % amplitude error is 40 % of it but nothing against a 1 % budget.
FIGURES = (
    ("phase_max_deg", True, "phase_deg"),
    ("amp_max_pct", True, "amp_pct"),
    ("delay_max_samples", True, "delay_samples"),
    ("snr_db", False, None),
    ("null_re_max_db", True, None),
)
NO_EFFECT_FRACTION = 0.1  # "no effect": every figure within 10 % of its requirement's default limit ...
NO_EFFECT_DB = 0.5  # ... and every dB figure within 0.5 dB, over the swept values
WORSE_FRACTION = 0.05  # "does not improve": a finer value worse by 5 % of the limit ...
WORSE_DB = 0.5  # ... or by 0.5 dB than a coarser one
KNEE_DB = 3.0  # the knee of an update-rate sweep: the lowest rate whose null is within 3 dB of the fastest's


def require_items(items: list[str]) -> dict[str, str]:
    """``--require NAME=LIMIT`` items as {name: limit text} (checked by :func:`parse_thresholds`)."""
    out = {}
    for it in items:
        if "=" not in it:
            raise SweepError(f"--require {it}: expected NAME=LIMIT or NAME=off (known: {', '.join(REQUIREMENTS)})")
        k, v = it.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def parse_thresholds(items: list[str] | dict | None, where: str = "--require ") -> dict:
    """Limits per requirement: the defaults of :data:`REQUIREMENTS`, then ``NAME=LIMIT`` items (``off`` drops one).

    `where` starts each error's name (``"FILE: sweep.thresholds."`` for a sweep file's table).

    Raises
    ------
    SweepError
        An unknown requirement, a limit that is not a number or ``off``, or one that its figure
        cannot reach: negative for an error (deg, %, samples), not a whole number >= 0 for a
        count (host.sweep.metrics.figure_kind).
    """
    th = {k: r.default for k, r in REQUIREMENTS.items()}
    pairs = list(items.items()) if isinstance(items, dict) else list(require_items(items or []).items())
    for k, v in pairs:
        k = k.strip()
        if k not in REQUIREMENTS:
            raise SweepError(f"{where}{k}: unknown requirement (known: {', '.join(REQUIREMENTS)})")
        if isinstance(v, str) and v.strip().lower() in ("none", "off"):
            th[k] = None
            continue
        try:
            if isinstance(v, bool):
                raise ValueError
            th[k] = float(v)
        except (TypeError, ValueError):
            raise SweepError(f"{where}{k}={v}: not a number (or 'off')") from None
        if th[k] != th[k] or th[k] in (float("inf"), float("-inf")):
            raise SweepError(f"{where}{k}={v}: not a finite number (or 'off')")
        kind = figure_kind(REQUIREMENTS[k].metric)
        if kind == "count":
            if th[k] < 0 or not th[k].is_integer():
                raise SweepError(f"{where}{k}={v}: must be a whole number >= 0 (a count of events)")
            th[k] = int(th[k])
        elif kind == "magnitude" and th[k] < 0:
            raise SweepError(f"{where}{k}={v}: must be >= 0 (a limit of an error's magnitude)")
    return th


def check_metrics(m: dict, thresholds: dict) -> dict[str, str]:
    """pass / fail / unresolved per active requirement, for one realization's figures."""
    out = {}
    for name, limit in thresholds.items():
        if limit is None:
            continue
        req = REQUIREMENTS[name]
        v = m[req.metric]
        ok = v <= limit if req.kind == "max" else v >= limit
        # Below the floor the null figure is the floor, an upper bound: it proves a pass, not a fail.
        unmeasured = name in NULL_REQUIREMENTS and m["null_floor_limited"]
        out[name] = "pass" if ok else "unresolved" if unmeasured else "fail"
    return out


def check(record: dict, thresholds: dict) -> dict[str, str]:
    """Per requirement, the worst answer over the point's realizations."""
    per = [check_metrics(r["metrics"], thresholds) for r in record["realizations"]]
    return {k: max((c[k] for c in per), key=STATUS_ORDER.__getitem__) for k in per[0]}


def status(checks: dict[str, str]) -> str:
    """The point's answer: the worst of its requirements' (pass when none is active)."""
    return max(checks.values(), key=STATUS_ORDER.__getitem__, default="pass")


def finest(params: dict[str, list[int]], name: str) -> int:
    return max(params[name], key=PARAMS[name].rank)


def along(records: list[dict], params: dict[str, list[int]], name: str) -> list[dict]:
    """The records along `name`, coarse to fine, with the other parameters at their finest swept values."""
    others = {n: finest(params, n) for n in params if n != name}
    line = [r for r in records if all(r["params"][n] == v for n, v in others.items())]
    return sorted(line, key=lambda r: PARAMS[name].rank(r["params"][name]))


def _tolerance(req: str | None, fraction: float, tol_db: float) -> float:
    return tol_db if req is None else fraction * REQUIREMENTS[req].default


SATURATION_REQUIREMENTS = ("saturations", "register_saturations")


def no_effect(line: list[dict], thresholds: dict) -> bool:
    """Whether the scenario cannot judge the parameter along `line`: no point fails a figure's requirement
    (only saturation counts, which any scenario's range check would give), and no figure changes over
    the points without saturations (at least two of them)."""
    for r in line:
        if any(s == "fail" and k not in SATURATION_REQUIREMENTS for k, s in check(r, thresholds).items()):
            return False
    clean = [r for r in line if r["metrics"]["sat_datapath"] == 0 and r["metrics"]["sat_registers"] == 0]
    if len(clean) < 2:
        return False
    for m, _, req in FIGURES:
        vals = [r["metrics"][m] for r in clean]
        if max(vals) - min(vals) > _tolerance(req, NO_EFFECT_FRACTION, NO_EFFECT_DB):
            return False
    return True


def not_improving(line: list[dict], name: str) -> list[str]:
    """Figures that get worse from one value to a finer one (beyond WORSE_FRACTION / WORSE_DB)."""
    out = []
    for m, larger_worse, req in FIGURES:
        for lo, hi in itertools.pairwise(line):
            a, b = lo["metrics"][m], hi["metrics"][m]
            worse = (b - a) if larger_worse else (a - b)
            if worse > _tolerance(req, WORSE_FRACTION, WORSE_DB):
                out.append(f"{m} {a:.3g} at {lo['params'][name]} but {b:.3g} at {hi['params'][name]}")
    return out


def margins(record: dict, thresholds: dict) -> dict[str, dict]:
    """Per active requirement: its status, the worst figure over the realizations, the limit and the
    margin (positive: met by that much; in the figure's unit)."""
    checks = check(record, thresholds)
    out = {}
    for k, st in checks.items():
        req, limit = REQUIREMENTS[k], thresholds[k]
        vals = [m["metrics"][req.metric] for m in record["realizations"]]
        v = max(vals) if req.kind == "max" else min(vals)
        out[k] = {"status": st, "metric": req.metric, "value": v, "limit": limit,
                  "margin": (limit - v) if req.kind == "max" else (v - limit)}  # fmt: skip
    return out


def failures_text(record: dict, thresholds: dict, exclude: str | None = None, hints: bool = True) -> str:
    """The requirements that fail at `record`, each with its figure and limit and (`hints`) the
    parameters that move it (`exclude` left out of that list)."""
    parts = []
    for k, m in margins(record, thresholds).items():
        if m["status"] != "fail":
            continue
        others = [p for p in MOVED_BY.get(k, ()) if p != exclude] if hints else []
        hint = f"; moved also by {', '.join(others)}" if others else ""
        parts.append(f"{k} ({m['metric']} {_beside(m['value'], m['limit'])} against the limit {m['limit']:g}{hint})")
    return "; ".join(parts)


def _beside(value: float, limit: float) -> str:
    """`value` to three significant digits, or as many more (up to eight) as it takes not to read as
    the limit it fails (39.99 against 40 reads 39.99, not 40)."""
    for digits in range(3, 9):
        text = f"{value:.{digits}g}"
        if float(text) != limit:
            return text
    return text


def _failing_text(record: dict, thresholds: dict, name: str) -> str:
    """What fails at the finest swept value of `name`, by how much, and what else moves it."""
    return (
        f"at the finest, {name} = {record['params'][name]}, {failures_text(record, thresholds, name)} fail(s): "
        "this parameter alone cannot meet it"
    )


def knee(line: list[dict], name: str) -> int | None:
    """For an update-rate parameter: the lowest swept rate whose null (dB re beam max) is within KNEE_DB
    of the fastest's."""
    if name not in RATE_PARAMS or len(line) < 2:
        return None
    best = line[-1]["metrics"]["null_re_max_db"]
    for r in line:
        if r["metrics"]["null_re_max_db"] <= best + KNEE_DB:
            return r["params"][name]
    return None


def rate_hz(name: str, value: int, fs_out_hz: int) -> float:
    """The update rate of a rate parameter's value, in Hz."""
    return float(value) if name == "rates.coeff_rate_hz" else fs_out_hz / value


def _gap(name: str, coarse, fine) -> bool:
    """Whether `name` has valid values strictly between two swept ones (an integer field two or more
    apart, any two different numbers; a name has no order)."""
    kind = PARAMS[name].domain.kind
    return kind == "number" or (kind == "int" and abs(fine - coarse) > 1)


def minimum(
    records: list[dict], params: dict[str, list[int]], thresholds: dict, plan_flags: dict, fs_out_hz: int
) -> dict:
    """Per parameter: the minimum passing value and the flags that say how far to trust it.

    Returns
    -------
    dict
        name -> {"value": int or None, "statuses": {value: status}, "flags": [{"flag", "text"}],
        "knee": rate value or None}, and for update rates "rate_hz", "knee_hz".  Flags: ``edge``
        (the minimum is the coarsest value swept: the true one may be coarser), ``finest_only`` (only
        the finest value passes: the minimum lies between it and the next coarser), ``step`` (the next
        coarser value swept fails, and unswept values lie between them), ``none`` (no value
        passes), ``not_monotone`` (a coarser value passes again below a failing one), ``unresolved_finer`` (finer values
        unresolved), ``not_improving`` (a figure gets worse with a finer value), ``unexercised``
        (no figure changes over the swept values, or the plan's window rule).
    """
    out = {}
    for name in params:
        line = along(records, params, name)
        st = [status(check(r, thresholds)) for r in line]
        vals = [r["params"][name] for r in line]
        flags = [dict(f) for f in plan_flags.get(name, [])]
        best = None
        for i in range(len(line) - 1, -1, -1):  # fine -> coarse; a fail stops the run
            if st[i] == "fail":
                break
            if st[i] == "pass":
                best = i
        if best is None:
            if "pass" in st:
                passing = ", ".join(str(v) for v, s in zip(vals, st) if s == "pass")
                why = (
                    f"the finer value {vals[max(i for i, s in enumerate(st) if s == 'fail')]} fails although "
                    f"{passing} pass: not monotone (a real effect, or scatter: try --seeds)"
                )
            elif st and all(s == "unresolved" for s in st):
                why = "every value is unresolved (null below the window's noise floor: lengthen --ms)"
            elif "unresolved" in st:
                unres = ", ".join(str(v) for v, s in zip(vals, st) if s == "unresolved")
                why = f"no swept value passes; {unres} unresolved (null below the window's noise floor: lengthen --ms)"
            else:
                why = "no swept value passes: " + _failing_text(line[-1], thresholds, name)
            flags.append({"flag": "none", "text": why})
        else:
            if best == 0:
                flags.append(
                    {"flag": "edge", "text": f"{vals[0]} is the coarsest value swept: the true minimum may be coarser"}
                )
            if best == len(vals) - 1 and best > 0:
                flags.append(
                    {
                        "flag": "finest_only",
                        "text": f"only the finest value swept passes: the minimum lies in ({vals[best - 1]}, "
                        f"{vals[best]}]; sweep between them to narrow it",
                    }
                )
            if 0 < best < len(vals) - 1 and st[best - 1] == "fail" and _gap(name, vals[best - 1], vals[best]):
                flags.append(
                    {
                        "flag": "step",
                        "text": f"{vals[best - 1]} fails and {vals[best]} passes, and the values between were not "
                        f"swept: the minimum lies in ({vals[best - 1]}, {vals[best]}]; sweep between them to narrow it",
                    }
                )
            again = [vals[i] for i in range(best) if st[i] == "pass"]
            if again:
                flags.append(
                    {
                        "flag": "not_monotone",
                        "text": f"{', '.join(map(str, again))} pass(es) again below a failing value",
                    }
                )
            unres = [vals[i] for i in range(best + 1, len(st)) if st[i] == "unresolved"]
            if unres:
                flags.append(
                    {
                        "flag": "unresolved_finer",
                        "text": f"{', '.join(map(str, unres))}: null below the window's noise floor (unresolved)",
                    }
                )
        worse = not_improving(line, name)
        if worse:
            flags.append({"flag": "not_improving", "text": "; ".join(worse)})
        if no_effect(line, thresholds):
            flags.append(
                {
                    "flag": "unexercised",
                    "reason": "no_effect",
                    "text": f"no figure changes by {NO_EFFECT_FRACTION:.0%} of its limit ({NO_EFFECT_DB:g} dB) "
                    f"over {vals[0]}..{vals[-1]}, and no value fails except on saturation counts: this "
                    f"scenario cannot judge {name} in this range",
                }
            )
        value = vals[best] if best is not None else None
        k = knee(line, name)
        out[name] = {"value": value, "statuses": dict(zip(map(str, vals), st)), "flags": flags, "knee": k}
        if name in RATE_PARAMS:  # the answer in physical units
            out[name]["rate_hz"] = None if value is None else rate_hz(name, value, fs_out_hz)
            out[name]["knee_hz"] = None if k is None else rate_hz(name, k, fs_out_hz)
    return out
