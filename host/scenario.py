"""Scenarios: what a run emulates, one vocabulary for `ifproc run`, `ifproc golden` and `ifproc sweep`.

A scenario is one of two kinds, both frozen dataclasses with validated fields:

* ``kind = "leo"`` (:class:`LeoScenario`): the end-to-end job.  An array (ATA-42 or the
  ATA-350-like layout) tracks a celestial source and nulls a band on a passing low-earth-orbit
  satellite; the host computes the geometry, the delay and coefficient register streams and every
  antenna's ADC samples (host.leo.run).  ``run`` measures the null and the source gain against the
  float model; ``sweep`` does so per configuration point; ``golden`` records the traffic.
* ``kind = "tone"`` (:class:`ToneScenario`): register traffic that exercises what RTL gets wrong,
  on a few ATA-42 antennas fed a tone from (az, el) plus receiver noise (host.vectors.tone): coefficient
  loads at every epoch with non-zero slopes, a delay rate that carries tau across an
  integer-sample boundary and a load that steps it back and reverses the rate.  With
  ``traffic = "corners"`` (host.vectors.corners) the traffic and input are instead derived from the
  configuration to reach every rounding and saturation corner, and the coverage is measured.
  ``golden`` records it (the regression fixtures are ``ci`` and ``corners``); ``run`` prints
  per-stage statistics and checks a prefix against the pure-Python reference.

Built-in names are the TOML files in host/scenarios/ (package data): ``default``, ``ata350``,
``paper-11ghz`` (leo) and ``rtl``, ``ci``, ``corners`` (tone).  A name means the same scenario for every
command.  The TOML form, for built-ins and user files alike: one ``[scenario]`` table with
``kind`` and any of that kind's fields, and optionally width and mode sections of an ifproc
configuration (``[adc]``, ``[delay]``, ``[fir]``, ``[coeff]``, ``[product]``, ``[beam]``); the
topology and the rates come from the scenario.  Unknown tables and keys are refused with the file
and the key named (:class:`ScenarioError`).
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

from ifproc.datapath.config import Config, Rates, Topology
from ifproc.errors import ConfigError, IfprocError, as_int, need_int, need_number

from .model.delays import plane_wave_delay_s
from .model.geometry import ata42, ata350
from .model.sky import azel_to_enu
from .model.streams import FITS
from .model.weights import NullBand

CONFIG_SECTIONS = ("adc", "delay", "fir", "coeff", "product", "beam")  # a scenario may set these
TRAFFIC_KINDS = (
    "rtl",
    "corners",
)  # ToneScenario.traffic: host.vectors.tone.Traffic or host.vectors.corners.CornerTraffic
# Source-free DFT bins either side of each LEO tone (host.leo.simulate places none there): at least
# MIN_GUARD_BINS and at least GUARD_HZ, so that a long window still holds a tone's fringe spread and
# its coefficient-update sidebands (host.leo.measure counts them) with noise bins beyond them.
MIN_GUARD_BINS = 40
GUARD_HZ = 10e3


def guard_bins(window_ms: float) -> int:
    """Source-free DFT bins either side of each tone for a measurement window of `window_ms`."""
    return max(MIN_GUARD_BINS, math.ceil(GUARD_HZ * window_ms * 1e-3 - 1e-9))


MAX_TONE_BLOCKS = 100_000  # blocks of one tone run (duration_ms / block_ms)
SIM_ADC_MAX_BITS = 16  # the widest ADC a LEO scenario runs: host.leo.simulate writes int8 or int16 codes
# host.model.weights.NullBand's fields by the LeoScenario fields that set them (its errors carry its own)
NULL_BAND_FIELDS = {"centre_hz": "freq_hz", "bandwidth_hz": "null_bandwidth_hz", "n_points": "null_points"}


class ScenarioError(IfprocError):
    """A scenario that cannot be loaded or run: the message names the file, field and value.

    The checks of a scenario's fields (its ``__post_init__``) raise it with `field` set, which
    :func:`from_dict` names as the file's key."""


def _check(sc: Scenario, attr: str, need, *bounds, **kw) -> None:
    """Check field `attr` with `need` (ifproc.errors' need_int or need_number: the one source of range
    checks) and store the plain int or float it returns (a NumPy scalar becomes one)."""
    object.__setattr__(sc, attr, need(getattr(sc, attr), attr, *bounds, error=ScenarioError, **kw))


