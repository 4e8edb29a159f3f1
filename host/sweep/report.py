"""What a sweep shows: the terminal table and minima, sweep.csv, sweep.json, one plot per parameter
(each file written under a temporary name and renamed: ifproc.files)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from ifproc.files import open_atomic

from .judge import KNEE_DB, REQUIREMENTS, along, check, rate_hz, status
from .params import PARAMS, RATE_PARAMS

TABLE_COLS = (
    ("phase_max_deg", "phase_deg"),
    ("amp_max_pct", "amp_pct"),
    ("delay_max_samples", "delay_smp"),
    ("snr_db", "snr_db"),
    ("null_re_max_db", "null_db(re max)"),
    ("sat_datapath", "sat_dp"),
    ("sat_registers", "sat_reg"),
)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def null_text(m: dict, key: str = "null_re_max_db") -> str:
    """A null figure as a reader should take it: ``<=X (floor)`` when it is the window's noise floor."""
    return f"<={m[key]:.1f} (floor)" if m["null_floor_limited"] else f"{m[key]:.1f}"


def status_text(checks: dict) -> str:
    s = status(checks)
    bad = [k for k, v in checks.items() if v == s]
    return s if s == "pass" else f"{s}: {','.join(bad)}"


def table(records: list[dict], params: list[str], thresholds: dict, spread: bool = False) -> str:
    """The terminal table: one row per point, worst case over realizations."""
    heads = [*params, *(h for _, h in TABLE_COLS)] + (["null range (re max)"] if spread else []) + ["result"]
    rows = []
    for r in records:
        m = r["metrics"]
        row = [str(r["params"][p]) for p in params]
        row += [null_text(m) if k == "null_re_max_db" else _fmt(m[k]) for k, _ in TABLE_COLS]
        if spread:
            lo, hi = r["spread"]["null_re_max_db"]
            row.append(f"{lo:.1f}..{hi:.1f}")
        row.append(status_text(check(r, thresholds)))
        rows.append(row)
    w = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w[i]) for i, h in enumerate(heads))]
    lines += ["  ".join(x.rjust(w[i]) for i, x in enumerate(row)) for row in rows]
    return "\n".join(lines)


def minimum_lines(mins: dict, params: dict, fs_out_hz: int) -> list[str]:
    """One line per parameter (and its flags), as printed."""
    out = []
    for name, m in mins.items():
        v = m["value"]
        unit = PARAMS[name].unit
        if v is None:
            head = f"minimum {name}: none"
        elif name in RATE_PARAMS:
            head = f"lowest passing update rate: {rate_hz(name, v, fs_out_hz):g} Hz ({name} = {v})"
        else:
            head = f"minimum {name}: {v}" + ("" if PARAMS[name].domain.kind == "name" else f" {unit}")
        if m.get("knee") is not None:
            head += (
                f"; knee at {rate_hz(name, m['knee'], fs_out_hz):g} Hz (null re beam max within {KNEE_DB:g} dB "
                "of the fastest's)"
            )
        if len(params) > 1:
            head += "  (the other parameters at their finest swept values)"
        out.append(head)
        out += [f"  {f['flag']}: {f['text']}" for f in m["flags"]]
    return out


WIDTH_SECTIONS = ("rates", "adc", "delay", "fir", "coeff", "product", "beam")


def flat_config(cd: dict) -> dict:
    """Every width and mode of a configuration as ``section.field`` columns (the FIR table is left out)."""
    out = {}

    def walk(d, pre):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, f"{pre}{k}.")
            elif not isinstance(v, list):
                out[f"{pre}{k}"] = v

    for sec in WIDTH_SECTIONS:
        walk(cd[sec], f"{sec}.")
    return out


