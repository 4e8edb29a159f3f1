"""`ifproc paper --out DIR`: the paper's tables and figures from this package's simulations.

    from host.paper import main; numbers = main("out/paper", quick=True)

Writes equations.csv, nu_max_scaling.csv, fidelity.csv, summary.json and fig2.png, fig3.png,
fig4.png (matplotlib, Agg backend).  `quick` shortens the time series (CI smoke run).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from . import analysis as A
from .geometry import ata350
from .sky import CelestialSource, PolarLeo
from .weights import NullBand, null_weights

ANTENNA = 100  # the "randomly chosen" antenna of Figs. 3 and 4 (fixed for reproducibility)


def _write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def fig2(array, leo, out: Path, trials: int) -> dict:
    f0, bw = 1420e6, 3e6
    _, dg = A.pass_geometry(array, [leo.time_at_elevation_s(50.0)], leo, CelestialSource())
    nl = null_weights(np.ones((1, len(array))), dg, NullBand(f0, bw))
    w = nl.weights[0, 0]
    f = np.linspace(f0 - 5e6, f0 + 5e6, 1001)
    inband = np.abs(f - f0) <= bw / 2
    cases = {"ideal": (0, 0), "phase 1 deg": (1, 0), "phase 5 deg": (5, 0), "amp 1%": (0, 0.01), "amp 10%": (0, 0.1)}
    resp = {k: A.perturbed_response_db(w, dg[0], f, p, a, trials=trials) for k, (p, a) in cases.items()}
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, keys in zip(axes, (("ideal", "phase 1 deg", "phase 5 deg"), ("ideal", "amp 1%", "amp 10%"))):
        for k in keys:
            ax.plot((f - f0) / 1e6, resp[k], label=k)
        ax.axvspan(-bw / 2e6, bw / 2e6, color="0.9")
        ax.set_xlabel("frequency - 1420 MHz (MHz)")
        ax.legend()
    axes[0].set_ylabel("beam response toward the LEO (dB re beam max)")
    fig.suptitle(
        f"Fig. 2: ATA-{len(array)}, source at zenith, LEO at 50 deg, {bw / 1e6:g} MHz null ({len(nl.freqs_hz)} points)"
    )
    fig.tight_layout()
    fig.savefig(out / "fig2.png", dpi=110)
    plt.close(fig)
    return {
        "null_points": len(nl.freqs_hz),
        "source_gain_db": float(nl.source_gain_db[0, 0]),
        "worst_in_band_db": {k: float(v[inband].max()) for k, v in resp.items()},
    }


def fig3(array, leo, out: Path, duration_s: float, rate_hz: float) -> dict:
    t50 = leo.time_at_elevation_s(50.0)
    t = t50 + (np.arange(int(duration_s * rate_hz)) / rate_hz - duration_s / 2)
    c, nl = A.coefficient_series(array, 1420e6, 10e6, t, leo)
    cj = c[:, ANTENNA]
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    axes[0].plot(t - t50, np.abs(cj))
    axes[0].set_ylabel("amplitude |c_j|")
    axes[1].plot(t - t50, np.degrees(np.angle(cj)), ".", ms=1)
    axes[1].set_ylabel("phase (deg)")
    axes[1].set_xlabel("time from 50 deg elevation (s)")
    fig.suptitle(f"Fig. 3: antenna {array.names[ANTENNA]}, zenith tracked, 10 MHz null on a 350 km LEO at 1420 MHz")
    fig.tight_layout()
    fig.savefig(out / "fig3.png", dpi=110)
    plt.close(fig)
    step = np.abs(np.diff(cj))
    return {
        "max_step_per_sample": float(step.max()),
        "median_step_per_sample": float(np.median(step)),
        "amplitude_range": [float(np.abs(cj).min()), float(np.abs(cj).max())],
        "source_gain_db_range": [float(nl.source_gain_db.min()), float(nl.source_gain_db.max())],
    }


def fig4(array, leo, out: Path, duration_s: float, rate_hz: float) -> dict:
    t50 = leo.time_at_elevation_s(50.0)
    t = t50 + (np.arange(int(duration_s * rate_hz)) / rate_hz - duration_s / 2)
    c, _ = A.coefficient_series(array, 11.2e9, 10e6, t, leo)
    cj = c[:, ANTENNA]
    parts = {"alpha": np.abs(cj), "phi": np.unwrap(np.angle(cj)), "Re c": cj.real, "Im c": cj.imag}
    f_all, p_all = A.power_spectrum(c, rate_hz)
    per_ant = A.enclosing_frequency_hz(f_all, p_all, 0.999)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    nu_enclosing = {}
    for ax, (k, x) in zip(axes.ravel(), parts.items()):
        f, p = A.power_spectrum(x, rate_hz)
        keep = f >= 0
        ax.semilogy(f[keep], p[keep, 0] / p[keep, 0].max() + 1e-16)
        nu_enclosing[k] = float(A.enclosing_frequency_hz(f, p, 0.999)[0])
        ax.axvline(np.median(per_ant), color="r", lw=0.8)
        ax.set_title(f"{k}: 99.9% of power below {nu_enclosing[k]:.0f} Hz")
        ax.set_ylim(1e-12, 2)
    for ax in axes[1]:
        ax.set_xlabel("frequency (Hz)")
    fig.suptitle(
        f"Fig. 4: power spectra of c_j, antenna {array.names[ANTENNA]}, 11.2 GHz, 10 MHz null, LEO near 50 deg "
        f"(red: median nu_max {np.median(per_ant):.0f} Hz)"
    )
    fig.tight_layout()
    fig.savefig(out / "fig4.png", dpi=110)
    plt.close(fig)
    return {
        "nu_max_median_hz": float(np.median(per_ant)),
        "nu_max_p90_hz": float(np.percentile(per_ant, 90)),
        "nu_max_max_hz": float(per_ant.max()),
        "antenna_99_9_hz": nu_enclosing,
        "eq9_at_50deg_hz": A.eq9_nu_hz(array.radius_m, 11.2e9, leo, 50.0),
        "eq9_zenith_hz": A.eq9_nu_hz(array.radius_m, 11.2e9, leo, 90.0),
        "paper_hz": 600.0,
    }


def nu_scaling(array, leo, duration_s: float, rate_hz: float, freqs_hz, scales) -> list[dict]:
    t50 = leo.time_at_elevation_s(50.0)
    t = t50 + (np.arange(int(duration_s * rate_hz)) / rate_hz - duration_s / 2)
    rows = []
    for s in scales:
        arr = array.scaled(s)
        for f in freqs_hz:
            c, _ = A.coefficient_series(arr, f, 10e6, t, leo)
            rows.append(
                {
                    "scale": s,
                    "radius_m": arr.radius_m,
                    "freq_hz": f,
                    "d_times_f": arr.radius_m * f,
                    "nu_max_hz": A.nu_max_hz(c, rate_hz),
                    "eq9_50deg_hz": A.eq9_nu_hz(arr.radius_m, f, leo, 50.0),
                }
            )
    base = rows[0]["nu_max_hz"] / rows[0]["d_times_f"]
    for r in rows:
        r["nu_over_df_re_first"] = r["nu_max_hz"] / r["d_times_f"] / base
    return rows


def main(out_dir: str, quick: bool = False) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    from ifproc import Config

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    array, leo, cfg = ata350(), PolarLeo(), Config()
    numbers: dict = {
        "array": {"antennas": len(array), "radius_m": array.radius_m, "min_spacing_m": array.min_spacing_m},
        "quick": quick,
    }
    eqs = A.equations_table(array, leo)
    _write_csv(out / "equations.csv", eqs)
    numbers["equations"] = eqs
    numbers["fig2"] = fig2(array, leo, out, trials=4 if quick else 20)
    numbers["fig3"] = fig3(array, leo, out, duration_s=2.0 if quick else 10.0, rate_hz=500.0 if quick else 2000.0)
    numbers["fig4"] = fig4(array, leo, out, duration_s=0.5 if quick else 1.0, rate_hz=4000.0)
    scaling = nu_scaling(array, leo, 0.5, 4000.0, (5.6e9, 11.2e9) if quick else (2.8e9, 5.6e9, 11.2e9), (0.5, 1.0))
    _write_csv(out / "nu_max_scaling.csv", scaling)
    numbers["nu_max_scaling"] = scaling
    phi_dot = next(r["value"] for r in eqs if r["quantity"] == "phi_dot_max")
    numbers["data_rates"] = A.data_rates(
        phi_dot, 350 * 16, len(cfg.topology.paths) * 350 // cfg.topology.n_antennas, cfg
    )
    fid = [
        A.stream_fidelity(
            array,
            11.2e9,
            10e6,
            leo.time_at_elevation_s(50.0),
            0.02 if quick else 0.1,
            u,
            cfg,
            n_freqs=32 if quick else 64,
        )
        for u in (250.0, 500.0, 1e3, 2e3, 4e3, 8e3)
    ]
    _write_csv(out / "fidelity.csv", fid)
    numbers["fidelity"] = fid
    with open(out / "summary.json", "w") as f:
        json.dump(numbers, f, indent=2)
    return numbers
