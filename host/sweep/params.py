"""The swept parameters: names, what each sets, which way is finer, how values are written.

A parameter sets fields of the point's configuration (``Config.to_dict()`` form) and, for the update
rate, the scenario's ``coeff_period_samples``.  Fraction bits follow the width as each description
says, so that a narrower word keeps its range and loses resolution.  ``kind`` says what a scenario
must have for the parameter to be judged (host.sweep.plan): ``"epoch"`` parameters (slopes, update
rates) act within a coefficient epoch and need a window of several epochs on a moving null.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ifproc.datapath.config import read_toml
from ifproc.errors import IfprocError, as_int

from ..scenario import SIM_ADC_MAX_BITS

MAX_POINTS = 10_000  # grid points of one sweep: each is a full emulator run (seconds to minutes)
POINTS_LIMIT = f"a sweep has at most {MAX_POINTS} points (each one emulator run of seconds to minutes)"


class SweepError(IfprocError):
    """A sweep that cannot run as asked: the message names the flag, key or point and the value."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped the sweep (every worker is stopped; finished points are kept)."""

    def __init__(self, signal_name: str):
        super().__init__(signal_name)
        self.signal_name = signal_name


@dataclass(frozen=True)
class Param:
    """One sweepable parameter.

    Parameters
    ----------
    name : str
        ``section.field`` as on the command line.
    what : str
        One line for help and plots.
    finer_is_larger : bool
        Whether a larger value is the finer (more expensive) choice.
    unit : str
        Unit of the values, for axes and messages.
    kind : str
        ``"width"`` or ``"epoch"`` (acts within a coefficient epoch: slopes and update rates).
    apply : callable
        ``apply(config_dict, scenario_kwargs, value)`` sets the fields; raises SweepError with the
        reason for a value it cannot take (host.sweep.plan names the point and the parameter).
    """

    name: str
    what: str
    finer_is_larger: bool
    unit: str
    kind: str
    apply: Callable[[dict, dict, int], None]


def _fmt(section: str, key: str | None, int_bits: int):
    def apply(d: dict, s: dict, v: int) -> None:
        body = d[section] if key is None else d[section][key]
        body.update(bits=v, frac=v - int_bits)

    return apply


def _field(section: str, key: str, frac_key: str | None = None, int_bits: int = 2):
    def apply(d: dict, s: dict, v: int) -> None:
        d[section][key] = v
        if frac_key:
            d[section][frac_key] = v - int_bits

    return apply


def _period(d: dict, s: dict, v: int) -> None:
    s["coeff_period_samples"] = v


def _rate(d: dict, s: dict, v: int) -> None:
    fs = d["rates"]["fs_out_hz"]
    if v <= 0 or v > fs:
        raise SweepError(f"must be in [1, {fs}] Hz")
    if fs % v:
        lo, hi = fs // (fs // v + 1), fs // (fs // v)
        near = sorted({r for r in (lo, hi) if r > 0 and fs % r == 0})
        raise SweepError(
            f"{fs} / {v} is not a whole number of output samples per epoch"
            + (f" (nearby rates that are: {', '.join(map(str, near))} Hz)" if near else "")
        )
    s["coeff_period_samples"] = fs // v


PARAMS: dict[str, Param] = {
    p.name: p
    for p in (
        Param("coeff.reg_bits", "a0/b0 width (reg_frac = reg_bits - 2: range [-2, 2))", True, "bits", "width",
              _field("coeff", "reg_bits", "reg_frac")),
        Param("coeff.slope_bits", "a1/b1 width", True, "bits", "epoch", _field("coeff", "slope_bits")),
        Param("coeff.slope_shift", "a1/b1 extra fraction bits", True, "bits", "epoch", _field("coeff", "slope_shift")),
        Param("coeff.out.bits", "coefficient output width (frac = bits - 2)", True, "bits", "width",
              _fmt("coeff", "out", 2)),
        Param("fir.tap_bits", "FIR tap width (tap_frac = tap_bits - 2)", True, "bits", "width",
              _field("fir", "tap_bits", "tap_frac")),
        Param("fir.n_phases", "FIR phases (delay grid 1/n_phases)", True, "phases", "width",
              _field("fir", "n_phases")),
        Param("fir.out.bits", "FIR output width (frac = bits - 2)", True, "bits", "width", _fmt("fir", "out", 2)),
        Param("product.bits", "complex product width (frac = bits - 2)", True, "bits", "width",
              _fmt("product", None, 2)),
        Param("beam.bits", "beam output width (frac = bits - 8: 8 integer bits kept)", True, "bits", "width",
              _fmt("beam", None, 8)),
        Param("delay.frac_bits", "delay fraction bits", True, "bits", "width", _field("delay", "frac_bits")),
        Param("adc.bits", f"ADC width (frac = bits - 1: [-1, 1)), at most {SIM_ADC_MAX_BITS}", True, "bits", "width",
              _fmt("adc", None, 1)),
        Param("rates.coeff_rate_hz", "coefficient update rate (fs_out / rate samples per epoch)", True, "Hz",
              "epoch", _rate),
        Param("rates.coeff_period_samples", "output samples per coefficient epoch (smaller is finer)", False,
              "samples", "epoch", _period),
    )
}  # fmt: skip
RATE_PARAMS = ("rates.coeff_rate_hz", "rates.coeff_period_samples")

