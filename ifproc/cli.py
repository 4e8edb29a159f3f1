"""Command-line interface: a thin layer over the library API."""

from __future__ import annotations

import argparse
import json
import sys

from ._version import __version__
from .errors import IfprocError


def _load_config(path: str | None):
    from .datapath.config import Config

    return Config.from_toml(path) if path else Config()


def _host(command: str):
    """The host package (geometry, scenarios, analysis; numpy), imported on first use."""
    try:
        import host.scenario
    except ImportError as e:  # host/ needs numpy and matplotlib (installed with ifproc)
        raise IfprocError(f"ifproc {command} needs the host package ({e})") from None
    return host.scenario


def _scenario(args, command: str):
    """The scenario named by --scenario (or run's positional SCENARIO), with --ms and --seed applied."""
    sc_mod = _host(command)
    spec = getattr(args, "scenario", None)
    pos = getattr(args, "scenario_pos", None)
    if pos is not None and spec is not None and pos != spec:
        raise IfprocError(f"scenario: given twice ({pos!r} and --scenario {spec!r}); give one")
    sc = sc_mod.load_scenario(pos or spec or args.default_scenario)
    if getattr(args, "ms", None) is not None:
        sc = sc.with_duration_ms(args.ms)
    if getattr(args, "seed", None) is not None:
        sc = sc_mod.replace(sc, seed=args.seed)
    return sc


def cmd_run(args) -> int:
    """The main job on a scenario: a LEO nulled in the bit-exact beam output (host.run), or a tone
    scenario's per-stage report with a reference check (host.tone)."""
    sc = _scenario(args, "run")
    _check_device(args.device)
    base = _load_config(args.config) if args.config else None
    if sc.kind == "tone":
        from host.tone import run_tone

        figures = run_tone(sc, base, device=args.device)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(figures, f, indent=2)
        return 0 if figures["reference_bit_exact"] else 1
    from host.run import print_table, run_scenario

    run = run_scenario(
        sc,
        out_dir=args.out,
        record=not args.no_record,
        record_adc=args.record_adc,
        device=args.device,
        base_config=base,
    )
    print_table(run)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(run.figures, f, indent=2, default=float)
    return 0


def _check_device(device: str) -> None:
    import warp as wp

    from .errors import InputError

    try:
        wp.get_device(device)
    except Exception as e:  # warp raises RuntimeError/ValueError for unknown devices
        raise InputError(f"device: {device!r} is not available ({e})") from None


def cmd_config(args) -> int:
    sys.stdout.write(_load_config(args.config).to_toml())
    return 0


def table_csv(cfg) -> str:
    """The FIR table as CSV, with its provenance in '#' comment lines."""
    from .datapath.fir_design import DEFAULT_STOPBAND_WEIGHT

    fir = cfg.fir
    source = (
        "user table (fir.taps)"
        if fir.taps is not None
        else (
            f"designed: passband_fraction {fir.passband_fraction}, stopband_weight {DEFAULT_STOPBAND_WEIGHT}, unity DC"
        )
    )
    lines = [
        f"# FIR taps: n_phases={fir.n_phases}, s{fir.tap_bits}.{fir.tap_frac}, fs {cfg.rates.fs_in_hz} -> "
        f"{cfg.rates.fs_out_hz} Hz, {source}",
        f"# made by `ifproc fir --csv` (ifproc {__version__}); row p realizes the delay p/n_phases; "
        "tap k multiplies x[m - 3 + k]",
        "phase," + ",".join(f"h{k}" for k in range(len(cfg.fir_table[0]))),
    ]
    lines += [f"{p}," + ",".join(str(h) for h in row) for p, row in enumerate(cfg.fir_table)]
    return "\n".join(lines) + "\n"


def cmd_fir(args) -> int:
    from .datapath.fir_design import table_report

    cfg = _load_config(args.config)
    rep = table_report(
        cfg.fir_table, cfg.fir.tap_frac, cfg.rates.fs_in_hz, cfg.rates.fs_out_hz, float(cfg.fir.passband_fraction)
    )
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


