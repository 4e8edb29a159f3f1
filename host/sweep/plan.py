"""What a sweep runs on, checked before any work: the scenario, antennas, seeds, window and grid points.

The swept scenario is a LEO scenario (host.scenario.LeoScenario) narrowed by the command line:

* ``--antennas all | N | outer:N``: every antenna, the first N of the array (for the ATA-350-like
  layout the ATA-42 comes first), or the N farthest from the array centre (the longest baselines:
  the fastest fringes and the hardest nulls, a stand-in for the full array at a fraction of the
  cost).  Default :data:`REDUCED`: 8.
* ``--pols``: default the scenario's first pol (the pols see the same geometry; both double the cost).
* ``--ms``: settle + window.  Default :data:`REDUCED`: 0.1 ms settle and a 1 ms window.
* ``--seeds K``: every point runs on K input realizations, seed s + k with the LEO's elevation at the
  middle of the window stepped by :data:`LEO_STEP_DEG` (0, +1, -1, +2, ... degrees): the worst case
  decides, the spread is reported.

Parameters of kind ``"epoch"`` (slopes, delay rates, update rates, the fit) act within a coefficient
epoch: the window must hold :data:`MIN_EPOCHS` update periods of the slowest swept rate.  A window
the user did not set is lengthened to that (a note says so); a window the user set (``--ms``,
``[sweep.scenario] window_ms``) shorter than one period is refused, and one shorter than MIN_EPOCHS
periods is swept with a warning and an ``unexercised`` flag.  A scenario whose nulls the selected antennas cannot
form is refused before any work, with what to change.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field

import numpy as np

from ifproc.datapath.config import Config
from ifproc.errors import ConfigError, as_int

from .params import MAX_POINTS, PARAMS, POINTS_LIMIT, SIM_ADC_MAX_BITS, SweepError, parse_values, reference_dict

REDUCED = {"antennas": "8", "settle_ms": 0.1, "window_ms": 1.0}  # the default: ~0.5 s a point on ATA-42
MIN_EPOCHS = 2  # update periods of the slowest swept rate in the window, for "epoch" parameters
WINDOW_STEP_MS = 0.1  # a lengthened window is a whole number of these (a multiple of every DFT bin in use)
LEO_STEP_DEG = 1.0  # LEO elevation step between input realizations (--seeds)
MAX_SEEDS = 16
# Scenario fields that set the ideal (float model) weights but not the ADC samples: the null design.
NULL_DESIGN_FIELDS = ("null_points", "depth_db", "method")
# Scenario fields that do not change the ADC samples (everything else keys the input cache).
NOT_INPUT_FIELDS = ("name", "null_bandwidth_hz", *NULL_DESIGN_FIELDS, "coeff_fit", "coeff_period_samples")


def digest(obj) -> str:
    """A short content hash of plain data (keys of points, inputs, references)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=list).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Realization:
    """One input realization of the scenario: the noise seed and the LEO's elevation mid-window."""

    seed: int
    leo_elevation_deg: float


@dataclass(frozen=True)
class Point:
    """One grid point: the swept values, the full configuration they give (every width) and the
    scenario fields they set beyond the plan's (the fit, the null design)."""

    params: dict
    config: dict  # Config.to_dict(): topology, rates (the point's update period), every width and mode
    key: str
    scenario: dict = field(default_factory=dict)  # LeoScenario fields: coeff_fit, depth_db, method, null_points

    @property
    def null_design(self) -> dict:
        """The scenario fields of the point that set its ideal weights (:data:`NULL_DESIGN_FIELDS`)."""
        return {k: v for k, v in self.scenario.items() if k in NULL_DESIGN_FIELDS}

    @property
    def period_samples(self) -> int:
        return self.config["rates"]["coeff_period_samples"]


