"""One point's figures: what the bit-exact datapath does at these widths, against the ideal.

Per input realization (host.sweep.plan.Realization) the point's configuration runs the scenario
through host.leo.run on the cached ADC input (host.sweep.store), one emulator thread, and is measured:

* coefficient error: the coefficient the datapath applies, a + ib after ``coeff.out``, computed from
  the loaded registers with the datapath's own arithmetic (ifproc.datapath.coeff.coeff_value, the
  executable specification that the emulator equals bit for bit), against the ideal c_j(t) of
  host.model.streams.coefficients at the model delay, on :data:`COEFF_SAMPLES` output samples spread
  over the run, every coefficient column (both pols share one), in units of the steering weight
  |w0| (Tracking.weight_scale): phase error (deg) = |arg(c_fx / c)| |c| / |w0|, amplitude error
  (%) = 100 | |c_fx| - |c| | / |w0|; max and RMS.  For a coefficient of magnitude |w0| these are
  its own phase and amplitude errors, the paper's +-1 deg and +-1 %; a nulled weight of smaller
  magnitude counts at its magnitude, as its error counts in the beam (relative errors of a weight
  passing near zero reach 180 deg and say nothing about the beam).  Nothing per path of the whole
  run is held.
* delay error (input samples): the delay the datapath applies (the register line after the
  resampler rounds the position to its 1/n_phases grid, docs/fixed-point.md section 4) minus the
  ideal geometric set delay, at the same samples; max |.| and RMS.
* beam SNR (dB): 10 log10(sum |y_ref|^2 / sum |y - y_ref|^2) over the window, y_ref the beams of the
  wide-width reference (host.sweep.params.REFERENCE: every width at its int64-safe maximum, the
  same 8-bit ADC, update period and modes) on the same input: a lower bound on the datapath's
  distance from an ideal one, since the reference rounds too.  Cached per (input, reference
  configuration): a width sweep computes it once.
* the null in two references (host.leo.measure.measure), fixed point and float model, with its
  noise floor: ``null_re_max_db``, the nulled beam's in-band power re the beam maximum (the
  paper's reference), and ``null_depth_db``, re the un-nulled beam toward the LEO (the rejection);
  null loss (dB): the fixed-point null re beam max minus the float model's, what the widths and
  the update rate cost against ideal weights in the same measurement.  ``null_floor_limited``: the
  residual lies below the floor of its bins; the figures are then the floor (upper bounds), not
  measurements.  Also the in-band RFI and the source gain.
* saturations: datapath words (fir, coeff, product, beam), register loads the host had to clip,
  ADC clips.

The worst realization decides each figure (:data:`WORST`); the spread over realizations is kept.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ifproc.datapath.config import Config
from ifproc.errors import IfprocError, need_int, need_number

from .params import PARAMS, SweepError
from .plan import Plan, Point, Realization, digest
from .store import Blocked, Store

COEFF_SAMPLES = 1024  # output samples of the coefficient and delay errors, spread over the run
# How the realizations combine into a point's figure: the worst case for requirements.
WORST = {
    "phase_max_deg": max,
    "phase_rms_deg": max,
    "amp_max_pct": max,
    "amp_rms_pct": max,
    "delay_max_samples": max,
    "delay_rms_samples": max,
    "snr_db": min,
    "null_re_max_db": max,
    "null_re_max_floor_db": max,
    "float_null_re_max_db": max,
    "null_depth_db": max,
    "null_loss_db": max,
    "null_floor_db": max,
    "float_null_depth_db": max,
    "source_gain_on_db": min,
    "null_cost_db": min,
    "sat_datapath": max,
    "sat_registers": max,
    "adc_clips": max,
}


def _input(plan: Plan, r: Realization, config: dict, store: Store):
    return store.open_input(plan.input_key(r, config["adc"]))


def _prepare(plan: Plan, config: dict, r: Realization, inp, fields: dict):
    from ..leo.run import prepare

    rs = plan.scenario_for(config["rates"]["coeff_period_samples"], r, **fields)
    return prepare(rs, Config.from_dict(config), antennas=plan.antennas, adc=(inp.samples, inp.clips), n_threads=1)


def _emulate(prep, inp):
    from ..leo.run import emulate

    beams, sat, _ = emulate(prep, on_block=lambda _blk: inp.release(), n_threads=1)
    inp.release()
    return beams, sat


def reference_key(plan: Plan, point: Point, r: Realization) -> str:
    ref = plan.reference(point.config)
    sc = {**plan.scenario.to_dict(), **point.scenario}  # the point's fit and null design shape the reference too
    return digest({"input": plan.input_key(r, ref["adc"]), "config": ref, "scenario": sc})


def reference_beams(plan: Plan, point: Point, r: Realization, store: Store) -> np.ndarray:
    """The wide-width reference's beam codes over the window, (n_beams, n_w, 2), computed once per key."""
    key = reference_key(plan, point, r)
    ref = plan.reference(point.config)

    def make():
        inp = _input(plan, r, ref, store)
        prep = _prepare(plan, ref, r, inp, point.scenario)
        beams, _ = _emulate(prep, inp)
        return beams[:, prep.n_w0 : prep.n_total], {"beam_frac": ref["beam"]["frac"], "what": "reference beams"}

    store.get_or_make("ref", key, make)
    return store.read_reference(key)