def cmd_sweep(args) -> int:
    """Bit-width sweep (host.sweep): metrics vs the float model per grid point, minimum widths."""
    try:
        from host import sweep as sw
    except ImportError as e:  # host/ needs numpy and matplotlib (installed with ifproc)
        raise IfprocError(f"ifproc sweep needs the host package ({e})") from None
    spec = sw.load_toml(args.toml) if args.toml else {"params": {}, "thresholds": {}, "scenario": {}}
    params = dict(spec["params"])
    for name, vals in sw.parse_cli_params(args.param or []).items():
        params[name] = vals  # the command line overrides the file
    th = {**spec["thresholds"], **dict((i.split("=", 1) + [""])[:2] for i in (args.require or []))}
    sw.sweep(
        params,
        out_dir=args.out,
        thresholds=th,
        scenario=spec["scenario"],
        scenario_name=args.scenario or "default",
        base=_load_config(args.config) if args.config else None,
        workers=args.workers,
        scheduler=args.scheduler,
    )
    return 0


def _selector(args) -> str | None:
    """--path A/POL/T[/B] or --beam POL/T/B (one of them) for the chosen stage."""
    from .errors import IfprocError

    if args.path and args.beam:
        raise IfprocError("--path and --beam: give one of them")
    if args.beam and args.stage != "beam":
        raise IfprocError(f"--beam {args.beam}: stage {args.stage} is per path; use --path A/POL/T/B")
    if args.path and args.stage == "beam":
        raise IfprocError(f"--path {args.path}: stage beam is per beam; use --beam POL/T/B")
    return args.path or args.beam


def cmd_golden(args) -> int:
    import os
    import signal

    from .formats.schema import TAP_STAGES

    sc = _scenario(args, "golden")
    from host.golden import run_golden

    base = _load_config(args.config)
    taps = TAP_STAGES if args.taps == "all" else () if args.taps == "none" else tuple(args.taps.split(","))
    stop: list[str] = []

    def on_signal(signum, _frame):  # stop at the next block boundary; the file is then finalized
        stop.append(signal.Signals(signum).name)

    def progress(done: float) -> None:
        if sys.stderr.isatty():
            bar = "#" * round(30 * done)
            sys.stderr.write(f"\rifproc golden: [{bar:<30}] {done:4.0%}")
            sys.stderr.flush()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        run = run_golden(
            args.out,
            sc,
            base,
            taps=taps,
            compression=args.compression,
            device=args.device,
            should_stop=lambda: stop[0] if stop else None,
            progress=progress,
        )
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    print(
        f"wrote {run.path}: scenario {sc.name}, {run.blocks} blocks, {run.input_samples} input samples per "
        f"stream, {run.output_samples} output samples, {os.path.getsize(run.path) / 1e6:.2f} MB in "
        f"{run.seconds:.2f} s"
    )
    if run.stop_reason != "complete":
        print(
            f"ifproc golden: interrupted by {run.stop_reason}: the file is finalized with the "
            f"{run.blocks} complete blocks",
            file=sys.stderr,
        )
        return 130 if run.stop_reason == "SIGINT" else 143
    return 0


def cmd_export(args) -> int:
    from .formats.export import export
    from .formats.reader import GoldenFile

    for path, n in export(GoldenFile(args.golden), args.format, args.out, args.stage, _selector(args)):
        print(f"wrote {path} ({n} words)")
    return 0


