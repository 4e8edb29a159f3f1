"""Command-line interface: a thin layer over the library API."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys

from ._version import __version__
from .errors import IfprocError
from .files import check_output_dir, check_output_file, signal_handlers, write_text_atomic

# Exit codes (docs/errors.md): 1 is a negative answer (verify found mismatches, a reference check
# failed), not an error.
EXIT_OK, EXIT_NEGATIVE, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_BROKEN_PIPE, EXIT_SIGINT, EXIT_SIGTERM = 141, 130, 143


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised wherever the command is, as SIGINT raises KeyboardInterrupt: every
    cleanup on the way out runs (temporaries removed, children stopped)."""


def _raise_terminated(signum, frame):
    raise Terminated()


def _load_config(path: str | None):
    from .datapath.config import Config

    return Config.from_toml(path) if path else Config()


def _scenario_config(path: str | None):
    """run's and golden's --config: its widths and modes; the scenario sets the topology and the
    update period, so a file that changes them (from the defaults `ifproc config` prints) is
    refused rather than silently overridden."""
    from .datapath.config import Config

    if path is None:
        return None
    cfg, default = _load_config(path), Config()
    for what, mine, theirs in (
        ("[topology]", cfg.topology, default.topology),
        ("rates.coeff_period_samples", cfg.rates.coeff_period_samples, default.rates.coeff_period_samples),
    ):
        if mine != theirs:
            raise IfprocError(f"--config {path}: {what} is set by the scenario, not by --config; remove it")
    return cfg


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
        try:
            sc = sc_mod.replace(sc, seed=args.seed)
        except sc_mod.ScenarioError as e:
            raise sc_mod.ScenarioError(f"--seed {args.seed}: {e}") from None
    return sc


def cmd_run(args) -> int:
    """The main job on a scenario: a LEO nulled in the bit-exact beam output (host.leo.run), or a tone
    scenario's per-stage report with a reference check (host.vectors.tone)."""
    if args.json:
        check_output_file(args.json, "--json")
    check_output_dir(args.out, "--out")
    with _plot_helper() as helper:
        return _run(args, helper)


def _plot_helper():
    """host.leo.plot.PlotHelper, started before warp is imported (its matplotlib import then runs on
    another core); a null context where the host package is missing (_scenario says so)."""
    try:
        from host.leo.plot import PlotHelper
    except ImportError:
        return contextlib.nullcontext(None)
    return PlotHelper()


def _run(args, helper) -> int:
    sc = _scenario(args, "run")
    _check_device(args.device)
    base = _scenario_config(args.config)
    if sc.kind == "tone":
        from host.vectors.tone import run_tone

        if helper:
            helper.close()  # no plot

        figures = run_tone(sc, base, device=args.device)
        if args.json:
            write_text_atomic(args.json, json.dumps(figures, indent=2))
        return EXIT_OK if figures["reference_bit_exact"] else EXIT_NEGATIVE
    from host.leo.results import print_table
    from host.leo.run import run_scenario

    os.makedirs(args.out, exist_ok=True)  # fails now, naming it, not after the simulation

    run = run_scenario(
        sc,
        out_dir=args.out,
        record=not args.no_record,
        record_adc=args.record_adc,
        device=args.device,
        base_config=base,
        json_path=args.json,
        plotter=helper.png if helper else None,
    )
    print_table(run)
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
    if args.csv:
        check_output_file(args.csv, "--csv")
    from .datapath.fir_design import table_report

    cfg = _load_config(args.config)
    rep = table_report(
        cfg.fir_table, cfg.fir.tap_frac, cfg.rates.fs_in_hz, cfg.rates.fs_out_hz, float(cfg.fir.passband_fraction)
    )
    for k, v in rep.items():
        print(f"{k:<28} {v:.6g}" if isinstance(v, float) else f"{k:<28} {v}")
    if args.csv:
        write_text_atomic(args.csv, table_csv(cfg))
        print(f"wrote {args.csv} ({cfg.fir.n_phases} phases x {len(cfg.fir_table[0])} taps)")
    return 0


