"""The swept parameters: names, their values and valid ranges, what each sets, which way is finer.

A parameter sets fields of the point's configuration (``Config.to_dict()`` form) or of its scenario
(the update period, the host's coefficient fit, the null design).  A width keeps its fraction bits
tied to it as its description says (``reg_frac = reg_bits - 2``: a narrower word keeps its range
and loses resolution) unless the point sets the fraction too: a fraction parameter (``frac_of``)
is applied after the width it unties.  Values are integers, numbers or names (:class:`Domain`);
each parameter refuses a value outside its domain with one line naming both, before any work.
``kind`` says what a scenario must have for the parameter to be judged (host.sweep.plan):
``"epoch"`` parameters (slopes, delay rates, update rates, the fit) act within a coefficient epoch
and need a window of several epochs on a moving null; ``"width"`` is every other one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ifproc.datapath.config import read_toml
from ifproc.datapath.fixed import MAX_BITS, Overflow, Quantization
from ifproc.errors import IfprocError, need_int, need_number

from ..model.streams import FITS
from ..model.weights import METHODS
from ..scenario import SIM_ADC_MAX_BITS

MAX_POINTS = 10_000  # grid points of one sweep: each is a full emulator run (seconds to minutes)
POINTS_LIMIT = f"a sweep has at most {MAX_POINTS} points (each one emulator run of seconds to minutes)"
MAX_FRAC = 48  # ifproc.datapath.fixed.Format: fraction bits of any word
# Overflow modes coarse to fine: no logic (WRAP), a zero on overflow, a clamp, a symmetric clamp.
OVERFLOW_ORDER = ("WRAP", "SAT_ZERO", "SAT", "SAT_SYM")
assert set(OVERFLOW_ORDER) == set(Overflow.__members__)


class SweepError(IfprocError):
    """A sweep that cannot run as asked: the message names the flag, key or point and the value."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped the sweep (every worker is stopped; finished points are kept)."""

    def __init__(self, signal_name: str):
        super().__init__(signal_name)
        self.signal_name = signal_name


@dataclass(frozen=True)
class Domain:
    """The values a parameter takes: integers or numbers from `lo` to `hi` (None: unbounded; each
    end closed unless open), or names (`choices`, coarse to fine).

    Parameters
    ----------
    kind : str
        ``"int"``, ``"number"`` or ``"name"``.
    lo, hi : float, optional
        The range of an ``"int"`` or ``"number"`` domain.
    lo_open, hi_open : bool
        Whether an end of a ``"number"`` range is excluded.
    choices : tuple of str
        The names of a ``"name"`` domain, coarse to fine; matched without regard to case.
    note : str
        What the range does not say (a condition another field sets), for help and messages.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    note: str = ""

    def check(self, v):
        """`v` as the domain's value (an int, a float, the canonical name); SweepError with the reason."""
        try:
            if self.kind == "int":
                return need_int(v, "value", self.lo, self.hi, error=SweepError)
            if self.kind == "number":
                return need_number(v, "value", self.lo, self.hi, self.lo_open, self.hi_open, error=SweepError)
        except SweepError as e:
            raise SweepError(e.why + (f" ({self.note})" if self.note else "")) from None
        by_key = {c.lower(): c for c in self.choices}
        if not isinstance(v, str) or v.strip().lower() not in by_key:
            raise SweepError(f"must be one of {', '.join(self.choices)}")
        return by_key[v.strip().lower()]

    def text(self, unit: str = "") -> str:
        """The valid values, as help and docs show them: ``[2, 32] bits``, ``(0, 1)``, ``>= 1 Hz, dividing
        fs_out``, ``TRN, ..., RND_CONV``."""
        if self.kind == "name":
            span = ", ".join(self.choices)
        elif self.lo is None and self.hi is None:
            span = "any integer" if self.kind == "int" else "any number"
        elif self.hi is None:
            span = f"{'>' if self.lo_open else '>='} {self.lo:g}"
        else:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = f"{self.hi:d}" if self.kind == "int" else f"{self.hi:g}"
            span = f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}"
        span += f" {unit}" if unit and self.kind != "name" else ""
        return span + (f", {self.note}" if self.note else "")


def ints(lo: int | None = None, hi: int | None = None, note: str = "") -> Domain:
    return Domain("int", lo, hi, note=note)


