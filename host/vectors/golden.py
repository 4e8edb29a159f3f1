"""Golden vectors (`ifproc golden`): any scenario's traffic recorded to an ifproc-golden MCAP file.

The file holds the ADC input, every register load, the beams and, on request, the stage taps
(docs/mcap.md).  A tone scenario (host.vectors.tone) is generated and emulated block by block, so memory
does not grow with the run; a LEO scenario (host.leo.run) is simulated whole first, as `ifproc run`
does (its ADC input is ~26 MB per ms for the ATA-42: keep `--ms` short).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass

from ifproc.datapath.config import TAP_STAGES, Config
from ifproc.formats.recorder import DEFAULT_COMPRESSION, Recorder

from ..blocks import Tee, run_blocks
from ..scenario import LeoScenario, Scenario, ScenarioError, ToneScenario, from_dict


@dataclass
class GoldenRun:
    """What :func:`run_golden` wrote."""

    path: str
    blocks: int
    input_samples: int  # per stream
    output_samples: int
    stop_reason: str
    seconds: float


def run_golden(
    path: str,
    sc: Scenario,
    base: Config | None = None,
    taps: tuple[str, ...] = (),
    compression: str = DEFAULT_COMPRESSION,
    device: str = "cpu",
    should_stop: Callable[[], str | None] = lambda: None,
    progress: Callable[[float], None] | None = None,
    coverage: bool | None = None,
) -> GoldenRun:
    """Emulate `sc` on `base`'s widths and modes and record it to `path`.

    Parameters
    ----------
    path : str
        The MCAP file (written under a temporary name beside it and renamed when complete).
    sc : Scenario
        A tone or LEO scenario (host.scenario).
    base : Config, optional
        Widths and modes; the scenario's own width sections and its topology and rates apply on top.
    taps : tuple of str
        Stages among fir, coeff, product recorded besides the ADC input and the beams.
    should_stop : callable
        Polled between blocks: a non-empty reason ends the run there, and the file is finalized
        with the complete blocks and marked incomplete with that reason.
    progress : callable, optional
        Called with the fraction done after each block.
    coverage : bool, optional
        Tone scenarios: measure the corner coverage (host.vectors.coverage.Coverage) with the pure-Python
        reference run in lockstep, check its outputs against the recorded ones and store it in the
        file (``ifproc info`` prints it).  It costs about 30 us per path and output sample.
        Default: for ``traffic = "corners"`` only.
    """
    bad = [t for t in taps if t not in TAP_STAGES]
    if bad:
        raise ScenarioError(f"taps: {bad[0]!r} is not a tap stage ({', '.join(TAP_STAGES)})")
    t0 = time.perf_counter()
    if isinstance(sc, ToneScenario):
        rec, reason = _record_tone(path, sc, base, taps, compression, device, should_stop, progress, coverage)
    elif isinstance(sc, LeoScenario):
        rec, reason = _record_leo(path, sc, base, taps, compression, device, should_stop, progress)
    else:
        raise ScenarioError(f"scenario {sc.name}: kind {sc.kind!r} cannot be recorded")
    return GoldenRun(
        path, rec.blocks, rec.input_samples, rec.output_samples, reason or "complete", time.perf_counter() - t0
    )


def _record_tone(path, sc, base, taps, compression, device, should_stop, progress, coverage):
    from ifproc import Emulator, ReferenceEmulator

    from .coverage import Coverage, check_same
    from .tone import make_traffic

    cfg = sc.configure(base)
    n_in_total, block = sc.input_extent(cfg.rates.fs_in_hz)
    emu = Emulator(cfg, sc.start_sample, device=device)
    rec = Recorder(
        path,
        cfg,
        stages=("adc", *taps, "beam"),
        compression=compression,
        scenario=sc.to_dict(),
        seed=sc.seed,
        start_sample=sc.start_sample,
    )
    # Coverage is counted by the pure-Python reference run in lockstep (its observer sees every
    # requantization); its outputs are checked against the recorded ones block by block.
    cov = Coverage(cfg) if (sc.traffic == "corners" if coverage is None else coverage) else None
    ref = ReferenceEmulator(cfg, sc.start_sample, observer=cov) if cov else None
    try:
        n_total = emu.outputs_ready(emu.next_input_sample + n_in_total)
        traffic = make_traffic(cfg, sc, n_total, Tee(emu, ref, cov, rec))
        reason = run_blocks(
            emu,
            traffic,
            n_in_total,
            block,
            device,
            taps=bool(taps) or ref is not None,
            rec=rec,
            check=(lambda x, r: check_same(r, ref.process(x, taps=True))) if ref is not None else None,
            should_stop=should_stop,
            progress=progress,
        )
    except BaseException:
        rec.abort()
        raise
    finally:
        emu.close()
    rec.finish(reason or "complete", saturation=emu.saturation_totals, coverage=cov.to_dict() if cov else None)
    return rec, reason


def _record_leo(path, sc, base, taps, compression, device, should_stop, progress):
    from ..leo.run import emulate, prepare

    prep = prepare(sc, base, device=device)
    rec = Recorder(
        path, prep.config, stages=("adc", *taps, "beam"), compression=compression, scenario=sc.to_dict(), seed=sc.seed
    )
    try:
        _, sat, reason = emulate(prep, rec, taps=bool(taps), device=device, should_stop=should_stop, progress=progress)
    except BaseException:
        rec.abort()
        raise
    rec.finish(reason or "complete", saturation=sat)
    return rec, reason


def recorded_scenario(golden) -> Scenario:
    """The scenario a GoldenFile was recorded from (its metadata).  Files written before scenarios
    had a kind hold a tone scenario's fields."""
    meta = golden.metadata["ifproc-golden"]
    try:
        data = json.loads(meta["scenario"])
    except (KeyError, ValueError) as e:
        raise ScenarioError(f"{golden.path}: its scenario metadata cannot be read ({e})") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{golden.path}: its scenario metadata is not a table")
    data.setdefault("kind", "tone")
    return from_dict(data, f"{golden.path} (scenario metadata)")


def rerun(golden, path: str, compression: str = DEFAULT_COMPRESSION) -> GoldenRun:
    """Record again what produced the GoldenFile `golden` (its scenario, configuration and stages)
    into `path`: with unchanged arithmetic the sample content is bit-identical."""
    taps = tuple(s for s in golden.stages if s in TAP_STAGES)
    return run_golden(
        path,
        recorded_scenario(golden),
        golden.config,
        taps=taps,
        compression=compression,
        coverage=golden.coverage is not None,
    )
