"""`ifproc optimize`: the cheapest design that meets every requirement, searched jointly over the
widths and the update rate, with a proof of local minimality.

The search:

1. Each field has a ladder of candidate values, coarse to fine (:func:`ladders`): widths in 1-bit
   steps down to :data:`FLOORS`, FIR phases in powers of two, update rates from :data:`RATES_HZ`
   down to ``min_rate_hz``.  The start is the base configuration (``--config`` or the default) with
   the update rate at the top of its ladder; it must pass, or the request is refused naming what
   fails.
2. A round visits the fields, the one whose step down saves most first, and bisects each field's
   ladder between its floor and its current value with the other fields at the current design:
   the lowest value that passes (each requirement taken as monotone in one field).
3. After a round every one-step-down neighbour of the design is evaluated (in parallel).  If one
   passes (the fields interact), the cheapest is taken and another round runs.  If none passes, the
   design is locally minimal: the proof is each field's neighbour, the requirement it fails and by
   how much.  A field at the floor of its ladder is flagged ``edge``: the true minimum may lie below.

Every candidate is judged by the sweep's judge (host.sweep.judge: pass / fail / unresolved, worst
over ``--seeds``); an unresolved candidate (a null below the window's noise floor) counts as not
passing, so the design never rests on an unmeasured figure.  Evaluations go through the sweep's
store (the resume log points.jsonl and the ADC input simulated once per ADC format): rerunning the
same command resumes.  The objective is the FPGA cost of the design on the whole array
(host.sweep.cost), compared as (multiplier blocks, memory blocks, register bits, host-link bit/s)
in that order.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ifproc.datapath.config import Config
from ifproc.errors import as_int
from ifproc.files import check_output_dir, open_atomic

from . import check_reachable, run_plan
from .budget import budget, budget_lines
from .cost import Cost, CostError, cost, get_target
from .execute import Runner, check_scheduler, stop_on_signals
from .judge import REQUIREMENTS, check, failures_text, margins, parse_thresholds, status
from .params import SweepError
from .plan import Plan, build_plan, config_file
from .report import margin_plot
from .store import code_version

# The fields searched by default and the lowest value each ladder goes to.
FLOORS = {
    "coeff.reg_bits": 4,
    "coeff.slope_bits": 2,
    "coeff.out.bits": 4,
    "fir.tap_bits": 4,
    "fir.n_phases": 2,
    "fir.out.bits": 4,
    "product.bits": 4,
    "beam.bits": 9,  # beam.frac = bits - 8: at least one fraction bit
    "delay.frac_bits": 2,
    "rates.coeff_rate_hz": 250,
}
RATES_HZ = (250, 500, 1000, 2000, 4000, 8000)  # update rates tried (each divides 103 MS/s)
MIN_RATE_HZ = 1000  # default lowest rate: two 1 ms periods in the window; 250 Hz needs 8 ms per point
MAX_ROUNDS = 8  # rounds of bisections and neighbour checks (each round that changes nothing ends the search)
ARRAY_PATHS = {"n_pols": 2, "n_tunings": 4, "n_beams": 16}  # the deployed ATA: 2 pols x 4 tunings x 4 beams


def value_of(config: dict, name: str):
    """A field's value in a configuration dict (``rates.coeff_rate_hz`` from the update period)."""
    if name == "rates.coeff_rate_hz":
        return config["rates"]["fs_out_hz"] // config["rates"]["coeff_period_samples"]
    node = config
    for part in name.split("."):
        node = node[part]
    return node


def ladders(fields: list[str], base: dict, min_rate_hz: int) -> dict[str, list[int]]:
    """Per field, the candidate values coarse to fine; the last is the start's."""
    out = {}
    for f in fields:
        if f == "rates.coeff_rate_hz":
            out[f] = [r for r in RATES_HZ if r >= min_rate_hz]
        elif f == "fir.n_phases":
            top = value_of(base, f)
            out[f] = [1 << k for k in range(FLOORS[f].bit_length() - 1, 16) if 1 << k <= top]
        else:
            out[f] = list(range(FLOORS[f], value_of(base, f) + 1))
        if not out[f]:
            raise SweepError(f"--fields {f}: its start value {value_of(base, f)} is below its floor {FLOORS[f]}")
    return out


