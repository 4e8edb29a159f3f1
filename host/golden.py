"""Golden-vector scenarios and the run that records them (`ifproc golden`).

A scenario is a few ATA-42 antennas (positions from fixtures/ata42_enu.csv), both pols, one tuning
and two beams, fed by the demo's stimulus (a tone from a source at (az, el) plus receiver noise,
host/tone.py).  Register traffic exercises what RTL gets wrong: coefficient loads at every epoch
(beam 0 a rotating phase, so a1 and b1 are non-zero; beam 1 a null), a delay rate that carries
tau across an integer-sample boundary mid-run, and a delay load that steps tau back across one
and reverses the rate.  Loads are queued block by block, so memory does not grow with the run.
"""
from __future__ import annotations

import cmath
import csv
import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ifproc.datapath.config import Config, Rates, Topology, read_toml
from .tone import DemoScenario, stimulus
from ifproc.datapath.emulator import Emulator
from ifproc.errors import ConfigError, IfprocError
from ifproc.formats.schema import TAP_STAGES
from ifproc.formats.recorder import DEFAULT_COMPRESSION, Recorder

ATA42_CSV = Path(__file__).resolve().parents[1] / "fixtures" / "ata42_enu.csv"
SPEED_OF_LIGHT_M_S = 299_792_458.0


@dataclass(frozen=True)
class GoldenScenario:
    name: str = "default"
    antennas: tuple[str, ...] = ("1a", "1f", "2b", "4e")  # ATA-42 names
    pols: tuple[str, ...] = ("X", "Y")
    beams_per_tuning: int = 2
    duration_ms: float = 2.0
    block_ms: float = 0.25  # input per emulator block (and per recorded message)
    coeff_period_samples: int = 10_300  # 10 kHz epochs: 20 in 2 ms
    source_az_deg: float = 30.0
    source_el_deg: float = 60.0
    delay_center_samples: float = 1000.0  # delay registers = center - geometric delay
    delay_rate_samples_per_s: float = 10.0  # tau1; the register's range is about +-12 samples/s
    delay_cross_fraction: float = 0.4  # where the rate carries tau across an integer sample
    delay_step_fraction: float = 0.7  # where a load steps tau back across it and reverses the rate
    delay_step_samples: float = -0.75
    tone_hz: float = 12.5e6
    tone_amplitude: float = 0.25  # of ADC full scale
    noise_rms: float = 0.15
    beam0_rotation_hz: float = 1000.0
    seed: int = 1


SCENARIOS = {
    "default": GoldenScenario(),
    # The regression fixture: every stage recorded in few samples (100 kHz epochs).
    "ci": GoldenScenario(name="ci", antennas=("1a", "2b"), duration_ms=0.08, block_ms=0.02,
                         coeff_period_samples=1030, delay_center_samples=100.0, delay_rate_samples_per_s=12.0,
                         beam0_rotation_hz=2000.0),
}


def load_scenario(spec: str) -> tuple[GoldenScenario, dict]:
    """A built-in scenario name, or a TOML file: a [scenario] table of GoldenScenario fields plus
    optional width/mode sections of a configuration (topology and rates come from [scenario]).
    Returns (scenario, configuration sections)."""
    if spec in SCENARIOS:
        return SCENARIOS[spec], {}
    if not spec.endswith(".toml"):
        raise IfprocError(f"scenario: {spec!r} is neither a built-in ({', '.join(SCENARIOS)}) nor a .toml file")
    data = read_toml(spec, IfprocError)
    table = data.pop("scenario", {})
    for sec in ("topology", "rates"):
        if sec in data:
            raise IfprocError(f"{spec}: [{sec}] is set by the [scenario] table (antennas, pols, "
                              "beams_per_tuning, coeff_period_samples); remove it")
    fields = {f.name: f for f in dataclasses.fields(GoldenScenario)}
    kw = {"name": Path(spec).stem}
    for key, value in table.items():
        if key not in fields:
            raise IfprocError(f"{spec}: unknown key 'scenario.{key}' (known: {', '.join(sorted(fields))})")
        default = fields[key].default
        if isinstance(default, tuple):
            value = tuple(value) if isinstance(value, list) else value
        elif isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not type(default):
            raise IfprocError(f"{spec}: scenario.{key} = {value!r} must be a {type(default).__name__}")
        kw[key] = value
    return GoldenScenario(**kw), data