def _overlay(base: dict, over: dict) -> dict:
    """`base` with `over`'s keys set, table by table: a scenario's ``[coeff] slope_bits`` keeps the
    ``--config`` file's other coefficient widths (replacing the whole table dropped them)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _overlay(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def _pols(v: Any) -> None:
    if not isinstance(v, tuple) or not v or len(set(v)) != len(v) or not all(p in ("X", "Y") for p in v):
        shown = list(v) if isinstance(v, tuple) else v
        raise ScenarioError("must be distinct names from X, Y", field="pols", value=shown)


@dataclass(frozen=True)
class Scenario:
    """Fields every scenario has.  ``config`` holds the width and mode sections of its file."""

    kind: ClassVar[str] = ""
    name: str = "default"
    pols: tuple[str, ...] = ("X", "Y")
    coeff_period_samples: int = 103_000  # output samples per coefficient epoch: 1 kHz updates
    seed: int = 1
    config: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError("must be a non-empty string", field="name", value=self.name)
        _pols(self.pols)
        _check(self, "coeff_period_samples", need_int, 1, 1 << 24)
        _check(self, "seed", need_int, 0, 2**31 - 1)

    def topology(self) -> Topology:
        raise NotImplementedError

    def configure(self, base: Config | None = None, source: str | None = None) -> Config:
        """`base`'s widths and modes, then the scenario file's, with the scenario's topology and rates.

        Raises ScenarioError naming `source` (default: the scenario) and the configuration field."""
        if base is not None and not isinstance(base, Config):
            raise ScenarioError(f"base: expected an ifproc.Config, got {type(base).__name__}")
        base = base or Config()
        source = source or f"scenario {self.name}"
        if self.config:
            try:
                base = Config.from_dict(_overlay(base.to_dict(), self.config), source=source)
            except ConfigError as e:
                raise ScenarioError(str(e)) from None
        try:
            return base.replace(
                topology=self.topology(),
                rates=Rates(base.rates.fs_in_hz, base.rates.fs_out_hz, coeff_period_samples=self.coeff_period_samples),
            )
        except ConfigError as e:
            raise ScenarioError(f"{source}: {e}") from None

    def with_duration_ms(self, ms: float) -> Scenario:
        """The same scenario emulated for `ms` milliseconds (``--ms``)."""
        raise NotImplementedError

    def to_dict(self) -> dict:
        """Plain data (recorded in MCAP metadata; :func:`from_dict` reads it back)."""
        d = {"kind": self.kind}
        for f in dataclasses.fields(self):
            if f.name != "config":
                v = getattr(self, f.name)
                d[f.name] = list(v) if isinstance(v, tuple) else v
        return d


@dataclass(frozen=True)
class LeoScenario(Scenario):
    """The end-to-end LEO nulling run (host.leo.run): per pol, beam 0 nulls the LEO, beam 1 only tracks."""

    kind: ClassVar[str] = "leo"
    array: str = "ata42"  # ata42 | ata350
    n_antennas: int = 0  # the first N antennas of the array; 0: all
    freq_hz: float = 1420e6  # LO = sky frequency of the band centre
    null_bandwidth_hz: float = 3e6
    null_points: int = 9  # point nulls across the band (the paper's 9); 0: from the delay spread
    depth_db: float = 60.0
    method: str = "tikhonov"  # host.model.weights.NullBand methods
    coeff_fit: str = "endpoint"  # the host's coefficient line per epoch (host.model.streams.FITS)
    source_az_deg: float = 0.0
    source_el_deg: float = 90.0
    leo_altitude_m: float = 350e3
    leo_elevation_deg: float = 50.0  # LEO elevation at the middle of the measurement window
    settle_ms: float = 0.5
    window_ms: float = 4.0  # measurement window (a whole number of microseconds)
    tone_spacing_hz: float = 250e3
    tone_span_hz: float = 8e6  # the comb covers +-span/2 around the LO
    tone_amplitude: float = 0.04  # per tone, of ADC full scale
    source_rms: float = 0.05  # per component, of ADC full scale
    source_bandwidth_hz: float = 10e6
    noise_rms: float = 0.01  # receiver noise per component, of ADC full scale
    utc_start: str = "2026-12-22T12:00:00Z"  # UTC of emulated time 0 (output sample 0): the recordings' log_time

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.array not in ("ata42", "ata350"):
            raise ScenarioError("must be 'ata42' or 'ata350'", field="array", value=self.array)
        _check(self, "n_antennas", need_int, 0, 100_000)
        self.antenna_count()  # more antennas than the array has: refused at load, naming the file
        _check(self, "freq_hz", need_number, 0, 1e12, lo_open=True)
        _check(self, "null_bandwidth_hz", need_number, 0, 1e9)
        _check(self, "null_points", need_int, 0, 1000)
        _check(self, "depth_db", need_number, 0, 200)
        if self.coeff_fit not in FITS:
            raise ScenarioError(f"must be one of {', '.join(FITS)}", field="coeff_fit", value=self.coeff_fit)
        _check(self, "source_az_deg", need_number, -360, 360)
        _check(self, "source_el_deg", need_number, 0, 90, lo_open=True)
        _check(self, "leo_altitude_m", need_number, 0, 1e8, lo_open=True)
        _check(self, "leo_elevation_deg", need_number, 0, 89.999, lo_open=True)
        _check(self, "settle_ms", need_number, 0.05, 1000)
        _check(self, "window_ms", need_number, 0, 1000, lo_open=True)
        us = self.window_ms * 1000
        if abs(us - round(us)) > 1e-9:
            raise ScenarioError(
                "must be a positive whole number of microseconds", field="window_ms", value=self.window_ms
            )
        _check(self, "tone_spacing_hz", need_number, 0, 1e9, lo_open=True)
        bins = self.tone_spacing_hz * self.window_ms * 1e-3
        if abs(bins - round(bins)) > 1e-6:
            raise ScenarioError(
                f"must be a multiple of the DFT bin 1/window = {1e3 / self.window_ms:g} Hz",
                field="tone_spacing_hz",
                value=self.tone_spacing_hz,
            )
        guard = guard_bins(self.window_ms)
        if round(bins) <= 2 * guard:
            raise ScenarioError(
                f"gives tone spacings of {round(bins)} DFT bins; more than {2 * guard} are needed (the "
                "noise guard bins either side of each tone): a window of at least "
                f"{(2 * MIN_GUARD_BINS + 1) / self.tone_spacing_hz * 1e3:g} ms and a tone spacing above "
                f"{2 * GUARD_HZ / 1e3:g} kHz",
                field="window_ms",
                value=self.window_ms,
            )
        _check(self, "tone_span_hz", need_number, 0, 1e9)
        for name in ("tone_amplitude", "source_rms", "noise_rms"):
            _check(self, name, need_number, 0, 1)
        _check(self, "source_bandwidth_hz", need_number, 0, 1e9)
        _ = self.utc_start_ns
        try:  # NullBand's own checks (a band within the tuning, the method, ...) at load, not mid-run
            _ = self.null_band
        except ConfigError as e:
            raise e.renamed(NULL_BAND_FIELDS.get(e.field, e.field), ScenarioError) from None

    def topology(self) -> Topology:
        return Topology(n_antennas=self.antenna_count(), pols=self.pols, n_tunings=1, beams_per_tuning=2)

    def configure(self, base: Config | None = None, source: str | None = None) -> Config:
        cfg = super().configure(base, source)
        if cfg.adc.bits > SIM_ADC_MAX_BITS:  # wider codes would wrap in the simulator's int16 output
            raise ScenarioError(
                f"{source or f'scenario {self.name}'}: adc.bits {cfg.adc.bits} exceeds {SIM_ADC_MAX_BITS}, "
                "the host simulator's int16 ADC codes"
            )
        # The run holds every antenna's ADC input (int8 I/Q) and the beams (int32 I/Q) in memory:
        # refuse, before any work, a run that cannot fit rather than swap for hours.
        n_in = (self.settle_ms + self.window_ms) * 1e-3 * cfg.rates.fs_in_hz
        need = cfg.topology.n_streams * n_in * 2 + cfg.topology.n_beams * n_in * 8
        limit = _memory_bytes() / 2
        if need > limit:
            raise ScenarioError(
                f"{source or f'scenario {self.name}'}: {self.settle_ms + self.window_ms:g} ms of "
                f"{cfg.topology.n_streams} streams would hold {need / 2**30:.1f} GiB of samples in memory, more "
                f"than half this machine's {2 * limit / 2**30:.0f} GiB: shorten window_ms (or --ms) or use fewer "
                "antennas or pols"
            )
        return cfg

    def antenna_count(self) -> int:
        full = len(ata42() if self.array == "ata42" else ata350())
        n = self.n_antennas or full
        if n > full:
            raise ScenarioError(f"must be in [1, {full}] for {self.array}", field="n_antennas", value=n)
        return n

    def with_duration_ms(self, ms: float) -> LeoScenario:
        ms = need_number(ms, "--ms", 0, 1e6, lo_open=True, error=ScenarioError)
        window = round(ms - self.settle_ms, 3)
        if not window > 0 or abs((ms - self.settle_ms) - window) > 1e-9:
            raise ScenarioError(
                f"--ms {float(ms)!r} must exceed the scenario's settle_ms ({self.settle_ms} ms) "
                "by a whole number of microseconds"
            )
        try:
            return dataclasses.replace(self, window_ms=window)
        except ScenarioError as e:
            raise ScenarioError(f"--ms {ms:g} (window_ms = {window:g}): {e}") from None

    @property
    def utc_start_ns(self) -> int:
        """`utc_start` in integer ns since the Unix epoch (ISO 8601 with a zone, e.g. 2026-12-22T12:00:00Z)."""
        try:
            t = datetime.datetime.fromisoformat(self.utc_start)
        except (TypeError, ValueError):
            t = None
        if t is None or t.tzinfo is None or t.year < 1970:
            raise ScenarioError(
                "must be an ISO 8601 UTC time with its zone, from 1970 on (2026-12-22T12:00:00Z)",
                field="utc_start",
                value=self.utc_start,
            )
        delta = t - datetime.datetime(1970, 1, 1, tzinfo=datetime.UTC)
        return (delta.days * 86_400 + delta.seconds) * 10**9 + delta.microseconds * 1000

    @property
    def null_band(self):
        return NullBand(
            self.freq_hz, self.null_bandwidth_hz, self.depth_db, n_points=self.null_points or None, method=self.method
        )


@dataclass(frozen=True)
class ToneScenario(Scenario):
    """Register traffic for RTL verification on a few ATA-42 antennas (host.vectors.tone; host.vectors.corners with
    ``traffic = "corners"``)."""

    kind: ClassVar[str] = "tone"
    antennas: tuple[str, ...] = ("1a", "1f", "2b", "4e")  # ATA-42 names
    beams_per_tuning: int = 2  # beam 0 rotates the phase (a1, b1 non-zero); beam 1 nulls the tone
    coeff_period_samples: int = 10_300  # 10 kHz epochs
    duration_ms: float = 2.0
    block_ms: float = 0.25  # input per emulator block (and per recorded message)
    source_az_deg: float = 30.0
    source_el_deg: float = 60.0
    delay_center_samples: float = 1000.0  # delay registers = center - geometric delay
    delay_rate_samples_per_s: float = 10.0  # tau1; the register's range is about +-12 samples/s
    delay_cross_fraction: float = 0.4  # where the rate carries tau across an integer sample
    delay_step_fraction: float = 0.7  # where a load steps tau back across it and reverses the rate
    delay_step_samples: float = -0.75
    tone_hz: float = 12.5e6  # baseband offset of the tone
    tone_amplitude: float = 0.25  # of ADC full scale
    noise_rms: float = 0.15  # per component, of ADC full scale
    beam0_rotation_hz: float = 1000.0
    traffic: str = (
        "rtl"  # rtl: the tone traffic above; corners: host.vectors.corners (every rounding and saturation corner)
    )
    tunings: int = 1
    subsets: tuple = ()  # per (tuning, beam), the antenna indices it sums (Topology.subsets); empty: all
    start_sample: int = 0  # output sample index of the reset (docs/fixed-point.md section 2)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.traffic not in TRAFFIC_KINDS:
            kinds = ", ".join(map(repr, TRAFFIC_KINDS))
            raise ScenarioError(f"must be one of {kinds}", field="traffic", value=self.traffic)
        _check(self, "tunings", need_int, 1, 16)
        _check(self, "start_sample", need_int, 0, 1 << 50)
        subsets = (
            tuple(tuple(as_int(a) for a in s) for s in self.subsets if isinstance(s, (list, tuple)))
            if isinstance(self.subsets, tuple)
            else ()
        )
        if len(subsets) != len(self.subsets) or any(a is None for s in subsets for a in s):
            raise ScenarioError("must be a list of lists of antenna indices", field="subsets", value=self.subsets)
        object.__setattr__(self, "subsets", subsets)  # TOML gives lists
        a = self.antennas
        if not isinstance(a, tuple) or not a or not all(isinstance(x, str) for x in a):
            shown = list(a) if isinstance(a, tuple) else a
            raise ScenarioError("must be a non-empty list of ATA-42 antenna names", field="antennas", value=shown)
        if len(set(a)) != len(a):
            dup = next(x for x in a if a.count(x) > 1)
            raise ScenarioError("is listed twice", field="antennas", value=dup)
        names = ata42().names
        unknown = [x for x in a if x not in names]
        if unknown:
            raise ScenarioError(f"are not ATA-42 names ({', '.join(names)})", field="antennas", value=unknown)
        _check(self, "beams_per_tuning", need_int, 1, 64)
        _check(self, "duration_ms", need_number, 0, 60_000, lo_open=True)
        _check(self, "block_ms", need_number, 0.001, 1000)
        if self.duration_ms / self.block_ms > MAX_TONE_BLOCKS:
            raise ScenarioError(
                f"cuts duration_ms = {self.duration_ms:g} into {math.ceil(self.duration_ms / self.block_ms)} "
                f"blocks, more than {MAX_TONE_BLOCKS} (each is one emulator call and one recorded message): "
                "lengthen block_ms",
                field="block_ms",
                value=self.block_ms,
            )
        _check(self, "source_az_deg", need_number, -360, 360)
        _check(self, "source_el_deg", need_number, 0, 90, lo_open=True)
        _check(self, "delay_center_samples", need_number, 0, 1e9)
        _check(self, "delay_rate_samples_per_s", need_number, -1e6, 1e6)
        _check(self, "delay_cross_fraction", need_number, 0, 1)
        _check(self, "delay_step_fraction", need_number, 0, 1)
        _check(self, "delay_step_samples", need_number, -1e6, 1e6)
        _check(self, "tone_hz", need_number, -1e12, 1e12)
        _check(self, "tone_amplitude", need_number, 0, 1)
        _check(self, "noise_rms", need_number, 0, 1)
        _check(self, "beam0_rotation_hz", need_number, -1e9, 1e9)

    def topology(self) -> Topology:
        return Topology(
            n_antennas=len(self.antennas),
            pols=self.pols,
            n_tunings=self.tunings,
            beams_per_tuning=self.beams_per_tuning,
            subsets=self.subsets or None,
        )

    def delays_samples(self, fs_in_hz: int) -> tuple[float, ...]:
        """Arrival delay of the source's wavefront at each antenna, input samples, the earliest = 0."""
        sub = ata42().subset(list(self.antennas))  # names checked by validate
        g = plane_wave_delay_s(sub.enu_m, azel_to_enu(self.source_az_deg, self.source_el_deg))[0] * fs_in_hz
        return tuple(float(x) for x in g - g.min())

    def input_extent(self, fs_in_hz: int) -> tuple[int, int]:
        """(input samples per stream, input samples per block) of the scenario's run."""
        n_in_total = round(self.duration_ms * 1e-3 * fs_in_hz)
        if n_in_total <= 0:
            raise ScenarioError(f"scenario {self.name}: duration_ms = {self.duration_ms} gives no input samples")
        return n_in_total, max(8, round(self.block_ms * 1e-3 * fs_in_hz))

    def with_duration_ms(self, ms: float) -> ToneScenario:
        ms = need_number(ms, "--ms", 0, 60_000, lo_open=True, error=ScenarioError)
        return dataclasses.replace(self, duration_ms=ms)