def cmd_paper(args) -> int:
    from host.paper.report import main as paper_main

    check_output_dir(args.out, "--out")
    paper_main(args.out, quick=args.quick, sidereal=args.sidereal)
    print(f"wrote the paper's figures, tables and numbers to {args.out}")
    return 0


def cmd_sweep(args) -> int:
    """Bit-width and update-rate sweep (host.sweep): pass/fail per grid point, minimum widths, the lowest rate."""
    try:
        from host import sweep as sw
    except ImportError as e:  # host/ needs numpy and matplotlib (installed with ifproc)
        raise IfprocError(f"ifproc sweep needs the host package ({e})") from None
    spec = sw.load_toml(args.toml) if args.toml else {"params": {}, "thresholds": {}, "scenario": {}}
    params = dict(spec["params"])
    for name, vals in sw.parse_cli_params(args.param or []).items():
        params[name] = vals  # the command line overrides the file
    th = {**spec["thresholds"], **sw.require_items(args.require or [])}  # --require overrides the file

    def pick(flag: str, key: str):
        v = getattr(args, flag)
        return v if v is not None else spec.get(key)

    try:
        sw.sweep(
            params,
            out_dir=args.out,
            thresholds=th,
            scenario=spec["scenario"],
            scenario_name=args.scenario or "default",
            config_path=args.config,
            antennas=pick("antennas", "antennas"),
            pols=pick("pols", "pols"),
            ms=pick("ms", "ms"),
            seeds=1 if pick("seeds", "seeds") is None else pick("seeds", "seeds"),
            workers=args.workers,
            scheduler=args.scheduler,
        )
    except sw.Interrupted as e:
        print(
            f"ifproc sweep: interrupted ({e.signal_name}): every worker stopped; finished points are in "
            f"{args.out}/points.jsonl, the same command resumes",
            file=sys.stderr,
        )
        return EXIT_SIGINT if e.signal_name == "SIGINT" else EXIT_SIGTERM
    return EXIT_OK


def _selector(args) -> str | None:
    """--path A/POL/T[/B] or --beam POL/T/B (one of them) for the chosen stage."""
    from .errors import IfprocError

    for flag, value in (("--path", args.path), ("--beam", args.beam)):
        if value is not None and not value.strip():
            raise IfprocError(f"{flag} {value!r}: empty; give a channel or leave the flag out for all")
    if args.path is not None and args.beam is not None:
        raise IfprocError("--path and --beam: give one of them")
    if args.beam is not None and args.stage != "beam":
        raise IfprocError(f"--beam {args.beam}: stage {args.stage} is per path; use --path A/POL/T/B")
    if args.path is not None and args.stage == "beam":
        raise IfprocError(f"--path {args.path}: stage beam is per beam; use --beam POL/T/B")
    return args.path if args.path is not None else args.beam


def cmd_golden(args) -> int:
    import os
    import signal

    from .formats.schema import TAP_STAGES

    sc = _scenario(args, "golden")
    from host.vectors.golden import run_golden

    base = _scenario_config(args.config)
    taps = TAP_STAGES if args.taps == "all" else () if args.taps == "none" else tuple(args.taps.split(","))
    twice = next((t for t in taps if taps.count(t) > 1), None)
    if twice is not None:
        raise IfprocError(f"--taps {args.taps}: {twice!r} is listed twice")
    stop: list[str] = []
    recording = [False]  # the first block boundary was reached

    def on_signal(signum, _frame):  # stop at the next block boundary; the file is then finalized
        if not recording[0]:  # nothing recorded yet (a LEO scenario's simulation): stop at once, write nothing
            raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()
        stop.append(signal.Signals(signum).name)

    def should_stop() -> str | None:
        recording[0] = True
        return stop[0] if stop else None

    def progress(done: float) -> None:
        if sys.stderr.isatty():
            bar = "#" * round(30 * done)
            sys.stderr.write(f"\rifproc golden: [{bar:<30}] {done:4.0%}")
            sys.stderr.flush()

    with signal_handlers({signal.SIGINT: on_signal, signal.SIGTERM: on_signal}):
        run = run_golden(
            args.out,
            sc,
            base,
            taps=taps,
            compression=args.compression,
            device=args.device,
            should_stop=should_stop,
            progress=progress,
        )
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
        return EXIT_SIGINT if run.stop_reason == "SIGINT" else EXIT_SIGTERM
    return 0


