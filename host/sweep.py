"""`ifproc sweep`: the smallest register and datapath widths that meet the paper's requirements.

A sweep is a Cartesian grid of configuration points (parameters in :data:`PARAMS`).  Every point
runs the end-to-end LEO scenario of host.run (reduced: 8 antennas, one pol, 1.1 ms, so a point
costs about a second) through the bit-exact emulator, with the emulator's taps captured, and
measures against the float model:

* coefficient error: the emulator's coeff tap a + ib (after coeff.out) against the ideal c_j(t)
  that the host computes (host.streams.coefficients at the model delay), on a grid of samples
  covering at least one full coefficient epoch, every path: phase error (deg) = |arg(c_fx / c)|,
  amplitude error (%) = 100 (|c_fx| / |c| - 1); max and RMS.
* delay error (input samples): the delay the datapath applies, i.e. the delay register line
  tau0 + floor(tau1 dn / 2**rate_shift) after the resampler rounds the position to the 1/n_phases
  grid (U = floor(P n_phases + 1/2), docs/fixed-point.md section 4), minus the ideal geometric set
  delay (host.delays.set_delay_s) at the same output sample; max |.| and RMS.
* beam SNR (dB): 10 log10(sum |y_ref|^2 / sum |y - y_ref|^2) over the measurement window, y_ref the
  beam output of a wide-width reference, a stand-in for a float model (host.run's float model
  has no time-domain beam): the same scenario and ADC samples through a configuration whose every
  width is at its int64-safe maximum (REFERENCE below: 30-bit coefficients, 1024 FIR phases, 24
  delay fraction bits, 32-bit beams; the same 8-bit ADC).  Its own rounding is not zero, so the SNR
  is a lower bound on the datapath's distance from the ideal, not an absolute figure.
* null depth (dB): host.run's in-band RFI power, nulling on re nulling off (fixed point), and
  the float model's for comparison.
* saturations: datapath saturations (fir, coeff, product, beam), register saturations (the host's
  clipped loads) and ADC clips.

Requirements (defaults from the paper, all configurable): phase <= 1 deg, amplitude <= 1 %, null
depth <= -50 dB, delay <= 0.1 sample.  Minimum width per parameter: see :func:`minimum_widths`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ifproc.datapath.config import Config, read_toml
from ifproc.errors import ConfigError, IfprocError

SIM_ADC_MAX_BITS = 8  # host.simulate writes int8 ADC codes


class SweepError(IfprocError):
    pass


# -- parameters -----------------------------------------------------------------------------------
# name -> (description, larger value is finer?, setter on the config dict and scenario kwargs)
def _set_fmt(d, key, bits, frac):
    d[key] = {**d[key], "bits": bits, "frac": frac}


def _p_reg(d, s, v):
    d["coeff"]["reg_bits"], d["coeff"]["reg_frac"] = v, v - 2


def _p_tap(d, s, v):
    d["fir"]["tap_bits"], d["fir"]["tap_frac"] = v, v - 2


PARAMS: dict[str, tuple[str, bool, object]] = {
    "coeff.reg_bits": ("a0/b0 width (reg_frac = reg_bits - 2: range [-2, 2))", True, _p_reg),
    "coeff.slope_bits": ("a1/b1 width", True, lambda d, s, v: d["coeff"].__setitem__("slope_bits", v)),
    "coeff.slope_shift": ("a1/b1 extra fraction bits", True, lambda d, s, v: d["coeff"].__setitem__("slope_shift", v)),
    "coeff.out.bits": (
        "coefficient output width (frac = bits - 2)",
        True,
        lambda d, s, v: _set_fmt(d["coeff"], "out", v, v - 2),
    ),
    "fir.tap_bits": ("FIR tap width (tap_frac = tap_bits - 2)", True, _p_tap),
    "fir.n_phases": ("FIR phases (delay grid 1/n_phases)", True, lambda d, s, v: d["fir"].__setitem__("n_phases", v)),
    "fir.out.bits": ("FIR output width (frac = bits - 2)", True, lambda d, s, v: _set_fmt(d["fir"], "out", v, v - 2)),
    "product.bits": ("complex product width (frac = bits - 2)", True, lambda d, s, v: _set_fmt(d, "product", v, v - 2)),
    "beam.bits": (
        "beam output width (frac = bits - 8: 8 integer bits kept)",
        True,
        lambda d, s, v: _set_fmt(d, "beam", v, v - 8),
    ),
    "delay.frac_bits": ("delay fraction bits", True, lambda d, s, v: d["delay"].__setitem__("frac_bits", v)),
    "adc.bits": ("ADC width (frac = bits - 1: [-1, 1))", True, lambda d, s, v: _set_fmt(d, "adc", v, v - 1)),
    "rates.coeff_period_samples": (
        "output samples per coefficient epoch (smaller is finer)",
        False,
        lambda d, s, v: s.__setitem__("coeff_period_samples", v),
    ),
}

METRICS = (
    "phase_max_deg",
    "phase_rms_deg",
    "amp_max_pct",
    "amp_rms_pct",
    "delay_max_samples",
    "delay_rms_samples",
    "snr_db",
    "null_depth_db",
    "float_null_depth_db",
    "sat_datapath",
    "sat_registers",
    "adc_clips",
)
# requirement name -> (metric, kind): "max" means metric <= limit, "min" means metric >= limit
REQUIREMENTS = {
    "phase_deg": ("phase_max_deg", "max"),
    "amp_pct": ("amp_max_pct", "max"),
    "null_db": ("null_depth_db", "max"),
    "delay_samples": ("delay_max_samples", "max"),
    "snr_db": ("snr_db", "min"),
    "saturations": ("sat_datapath", "max"),
}
PAPER_THRESHOLDS = {"phase_deg": 1.0, "amp_pct": 1.0, "null_db": -50.0, "delay_samples": 0.1}

SWEEP_SCENARIO = {"n_antennas": 8, "pols": ("X",), "settle_ms": 0.1, "window_ms": 1.0}  # > 1 epoch at 1 kHz
REFERENCE = {  # the wide-width reference for the beam SNR: every width at its int64-safe maximum
    "coeff": {
        "reg_bits": 32,
        "reg_frac": 30,
        "slope_bits": 32,
        "slope_shift": 15,
        "out": {"signed": True, "bits": 30, "frac": 28},
    },
    "fir": {"n_phases": 1024, "tap_bits": 26, "tap_frac": 24, "out": {"signed": True, "bits": 30, "frac": 28}},
    "product": {"signed": True, "bits": 32, "frac": 30},
    "beam": {"signed": True, "bits": 32, "frac": 24},
    "delay": {"frac_bits": 24},
    "adc": {"signed": True, "bits": 8, "frac": 7},
}


def parse_values(name: str, spec) -> list[int]:
    """'8:18:2' (inclusive start:stop[:step]), '8,16,32', a single int, or a TOML list."""
    if name not in PARAMS:
        raise SweepError(f"--param {name}: unknown parameter (known: {', '.join(PARAMS)})")
    if isinstance(spec, list):
        vals = spec
    elif isinstance(spec, int) and not isinstance(spec, bool):
        vals = [spec]
    elif isinstance(spec, str):
        try:
            parts = [int(x) for x in spec.split(":" if ":" in spec else ",")]
        except ValueError:
            raise SweepError(
                f"--param {name}={spec}: not a range start:stop[:step] or a list a,b,c of integers"
            ) from None
        if ":" in spec:
            if len(parts) not in (2, 3):
                raise SweepError(f"--param {name}={spec}: a range is start:stop or start:stop:step (inclusive)")
            lo, hi, step = (*parts, 1) if len(parts) == 2 else parts
            if step <= 0 or hi < lo:
                raise SweepError(f"--param {name}={spec}: a range start:stop:step needs start <= stop and step > 0")
            vals = list(range(lo, hi + 1, step))
        else:
            vals = parts
    else:
        raise SweepError(f"{name}: {spec!r} is not a range or a list of integers")
    if not vals or not all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        raise SweepError(f"{name}: {spec!r}: need at least one integer value")
    if len(set(vals)) != len(vals):
        raise SweepError(f"{name}: {spec!r}: repeated values")
    return list(vals)


def parse_cli_params(items: list[str]) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for it in items:
        if "=" not in it:
            raise SweepError(f"--param {it}: expected NAME=VALUES, e.g. coeff.reg_bits=8:18:2")
        name, spec = it.split("=", 1)
        name = name.strip()
        if name in out:
            raise SweepError(f"--param {name}: given twice")
        out[name] = parse_values(name, spec.strip())
    return out


def load_toml(path: str) -> dict:
    """[sweep.params] NAME = "lo:hi:step" | [values]; [sweep.thresholds]; [sweep.scenario] overrides."""
    data = read_toml(path, SweepError)
    sw = data.get("sweep")
    if not isinstance(sw, dict) or set(data) != {"sweep"}:
        raise SweepError(f"{path}: expected one [sweep] table (with [sweep.params])")
    for k in sw:
        if k not in ("params", "thresholds", "scenario"):
            raise SweepError(f"{path}: unknown key sweep.{k} (known: params, thresholds, scenario)")

    def flat(d, pre=""):  # fir.n_phases = [...] is a dotted key: nested tables in TOML
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{pre}{k}.")
            else:
                yield f"{pre}{k}", v

    params = {n: parse_values(n, v) for n, v in flat(sw.get("params", {}))}
    return {"params": params, "thresholds": sw.get("thresholds", {}), "scenario": sw.get("scenario", {})}


# -- points -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Point:
    params: dict
    config: dict  # Config.to_dict() of the point
    scenario: dict  # LeoScenario kwargs
    key: str


def _hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=list).encode()).hexdigest()[:16]


def build_points(
    params: dict[str, list[int]],
    base: Config | None = None,
    scenario: dict | None = None,
    scenario_name: str = "default",
) -> list[Point]:
    """Every grid point, validated by Config before any work: raises SweepError naming the point."""
    from .scenario import LeoScenario, ScenarioError, load_scenario

    if not params:
        raise SweepError("no parameters to sweep: give --param NAME=VALUES (known: " + ", ".join(PARAMS) + ")")
    for n in params:
        if n not in PARAMS:
            raise SweepError(f"{n}: unknown parameter (known: {', '.join(PARAMS)})")
    base_d = (base or Config()).to_dict()
    try:
        named = load_scenario(scenario_name)
        if not isinstance(named, LeoScenario):
            raise SweepError(
                f"--scenario {scenario_name}: kind {named.kind!r}; the sweep measures null depth "
                "and needs a 'leo' scenario"
            )
        rs0 = dataclasses.replace(named, **{**SWEEP_SCENARIO, **(scenario or {})})
    except (ScenarioError, TypeError) as e:
        raise SweepError(f"scenario: {e}") from None
    rs0_d = {**dataclasses.asdict(rs0), "pols": list(rs0.pols)}
    names = list(params)
    points = []
    for combo in itertools.product(*(params[n] for n in names)):
        pv = dict(zip(names, combo))
        label = ", ".join(f"{n}={v}" for n, v in pv.items())
        d = json.loads(json.dumps(base_d))
        s = dict(rs0_d)
        for n, v in pv.items():
            PARAMS[n][2](d, s, v)
        if "adc.bits" in pv and pv["adc.bits"] > SIM_ADC_MAX_BITS:
            raise SweepError(
                f"point ({label}): adc.bits {pv['adc.bits']} exceeds {SIM_ADC_MAX_BITS}, "
                "the host simulator's int8 ADC codes"
            )
        d["rates"]["coeff_period_samples"] = s["coeff_period_samples"]
        try:
            cfg = Config.from_dict(d, source=f"point ({label})")
            LeoScenario(**{**s, "pols": tuple(s["pols"])})
            Config.from_dict(_reference_dict(cfg.to_dict()), source=f"reference for point ({label})")
        except (ConfigError, ScenarioError) as e:
            raise SweepError(str(e) if str(e).startswith("point") else f"point ({label}): {e}") from None
        cd = cfg.to_dict()
        points.append(Point(pv, cd, s, _hash({"params": pv, "config": cd, "scenario": s})))
    return points


def _reference_dict(cd: dict) -> dict:
    d = json.loads(json.dumps(cd))
    for sec, body in REFERENCE.items():
        if sec in ("product", "beam", "adc"):
            d[sec] = {**d[sec], **body}
        else:
            for k, v in body.items():
                d[sec][k] = {**d[sec][k], **v} if isinstance(v, dict) else v
    return d


# -- one point ---------------------------------------------------------------------------------------
def _run(cfg_d: dict, sc_d: dict):
    """Run the scenario for one configuration; also return its beams and coefficient taps (int64)."""
    from .run import run_scenario
    from .scenario import LeoScenario

    rs = LeoScenario(**{**sc_d, "pols": tuple(sc_d["pols"])})
    blocks: list = []

    def keep(r) -> None:
        blocks.append((r.first_sample, r.n_samples, r.beams.numpy().copy(), r.taps["coeff"].numpy().copy()))

    run = run_scenario(
        rs, out_dir=None, record=False, plot=False, n_threads=1, base_config=Config.from_dict(cfg_d), on_block=keep
    )
    n_total = run.figures["output_samples"]
    beams = np.zeros((blocks[0][2].shape[0], n_total, 2), np.int64)
    coeff = np.zeros((blocks[0][3].shape[0], n_total, 2), np.int64)
    for lo, n, b, c in blocks:
        hi = min(lo + n, n_total)
        if hi > lo:
            beams[:, lo:hi], coeff[:, lo:hi] = b[:, : hi - lo], c[:, : hi - lo]
    return run, beams, coeff


_REF_CACHE: dict = {}


def _reference_beams(cfg_d: dict, sc_d: dict) -> np.ndarray:
    key = _hash({"c": _reference_dict(cfg_d)["rates"], "s": sc_d})
    if key not in _REF_CACHE:
        run, beams, _ = _run(_reference_dict(cfg_d), sc_d)
        _REF_CACHE.clear()
        _REF_CACHE[key] = beams * 2.0**-run.config.beam.format.frac
    return _REF_CACHE[key]


def evaluate_point(point: Point) -> dict:
    """All metrics of one point (runs the scenario twice at most: the point, and its cached reference)."""
    from .delays import bulk_delay_s, set_delay_s
    from .streams import coefficients

    t_start = time.perf_counter()
    run, beams, coeff = _run(point.config, point.scenario)
    cfg = run.config
    fig = run.figures
    topo = cfg.topology
    n_total = fig["output_samples"]
    fs_in, fs_out = float(cfg.rates.fs_in_hz), float(cfg.rates.fs_out_hz)
    r_num, r_den = cfg.rates.ratio
    n_s = np.unique(np.linspace(0, n_total - 1, 1024).astype(np.int64))  # covers >= one full epoch
    ph_err, amp_err, d_err = [], [], []
    cf = 2.0**-cfg.coeff.out.format.frac
    for b, (_, sc, st) in run.streams.items():
        e = np.searchsorted(st.delay_n, n_s, side="right") - 1
        dn = n_s - st.delay_n[e]
        tau_code = st.tau0[e].astype(np.int64) + ((st.tau1[e].astype(np.int64) * dn[:, None]) >> cfg.delay.rate_shift)
        t_abs = sc.t0_s + n_s / fs_out
        ants = np.arange(topo.n_antennas)
        model_s = set_delay_s(sc.array, sc.source.direction_enu(t_abs), bulk_delay_s(sc.array))[:, ants]
        c_id = coefficients(sc, t_abs, ants, [(0, 0)], model_s)[:, 0, :].astype(complex)  # (T, N)
        for p, (a, _pol, _tun, bb) in enumerate(topo.paths):
            if bb != b:
                continue
            c_fx = (coeff[p, n_s, 0] + 1j * coeff[p, n_s, 1]) * cf
            ratio = c_fx / c_id[:, a]
            ph_err.append(np.degrees(np.angle(ratio)))
            amp_err.append(100 * (np.abs(ratio) - 1))
        if b == 0:  # delay: the same registers for both beams
            ideal = model_s * fs_in
            pos = n_s[:, None] * (r_num / r_den)
            nph = cfg.fir.n_phases
            u = np.floor((pos - tau_code / 2.0**cfg.delay.frac_bits) * nph + 0.5)
            d_err.append((pos - u / nph) - ideal)  # applied (grid-rounded) delay - ideal geometric delay
    ph, am, de = (np.abs(np.concatenate([x.ravel() for x in v])) for v in (ph_err, amp_err, d_err))
    ref = _reference_beams(point.config, point.scenario)
    n_w0 = n_total - int(round(point.scenario["window_ms"] * 1e-3 * fs_out))
    y = beams[:, n_w0:] * 2.0**-cfg.beam.format.frac
    yr = ref[:, n_w0:]
    snr = 10 * math.log10(np.sum(yr**2) / max(np.sum((y - yr) ** 2), 1e-300))
    sat = fig["saturation_total"]
    return {
        "phase_max_deg": float(ph.max()),
        "phase_rms_deg": float(np.sqrt(np.mean(ph**2))),
        "amp_max_pct": float(am.max()),
        "amp_rms_pct": float(np.sqrt(np.mean(am**2))),
        "delay_max_samples": float(de.max()),
        "delay_rms_samples": float(np.sqrt(np.mean(de**2))),
        "snr_db": float(snr),
        "null_depth_db": float(fig["fixed"]["null_depth_db"]),
        "float_null_depth_db": float(fig["float"]["null_depth_db"]),
        "sat_datapath": int(sum(sat.values())),
        "sat_registers": int(sum(sum(v.values()) for v in fig["register_saturations"].values())),
        "adc_clips": int(fig["adc_clipped_components"]),
        "saturation_by_stage": {k: int(v) for k, v in sat.items()},
        "seconds": time.perf_counter() - t_start,
    }


def _evaluate_record(point: Point) -> dict:
    return {"key": point.key, "params": point.params, "metrics": evaluate_point(point)}


# -- requirements and minimum widths -----------------------------------------------------------------
def check(metrics: dict, thresholds: dict) -> dict[str, bool]:
    out = {}
    for name, limit in thresholds.items():
        if limit is None:
            continue
        metric, kind = REQUIREMENTS[name]
        v = metrics[metric]
        out[name] = bool(v <= limit) if kind == "max" else bool(v >= limit)
    return out


def parse_thresholds(items: list[str] | dict | None) -> dict:
    th = dict(PAPER_THRESHOLDS)
    pairs = items.items() if isinstance(items, dict) else [(i.split("=", 1) + [""])[:2] for i in (items or [])]
    for k, v in pairs:
        k = k.strip()
        if k not in REQUIREMENTS:
            raise SweepError(f"--require {k}: unknown requirement (known: {', '.join(REQUIREMENTS)})")
        if isinstance(v, str) and v.strip().lower() in ("", "none", "off"):
            th[k] = None
            continue
        try:
            th[k] = float(v)
        except (TypeError, ValueError):
            raise SweepError(f"--require {k}={v}: not a number (or 'off')") from None
    return th


def minimum_widths(records: list[dict], params: dict[str, list[int]], thresholds: dict) -> dict:
    """Per parameter P, the coarsest value v such that every point with P at v or finer passes, with the
    other parameters at their finest swept values (for a 1-D sweep: the smallest value from which on
    every point passes).  'finer' is larger for widths, smaller for rates.coeff_period_samples.
    None when no such value exists (the finest value fails)."""
    by = {tuple(sorted(r["params"].items())): r for r in records}
    out = {}
    for name, vals in params.items():
        finer = PARAMS[name][1]
        order = sorted(vals, reverse=not finer)  # coarse -> fine
        others = {n: (max(v) if PARAMS[n][1] else min(v)) for n, v in params.items() if n != name}
        ok = []
        for v in order:
            r = by.get(tuple(sorted({**others, name: v}.items())))
            ok.append(r is not None and all(check(r["metrics"], thresholds).values()))
        best = None
        for i in range(len(order) - 1, -1, -1):
            if not ok[i]:
                break
            best = order[i]
        out[name] = best
    return out


# -- the sweep ---------------------------------------------------------------------------------------
def read_done(path: Path) -> dict[str, dict]:
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                r = json.loads(line)
                done[r["key"]] = r
            except (json.JSONDecodeError, KeyError):
                continue  # a line cut short by an interruption
    return done


def _progress(done: int, total: int, t0: float) -> None:
    if sys.stderr.isatty():
        bar = "#" * round(30 * done / max(total, 1))
        sys.stderr.write(f"\rifproc sweep: [{bar:<30}] {done}/{total} points, {time.time() - t0:.0f} s")
        sys.stderr.flush()


def run_points(
    points: list[Point], out_dir: Path, workers: int | None = None, scheduler: str | None = None, on_done=None
) -> list[dict]:
    """Evaluate the points not already in out_dir/points.jsonl; append each as it finishes."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "points.jsonl"
    done = read_done(path)
    todo = [p for p in points if p.key not in done]
    total, t0 = len(points), time.time()
    n_done = total - len(todo)
    _progress(n_done, total, t0)
    with open(path, "a") as f:

        def finish(rec):
            nonlocal n_done
            f.write(json.dumps(rec) + "\n")
            f.flush()
            done[rec["key"]] = rec
            n_done += 1
            _progress(n_done, total, t0)
            if on_done:
                on_done(rec)

        if not todo:
            pass
        elif scheduler:
            from dask.distributed import Client, as_completed

            with Client(scheduler) as client:
                futs = client.map(_evaluate_record, todo, pure=False)
                try:
                    for fut in as_completed(futs):
                        finish(fut.result())
                finally:
                    client.cancel(futs)
        elif (workers or os.cpu_count() or 1) == 1 or len(todo) == 1:
            for p in todo:
                finish(_evaluate_record(p))
        else:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor
            from concurrent.futures import as_completed as cf_done

            n = min(workers or os.cpu_count() or 1, len(todo))
            with ProcessPoolExecutor(n, mp_context=mp.get_context("spawn")) as ex:
                futs = [ex.submit(_evaluate_record, p) for p in todo]
                try:
                    for fut in cf_done(futs):
                        finish(fut.result())
                except BaseException:
                    for fu in futs:
                        fu.cancel()
                    raise
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    return [done[p.key] for p in points]


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


