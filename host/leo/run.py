"""The end-to-end job on a LEO scenario (`ifproc run`): a LEO nulled in the bit-exact beam output.

    geometry + LEO pass (host)  ->  delay and coefficient register streams (host.model.streams)
    antenna voltages (host.leo.simulate)  ->  ifproc.Emulator  ->  beams  ->  measurements, plots, MCAP

The scenario is a :class:`host.scenario.LeoScenario`.  Each polarization has two beams over the
same antennas and the same ADC samples: beam 0 tracks the source and nulls the LEO ("nulling
on"), beam 1 only tracks ("nulling off").  :func:`prepare` and :func:`emulate` are the two halves
that `ifproc golden` shares with the run; :func:`run_scenario` adds the measurement.

Measurements, all from DFTs over the measurement window (the last `window_ms` of the run; the
first `settle_ms` are skipped: filter history, and the source is periodic over the window so every
source line and every tone falls exactly on a DFT bin; no taper needed):

* RFI response per tone k: P_k = |X(f_k)|^2 - noise_k, X the beam's DFT (normalized by the window
  length) at the tone's bin and noise_k the mean |X|^2 of the guard bins beside it (bins 3 ... 39
  away: no source, no tone there), i.e. the coherent tone power with the noise floor's expectation
  removed.  Quoted relative to the beam maximum |a_k|^2 (N w)^2 (N antennas of weight w: the tone
  as it would come through the un-nulled beam pointed at it) and, for the null depth, relative to
  the un-nulled beam: depth = 10 log10(sum_in-band P_k(on) / sum_in-band P_k(off)).  Pols summed.
* Source gain: the least-squares complex gain of the beam against the known source waveform,
  G = sum_b X_b conj(R_b) / sum_b |R_b|^2 over the source's bins, R the source as the ideal aligned
  beam would deliver it; quoted as 20 log10 |G| / (N w): 0 dB is a perfect sum of N antennas.
* Float model: the same path with the ideal (unquantized, continuous) c_j(t) of host.model.streams at
  the exact set delays tau_j(t) (no registers, no FIR, no rounding), fed the same comb and source:
  H(f, t) = sum_j c_j(t) exp(-2 pi i [f tau_j(t) + (f_LO + f) D_j(t - tau_j(t))]), averaged over the
  window on a fine time grid (the DFT bin of a slowly modulated tone is the mean of its envelope).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ifproc.errors import IfprocError
from ifproc.files import OutputSet, new_run_id

from ..model.delays import bulk_delay_s, plane_wave_delay_s, set_delay_s, spherical_wave_delay_s
from ..model.geometry import C_M_S, ata42, ata350
from ..model.sky import CelestialSource, PolarLeo
from ..model.streams import Tracking, coefficients, register_streams
from ..scenario import GUARD_BINS, LeoScenario, ScenarioError
from . import simulate as simulation  # called as simulation.simulate: tests count the calls
from .plot import render_png
from .simulate import NODE_STEP, Stimulus, make_comb, source_spectrum

FLOAT_TIMES = 64  # float-model time samples over the window
NOISE_BINS = (3, GUARD_BINS)  # guard bins [3, 40) either side of a tone: the noise floor estimate
BLOCK_IN = 155 * 500  # input samples per emulator call (0.5 ms)


def _array(rs: LeoScenario, antennas=None):
    arr = ata42() if rs.array == "ata42" else ata350()
    n = rs.n_antennas or len(arr)
    if not 1 <= n <= len(arr):
        raise ScenarioError(f"n_antennas: {n} must be in [1, {len(arr)}] for {rs.array}")
    if antennas is None:
        return arr.subset(arr.names[:n])
    names = tuple(antennas)
    unknown = [a for a in names if a not in arr.names]
    if unknown or len(set(names)) != len(names) or len(names) != n:
        raise ScenarioError(
            f"antennas: {list(names)[:8]}{'...' if len(names) > 8 else ''} must be {n} distinct antennas of "
            f"{rs.array} (n_antennas){f'; unknown: {unknown[0]!r}' if unknown else ''}"
        )
    return arr.subset(names)


def _leo_delay_at(leo: PolarLeo, enu, t_s) -> np.ndarray:
    """Near-field delay g_j of antenna j at times t_s[..., j] (any shape ending in N)."""
    t = np.asarray(t_s, dtype=float)
    e = leo.position_enu_m(t.ravel()).reshape(t.shape + (3,))
    r = np.broadcast_to(enu, t.shape + (3,))
    num = np.sum(r * r, axis=-1) - 2 * np.sum(e * r, axis=-1)
    return num / (np.linalg.norm(e - r, axis=-1) + np.linalg.norm(e, axis=-1)) / C_M_S


def _src_delay_at(src: CelestialSource, enu, t_s) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    s = src.direction_enu(t.ravel()).reshape(t.shape + (3,))
    return -np.sum(s * np.broadcast_to(enu, t.shape + (3,)), axis=-1) / C_M_S


@dataclass
class Prepared:
    """A LEO scenario's register streams and ADC samples, ready to emulate."""

    scenario: LeoScenario
    config: object  # ifproc Config: two beams per tuning (0 nulling on, 1 off)
    config1: object  # the same with one beam per tuning: the register streams' configuration
    array: object
    source: CelestialSource
    leo: PolarLeo
    tracking_on: Tracking
    tracking_off: Tracking
    streams: dict  # beam b -> host.model.streams.RegisterStreams
    stimulus: object  # host.leo.simulate.Stimulus (None: prepared without samples)
    comb: object
    src_bins: np.ndarray
    src_spec: np.ndarray
    n_w0: int  # settle, output samples
    n_w: int  # measurement window, output samples
    n_in: int  # input samples per stream
    n_epochs: int
    timing: dict = field(default_factory=dict)
    sim_inputs: simulation.SimInputs | None = None  # what the simulator is given (None: prepared with `adc`)

    @property
    def n_total(self) -> int:
        return self.n_w0 + self.n_w

    def loads(self):
        """Every register load: (path index, path, 'delay' | 'coeff', (n, *codes)) in path order."""
        topo = self.config.topology
        idx1 = self.config1.topology.path_index
        for p, (a, pol, tun, b) in enumerate(topo.paths):
            delay, coeff = self.streams[b].path_loads(idx1[(a, pol, tun, 0)])
            for ld in delay:
                yield p, (a, pol, tun, b), "delay", ld
            for ld in coeff:
                yield p, (a, pol, tun, b), "coeff", ld