def cmd_export(args) -> int:
    from .formats.export import export
    from .formats.reader import GoldenFile

    if args.format in ("testbench", "coe"):
        given = [flag for flag, v in (("--stage", args.stage), ("--path", args.path), ("--beam", args.beam)) if v]
        if given:
            what = "every stage and channel" if args.format == "testbench" else "the FIR table, no stage or channel"
            raise IfprocError(f"{given[0]}: --format {args.format} exports {what}; drop it")
    if args.format == "testbench":
        return _export_testbench(args, GoldenFile(args.golden))
    if args.force:
        raise IfprocError(f"--force: only for --format testbench (format {args.format} replaces files)")
    selector = None if args.format == "coe" else _selector(args)
    golden = GoldenFile(args.golden)
    check_output_dir(args.out, "--out")
    for path, n in export(golden, args.format, args.out, args.stage, selector):
        print(f"wrote {path} ({n} words)")
    return 0


def _export_testbench(args, golden) -> int:
    """The whole testbench directory (ifproc.formats.testbench); warnings go to stderr."""
    from .formats.tbdir import MANIFEST
    from .formats.testbench import write_testbench

    tb = write_testbench(golden, args.out, force=args.force)
    for w in tb.warnings:
        print(f"ifproc export: warning: {w}", file=sys.stderr)
    c = tb.manifest["counts"]
    print(
        f"wrote {tb.out_dir}/ ({len(tb.manifest['files'])} files, {MANIFEST}): stages "
        f"{', '.join(tb.manifest['stages'])}; {c['streams']} streams x {c['input_samples_per_stream']} input "
        f"samples, {c['paths']} paths, {c['beams']} beams x {c['output_samples']} output samples from n = "
        f"{c['first_output_sample']}; {c['delay_loads']} delay and {c['coeff_loads']} coefficient loads"
        + ("" if tb.manifest["complete"] else "; golden file INCOMPLETE")
    )
    return 0


def _int_flag(flag: str, text: str | None, lo: int, hi: int) -> int | None:
    """A whole-number flag value in [lo, hi], or an error naming the flag and the value."""
    if text is None:
        return None
    try:
        v = int(text.strip(), 10)
    except ValueError:
        raise IfprocError(f"{flag}: {text!r} is not a whole number (give one in [{lo}, {hi}])") from None
    if not lo <= v <= hi:
        raise IfprocError(f"{flag}: {v} is outside [{lo}, {hi}]")
    return v


def _verify_args(args) -> dict:
    """verify's flags, checked before any file is read: one error line naming the flag."""
    from .formats.verify import MAX_FIND_LATENCY, MAX_INDEX, MAX_REPORT

    opts = {
        "max_report": _int_flag("--max-report", args.max_report, 0, MAX_REPORT),
        "skip_words": _int_flag("--skip-words", args.skip_words, 0, MAX_INDEX) or 0,
        "first_sample": _int_flag("--first-sample", args.first_sample, 0, MAX_INDEX),
        "find_latency": _int_flag("--find-latency", args.find_latency, 0, MAX_FIND_LATENCY),
        "allow_partial": args.allow_partial,
    }
    if opts["max_report"] is None:
        opts["max_report"] = 10
    if opts["find_latency"] is not None and opts["skip_words"]:
        raise IfprocError("--find-latency and --skip-words: give one (--find-latency finds the words to skip)")
    if args.junit is not None:
        check_output_file(args.junit, "--junit")
    for name, path in (("GOLDEN", args.golden), ("RESULT", args.result)):
        if not os.path.exists(path):
            raise IfprocError(f"{name} {path}: no such file or directory")
    if args.stage is None and args.beam:
        args.stage = "beam"  # --beam names the stage
    return opts