METRIC_COLS = (
    "phase_max_deg",
    "phase_rms_deg",
    "amp_max_pct",
    "amp_rms_pct",
    "delay_max_samples",
    "delay_rms_samples",
    "snr_db",
    "null_re_max_db",
    "null_re_max_floor_db",
    "float_null_re_max_db",
    "null_depth_db",
    "null_floor_db",
    "null_floor_limited",
    "float_null_depth_db",
    "source_gain_on_db",
    "null_cost_db",
    "sat_datapath",
    "sat_registers",
    "adc_clips",
)


def write_csv(path: Path, records: list[dict], params: list[str], thresholds: dict, code_version: str) -> None:
    """sweep.csv: the swept values, every other width, the worst-case figures, one column per requirement
    (a swept field has one column: its value, first)."""
    widths = [k for k in flat_config(records[0]["config"]) if k not in params]
    reqs = list(REQUIREMENTS)
    with open_atomic(str(path)) as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(
            [*params, "coeff_rate_hz", *widths, *METRIC_COLS, "null_re_max_db_min", "null_re_max_db_max"]
            + [f"pass_{k}" for k in reqs]
            + ["result", "realizations", "code_version"]
        )
        for r in records:
            m, c = r["metrics"], check(r, thresholds)
            fc = flat_config(r["config"])
            rate = fc["rates.fs_out_hz"] / fc["rates.coeff_period_samples"]
            w.writerow(
                [r["params"][p] for p in params]
                + [f"{rate:g}"]
                + [fc[k] for k in widths]
                + [m[k] for k in METRIC_COLS]
                + list(r["spread"]["null_re_max_db"])
                + [c.get(k, "off") for k in reqs]
                + [status(c), len(r["realizations"]), code_version]
            )


def write_json(path: Path, doc: dict) -> None:
    with open_atomic(str(path)) as f:
        f.write(json.dumps(doc, indent=2) + "\n")


PANELS = (
    ("phase_max_deg", "phase_rms_deg", "coefficient phase error (deg)", "phase_deg", True),
    ("amp_max_pct", "amp_rms_pct", "coefficient amplitude error (%)", "amp_pct", True),
    ("delay_max_samples", "delay_rms_samples", "delay error (input samples)", "delay_samples", True),
    ("snr_db", None, "beam SNR vs wide-width reference (dB)", "snr_db", False),
    ("null_re_max_db", "float_null_re_max_db", "null (dB re beam max; open: <= noise floor)", "null_db", False),
    ("sat_datapath", "sat_registers", "saturations (datapath, register loads)", "saturations", False),
)


