"""The commands over ifproc's library: config, fir, export, verify, info.

Each ``cmd_NAME(args)`` checks its flags (one error line naming the flag, before any file is
read), calls the library and prints through :mod:`ifproc.presentation`; it returns the exit code
(:mod:`ifproc.errors`).  The library modules are imported inside the commands, so that the
command line starts without them.  `info`'s two look-ups in host (the run set, the coverage
verdict) are :mod:`ifproc.host_commands`'.
"""

from __future__ import annotations

import os
import sys

from . import host_commands, presentation
from .errors import EXIT_INTERNAL, EXIT_OK, IfprocError, describe, exit_code
from .files import check_output_dir, check_output_file, write_text_atomic


def load_config(path: str | None):
    """The configuration of --config `path` (validated), or the default."""
    from .datapath.config import Config

    return Config.from_toml(path) if path else Config()


def cmd_config(args) -> int:
    sys.stdout.write(load_config(args.config).to_toml())
    return EXIT_OK


def cmd_fir(args) -> int:
    if args.csv:
        check_output_file(args.csv, "--csv")
    from .datapath.fir_design import table_report

    cfg = load_config(args.config)
    presentation.print_fir_report(
        table_report(
            cfg.fir_table, cfg.fir.tap_frac, cfg.rates.fs_in_hz, cfg.rates.fs_out_hz, float(cfg.fir.passband_fraction)
        )
    )
    if args.csv:
        write_text_atomic(args.csv, presentation.table_csv(cfg))
        print(f"wrote {args.csv} ({cfg.fir.n_phases} phases x {len(cfg.fir_table[0])} taps)")
    return EXIT_OK


def _selector(args) -> str | None:
    """--path A/POL/T[/B] or --beam POL/T/B (one of them) for the chosen stage."""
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


def cmd_export(args) -> int:
    from .formats.export import export, incomplete_warning
    from .formats.reader import GoldenFile

    if args.archive and args.format != "sigmf":
        raise IfprocError(f"--archive: only for --format sigmf (format {args.format} has no archive form)")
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
    for path, n in export(golden, args.format, args.out, args.stage, selector, archive=args.archive):
        print(f"wrote {path} ({n} words)")
    warning = None if args.format == "coe" else incomplete_warning(golden, "the exported files hold")
    if warning:  # (the FIR table is whole in any golden file)
        print(f"ifproc export: warning: {warning}", file=sys.stderr)
    return EXIT_OK


def _export_testbench(args, golden) -> int:
    """The whole testbench directory (ifproc.formats.testbench); warnings go to stderr."""
    from .formats.testbench import write_testbench

    out = args.out
    if os.path.islink(out) and os.path.isdir(out):  # a link to a directory: the export goes where it points
        out = os.path.realpath(out)
    tb = write_testbench(golden, out, force=args.force)
    for w in tb.warnings:
        print(f"ifproc export: warning: {w}", file=sys.stderr)
    print(presentation.testbench_summary(tb))
    return EXIT_OK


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
        "allow_extra": args.allow_extra,
        "complete": args.complete,
    }
    if opts["max_report"] is None:
        opts["max_report"] = 10
    if opts["find_latency"] is not None and opts["skip_words"]:
        raise IfprocError("--find-latency and --skip-words: give one (--find-latency finds the words to skip)")
    for name, path in (("GOLDEN", args.golden), ("RESULT", args.result)):
        if not os.path.exists(path):
            raise IfprocError(f"{name} {path}: no such file or directory")
    if args.stage is None and args.beam:
        args.stage = "beam"  # --beam names the stage
    return opts


def cmd_verify(args) -> int:
    """Compare RTL output with a golden file; print mismatches, a table for several channels, a
    summary; exit 0 (bit-exact), 1 (samples or counters differ) or 2 (bad input)."""
    from .datapath.reference import ReferenceEmulator
    from .formats.report import Report, write_junit
    from .formats.verify import verify

    if args.junit is not None:  # first: every other outcome is written there
        check_output_file(args.junit, "--junit")
    try:
        opts = _verify_args(args)
        rep = verify(args.golden, args.result, args.stage, _selector(args), **opts, reference=ReferenceEmulator)
    except Exception as e:  # an interrupt writes nothing more: the previous report stays
        if args.junit:  # CI reads the report even when the comparison could not run
            kind = "internal-error" if exit_code(e) == EXIT_INTERNAL else "bad-input"
            write_junit(Report(args.golden, args.result), args.junit, error=describe(e), error_type=kind)
        raise
    if args.junit:
        write_junit(rep, args.junit)
    several = len(rep.results) > 1 or os.path.isdir(args.result)
    presentation.print_verify(rep, several, first_sample_given=args.first_sample is not None)
    return rep.exit_code


def cmd_info(args) -> int:
    from .formats.reader import GoldenFile

    if os.path.isdir(args.file):  # a golden suite (`ifproc golden --suite DIR`)
        return host_commands.cmd_suite_info(args.file)
    g = GoldenFile(args.file)
    presentation.print_info_header(args.file, g)
    host_commands.warn_run_set(args.file)
    missed = None if g.coverage is None else host_commands.corners_missed(g.coverage)
    presentation.print_info_tables(g, missed)
    return EXIT_OK