def prepare(
    rs: LeoScenario,
    base_config=None,
    device: str = "cpu",
    n_threads: int | None = None,
    antennas=None,
    adc: tuple | None = None,
    simulate: bool = True,
) -> Prepared:
    """Geometry, register streams and antenna voltages of `rs` on `base_config`'s widths and modes.

    Parameters
    ----------
    rs : LeoScenario
        The scenario.
    base_config : ifproc.Config, optional
        Widths and modes (the topology and the rates are the scenario's).
    device, n_threads : str, int, optional
        Where the simulation runs (warp device, host threads).
    antennas : sequence of str, optional
        Names of the array's antennas to use, in this order (``rs.n_antennas`` of them); default:
        the first ``rs.n_antennas`` (host.sweep's ``--antennas outer:N`` picks others).
    adc : (array, int), optional
        ADC codes (n_streams, n_in, 2) int8 and their clipped-component count from an earlier
        simulation of the same scenario, antennas and ADC format (host.sweep's input cache, e.g. a
        memory map): used instead of simulating.  Their shape is checked, not their content.
    simulate : bool
        False: the register streams and ``sim_inputs`` only, ``stimulus`` None (host.sweep checks
        that the nulls can be formed before any work).

    Raises
    ------
    ScenarioError
        Nulls the array cannot form, a window that is not a whole number of output groups,
        antennas that are not the scenario's, or `adc` of the wrong shape or type.
    """
    timing = {}
    array = _array(rs, antennas)
    src = CelestialSource(rs.source_az_deg, rs.source_el_deg)
    leo = PolarLeo(rs.leo_altitude_m)
    cfg = rs.configure(base_config)
    cfg1 = cfg.replace(topology=dataclasses.replace(cfg.topology, beams_per_tuning=1))
    rates = cfg.rates
    fs_in, fs_out = float(rates.fs_in_hz), float(rates.fs_out_hz)
    r_num, r_den = rates.ratio
    n_w = int(round(rs.window_ms * 1e-3 * fs_out))  # window, output samples
    n_period = n_w * r_num // r_den  # the same window at the input rate
    if n_period * r_den != n_w * r_num:
        raise ScenarioError(f"window_ms: {rs.window_ms} is not a whole number of {r_den}-sample output groups")
    n_w0 = int(round(rs.settle_ms * 1e-3 * fs_out))
    n_total = n_w0 + n_w
    n_in = -(-n_total * r_num // r_den) + 8
    window_s = n_w / fs_out
    t_mid = leo.time_at_elevation_s(rs.leo_elevation_deg)
    t0_s = t_mid - (n_w0 + n_w / 2) / fs_out  # scenario time of output sample 0
    on = Tracking(
        array=array,
        source=src,
        leo=leo,
        t0_s=t0_s,
        tuning_freqs_hz=(rs.freq_hz,),
        null_bandwidth_hz=rs.null_bandwidth_hz,
        depth_db=rs.depth_db,
        method=rs.method,
        null_points=rs.null_points or None,
    )
    off = dataclasses.replace(on, leo=None)
    rng = np.random.default_rng(rs.seed)

    # Register streams: nulled for beam 0, un-nulled for beam 1; both from the same delays.
    t = time.perf_counter()
    n_epochs = -(-n_total // rs.coeff_period_samples) + 1
    try:
        streams = {0: register_streams(cfg1, on, 0, n_epochs), 1: register_streams(cfg1, off, 0, n_epochs)}
    except ValueError as e:  # host.model.weights: nulls the array cannot form, with the value named
        raise ScenarioError(f"scenario {rs.name}: {e}") from None
    timing["registers_s"] = time.perf_counter() - t

    # Antenna voltages.
    t = time.perf_counter()
    comb = make_comb(rs.tone_span_hz, rs.tone_spacing_hz, rs.tone_amplitude, rng)
    src_bins, src_spec = source_spectrum(len(rs.pols), window_s, rs.source_bandwidth_hz, rs.source_rms, comb, rng)
    inputs = None
    if adc is not None:
        samples, clips = adc
        want = (cfg.topology.n_streams, n_in, 2)
        if tuple(getattr(samples, "shape", ())) != want or getattr(samples, "dtype", None) != np.int8:
            raise ScenarioError(
                f"scenario {rs.name}: cached ADC input of shape {getattr(samples, 'shape', None)} "
                f"{getattr(samples, 'dtype', '')}, expected {want} int8"
            )
        stim = Stimulus(samples, comb, src_spec, np.asarray(src_bins), int(clips))
    else:
        nodes_t = t0_s + np.arange(n_in // NODE_STEP + 3) * NODE_STEP / fs_in
        fib = array.fibre_delay_s[None, :]
        leo_d = spherical_wave_delay_s(array.enu_m, leo.position_enu_m(nodes_t)) + fib
        src_d = plane_wave_delay_s(array.enu_m, src.direction_enu(nodes_t)) + fib
        inputs = simulation.SimInputs(
            config=cfg,
            n_in=n_in,
            n_period=n_period,
            window_s=window_s,
            leo_delay_s=leo_d,
            src_delay_s=src_d,
            f_lo_hz=rs.freq_hz,
            comb=comb,
            src_bins=src_bins,
            src_spec=src_spec,
            noise_rms=rs.noise_rms,
            seed=rs.seed,
        )
        stim = simulation.simulate(inputs, device=device, n_threads=n_threads) if simulate else None
    timing["simulate_s"] = time.perf_counter() - t
    return Prepared(
        rs,
        cfg,
        cfg1,
        array,
        src,
        leo,
        on,
        off,
        streams,
        stim,
        comb,
        src_bins,
        src_spec,
        n_w0,
        n_w,
        n_in,
        n_epochs,
        timing,
        inputs,
    )


def emulate(
    prep: Prepared,
    rec=None,
    taps: bool = False,
    on_block: Callable | None = None,
    device: str = "cpu",
    n_threads: int | None = None,
    should_stop: Callable[[], str | None] = lambda: None,
    progress: Callable[[float], None] | None = None,
):
    """Run the bit-exact emulator over the prepared samples.

    rec, if given, is an ifproc.formats.recorder.Recorder that gets every register load and block;
    on_block(BlockResult) sees every block (with taps only if `taps`) after it is processed.
    `should_stop` is polled between blocks: a reason ends the run there.  Returns (beams
    (n_beams, n_total, 2) int32, saturation totals, stop reason or None).
    """
    from ifproc import Emulator

    cfg = prep.config
    n_total, n_in = prep.n_total, prep.n_in
    emu = Emulator(cfg, device=device, n_threads=n_threads)
    beams = np.zeros((cfg.topology.n_beams, n_total, 2), np.int32)
    reason = None
    try:
        for p, path, kind, ld in prep.loads():
            if kind == "delay":
                emu.load_delay(path, *ld)
                if rec:
                    rec.delay(p, *ld)
            else:
                emu.load_coeff(path, *ld)
                if rec:
                    rec.coeff(p, *ld)
        for lo in range(0, n_in, BLOCK_IN):
            reason = should_stop()
            if reason:
                break
            blk = prep.stimulus.samples[:, lo : lo + BLOCK_IN]
            r = emu.process(blk, taps=taps)
            if on_block is not None:
                on_block(r)
            if rec:
                rec.input_block(lo, blk)
                rec.output_block(r)
            hi = min(r.first_sample + r.n_samples, n_total)
            if hi > r.first_sample:
                beams[:, r.first_sample : hi] = r.beams.numpy()[:, : hi - r.first_sample]
            if progress:
                progress(min(1.0, (lo + BLOCK_IN) / n_in))
        sat = emu.saturation_totals  # the counters since reset, like the hardware's
    finally:
        emu.close()
    return beams, sat, reason


@dataclass
class Run:
    scenario: LeoScenario
    config: object
    figures: dict
    tones: dict = field(default_factory=dict)  # per-frequency curves for the plot
    streams: dict = field(default_factory=dict)  # beam b -> (register-stream config, Tracking, RegisterStreams)


def run_scenario(
    rs: LeoScenario,
    out_dir: str | None = "out/run",
    record: bool = True,
    plot: bool = True,
    record_adc: bool = False,
    n_threads: int | None = None,
    device: str = "cpu",
    base_config=None,
    json_path: str | None = None,
    plotter: Callable[[dict], bytes] | None = None,
) -> Run:
    """Prepare, emulate and measure `rs`; write results.json, the plot and run.mcap into `out_dir`.

    `plotter` turns :func:`plot_data` into PNG bytes: default :func:`host.leo.plot.render_png`, in
    this process (`ifproc run` passes a :class:`host.leo.plot.PlotHelper`'s ``png``).

    The files (and `json_path`, a copy of results.json elsewhere) are one set
    (:class:`ifproc.files.OutputSet`): written under temporary names and renamed together once
    the run is measured, each carrying the run's id, seed and scenario (:func:`load_results`
    checks them).  An error or an interrupt leaves the previous set as it was; a member this run
    does not write (run.mcap without `record`, the plot without `plot`) is removed with the
    previous set.
    """
    t_start = time.perf_counter()
    if not isinstance(rs, LeoScenario):
        raise ScenarioError(f"scenario {rs.name}: kind {rs.kind!r}; the LEO run needs a 'leo' scenario")
    prep = prepare(rs, base_config, device=device, n_threads=n_threads)
    timing = prep.timing
    cfg = prep.config
    run_id = new_run_id()
    out = Path(out_dir) if out_dir else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    with OutputSet() as outputs:
        # Emulate.
        t = time.perf_counter()
        rec = None
        if record and out is not None:
            from ifproc.formats.recorder import Recorder

            rec = Recorder(
                str(out / MCAP),
                cfg,
                stages=("adc", "beam") if record_adc else ("beam",),
                seed=rs.seed,
                scenario=rs.to_dict(),
                run_id=run_id,
                output_set=outputs,
            )
        try:
            beams, sat, _ = emulate(prep, rec, device=device, n_threads=n_threads)
        except BaseException:
            if rec:
                rec.abort()
            raise
        if rec:
            rec.finish(saturation=sat)
        timing["emulate_s"] = time.perf_counter() - t
        path_samples = len(cfg.topology.paths) * prep.n_total

        # Measure.
        t = time.perf_counter()
        fig, curves = measure(prep, beams, sat)
        timing["measure_s"] = time.perf_counter() - t
        timing["total_s"] = time.perf_counter() - t_start
        fig["run_id"], fig["seed"] = run_id, rs.seed
        fig["timing_s"] = timing
        fig["path_ms_per_s"] = path_samples / timing["emulate_s"] / 1e6
        streams = prep.streams
        run = Run(
            rs,
            cfg,
            fig,
            curves,
            {0: (prep.config1, prep.tracking_on, streams[0]), 1: (prep.config1, prep.tracking_off, streams[1])},
        )
        stale = []
        if out is not None:
            fig["files"] = {"json": str(out / RESULTS)}
            if rec:
                fig["files"]["mcap"] = rec.path
                fig["recorded"] = "beams (all samples) and every register load" + (
                    ", and the ADC input" if record_adc else "; the ADC input is not recorded (--record-adc)"
                )
            else:
                stale.append(str(out / MCAP))
            if plot:
                fig["files"]["plot"] = str(out / PLOT)
                png = (plotter or render_png)(plot_data(run))
                with outputs.open(str(out / PLOT), "wb") as f:
                    f.write(png)
            else:
                stale.append(str(out / PLOT))
        text = json.dumps(fig, indent=2, default=float)
        # results.json last: renamed last, it is what a reader looks at first.
        for path in ([json_path] if json_path else []) + ([str(out / RESULTS)] if out is not None else []):
            with outputs.open(path) as f:
                f.write(text)
        outputs.commit(remove=tuple(stale))
    return run


RESULTS, PLOT, MCAP = "results.json", "rfi_response.png", "run.mcap"  # the set `run_scenario` writes
PNG_RUN_KEYS = ("ifproc:run_id", "ifproc:seed", "ifproc:scenario")  # the PNG's text chunks


def _member_run_ids(out: Path) -> dict[str, str | None]:
    """The run id each member of `out`'s set that is there records (None: none recorded)."""
    ids: dict[str, str | None] = {}
    if (out / MCAP).exists():
        from ifproc.formats.reader import GoldenFile

        ids[MCAP] = GoldenFile(str(out / MCAP)).metadata["ifproc-golden"].get("run_id") or None
    if (out / PLOT).exists():
        from PIL import Image

        with Image.open(out / PLOT) as im:
            ids[PLOT] = im.text.get(PNG_RUN_KEYS[0])
    return ids


def load_results(out_dir: str) -> dict:
    """The figures of the run in `out_dir` (its results.json), checked to belong with the other
    files there.

    Raises
    ------
    IfprocError
        results.json is missing or unreadable, or run.mcap or rfi_response.png beside it was
        written by another run (or records no run id): the message names both runs' ids.
    """
    out = Path(out_dir)
    try:
        fig = json.loads((out / RESULTS).read_text())
        run_id = fig["run_id"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise IfprocError(f"{out / RESULTS}: not the results of an `ifproc run` ({e})") from None
    for name, other in _member_run_ids(out).items():
        if other != run_id:
            raise IfprocError(
                f"{out / name} is of run {other or '(no run id)'}, {out / RESULTS} of run {run_id} "
                f"(seed {fig.get('seed')}): the directory mixes two runs; run again"
            )
    return fig


def measure(prep: Prepared, beams: np.ndarray, sat: dict, float_fig: dict | None = None) -> tuple[dict, dict]:
    """The figures of one emulated run: null depth, in-band RFI, source gain, fixed point and float model.

    Parameters
    ----------
    prep : Prepared
        What was emulated.
    beams : ndarray
        (n_beams, n_total, 2) beam output codes, as :func:`emulate` returns them.
    sat : dict
        Saturation totals per requantization point, as :func:`emulate` returns them.
    float_fig : dict, optional
        :func:`float_model`'s result for this scenario, if already computed (it depends on the
        geometry alone, not on widths or update rate: host.sweep computes it once per input).

    Returns
    -------
    figures : dict
        What ``results.json`` holds (without timing and files).  ``fixed.null_depth_floor_limited``
        says that the nulled residual lies below the noise floor of its bins: the depth quoted is
        then the floor's (``fixed.null_floor_db``), an upper bound, not a measurement.
    curves : dict
        Per-tone responses re beam max for the plot.
    """
    rs, cfg, array, leo, src, comb = prep.scenario, prep.config, prep.array, prep.leo, prep.source, prep.comb
    sc_on, sc_off = prep.tracking_on, prep.tracking_off
    n_w0, n_w, n_total = prep.n_w0, prep.n_w, prep.n_total
    fs_out = float(cfg.rates.fs_out_hz)
    window_s = n_w / fs_out
    n_ant = len(array)
    t0_s = sc_on.t0_s
    fx = measure_fixed(cfg, rs, beams, n_w0, n_w, comb, prep.src_bins, prep.src_spec, window_s, bulk_delay_s(array))
    fl = float_fig or float_model(rs, sc_on, sc_off, array, leo, src, comb, n_w0, n_w, fs_out)
    inband = np.abs(comb.freqs_hz) <= rs.null_bandwidth_hz / 2 + 1e-6
    norm = (
        len(rs.pols) * (n_ant * sc_on.weight_scale) ** 2 * np.abs(comb.amps) ** 2
    )  # beam maximum per tone, pols summed
    topo2 = cfg.topology

    def depth(p_on, p_off, floor_on=None):
        # A residual below the measurement's noise floor is not measured: claim only the floor.
        resid = np.sum(p_on[inband]) if floor_on is None else max(np.sum(p_on[inband]), np.sum(floor_on[inband]))
        return 10 * math.log10(max(resid, 1e-30) / np.sum(p_off[inband]))

    fig = {
        "scenario": rs.name,
        "array": rs.array,
        "antennas": n_ant,
        "pols": list(rs.pols),
        "paths": len(topo2.paths),
        "null_points": len(rs.null_band.frequencies_hz(1e-6)) if rs.null_points else None,
        "freq_hz": rs.freq_hz,
        "null_bandwidth_hz": rs.null_bandwidth_hz,
        "emulated_ms": n_total / fs_out * 1e3,
        "window_ms": rs.window_ms,
        "output_samples": n_total,
        "coeff_epochs": prep.n_epochs,
        "leo_elevation_deg": float(leo.elevation_deg(t0_s + (n_w0 + n_w / 2) / fs_out)[0]),
        "adc_clipped_components": prep.stimulus.clips,
        "saturation_total": {k: int(sum(v)) for k, v in sat.items()},
        "register_saturations": {b: s.saturations for b, s in prep.streams.items()},
        "fixed": {
            "null_depth_db": depth(fx["p"][0], fx["p"][1], fx["noise"][0]),
            "null_depth_floor_limited": bool(np.sum(fx["p"][0][inband]) < np.sum(fx["noise"][0][inband])),
            "null_floor_db": 10 * math.log10(np.sum(fx["noise"][0][inband]) / np.sum(fx["p"][1][inband])),
            "inband_on_re_max_db": 10 * math.log10(max(np.mean(fx["p"][0][inband] / norm[inband]), 1e-30)),
            "inband_off_re_max_db": 10 * math.log10(np.mean(fx["p"][1][inband] / norm[inband])),
            "worst_inband_on_re_max_db": 10 * math.log10(max(np.max(fx["p"][0][inband] / norm[inband]), 1e-30)),
            "noise_floor_re_max_db": 10 * math.log10(np.mean(fx["noise"][0][inband] / norm[inband])),
            "source_gain_on_db": fx["gain_db"][0],
            "source_gain_off_db": fx["gain_db"][1],
        },
        "float": {
            "null_depth_db": depth(fl["p"][0], fl["p"][1]),
            "inband_on_re_max_db": 10 * math.log10(np.mean(fl["p"][0][inband] / norm[inband])),
            "inband_off_re_max_db": 10 * math.log10(np.mean(fl["p"][1][inband] / norm[inband])),
            "worst_inband_on_re_max_db": 10 * math.log10(np.max(fl["p"][0][inband] / norm[inband])),
            "source_gain_on_db": fl["gain_db"][0],
            "source_gain_off_db": fl["gain_db"][1],
        },
    }
    for k in ("fixed", "float"):
        fig[k]["null_cost_db"] = fig[k]["source_gain_on_db"] - fig[k]["source_gain_off_db"]
    curves = {
        "tone_hz": comb.freqs_hz,
        "inband": inband,
        "fixed_on": fx["p"][0] / norm,
        "fixed_off": fx["p"][1] / norm,
        "noise_on": fx["noise"][0] / norm,
        "float_on": fl["p"][0] / norm,
        "float_off": fl["p"][1] / norm,
        "dense_hz": fl["dense_hz"],
        "dense_on": fl["dense"][0],
        "dense_off": fl["dense"][1],
    }
    return fig, curves


def measure_fixed(cfg, rs, beams, n_w0, n_w, comb, src_bins, src_spec, window_s, t0_bulk_s):
    """Per beam (0 on, 1 off): tone powers P_k and noise floors (summed over pols), source gain in dB."""
    topo = cfg.topology
    scale = 2.0**-cfg.beam.format.frac
    tone_bins = np.rint(comb.freqs_hz * window_s).astype(int)
    off = np.concatenate([np.arange(-NOISE_BINS[1] + 1, -NOISE_BINS[0] + 1), np.arange(NOISE_BINS[0], NOISE_BINS[1])])
    t_w0 = n_w0 / cfg.rates.fs_out_hz
    f_b = src_bins / window_s
    n_ant = topo.n_antennas
    p = {0: np.zeros(len(tone_bins)), 1: np.zeros(len(tone_bins))}
    noise = {0: np.zeros(len(tone_bins)), 1: np.zeros(len(tone_bins))}
    gains = {0: [], 1: []}
    for pol in range(len(topo.pols)):
        ref = src_spec[pol] * np.exp(2j * np.pi * (f_b * (t_w0 - t0_bulk_s) - rs.freq_hz * t0_bulk_s))
        for b in (0, 1):
            z = beams[topo.beam_index(pol, 0, b), n_w0 : n_w0 + n_w]
            x = np.fft.fft((z[:, 0] + 1j * z[:, 1]) * scale) / n_w
            pw = np.abs(x) ** 2
            nz = np.mean(pw[(tone_bins[:, None] + off[None, :]) % n_w], axis=1)
            p[b] += pw[tone_bins % n_w] - nz
            noise[b] += nz
            xs = x[src_bins % n_w]
            g = np.sum(xs * ref.conj()) / np.sum(np.abs(ref) ** 2)
            gains[b].append(abs(g) / n_ant)
    return {"p": p, "noise": noise, "gain_db": {b: 20 * math.log10(np.mean(gains[b])) for b in (0, 1)}}


def float_model(rs, sc_on, sc_off, array, leo, src, comb, n_w0, n_w, fs_out, n_dense: int = 321):
    """Tone powers |a_k|^2 |<H(f_k, t)>|^2 (pols summed), the dense response re beam max, source gain."""
    n_pols = len(rs.pols)
    t_rel = (n_w0 + (np.arange(FLOAT_TIMES) + 0.5) * n_w / FLOAT_TIMES) / fs_out
    t_abs = sc_on.t0_s + t_rel
    t0_bulk = bulk_delay_s(array)
    tau = set_delay_s(array, src.direction_enu(t_abs), t0_bulk)  # (T, N) exact set delays
    t_arr = t_abs[:, None] - tau
    fib = array.fibre_delay_s[None, :]
    d_leo = _leo_delay_at(leo, array.enu_m, t_arr) + fib
    d_src = _src_delay_at(src, array.enu_m, t_arr) + fib
    ants = np.arange(len(array))
    n_ant = len(array)
    span = max(rs.tone_span_hz, 2 * rs.null_bandwidth_hz) / 2
    dense = np.linspace(-span, span, n_dense)
    out_p, out_d, gain = {}, {}, {}
    for b, sc in ((0, sc_on), (1, sc_off)):
        c = coefficients(sc, t_abs, ants, [(0, 0)], tau)[:, 0, :].astype(complex)  # (T, N)

        def mean_h(f_bb, d):
            ph = f_bb[:, None, None] * tau[None] + (rs.freq_hz + f_bb[:, None, None]) * d[None]
            ph = ph - np.rint(ph)
            return np.mean(np.sum(c[None] * np.exp(-2j * np.pi * ph), axis=-1), axis=-1)  # (F,)

        h = mean_h(comb.freqs_hz, d_leo)
        out_p[b] = n_pols * np.abs(comb.amps) ** 2 * np.abs(h) ** 2
        out_d[b] = np.abs(mean_h(dense, d_leo)) ** 2 / (n_ant * sc.weight_scale) ** 2
        gain[b] = 20 * math.log10(abs(mean_h(np.zeros(1), d_src)[0]) / (n_ant * sc.weight_scale))
    return {"p": out_p, "dense_hz": dense, "dense": out_d, "gain_db": gain}


def plot_data(run: Run) -> dict:
    """What the RFI response plot shows (:func:`host.leo.plot.render_png`'s argument): plain data that
    another process can draw, with the run's id, seed and scenario as PNG text chunks
    (:data:`PNG_RUN_KEYS`)."""
    fig_d, rs = run.figures, run.scenario
    fx, fl = fig_d["fixed"], fig_d["float"]
    title = (
        f"{rs.name}: {rs.array.upper()} ({fig_d['antennas']} ant.), {rs.freq_hz / 1e6:g} MHz, "
        f"{rs.null_points or 'auto'}-point null over {rs.null_bandwidth_hz / 1e6:g} MHz, LEO at "
        f"{fig_d['leo_elevation_deg']:.1f} deg\nnull depth {fx['null_depth_db']:.1f} dB (float model "
        f"{fl['null_depth_db']:.1f} dB), source gain {fx['source_gain_on_db']:.2f} dB"
    )
    meta = (fig_d.get("run_id", ""), str(rs.seed), rs.name)
    return {
        "curves": dict(run.tones),
        "title": title,
        "xlabel": f"baseband frequency (MHz; sky frequency - {rs.freq_hz / 1e6:g} MHz)",
        "null_bandwidth_hz": float(rs.null_bandwidth_hz),
        "text": dict(zip(PNG_RUN_KEYS, meta)),
    }


def write_plot(run: Run, path) -> None:
    """The RFI response plot as PNG to `path` (a name or a binary file), drawn in this process."""
    png = render_png(plot_data(run))
    if hasattr(path, "write"):
        path.write(png)
    else:
        with open(path, "wb") as f:
            f.write(png)


def print_table(run: Run) -> None:
    f = run.figures
    fx, fl, tm = f["fixed"], f["float"], f["timing_s"]
    rs = run.scenario
    print(
        f"ifproc run: scenario {rs.name}: {rs.array.upper()} ({f['antennas']} antennas) x {len(rs.pols)} pols, "
        f"{rs.freq_hz / 1e6:g} MHz, {rs.null_points or 'auto'}-point null over {rs.null_bandwidth_hz / 1e6:g} MHz, "
        f"LEO at {f['leo_elevation_deg']:.1f} deg elevation, source at az {rs.source_az_deg:g} el {rs.source_el_deg:g}"
    )
    print(
        f"  {f['paths']} paths (beam 0 nulling on, beam 1 nulling off, per pol), {f['emulated_ms']:.2f} ms "
        f"emulated ({f['output_samples']} output samples, {f['coeff_epochs']} coefficient epochs), "
        f"measured over the last {rs.window_ms:g} ms"
    )
    print(
        f"  simulate {tm['simulate_s']:.1f} s, registers {tm['registers_s']:.1f} s, emulate {tm['emulate_s']:.1f} s "
        f"({f['path_ms_per_s']:.0f} path-MS/s), measure {tm['measure_s']:.1f} s; ADC clipped components "
        f"{f['adc_clipped_components']}, datapath saturations {sum(f['saturation_total'].values())}"
    )
    print()
    print(f"  {'':<50} {'fixed point':>12} {'float model':>12} {'difference':>11}")
    rows = [
        ("null depth in band (dB re nulling off)", "null_depth_db"),
        ("in-band RFI, nulling on (dB re beam max)", "inband_on_re_max_db"),
        ("worst in-band tone, nulling on (dB re beam max)", "worst_inband_on_re_max_db"),
        ("in-band RFI, nulling off (dB re beam max)", "inband_off_re_max_db"),
        ("source gain, nulling on (dB re N antennas)", "source_gain_on_db"),
        ("source gain, nulling off (dB re N antennas)", "source_gain_off_db"),
        ("cost of the nulls to the source (dB)", "null_cost_db"),
    ]
    for label, key in rows:
        print(f"  {label:<50} {fx[key]:>12.2f} {fl[key]:>12.2f} {fx[key] - fl[key]:>+11.2f}")
    print(f"  {'noise floor of one DFT bin (dB re beam max)':<50} {fx['noise_floor_re_max_db']:>12.2f}")
    if "files" in f:
        print()
        for _k, v in f["files"].items():
            print(f"  wrote {v}")
        if "recorded" in f:
            print(f"  MCAP holds: {f['recorded']}")


def run_inputs(rs: LeoScenario) -> simulation.SimInputs:
    """The :class:`host.leo.simulate.SimInputs` that :func:`prepare` gives the simulator for the LEO
    scenario `rs`, so that the benchmark and the tests feed both forms exactly what ``ifproc run``
    feeds it."""
    return prepare(rs, simulate=False).sim_inputs