def cmd_verify(args) -> int:
    """Compare RTL output with a golden file; print mismatches, a table for several channels, a
    summary; exit 0 (bit-exact), 1 (samples or counters differ) or 2 (bad input)."""
    from .formats.report import Report, write_junit
    from .formats.verify import verify

    opts = _verify_args(args)
    try:
        rep = verify(args.golden, args.result, args.stage, _selector(args), **opts)
    except IfprocError as e:
        if args.junit:  # CI reads the report even when the comparison could not run
            write_junit(Report(args.golden, args.result), args.junit, error=str(e))
        raise
    if args.junit:
        write_junit(rep, args.junit)
    for m in rep.first:
        print(f"MISMATCH {m.describe()}")
    several = len(rep.results) > 1 or os.path.isdir(args.result)
    if several:
        print(f"  {'stage':<10} {'channel':<14} {'samples':>9}  result")
        for r in rep.results:
            print(f"  {r.ident.stage:<10} {r.ident.selector:<14} {r.compared:>9}  {r.summary()}")
        for c in rep.saturation:
            print(f"  {'saturation':<10} {c.stage:<14} {c.counters:>9}  {c.summary()}")
    for note in rep.notes:
        print(f"verify: note: {note}")
    for r in rep.results if not several else ():
        if r.latency_searched is not None and r.latency is not None:
            print(
                f"verify: latency: the result matches from its word {r.latency}: {r.latency} words precede "
                f"golden sample {r.first_compared} (--skip-words {r.latency})"
            )
        if r.status != "pass" and (r.shift is not None or r.latency_searched is not None):
            print(f"verify: {r.summary()}")
    _print_verify_summary(args, rep, several)
    return rep.exit_code


def _print_verify_summary(args, rep, several: bool) -> None:
    n = len(rep.results)
    stages = sorted({r.ident.stage for r in rep.results}, key=("adc", "fir", "coeff", "product", "beam").index)
    what = f"stage{'s' if len(stages) > 1 else ''} {', '.join(stages)}, {n} channel{'s' if n != 1 else ''}"
    r0 = rep.results[0] if rep.results else None
    if not several and r0 is not None and r0.compared and (r0.latency is not None or r0.partial or args.first_sample):
        what += f", samples [{r0.first_compared}, {r0.first_compared + r0.compared})"
        if r0.partial:
            what += f" of [{r0.golden_range[0]}, {r0.golden_range[1]}) (PARTIAL: --allow-partial)"
    elif rep.partial:
        what += f" ({sum(r.partial for r in rep.results)} PARTIAL: --allow-partial)"
    sat = ""
    if rep.saturation:
        n = {st: sum(c.status == st for c in rep.saturation) for st in ("fail", "error")}
        said = [f"{n['fail']} differ"] * bool(n["fail"]) + [f"{n['error']} unreadable (ERROR above)"] * bool(n["error"])
        sat = f"; saturation counters of {len(rep.saturation)} points " + (", ".join(said) or "equal")
    if rep.ok:
        print(f"verify: {what}: {rep.compared} samples bit-exact{sat}")
        return
    by = {s: sum(r.status == s for r in rep.results) for s in ("pass", "fail", "error")}
    shown = f" (first {len(rep.first)} shown)" if rep.mismatches > len(rep.first) else ""
    tally = f" [{by['pass']} bit-exact, {by['fail']} differ, {by['error']} error]" if several else ""
    lost = [r for r in rep.results if r.latency_searched is not None and r.latency is None]
    said = [f"{rep.mismatches} of {rep.compared} samples differ{shown}"] if rep.compared or not lost else []
    if by["error"] and not rep.compared:  # not '0 of 0 samples differ': nothing could be compared
        said = [f"no channel could be compared ({by['error']} ERROR rows above)"]
    if lost:  # --find-latency found no offset: those channels were not compared at all
        said.append(
            f"{len(lost)} channel{'s match' if len(lost) > 1 else ' matches'} at no offset in "
            f"[0, {lost[0].latency_searched}] words (--find-latency), not compared"
        )
    print(f"verify: {what}: {'; '.join(said)}{tally}{sat}")


