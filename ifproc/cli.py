"""Command-line interface: a thin layer over the library API."""
from __future__ import annotations

import argparse
import json
import sys

from ._version import __version__
from .errors import IfprocError


def _load_config(path: str | None):
    from .config import Config

    return Config.from_toml(path) if path else Config()


def cmd_run(args) -> int:
    from .demo import DemoScenario, run_demo

    sc = DemoScenario(duration_ms=args.ms, seed=args.seed)
    figures = run_demo(_load_config(args.config), sc, device=args.device)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=2)
    return 0 if figures["reference_bit_exact"] else 1


def cmd_config(args) -> int:
    sys.stdout.write(_load_config(args.config).to_toml())
    return 0


def table_csv(cfg) -> str:
    """The FIR table as CSV, with its provenance in '#' comment lines."""
    from .fir_design import DEFAULT_STOPBAND_WEIGHT

    fir = cfg.fir
    source = "user table (fir.taps)" if fir.taps is not None else (
        f"designed: passband_fraction {fir.passband_fraction}, stopband_weight {DEFAULT_STOPBAND_WEIGHT}, unity DC")
    lines = [f"# FIR taps: n_phases={fir.n_phases}, s{fir.tap_bits}.{fir.tap_frac}, fs {cfg.rates.fs_in_hz} -> "
             f"{cfg.rates.fs_out_hz} Hz, {source}",
             f"# made by `ifproc fir --csv` (ifproc {__version__}); row p realizes the delay p/n_phases; "
             "tap k multiplies x[m - 3 + k]",
             "phase," + ",".join(f"h{k}" for k in range(len(cfg.fir_table[0])))]
    lines += [f"{p}," + ",".join(str(h) for h in row) for p, row in enumerate(cfg.fir_table)]
    return "\n".join(lines) + "\n"


def cmd_fir(args) -> int:
    from .fir_design import table_report

    cfg = _load_config(args.config)
    rep = table_report(cfg.fir_table, cfg.fir.tap_frac, cfg.rates.fs_in_hz, cfg.rates.fs_out_hz,
                       float(cfg.fir.passband_fraction))
    for k, v in rep.items():
        print(f"{k:<28} {v:.6g}" if isinstance(v, float) else f"{k:<28} {v}")
    if args.csv:
        with open(args.csv, "w") as f:
            f.write(table_csv(cfg))
    return 0


def cmd_paper(args) -> int:
    from host.paper import main as paper_main

    paper_main(args.out, quick=args.quick)
    print(f"wrote the paper's figures, tables and numbers to {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ifproc", description="Bit-exact fixed-point emulator of the ATA IF processor.")
    ap.add_argument("--version", action="version", version=f"ifproc {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("run", help="run the default emulation and print per-stage statistics")
    p.add_argument("--config", metavar="TOML", help="widths and modes (topology and rates are the demo's)")
    p.add_argument("--ms", type=float, default=2.0, help="emulated duration in ms (default 2)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--device", default="cpu", help="warp device (cpu, cuda:0)")
    p.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("config", help="print a configuration (the default, or a file's, validated) as TOML")
    p.add_argument("--config", metavar="TOML")
    p.set_defaults(func=cmd_config)

    p = sub.add_parser("fir", help="report the FIR table's passband ripple, stopband rejection and delay error")
    p.add_argument("--config", metavar="TOML")
    p.add_argument("--csv", metavar="PATH", help="write the quantized table as CSV")
    p.set_defaults(func=cmd_fir)

    p = sub.add_parser("paper", help="the paper's analysis from host/'s own simulations: PNG figures, CSV, JSON")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--quick", action="store_true", help="shorter time series (a smoke run)")
    p.set_defaults(func=cmd_paper)

    args = ap.parse_args(argv)
    if not args.command:
        ap.print_help()
        return 0
    try:
        return args.func(args)
    except IfprocError as e:
        print(f"ifproc {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ifproc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