def _memory_bytes() -> float:
    """Physical memory of this machine (a generous 64 GiB where the OS does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 64.0 * 2**30


KINDS: dict[str, type[Scenario]] = {"leo": LeoScenario, "tone": ToneScenario}


def replace(sc: Scenario, **kw) -> Scenario:
    """`sc` with fields changed (validated; a bad value raises ScenarioError naming the field)."""
    try:
        return dataclasses.replace(sc, **kw)
    except TypeError as e:
        raise ScenarioError(f"scenario {sc.name}: {e}") from None


def _builtin_dir():
    return resources.files("host") / "scenarios"


def builtin_names() -> list[str]:
    """The built-in scenario names (host/scenarios/NAME.toml)."""
    return sorted(p.name[: -len(".toml")] for p in _builtin_dir().iterdir() if p.name.endswith(".toml"))


def from_dict(data: dict, source: str = "scenario", config: dict | None = None) -> Scenario:
    """A scenario from plain data: ``kind`` and that kind's fields, type-checked."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a table, got {type(data).__name__}")
    data = dict(data)
    if "kind" not in data:
        raise ScenarioError(f"{source}: scenario.kind is missing (one of {', '.join(KINDS)})")
    kind = data.pop("kind")
    if kind not in KINDS:
        raise ScenarioError(f"{source}: scenario.kind = {kind!r} must be one of {', '.join(KINDS)}")
    cls = KINDS[kind]
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name != "config"}
    kw: dict[str, Any] = {}
    for key, value in data.items():
        if key not in fields:
            raise ScenarioError(f"{source}: unknown key scenario.{key} for kind {kind!r} (known: {', '.join(fields)})")
        default = fields[key].default
        if isinstance(default, tuple):
            if not isinstance(value, (list, tuple)):
                raise ScenarioError(f"{source}: scenario.{key} must be a list, got {value!r}")
            value = tuple(value)
        elif type(default) in (int, float) and as_int(value) is not None:  # an integer, NumPy's too
            value = type(default)(value)
        if type(value) is not type(default):
            what = {int: "an integer", float: "a number", str: "a string"}[type(default)]
            raise ScenarioError(f"{source}: scenario.{key} = {value!r} must be {what}")
        kw[key] = value
    try:
        return cls(**kw, config=dict(config or {}))
    except ScenarioError as e:  # a field's check: the file's key is scenario.FIELD
        raise ScenarioError(f"{source}: {e.renamed(f'scenario.{e.field}')}") from None