def scenario_config(sc: GoldenScenario, base: Config | None = None) -> Config:
    """`base`'s widths and modes with the scenario's topology and coefficient period."""
    base = base or Config()
    try:
        return base.replace(
            topology=Topology(n_antennas=len(sc.antennas), pols=tuple(sc.pols), n_tunings=1,
                              beams_per_tuning=sc.beams_per_tuning),
            rates=Rates(base.rates.fs_in_hz, base.rates.fs_out_hz, coeff_period_samples=sc.coeff_period_samples))
    except ConfigError as e:
        raise IfprocError(f"scenario {sc.name}: {e}") from None


def geometric_delays_samples(sc: GoldenScenario, fs_in_hz: int) -> tuple[float, ...]:
    """Arrival delay of the source's wavefront at each antenna, input samples, the earliest = 0."""
    pos = {}
    with open(ATA42_CSV, newline="") as f:
        for row in csv.DictReader(ln for ln in f if not ln.startswith("#")):
            pos[row["name"]] = (float(row["east_m"]), float(row["north_m"]), float(row["up_m"]))
    missing = [a for a in sc.antennas if a not in pos]
    if missing:
        raise IfprocError(f"scenario {sc.name}: antennas {missing} are not ATA-42 names ({ATA42_CSV.name})")
    az, el = math.radians(sc.source_az_deg), math.radians(sc.source_el_deg)
    s = (math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el))
    lead = [sum(p * q for p, q in zip(pos[a], s)) / SPEED_OF_LIGHT_M_S * fs_in_hz for a in sc.antennas]
    return tuple(max(lead) - x for x in lead)


class _Traffic:
    """The scenario's register loads, queued on the emulator (and recorded) up to a sample index."""

    def __init__(self, cfg: Config, sc: GoldenScenario, n_total: int, emu: Emulator, rec: Recorder):
        self.cfg, self.sc, self.emu, self.rec = cfg, sc, emu, rec
        d = cfg.delay
        tau1 = round(sc.delay_rate_samples_per_s / cfg.rates.fs_out_hz * (1 << (d.frac_bits + d.rate_shift)))
        if not d.tau1_format.contains(tau1) or not d.tau1_format.contains(-tau1):
            raise IfprocError(f"scenario {sc.name}: delay_rate_samples_per_s = {sc.delay_rate_samples_per_s} "
                              f"gives tau1 code {tau1}, outside {d.tau1_format.describe()}")
        geo = geometric_delays_samples(sc, cfg.rates.fs_in_hz)
        one = 1 << d.frac_bits
        n_cross = int(sc.delay_cross_fraction * n_total)
        self.n_step = max(1, int(sc.delay_step_fraction * n_total))
        self.delays = []  # per path: (tau0 at 0, tau1)
        for a, *_ in cfg.topology.paths:
            # tau0 just below the integer nearest to the aligned delay: the rate crosses it at n_cross
            whole = round(sc.delay_center_samples - geo[a]) * one
            self.delays.append((whole - (tau1 * n_cross >> d.rate_shift) - 1, tau1))
        self.geo = geo
        self.n_queued = 0  # coefficient epochs below this sample are queued
        self.step_queued = False

    def queue(self, n_until: int) -> None:
        """Queue every load with an effective sample below n_until."""
        cfg, emu, rec, d = self.cfg, self.emu, self.rec, self.cfg.delay
        if self.n_queued == 0:
            for p, (tau0, tau1) in enumerate(self.delays):
                emu.load_delay(p, 0, tau0, tau1)
                rec.delay(p, 0, tau0, tau1)
        if not self.step_queued and self.n_step < n_until:
            self.step_queued = True
            step = round(self.sc.delay_step_samples * (1 << d.frac_bits))
            for p, (tau0, tau1) in enumerate(self.delays):
                tau = tau0 + (tau1 * self.n_step >> d.rate_shift)
                emu.load_delay(p, self.n_step, tau + step, -tau1)
                rec.delay(p, self.n_step, tau + step, -tau1)
        period = cfg.rates.coeff_period_samples
        c0, c1 = 1 << cfg.coeff.reg_frac, 1 << (cfg.coeff.reg_frac + cfg.coeff.slope_shift)
        n_ant = cfg.topology.n_antennas
        fs = cfg.rates.fs_out_hz
        while self.n_queued < n_until:
            n = self.n_queued
            for p, (a, _pol, _t, b) in enumerate(cfg.topology.paths):
                def weight(k: int) -> complex:
                    if b == 0:
                        return cmath.exp(2j * math.pi * self.sc.beam0_rotation_hz * k / fs) / n_ant
                    return cmath.exp(2j * math.pi * a / n_ant) / n_ant

                w0, w1 = weight(n), weight(n + period)  # endpoint interpolation over the epoch
                regs = (round(w0.real * c0), round((w1.real - w0.real) / period * c1),
                        round(w0.imag * c0), round((w1.imag - w0.imag) / period * c1))
                emu.load_coeff(p, n, *regs)
                rec.coeff(p, n, *regs)
            self.n_queued += period