def requantize_array(v: np.ndarray, frac_in: int, rq) -> np.ndarray:
    """ifproc.datapath.fixed.requantize on an int64 array (every quantization and overflow mode), codes only."""
    from ifproc.datapath.fixed import Overflow, Quantization

    fmt, mode = rq.format, rq.quantization
    shift = frac_in - fmt.frac
    if shift <= 0:
        q = v << -shift
    else:
        q = v >> shift  # arithmetic: floors, as Python's >> does
        r = v - (q << shift)
        half = 1 << (shift - 1)
        up = {
            Quantization.TRN: np.zeros(v.shape, bool),
            Quantization.TRN_ZERO: (v < 0) & (r != 0),
            Quantization.RND: r >= half,
            Quantization.RND_ZERO: (r > half) | ((r == half) & (v < 0)),
            Quantization.RND_INF: (r > half) | ((r == half) & (v >= 0)),
            Quantization.RND_MIN_INF: r > half,
            Quantization.RND_CONV: (r > half) | ((r == half) & ((q & 1) == 1)),
        }[mode]
        q = q + up
    lo, hi = fmt.min_int, fmt.max_int
    if rq.overflow == Overflow.SAT_SYM and fmt.signed:
        lo = -hi
    bad = (q < lo) | (q > hi)
    if rq.overflow in (Overflow.SAT, Overflow.SAT_SYM):
        return np.clip(q, lo, hi)
    if rq.overflow == Overflow.SAT_ZERO:
        return np.where(bad, 0, q)
    return np.where(bad, ((q - fmt.min_int) % (1 << fmt.bits)) + fmt.min_int, q)  # WRAP


def applied_coefficients(prep, n_s: np.ndarray, beam: int) -> np.ndarray:
    """The coefficient codes (T, columns, 2) that the datapath applies at output samples `n_s`, from the
    loaded registers of `beam` (ifproc.datapath.coeff.coeff_value's arithmetic, vectorized)."""
    cfg = prep.config
    st = prep.streams[beam]
    e = np.searchsorted(st.coeff_n, n_s, side="right") - 1
    t = (n_s - st.coeff_n[e])[:, None]
    scale = 1 << cfg.coeff.slope_shift
    point = cfg.requant_points.coeff
    out = np.empty((len(n_s), st.a0.shape[1], 2), np.int64)
    for i, (r0, r1) in enumerate(((st.a0, st.a1), (st.b0, st.b1))):
        acc = r0[e].astype(np.int64) * scale + r1[e].astype(np.int64) * t
        out[..., i] = requantize_array(acc, point.frac_in, point.requant)
    return out