def _read(text_source, label: str) -> dict:
    try:
        raw = text_source()
    except OSError as e:
        raise ScenarioError(f"{label}: cannot read ({e.strerror or e})") from None
    try:
        return tomllib.loads(raw.decode("utf-8") if isinstance(raw, bytes) else raw)
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{label}: not UTF-8 text (byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{label}: invalid TOML ({e})") from None


def load_scenario(spec: str | os.PathLike | None) -> Scenario:
    """A built-in name (:func:`builtin_names`) or a path to a ``.toml`` file (a str or a path
    object); None: the default scenario.

    Raises
    ------
    ScenarioError
        Neither a built-in nor a readable TOML file, an unknown table or key, a value of the wrong
        type or out of range: the message names the file, the key and the value.
    """
    spec = "default" if spec is None else os.fspath(spec) if isinstance(spec, os.PathLike) else spec
    if not isinstance(spec, str):
        raise ScenarioError(f"scenario: {spec!r} is not a name or a file name")
    if not spec.strip():  # as the command line refuses --scenario '': not the default in disguise
        raise ScenarioError(f"scenario: {spec!r} is empty; give a name or a file name (None: the default)")
    if spec in builtin_names():
        label = f"scenario {spec} (built-in)"
        data = _read((_builtin_dir() / f"{spec}.toml").read_bytes, label)
    else:
        path = Path(spec)
        if path.suffix == ".toml" and not path.exists():
            raise ScenarioError(f"{spec}: no such file")
        if path.suffix != ".toml" or not path.is_file():
            raise ScenarioError(f"{spec}: neither a built-in scenario ({', '.join(builtin_names())}) nor a .toml file")
        label = str(path)
        data = _read(path.read_bytes, label)
    for key in data:
        if key in ("topology", "rates"):
            raise ScenarioError(f"{label}: [{key}] is set by the [scenario] table; remove it")
    for key in data:
        if key != "scenario" and key not in CONFIG_SECTIONS:
            raise ScenarioError(
                f"{label}: unknown table or key {key!r} (a scenario file has [scenario] and optionally "
                f"{', '.join(f'[{s}]' for s in CONFIG_SECTIONS)})"
            )
    table = data.pop("scenario", None)
    if not isinstance(table, dict):
        raise ScenarioError(f"{label}: needs a [scenario] table")
    sc = from_dict(table, label, config=data)
    if "name" not in table:
        sc = dataclasses.replace(sc, name=Path(spec).stem)
    sc.configure(source=label)  # the width and mode sections are validated now, not at the first block
    return sc