@dataclass
class Plan:
    """Everything a sweep runs on; pickled to every worker.

    ``notes`` say what was changed and why (a lengthened window, an update period from --config);
    ``warnings`` what the scenario cannot judge; ``flags`` the same per parameter for the JSON.
    """

    scenario_name: str
    scenario: object  # LeoScenario: the first realization, without a point's update period
    antennas: tuple[str, ...]
    antenna_spec: str
    realizations: tuple[Realization, ...]
    params: dict[str, list]
    base_config: dict
    points: list[Point]
    code_version: str
    window_pinned: bool
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    flags: dict[str, list[dict]] = field(default_factory=dict)

    def scenario_for(self, period_samples: int, r: Realization, **fields):
        """The LeoScenario with update period `period_samples` on realization `r`, and `fields` (a point's
        :attr:`Point.scenario`) replaced."""
        return dataclasses.replace(
            self.scenario,
            seed=r.seed,
            leo_elevation_deg=r.leo_elevation_deg,
            coeff_period_samples=period_samples,
            **fields,
        )

    def null_designs(self, points) -> list[dict]:
        """The distinct null designs of `points` (:attr:`Point.null_design`; {} is the scenario's own)."""
        return list({digest(p.null_design): p.null_design for p in points}.values())

    def reference(self, config: dict) -> dict:
        """The wide-width reference of a point's configuration (the beam SNR's): every width of
        host.sweep.params.REFERENCE and the widest ADC of the plan's points, so that a point's own
        ADC quantization counts in its SNR where ``adc.bits`` is swept (elsewhere it is the point's
        ADC: the SNR is the datapath's own error)."""
        adcs = [p.config["adc"] for p in self.points] + [config["adc"]]
        return reference_dict(config, max(adcs, key=lambda a: a["bits"]))

    def input_key(self, r: Realization, adc: dict) -> str:
        """Key of the ADC input of realization `r` in ADC format `adc` (config dict's ``adc``)."""
        sc = {
            f.name: getattr(self.scenario, f.name)
            for f in dataclasses.fields(self.scenario)
            if f.name not in (*NOT_INPUT_FIELDS, "config")
        }
        sc.update(seed=r.seed, leo_elevation_deg=r.leo_elevation_deg)
        rates = {k: self.base_config["rates"][k] for k in ("fs_in_hz", "fs_out_hz")}
        adc_fmt = {k: adc[k] for k in ("signed", "bits", "frac")}
        return digest(
            {"scenario": sc, "antennas": self.antennas, "adc": adc_fmt, "rates": rates, "code": self.code_version}
        )

    def point(self, values: dict) -> Point:
        """The grid point with `values` (every swept parameter), validated; raises SweepError naming it."""
        label = ", ".join(f"{n}={v}" for n, v in values.items())
        d = json.loads(json.dumps(self.base_config))
        s = {"coeff_period_samples": d["rates"]["coeff_period_samples"]}
        canonical = {}
        for n in sorted(values, key=lambda n: PARAMS[n].frac_of is not None):  # a fraction after its width's tie
            try:
                canonical[n] = PARAMS[n].check(values[n])
            except SweepError as e:
                raise SweepError(f"point ({label}): {n}: {values[n]!r} {e}") from None
            try:
                PARAMS[n].apply(d, s, canonical[n])
            except SweepError as e:
                raise SweepError(f"point ({label}): {n} = {canonical[n]}: {e}") from None
        values = {n: canonical[n] for n in values}
        if "adc.bits" in values and values["adc.bits"] > SIM_ADC_MAX_BITS:
            raise SweepError(
                f"point ({label}): adc.bits {values['adc.bits']} exceeds {SIM_ADC_MAX_BITS}, "
                "the host simulator's int16 ADC codes"
            )
        d["rates"]["coeff_period_samples"] = s.pop("coeff_period_samples")
        from ..scenario import ScenarioError

        try:
            cfg = Config.from_dict(d, source=f"point ({label})")
        except ConfigError as e:  # from_dict's messages start with the source: the point
            raise SweepError(str(e)) from None
        try:
            dataclasses.replace(self.scenario, coeff_period_samples=d["rates"]["coeff_period_samples"], **s)
            Config.from_dict(
                reference_dict(cfg.to_dict(), {"signed": True, "bits": SIM_ADC_MAX_BITS, "frac": SIM_ADC_MAX_BITS - 1}),
                source=f"reference for point ({label})",
            )
        except (ConfigError, ScenarioError) as e:
            raise SweepError(f"point ({label}): {e}") from None
        cd = cfg.to_dict()
        key = digest(
            {
                "params": values,
                "config": cd,
                "scenario": self.scenario.to_dict(),
                "antennas": self.antennas,
                "realizations": [dataclasses.astuple(r) for r in self.realizations],
                "code": self.code_version,
            }
        )
        return Point(dict(values), cd, key, s)

    def describe(self) -> str:
        """One line: what is swept on."""
        sc = self.scenario
        els = sorted({r.leo_elevation_deg for r in self.realizations})
        seeds = [r.seed for r in self.realizations]
        return (
            f"scenario {self.scenario_name}: {sc.array.upper()}, {len(self.antennas)} antennas "
            f"({self.antenna_spec}), pol {','.join(sc.pols)}, {sc.freq_hz / 1e6:g} MHz, "
            f"{sc.null_points or 'auto'}-point null over {sc.null_bandwidth_hz / 1e6:g} MHz, "
            f"{sc.settle_ms:g} ms settle + {sc.window_ms:g} ms window, "
            f"{len(seeds)} input realization{'s' if len(seeds) > 1 else ''} (seed {', '.join(map(str, seeds))}; "
            f"LEO at {', '.join(f'{e:g}' for e in els)} deg)"
        )

    def to_dict(self) -> dict:
        """What the JSON records about the plan."""
        return {
            "scenario_name": self.scenario_name,
            "scenario": self.scenario.to_dict(),
            "antennas": list(self.antennas),
            "antenna_selection": self.antenna_spec,
            "realizations": [dataclasses.asdict(r) for r in self.realizations],
            "base_config": self.base_config,
            "code_version": self.code_version,
            "window_set_by_user": self.window_pinned,
            "notes": self.notes,
            "warnings": self.warnings,
        }