def sample_grid(n_total: int) -> np.ndarray:
    """The output samples of the coefficient and delay errors."""
    return np.unique(np.linspace(0, n_total - 1, COEFF_SAMPLES).astype(np.int64))


def float_doc(prep) -> dict:
    """The float model of `prep` (host.leo.measure.float_model: ideal weights, no registers or rounding) as plain
    data, with its null depth; it depends on the scenario geometry alone, not on a point."""
    from ..leo.measure import float_model, inband_and_max

    rs = prep.scenario
    fl = float_model(rs, prep.tracking_on, prep.tracking_off, prep.array, prep.leo, prep.source, prep.comb,
                     prep.n_w0, prep.n_w, float(prep.config.rates.fs_out_hz))  # fmt: skip
    inband, norm = inband_and_max(prep)
    return {
        "null_re_max_db": float(10 * np.log10(np.sum(fl["p"][0][inband]) / np.sum(norm[inband]))),
        "null_depth_db": float(10 * np.log10(np.sum(fl["p"][0][inband]) / np.sum(fl["p"][1][inband]))),
        "p": [fl["p"][0].tolist(), fl["p"][1].tolist()],
        "dense_hz": fl["dense_hz"].tolist(),
        "dense": [fl["dense"][0].tolist(), fl["dense"][1].tolist()],
        "gain_db": [fl["gain_db"][0], fl["gain_db"][1]],
    }


def ideal_coefficients(prep) -> np.ndarray:
    """The ideal coefficients (2 beams, T, N) on the sample grid: what the registers approximate."""
    from ..model.delays import bulk_delay_s, set_delay_s
    from ..model.streams import coefficients

    cfg = prep.config
    n_s = sample_grid(prep.n_total)
    sc = prep.tracking_on
    ants = np.arange(cfg.topology.n_antennas)
    t_abs = sc.t0_s + n_s / float(cfg.rates.fs_out_hz)
    model_s = set_delay_s(sc.array, sc.source.direction_enu(t_abs), bulk_delay_s(sc.array))[:, ants]
    return np.stack(
        [coefficients(tr, t_abs, ants, [(0, 0)], model_s)[:, 0, :] for tr in (prep.tracking_on, prep.tracking_off)]
    ).astype(np.complex128)


def float_model_from(doc: dict) -> dict:
    """host.leo.measure.float_model's result back from its cached form."""
    return {
        "p": {b: np.array(doc["p"][b]) for b in (0, 1)},
        "dense_hz": np.array(doc["dense_hz"]),
        "dense": {b: np.array(doc["dense"][b]) for b in (0, 1)},
        "gain_db": {b: doc["gain_db"][b] for b in (0, 1)},
    }


