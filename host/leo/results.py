"""The result set of `ifproc run` (host.leo.run): the figures, results.json beside run.mcap and the plot, the table."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ifproc.errors import IfprocError
from ifproc.files import open_atomic

from ..scenario import LeoScenario
from .measure import FLOOR_SIGMAS
from .plot import render_png


@dataclass
class Run:
    scenario: LeoScenario
    config: object
    figures: dict
    tones: dict = field(default_factory=dict)  # per-frequency curves for the plot
    streams: dict = field(default_factory=dict)  # beam b -> (register-stream config, Tracking, RegisterStreams)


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


def plot_data(run: Run) -> dict:
    """What the RFI response plot shows (:func:`host.leo.plot.render_png`'s argument): plain data that
    another process can draw, with the run's id, seed and scenario as PNG text chunks
    (:data:`PNG_RUN_KEYS`)."""
    fig_d, rs = run.figures, run.scenario
    fx, fl = fig_d["fixed"], fig_d["float"]
    title = (
        f"{rs.name}: {rs.array.upper()} ({fig_d['antennas']} ant.), {rs.freq_hz / 1e6:g} MHz, "
        f"{rs.null_points or 'auto'}-point null over {rs.null_bandwidth_hz / 1e6:g} MHz, LEO at "
        f"{fig_d['leo_elevation_deg']:.1f} deg\nnull depth {_bound(fx)}{fx['null_depth_db']:.1f} dB re nulling off "
        f"(float model {fl['null_depth_db']:.1f} dB{', fixed point at the resolution floor' if _bound(fx) else ''}), "
        f"source gain {fx['source_gain_on_db']:.2f} dB re N antennas"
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
    """The RFI response plot as PNG to `path` (a name, written atomically, or a binary file), drawn in
    this process."""
    png = render_png(plot_data(run))
    if hasattr(path, "write"):
        path.write(png)
    else:
        with open_atomic(str(path), "wb") as f:
            f.write(png)


def _bound(fixed: dict) -> str:
    """``"<= "`` where the fixed-point null lies below the resolution floor (its figures are bounds)."""
    return "<= " if fixed["null_depth_floor_limited"] else ""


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
    # Below the resolution floor a nulling-on figure is not measured: it is printed as the floor's
    # upper bound (in its own reference), and not compared with the float model.
    floors = {"null_depth_db": fx["null_floor_db"], "inband_on_re_max_db": fx["null_re_max_floor_db"],
              "worst_inband_on_re_max_db": fx["null_re_max_floor_db"]}  # fmt: skip
    for label, key in rows:
        if key in floors and _bound(fx):
            bound = f"<= {max(fx[key], floors[key]):.2f}"
            print(f"  {label:<50} {bound:>12} {fl[key]:>12.2f} {'-':>11}")
        else:
            print(f"  {label:<50} {fx[key]:>12.2f} {fl[key]:>12.2f} {fx[key] - fl[key]:>+11.2f}")
    print(f"  {'noise floor of one DFT bin (dB re beam max)':<50} {fx['noise_floor_re_max_db']:>12.2f}")
    print(f"  {'resolution floor of the null (dB re beam max)':<50} {fx['null_re_max_floor_db']:>12.2f}")
    tb = f["tone_measure"]
    khz = [f"+-{h * tb['update_hz'] / 1e3:g}" for h in range(1, 1 + tb["update_harmonics"])]
    sidebands = f"its update sidebands at {', '.join(khz)} kHz" if khz else "no update sideband (none fits)"
    print(
        f"  each tone's power over {tb['bins_per_tone']} DFT bins: the tone and {sidebands},\n"
        f"  each +-{tb['fringe_bins']} bins for a fringe of {tb['fringe_hz']:.0f} Hz; the floor: "
        f"{FLOOR_SIGMAS:g} standard deviations of the noise-subtracted sum"
    )
    if fx["null_depth_floor_limited"]:
        print("  the nulled residual lies below the resolution floor: the nulling-on figures marked <= are that floor,")
        print("  upper bounds, not measurements (a longer window_ms lowers the floor)")
    if not tb["fringe_fits"]:
        print("  the fringe spread is wider than the guard bins: the tone powers are low (shorten window_ms)")
    if "files" in f:
        print()
        for _k, v in f["files"].items():
            print(f"  wrote {v}")
        if "recorded" in f:
            print(f"  MCAP holds: {f['recorded']}")