def cmd_verify(args) -> int:
    from .formats.verify import verify

    rep = verify(
        args.golden,
        args.result,
        args.stage,
        _selector(args),
        max_report=args.max_report,
        skip_words=args.skip_words,
        first_sample=args.first_sample,
    )
    for m in rep.first:
        print(f"MISMATCH {m.describe()}")
    what = f"stage {args.stage}, {len(rep.channels)} channel{'s' if len(rep.channels) != 1 else ''}"
    if rep.first_compared is not None and (args.skip_words or args.first_sample is not None):
        what += f", samples [{rep.first_compared}, {rep.first_compared + rep.compared})"
    if rep.ok:
        print(f"verify: {what}: {rep.compared} samples bit-exact")
        return 0
    print(
        f"verify: {what}: {rep.mismatches} of {rep.compared} samples differ"
        + (f" (first {len(rep.first)} shown)" if rep.mismatches > len(rep.first) else "")
    )
    return 1


def cmd_info(args) -> int:
    from .formats.reader import GoldenFile

    g = GoldenFile(args.file)
    meta = g.metadata["ifproc-golden"]
    print(
        f"{args.file}: ifproc-golden format version {meta['format_version']}, written by {meta['software']} "
        f"(warp {meta.get('warp')}), compression {meta.get('compression')}"
    )
    print(
        f"  {'complete' if g.complete else 'INCOMPLETE'} ({g.stop_reason}); scenario seed {meta.get('seed')}; "
        f"stages {', '.join(g.stages)}"
    )
    times = [c for c in g.channels.values() if c.first_time_ns is not None]
    if times:
        t0, t1 = min(c.first_time_ns for c in times), max(c.last_time_ns for c in times)
        print(f"  emulated time {t0} ns .. {t1} ns (log_time of first and last message)")
    print(f"  {'channel':<28} {'kind':<8} {'format':<8} {'messages':>8} {'samples':>9} {'first':>7}")
    for c in g.channels.values():
        fmt = f"s{c.bits}.{c.frac}" if c.ident is not None else "json"
        samples = str(c.samples) if c.ident is not None else "-"
        first = str(c.first_sample) if c.first_sample is not None else "-"
        print(f"  {c.topic:<28} {c.kind:<8} {fmt:<8} {c.messages:>8} {samples:>9} {first:>7}")
    print("  configuration (attachment config.toml):")
    for line in g.config.to_toml().splitlines():
        print(f"    {line}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="ifproc", description="Bit-exact fixed-point emulator of the ATA IF processor.")
    ap.add_argument("--version", action="version", version=f"ifproc {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    scenario_help = "built-in scenario ({}) or a TOML file with a [scenario] table (host.scenario)"

    p = sub.add_parser(
        "run",
        help="the main job on a scenario: a LEO nulled in the bit-exact beam output "
        "(table, plot, MCAP); a tone scenario's per-stage report",
    )
    p.add_argument("scenario_pos", nargs="?", metavar="SCENARIO", help="the same as --scenario")
    p.add_argument(
        "--scenario",
        metavar="NAME|FILE.toml",
        help=scenario_help.format("default, ata350, paper-11ghz (leo); rtl, ci (tone)") + "; default: default",
    )
    p.add_argument(
        "--out", default="out/run", metavar="DIR", help="results.json, rfi_response.png, run.mcap (default out/run)"
    )
    p.add_argument("--config", metavar="TOML", help="widths and modes (topology and rates are the scenario's)")
    p.add_argument("--ms", type=float, help="emulated duration in ms (LEO: settle + measurement window)")
    p.add_argument("--seed", type=int, help="stimulus seed (default: the scenario's)")
    p.add_argument("--record-adc", action="store_true", help="also record the ADC input in the MCAP file (large)")
    p.add_argument("--no-record", action="store_true", help="write no MCAP file")
    p.add_argument("--device", default="cpu", help="warp device (cpu, cuda:0)")
    p.add_argument("--json", metavar="PATH", help="also write the figures as JSON (besides DIR/results.json)")
    p.set_defaults(func=cmd_run, default_scenario="default")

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

    p = sub.add_parser(
        "sweep", help="bit-width sweep: errors vs the float model per width, minimum widths (CSV, JSON, PNG)"
    )
    p.add_argument(
        "--param",
        action="append",
        metavar="NAME=VALUES",
        help="e.g. coeff.reg_bits=8:18:2 (inclusive) or fir.n_phases=8,16,32; repeat for a grid",
    )
    p.add_argument("--toml", metavar="FILE", help="[sweep.params], [sweep.thresholds], [sweep.scenario] tables")
    p.add_argument(
        "--require",
        action="append",
        metavar="NAME=LIMIT",
        help="thresholds: phase_deg=1, amp_pct=1, null_db=-50, delay_samples=0.1 (paper), snr_db, "
        "saturations; LIMIT 'off' drops one",
    )
    p.add_argument(
        "--scenario",
        metavar="NAME|FILE.toml",
        help=scenario_help.format("a leo one: default, ata350, paper-11ghz") + ", reduced to 8 antennas, "
        "one pol, 1.1 ms (override with [sweep.scenario]); default: default",
    )
    p.add_argument("--config", metavar="TOML", help="base widths and modes (the swept fields are replaced)")
    p.add_argument(
        "--out",
        default="out/sweep",
        metavar="DIR",
        help="points.jsonl (resume log), sweep.csv, sweep.json, sweep_*.png (default out/sweep)",
    )
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the points on this Dask distributed scheduler")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("golden", help="record a golden-vector MCAP file (inputs, register traffic, stage outputs)")
    p.add_argument("--out", required=True, metavar="FILE.mcap")
    p.add_argument(
        "--scenario",
        metavar="NAME|FILE.toml",
        help=scenario_help.format("rtl, ci (tone); default, ata350, paper-11ghz (leo)") + "; default: rtl",
    )
    p.add_argument("--config", metavar="TOML", help="widths and modes (topology and rates are the scenario's)")
    p.add_argument(
        "--taps",
        default="none",
        metavar="all|none|fir,coeff,product",
        help="stage outputs recorded besides the ADC input and the beams (default none)",
    )
    p.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    p.add_argument("--ms", type=float, help="emulated duration in ms (default: the scenario's)")
    p.add_argument("--seed", type=int, help="stimulus seed (default: the scenario's)")
    p.add_argument("--device", default="cpu", help="warp device (cpu, cuda:0)")
    p.set_defaults(func=cmd_golden, default_scenario="rtl")

    p = sub.add_parser("export", help="export a golden file for HDL testbenches: hex, csv, sigmf, coe")
    p.add_argument("golden", metavar="GOLDEN.mcap")
    p.add_argument("--format", required=True, choices=("hex", "csv", "sigmf", "coe"))
    p.add_argument("--stage", choices=("adc", "fir", "coeff", "product", "beam"), help="(not for coe)")
    p.add_argument("--path", metavar="A/POL/T/B", help="one path (adc: A/POL/T); default all")
    p.add_argument("--beam", metavar="POL/T/B", help="one beam; default all")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("verify", help="compare an RTL output (hex or MCAP) with a golden file, bit for bit")
    p.add_argument("golden", metavar="GOLDEN.mcap")
    p.add_argument("result", metavar="RESULT", help="hex as `export --format hex` writes it, or MCAP")
    p.add_argument("--stage", required=True, choices=("adc", "fir", "coeff", "product", "beam"))
    p.add_argument("--path", metavar="A/POL/T/B")
    p.add_argument("--beam", metavar="POL/T/B")
    p.add_argument("--max-report", type=int, default=10, metavar="N", help="mismatches listed (default 10)")
    p.add_argument(
        "--skip-words",
        type=int,
        default=0,
        metavar="K",
        help="drop the first K words of a hex result (pipeline latency)",
    )
    p.add_argument(
        "--first-sample",
        type=int,
        metavar="N",
        help="golden sample index of the hex result's first kept word; with this or --skip-words "
        "the result may end early (the compared range is printed)",
    )
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("info", help="channels, message counts, time span, configuration of a golden file")
    p.add_argument("file", metavar="FILE.mcap")
    p.set_defaults(func=cmd_info)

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