def coefficient_errors(prep, c_id: np.ndarray) -> dict:
    """Phase and amplitude error of the applied coefficients against `c_id` (2, T, N), and the
    applied delay's error (module docstring)."""
    from ..model.delays import bulk_delay_s, set_delay_s

    cfg = prep.config
    fs_in, fs_out = float(cfg.rates.fs_in_hz), float(cfg.rates.fs_out_hz)
    r_num, r_den = cfg.rates.ratio
    n_s = sample_grid(prep.n_total)
    cf = 2.0**-cfg.coeff.out.format.frac
    w0 = prep.tracking_on.weight_scale
    ph, am = [], []
    for b in (0, 1):
        code = applied_coefficients(prep, n_s, b)
        c_fx = (code[..., 0] + 1j * code[..., 1]) * cf
        mag = np.abs(c_id[b]) / w0  # in units of the steering weight (module docstring)
        ph.append((np.degrees(np.abs(np.angle(c_fx / c_id[b]))) * mag).ravel())
        am.append((100 * np.abs(np.abs(c_fx) - np.abs(c_id[b])) / w0).ravel())
    # Delay: the same registers for both beams.
    sc = prep.tracking_on
    ants = np.arange(cfg.topology.n_antennas)
    t_abs = sc.t0_s + n_s / fs_out
    model_s = set_delay_s(sc.array, sc.source.direction_enu(t_abs), bulk_delay_s(sc.array))[:, ants]
    st = prep.streams[0]
    e = np.searchsorted(st.delay_n, n_s, side="right") - 1
    dn = n_s - st.delay_n[e]
    tau_code = st.tau0[e].astype(np.int64) + ((st.tau1[e].astype(np.int64) * dn[:, None]) >> cfg.delay.rate_shift)
    pos = n_s[:, None] * (r_num / r_den)
    nph = cfg.fir.n_phases
    u = np.floor((pos - tau_code / 2.0**cfg.delay.frac_bits) * nph + 0.5)
    de = np.abs((pos - u / nph) - model_s * fs_in).ravel()  # applied (grid-rounded) minus ideal geometric delay
    ph_all, am_all = np.concatenate(ph), np.concatenate(am)
    return {
        "phase_max_deg": float(ph_all.max()),
        "phase_rms_deg": float(np.sqrt(np.mean(ph_all**2))),
        "amp_max_pct": float(am_all.max()),
        "amp_rms_pct": float(np.sqrt(np.mean(am_all**2))),
        "delay_max_samples": float(de.max()),
        "delay_rms_samples": float(np.sqrt(np.mean(de**2))),
    }


def evaluate_realization(plan: Plan, point: Point, r: Realization, store: Store) -> dict:
    """Every figure of `point` on realization `r` (module docstring)."""
    from ..leo.measure import measure

    t0 = time.perf_counter()
    inp = _input(plan, r, point.config, store)
    prep = _prepare(plan, point.config, r, inp, point.scenario)
    beams, sat = _emulate(prep, inp)
    c_id, _, doc = store.open("ideal", ideal_key(plan, r, point.null_design))
    fig, _ = measure(prep, beams, sat, float_model_from(doc["float_model"]))
    out = coefficient_errors(prep, np.asarray(c_id))
    ref = reference_beams(plan, point, r, store)
    y = beams[:, prep.n_w0 : prep.n_total] * 2.0**-prep.config.beam.format.frac
    yr = ref * 2.0 ** -plan.reference(point.config)["beam"]["frac"]
    snr = 10 * math.log10(np.sum(yr**2) / max(np.sum((y - yr) ** 2), 1e-300))
    fx = fig["fixed"]
    regs = {f"beam{b}.{k}": int(v) for b, d in fig["register_saturations"].items() for k, v in d.items() if v}
    out.update(
        {
            "snr_db": float(snr),
            "null_re_max_db": float(fx["null_re_max_db"]),
            "null_re_max_floor_db": float(fx["null_re_max_floor_db"]),
            "float_null_re_max_db": float(fig["float"]["null_re_max_db"]),
            "null_depth_db": float(fx["null_depth_db"]),
            "null_loss_db": float(fx["null_re_max_db"] - fig["float"]["null_re_max_db"]),
            "null_floor_db": float(fx["null_floor_db"]),
            "null_floor_limited": bool(fx["null_depth_floor_limited"]),
            "float_null_depth_db": float(fig["float"]["null_depth_db"]),
            "source_gain_on_db": float(fx["source_gain_on_db"]),
            "null_cost_db": float(fx["null_cost_db"]),
            "sat_datapath": int(sum(fig["saturation_total"].values())),
            "saturation_by_stage": {k: int(v) for k, v in fig["saturation_total"].items()},
            "sat_registers": int(sum(regs.values())),
            "register_saturations": regs,
            "adc_clips": int(fig["adc_clipped_components"]),
            "seconds": time.perf_counter() - t0,
        }
    )
    return out