# The wide-width reference of the beam SNR: every width at its int64-safe maximum, the same ADC,
# rates and modes as the point.
REFERENCE = {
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


def reference_dict(config: dict) -> dict:
    """`config` (``Config.to_dict()`` form) with every width of :data:`REFERENCE`."""
    import copy

    d = copy.deepcopy(config)
    for sec, body in REFERENCE.items():
        for k, v in body.items():
            d[sec][k] = {**d[sec][k], **v} if isinstance(v, dict) else v
    return d


def parse_values(name: str, spec, flag: str = "--param") -> list[int]:
    """The values of one parameter.

    Parameters
    ----------
    name : str
        A key of :data:`PARAMS`.
    spec : str, int or list of int
        ``"8:18:2"`` (inclusive start:stop[:step]), ``"8,16,32"``, one integer, or a TOML list.
    flag : str
        How the user gave it, for messages (``--param`` or ``FILE: sweep.params``).

    Raises
    ------
    SweepError
        An unknown parameter, a malformed or empty range, a non-integer or repeated value.
    """
    if name not in PARAMS:
        raise SweepError(f"{flag} {name}: unknown parameter (known: {', '.join(PARAMS)})")
    where = f"{flag} {name}={spec}"
    if isinstance(spec, list):
        vals = [as_int(v) for v in spec]
    elif as_int(spec) is not None:
        vals = [as_int(spec)]
    elif isinstance(spec, str):
        try:
            parts = [int(x) for x in spec.split(":" if ":" in spec else ",")]
        except ValueError:
            raise SweepError(f"{where}: not a range start:stop[:step] or a list a,b,c of integers") from None
        if ":" in spec:
            if len(parts) not in (2, 3):
                raise SweepError(f"{where}: a range is start:stop or start:stop:step (inclusive)")
            lo, hi, step = (*parts, 1) if len(parts) == 2 else parts
            if step <= 0 or hi < lo:
                raise SweepError(f"{where}: a range start:stop:step needs start <= stop and step > 0")
            span = range(lo, hi + 1, step)
            if len(span) > MAX_POINTS:
                raise SweepError(f"{where}: {len(span)} values; {POINTS_LIMIT}")
            vals = list(span)
        else:
            vals = parts
    else:
        raise SweepError(f"{where}: not a range or a list of integers")
    if not vals or None in vals:  # as_int: integers (NumPy's too), not bools or floats
        raise SweepError(f"{where}: need at least one integer value")
    if len(set(vals)) != len(vals):
        raise SweepError(f"{where}: repeated values")
    return list(vals)


def parse_cli_params(items: list[str]) -> dict[str, list[int]]:
    """``--param NAME=VALUES`` items, in order; a name given twice is refused."""
    out: dict[str, list[int]] = {}
    for it in items:
        if "=" not in it:
            raise SweepError(f"--param {it}: expected NAME=VALUES, e.g. coeff.reg_bits=8:18:2")
        name, spec = (x.strip() for x in it.split("=", 1))
        if name in out:
            raise SweepError(f"--param {name}: given twice")
        out[name] = parse_values(name, spec)
    return out


SWEEP_KEYS = ("params", "thresholds", "scenario", "antennas", "pols", "ms", "seeds")


def load_toml(path: str) -> dict:
    """A sweep file: one ``[sweep]`` table.

    ``[sweep.params]`` NAME = "lo:hi:step" | [values]; ``[sweep.thresholds]`` NAME = limit | "off";
    ``[sweep.scenario]`` scenario fields (host.scenario.LeoScenario); and optionally ``antennas``,
    ``pols``, ``ms``, ``seeds`` with the meaning of the command-line flags (which override them).

    Raises
    ------
    SweepError
        An unreadable file, other tables, unknown keys, bad values: the file and key are named.
    """
    data = read_toml(path, SweepError)
    sw = data.get("sweep")
    if not isinstance(sw, dict) or set(data) != {"sweep"}:
        raise SweepError(f"{path}: expected one [sweep] table (with [sweep.params])")
    for k in sw:
        if k not in SWEEP_KEYS:
            raise SweepError(f"{path}: unknown key sweep.{k} (known: {', '.join(SWEEP_KEYS)})")
    for k in ("params", "thresholds", "scenario"):
        if not isinstance(sw.get(k, {}), dict):
            raise SweepError(f"{path}: sweep.{k} must be a table")

    def flat(d, pre=""):  # fir.n_phases = [...] is a dotted key: nested tables in TOML
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{pre}{k}.")
            else:
                yield f"{pre}{k}", v

    params = {n: parse_values(n, v, f"{path}: sweep.params") for n, v in flat(sw.get("params", {}))}
    out = {"params": params, "thresholds": dict(sw.get("thresholds", {})), "scenario": dict(sw.get("scenario", {}))}
    for k in ("antennas", "pols", "ms", "seeds"):
        if k in sw:
            out[k] = sw[k]
    return out