def cmd_info(args) -> int:
    from .formats.reader import GoldenFile

    g = GoldenFile(args.file)
    meta = g.metadata["ifproc-golden"]
    print(
        f"{args.file}: ifproc-golden format version {meta['format_version']}, written by "
        f"{meta.get('software', '(software not recorded)')} "
        f"(warp {meta.get('warp')}), compression {meta.get('compression')}"
    )
    print(
        f"  {'complete' if g.complete else f'INCOMPLETE ({g.stop_reason})'}; scenario seed {meta.get('seed')}; "
        f"stages {', '.join(g.stages)}; reset at output sample {g.start_sample} (start_sample)"
        + (f"; run id {meta['run_id']}" if meta.get("run_id") else "")
    )
    _check_run_set(args.file)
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
    _print_coverage(g.coverage)
    print("  configuration (attachment config.toml):")
    for line in g.config.to_toml().splitlines():
        print(f"    {line}")
    return 0


def _check_run_set(path: str) -> None:
    """Warn when `path` is the run.mcap of an `ifproc run` directory whose other files are of another run."""
    beside = os.path.dirname(os.path.abspath(path))
    if os.path.basename(path) != "run.mcap" or not os.path.exists(os.path.join(beside, "results.json")):
        return
    try:
        from host.leo.results import load_results
    except ImportError:  # host/ needs numpy: nothing to compare with
        return
    try:
        load_results(beside)
    except IfprocError as e:
        print(f"ifproc info: warning: {e}", file=sys.stderr)


# Column heads of `info`'s coverage table, in host.vectors.coverage.POINT_KINDS order (docs/mcap.md, "Coverage").
COVERAGE_COLUMNS = {
    "tie_even_pos": "t+even",
    "tie_odd_pos": "t+odd",
    "tie_even_neg": "t-even",
    "tie_odd_neg": "t-odd",
    "up_pos": "up+",
    "up_neg": "up-",
    "down_pos": "down+",
    "down_neg": "down-",
    "sat_low": "sat_lo",
    "sat_high": "sat_hi",
    "min_code": "min",
}


def _print_coverage(cov: dict | None) -> None:
    """The ifproc-golden-coverage record as a table (events per requantization point and kind)."""
    if cov is None:
        print(
            '  coverage: not measured (recorded without traffic = "corners"; host.vectors.coverage.measure counts it)'
        )
        return
    print("  coverage (measured by the reference model while recording; docs/mcap.md, Coverage):")
    print(f"    {'point':<8} {'bits':>4} {'values':>8} " + " ".join(f"{h:>7}" for h in COVERAGE_COLUMNS.values()))
    from .datapath.config import STAGES

    for name in (s for s in STAGES if s in cov["points"]):  # datapath order (the record's keys are sorted)
        c = cov["points"][name]
        cells = " ".join(f"{c.get(k, 0):>7}" for k in COVERAGE_COLUMNS)
        print(f"    {name:<8} {c['rounding_bits']:>4} {c['values']:>8} {cells}")
    d, co, t, o = cov["delay"], cov["coeff"], cov["topology"], cov["outputs"]
    print(f"    resampler: {cov['resampler']['position_ties']} position ties")
    print(
        f"    delay: {d['loads']} loads; integer crossings ramp up {d['ramp_up']}, ramp down {d['ramp_down']}, "
        f"step up {d['step_up']}, step down {d['step_down']}; {d['rate_reversals']} rate reversals"
    )
    print(
        f"    coefficients: {co['loads']} loads ({co['loads_zero_slope']} with a zero slope), {co['epochs']} epochs "
        f"({co['epochs_distinct']} with pairwise distinct loads), {co['path_epochs_skipped']} path-epochs skipped"
    )
    print(
        f"    topology: {t['tunings']} tunings, {t['beam_subsets']} beam subsets, start_sample {t['start_sample']}; "
        f"outputs [{o['first']}, {o['end']}) of {o['paths']} paths, {o['beams']} beams"
    )
    try:
        from host.vectors.coverage import missing
    except ImportError:  # host/ needs numpy: the table stands without the verdict
        return
    gaps = missing(cov)
    print("    every corner is reached" if not gaps else f"    not reached: {', '.join(gaps)}")


