"""The one frozen, validated configuration that every datapath stage reads.

Defaults are the ATA IF processor (155 -> 103 MS/s, 1 kHz coefficient updates, 2 pols x 4 tunings
x 4 beams) with FPGA-natural widths; docs/fixed-point.md gives the one-line rationale of each.
:meth:`Config.from_toml` loads the same structure from a file and rejects unknown keys.
Validation also proves that no intermediate of any stage can exceed int64 (see `_check_widths`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

from ..errors import ConfigError, as_int, need_int, need_number
from .fir_design import N_TAPS, TAP_OFFSET, check_design, design_table  # noqa: F401  (the FIR's shape, re-exported)
from .fixed import MAX_BITS, Format, Overflow, Quantization, Requant

INT64_SAFE_BITS = 62  # every intermediate magnitude stays below 2**62: headroom for one rounding add
MAX_SAMPLE_INDEX = (1 << 53) - 1  # absolute sample indices (input and output) stay below 2**53
# The requantization points in datapath order, each named by the stage whose output it forms
# (docs/fixed-point.md sections 5-8).  These names key saturation counts and taps everywhere,
# and the golden-vector files (ifproc.formats.schema) take their stage names from here.
STAGES = ("fir", "coeff", "product", "beam")
PATH_POINTS = STAGES[:3]  # the requantization points with one output per path; "beam" has one per beam
# The stages recorded per path when taps are asked for (BlockResult.taps), in datapath order: the
# resampler's state (docs/fixed-point.md section 4: u and tau per output) before the three points.
TAP_STAGES = ("resampler", *PATH_POINTS)


def _validate_requant(rq: Any, name: str) -> None:
    """A requantization field: a Requant of a Format (a value of another type names the field)."""
    if not isinstance(rq, Requant):
        raise ConfigError(f"{name}: {rq!r} is not a Requant")
    if not isinstance(rq.format, Format):
        raise ConfigError(f"{name}.format: {rq.format!r} is not a Format")
    rq.validate(name)


def _set_int(obj: Any, attr: str, name: str, lo: int, hi: int) -> None:
    """Check a field of a frozen section and store it as a Python int (a NumPy integer becomes one)."""
    object.__setattr__(obj, attr, need_int(getattr(obj, attr), name, lo, hi))


@dataclass(frozen=True)
class Rates:
    """Section ``[rates]``: the sample rates and the coefficient update period (checked by :class:`Config`).

    Parameters
    ----------
    fs_in_hz : int
        Complex ADC sample rate (155 MS/s).
    fs_out_hz : int
        FIR decimator output rate (103 MS/s), at most `fs_in_hz`; ``fs_in_hz / fs_out_hz`` in
        lowest terms must have a numerator below 512.
    coeff_period_samples : int
        Output samples per coefficient epoch (103,000: 1 kHz updates).
    """

    fs_in_hz: int = 155_000_000  # complex ADC rate
    fs_out_hz: int = 103_000_000  # FIR decimator output rate
    coeff_period_samples: int = 103_000  # output samples per coefficient epoch: 1 kHz updates

    def validate(self) -> None:
        _set_int(self, "fs_in_hz", "rates.fs_in_hz", 1, 10**12)
        _set_int(self, "fs_out_hz", "rates.fs_out_hz", 1, self.fs_in_hz)
        _set_int(self, "coeff_period_samples", "rates.coeff_period_samples", 1, 1 << 24)
        g = math.gcd(self.fs_in_hz, self.fs_out_hz)
        if self.fs_in_hz // g >= 1 << 9:
            raise ConfigError(
                f"rates: fs_in_hz/fs_out_hz = {self.fs_in_hz // g}/{self.fs_out_hz // g} in lowest terms; "
                "the numerator must be below 512 so that n * numerator fits int64 for every n < 2**53"
            )

    @property
    def ratio(self) -> tuple[int, int]:
        """(R_num, R_den): input samples per output sample = R_num / R_den, in lowest terms."""
        g = math.gcd(self.fs_in_hz, self.fs_out_hz)
        return self.fs_in_hz // g, self.fs_out_hz // g


@dataclass(frozen=True)
class Topology:
    """Section ``[topology]``: which signal paths exist (checked by :class:`Config`).

    Beam (tuning t, beam b) sums the antennas in ``subsets[t * beams_per_tuning + b]``, for each pol.

    Parameters
    ----------
    n_antennas : int
        Antennas, 1 to 4096.
    pols : tuple of str
        One or two distinct polarization names.
    n_tunings : int
        Tunings per antenna and pol, 1 to 16.
    beams_per_tuning : int
        Beams formed from each tuning, 1 to 64.
    subsets : tuple of tuple of int, optional
        Per (tuning, beam), the increasing antenna indices it sums; None: every beam uses every antenna.
    """

    n_antennas: int = 42
    pols: tuple[str, ...] = ("X", "Y")
    n_tunings: int = 4
    beams_per_tuning: int = 4
    subsets: tuple[tuple[int, ...], ...] | None = None  # None: every beam uses every antenna

    def validate(self) -> None:
        _set_int(self, "n_antennas", "topology.n_antennas", 1, 4096)
        if (
            not isinstance(self.pols, tuple)
            or not 1 <= len(self.pols) <= 2
            or len(set(self.pols)) != len(self.pols)
            or not all(isinstance(p, str) and p.isascii() and p.isalnum() for p in self.pols)
        ):  # a pol names channels and files (/beam/X/t0/b0, beam_X_t0_b0.hex): letters and digits only
            raise ConfigError(
                f"topology.pols: {self.pols!r} must be one or two distinct names of letters and digits, e.g. ['X', 'Y']"
            )
        _set_int(self, "n_tunings", "topology.n_tunings", 1, 16)
        _set_int(self, "beams_per_tuning", "topology.beams_per_tuning", 1, 64)
        if self.subsets is not None:
            n_beams = self.n_tunings * self.beams_per_tuning
            if not isinstance(self.subsets, (tuple, list)) or len(self.subsets) != n_beams:
                got = f"{len(self.subsets)} subsets" if isinstance(self.subsets, (tuple, list)) else repr(self.subsets)
                raise ConfigError(f"topology.subsets: {got} given, need one per (tuning, beam) = {n_beams}")
            subsets = []
            for i, s in enumerate(self.subsets):
                name = f"topology.subsets[{i}]"
                if not isinstance(s, (tuple, list)):
                    raise ConfigError(f"{name}: {s!r} is not a list of antenna indices")
                if not s:
                    raise ConfigError(f"{name}: empty; every beam needs at least one antenna")
                s = tuple(need_int(a, name, 0, self.n_antennas - 1) for a in s)
                if len(set(s)) != len(s) or list(s) != sorted(s):
                    raise ConfigError(f"{name}: {list(s)!r} must list distinct antennas in increasing order")
                subsets.append(s)
            object.__setattr__(self, "subsets", tuple(subsets))

    def subset(self, tuning: int, beam: int) -> tuple[int, ...]:
        if self.subsets is None:
            return tuple(range(self.n_antennas))
        return self.subsets[tuning * self.beams_per_tuning + beam]

    @property
    def n_streams(self) -> int:
        """Digitized input streams: one per (antenna, pol, tuning)."""
        return self.n_antennas * len(self.pols) * self.n_tunings

    def stream_index(self, antenna: int, pol: int, tuning: int) -> int:
        return (antenna * len(self.pols) + pol) * self.n_tunings + tuning

    @property
    def n_beams(self) -> int:
        """Beam outputs: one per (pol, tuning, beam)."""
        return len(self.pols) * self.n_tunings * self.beams_per_tuning

    def beam_index(self, pol: int, tuning: int, beam: int) -> int:
        return (pol * self.n_tunings + tuning) * self.beams_per_tuning + beam

    @cached_property
    def paths(self) -> tuple[tuple[int, int, int, int], ...]:
        """Every signal path (antenna, pol, tuning, beam), grouped by beam in beam_index order."""
        out = []
        for p in range(len(self.pols)):
            for t in range(self.n_tunings):
                for b in range(self.beams_per_tuning):
                    out.extend((a, p, t, b) for a in self.subset(t, b))
        return tuple(out)

    @cached_property
    def path_index(self) -> dict[tuple[int, int, int, int], int]:
        return {path: i for i, path in enumerate(self.paths)}

    def path_name(self, path: tuple[int, int, int, int]) -> str:
        a, p, t, b = path
        return f"path (antenna {a}, pol {self.pols[p]}, tuning {t}, beam {b})"

    @property
    def max_subset(self) -> int:
        return max(len(self.subset(t, b)) for t in range(self.n_tunings) for b in range(self.beams_per_tuning))


@dataclass(frozen=True)
class DelayConfig:
    """Section ``[delay]``: delay register tau0 (unsigned, int_bits.frac_bits input samples) and rate tau1 (signed).

    Parameters
    ----------
    int_bits, frac_bits : int
        Integer and fractional bits of tau0, in input samples (u27.16: 0 to 2047 samples).
    rate_bits : int
        Width of tau1 (signed).
    rate_shift : int
        The fractional bits of tau1 beyond frac_bits (tau1 is in input samples per output sample).
    """

    int_bits: int = 11  # 0..2047 input samples: the paper's tau_max ~ 1000 samples with margin
    frac_bits: int = 16
    rate_bits: int = 18
    rate_shift: int = 24  # tau1 has frac_bits + rate_shift fractional bits (input samples per output sample)

    def validate(self) -> None:
        _set_int(self, "int_bits", "delay.int_bits", 1, 16)
        _set_int(self, "frac_bits", "delay.frac_bits", 0, 24)
        _set_int(self, "rate_bits", "delay.rate_bits", 2, MAX_BITS)
        _set_int(self, "rate_shift", "delay.rate_shift", 0, 40)

    @property
    def tau0_format(self) -> Format:
        return Format(False, self.int_bits + self.frac_bits, self.frac_bits)

    @property
    def tau1_format(self) -> Format:
        return Format(True, self.rate_bits, self.frac_bits + self.rate_shift)


@dataclass(frozen=True)
class FirConfig:
    """Section ``[fir]``: the 8-tap polyphase FIR (docs/fixed-point.md section 5).

    Parameters
    ----------
    n_phases : int
        Phases per input sample (rows of the tap table).
    tap_bits, tap_frac : int
        Tap format, signed (s18.16).
    passband_fraction : float
        Fraction of the output Nyquist band that the designed table keeps flat, in (0, 1).
    out : Requant
        Requantization of the FIR output (signed).
    taps : tuple of tuple of int, optional
        A table of n_phases rows of 8 tap codes to use instead of the designed one.
    """

    n_phases: int = 32  # phase grid 1/32 sample: rounding error <= 1/64 sample, well inside +-0.1
    tap_bits: int = 18  # the 18-bit port of a DSP48 multiplier
    tap_frac: int = 16  # taps in [-2, 2); unity DC gain = 65536
    passband_fraction: float = 0.9  # usable fraction of the output Nyquist band (the paper's 90%)
    out: Requant = Requant(Format(True, 18, 16))
    taps: tuple[tuple[int, ...], ...] | None = None  # a user's table instead of the designed one

    def validate(self) -> None:
        _set_int(self, "n_phases", "fir.n_phases", 1, 4096)
        _set_int(self, "tap_bits", "fir.tap_bits", 2, MAX_BITS)
        _set_int(self, "tap_frac", "fir.tap_frac", 0, 48)
        if self.taps is not None:
            fmt = self.tap_format
            if not isinstance(self.taps, tuple) or len(self.taps) != self.n_phases:
                raise ConfigError(
                    f"fir.taps: need fir.n_phases = {self.n_phases} rows, got "
                    f"{len(self.taps) if isinstance(self.taps, tuple) else self.taps!r}"
                )
            rows = []
            for p, row in enumerate(self.taps):
                if not isinstance(row, tuple) or len(row) != N_TAPS:
                    raise ConfigError(f"fir.taps[{p}]: need {N_TAPS} taps, got {row!r}")
                codes = tuple(as_int(h) for h in row)
                for k, (h, code) in enumerate(zip(row, codes, strict=True)):
                    if code is None or not fmt.contains(code):
                        raise ConfigError(f"fir.taps[{p}][{k}]: {h!r} does not fit the tap format {fmt.describe()}")
                rows.append(codes)
            object.__setattr__(self, "taps", tuple(rows))
        band = need_number(self.passband_fraction, "fir.passband_fraction", 0, 1, lo_open=True, hi_open=True)
        object.__setattr__(self, "passband_fraction", band)
        _validate_requant(self.out, "fir.out")
        if not self.out.format.signed:
            raise ConfigError("fir.out.format.signed: false; the FIR output is a signed complex sample")

    @property
    def tap_format(self) -> Format:
        return Format(True, self.tap_bits, self.tap_frac)


@dataclass(frozen=True)
class CoeffConfig:
    """Section ``[coeff]``: the coefficient registers and requantization (docs/fixed-point.md section 6).

    Registers a0, b0 have the reg format; a1, b1 have slope_bits, reg_frac + slope_shift fractional bits.

    Parameters
    ----------
    reg_bits, reg_frac : int
        Format of a0 and b0, signed (s18.16).
    slope_bits : int
        Width of a1 and b1, signed.
    slope_shift : int
        The fractional bits of a1 and b1 beyond reg_frac (they are per output sample).
    out : Requant
        Requantization of the coefficient c = a + ib (signed).
    """

    reg_bits: int = 18
    reg_frac: int = 16  # a0, b0 in [-2, 2): |c| up to 1 with headroom for nulling weights
    slope_bits: int = 18
    slope_shift: int = 15  # a1 LSB 2**-31 per sample: <= 1.6 LSB of drift over a 103,000-sample epoch
    out: Requant = Requant(Format(True, 18, 16))

    def validate(self) -> None:
        _set_int(self, "reg_bits", "coeff.reg_bits", 2, MAX_BITS)
        _set_int(self, "reg_frac", "coeff.reg_frac", 0, 48)
        _set_int(self, "slope_bits", "coeff.slope_bits", 2, MAX_BITS)
        _set_int(self, "slope_shift", "coeff.slope_shift", 0, 40)
        _validate_requant(self.out, "coeff.out")
        if not self.out.format.signed:
            raise ConfigError("coeff.out.format.signed: false; a and b are signed")

    @property
    def c0_format(self) -> Format:
        return Format(True, self.reg_bits, self.reg_frac)

    @property
    def c1_format(self) -> Format:
        return Format(True, self.slope_bits, self.reg_frac + self.slope_shift)


@dataclass(frozen=True)
class RequantPoint:
    """One requantization point of the datapath, with the precision of the value in front of it.

    The exact value that enters it has `frac_in` fractional bits; `requant` maps it to the stage's
    output format.

    Parameters
    ----------
    frac_in : int
        Fractional bits of the full-precision value in front of the point (``F_in`` in
        docs/fixed-point.md section 1).
    requant : Requant
        Output format, quantization and overflow modes of the point.
    """

    frac_in: int
    requant: Requant


class RequantPoints(NamedTuple):
    """The four requantization points, in datapath order (field names are :data:`STAGES`)."""

    fir: RequantPoint  # acc = sum_k h[k] * x[m - 3 + k]: adc.frac + fir.tap_frac
    coeff: RequantPoint  # A = a0 * 2**slope_shift + a1 * t: coeff.reg_frac + coeff.slope_shift
    product: RequantPoint  # y * c: fir.out.frac + coeff.out.frac
    beam: RequantPoint  # the exact sum of a beam's products: product.frac


assert RequantPoints._fields == STAGES


@dataclass(frozen=True)
class Config:
    """The datapath configuration: rates, topology, every width and every requantization mode.

    Frozen and validated on construction; the defaults are the ATA IF processor
    (docs/fixed-point.md section 11).  Sections are replaced whole, e.g.
    ``cfg.replace(topology=Topology(n_antennas=8))``; :meth:`from_toml` reads a file.

    Parameters
    ----------
    rates : Rates
        Sample rates and the coefficient update period.
    topology : Topology
        Antennas, pols, tunings and beams: which signal paths exist.
    adc : Format
        The complex ADC sample format, signed (s8.7).
    delay : DelayConfig
        Widths of the delay register and its rate.
    fir : FirConfig
        The polyphase FIR: phases, tap format, output requantization, optional tap table.
    coeff : CoeffConfig
        Widths of the coefficient registers and the coefficient requantization.
    product : Requant
        Requantization of the complex product (s18.16 RND_CONV/SAT).
    beam : Requant
        Requantization of the beam sum (s16.8 RND_CONV/SAT).

    Raises
    ------
    ConfigError
        A section of the wrong type, a value outside its range, or widths whose intermediates
        could reach 2**62 (docs/fixed-point.md section 9); the message names the fields.
    """

    rates: Rates = field(default_factory=Rates)
    topology: Topology = field(default_factory=Topology)
    adc: Format = Format(True, 8, 7)  # 8-bit complex ADC, values in [-1, 1)
    delay: DelayConfig = field(default_factory=DelayConfig)
    fir: FirConfig = field(default_factory=FirConfig)
    coeff: CoeffConfig = field(default_factory=CoeffConfig)
    product: Requant = Requant(Format(True, 18, 16))
    beam: Requant = Requant(Format(True, 16, 8))

    def __post_init__(self) -> None:
        for name, cls in (
            ("rates", Rates),
            ("topology", Topology),
            ("delay", DelayConfig),
            ("fir", FirConfig),
            ("coeff", CoeffConfig),
            ("adc", Format),
            ("product", Requant),
            ("beam", Requant),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name}: {getattr(self, name)!r} is not a {cls.__name__}")
        self.rates.validate()
        self.topology.validate()
        self.adc.validate("adc")
        if not self.adc.signed:
            raise ConfigError("adc.signed: false; the ADC delivers signed I/Q samples")
        self.delay.validate()
        self.fir.validate()
        if self.fir.taps is None:  # the table is designed on first use: refuse now what the design would
            fir = self.fir
            try:
                check_design(
                    fir.n_phases,
                    fir.tap_bits,
                    fir.tap_frac,
                    self.rates.fs_in_hz,
                    self.rates.fs_out_hz,
                    float(fir.passband_fraction),
                )
            except ConfigError as e:  # it names its argument, a field of [fir] (the rates are checked above)
                why = f"{e.why} (for the designed table; fir.taps gives a table of any format)"
                raise e.renamed(f"fir.{e.field}", why=why) from None
        self.coeff.validate()
        _validate_requant(self.product, "product")
        _validate_requant(self.beam, "beam")
        if not (self.product.format.signed and self.beam.format.signed):
            raise ConfigError("product/beam: formats must be signed")
        self._check_widths()

    # -- int64 safety -------------------------------------------------------------------------
    def _check_widths(self) -> None:
        """Reject widths whose intermediates could reach 2**62 (the kernels compute in int64)."""

        def need(bits: float, what: str, fields: str) -> None:
            if bits > INT64_SAFE_BITS:
                raise ConfigError(
                    f"{fields}: {what} needs {math.ceil(bits)} bits, more than the {INT64_SAFE_BITS} "
                    "that int64 intermediates allow; reduce these widths"
                )

        def rq_bits(acc_bits: float, point: RequantPoint) -> float:
            return acc_bits + max(0, point.requant.format.frac - point.frac_in)  # a left shift when frac grows

        points = self.requant_points
        fir_acc = self.adc.magnitude_bits + self.fir.tap_bits - 1 + math.log2(N_TAPS)
        need(rq_bits(fir_acc, points.fir), "the FIR accumulator", "adc.bits, fir.tap_bits, fir.out.format.frac")

        c = self.coeff
        period_bits = (
            math.log2(max(1, self.rates.coeff_period_samples - 1)) if self.rates.coeff_period_samples > 1 else 0
        )
        coeff_acc = max(c.reg_bits - 1 + c.slope_shift, c.slope_bits - 1 + period_bits) + 1
        need(
            rq_bits(coeff_acc, points.coeff),
            "the coefficient accumulator a0*2**slope_shift + a1*t",
            "coeff.reg_bits, coeff.slope_bits, coeff.slope_shift, rates.coeff_period_samples",
        )

        cm_acc = self.fir.out.format.magnitude_bits + c.out.format.magnitude_bits + 1
        need(rq_bits(cm_acc, points.product), "the complex product", "fir.out.format.bits, coeff.out.format.bits")

        beam_acc = self.product.format.magnitude_bits + math.log2(self.topology.max_subset)
        need(rq_bits(beam_acc, points.beam), "the beam sum", "product.format.bits, topology")

        d = self.delay
        need(
            d.int_bits + d.frac_bits + d.rate_shift + 1,
            "the delay accumulator tau0*2**rate_shift + tau1*dn",
            "delay.int_bits, delay.frac_bits, delay.rate_shift",
        )
        _r_num, r_den = self.rates.ratio
        pos = math.log2(2 * r_den) + d.int_bits + d.frac_bits + math.log2(self.fir.n_phases) + 1
        need(pos, "the resampler position", "delay.int_bits, delay.frac_bits, fir.n_phases, rates")

    # -- derived --------------------------------------------------------------------------------
    @cached_property
    def requant_points(self) -> RequantPoints:
        """The four requantization points (``cfg.requant_points.fir``, ... in :data:`STAGES` order), each
        with the fractional bits of the exact value in front of it: the one source of those widths
        for the reference functions, the kernels' parameters and the benchmarks."""
        fir, coeff = self.fir, self.coeff
        return RequantPoints(
            fir=RequantPoint(self.adc.frac + fir.tap_frac, fir.out),
            coeff=RequantPoint(coeff.reg_frac + coeff.slope_shift, coeff.out),
            product=RequantPoint(fir.out.format.frac + coeff.out.format.frac, self.product),
            beam=RequantPoint(self.product.format.frac, self.beam),
        )

    @cached_property
    def fir_table(self) -> tuple[tuple[int, ...], ...]:
        """fir.taps if given, else the quantized n_phases x 8 table designed by :mod:`ifproc.datapath.fir_design`."""
        if self.fir.taps is not None:
            return self.fir.taps
        return design_table(
            self.fir.n_phases,
            self.fir.tap_bits,
            self.fir.tap_frac,
            self.rates.fs_in_hz,
            self.rates.fs_out_hz,
            float(self.fir.passband_fraction),
        )

    def replace(self, **sections: Any) -> Config:
        """A new validated Config with whole sections replaced (``cfg.replace(topology=...)``)."""
        unknown = [k for k in sections if k not in {f.name for f in dataclasses.fields(self)}]
        if unknown:
            raise ConfigError(f"{unknown[0]}: not a section of Config (known: {', '.join(self.to_dict())})")
        return dataclasses.replace(self, **sections)

    # -- TOML -----------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> Config:
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a table, got {type(data).__name__}")
        _reject_unknown(data, {f.name for f in dataclasses.fields(cls)}, "", source)
        kw: dict[str, Any] = {}
        sections = {"rates": Rates, "topology": Topology, "delay": DelayConfig, "fir": FirConfig, "coeff": CoeffConfig}
        for name, sec_cls in sections.items():
            if name in data:
                kw[name] = _build_section(sec_cls, data[name], name, source)
        if "adc" in data:
            kw["adc"] = _build_format(data["adc"], "adc", source, default=cls.adc)
        for name in ("product", "beam"):
            if name in data:
                kw[name] = _build_requant(data[name], name, source, default=getattr(cls, name))
        try:
            return cls(**kw)
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None

    @classmethod
    def from_toml(cls, path: str) -> Config:
        return cls.from_dict(read_toml(path), source=path)

    def to_dict(self) -> dict:
        """Plain data (TOML/JSON-friendly): ``Config.from_dict(cfg.to_dict()) == cfg``."""

        def conv(v: Any) -> Any:
            if isinstance(v, (Quantization, Overflow)):
                return v.name
            if dataclasses.is_dataclass(v):
                if isinstance(v, Requant):
                    return {**conv(v.format), "quantization": v.quantization.name, "overflow": v.overflow.name}
                return {
                    f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v) if getattr(v, f.name) is not None
                }
            if isinstance(v, tuple):
                return [conv(x) for x in v]
            return v

        return conv(self)

    def to_toml(self) -> str:
        """The configuration as a TOML document that :meth:`from_toml` reads back to an equal Config."""
        lines: list[str] = []
        for sec, body in self.to_dict().items():
            scalars = {k: v for k, v in body.items() if not isinstance(v, dict)}
            lines.append(f"[{sec}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in scalars.items()]
            for k, v in body.items():
                if isinstance(v, dict):
                    lines.append(f"[{sec}.{k}]")
                    lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
            lines.append("")
        return "\n".join(lines)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def read_toml(path: str, error: type[Exception] = ConfigError) -> dict:
    """A TOML file's tables; an unreadable or malformed file raises `error` naming the file."""
    if not isinstance(path, (str, os.PathLike)):  # open(3) would read file descriptor 3
        raise error(f"path: {path!r} is not a file name")
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise error(f"{path}: not valid TOML ({e})") from None
    except UnicodeDecodeError as e:
        raise error(f"{path}: not UTF-8 text (byte {e.start})") from None


def _reject_unknown(data: dict, known: set[str], prefix: str, source: str) -> None:
    for key in data:
        if key not in known:
            raise ConfigError(f"{source}: unknown key '{prefix}{key}' (known: {', '.join(sorted(known))})")


def _build_format(data: Any, name: str, source: str, default: Format) -> Format:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {name} must be a table with signed/bits/frac, got {data!r}")
    _reject_unknown(data, {"signed", "bits", "frac"}, f"{name}.", source)
    return Format(data.get("signed", default.signed), data.get("bits", default.bits), data.get("frac", default.frac))


def _build_requant(data: Any, name: str, source: str, default: Requant) -> Requant:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {name} must be a table, got {data!r}")
    _reject_unknown(data, {"signed", "bits", "frac", "quantization", "overflow"}, f"{name}.", source)
    fmt = _build_format(
        {k: v for k, v in data.items() if k in ("signed", "bits", "frac")}, name, source, default.format
    )
    return Requant(fmt, data.get("quantization", default.quantization), data.get("overflow", default.overflow))


def _build_section(cls: type, data: Any, name: str, source: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: [{name}] must be a table, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _reject_unknown(data, set(fields), f"{name}.", source)
    kw: dict[str, Any] = {}
    for key, value in data.items():
        default = fields[key].default
        if isinstance(default, Requant):
            kw[key] = _build_requant(value, f"{name}.{key}", source, default)
        elif key == "pols":
            kw[key] = tuple(value) if isinstance(value, list) else value
        elif key in ("subsets", "taps"):
            if not isinstance(value, list) or not all(isinstance(s, list) for s in value):
                raise ConfigError(f"{source}: {name}.{key} must be a list of lists, got {value!r}")
            kw[key] = tuple(tuple(s) for s in value)
        else:
            kw[key] = value
    return cls(**kw)
