"""Command-line interface: a thin layer over the library API.

This module parses the arguments, dispatches to a command and turns what goes wrong into one line
and an exit code (docs/errors.md).  The commands are elsewhere: :mod:`ifproc.commands` (config,
fir, export, verify, info: ifproc's library), :mod:`ifproc.host_commands` (run, golden, sweep,
paper: host's), and what they print is :mod:`ifproc.presentation`.

The names the help lists (scenarios, stages, export formats, compressions, sweep requirements)
come from the modules that define them, read when the help is printed or a value is checked, so
that a command starts without loading host, the file formats or warp.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import functools
import os
import signal
import sys
from collections.abc import Callable, Iterable, Sequence

from . import commands, host_commands
from ._version import __version__
from .errors import (  # main's exit codes, EXIT_*, are read from here too
    DEBUG_ENV,
    EXIT_BAD_INPUT,  # noqa: F401
    EXIT_BROKEN_PIPE,  # noqa: F401
    EXIT_INTERNAL,  # noqa: F401
    EXIT_OK,
    EXIT_SIGINT,  # noqa: F401
    EXIT_SIGTERM,  # noqa: F401
    IfprocError,
    complain,
    debug_from_env,
    raise_terminated,
    reported,
)
from .files import signal_handlers


class _Names(Sequence):
    """Names defined in another module, read from it on first use: argparse checks a value against
    them (``choices``) and the help lists them (``%(choices)s``); give the argument a metavar, or
    argparse reads them to build the usage line."""

    def __init__(self, load: Callable[[], Iterable[str]]):
        self._load = load

    @functools.cached_property
    def _names(self) -> tuple[str, ...]:
        return tuple(self._load())

    def __getitem__(self, i):
        return self._names[i]

    def __len__(self) -> int:
        return len(self._names)


class _HelpFormatter(argparse.HelpFormatter):
    """A help text given as a function is made when the help is printed (then %-expanded as any)."""

    def _format_action(self, action):
        if callable(action.help):
            action = copy.copy(action)
            action.help = action.help()
        return super()._format_action(action)


def _sample_stages() -> tuple[str, ...]:
    from .formats.schema import SAMPLE_STAGES

    return SAMPLE_STAGES


def _export_formats() -> tuple[str, ...]:
    from .formats.export import FORMATS

    return ("testbench", *FORMATS, "coe")  # testbench and coe: cmd_export's own branches


def _compressions() -> tuple[str, ...]:
    from .formats.recorder import COMPRESSIONS

    return tuple(COMPRESSIONS)


def _compression_help() -> str:
    from .formats.recorder import DEFAULT_COMPRESSION

    return f"of the MCAP chunks: %(choices)s (default {DEFAULT_COMPRESSION})"


def _taps_help() -> str:
    from .datapath.config import TAP_STAGES

    return (
        f"stage outputs recorded besides the ADC input and the beams: all ({', '.join(TAP_STAGES)}), none, "
        "or some of them separated by commas (default %(default)s)"
    )


STAGE_NAMES = _Names(_sample_stages)
EXPORT_FORMATS = _Names(_export_formats)
COMPRESSION_NAMES = _Names(_compressions)


def _add_scenario(p, default: str, kind: str | None = None) -> None:
    """--scenario NAME|FILE.toml, its help listing the built-in scenarios (of `kind` only, if given)."""
    p.add_argument(
        "--scenario", metavar="NAME|FILE.toml", help=functools.partial(host_commands.scenario_help, default, kind)
    )
    p.set_defaults(default_scenario=default)


def _add_judged(p, out_default: str, out_what: str) -> None:
    """The options of the commands that judge designs on a LEO scenario (sweep, optimize)."""
    p.add_argument("--require", action="append", metavar="NAME=LIMIT", help=host_commands.require_help)
    _add_scenario(p, "default", kind="leo")  # the judge measures null depth (host.sweep.plan)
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
    p.add_argument("--config", metavar="TOML", help="base widths and modes (the swept or searched fields are replaced)")
    p.add_argument("--out", default=out_default, metavar="DIR", help=f"{out_what} (default {out_default})")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the points on this Dask distributed scheduler")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="ifproc",
        description="Bit-exact fixed-point emulator of the ATA IF processor.",
        formatter_class=_HelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"ifproc {__version__}")
    ap.add_argument(
        "--debug", action="store_true", help="show the traceback of an error and warp's messages (also IFPROC_DEBUG=1)"
    )
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    add = functools.partial(sub.add_parser, formatter_class=_HelpFormatter)

    p = add(
        "run",
        help="the main job on a scenario: a LEO nulled in the bit-exact beam output "
        "(table, plot, MCAP); a tone scenario's per-stage report",
    )
    p.add_argument("scenario_pos", nargs="?", metavar="SCENARIO", help="the same as --scenario")
    _add_scenario(p, "default")
    p.add_argument(
        "--out", default="out/run", metavar="DIR", help="results.json, rfi_response.png, run.mcap (default out/run)"
    )
    p.add_argument(
        "--config",
        metavar="TOML",
        help="widths and modes, and [rates] coeff_period_samples if it sets it (optimize's design.toml does);"
        " the topology is the scenario's",
    )
    p.add_argument("--ms", type=float, help="emulated duration in ms (LEO: settle + measurement window)")
    p.add_argument("--seed", type=int, help="stimulus seed (default: the scenario's)")
    p.add_argument("--record-adc", action="store_true", help="also record the ADC input in the MCAP file (large)")
    p.add_argument("--no-record", action="store_true", help="write no MCAP file")
    p.add_argument("--device", default="cpu", help="warp device (cpu, cuda:0)")
    p.add_argument("--json", metavar="PATH", help="also write the figures as JSON (besides DIR/results.json)")
    p.set_defaults(func=host_commands.cmd_run)

    p = add("config", help="print a configuration (the default, or a file's, validated) as TOML")
    p.add_argument(
        "--config", metavar="TOML", help="the configuration file to validate and print (default: the default)"
    )
    p.set_defaults(func=commands.cmd_config)

    p = add("fir", help="report the FIR table's passband ripple, stopband rejection and delay error")
    p.add_argument(
        "--config", metavar="TOML", help="the configuration whose FIR table is reported (default: the default)"
    )
    p.add_argument("--csv", metavar="PATH", help="write the quantized table as CSV")
    p.set_defaults(func=commands.cmd_fir)

    p = add("paper", help="the paper's analysis from host/'s own simulations: PNG figures, CSV, JSON")
    p.add_argument("--out", required=True, metavar="DIR", help="where the figures, CSV and JSON go (created)")
    p.add_argument("--quick", action="store_true", help="shorter time series (a smoke run)")
    p.add_argument(
        "--sidereal", action="store_true", help="track the source sidereally (default: fixed at zenith, the paper's)"
    )
    p.set_defaults(func=host_commands.cmd_paper)

    p = add(
        "sweep",
        help="width and update-rate sweep: pass/fail per point against the paper's requirements, minimum "
        "widths, the lowest update rate (CSV, JSON, PNG; docs/sweep.md)",
    )
    p.add_argument(
        "--param",
        action="append",
        metavar="NAME=VALUES",
        help=host_commands.param_help,
    )
    p.add_argument("--toml", metavar="FILE", help="[sweep.params], [sweep.thresholds], [sweep.scenario] tables")
    _add_judged(
        p, "out/sweep", "points.jsonl (resume log), inputs/ (cached ADC input), sweep.csv, sweep.json, sweep_*.png"
    )
    p.set_defaults(func=host_commands.cmd_sweep)

    p = add(
        "optimize",
        help="the cheapest design (FPGA cost) that meets every requirement, searched jointly over the widths and "
        "the update rate, with a proof of local minimality (design.toml, report.md; docs/sweep.md)",
    )
    p.add_argument("--fields", metavar="NAME,...", help=host_commands.fields_help)
    p.add_argument(
        "--min-rate-hz", type=int, default=1000, metavar="HZ", help="the lowest update rate tried (default 1000)"
    )
    p.add_argument("--target", default="xilinx-dsp48e2", metavar="NAME", help=host_commands.target_help)
    p.add_argument(
        "--curve-steps",
        type=int,
        default=0,
        metavar="K",
        help="evaluate K ladder steps above each chosen value for the report's margin curves (default 0: "
        "the curves show what the search evaluated)",
    )
    _add_judged(
        p, "out/optimize", "design.toml, optimize.json, report.md, margins.png and the sweep's store (a rerun resumes)"
    )
    p.set_defaults(func=host_commands.cmd_optimize)

    p = add("golden", help="record a golden-vector MCAP file (inputs, register traffic, stage outputs)")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--out", metavar="FILE.mcap", help="the golden file to write (replaced when complete)")
    where.add_argument(
        "--suite",
        metavar="DIR",
        help="write the golden suite instead: corners and every mode at every point (docs/mcap.md)",
    )
    p.add_argument("--force", action="store_true", help="with --suite: replace an existing suite directory")
    _add_scenario(p, "rtl")
    p.add_argument(
        "--config",
        metavar="TOML",
        help="widths and modes, and [rates] coeff_period_samples if it sets it (optimize's design.toml does);"
        " the topology is the scenario's",
    )
    p.add_argument("--taps", default="none", metavar="all|none|STAGE,...", help=_taps_help)
    p.add_argument("--compression", choices=COMPRESSION_NAMES, metavar="METHOD", help=_compression_help)
    p.add_argument("--ms", type=float, help="emulated duration in ms (default: the scenario's)")
    p.add_argument("--seed", type=int, help="stimulus seed (default: the scenario's)")
    p.add_argument("--device", default="cpu", help="warp device (cpu, cuda:0)")
    p.set_defaults(func=host_commands.cmd_golden)

    p = add("export", help="export a golden file for HDL testbenches: a testbench directory, or files (--format)")
    p.add_argument("golden", metavar="GOLDEN.mcap")
    p.add_argument(
        "--format",
        required=True,
        choices=EXPORT_FORMATS,
        metavar="FORMAT",
        help="%(choices)s; testbench: everything an RTL testbench reads, with manifest.json (docs/rtl.md)",
    )
    p.add_argument(
        "--stage",
        choices=STAGE_NAMES,
        metavar="STAGE",
        help="%(choices)s; needed for hex, csv, sigmf (not for coe, testbench)",
    )
    p.add_argument("--path", metavar="A/POL/T/B", help="one path (adc: A/POL/T); default all")
    p.add_argument("--beam", metavar="POL/T/B", help="one beam; default all")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="the directory to write (testbench: the directory itself)"
    )
    p.add_argument("--force", action="store_true", help="testbench: replace a non-empty DIR")
    p.add_argument("--archive", action="store_true", help="sigmf: one .sigmf archive per channel (a tar of the pair)")
    p.set_defaults(func=commands.cmd_export)

    p = add("verify", help="compare RTL output (hex, MCAP or a directory) with a golden file, bit for bit")
    p.add_argument("golden", metavar="GOLDEN", help="a golden MCAP file, or a testbench directory (export)")
    p.add_argument(
        "result",
        metavar="RESULT",
        help="hex as `export --format hex` writes it, MCAP, or a directory laid out as the testbench export",
    )
    p.add_argument(
        "--stage", choices=STAGE_NAMES, metavar="STAGE", help="%(choices)s; needed for hex; default every stage"
    )
    p.add_argument("--path", metavar="A/POL/T/B", help="compare one path only (adc: A/POL/T); default every one")
    p.add_argument("--beam", metavar="POL/T/B", help="compare one beam only; default every one")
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
    p.add_argument(
        "--allow-extra",
        action="store_true",
        help="a directory RESULT: ignore (and note) channel files that the golden side has no channel for",
    )
    p.add_argument(
        "--complete",
        action="store_true",
        help="a directory RESULT must hold every stage the golden records and saturation.json: a missing"
        " one fails (default: noted, not compared)",
    )
    p.add_argument("--junit", metavar="FILE", help="also write the outcome as JUnit XML (one test case per channel)")
    p.set_defaults(func=commands.cmd_verify)

    p = add("info", help="channels, message counts, time span, configuration of a golden file (or a suite)")
    p.add_argument(
        "file", metavar="FILE.mcap|SUITE_DIR", help="a golden or run MCAP file, or a suite directory (golden --suite)"
    )
    p.set_defaults(func=commands.cmd_info)
    return ap


def _refuse_blank_paths(args) -> None:
    """An empty path option would mean the current directory (paper, sweep and export wrote
    there): refuse it, naming the flag."""
    names = {"scenario_pos": "SCENARIO", "file": "FILE", "golden": "GOLDEN", "result": "RESULT", "suite": "--suite"}
    for dest in ("out", "json", "csv", "junit", "config", "toml", "scenario", *names):
        value = getattr(args, dest, None)
        if isinstance(value, str) and not value.strip():
            flag = names.get(dest, f"--{dest}")
            raise IfprocError(f"{flag} {value!r}: empty; give a {'name or ' if 'scenario' in dest else ''}path")


def main(argv: list[str] | None = None) -> int:
    # First thing: start-up is covered too (ifproc._entry covers the imports before this).  A
    # signal the parent ignores (a shell's `&` ignores SIGINT) stays ignored.
    with signal_handlers({signal.SIGTERM: raise_terminated, signal.SIGINT: signal.default_int_handler}):
        try:
            return _main(argv)
        except KeyboardInterrupt as e:  # while the parser is built: nothing started yet
            return complain("ifproc", e)


def _main(argv: list[str] | None) -> int:
    # host/ does many small dense solves: OpenBLAS threads only contend for the cores (measured 100x
    # slower null weights with the other core busy).  Before numpy loads; a user's setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    ap = _parser()
    args = ap.parse_args(argv)
    if not args.command:
        ap.print_help()
        return EXIT_OK
    debug = args.debug or debug_from_env()
    with _debug_environ() if args.debug else contextlib.nullcontext():
        return _dispatch(args, debug)


@contextlib.contextmanager
def _debug_environ():
    """IFPROC_DEBUG=1 while the command runs: warp's messages appear too (ifproc.datapath._warp reads
    it when warp starts), in this process and in the workers it starts."""
    before = os.environ.get(DEBUG_ENV)
    os.environ[DEBUG_ENV] = "1"
    try:
        yield
    finally:
        if before is None:
            del os.environ[DEBUG_ENV]
        else:
            os.environ[DEBUG_ENV] = before


def _dispatch(args, debug: bool) -> int:
    """Run the command; an error becomes one line and its exit code (a traceback with `debug`)."""

    def command() -> int:
        _refuse_blank_paths(args)
        return args.func(args)

    return reported(f"ifproc {args.command}", command, debug)


if __name__ == "__main__":
    sys.exit(main())