@dataclass
class GoldenRun:
    path: str
    blocks: int
    input_samples: int  # per stream
    output_samples: int
    stop_reason: str
    seconds: float


def run_golden(path: str, sc: GoldenScenario, base: Config | None = None, taps: tuple[str, ...] = (),
               compression: str = DEFAULT_COMPRESSION, device: str = "cpu",
               should_stop: Callable[[], str | None] = lambda: None,
               progress: Callable[[float], None] | None = None) -> GoldenRun:
    """Emulate `sc` and record it to `path`.  `taps`: stages among fir, coeff, product to record.
    `should_stop` is polled between blocks: a non-empty reason ends the run there and the file is
    finalized with what was complete."""
    bad = [t for t in taps if t not in TAP_STAGES]
    if bad:
        raise IfprocError(f"taps: {bad[0]!r} is not a tap stage ({', '.join(TAP_STAGES)})")
    cfg = scenario_config(sc, base)
    fs_in = cfg.rates.fs_in_hz
    n_in_total = round(sc.duration_ms * 1e-3 * fs_in)
    block = max(8, round(sc.block_ms * 1e-3 * fs_in))
    if n_in_total <= 0:
        raise IfprocError(f"scenario {sc.name}: duration_ms = {sc.duration_ms} gives no input samples")
    emu = Emulator(cfg, device=device)
    demo = DemoScenario(tone_hz=sc.tone_hz, tone_amplitude=sc.tone_amplitude,
                        noise_rms=sc.noise_rms, geometric_delays_samples=geometric_delays_samples(sc, fs_in),
                        seed=sc.seed)
    rec = Recorder(path, cfg, stages=("adc", *taps, "beam"), compression=compression,
                   scenario=dataclasses.asdict(sc), seed=sc.seed)
    t0 = time.perf_counter()
    reason = None
    try:
        traffic = _Traffic(cfg, sc, emu.outputs_ready(n_in_total), emu, rec)
        for m in range(0, n_in_total, block):
            reason = should_stop()
            if reason:
                break
            n = min(block, n_in_total - m)
            traffic.queue(emu.outputs_ready(m + n) + 1)
            x = stimulus(cfg, demo, m, n, device)
            r = emu.process(x, taps=bool(taps))
            rec.input_block(m, x)
            rec.output_block(r)
            if progress:
                progress((m + n) / n_in_total)
    except BaseException:
        rec.abort()
        raise
    finally:
        emu.close()
    rec.finish(reason or "complete", saturation=emu.saturation_totals)
    return GoldenRun(path, rec.blocks, rec.input_samples, rec.output_samples, reason or "complete",
                     time.perf_counter() - t0)


def rerun(golden, path: str, compression: str = DEFAULT_COMPRESSION) -> GoldenRun:
    """Record again what produced the GoldenFile `golden` (its scenario, configuration and stages)
    into `path`: with unchanged arithmetic the sample content is bit-identical."""
    meta = golden.metadata["ifproc-golden"]
    try:
        data = json.loads(meta["scenario"])
        fields = {f.name: f for f in dataclasses.fields(GoldenScenario)}
        sc = GoldenScenario(**{k: tuple(v) if isinstance(fields[k].default, tuple) else v for k, v in data.items()})
    except (KeyError, ValueError, TypeError) as e:
        raise IfprocError(f"{golden.path}: its scenario metadata cannot be re-run ({e})") from None
    taps = tuple(s for s in golden.stages if s in TAP_STAGES)
    return run_golden(path, sc, golden.config, taps=taps, compression=compression)