def objective(c: Cost) -> tuple:
    """What the search minimizes, in order: multiplier blocks, memory blocks, register bits, link bit/s."""
    return (c.blocks, c.memory, c.register_bits, c.link_bps)


class Search:
    """One optimization: the plan, the judge, the cost, and every candidate evaluated so far."""

    def __init__(self, plan: Plan, thresholds: dict, out_dir: Path, runner: Runner, target: str, n_antennas: int):
        self.plan, self.th, self.out, self.runner = plan, thresholds, out_dir, runner
        self.target, self.n_antennas = get_target(target), n_antennas
        self.records: dict[str, dict] = {}  # point key -> record

    def cost(self, values: dict) -> Cost:
        cfg = Config.from_dict(self.plan.point(values).config)
        return cost(cfg, self.target, n_antennas=self.n_antennas, **ARRAY_PATHS)

    def evaluate(self, designs: list[dict]) -> list[dict]:
        """The records of `designs` (run in parallel where new; cached ones are free)."""
        points = [self.plan.point(v) for v in designs]
        todo = [p for p in points if p.key not in self.records]
        if todo:
            for rec in run_plan(self.plan, todo, self.out, self.runner, quiet=True):
                self.records[rec["key"]] = rec
        return [self.records[p.key] for p in points]

    def passes(self, values: dict) -> bool:
        return status(check(self.evaluate([values])[0], self.th)) == "pass"