def combine(per: list[dict]) -> tuple[dict, dict]:
    """The worst case over realizations (:data:`WORST`) and the spread [min, max] of each figure."""
    worst = {k: f(m[k] for m in per) for k, f in WORST.items()}
    i_null = max(range(len(per)), key=lambda i: per[i]["null_re_max_db"])
    worst["null_floor_limited"] = per[i_null]["null_floor_limited"]
    worst["saturation_by_stage"] = {
        k: max(m["saturation_by_stage"][k] for m in per) for k in per[0]["saturation_by_stage"]
    }
    spread = {k: [min(m[k] for m in per), max(m[k] for m in per)] for k in WORST}
    return worst, spread


def evaluate_point(plan: Plan, point: Point, out_dir: str) -> dict:
    """The record of one point: its values, every width, the figures per realization, worst case, spread."""
    t0 = time.perf_counter()
    store = Store(out_dir)
    per = [evaluate_realization(plan, point, r, store) for r in plan.realizations]
    worst, spread = combine(per)
    return {
        "key": point.key,
        "params": point.params,
        "config": point.config,
        "scenario": point.scenario,
        "metrics": worst,
        "spread": spread,
        "realizations": [
            {"seed": r.seed, "leo_elevation_deg": r.leo_elevation_deg, "metrics": m}
            for r, m in zip(plan.realizations, per)
        ],
        "seconds": time.perf_counter() - t0,
        "code_version": plan.code_version,
    }


COUNTS = ("sat_datapath", "sat_registers", "adc_clips")  # figures that count events: integers >= 0
_MISSING = object()


def check_record(rec: dict) -> None:
    """Refuse a point record (:func:`evaluate_point`'s, read back from the resume log) whose
    schema, types or ranges are wrong: every field there, the configuration valid, each figure a
    finite number (errors, seconds >= 0; dB any sign) or a count; SweepError naming the field."""
    try:
        rec = _fields(rec, "", ("key", "params", "config", "metrics", "spread", "realizations", "seconds"))
        if not (len(rec["key"]) == 16 and set(rec["key"]) <= set("0123456789abcdef")):
            raise SweepError(f"key: {rec['key']!r} is not a point key")
        for name, v in _table(rec["params"], "params").items():
            if name not in PARAMS:
                raise SweepError(f"params: {name!r} is not a sweep parameter")
            need_int(v, f"params.{name}")
        Config.from_dict(_table(rec["config"], "config"), source="config")
        _check_figures(rec["metrics"], "metrics", realization=False)
        for name in WORST:
            lo_hi = _table(rec["spread"], "spread").get(name, _MISSING)
            if not (isinstance(lo_hi, list) and len(lo_hi) == 2):
                raise SweepError(f"spread.{name}: {_shown(lo_hi)} is not a [min, max] pair")
            for k, v in enumerate(lo_hi):
                _check_figure(name, v, f"spread.{name}[{k}]")
        if not isinstance(rec["realizations"], list) or not rec["realizations"]:
            raise SweepError(f"realizations: {_shown(rec['realizations'])} is not a list of realizations")
        for k, r in enumerate(rec["realizations"]):
            r = _fields(r, f"realizations[{k}].", ("seed", "leo_elevation_deg", "metrics"))
            need_int(r["seed"], f"realizations[{k}].seed", 0)
            need_number(r["leo_elevation_deg"], f"realizations[{k}].leo_elevation_deg", -90, 90)
            _check_figures(r["metrics"], f"realizations[{k}].metrics", realization=True)
        need_number(rec["seconds"], "seconds", 0)
    except IfprocError as e:
        raise SweepError(str(e)) from None


def _check_figures(m, field: str, realization: bool) -> None:
    m = _table(m, field)
    for name in WORST:
        _check_figure(name, m.get(name, _MISSING), f"{field}.{name}")
    if not isinstance(m.get("null_floor_limited", _MISSING), bool):
        raise SweepError(f"{field}.null_floor_limited: {_shown(m.get('null_floor_limited', _MISSING))} is not a bool")
    for table in ("saturation_by_stage", "register_saturations") if realization else ("saturation_by_stage",):
        for k, v in _table(m.get(table, _MISSING), f"{field}.{table}").items():
            need_int(v, f"{field}.{table}.{k}", 0)
    if realization:
        need_number(m.get("seconds", _MISSING), f"{field}.seconds", 0)