TABLE_COLS = (
    "phase_max_deg",
    "phase_rms_deg",
    "amp_max_pct",
    "delay_max_samples",
    "snr_db",
    "null_depth_db",
    "sat_datapath",
    "sat_registers",
)


def table(records: list[dict], params: list[str], thresholds: dict) -> str:
    heads = list(params) + list(TABLE_COLS) + ["pass"]
    rows = []
    for r in records:
        c = check(r["metrics"], thresholds)
        fails = [k for k, ok in c.items() if not ok]
        rows.append(
            [str(r["params"][p]) for p in params]
            + [_fmt(r["metrics"][m]) for m in TABLE_COLS]
            + ["yes" if not fails else "no: " + ",".join(fails)]
        )
    w = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w[i]) for i, h in enumerate(heads))]
    lines += ["  ".join(x.rjust(w[i]) for i, x in enumerate(row)) for row in rows]
    return "\n".join(lines)


def write_outputs(records, params, thresholds, mins, out_dir: Path, meta: dict) -> dict:
    import csv

    files = {}
    cols = list(params) + list(METRICS) + ["pass"]
    with open(out_dir / "sweep.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in records:
            w.writerow(
                [r["params"][p] for p in params]
                + [r["metrics"][m] for m in METRICS]
                + [all(check(r["metrics"], thresholds).values())]
            )
    files["csv"] = str(out_dir / "sweep.csv")
    doc = {
        **meta,
        "params": params,
        "thresholds": thresholds,
        "minimum": mins,
        "points": [
            {**r, "pass": all(check(r["metrics"], thresholds).values()), "checks": check(r["metrics"], thresholds)}
            for r in records
        ],
    }
    with open(out_dir / "sweep.json", "w") as f:
        json.dump(doc, f, indent=2)
    files["json"] = str(out_dir / "sweep.json")
    files.update(plot(records, params, thresholds, out_dir))
    return files


PLOTS = (
    ("phase_max_deg", "phase_rms_deg", "coefficient phase error (deg)", "phase_deg", True),
    ("amp_max_pct", "amp_rms_pct", "coefficient amplitude error (%)", "amp_pct", True),
    ("delay_max_samples", "delay_rms_samples", "delay error (input samples)", "delay_samples", True),
    ("snr_db", None, "beam SNR vs wide-width reference (dB)", "snr_db", False),
    ("null_depth_db", "float_null_depth_db", "null depth (dB)", "null_db", False),
    ("sat_datapath", "sat_registers", "saturations", "saturations", False),
)


def plot(records, params, thresholds, out_dir: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    for name, _vals in params.items():
        others = [n for n in params if n != name]
        groups: dict = {}
        for r in records:
            groups.setdefault(tuple(r["params"][n] for n in others), []).append(r)
        fig, axes = plt.subplots(2, 3, figsize=(13, 7))
        for ax, (m, m2, label, req, logy) in zip(axes.ravel(), PLOTS):
            for gi, (g, rs) in enumerate(sorted(groups.items())[:8]):
                rs = sorted(rs, key=lambda r: r["params"][name])
                x = [r["params"][name] for r in rs]
                tag = ", ".join(f"{n}={v}" for n, v in zip(others, g))
                ax.plot(
                    x,
                    [max(r["metrics"][m], 1e-12) if logy else r["metrics"][m] for r in rs],
                    "o-",
                    color=f"C{gi}",
                    label=(tag + " " if tag else "") + m,
                )
                if m2:
                    ax.plot(
                        x,
                        [max(r["metrics"][m2], 1e-12) if logy else r["metrics"][m2] for r in rs],
                        "s--",
                        color=f"C{gi}",
                        alpha=0.5,
                        ms=4,
                        label=(tag + " " if tag else "") + m2,
                    )
            if thresholds.get(req) is not None:
                ax.axhline(thresholds[req], color="r", lw=1.2, ls=":", label=f"requirement {thresholds[req]:g}")
            if logy:
                ax.set_yscale("log")
            ax.set_xlabel(name)
            ax.set_title(label, fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6)
        fig.suptitle(f"ifproc sweep: metrics vs {name} (requirement lines dotted red)", fontsize=11)
        fig.tight_layout()
        p = out_dir / f"sweep_{name.replace('.', '_')}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        files[f"plot {name}"] = str(p)
    return files


def sweep(
    params: dict[str, list[int]],
    out_dir: str = "out/sweep",
    thresholds: dict | None = None,
    scenario: dict | None = None,
    scenario_name: str = "default",
    base: Config | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
) -> dict:
    th = parse_thresholds(thresholds)
    points = build_points(params, base, scenario, scenario_name)  # every point validated before any work
    out = Path(out_dir)
    t0 = time.perf_counter()
    records = run_points(points, out, workers, scheduler)
    mins = minimum_widths(records, params, th)
    meta = {
        "scenario": points[0].scenario
        if not any(n.startswith("rates.") for n in params)
        else {k: v for k, v in points[0].scenario.items() if k != "coeff_period_samples"},
        "base_config": points[0].config if len(points) == 1 else None,
        "wall_s": time.perf_counter() - t0,
    }
    files = write_outputs(records, params, th, mins, out, meta)
    if not quiet:
        print(
            f"ifproc sweep: {len(points)} points on scenario {scenario_name} (reduced: "
            f"{points[0].scenario['n_antennas']} antennas, {len(points[0].scenario['pols'])} pol, "
            f"{points[0].scenario['settle_ms'] + points[0].scenario['window_ms']:g} ms), "
            f"{meta['wall_s']:.1f} s"
        )
        print(table(records, list(params), th))
        print()
        print(
            "requirements: "
            + ", ".join(
                f"{k} {'<=' if REQUIREMENTS[k][1] == 'max' else '>='} {v:g}" for k, v in th.items() if v is not None
            )
        )
        for n, v in mins.items():
            print(
                f"minimum {n}: {v if v is not None else 'none of the swept values meets every requirement'}"
                + ("" if len(params) == 1 else "  (the other parameters at their finest swept values)")
            )
        for _k, v in files.items():
            print(f"wrote {v}")
    return {"records": records, "minimum": mins, "thresholds": th, "files": files}
