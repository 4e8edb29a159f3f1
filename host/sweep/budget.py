"""The null error budget of a design: what each stage costs of the nulled beam's residual.

The residual power toward the LEO (re the synthetic beam maximum, host.leo.measure) is the sum of
nearly independent errors, so it is split in power:

* **ideal weights**: the float model's residual (host.leo.measure.float_model: the host's null design
  with continuous coefficients and exact delays; no datapath at all);
* **datapath structure**: the design with every searched stage made fine (:data:`FINE`) minus the
  ideal weights: what the 8-tap FIR's response and the fixed structure cost at any width;
* **each stage** (:data:`STAGES`): the design with that stage's fields as chosen and every other
  searched field fine, minus the all-fine design;
* **interaction**: the design's residual minus the sum of the rows above (errors that add
  coherently, and the measurement's noise).

Each row is a difference of two measurements that carry the resolution floor of their window
(host.leo.measure: three standard deviations of the noise-subtracted sum); a row below that floor is
quoted as ``<= floor``, not as a figure.  Every figure is the worst over the plan's input
realizations.
"""

from __future__ import annotations

import math
from collections.abc import Callable

# Values of each searched field well beyond what any requirement needs (each a valid configuration).
FINE = {
    "coeff.reg_bits": 28,
    "coeff.slope_bits": 24,
    "coeff.out.bits": 24,
    "fir.tap_bits": 20,
    "fir.n_phases": 256,
    "fir.out.bits": 24,
    "product.bits": 28,
    "beam.bits": 24,
    "delay.frac_bits": 20,
    "rates.coeff_rate_hz": 8000,
}
# The budget's stages and the searched fields each holds, datapath order.
STAGES = (
    ("delay fraction", ("delay.frac_bits",)),
    ("FIR taps, phases and output", ("fir.tap_bits", "fir.n_phases", "fir.out.bits")),
    ("coefficient quantization", ("coeff.reg_bits", "coeff.slope_bits", "coeff.out.bits")),
    ("update interpolation", ("rates.coeff_rate_hz",)),
    ("product and beam requantization", ("product.bits", "beam.bits")),
)


def _power(db: float) -> float:
    return 10 ** (db / 10)


def _db(p: float) -> float | None:
    return 10 * math.log10(p) if p > 0 else None


def budget(design: dict, evaluate: Callable[[list[dict]], list[dict]]) -> dict:
    """The null error budget of `design` (field -> value).

    Parameters
    ----------
    design : dict
        The searched fields and their values.
    evaluate : callable
        Records of designs (host.sweep.optimize.Search.evaluate: cached ones are free), whose
        ``metrics`` hold ``null_re_max_db``, ``null_re_max_floor_db`` and ``float_null_re_max_db``.

    Returns
    -------
    dict
        ``rows``: per line its ``name``, the ``fields`` it holds, ``power`` (re beam max, linear),
        ``db`` (None where not positive) and ``resolved`` (above the resolution floor);
        ``total_db``, ``floor_db`` and the ``fine`` design the rows are measured against.
    """
    fine = {f: FINE.get(f, v) for f, v in design.items()}
    stages = [(name, [f for f in fields if f in design]) for name, fields in STAGES]
    stages = [(name, fields) for name, fields in stages if fields]
    singles = [{**fine, **{f: design[f] for f in fields}} for _, fields in stages]
    recs = evaluate([design, fine, *singles])
    m_design, m_fine = recs[0]["metrics"], recs[1]["metrics"]
    floor = max(_power(r["metrics"]["null_re_max_floor_db"]) for r in recs)
    p_total = _power(m_design["null_re_max_db"])
    p_fine = _power(m_fine["null_re_max_db"])
    p_ideal = _power(m_design["float_null_re_max_db"])
    rows = [
        {"name": "ideal weights (float model)", "fields": [], "power": p_ideal},
        {"name": "datapath structure (every stage fine)", "fields": [], "power": p_fine - p_ideal},
    ]
    for (name, fields), rec in zip(stages, recs[2:]):
        rows.append({"name": name, "fields": fields, "power": _power(rec["metrics"]["null_re_max_db"]) - p_fine})
    rows.append({"name": "interaction and noise", "fields": [], "power": p_total - sum(r["power"] for r in rows)})
    for r in rows:
        r["db"] = _db(r["power"])
        r["resolved"] = r["name"].startswith("ideal") or abs(r["power"]) > floor
    return {"rows": rows, "total_db": _db(p_total), "floor_db": _db(floor), "fine": fine}


def budget_lines(b: dict) -> list[str]:
    """report.md's table of the budget."""
    lines = [
        "| source of residual | fields | dB re beam max | share of the residual |",
        "|---|---|---|---|",
    ]
    total = _power(b["total_db"])
    for r in b["rows"]:
        if not r["resolved"]:
            fig = f"<= {b['floor_db']:.1f} (floor)"
        elif r["db"] is None:
            fig = "negative (a coherent cancellation)"
        else:
            fig = f"{r['db']:.1f}"
        share = f"{100 * r['power'] / total:.0f} %" if r["resolved"] else "-"
        fields = ", ".join(f"`{f}`" for f in r["fields"]) or "-"
        lines.append(f"| {r['name']} | {fields} | {fig} | {share} |")
    lines.append(f"| **total: the design's null** | | **{b['total_db']:.1f}** | 100 % |")
    return lines