def select_antennas(array, spec: str, flag: str = "--antennas") -> tuple[tuple[str, ...], str]:
    """Antenna names and a label for ``all``, ``N`` (the first N) or ``outer:N`` (farthest from the centre)."""
    names = array.names
    s = str(spec).strip()
    if s == "all":
        return tuple(names), "all"
    outer = s.startswith("outer:")
    try:
        n = int(s[len("outer:") :] if outer else s)
    except ValueError:
        raise SweepError(f"{flag} {spec}: expected all, N or outer:N (N a whole number of antennas)") from None
    if not 1 <= n <= len(names):
        raise SweepError(f"{flag} {spec}: N = {n} must be in [1, {len(names)}] ({len(names)} antennas in the array)")
    if n == len(names):
        return tuple(names), "all"
    if not outer:
        return tuple(names[:n]), f"the first {n}"
    radius = np.hypot(array.enu_m[:, 0], array.enu_m[:, 1])
    keep = np.sort(np.argsort(-radius, kind="stable")[:n])  # array order among the N outermost
    return tuple(names[i] for i in keep), f"the {n} outermost, {radius[keep].min():.0f}-{radius.max():.0f} m out"


def parse_pols(spec) -> tuple[str, ...]:
    """``X``, ``Y``, ``X,Y`` (or a TOML list)."""
    items = spec if isinstance(spec, list) else str(spec).split(",")
    pols = tuple(str(p).strip() for p in items)
    if not pols or len(set(pols)) != len(pols) or not all(p in ("X", "Y") for p in pols):
        raise SweepError(f"--pols {spec}: expected X, Y or X,Y")
    return pols


def realizations(sc, k: int) -> tuple[Realization, ...]:
    """K realizations: seeds s, s+1, ... with the LEO elevation at 0, +1, -1, +2, ... LEO_STEP_DEG."""
    if as_int(k) is None or not 1 <= k <= MAX_SEEDS:
        raise SweepError(f"--seeds {k}: must be a whole number in [1, {MAX_SEEDS}]")
    out = []
    for i in range(k):
        step = (i + 1) // 2 * (1 if i % 2 else -1)
        el = sc.leo_elevation_deg + LEO_STEP_DEG * step
        if not 0 < el < 89.999:
            raise SweepError(
                f"--seeds {k}: realization {i + 1} puts the LEO at {el:g} deg elevation, outside (0, 89.999); "
                "give fewer seeds or a LEO elevation further from the horizon and the zenith"
            )
        out.append(Realization(sc.seed + i, el))
    return tuple(out)