def numbers(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> Domain:
    return Domain("number", lo, hi, lo_open, hi_open)


def names(choices, note: str = "") -> Domain:
    return Domain("name", choices=tuple(choices), note=note)


BITS = ints(2, MAX_BITS)  # a signed word (ifproc.datapath.fixed.Format)
FRAC = ints(0, MAX_FRAC)
QUANTIZATION = names(Quantization.__members__)  # TRN (no adder) ... RND_CONV (ties to even)
OVERFLOW = names(OVERFLOW_ORDER)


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
        Whether a larger value is the finer (more expensive) choice; for names, True: the domain
        lists them coarse to fine.  :meth:`rank` orders any two values.
    unit : str
        Unit of the values, for axes and messages.
    kind : str
        ``"width"`` or ``"epoch"`` (acts within a coefficient epoch: slopes, delay and update
        rates, the fit).
    apply : callable
        ``apply(config_dict, scenario_fields, value)`` sets the fields; raises SweepError with the
        reason for a value it cannot take (host.sweep.plan names the point and the parameter).
        ``scenario_fields`` holds ``coeff_period_samples`` and takes LeoScenario fields.
    domain : Domain
        The valid values (:meth:`check`).
    frac_of : str, optional
        The width parameter whose fraction tie this one replaces: applied after it.
    """

    name: str
    what: str
    finer_is_larger: bool
    unit: str
    kind: str
    apply: Callable[[dict, dict, object], None]
    domain: Domain
    frac_of: str | None = None

    def check(self, v):
        """`v` as this parameter's value (canonical); SweepError with the reason (the caller names it)."""
        return self.domain.check(v)

    def rank(self, v) -> float:
        """A key that sorts values coarse to fine."""
        if self.domain.kind == "name":
            return self.domain.choices.index(v)
        return v if self.finer_is_larger else -v


def _set(*path: str, tie: tuple[str, int] | None = None):
    """Set the configuration field at `path`; `tie` = (fraction field beside it, integer bits) also sets
    that fraction to value - integer bits."""

    def apply(d: dict, s: dict, v) -> None:
        body = d
        for k in path[:-1]:
            body = body[k]
        body[path[-1]] = v
        if tie:
            body[tie[0]] = v - tie[1]

    return apply


def _scenario(field: str):
    def apply(d: dict, s: dict, v) -> None:
        s[field] = v

    return apply


def _period(d: dict, s: dict, v: int) -> None:
    s["coeff_period_samples"] = v


def _rate(d: dict, s: dict, v: int) -> None:
    fs = d["rates"]["fs_out_hz"]
    if v > fs:
        raise SweepError(f"must be at most fs_out = {fs} Hz")
    if fs % v:
        lo, hi = fs // (fs // v + 1), fs // (fs // v)
        near = sorted({r for r in (lo, hi) if r > 0 and fs % r == 0})
        raise SweepError(
            f"{fs} / {v} is not a whole number of output samples per epoch"
            + (f" (nearby rates that are: {', '.join(map(str, near))} Hz)" if near else "")
        )
    s["coeff_period_samples"] = fs // v


def _modes(section: str, where: tuple[str, ...], what: str) -> tuple[Param, ...]:
    name = ".".join((section, *where))
    return (
        Param(f"{name}.quantization", f"{what} quantization mode (ifproc.datapath.fixed)", True, "mode", "width",
              _set(section, *where, "quantization"), QUANTIZATION),
        Param(f"{name}.overflow", f"{what} overflow mode", True, "mode", "width", _set(section, *where, "overflow"),
              OVERFLOW),
    )  # fmt: skip


PARAMS: dict[str, Param] = {
    p.name: p
    for p in (
        Param("coeff.reg_bits", "a0/b0 width (reg_frac = reg_bits - 2: range [-2, 2))", True, "bits", "width",
              _set("coeff", "reg_bits", tie=("reg_frac", 2)), BITS),
        Param("coeff.reg_frac", "a0/b0 fraction bits (instead of reg_bits - 2; the a1/b1 LSB is "
              "2^-(reg_frac + slope_shift))", True, "bits", "width", _set("coeff", "reg_frac"), FRAC,
              frac_of="coeff.reg_bits"),
        Param("coeff.slope_bits", "a1/b1 width", True, "bits", "epoch", _set("coeff", "slope_bits"), BITS),
        Param("coeff.slope_shift", "a1/b1 extra fraction bits", True, "bits", "epoch", _set("coeff", "slope_shift"),
              ints(0, 40)),
        Param("coeff.out.bits", "coefficient output width (frac = bits - 2)", True, "bits", "width",
              _set("coeff", "out", "bits", tie=("frac", 2)), BITS),
        Param("coeff.out.frac", "coefficient output fraction bits (instead of bits - 2)", True, "bits", "width",
              _set("coeff", "out", "frac"), FRAC, frac_of="coeff.out.bits"),
        *_modes("coeff", ("out",), "coefficient output"),
        Param("fir.tap_bits", "FIR tap width (tap_frac = tap_bits - 2)", True, "bits", "width",
              _set("fir", "tap_bits", tie=("tap_frac", 2)), BITS),
        Param("fir.tap_frac", "FIR tap fraction bits (instead of tap_bits - 2; a designed table needs at most "
              "tap_bits + 7)", True, "bits", "width", _set("fir", "tap_frac"), FRAC, frac_of="fir.tap_bits"),
        Param("fir.n_phases", "FIR phases (delay grid 1/n_phases)", True, "phases", "width", _set("fir", "n_phases"),
              ints(1, 4096)),
        Param("fir.passband_fraction", "the designed FIR table's flat fraction of the output Nyquist band "
              "(smaller is finer: the minimum is the widest band that passes)", False, "of Nyquist", "width",
              _set("fir", "passband_fraction"), numbers(0, 1, lo_open=True, hi_open=True)),
        Param("fir.out.bits", "FIR output width (frac = bits - 2)", True, "bits", "width",
              _set("fir", "out", "bits", tie=("frac", 2)), BITS),
        Param("fir.out.frac", "FIR output fraction bits (instead of bits - 2)", True, "bits", "width",
              _set("fir", "out", "frac"), FRAC, frac_of="fir.out.bits"),
        *_modes("fir", ("out",), "FIR output"),
        Param("product.bits", "complex product width (frac = bits - 2)", True, "bits", "width",
              _set("product", "bits", tie=("frac", 2)), BITS),
        Param("product.frac", "complex product fraction bits (instead of bits - 2)", True, "bits", "width",
              _set("product", "frac"), FRAC, frac_of="product.bits"),
        *_modes("product", (), "complex product"),
        Param("beam.bits", "beam output width (frac = bits - 8: 8 integer bits kept)", True, "bits", "width",
              _set("beam", "bits", tie=("frac", 8)), ints(8, MAX_BITS)),
        Param("beam.frac", "beam output fraction bits (instead of bits - 8)", True, "bits", "width",
              _set("beam", "frac"), FRAC, frac_of="beam.bits"),
        *_modes("beam", (), "beam output"),
        Param("delay.frac_bits", "delay fraction bits", True, "bits", "width", _set("delay", "frac_bits"), ints(0, 24)),
        Param("delay.rate_bits", "tau1 (delay rate) width", True, "bits", "epoch", _set("delay", "rate_bits"), BITS),
        Param("delay.rate_shift", "tau1 extra fraction bits (tau1 LSB 2^-(frac_bits + rate_shift) samples per "
              "output sample)", True, "bits", "epoch", _set("delay", "rate_shift"), ints(0, 40)),
        Param("adc.bits", f"ADC width (frac = bits - 1: [-1, 1)), at most {SIM_ADC_MAX_BITS}", True, "bits", "width",
              _set("adc", "bits", tie=("frac", 1)), ints(2, MAX_BITS, f"at most {SIM_ADC_MAX_BITS}: int16 codes")),
        Param("rates.coeff_rate_hz", "coefficient update rate (fs_out / rate samples per epoch)", True, "Hz",
              "epoch", _rate, ints(1, note="dividing fs_out")),
        Param("rates.coeff_period_samples", "output samples per coefficient epoch (smaller is finer)", False,
              "samples", "epoch", _period, ints(1, 1 << 24)),
        Param("host.fit", "the host's coefficient line per epoch: endpoint (through the epoch's ends), lsq "
              "(least squares, 4 nodes), minimax (the smallest largest error per register, 17 nodes)", True,
              "fit", "epoch", _scenario("coeff_fit"), names(FITS)),
        Param("null.depth_db", "null design depth (the regularization's target below the beam maximum)", True,
              "dB", "width", _scenario("depth_db"), numbers(0, 200, lo_open=True)),
        Param("null.method", "null design method (host.model.weights)", True, "method", "width", _scenario("method"),
              names(METHODS)),
        Param("null.points", "point nulls across the band (0, from the delay spread, is the scenario's own)", True,
              "points", "width", _scenario("null_points"), ints(1, 1000)),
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
}


def reference_dict(config: dict, adc: dict) -> dict:
    """`config` (``Config.to_dict()`` form) with every width of :data:`REFERENCE` and the ADC format
    `adc` (host.sweep.plan.Plan.reference chooses it)."""
    import copy

    d = copy.deepcopy(config)
    d["adc"] = dict(adc)
    for sec, body in REFERENCE.items():
        for k, v in body.items():
            d[sec][k] = {**d[sec][k], **v} if isinstance(v, dict) else v
    return d


def _range(name: str, spec: str, where: str) -> list:
    """``start:stop[:step]``, inclusive, for an integer or number parameter."""
    number = PARAMS[name].domain.kind == "number"
    try:
        parts = [float(x) if number else int(x) for x in spec.split(":")]
    except ValueError:
        kind = "numbers" if number else "integers"
        raise SweepError(f"{where}: not a range start:stop[:step] or a list a,b,c of {kind}") from None
    if len(parts) not in (2, 3):
        raise SweepError(f"{where}: a range is start:stop or start:stop:step (inclusive)")
    lo, hi, step = (*parts, 1) if len(parts) == 2 else parts
    if not step > 0 or hi < lo:
        raise SweepError(f"{where}: a range start:stop:step needs start <= stop and step > 0")
    count = math.floor((hi - lo) / step + 1e-9) + 1  # inclusive of a stop that a float step reaches
    if count > MAX_POINTS:
        raise SweepError(f"{where}: {count} values; {POINTS_LIMIT}")
    return [round(lo + i * step, 12) if number else lo + i * step for i in range(count)]


def parse_values(name: str, spec, flag: str = "--param") -> list:
    """The values of one parameter, checked against its domain and in canonical form.

    Parameters
    ----------
    name : str
        A key of :data:`PARAMS`.
    spec : str, int, float or list
        ``"8:18:2"`` (inclusive start:stop[:step], integers or numbers), ``"8,16,32"``,
        ``"TRN,RND_CONV"``, one value, or a TOML list.
    flag : str
        How the user gave it, for messages (``--param`` or ``FILE: sweep.params``).

    Raises
    ------
    SweepError
        An unknown parameter, a malformed or empty range, a value outside the parameter's domain
        (the parameter and the value named), a repeated value.
    """
    if name not in PARAMS:
        raise SweepError(f"{flag} {name}: unknown parameter (known: {', '.join(PARAMS)})")
    p = PARAMS[name]
    shown = (
        f"[{', '.join(map(str, spec[:3]))}, ... ({len(spec)} values)]"
        if isinstance(spec, list) and len(spec) > 8
        else spec
    )
    where = f"{flag} {name}={shown}"
    if isinstance(spec, str) and ":" in spec:
        if p.domain.kind == "name":
            raise SweepError(f"{where}: {name} takes names ({p.domain.text()}): give a list a,b,c")
        raw = _range(name, spec, where)
    elif isinstance(spec, str):
        raw = [x.strip() for x in spec.split(",")]
        if p.domain.kind != "name":
            try:
                raw = [float(x) if p.domain.kind == "number" else int(x) for x in raw]
            except ValueError:
                kind = "numbers" if p.domain.kind == "number" else "integers"
                raise SweepError(f"{where}: not a range start:stop[:step] or a list a,b,c of {kind}") from None
    else:
        raw = list(spec) if isinstance(spec, list) else [spec]
    if not raw:
        raise SweepError(f"{where}: need at least one value")
    vals = []
    for v in raw:
        try:
            vals.append(p.check(v))
        except SweepError as e:
            raise SweepError(f"{where}: {name}: {v!r} {e}") from None
    if len(set(vals)) != len(vals):
        raise SweepError(f"{where}: repeated values")
    return vals


def parse_cli_params(items: list[str]) -> dict[str, list]:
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