def _refuse_blank_paths(args) -> None:
    """An empty path option would mean the current directory (paper, sweep and export wrote
    there): refuse it, naming the flag."""
    for dest in ("out", "json", "csv", "junit", "config", "toml", "scenario", "scenario_pos"):
        value = getattr(args, dest, None)
        if value is not None and not value.strip():
            flag = "SCENARIO" if dest == "scenario_pos" else f"--{dest}"
            raise IfprocError(f"{flag} {value!r}: empty; give a {'name or ' if 'scenario' in dest else ''}path")


def main(argv: list[str] | None = None) -> int:
    # First thing: start-up is covered too (ifproc._entry covers the imports before this).  A
    # signal the parent ignores (a shell's `&` ignores SIGINT) stays ignored.
    with signal_handlers({signal.SIGTERM: _raise_terminated, signal.SIGINT: signal.default_int_handler}):
        try:
            return _main(argv)
        except KeyboardInterrupt as e:  # while the parser is built: nothing started yet
            return _interrupted("", e)


def _main(argv: list[str] | None) -> int:
    # host/ does many small dense solves: OpenBLAS threads only contend for the cores (measured 100x
    # slower null weights with the other core busy).  Before numpy loads; a user's setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    ap = argparse.ArgumentParser(prog="ifproc", description="Bit-exact fixed-point emulator of the ATA IF processor.")
    ap.add_argument("--version", action="version", version=f"ifproc {__version__}")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error (also IFPROC_DEBUG=1)")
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
    p.add_argument(
        "--sidereal", action="store_true", help="track the source sidereally (default: fixed at zenith, the paper's)"
    )
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser(
        "sweep",
        help="width and update-rate sweep: pass/fail per point against the paper's requirements, minimum "
        "widths, the lowest update rate (CSV, JSON, PNG; docs/sweep.md)",
    )
    p.add_argument(
        "--param",
        action="append",
        metavar="NAME=VALUES",
        help="e.g. coeff.reg_bits=8:18:2 (inclusive), fir.n_phases=8,16,32 or rates.coeff_rate_hz=500,1000,2000; "
        "repeat for a grid",
    )
    p.add_argument("--toml", metavar="FILE", help="[sweep.params], [sweep.thresholds], [sweep.scenario] tables")
    p.add_argument(
        "--require",
        action="append",
        metavar="NAME=LIMIT",
        help="limits over the defaults phase_deg=1, amp_pct=1, null_db=-50, delay_samples=0.1 (the paper), "
        "snr_db=40, saturations=0, register_saturations=0; LIMIT 'off' drops one",
    )
    p.add_argument(
        "--scenario",
        metavar="NAME|FILE.toml",
        help=scenario_help.format("a leo one: default, ata350, paper-11ghz") + "; default: default",
    )
    p.add_argument(
        "--antennas",
        metavar="all|N|outer:N",
        help="every antenna, the first N, or the N farthest from the centre (longest baselines); default 8",
    )
    p.add_argument("--pols", metavar="X|Y|X,Y", help="default: the scenario's first pol")
    p.add_argument(
        "--ms", type=float, metavar="MS", help="emulated ms: settle (0.1) + window; default 1.1, lengthened for rates"
    )
    p.add_argument(
        "--seeds", type=int, metavar="K", help="input realizations per point (worst case decides); default 1"
    )
    p.add_argument("--config", metavar="TOML", help="base widths and modes (the swept fields are replaced)")
    p.add_argument(
        "--out",
        default="out/sweep",
        metavar="DIR",
        help="points.jsonl (resume log), inputs/ (cached ADC input), sweep.csv, sweep.json, sweep_*.png "
        "(default out/sweep)",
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

    p = sub.add_parser(
        "export", help="export a golden file for HDL testbenches: a testbench directory, or hex, csv, sigmf, coe"
    )
    p.add_argument("golden", metavar="GOLDEN.mcap")
    p.add_argument(
        "--format",
        required=True,
        choices=("testbench", "hex", "csv", "sigmf", "coe"),
        help="testbench: everything an RTL testbench reads, with manifest.json (docs/rtl.md)",
    )
    p.add_argument("--stage", choices=("adc", "fir", "coeff", "product", "beam"), help="(not for coe, testbench)")
    p.add_argument("--path", metavar="A/POL/T/B", help="one path (adc: A/POL/T); default all")
    p.add_argument("--beam", metavar="POL/T/B", help="one beam; default all")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--force", action="store_true", help="testbench: replace a non-empty DIR")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("verify", help="compare RTL output (hex, MCAP or a directory) with a golden file, bit for bit")
    p.add_argument("golden", metavar="GOLDEN", help="a golden MCAP file, or a testbench directory (export)")
    p.add_argument(
        "result",
        metavar="RESULT",
        help="hex as `export --format hex` writes it, MCAP, or a directory laid out as the testbench export",
    )
    p.add_argument(
        "--stage", choices=("adc", "fir", "coeff", "product", "beam"), help="needed for hex; default every stage"
    )
    p.add_argument("--path", metavar="A/POL/T/B")
    p.add_argument("--beam", metavar="POL/T/B")
    p.add_argument("--max-report", metavar="N", help="mismatches listed (default 10)")
    p.add_argument("--skip-words", metavar="K", help="drop the first K words of each hex result (pipeline latency)")
    p.add_argument("--first-sample", metavar="N", help="golden sample index of a hex result's first kept word")
    p.add_argument(
        "--find-latency", metavar="K", help="find the offset in [0, K] words at which each hex result matches"
    )
    p.add_argument(
        "--allow-partial",
        action="store_true",
        help="compare what the result holds when it covers less than the golden range (said in the summary)",
    )
    p.add_argument("--junit", metavar="FILE", help="also write the outcome as JUnit XML (one test case per channel)")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("info", help="channels, message counts, time span, configuration of a golden file")
    p.add_argument("file", metavar="FILE.mcap")
    p.set_defaults(func=cmd_info)

    args = ap.parse_args(argv)
    if not args.command:
        ap.print_help()
        return 0
    debug = args.debug or os.environ.get("IFPROC_DEBUG", "") not in ("", "0")
    try:
        _refuse_blank_paths(args)
        return args.func(args)
    except IfprocError as e:
        if debug:
            raise
        print(f"ifproc {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as e:
        return _interrupted(f" {args.command}", e)
    except BrokenPipeError:  # the reader went away (`ifproc info f | head`): nothing more to say
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as e:  # a file the command reads or writes: name it, no traceback
        if debug:
            raise
        where = f"{e.filename}: " if e.filename else ""
        print(f"ifproc {args.command}: error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # a bug: one line and how to see more
        if debug:
            raise
        print(
            f"ifproc {args.command}: internal error: {type(e).__name__}: {e} "
            "(rerun with --debug or IFPROC_DEBUG=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def _interrupted(command: str, e: KeyboardInterrupt) -> int:
    name = "SIGTERM" if isinstance(e, Terminated) else "SIGINT"
    print(
        f"ifproc{command}: interrupted ({name}): stopped; the files it wrote are complete, none is left "
        "half-written (docs/errors.md, Outputs)",
        file=sys.stderr,
    )
    return EXIT_SIGTERM if name == "SIGTERM" else EXIT_SIGINT


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError:
        pass


if __name__ == "__main__":
    sys.exit(main())