def _prepare_or_refuse(plan: Plan, period: int, r: Realization, design: dict | None = None):
    """Register streams only (no samples) with null design `design` (scenario fields over the plan's);
    nulls the antennas cannot form are refused with what to change."""
    from ..leo.run import prepare
    from ..scenario import ScenarioError

    design = design or {}
    try:
        return prepare(
            plan.scenario_for(period, r, **design),
            Config.from_dict(plan.base_config),
            antennas=plan.antennas,
            simulate=False,
        )
    except ScenarioError as e:
        with_design = f" with the null design {', '.join(f'{k} = {v}' for k, v in design.items())}" if design else ""
        raise SweepError(
            f"{e}.  Scenario {plan.scenario_name} on {len(plan.antennas)} antennas ({plan.antenna_spec}){with_design} "
            "cannot null this band: sweep more antennas (--antennas all, or outer:N with a larger N), "
            "or set a narrower null_bandwidth_hz or a lower freq_hz in [sweep.scenario]"
        ) from None


def pin_null_points(plan: Plan) -> None:
    """A scenario that chooses its null points from the delay spread (null_points = 0) gets that count
    fixed, from the spread over the run: otherwise the count could follow the epoch grid, and so the
    update rate, and the points would not null the same band."""
    from ..model.delays import plane_wave_delay_s, spherical_wave_delay_s
    from ..model.weights import delay_spread_s
    from ..scenario import replace

    sc = plan.scenario
    if sc.null_points:
        return
    prep = _prepare_or_refuse(plan, plan.base_config["rates"]["coeff_period_samples"], plan.realizations[0])
    tr = prep.tracking_on
    t = tr.t0_s + np.linspace(0, prep.n_total, 9) / plan.base_config["rates"]["fs_out_hz"]
    enu = tr.array.enu_m
    dg = spherical_wave_delay_s(enu, tr.leo.position_enu_m(t)) - plane_wave_delay_s(enu, tr.source.direction_enu(t))
    k = len(sc.null_band.frequencies_hz(delay_spread_s(dg)))
    plan.scenario = replace(sc, null_points=k)
    plan.notes.append(
        f"null points: {k} over {sc.null_bandwidth_hz / 1e6:g} MHz (from the delay spread), fixed for every point"
    )


def check_nulls(plan: Plan) -> None:
    """Refuse, before any work, a scenario whose nulls the selected antennas cannot form (any realization,
    rate or null design)."""
    for r in plan.realizations:
        for period in sorted({p.period_samples for p in plan.points}):
            for design in plan.null_designs([p for p in plan.points if p.period_samples == period]):
                _prepare_or_refuse(plan, period, r, design)


def check_window(plan: Plan) -> None:
    """Lengthen (or refuse, or flag) a window that holds too few update periods for an epoch parameter."""
    epoch = [n for n in plan.params if PARAMS[n].kind == "epoch"]
    if not epoch:
        return
    fs_out = plan.base_config["rates"]["fs_out_hz"]
    slowest = max(p.period_samples for p in plan.points)
    period_ms = slowest / fs_out * 1e3
    sc = plan.scenario
    held = sc.window_ms / period_ms
    names = ", ".join(epoch)
    rate = f"{fs_out / slowest:g} Hz, {period_ms:g} ms per period"
    if held >= MIN_EPOCHS - 1e-9:
        return
    need_ms = math.ceil(MIN_EPOCHS * period_ms / WINDOW_STEP_MS - 1e-9) * WINDOW_STEP_MS
    if plan.window_pinned:
        if held < 1:
            raise SweepError(
                f"--ms {sc.settle_ms + sc.window_ms:g}: the {sc.window_ms:g} ms window holds {held:.2g} update "
                f"periods of the slowest swept rate ({rate}); {names} needs at least one whole period "
                f"({MIN_EPOCHS} to judge it): give --ms {sc.settle_ms + need_ms:g} or more, or leave --ms out "
                "to lengthen the window automatically"
            )
        text = (
            f"the {sc.window_ms:g} ms window holds {held:.2g} update periods of the slowest swept rate ({rate}); "
            f"judging {names} needs {MIN_EPOCHS} (--ms {sc.settle_ms + need_ms:g})"
        )
        plan.warnings.append(text)
        for n in epoch:
            plan.flags.setdefault(n, []).append({"flag": "unexercised", "reason": "short_window", "text": text})
        return
    from ..scenario import replace

    old = sc.window_ms
    plan.scenario = replace(sc, window_ms=round(need_ms, 6))
    plan.notes.append(
        f"window lengthened from {old:g} ms to {need_ms:g} ms: {names} needs {MIN_EPOCHS} update periods of the "
        f"slowest swept rate ({rate}) in the window"
    )