def optimize(
    fields: list[str] | None = None,
    out_dir: str = "out/optimize",
    thresholds: dict | list | None = None,
    scenario_name: str = "default",
    config_path: str | None = None,
    antennas: str | None = None,
    pols=None,
    ms: float | None = None,
    seeds: int = 1,
    min_rate_hz: int = MIN_RATE_HZ,
    target: str = "xilinx-dsp48e2",
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    curve_steps: int = 0,
) -> dict:
    """Search the cheapest design that meets every requirement; write design.toml, optimize.json, report.md.

    Parameters
    ----------
    fields : list of str, optional
        The fields searched (default: every field of :data:`FLOORS`).
    out_dir : str
        The outputs and the sweep's store (points.jsonl, inputs/, refs/): a rerun resumes.
    thresholds, scenario_name, config_path, antennas, pols, ms, seeds, workers, scheduler
        As :func:`host.sweep.sweep`.
    min_rate_hz : int
        The lowest update rate tried (one of :data:`RATES_HZ`).
    target : str
        The FPGA family of the cost (host.sweep.cost.TARGETS).
    curve_steps : int
        Ladder steps above each chosen value evaluated for the report's margin curves (each a full
        evaluation; 0: the curves show what the search evaluated).

    Returns
    -------
    dict
        What optimize.json holds: ``design`` (field values), ``start``, ``cost`` and ``start_cost``,
        ``margins`` (each requirement at the design), ``proof`` (each field's neighbour below),
        ``evaluations``, ``rounds``, ``files``.

    Raises
    ------
    SweepError
        A bad request (unknown field, rate, target, a start design that fails), before any search.
    """
    t0 = time.perf_counter()
    th = parse_thresholds(thresholds)
    fields = list(fields or FLOORS)
    for f in fields:
        if f not in FLOORS:
            raise SweepError(f"--fields {f}: not a field the optimizer searches (known: {', '.join(FLOORS)})")
    if len(set(fields)) != len(fields):
        raise SweepError(f"--fields: {next(f for f in fields if fields.count(f) > 1)} is listed twice")
    if as_int(min_rate_hz) not in RATES_HZ:
        raise SweepError(f"--min-rate-hz {min_rate_hz}: must be one of {', '.join(map(str, RATES_HZ))}")
    try:
        get_target(target)  # an unknown name is refused before any work
    except CostError as e:
        raise SweepError(f"--target {target}: {e.why}") from None
    if workers is not None and (as_int(workers) is None or as_int(workers) < 1):
        raise SweepError(f"--workers {workers}: must be a whole number >= 1")
    if as_int(curve_steps) is None or not 0 <= as_int(curve_steps) <= 8:
        raise SweepError(f"--curve-steps {curve_steps}: must be a whole number from 0 to 8")
    if scheduler is not None:
        check_scheduler(scheduler)
    base, tables = config_file(config_path) if config_path is not None else (None, None)
    base_dict = (base or Config()).to_dict()
    lad = ladders(fields, base_dict, min_rate_hz)
    start = {f: lad[f][-1] for f in fields}
    slowest = [{**start, f: lad[f][0]} for f in fields if f == "rates.coeff_rate_hz"]  # sets the window
    plan = build_plan(
        lad, scenario_name, None, base, tables, antennas, pols, ms, seeds, code_version(), [start, *slowest]
    )
    check_output_dir(out_dir, "--out")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    arr = plan.scenario.array
    n_full = {"ata42": 42, "ata350": 350}[arr]
    if not quiet:
        print(f"ifproc optimize: {', '.join(fields)} on {plan.describe()}; cost on {target}, {arr} ({n_full} antennas)")
        for n in plan.notes + plan.warnings:
            print(f"  note: {n}")
    n_workers = workers or os.cpu_count() or 1
    with stop_on_signals(), Runner(n_workers, scheduler) as runner:
        check_reachable(plan, th, out)
        s = Search(plan, th, out, runner, target, n_full)
        if not s.passes(start):
            rec = s.evaluate([start])[0]
            raise SweepError(
                f"the start design ({', '.join(f'{k}={v}' for k, v in start.items())}) does not pass: "
                f"{failures_text(rec, th) or 'a null below the noise floor (unresolved): lengthen --ms'}; "
                "start from a finer --config"
            )
        design, rounds = dict(start), 0
        while rounds < MAX_ROUNDS:
            rounds += 1
            changed = _round(s, design, lad, quiet)
            neighbours = {
                f: {**design, f: lad[f][lad[f].index(design[f]) - 1]} for f in fields if design[f] != lad[f][0]
            }
            recs = dict(zip(neighbours, s.evaluate(list(neighbours.values()))))
            better = [f for f, r in recs.items() if status(check(r, th)) == "pass"]
            if better:
                f = min(better, key=lambda f: objective(s.cost(neighbours[f])))
                design = neighbours[f]
                if not quiet:
                    print(f"  round {rounds}: {f} -> {design[f]} (a neighbour passes: the fields interact)")
                continue
            if not changed:
                break
    proof = _proof(s, design, lad)
    extra = [
        {**design, f: lad[f][i]}
        for f in design
        for i in range(lad[f].index(design[f]) + 1, min(len(lad[f]), lad[f].index(design[f]) + 1 + curve_steps))
    ]
    s.evaluate(extra)  # the margin curves above the chosen values (--curve-steps)
    doc = _document(s, plan, fields, start, design, lad, proof, rounds, time.perf_counter() - t0, target, n_full)
    doc["null_budget"] = budget(design, s.evaluate)  # after the candidates: its designs are not the search's
    default = {f: value_of(base_dict, f) for f in fields}  # the base design at its own update rate
    doc["default"], doc["default_cost"] = default, s.cost(default).to_dict()
    doc["command"] = _command(plan, fields, antennas, pols, ms, seeds, min_rate_hz, target, config_path, thresholds)
    doc["files"] = _write(out, plan, design, doc)
    if not quiet:
        for line in _summary(doc):
            print(line)
    return doc


