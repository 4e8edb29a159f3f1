"""`ifproc sweep`: the smallest widths and the slowest update rate that meet the paper's requirements.

A sweep runs a grid of configuration points (:data:`~host.sweep.params.PARAMS`: register and
datapath widths and fraction bits, requantization modes, the FIR passband, the coefficient update
rate, the host's coefficient fit, the null design) through the bit-exact emulator on a LEO scenario
and judges each point against requirements (:data:`~host.sweep.judge.REQUIREMENTS`).  One module
per concern:

* :mod:`host.sweep.params`: the parameters, their values, the sweep TOML, the wide-width reference;
* :mod:`host.sweep.plan`: the swept scenario (antennas, pols, duration, seeds), the window rule for
  update rates and slopes, the grid points, all checked before any work;
* :mod:`host.sweep.store`: the output directory: resume log, the ADC input simulated once per
  (scenario, seed, ADC format, code version) and memory-mapped by every point, cached references;
* :mod:`host.sweep.metrics`: one point's figures per input realization, and the worst case;
* :mod:`host.sweep.judge`: pass / fail / unresolved, minima and the flags that qualify them;
* :mod:`host.sweep.execute`: in this process, local workers or Dask; SIGINT/SIGTERM stop every worker;
* :mod:`host.sweep.report`: table, sweep.csv, sweep.json, plots.
* :mod:`host.sweep.cost`: the FPGA cost of a configuration (multipliers, block RAM, registers,
  host link; docs/cost.md), the objective of a design search.

After a grid of two or more parameters, the combination of the per-parameter minima runs as one
confirmation point.  docs/sweep.md has the measured answers and how to read the outputs.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from ifproc.datapath.config import Config
from ifproc.errors import as_int
from ifproc.files import check_output_dir

from . import metrics
from .execute import Progress, Runner, check_scheduler, stop_on_signals
from .judge import REQUIREMENTS, check, minimum, parse_thresholds, require_items, status
from .params import PARAMS, Interrupted, SweepError, load_toml, parse_cli_params, parse_values
from .plan import Plan, build_plan, config_file
from .report import minimum_lines, plot, table, write_csv, write_json
from .store import Store, code_version, sign

__all__ = [
    "PARAMS",
    "REQUIREMENTS",
    "Interrupted",
    "Plan",
    "SweepError",
    "build_plan",
    "config_file",
    "inputs_needed",
    "load_toml",
    "parse_cli_params",
    "parse_thresholds",
    "parse_values",
    "require_items",
    "run_plan",
    "sweep",
]


def inputs_needed(plan: Plan, points) -> list[tuple]:
    """(realization, config) per distinct ADC input the points and their references read."""
    need = {}
    for p in points:
        for cfg in (p.config, plan.reference(p.config)):
            for r in plan.realizations:
                need.setdefault(plan.input_key(r, cfg["adc"]), (r, cfg))
    return list(need.items())


def run_plan(plan: Plan, points, out_dir: Path, runner: Runner, quiet: bool = False) -> list[dict]:
    """Simulate the missing inputs, then evaluate the points not in the resume log; records in `points` order."""
    store = Store(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for r in plan.realizations:
        for design in plan.null_designs(points):
            metrics.make_ideal(plan, r, str(out_dir), design=design)
    missing = [(k, rc) for k, rc in inputs_needed(plan, points) if not store.has("adc", k)]
    if missing:
        threads = runner.threads_for(len(missing)) if runner.scheduler is None else None
        prog = Progress(len(missing), what="inputs simulated") if not quiet else None
        tasks = [(metrics.make_input, (plan, r, cfg, str(out_dir), threads)) for _, (r, cfg) in missing]
        runner.map(tasks, lambda _k: prog and prog.step())
        if prog:
            prog.end()
    done = store.done(metrics.check_record, None if quiet else _warn)  # a damaged line is set aside
    todo = [p for p in points if p.key not in done]
    if todo:
        prog = Progress(len(points), len(points) - len(todo)) if not quiet else None
        with open(store.log, "a") as f:

            def finish(rec: dict) -> None:
                f.write(json.dumps(sign(rec)) + "\n")
                f.flush()
                done[rec["key"]] = rec
                if prog:
                    prog.step()

            runner.map([(metrics.evaluate_point, (plan, p, str(out_dir))) for p in todo], finish)
        if prog:
            prog.end()
    return [done[p.key] for p in points]


def _warn(message: str) -> None:
    print(f"ifproc sweep: warning: {message}", file=sys.stderr)


# The null requirements the ideal weights must meet themselves -> (their figure in the float model, its reference).
IDEAL_NULLS = {"null_db": ("null_re_max_db", "re beam max"), "null_rejection_db": ("null_depth_db", "re nulling off")}


def check_reachable(plan: Plan, thresholds: dict, out_dir: Path) -> list[str]:
    """Refuse, before any simulation, a null requirement that the ideal weights (float model) miss themselves
    (and so cache every realization's float model and ideal coefficients).  With several null designs
    swept, only one that every design misses is refused; the warnings returned name the designs that miss."""
    limits = {name: thresholds.get(name) for name in IDEAL_NULLS if thresholds.get(name) is not None}
    if not limits:
        return []
    designs = plan.null_designs(plan.points)
    missed: dict[int, str] = {}  # design index -> what it misses, first realization

    def text(name: str, limit: float, ideal_db: float, ref: str, r, design: dict) -> str:
        sc = plan.scenario
        own = f", null design {', '.join(f'{k} = {v}' for k, v in design.items())}" if design else ""
        return (
            f"--require {name}={limit:g}: the ideal weights (float model, no registers or rounding) reach only "
            f"{ideal_db:.1f} dB {ref} on scenario {plan.scenario_name} ({len(plan.antennas)} antennas, "
            f"{sc.window_ms:g} ms window, seed {r.seed}, LEO at {r.leo_elevation_deg:g} deg{own})"
        )

    for i, design in enumerate(designs):
        for r in plan.realizations:

            def check(doc: dict, r=r, i=i, design=design) -> None:
                for name, limit in limits.items():
                    figure, ref = IDEAL_NULLS[name]
                    if doc[figure] > limit:
                        missed.setdefault(i, text(name, limit, doc[figure], ref, r, design))
                        if len(designs) == 1:
                            raise SweepError(
                                f"{missed[i]}: no width or update rate can meet it.  Judge what the datapath loses "
                                f"against them instead (--require {name}=off --require null_loss_db=1), relax the "
                                "limit, or change the null design (null_points, depth_db in [sweep.scenario], or "
                                "--param null.depth_db, null.points, null.method)"
                            )

            metrics.make_ideal(plan, r, str(out_dir), check, design)
    if len(missed) == len(designs):
        raise SweepError(
            f"every null design swept misses its null requirement with ideal weights, so no point can pass: "
            f"{'; '.join(missed.values())}"
        )
    return [f"{t}: the points of this null design cannot pass" for t in missed.values()]


def _confirmation(plan: Plan, mins: dict):
    """The point at every parameter's minimum (a grid of two or more parameters whose minima all exist)."""
    if len(plan.params) < 2 or any(m["value"] is None for m in mins.values()):
        return None
    return plan.point({n: mins[n]["value"] for n in plan.params})


def sweep(
    params: dict[str, list],
    out_dir: str = "out/sweep",
    thresholds: dict | list | None = None,
    scenario: dict | None = None,
    scenario_name: str = "default",
    base: Config | None = None,
    config_path: str | None = None,
    antennas: str | None = None,
    pols=None,
    ms: float | None = None,
    seeds: int = 1,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
) -> dict:
    """Run a sweep and write its outputs.

    Parameters
    ----------
    params : dict of str to list
        The grid, e.g. ``{"rates.coeff_rate_hz": [500, 1000, 2000]}``.
    out_dir : str
        points.jsonl (resume log), inputs/ and refs/ (caches), sweep.csv, sweep.json, sweep_*.png.
    thresholds : dict or list of str, optional
        Requirement limits over the defaults (:func:`~host.sweep.judge.parse_thresholds`).
    scenario, scenario_name, antennas, pols, ms, seeds
        The swept scenario (:func:`~host.sweep.plan.build_plan`).
    base : Config, optional
        Base widths and modes; or `config_path`, a ``--config`` file (its update period is used).
    workers : int, optional
        Local worker processes (default: every core); 1 runs in this process.
    scheduler : str, optional
        A Dask scheduler address: the tasks run there (`out_dir` on a filesystem they share).
    quiet : bool
        Print nothing.

    Returns
    -------
    dict
        ``records`` (one per point, grid order), ``minimum``, ``confirmation`` (a record or None),
        ``thresholds``, ``plan``, ``files``.

    Raises
    ------
    SweepError
        Anything wrong with the request, before any work (the message names the flag and value).
    Interrupted
        SIGINT or SIGTERM: every worker is stopped; rerun the same sweep to resume.
    """
    t0 = time.perf_counter()
    th = parse_thresholds(thresholds)
    tables = None
    if config_path is not None:
        if base is not None:
            raise SweepError("--config: give a file or a Config, not both")
        base, tables = config_file(config_path)
    if workers is not None:
        if as_int(workers) is None or as_int(workers) < 1:
            raise SweepError(f"--workers {workers}: must be a whole number >= 1")
        workers = as_int(workers)
    if scheduler is not None:
        check_scheduler(scheduler)
    plan = build_plan(params, scenario_name, scenario, base, tables, antennas, pols, ms, seeds, code_version())
    check_output_dir(out_dir, "--out")
    out = Path(out_dir)
    fs_out = plan.base_config["rates"]["fs_out_hz"]
    if not quiet:
        print(f"ifproc sweep: {len(plan.points)} points on {plan.describe()}")
        for n in plan.notes:
            print(f"  note: {n}")
        for w in plan.warnings:
            print(f"  warning: {w}")
    n_workers = min(workers or os.cpu_count() or 1, len(plan.points))
    with stop_on_signals(), Runner(n_workers, scheduler) as runner:
        unreachable = check_reachable(plan, th, out)
        if not quiet:
            for w in unreachable:
                print(f"  warning: {w}")
        records = run_plan(plan, plan.points, out, runner, quiet)
        mins = minimum(records, plan.params, th, plan.flags, fs_out)
        conf_pt = _confirmation(plan, mins)
        conf = run_plan(plan, [conf_pt], out, runner, quiet=True)[0] if conf_pt is not None else None
    found = [f"{n}: {f['text']}" for n, m in mins.items() for f in m["flags"] if f.get("reason") == "no_effect"]
    warnings = plan.warnings + unreachable + found
    files = {"csv": str(out / "sweep.csv"), "json": str(out / "sweep.json")}
    write_csv(out / "sweep.csv", records, list(plan.params), th, plan.code_version)
    files.update(plot(records, plan.params, th, mins, fs_out, plan.describe(), out))
    doc = {
        "plan": plan.to_dict(),
        "code_version": plan.code_version,
        "params": plan.params,
        "thresholds": th,
        "requirements": {k: {"metric": r.metric, "kind": r.kind, "why": r.why} for k, r in REQUIREMENTS.items()},
        "minimum": mins,
        "confirmation": None
        if conf is None
        else {
            "params": conf["params"],
            "result": status(check(conf, th)),
            "checks": check(conf, th),
            "metrics": conf["metrics"],
        },
        "warnings": warnings,
        "wall_s": time.perf_counter() - t0,
        "points": [{**r, "checks": check(r, th), "result": status(check(r, th))} for r in records],
        "files": files,
    }
    write_json(out / "sweep.json", doc)
    if not quiet:
        print(table(records, list(plan.params), th, spread=len(plan.realizations) > 1))
        print()
        print(
            "requirements: "
            + ", ".join(
                f"{k} {'<=' if REQUIREMENTS[k].kind == 'max' else '>='} {v:g}" for k, v in th.items() if v is not None
            )
            + "; off: "
            + (", ".join(k for k, v in th.items() if v is None) or "none")
        )
        for line in minimum_lines(mins, plan.params, fs_out):
            print(line)
        if conf is not None:
            c = check(conf, th)
            vals = ", ".join(f"{n}={v}" for n, v in conf["params"].items())
            print(
                f"confirmation point ({vals}): {status(c)}"
                + ("" if status(c) == "pass" else f" ({', '.join(k for k, v in c.items() if v != 'pass')})")
            )
        for w in found:
            print(f"warning: {w}")
        print(f"{time.perf_counter() - t0:.1f} s")
        for v in files.values():
            print(f"wrote {v}")
    return {"records": records, "minimum": mins, "confirmation": conf, "thresholds": th, "plan": plan, "files": files}