def plot(records: list[dict], params: dict, thresholds: dict, mins: dict, fs_out_hz: int, title: str, out_dir: Path):
    """One PNG per parameter: the six figures along it (the others at their finest), minimum and knee marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    for name in params:
        line = along(records, params, name)
        is_rate = name in RATE_PARAMS
        vals = [r["params"][name] for r in line]
        named = PARAMS[name].domain.kind == "name"  # names at evenly spaced positions, coarse to fine

        def x_of(v, vals=vals, named=named, is_rate=is_rate):
            return vals.index(v) if named else rate_hz(name, v, fs_out_hz) if is_rate else v

        xs = [x_of(v) for v in vals]
        fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
        for ax, (m, m2, label, req, logy) in zip(axes.ravel(), PANELS):
            ys = [r["metrics"][m] for r in line]
            if logy:
                ys = [max(y, 1e-12) for y in ys]
            ax.plot(xs, ys, "-", color="C0", lw=1)
            if m == "null_re_max_db":
                for x, r, y in zip(xs, line, ys):
                    floor = r["metrics"]["null_floor_limited"]
                    ax.plot(x, y, "v" if floor else "o", mfc="none" if floor else "C0", color="C0", ms=7)
                floors = [r["metrics"]["null_re_max_floor_db"] for r in line]
                ax.plot(xs, floors, "_", color="0.4", ms=10, label="noise floor")
            else:
                ax.plot(xs, ys, "o", color="C0", label=m)
            if m2:
                y2 = [max(r["metrics"][m2], 1e-12) if logy else r["metrics"][m2] for r in line]
                ax.plot(xs, y2, "s--", color="C1", ms=4, alpha=0.7, label=m2)
            lim = thresholds.get(req)
            if lim is not None and not (req in ("saturations",) and lim == 0):
                ax.axhline(lim, color="r", lw=1.2, ls=":", label=f"requirement {lim:g}")
            mv = mins[name]["value"]
            if mv is not None:
                ax.axvline(x_of(mv), color="g", lw=1.2, ls="--", label="minimum")
            if is_rate and mins[name].get("knee") is not None:
                ax.axvline(x_of(mins[name]["knee"]), color="C1", lw=1, ls="-.", label="knee")
            if logy:
                ax.set_yscale("log")
            elif m == "sat_datapath":
                ax.set_ylim(bottom=-0.5, top=max(1, *ys, *(r["metrics"]["sat_registers"] for r in line)) * 1.1)
            if is_rate:
                ax.set_xscale("log")
            ax.set_xticks(xs)
            labels = [str(v) for v in vals] if named else [f"{x:g}" for x in xs]
            ax.set_xticklabels(labels, rotation=45 if named or len(xs) > 6 else 0, fontsize=8)
            if is_rate:
                ax.minorticks_off()
            ax.set_xlabel("coefficient update rate (Hz)" if is_rate else f"{name} ({PARAMS[name].unit})", fontsize=9)
            ax.set_title(label, fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
        others = ", ".join(f"{n}={line[0]['params'][n]}" for n in params if n != name) if line else ""
        fig.suptitle(f"ifproc sweep: {name}{' (others: ' + others + ')' if others else ''}\n{title}", fontsize=9)
        fig.tight_layout()
        p = out_dir / f"sweep_{name.replace('.', '_')}.png"
        with open_atomic(str(p), "wb") as f:
            fig.savefig(f, format="png", dpi=90)
        plt.close(fig)
        files[f"plot {name}"] = str(p)
    return files


def margin_plot(curves: dict, design: dict, title: str, path: Path) -> None:
    """margins.png: per field, the tightest requirement's margin (relative to its limit) at each value
    evaluated with the other fields as chosen; the chosen value marked (optimize's report)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(curves)
    cols = min(n, 4)
    rows_ = -(-n // cols)
    fig, axes = plt.subplots(rows_, cols, figsize=(max(3.6 * cols, 9.0), 3.0 * rows_ + 0.6), squeeze=False)
    colour = {"pass": "C2", "fail": "C3", "unresolved": "0.5"}
    for ax, (f, rows) in zip(axes.ravel(), curves.items()):
        xs = [r["value"] for r in rows]
        ys = [100 * r["relative_margin"] for r in rows]
        ax.plot(xs, ys, "-", color="0.6", lw=1)
        for x, y, r in zip(xs, ys, rows):
            ax.plot(x, y, "o", color=colour[r["result"]], ms=6)
            ax.annotate(r["tightest"], (x, y), fontsize=6, xytext=(2, 3), textcoords="offset points")
        ax.axhline(0, color="r", lw=1, ls=":")
        ax.axvline(design[f], color="g", lw=1, ls="--")
        if f == "rates.coeff_rate_hz" or f == "fir.n_phases":
            ax.set_xscale("log", base=2)
        ax.set_xticks(xs)
        ax.set_xticklabels([str(x) for x in xs], fontsize=7)
        ax.minorticks_off()
        ax.set_title(f, fontsize=9)
        ax.set_ylabel("margin (% of the limit)", fontsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(
        f"ifproc optimize: the tightest requirement's margin per field (green pass, red fail, grey "
        f"unresolved; dashed: chosen)\n{title}",
        fontsize=9,
    )
    fig.tight_layout()
    with open_atomic(str(path), "wb") as fh:
        fig.savefig(fh, format="png", dpi=90)
    plt.close(fig)