def _round(s: Search, design: dict, lad: dict, quiet: bool) -> bool:
    """Bisect each field's ladder at the current design, the largest step-down saving first; True if any moved."""

    def saving(f: str) -> tuple:
        i = lad[f].index(design[f])
        if i == 0:
            return (0, 0, 0, 0)
        here, below = objective(s.cost(design)), objective(s.cost({**design, f: lad[f][i - 1]}))
        return tuple(a - b for a, b in zip(here, below))

    changed = False
    for f in sorted(design, key=saving, reverse=True):
        lo, hi = -1, lad[f].index(design[f])  # lad[f][hi] passes; lad[f][lo] fails (-1: below the ladder)
        top = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if s.passes({**design, f: lad[f][mid]}):
                hi = mid
            else:
                lo = mid
        if hi != top:
            design[f] = lad[f][hi]
            changed = True
            if not quiet:
                print(f"  {f} -> {design[f]}")
    return changed


def _proof(s: Search, design: dict, lad: dict) -> dict:
    """Per field: the value one step below the design and why it fails (or ``edge``)."""
    out = {}
    for f, v in design.items():
        i = lad[f].index(v)
        if i == 0:
            out[f] = {"below": None, "edge": True, "text": f"{v} is the floor of the ladder: the minimum may lie below"}
            continue
        below = {**design, f: lad[f][i - 1]}
        rec = s.evaluate([below])[0]
        st = status(check(rec, s.th))
        out[f] = {
            "below": lad[f][i - 1],
            "edge": False,
            "status": st,
            "margins": margins(rec, s.th),
            "text": failures_text(rec, s.th, hints=False)
            if st == "fail"
            else "unresolved: a null below the noise floor",
        }
    return out


def _command(plan, fields, antennas, pols, ms, seeds, min_rate_hz, target, config_path, thresholds) -> str:
    """The command line that reproduces this search (into DIR)."""
    args = ["ifproc optimize", f"--scenario {plan.scenario_name}", f"--fields {','.join(fields)}"]
    args += [f"--antennas {antennas}"] if antennas is not None else []
    args += [f"--pols {pols}"] if pols is not None else []
    args += [f"--ms {ms:g}"] if ms is not None else []
    args += [f"--seeds {seeds}", f"--min-rate-hz {min_rate_hz}", f"--target {target}"]
    args += [f"--config {config_path}"] if config_path is not None else []
    items = thresholds.items() if isinstance(thresholds, dict) else (t.split("=", 1) for t in thresholds or [])
    args += [f"--require {k}={v}" for k, v in items]
    return " ".join(args) + " --out DIR"


COUNT_LIMITED = ("saturations", "register_saturations")  # limit 0: tight only when they fail


def _tightest(margins_: dict) -> tuple[str, float, float]:
    """The requirement closest to its limit (margin relative to the limit), its margin and that ratio."""

    def rel(k: str) -> float:
        m = margins_[k]
        if k in COUNT_LIMITED:
            return m["margin"] if m["margin"] < 0 else float("inf")
        return m["margin"] / max(abs(m["limit"]), 1e-12)

    k = min(margins_, key=rel)
    return k, margins_[k]["margin"], rel(k)


def _curves(s: Search, design: dict) -> dict[str, list[dict]]:
    """Per field, the evaluated designs that differ from `design` in that field only, coarse to fine:
    the value, the answer and the requirement closest to its limit (margin against width, from what
    the search evaluated: no extra runs)."""
    out = {}
    for f in design:
        rows = []
        for r in s.records.values():
            v = r["params"]
            if all(v[g] == design[g] for g in design if g != f):
                name, margin, ratio = _tightest(margins(r, s.th))
                rows.append(
                    {
                        "value": v[f],
                        "result": status(check(r, s.th)),
                        "tightest": name,
                        "margin": margin,
                        "relative_margin": ratio,
                    }
                )
        out[f] = sorted(rows, key=lambda x: x["value"])
    return out