def figure_kind(name: str) -> str:
    """What figure `name` is: ``count`` (an integer >= 0: events), ``level`` (dB: either sign) or
    ``magnitude`` (an error in deg, %, samples, or a time: >= 0)."""
    return "count" if name in COUNTS else "level" if name.endswith("_db") else "magnitude"


def _check_figure(name: str, v, field: str) -> None:
    if v is _MISSING:
        raise SweepError(f"{field}: missing")
    kind = figure_kind(name)
    if kind == "count":
        need_int(v, field, 0)
    else:
        need_number(v, field, 0 if kind == "magnitude" else None)


def _fields(rec, prefix: str, names: tuple[str, ...]) -> dict:
    rec = _table(rec, prefix.rstrip(".") or "record")
    missing = [n for n in names if n not in rec]
    if missing:
        raise SweepError(f"{prefix}{missing[0]}: missing")
    return rec


def _table(v, field: str) -> dict:
    if not isinstance(v, dict):
        raise SweepError(f"{field}: {_shown(v)} is not a table")
    return v


def _shown(v) -> str:
    return "missing" if v is _MISSING else repr(v)


def ideal_key(plan: Plan, r: Realization, design: dict | None = None) -> str:
    """Key of the float model and ideal coefficients of `r` with null design `design` (a point's
    :attr:`~host.sweep.plan.Point.null_design`; the plan's own when empty)."""
    sc = {**plan.scenario.to_dict(), **(design or {})}
    return digest({"input": plan.input_key(r, plan.base_config["adc"]), "scenario": sc})


def make_ideal(plan: Plan, r: Realization, out_dir: str, check=None, design: dict | None = None) -> dict:
    """The float model and ideal coefficients of `r` with null design `design` into the cache, unless
    there; returns the metadata.

    check(float_doc), if given, sees the float model first (:func:`float_doc`, seconds) and may raise
    before the ideal coefficients (tens of seconds on the full array) are computed."""
    from ..leo.run import prepare

    store = Store(out_dir)
    key = ideal_key(plan, r, design)

    def make():
        rs = plan.scenario_for(plan.base_config["rates"]["coeff_period_samples"], r, **(design or {}))
        prep = prepare(rs, Config.from_dict(plan.base_config), antennas=plan.antennas, simulate=False)
        doc = float_doc(prep)
        if check:
            check(doc)
        return ideal_coefficients(prep), {"float_model": doc, "what": "ideal coefficients on the sample grid"}

    store.get_or_make("ideal", key, make)
    doc = store.open("ideal", key)[2]
    if check:
        check(doc["float_model"])
    return doc


def make_input(plan: Plan, r: Realization, config: dict, out_dir: str, n_threads: int | None = None) -> str:
    """Simulate the ADC input of `r` in `config`'s ADC format into the cache, unless it is there."""
    from ..leo.run import prepare

    key = plan.input_key(r, config["adc"])
    store = Store(out_dir)
    rs = plan.scenario_for(plan.base_config["rates"]["coeff_period_samples"], r)
    cfg = Config.from_dict(config)

    def make():
        from ..leo.run import BLOCK_IN

        t0 = time.perf_counter()
        prep = prepare(rs, cfg, antennas=plan.antennas, n_threads=n_threads)
        stim = prep.stimulus
        return Blocked(stim.samples, BLOCK_IN), {
            "clips": int(stim.clips),
            "n_in": int(stim.samples.shape[1]),
            "seed": r.seed,
            "leo_elevation_deg": r.leo_elevation_deg,
            "antennas": list(plan.antennas),
            "adc": {k: config["adc"][k] for k in ("signed", "bits", "frac")},
            "scenario": plan.scenario.to_dict(),
            "code_version": plan.code_version,
            "simulate_s": time.perf_counter() - t0,
        }

    store.get_or_make("adc", key, make)
    return key