def config_file(path: str) -> tuple[Config, dict]:
    """A ``--config`` file for the sweep: its configuration and the tables it sets (for :func:`build_plan`).

    Raises
    ------
    SweepError
        A ``[topology]`` table (the sweep's antennas and pols are its own), or an invalid file.
    """
    from ifproc.datapath.config import read_toml

    raw = read_toml(path, SweepError)
    if "topology" in raw:
        raise SweepError(f"--config {path}: [topology] is set by the sweep (--antennas, --pols); remove it")
    try:
        cfg = Config.from_toml(path)
    except ConfigError as e:
        raise SweepError(f"--config {path}: {e}") from None
    return cfg, raw


def build_plan(
    params: dict[str, list],
    scenario_name: str = "default",
    scenario: dict | None = None,
    base: Config | None = None,
    config_tables: dict | None = None,
    antennas: str | None = None,
    pols=None,
    ms: float | None = None,
    seeds: int = 1,
    code_version: str = "",
    points: list[dict] | None = None,
) -> Plan:
    """Every grid point on the swept scenario, validated before any work.

    Parameters
    ----------
    params : dict of str to list
        The grid (:data:`host.sweep.params.PARAMS` names).
    scenario_name : str
        A built-in LEO scenario or a ``.toml`` file (host.scenario.load_scenario).
    scenario : dict, optional
        ``[sweep.scenario]``: LeoScenario fields that replace the scenario's (``n_antennas`` means
        ``--antennas N``; 0 all).
    base : Config, optional
        Base widths and modes (``--config``); the swept fields are replaced.
    config_tables : dict, optional
        What the ``--config`` file sets (:func:`config_file`): its update period (``[rates]
        coeff_period_samples``) is used instead of the scenario's and refused when the update rate
        is swept; a width the scenario file sets too, to another value, is refused.
    antennas, pols, ms, seeds
        ``--antennas``, ``--pols``, ``--ms``, ``--seeds`` (module docstring).
    code_version : str
        Keys the points and the cached inputs (host.sweep.store.code_version).
    points : list of dict, optional
        The points to validate instead of the whole grid (host.sweep.optimize: its start design;
        `params` then only names the fields and the values the window rule sees).

    Raises
    ------
    SweepError
        An unknown parameter or scenario field, a value Config or the scenario refuses, a window
        too short for an update-rate sweep, nulls the antennas cannot form.
    """
    from ..model.geometry import ata42, ata350
    from ..scenario import LeoScenario, ScenarioError, load_scenario, replace

    if not params:
        raise SweepError("no parameters to sweep: give --param NAME=VALUES (known: " + ", ".join(PARAMS) + ")")
    params = {n: parse_values(n, list(v) if isinstance(v, (list, tuple, range)) else v) for n, v in params.items()}
    size = math.prod(len(v) for v in params.values()) if points is None else len(points)
    if size > MAX_POINTS:
        raise SweepError(f"--param: {' x '.join(str(len(v)) for v in params.values())} = {size} points; {POINTS_LIMIT}")
    tables = config_tables or {}
    config_period = tables.get("rates", {}).get("coeff_period_samples")
    swept_rates = [n for n in params if n.startswith("rates.")]
    if len(swept_rates) > 1:
        raise SweepError(
            f"--param {swept_rates[1]}: sweep one of {', '.join(swept_rates)}, not both (the same register)"
        )
    if config_period is not None and swept_rates:
        raise SweepError(
            f"--config sets rates.coeff_period_samples = {config_period} and --param {swept_rates[0]} "
            "sweeps it: give one"
        )
    try:
        named = load_scenario(scenario_name)
    except ScenarioError as e:
        raise SweepError(f"--scenario: {e}") from None
    if not isinstance(named, LeoScenario):
        raise SweepError(
            f"--scenario {scenario_name}: kind {named.kind!r}; the sweep measures null depth and needs a 'leo' scenario"
        )
    for sec, body in named.config.items():
        for k, v in body.items() if isinstance(body, dict) else ():
            mine = tables.get(sec, {}).get(k) if isinstance(tables.get(sec), dict) else None
            if mine is not None and mine != v:
                raise SweepError(
                    f"--config sets {sec}.{k} = {mine!r} and scenario {scenario_name} sets {v!r}: the scenario's "
                    "would win; set it in one place"
                )
    over = dict(scenario or {})
    known = {f.name for f in dataclasses.fields(LeoScenario)} - {"config", "name"}
    for k in over:
        if k not in known:
            raise SweepError(f"[sweep.scenario]: unknown key {k!r} (known: {', '.join(sorted(known))})")
    if "n_antennas" in over:
        n = over.pop("n_antennas")
        if antennas is None:
            antennas = "all" if n == 0 else str(n)
    over_pols = over.pop("pols", None)
    pol = parse_pols(pols) if pols is not None else parse_pols(over_pols) if over_pols is not None else named.pols[:1]
    pinned = ms is not None or "window_ms" in over
    timing = {k: v for k, v in REDUCED.items() if k != "antennas" and k not in over}
    if config_period is not None:
        over["coeff_period_samples"] = config_period
    try:
        sc = replace(named, **{**timing, **over, "pols": pol})
    except ScenarioError as e:
        raise SweepError(f"[sweep.scenario]: {e}") from None
    if ms is not None:
        try:
            sc = sc.with_duration_ms(ms)
        except ScenarioError as e:  # the message names --ms
            raise SweepError(str(e)) from None
    arr = ata42() if sc.array == "ata42" else ata350()
    quick = antennas is None
    if quick:  # the reduced default, or the scenario's own count if that is smaller
        antennas = str(min(int(REDUCED["antennas"]), sc.n_antennas or len(arr)))
    names, label = select_antennas(arr, antennas)
    try:
        sc = replace(sc, n_antennas=len(names))
    except ScenarioError as e:
        raise SweepError(f"--antennas: {e}") from None
    try:
        base_cfg = sc.configure(base, source="--config" if base is not None else None)
    except ScenarioError as e:  # a width the LEO simulation cannot run, a run too large for memory
        raise SweepError(str(e)) from None
    plan = Plan(
        scenario_name=scenario_name,
        scenario=sc,
        antennas=names,
        antenna_spec=label,
        realizations=realizations(sc, seeds),
        params={n: list(v) for n, v in params.items()},
        base_config=base_cfg.to_dict(),
        points=[],
        code_version=code_version,
        window_pinned=pinned,
    )
    if quick:
        plan.notes.append(
            f"a quick check: {antennas} antennas, one realization unless --seeds (the reduced default); its "
            "minima can move on the full array (--antennas all --seeds 3): quote those"
        )
    if config_period is not None:
        fs = plan.base_config["rates"]["fs_out_hz"]
        plan.notes.append(f"update period from --config: {config_period} samples ({fs / config_period:g} Hz)")
    names_ = list(params)
    grid = (
        points
        if points is not None
        else [dict(zip(names_, c)) for c in itertools.product(*(params[n] for n in names_))]
    )
    plan.points = [plan.point(v) for v in grid]
    check_window(plan)
    pin_null_points(plan)
    plan.points = [plan.point(v) for v in grid]  # rekeyed: the window and the null points may have changed
    check_nulls(plan)
    return plan