def _document(s, plan, fields, start, design, lad, proof, rounds, wall_s, target, n_full) -> dict:
    rec = s.evaluate([design])[0]
    return {
        "scenario": plan.describe(),
        "plan": plan.to_dict(),
        "fields": fields,
        "ladders": lad,
        "thresholds": s.th,
        "requirements": {k: {"metric": r.metric, "kind": r.kind, "why": r.why} for k, r in REQUIREMENTS.items()},
        "start": start,
        "design": design,
        "config": s.plan.point(design).config,
        "target": target,
        "array_antennas": n_full,
        "start_cost": s.cost(start).to_dict(),
        "cost": s.cost(design).to_dict(),
        "margins": margins(rec, s.th),
        "metrics": rec["metrics"],
        "proof": proof,
        "curves": _curves(s, design),
        "candidates": [  # every design evaluated, in order: its answer and its cost on the array
            {"design": r["params"], "result": status(check(r, s.th)), "cost": s.cost(r["params"]).to_dict()["array"]}
            for r in s.records.values()
        ],
        "evaluations": len(s.records),
        "rounds": rounds,
        "wall_s": wall_s,
        "code_version": plan.code_version,
    }


def design_toml(config: dict, scenario: str) -> str:
    """The design as a ``--config`` file: every width and mode and the update period, without the
    topology (the scenario's: run, golden and sweep set it)."""
    blocks = Config.from_dict(config).to_toml().split("\n\n")
    kept = [b for b in blocks if not b.startswith("[topology]")]
    head = f"# ifproc optimize: the cheapest passing design on scenario {scenario} (optimize.json, report.md)"
    return head + "\n" + "\n\n".join(kept)


def _write(out: Path, plan: Plan, design: dict, doc: dict) -> dict:
    files = {
        "design": str(out / "design.toml"),
        "json": str(out / "optimize.json"),
        "report": str(out / "report.md"),
        "plot": str(out / "margins.png"),
    }
    margin_plot(doc["curves"], design, doc["scenario"], Path(files["plot"]))
    with open_atomic(files["design"]) as f:
        f.write(design_toml(doc["config"], plan.scenario_name))
    with open_atomic(files["json"]) as f:
        f.write(json.dumps(doc, indent=2, default=float) + "\n")
    with open_atomic(files["report"]) as f:
        f.write("\n".join(report_lines(doc)) + "\n")
    return files


def _arr(c: dict) -> dict:
    return c["array"]


def _summary(doc: dict) -> list[str]:
    c, c0 = _arr(doc["cost"]), _arr(doc["default_cost"])
    out = [
        "design: " + ", ".join(f"{k}={v}" for k, v in doc["design"].items()),
        f"cost on {doc['target']} ({doc['array_antennas']} antennas x 2 pols x 16 beams): "
        f"{c['multiplier_blocks']} multipliers (default design {c0['multiplier_blocks']}), {c['memory_blocks']} "
        f"memory blocks ({c0['memory_blocks']}), {c['register_bits']} register bits ({c0['register_bits']}), host "
        f"link {c['link_bps'] / 1e6:.1f} Mbit/s ({c0['link_bps'] / 1e6:.1f})",
        "locally minimal: "
        + "; ".join(
            f"{f} {p['below']} {p['status']}" if not p["edge"] else f"{f} at its floor (edge)"
            for f, p in doc["proof"].items()
        ),
        f"{doc['evaluations']} designs evaluated in {doc['rounds']} rounds, {doc['wall_s']:.0f} s",
    ]
    return out + [f"wrote {v}" for v in doc.get("files", {}).values()]


