"""`ifproc paper --out DIR`: the paper's tables and figures from this package's simulations.

    from host.paper.report import main; numbers = main("out/paper", quick=True)
    python -m host.paper.report --out DIR [--quick] [--sidereal]

Writes equations.csv, nu_max_scaling.csv, update_rate.csv, paper_vs_project.csv, summary.json and
fig2.png, fig3.png, fig4.png, update_rate.png (matplotlib, Agg backend).  The source sits at
zenith, fixed, as in the paper; `sidereal` lets it start at zenith and turn with the sky (0.16 deg
off zenith by the time the LEO reaches 50 deg).  `quick` shortens the series and the draws (the
CI smoke run): its numbers are for checking that everything runs, not for quoting.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ifproc.files import OutputSet, new_run_id

from ..model.geometry import ata42, ata350
from ..model.sky import CelestialSource, PolarLeo
from ..model.weights import NullBand, null_weights
from . import analysis as A

ANTENNA = 100  # the "randomly chosen" antenna of Figs. 3 and 4 (fixed for reproducibility)
PAPER_DEPTH_DB = 50.0  # the paper iterates each point null to 50 dB below the beam maximum
UPDATE_RATES_HZ = (250.0, 500.0, 1e3, 2e3, 4e3, 8e3)
DESIGN_RATE_HZ = 1e3
ZOOM_S = 0.02  # half-width of Fig. 3's zoom on the iterated series' largest step
REQUIRED_NULL_DB = -50.0
TERMS = {1: "one term (hold)", 2: "two terms (a0 + a1 t)"}
# Fig. 2's two null-point choices: the paper's (9 points, iterated) and this project's default.
FIG2_CHOICES = {
    "9 points, iterated to -50 dB (paper)": dict(n_points=9, method="iterated", depth_db=PAPER_DEPTH_DB),
    "delay-spread points, regularized (project)": {},
}
FIG2_ERRORS = {"phase 1 deg": (1, 0), "phase 5 deg": (5, 0), "amp 1%": (0, 0.01), "amp 10%": (0, 0.1)}


@dataclass
class _Outputs:
    """The paper's files: one set (ifproc.files.OutputSet), staged in `dir` and renamed together
    when every one is written; the PNGs and summary.json carry `run_id`."""

    dir: Path
    files: OutputSet
    run_id: str

    def csv(self, name: str, rows: list[dict]) -> None:
        with self.files.open(str(self.dir / name), "w") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    def figure(self, fig, name: str) -> None:
        with self.files.open(str(self.dir / name), "wb") as f:
            fig.savefig(f, format="png", dpi=110, metadata={"ifproc:run_id": self.run_id})

    def json(self, name: str, data: dict) -> None:
        with self.files.open(str(self.dir / name)) as f:
            json.dump(data, f, indent=2)


def _where(source: CelestialSource) -> str:
    return "source tracked from zenith (sidereal)" if source.sidereal else "source at zenith"


def _pass_times(leo: PolarLeo, duration_s: float, rate_hz: float) -> tuple[float, np.ndarray]:
    t50 = leo.time_at_elevation_s(50.0)
    return t50, t50 + (np.arange(int(duration_s * rate_hz)) / rate_hz - duration_s / 2)


def fig2(array, leo, source, out: _Outputs, trials: int) -> dict:
    """Fig. 2: the response toward the LEO with phase and amplitude errors, statistics over draws,
    for both null-point choices."""
    f0, bw = 1420e6, 3e6
    _, dg = A.pass_geometry(array, [leo.time_at_elevation_s(50.0)], leo, source)
    f = np.linspace(f0 - 5e6, f0 + 5e6, 1001)
    inband = np.abs(f - f0) <= bw / 2
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True, sharey=True)
    result = {"trials": trials, "null_bandwidth_hz": bw, "choices": {}}
    for row, (choice, kw) in zip(axes, FIG2_CHOICES.items()):
        nl = null_weights(np.ones((1, len(array))), dg, NullBand(f0, bw, **kw))
        w = nl.weights[0, 0]
        ideal = A.perturbed_responses(w, dg[0], f)[0]
        ideal_db = 20 * np.log10(np.abs(ideal))
        cases = {}
        for ax, kind in zip(row, ("phase", "amp")):
            ax.plot((f - f0) / 1e6, ideal_db, "k", lw=1, label=f"no errors: {ideal_db[inband].max():.1f} worst")
            for name, (p, a) in FIG2_ERRORS.items():
                if not name.startswith(kind):
                    continue
                resp = A.perturbed_responses(w, dg[0], f, p, a, trials=trials)
                stats = A.draw_statistics(resp, ideal, inband)
                stats["sigma2_over_n_db"] = 10 * math.log10(A.error_variance(p, a) / len(array))
                cases[name] = stats
                power = np.abs(resp) ** 2
                label = f"{name}: {stats['worst_of_mean_db']:.1f} worst, {stats['mean_db']:.1f} mean"
                if stats["limited_by"] == "ideal null":  # the errors add less than the null leaves
                    label += " (at the ideal null)"
                (line,) = ax.plot((f - f0) / 1e6, 10 * np.log10(power.mean(axis=0)), lw=1.2, label=label)
                lo, hi = 10 * np.log10(np.percentile(power, (10, 90), axis=0))
                ax.fill_between((f - f0) / 1e6, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
            ax.axvspan(-bw / 2e6, bw / 2e6, color="0.92", zorder=0)
            points = "" if choice.startswith(f"{len(nl.freqs_hz)} points") else f" ({len(nl.freqs_hz)} points)"
            ax.set_title(f"{choice}{points}: {kind} errors", fontsize=9)
            ax.legend(fontsize=8, loc="lower left")
        row[0].set_ylabel("toward the LEO (dB re beam max)")
        result["choices"][choice] = {
            "null_points": len(nl.freqs_hz),
            "source_gain_db": float(nl.source_gain_db[0, 0]),
            "ideal_worst_in_band_db": float(ideal_db[inband].max()),
            "ideal_mean_in_band_db": float(10 * np.log10(np.mean(np.abs(ideal[inband]) ** 2))),
            "errors": cases,
        }
    for ax in axes[1]:
        ax.set_xlabel("frequency - 1420 MHz (MHz)")
    axes[0, 0].set_ylim(-110, -20)
    fig.suptitle(
        f"Fig. 2: ATA-{len(array)}, {_where(source)}, LEO at 50 deg, {bw / 1e6:g} MHz null; lines: mean power "
        f"over {trials} draws, bands: 10-90 % of draws",
        fontsize=10,
    )
    fig.tight_layout()
    out.figure(fig, "fig2.png")
    plt.close(fig)
    return result


def fig3(array, leo, source, out: _Outputs, duration_s: float, rate_hz: float) -> dict:
    """Fig. 3: one coefficient over the pass at 1420 MHz, 10 MHz null: regularized and iterated."""
    t50, t = _pass_times(leo, duration_s, rate_hz)
    series = {
        "regularized (project)": A.coefficient_series(array, 1420e6, 10e6, t, leo, source),
        "iterated to -50 dB (paper)": A.coefficient_series(
            array, 1420e6, 10e6, t, leo, source, method="iterated", depth_db=PAPER_DEPTH_DB
        ),
    }
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 9.5))
    for ax in axes[1:3]:
        ax.sharex(axes[0])
    result = {"duration_s": duration_s, "rate_hz": rate_hz}
    for name, (c, nl) in series.items():
        cj = c[:, ANTENNA]
        step = np.abs(np.diff(cj))
        # Roughness: |c(t + dt) - 2 c(t) + c(t - dt)|, small for smooth motion, large at a step.
        rough = np.abs(c[2:] - 2 * c[1:-1] + c[:-2])
        worst = rough.max(axis=1)  # the roughest antenna at each time
        axes[0].plot(t - t50, np.abs(cj), lw=0.8, label=name)
        axes[1].plot(t - t50, np.degrees(np.unwrap(np.angle(cj))), lw=0.8)
        axes[2].semilogy(t[1:-1] - t50, worst, lw=0.5, zorder=3 if nl.sweeps is None else 2)
        r = {
            "null_points": len(nl.freqs_hz),
            "max_step_per_sample": float(step.max()),
            "median_step_per_sample": float(np.median(step)),
            "roughness_p50_p99_max": [float(x) for x in np.percentile(rough, (50, 99, 100))],
            "amplitude_range": [float(np.abs(cj).min()), float(np.abs(cj).max())],
            "source_gain_db_range": [float(nl.source_gain_db.min()), float(nl.source_gain_db.max())],
        }
        if nl.sweeps is not None:
            changed = np.diff(nl.sweeps[:, 0]) != 0  # between t_k and t_k+1
            near = changed[1:] | changed[:-1]  # a change inside the second difference's span
            r["sweeps_range"] = [int(nl.sweeps.min()), int(nl.sweeps.max())]
            r["sweeps_change_fraction"] = float(changed.mean())
            r["worst_roughness_median_where_sweeps_change"] = float(np.median(worst[near])) if near.any() else None
            r["worst_roughness_median_elsewhere"] = float(np.median(worst[~near])) if (~near).any() else None
            k, j = np.unravel_index(np.argmax(rough), rough.shape)
            zoom = (j, k + 1)  # the iterated series' largest step: antenna, time index
        result[name] = r
    # The largest step of the iterated series, both methods on that antenna, +-ZOOM_S around it.
    j, k = zoom
    near_k = np.abs(t - t[k]) <= ZOOM_S
    for name, (c, _) in series.items():
        axes[3].plot((t[near_k] - t[k]) * 1e3, np.abs(c[near_k, j]), ".-", ms=2, lw=0.6, label=name)
    result["zoom"] = {"antenna": array.names[j], "time_from_50deg_s": float(t[k] - t50)}
    axes[0].set_ylabel("amplitude |c_j|")
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel("phase (deg, unwrapped)")
    axes[2].set_ylabel("roughest antenna:\n|c(t+dt) - 2c(t) + c(t-dt)|")
    axes[2].set_xlabel(f"time from 50 deg elevation (s), dt = {1e3 / rate_hz:g} ms")
    axes[3].set_ylabel(f"|c| of antenna {array.names[j]}")
    axes[3].set_xlabel(f"time from the iterated series' largest step, {t[k] - t50:+.3f} s (ms)")
    fig.suptitle(
        f"Fig. 3: antenna {array.names[ANTENNA]}, {_where(source)}, 10 MHz null on a 350 km LEO at 1420 MHz "
        f"({result['regularized (project)']['null_points']} points)",
        fontsize=10,
    )
    fig.tight_layout()
    out.figure(fig, "fig3.png")
    plt.close(fig)
    return result


def fig4(array, leo, source, out: _Outputs, duration_s: float, rate_hz: float) -> dict:
    """Fig. 4: spectra of alpha, phi, Re c, Im c at 11.2 GHz; nu_max as the edge and as 99.9 %."""
    f_sky = 11.2e9
    _, t = _pass_times(leo, duration_s, rate_hz)
    c, _ = A.coefficient_series(array, f_sky, 10e6, t, leo, source)
    cj = c[:, ANTENNA]
    parts = {"alpha": np.abs(cj), "phi": np.unwrap(np.angle(cj)), "Re c": cj.real, "Im c": cj.imag}
    f_all, p_all = A.power_spectrum(c, rate_hz)
    edge, enclosing = A.edge_frequency_hz(f_all, p_all), A.enclosing_frequency_hz(f_all, p_all, 0.999)
    predicted = A.track_fringe_hz(array, f_sky, leo, 50.0)
    d_r, d_t = array.radius_m, A.track_half_extent_m(array)
    eq9 = {
        "d = radius, flat Earth": A.eq9_nu_hz(d_r, f_sky, leo, 50.0),
        "d = half extent along the track, flat Earth": A.eq9_nu_hz(d_t, f_sky, leo, 50.0),
        "d = half extent along the track, exact rate": A.eq9_nu_hz(d_t, f_sky, leo, 50.0, exact=True),
    }
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    nu_antenna = {}
    for ax, (k, x) in zip(axes.ravel(), parts.items()):
        f, p = A.power_spectrum(x, rate_hz)
        keep = f >= 0
        ax.semilogy(f[keep], p[keep, 0] / p[keep, 0].max() + 1e-16, lw=0.8)
        nu_antenna[k] = {
            "edge_hz": float(A.edge_frequency_hz(f, p)[0]),
            "enclosing_99_9_hz": float(A.enclosing_frequency_hz(f, p, 0.999)[0]),
        }
        ax.axvline(edge[ANTENNA], color="r", lw=0.8)
        ax.axvline(edge.max(), color="r", lw=0.8, ls="--")
        ax.axhline(10 ** (-A.EDGE_LEVEL_DB / 10), color="0.6", lw=0.6, ls=":")
        ax.set_title(
            f"{k}: edge {nu_antenna[k]['edge_hz']:.0f} Hz, 99.9 % below {nu_antenna[k]['enclosing_99_9_hz']:.0f} Hz",
            fontsize=9,
        )
        ax.set_ylim(1e-12, 2)
    for ax in axes[1]:
        ax.set_xlabel("frequency (Hz)")
    fig.suptitle(
        f"Fig. 4: power spectra of c_j, antenna {array.names[ANTENNA]}, {_where(source)}, 11.2 GHz, 10 MHz null, "
        "LEO near 50 deg\n"
        f"red: edge of c_j (-{A.EDGE_LEVEL_DB:g} dB, dotted) {edge[ANTENNA]:.0f} Hz, dashed: worst antenna "
        f"{edge.max():.0f} Hz; Eq. 9 (d along the track, exact rate) "
        f"{eq9['d = half extent along the track, exact rate']:.0f} Hz",
        fontsize=9,
    )
    fig.tight_layout()
    out.figure(fig, "fig4.png")
    plt.close(fig)
    ratio = edge / predicted
    return {
        "duration_s": duration_s,
        "rate_hz": rate_hz,
        "edge_level_db": A.EDGE_LEVEL_DB,
        "nu_edge_median_hz": float(np.median(edge)),
        "nu_edge_worst_hz": float(edge.max()),
        "nu_edge_over_track_fringe_p10_p50_p90": [float(x) for x in np.percentile(ratio, (10, 50, 90))],
        "nu_99_9_median_hz": float(np.median(enclosing)),
        "nu_99_9_p90_hz": float(np.percentile(enclosing, 90)),
        "nu_99_9_worst_hz": float(enclosing.max()),
        "antenna": nu_antenna,
        "d_radius_m": d_r,
        "d_track_m": d_t,
        "eq9_at_50deg_hz": eq9,
        "eq9_zenith_hz": A.eq9_nu_hz(d_r, f_sky, leo, 90.0),
        "paper_hz": 600.0,
    }


def nu_scaling(array, leo, source, duration_s: float, rate_hz: float, freqs_hz, scales) -> list[dict]:
    _, t = _pass_times(leo, duration_s, rate_hz)
    rows = []
    for s in scales:
        arr = array.scaled(s)
        for f in freqs_hz:
            c, _ = A.coefficient_series(arr, f, 10e6, t, leo, source)
            fr, p = A.power_spectrum(c, rate_hz)
            edge = A.edge_frequency_hz(fr, p)
            rows.append(
                {
                    "scale": s,
                    "radius_m": arr.radius_m,
                    "d_track_m": A.track_half_extent_m(arr),
                    "freq_hz": f,
                    "d_times_f": A.track_half_extent_m(arr) * f,
                    "nu_edge_median_hz": float(np.median(edge)),
                    "nu_edge_worst_hz": float(edge.max()),
                    "nu_99_9_median_hz": float(np.median(A.enclosing_frequency_hz(fr, p, 0.999))),
                    "eq9_50deg_exact_hz": A.eq9_nu_hz(A.track_half_extent_m(arr), f, leo, 50.0, exact=True),
                }
            )
    base = rows[0]["nu_99_9_median_hz"] / rows[0]["d_times_f"]
    for r in rows:
        r["nu_edge_worst_over_eq9"] = r["nu_edge_worst_hz"] / r["eq9_50deg_exact_hz"]
        r["nu_99_9_median_over_df_re_first"] = r["nu_99_9_median_hz"] / r["d_times_f"] / base
    return rows


def update_rate(leo, source, cfg, out: _Outputs, duration_s: float, n_freqs: int) -> dict:
    """The null depth against the update rate: one term and two, ATA-42 at 1420 MHz (3 MHz null)
    and ATA-350 at 11.2 GHz (10 MHz null), float and register codes."""
    t50 = leo.time_at_elevation_s(50.0)
    setups = ((ata42(), 1420e6, 3e6), (ata350(), 11.2e9, 10e6))
    rows = []
    for arr, f, bw in setups:
        rows += A.update_rate_study(arr, f, bw, t50, duration_s, UPDATE_RATES_HZ, cfg, leo, source, n_freqs=n_freqs)
    out.csv("update_rate.csv", rows)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    summary = {"duration_s": duration_s, "n_freqs": n_freqs, "rows": rows, "cases": {}}
    for ax, (arr, f, bw) in zip(axes, setups):
        mine = [r for r in rows if r["array"] == f"ATA-{len(arr)}"]
        for terms, colour in ((2, "C0"), (1, "C1")):
            label = TERMS[terms]
            sel = lambda regs, terms=terms: [r for r in mine if r["terms"] == terms and r["registers"] == regs]  # noqa: E731
            fl, qu = sel("float"), sel("quantized")
            u = [r["update_hz"] for r in fl]
            ax.semilogx(u, [r["null_worst_db"] for r in fl], "-", color=colour, label=f"{label}: worst")
            ax.semilogx(u, [r["null_mean_db"] for r in fl], "--", color=colour, label=f"{label}: mean")
            ax.semilogx(u, [r["null_worst_db"] for r in qu], "x", color=colour, ms=6)
            ax.semilogx(u, [r["null_mean_db"] for r in qu], "x", color=colour, ms=6)
            floor_pts = [r for r in fl if r["floor_limited"]]
            ax.semilogx(
                [r["update_hz"] for r in floor_pts],
                [r["null_worst_db"] for r in floor_pts],
                "o",
                mfc="none",
                color="0.4",
                ms=9,
            )
            summary["cases"][f"ATA-{len(arr)}, {TERMS[terms]}"] = {
                "quantized_minus_float_db_max": max(
                    abs(q[k] - x[k]) for q, x in zip(qu, fl) for k in ("null_worst_db", "null_mean_db")
                ),
                "lowest_rate_meeting_required_hz": next(
                    (r["update_hz"] for r in fl if r["null_worst_db"] <= REQUIRED_NULL_DB), None
                ),
                "at_design_rate": next(r for r in fl if r["update_hz"] == DESIGN_RATE_HZ),
            }
        ax.axhline(mine[0]["floor_worst_db"], color="0.5", lw=0.8, ls=":", label="ideal coefficients: worst, mean")
        ax.axhline(mine[0]["floor_mean_db"], color="0.5", lw=0.8, ls=":")
        ax.axhline(REQUIRED_NULL_DB, color="r", lw=0.8, label=f"{REQUIRED_NULL_DB:g} dB")
        ax.axvline(DESIGN_RATE_HZ, color="k", lw=0.8, ls="-.", label="1 kHz design point")
        ax.set_xticks(UPDATE_RATES_HZ, [f"{u:g}" for u in UPDATE_RATES_HZ])
        ax.minorticks_off()
        if all(r["floor_limited"] for r in mine):
            ax.text(
                0.5,
                0.04,
                "every rate and model at the ideal coefficients' floor:\nthe update rate is not exercised here",
                transform=ax.transAxes,
                ha="center",
                fontsize=8,
            )
        ax.set_xlabel("coefficient update rate (Hz)")
        ax.set_title(
            f"ATA-{len(arr)}, {f / 1e9:g} GHz, {bw / 1e6:g} MHz null ({mine[0]['null_points']} points)", fontsize=9
        )
    axes[0].set_ylabel("toward the LEO over time and band (dB re source)")
    axes[0].legend(fontsize=7, loc="upper right")
    quantization_db = max(c["quantized_minus_float_db_max"] for c in summary["cases"].values())
    fig.suptitle(
        f"Null depth vs coefficient update rate, LEO near 50 deg, {duration_s:g} s; rings: at the ideal "
        f"coefficients' floor\nlines: float, x: register codes (within {quantization_db:.2f} dB of float: the "
        "default widths are not exercised)",
        fontsize=9,
    )
    fig.tight_layout()
    out.figure(fig, "update_rate.png")
    plt.close(fig)
    return summary


def comparison(numbers: dict, leo: PolarLeo) -> list[dict]:
    """paper | project | note for every number of the paper this package recomputes."""
    eq = {r["quantity"]: r["value"] for r in numbers["equations"]}
    f2, f4 = numbers["fig2"]["choices"], numbers["fig4"]
    nine, spread = (f2[k] for k in FIG2_CHOICES)
    dr, ur = numbers["data_rates"], numbers["update_rate"]["cases"]
    tau_max_samples, tau_dot = eq["tau_max ~ 4 d / c"], eq["tau_dot_max = d v / (c h)"]
    delay_bits = math.ceil(math.log2(tau_max_samples / 0.1))
    t3 = eq["t_max, 3 terms"]
    scaling = numbers["nu_max_scaling"]
    over_eq9 = [r["nu_edge_worst_over_eq9"] for r in scaling]
    df_span = max(r["d_times_f"] for r in scaling) / min(r["d_times_f"] for r in scaling)
    e9 = f4["eq9_at_50deg_hz"]
    a350 = ur[f"ATA-350, {TERMS[2]}"]["at_design_rate"]
    hold = ur[f"ATA-350, {TERMS[1]}"]["at_design_rate"]
    ska_hz = A.eq9_nu_hz(150e3, 20e9, leo, 90.0)
    sig = {k: v["sigma2_over_n_db"] for k, v in spread["errors"].items()}
    f3 = numbers["fig3"]
    rough_it, rough_reg = (
        f3[k]["roughness_p50_p99_max"][2] for k in ("iterated to -50 dB (paper)", "regularized (project)")
    )
    ideal_spread = f"{spread['ideal_worst_in_band_db']:.1f}"

    def err(choice, name):
        s = choice["errors"][name]
        return f"{name.split(' ', 1)[1]}: {s['worst_of_mean_db']:.1f} worst, {s['mean_db']:.1f} mean"

    rows = [
        (
            "Eq. 1",
            "LEO speed",
            "~8 km/s",
            f"{eq['LEO speed v = sqrt(GM / r)'] / 1e3:.2f} km/s",
            "sqrt(GM / (R + h)), h = 350 km",
        ),
        (
            "Eq. 1",
            "max angular rate",
            "1.3 deg/s",
            f"{eq['max angular rate, this orbit (exact)']:.3f} deg/s",
            "overhead; flat Earth gives the same there",
        ),
        (
            "Eq. 2",
            "tau_max = d / c",
            "1.6e-6 s",
            f"{eq['tau_max = d / c']:.3g} s",
            f"d = array radius {numbers['array']['radius_m']:.1f} m",
        ),
        (
            "Eq. 3",
            "tau_max ~ 4 d / c",
            "1000 samples",
            f"{tau_max_samples:.0f} samples",
            f"largest set delay with these fibres: {eq['largest set delay, this array and fibres']:.0f}",
        ),
        ("Eq. 3", "tau_dot_max", "6 samples/s", f"{tau_dot:.2f} samples/s", "d v / (c h) at 155 MS/s"),
        (
            "Eq. 3",
            "direct delay updates at 0.1 sample",
            "60 Hz, 14 bits, 840 bit/s",
            f"{tau_dot / 0.1:.0f} Hz, {delay_bits} bits, {tau_dot / 0.1 * delay_bits:.0f} bit/s",
            "tau_dot / 0.1 sample; bits for tau_max in 0.1 sample steps",
        ),
        ("Eq. 6", "phi_max", "1e5 rad", f"{eq['phi_max = 2 pi f d / c']:.3g} rad", "11.2 GHz"),
        ("Eq. 6", "phi_dot_max", "3e3 rad/s", f"{eq['phi_dot_max']:.3g} rad/s", ""),
        ("Eq. 6", "phi_ddot_max", "100 rad/s^2", f"{eq['phi_ddot_max']:.3g} rad/s^2", ""),
        ("Eq. 6", "phi_dddot_max", "10 rad/s^3", f"{eq['phi_dddot_max']:.3g} rad/s^3", ""),
        (
            "Fig. 2",
            "ideal null, worst in 3 MHz",
            "below -50 dB",
            f"{nine['ideal_worst_in_band_db']:.1f} dB (9 points) / {ideal_spread} dB ({spread['null_points']} points)",
            "9 points iterated to -50 dB as the paper / delay-spread points, regularized",
        ),
        (
            "Fig. 2",
            "1 deg / 5 deg phase errors",
            "figure only",
            f"{err(spread, 'phase 1 deg')}; {err(spread, 'phase 5 deg')} dB",
            f"{spread['null_points']} points: worst in band of the mean over {numbers['fig2']['trials']} draws, "
            "mean over draws and band; "
            f"sigma^2/N: {sig['phase 1 deg']:.1f} / {sig['phase 5 deg']:.1f} dB",
        ),
        (
            "Fig. 2",
            "1 % / 10 % amplitude errors",
            "figure only",
            f"{err(spread, 'amp 1%')}; {err(spread, 'amp 10%')} dB",
            f"same; sigma^2/N: {sig['amp 1%']:.1f} / {sig['amp 10%']:.1f} dB; "
            f"1 %: limited by {spread['errors']['amp 1%']['limited_by']}",
        ),
        (
            "Fig. 3",
            "near-discontinuities in c_j",
            "frequent",
            f"roughness {rough_it:.2f} (iterated) vs {rough_reg:.4f} (regularized)",
            f"largest |c(t+dt) - 2c(t) + c(t-dt)| over antennas and {f3['duration_s']:g} s, dt = "
            f"{1e3 / f3['rate_hz']:g} ms; the iterated nulls step where their sweep count changes",
        ),
        (
            "text",
            "direct phi(t) at 1 deg, 8 bits",
            "1.6 Mbit/s per path",
            f"{dr['direct_phi_bit_s_per_path'] / 1e6:.2f} Mbit/s",
            "phi_dot_max / 1 deg updates",
        ),
        (
            "text",
            "the same, 350 antennas x 16 beams",
            "9 Gbit/s",
            f"{dr['direct_phi_aggregate_bit_s'] / 1e9:.1f} Gbit/s",
            "",
        ),
        (
            "text",
            "the same, quoted again after Eq. 8",
            "3.2 Mbit/s",
            f"{dr['direct_phi_bit_s_per_path'] / 1e6:.2f} Mbit/s",
            "erratum: the paper's own figure above is 1.6 Mbit/s",
        ),
        (
            "Eq. 8",
            "t_max, 1 / 2 / 3 terms",
            "7e-6 / 2e-2 / 0.2 s",
            f"{eq['t_max, 1 term (1 deg)']:.2g} / {eq['t_max, 2 terms']:.2g} / {t3:.2g} s",
            "tracking one source (no nulls)",
        ),
        (
            "Eq. 8",
            "3-term data rate",
            "< 1 kbit/s",
            f"{3 * 8 / t3:.0f} bit/s",
            "3 terms of 8 bits (the paper's width) every t_max",
        ),
        (
            "Fig. 4",
            "nu_max (the spectrum's edge)",
            "~600 Hz",
            f"{f4['nu_edge_worst_hz']:.0f} Hz worst antenna, {f4['nu_edge_median_hz']:.0f} Hz median",
            f"edge: -{f4['edge_level_db']:g} dB re peak; 99.9 % of power: {f4['nu_99_9_worst_hz']:.0f} / "
            f"{f4['nu_99_9_median_hz']:.0f} Hz",
        ),
        (
            "Eq. 9",
            "nu at 50 deg",
            "~600 Hz",
            " / ".join(f"{v:.0f}" for v in e9.values()) + " Hz",
            "erratum: Eq. 9 itself gives ~400 Hz at 50 deg (900 sin^3 50); here d = radius flat / d along "
            "the track flat / exact rate",
        ),
        (
            "Eq. 9",
            "nu_max at zenith",
            "900 Hz",
            f"{f4['eq9_zenith_hz']:.0f} Hz",
            "d = radius, v = 7.70 km/s (the paper rounds v to 8 km/s)",
        ),
        (
            "text",
            "nu_max proportional to d f",
            "proportional",
            f"edge / Eq. 9 = {min(over_eq9):.2f}-{max(over_eq9):.2f} over d f x{df_span:.0f}",
            "worst antenna's edge; the larger ratios at small d f, where the window's main lobe (2 / 0.5 s = "
            "4 Hz) is a larger part of the edge",
        ),
        (
            "Eq. 10",
            "2 terms at 1 kHz",
            "enough",
            f"{a350['null_worst_db']:.1f} dB worst, {a350['null_mean_db']:.1f} dB mean",
            f"ATA-350, 11.2 GHz; one term (hold): {hold['null_worst_db']:.1f} / {hold['null_mean_db']:.1f} dB",
        ),
        (
            "text",
            "correlator dump for post-correlation excision",
            "~1 ms",
            f"{1e3 / f4['nu_edge_worst_hz']:.1f} ms",
            "1 / nu_max (edge, worst antenna, 50 deg); 1 / Eq. 9 at zenith: " + f"{1e3 / f4['eq9_zenith_hz']:.1f} ms",
        ),
        (
            "text",
            "SKA: 300 km baseline, 20 GHz",
            "0.6 MHz",
            f"{ska_hz / 1e6:.2f} MHz",
            f"erratum: Eq. 9 at zenith with 2 d = 300 km; 0.6 MHz needs 2 d = {300 * 0.6e6 / ska_hz:.0f} km",
        ),
    ]
    return [{"section": s, "quantity": q, "paper": p, "project": v, "note": n} for s, q, p, v, n in rows]


def main(out_dir: str, quick: bool = False, sidereal: bool = False) -> dict:
    """Write every table and figure to `out_dir` and return the numbers (also in summary.json).

    The files are one set, renamed into `out_dir` together when all are written: an error or an
    interrupt leaves the previous set as it was.

    Parameters
    ----------
    out_dir : str
    quick : bool
        Short series, few draws: a smoke run in seconds.
    sidereal : bool
        The source starts at zenith and turns with the sky, instead of staying at zenith.

    Returns
    -------
    dict
    """
    import matplotlib

    matplotlib.use("Agg")
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    with OutputSet() as files:
        numbers = _write_all(_Outputs(Path(out_dir), files, new_run_id()), quick, sidereal)
        files.commit()
    return numbers


def _write_all(out: _Outputs, quick: bool, sidereal: bool) -> dict:
    from ifproc import Config

    array, leo, cfg = ata350(), PolarLeo(), Config()
    source = CelestialSource(sidereal=True) if sidereal else A.ZENITH
    numbers: dict = {
        "array": {"antennas": len(array), "radius_m": array.radius_m, "min_spacing_m": array.min_spacing_m},
        "source": "zenith at t = 0, sidereal" if sidereal else "zenith, fixed",
        "quick": quick,
    }
    eqs = A.equations_table(array, leo)
    out.csv("equations.csv", eqs)
    numbers["equations"] = eqs
    numbers["fig2"] = fig2(array, leo, source, out, trials=10 if quick else 200)
    numbers["fig3"] = fig3(
        array, leo, source, out, duration_s=1.0 if quick else 10.0, rate_hz=500.0 if quick else 2000.0
    )
    # Quick samples at 2 kHz: still above twice the highest edge (389 Hz), at half the cost.
    spectrum_rate_hz = 2000.0 if quick else 4000.0
    numbers["fig4"] = fig4(array, leo, source, out, duration_s=0.5 if quick else 1.0, rate_hz=spectrum_rate_hz)
    scaling = nu_scaling(
        array, leo, source, 0.5, spectrum_rate_hz, (5.6e9, 11.2e9) if quick else (2.8e9, 5.6e9, 11.2e9), (0.5, 1.0)
    )
    out.csv("nu_max_scaling.csv", scaling)
    numbers["nu_max_scaling"] = scaling
    phi_dot = next(r["value"] for r in eqs if r["quantity"] == "phi_dot_max")
    numbers["data_rates"] = A.data_rates(
        phi_dot, 350 * 16, len(cfg.topology.paths) * 350 // cfg.topology.n_antennas, cfg
    )
    numbers["update_rate"] = update_rate(
        leo, source, cfg, out, duration_s=0.02 if quick else 0.1, n_freqs=64 if quick else 128
    )
    table = comparison(numbers, leo)
    out.csv("paper_vs_project.csv", table)
    numbers["paper_vs_project"] = table
    numbers["run_id"] = out.run_id
    out.json("summary.json", numbers)  # last: renamed last
    return numbers


if __name__ == "__main__":
    cli = argparse.ArgumentParser(prog="python -m host.paper.report", description=__doc__.splitlines()[0])
    cli.add_argument("--out", required=True)
    cli.add_argument("--quick", action="store_true", help="a smoke run: short series, few draws")
    cli.add_argument("--sidereal", action="store_true", help="the source turns with the sky from zenith")
    args = cli.parse_args()
    main(args.out, quick=args.quick, sidereal=args.sidereal)
    print(f"wrote the paper's figures, tables and numbers to {args.out}")
