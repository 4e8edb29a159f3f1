"""The end-to-end job on a LEO scenario (`ifproc run`): a LEO nulled in the bit-exact beam output.

    geometry + LEO pass (host)  ->  delay and coefficient register streams (host.model.streams)
    antenna voltages (host.leo.simulate)  ->  ifproc.Emulator  ->  beams  ->  measurements, plots, MCAP

The scenario is a :class:`host.scenario.LeoScenario`.  Each polarization has two beams over the
same antennas and the same ADC samples: beam 0 tracks the source and nulls the LEO ("nulling
on"), beam 1 only tracks ("nulling off").  :func:`prepare` and :func:`emulate` are the two halves
that `ifproc golden` shares with the run; :func:`run_scenario` adds the
measurement and writes the result set.

:func:`host.leo.measure.measure` gives the figures; :mod:`host.leo.results` is the result set
(:class:`Run`, results.json, the table, the plot data).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ifproc.files import OutputSet, new_run_id

from ..blocks import Tee, run_blocks
from ..model.delays import plane_wave_delay_s, spherical_wave_delay_s
from ..model.geometry import ata42, ata350
from ..model.sky import CelestialSource, PolarLeo
from ..model.streams import Tracking, register_streams
from ..scenario import LeoScenario, ScenarioError
from . import simulate as simulation  # called as simulation.simulate: tests count the calls
from .measure import measure
from .plot import render_png
from .results import MCAP, PLOT, RESULTS, Run, plot_data
from .simulate import NODE_STEP, Stimulus, make_comb, source_spectrum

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


class _PreparedTraffic:
    """A prepared run's register loads and ADC samples as host.blocks.Traffic (every load at once)."""

    def __init__(self, prep: Prepared, sink):
        self.prep, self.sink, self.queued = prep, sink, False

    def queue(self, n_until: int) -> None:
        if not self.queued:
            self.queued = True
            for p, _path, kind, ld in self.prep.loads():
                (self.sink.load_delay if kind == "delay" else self.sink.load_coeff)(p, *ld)

    def stimulus(self, m_first: int, n: int, device: str):
        return self.prep.stimulus.samples[:, m_first : m_first + n]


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
        ADC codes (n_streams, n_in, 2; host.leo.simulate.adc_code_type) and their clipped-component
        count from an earlier simulation of the same scenario, antennas and ADC format (host.sweep's
        input cache, e.g. a memory map): used instead of simulating.  Their shape and type are
        checked, not their content.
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
        streams = {b: register_streams(cfg1, tr, 0, n_epochs, fit=rs.coeff_fit) for b, tr in ((0, on), (1, off))}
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
        code = np.dtype(simulation.adc_code_type(cfg.adc.bits)[1])
        if tuple(getattr(samples, "shape", ())) != want or getattr(samples, "dtype", None) != code:
            raise ScenarioError(
                f"scenario {rs.name}: cached ADC input of shape {getattr(samples, 'shape', None)} "
                f"{getattr(samples, 'dtype', '')}, expected {want} {code}"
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

    rec, if given, is an ifproc.formats.recorder.Recorder that gets every register load and block,
    stamped from the scenario's utc_start;
    on_block(BlockResult) sees every block (with taps only if `taps`) after it is processed.
    `should_stop` is polled between blocks: a reason ends the run there.  Returns (beams
    (n_beams, n_total, 2) int32, saturation totals, stop reason or None).
    """
    from ifproc import Emulator

    cfg = prep.config
    emu = Emulator(cfg, device=device, n_threads=n_threads)
    beams = np.zeros((cfg.topology.n_beams, prep.n_total, 2), np.int32)

    def keep(_x, r) -> None:
        hi = min(r.first_sample + r.n_samples, prep.n_total)
        if hi > r.first_sample:
            beams[:, r.first_sample : hi] = r.beams.numpy()[:, : hi - r.first_sample]
        if on_block is not None:
            on_block(r)

    try:
        if rec is not None:
            rec.set_time_origin(prep.scenario.utc_start_ns)
        traffic = _PreparedTraffic(prep, Tee(emu, rec))
        traffic.queue(prep.n_total)  # every load before the first block (the file records them first)
        reason = run_blocks(
            emu,
            traffic,
            prep.n_in,
            BLOCK_IN,
            device,
            taps=taps,
            rec=rec,
            on_block=keep,
            should_stop=should_stop,
            progress=progress,
        )
        sat = emu.saturation_totals  # the counters since reset, like the hardware's
    finally:
        emu.close()
    return beams, sat, reason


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


def run_inputs(rs: LeoScenario) -> simulation.SimInputs:
    """The :class:`host.leo.simulate.SimInputs` that :func:`prepare` gives the simulator for the LEO
    scenario `rs`, so that the benchmark and the tests feed both forms exactly what ``ifproc run``
    feeds it."""
    return prepare(rs, simulate=False).sim_inputs