def report_lines(doc: dict) -> list[str]:
    """report.md: the design review (what was chosen, its cost, margins, the proof, how to reproduce)."""
    c, c0 = _arr(doc["cost"]), _arr(doc["default_cost"])
    plan = doc["plan"]
    lines = [
        "# Design review (`ifproc optimize`)",
        "",
        f"On {doc['scenario']}. Requirements: "
        + ", ".join(
            f"`{k}` {'<=' if doc['requirements'][k]['kind'] == 'max' else '>='} {v:g}"
            for k, v in doc["thresholds"].items()
            if v is not None
        )
        + " (`null_db` re the synthetic beam maximum). Every figure is the worst over the input "
        f"realizations ({len(plan['realizations'])}). Cost: {doc['target']}, the whole array "
        f"({doc['array_antennas']} antennas x 2 pols x 4 tunings x 4 beams per tuning, no multiplier "
        "sharing; host.sweep.cost, docs/cost.md).",
        "",
        "## The design",
        "",
        "| field | default | start | chosen | one step below (the others as chosen) |",
        "|---|---|---|---|---|",
    ]
    for f, v in doc["design"].items():
        p = doc["proof"][f]
        why = "floor of the ladder (edge: the minimum may lie below)" if p["edge"] else f"{p['below']}: {p['text']}"
        lines.append(f"| `{f}` | {doc['default'][f]} | {doc['start'][f]} | **{v}** | {why} |")
    lines += [
        "",
        "## Cost",
        "",
        "| | default design | chosen |",
        "|---|---|---|",
        f"| multiplier blocks | {c0['multiplier_blocks']} | {c['multiplier_blocks']} |",
        f"| memory blocks | {c0['memory_blocks']} | {c['memory_blocks']} |",
        f"| register bits | {c0['register_bits']} | {c['register_bits']} |",
        f"| host link (Mbit/s) | {c0['link_bps'] / 1e6:.1f} | {c['link_bps'] / 1e6:.1f} |",
        "",
        "## Margins at the chosen design",
        "",
        "| requirement | limit | figure | margin | what |",
        "|---|---|---|---|---|",
    ]
    for k, m in doc["margins"].items():
        lines.append(
            f"| `{k}` | {m['limit']:g} | {m['value']:.4g} | {m['margin']:.3g} | {doc['requirements'][k]['why']} |"
        )
    lines += [
        "",
        "## Margin against each field",
        "",
        "The designs evaluated that differ from the chosen one in that field only: the value, the "
        "answer and the requirement closest to its limit, with its margin (margins.png: relative to "
        "the limit). The search's own evaluations, and `--curve-steps` values above the chosen one; a "
        "value the bisection skipped is not listed.",
        "",
        "| field | value: answer, tightest requirement (margin) |",
        "|---|---|",
        *(
            f"| `{f}` | "
            + "; ".join(f"{x['value']}: {x['result']}, {x['tightest']} ({x['margin']:.3g})" for x in rows)
            + " |"
            for f, rows in doc["curves"].items()
        ),
        "",
        "![margin against each field](margins.png)",
        "",
        "## Null error budget",
        "",
        "What each stage costs of the nulled beam's residual toward the LEO, in power re the synthetic "
        "beam maximum (host.sweep.budget): a stage's row is the design with that stage as chosen and "
        "every other searched field fine ("
        + ", ".join(f"{k}={v}" for k, v in doc["null_budget"]["fine"].items())
        + ") minus the all-fine design; rows below the window's resolution floor "
        f"({doc['null_budget']['floor_db']:.1f} dB) are not figures.",
        "",
        *budget_lines(doc["null_budget"]),
        "",
        "## Proof of local minimality",
        "",
        "Each field one step below the chosen design, the others unchanged, fails (or is unresolved, "
        "which the search does not accept); a field at the floor of its ladder is marked edge.",
        "",
        f"Search: {doc['evaluations']} designs evaluated in {doc['rounds']} rounds, {doc['wall_s']:.0f} s.",
        "",
        "## Reproduce",
        "",
        "    " + doc["command"],
        "    ifproc run --scenario " + plan["scenario_name"] + " --config DIR/design.toml",
    ]
    return lines


def fields_help() -> str:
    return ", ".join(f"{n} (down to {FLOORS[n]})" for n in FLOORS)
