"""The commands over host (run, golden, sweep, paper), the help texts that name host's things, and
`info`'s two look-ups in host.

The only module of ifproc that imports ``host`` (the geometry, scenarios and analysis, which use
numpy), and only inside its functions: the command line starts without numpy, and a command that
needs host and cannot import it says so in one line.  Each ``cmd_NAME(args)`` returns the exit
code (:mod:`ifproc.errors`).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys

from . import presentation
from .errors import EXIT_NEGATIVE, EXIT_OK, EXIT_SIGINT, EXIT_SIGTERM, IfprocError, Terminated
from .files import check_output_dir, check_output_file, signal_handlers, write_text_atomic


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


def _scenario_config(path: str | None, sc):
    """run's and golden's --config: its widths and modes, and the scenario `sc` with the file's update
    period if it sets one (``ifproc optimize``'s design.toml does).  The scenario sets the topology,
    so a file that changes it (from the defaults `ifproc config` prints) is refused rather than
    silently overridden, as is what the scenario cannot run (a LEO scenario's ADC wider than its
    simulator's codes), naming the file.  Returns (Config or None, scenario)."""
    from .datapath.config import Config, read_toml

    if path is None:
        return None, sc
    cfg = Config.from_toml(path)
    if cfg.topology != Config().topology:
        raise IfprocError(f"--config {path}: [topology] is set by the scenario, not by --config; remove it")
    period = read_toml(path).get("rates", {}).get("coeff_period_samples")
    if period is not None:
        import host.scenario

        try:
            sc = host.scenario.replace(sc, coeff_period_samples=period)
        except host.scenario.ScenarioError as e:
            raise IfprocError(f"--config {path}: rates.coeff_period_samples: {e}") from None
    sc.configure(cfg, source=f"--config {path}")  # what the scenario cannot run (a LEO ADC wider than its codes)
    return cfg, sc


def scenario_help(default: str, kind: str | None = None) -> str:
    """--scenario's help: the built-in scenarios (host/scenarios/) by kind, or those of `kind` only."""
    try:
        from host.scenario import KINDS, builtin_names, load_scenario
    except ImportError as e:  # host/ needs numpy: files only, and why
        return f"a TOML file with a [scenario] table (the built-in scenarios need the host package: {e})"
    kind_of = {name: load_scenario(name).kind for name in builtin_names()}
    listed = "; ".join(
        f"{k}: {', '.join(n for n, nk in kind_of.items() if nk == k)}" for k in KINDS if kind in (None, k)
    )
    return f"a built-in scenario ({listed}) or a TOML file with a [scenario] table (host.scenario); default: {default}"


def require_help() -> str:
    """sweep --require's help: the requirements and their default limits (host.sweep.judge.REQUIREMENTS)."""
    try:
        from host.sweep.judge import REQUIREMENTS
    except ImportError as e:  # host/ needs numpy
        return f"a limit over the default requirements (listed with the host package: {e}); LIMIT 'off' drops one"
    on = ", ".join(f"{name}={r.default:g}" for name, r in REQUIREMENTS.items() if r.default is not None)
    off = ", ".join(name for name, r in REQUIREMENTS.items() if r.default is None)
    return f"limits over the defaults {on} (off by default: {off}); LIMIT 'off' drops one"


def param_help() -> str:
    """sweep --param's help: every sweepable name with its valid values (host.sweep.params.PARAMS)."""
    how = (
        "e.g. coeff.reg_bits=8:18:2 (inclusive), fir.n_phases=8,16,32, fir.out.quantization=TRN,RND_CONV or "
        "rates.coeff_rate_hz=500,1000,2000; repeat for a grid"
    )
    try:
        from host.sweep.params import PARAMS
    except ImportError as e:  # host/ needs numpy
        return f"{how} (the names are listed with the host package: {e})"
    return f"{how}. Names and values: " + "; ".join(f"{n} {p.domain.text(p.unit)}" for n, p in PARAMS.items())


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
    from .datapath._warp import warp_device  # warp loads after the scenario is checked

    warp_device(args.device)  # refused now, not after the simulation
    base, sc = _scenario_config(args.config, sc)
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
    return EXIT_OK


def cmd_paper(args) -> int:
    from host.paper.report import main as paper_main

    check_output_dir(args.out, "--out")
    paper_main(args.out, quick=args.quick, sidereal=args.sidereal)
    print(f"wrote the paper's figures, tables and numbers to {args.out}")
    return EXIT_OK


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
    if args.toml:  # the file's limits checked where an error can name the file
        sw.parse_thresholds(spec["thresholds"], where=f"{args.toml}: sweep.thresholds.")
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
            scenario_name=args.scenario or args.default_scenario,
            config_path=args.config,
            antennas=pick("antennas", "antennas"),
            pols=pick("pols", "pols"),
            ms=pick("ms", "ms"),
            seeds=1 if pick("seeds", "seeds") is None else pick("seeds", "seeds"),
            workers=args.workers,
            scheduler=args.scheduler,
        )
    except sw.Interrupted as e:
        return _interrupted("sweep", e, f"finished points are in {args.out}/points.jsonl")
    return EXIT_OK


def _interrupted(command: str, e, kept: str) -> int:
    """A sweep or an optimization stopped by a signal: one line, and the signal's exit code."""
    print(
        f"ifproc {command}: interrupted ({e.signal_name}): every worker stopped; {kept}, the same command resumes",
        file=sys.stderr,
    )
    return EXIT_SIGINT if e.signal_name == "SIGINT" else EXIT_SIGTERM


def fields_help() -> str:
    """optimize --fields' help: the fields searched and their floors (host.sweep.optimize.FLOORS)."""
    try:
        from host.sweep.optimize import FLOORS
    except ImportError as e:  # host/ needs numpy
        return f"the fields searched (listed with the host package: {e})"
    return "the fields searched, comma-separated (default all): " + ", ".join(
        f"{n} (>= {v})" for n, v in FLOORS.items()
    )


def target_help() -> str:
    """optimize --target's help: the FPGA families of the cost model (host.sweep.cost.TARGETS)."""
    try:
        from host.sweep.cost import TARGETS
    except ImportError as e:  # host/ needs numpy
        return f"the FPGA family of the cost (listed with the host package: {e})"
    return "the FPGA family of the cost: " + ", ".join(TARGETS) + " (default xilinx-dsp48e2; docs/cost.md)"


def cmd_optimize(args) -> int:
    """The cheapest design meeting every requirement (host.sweep.optimize), with its proof and report."""
    try:
        from host import sweep as sw
        from host.sweep.optimize import optimize
    except ImportError as e:  # host/ needs numpy and matplotlib (installed with ifproc)
        raise IfprocError(f"ifproc optimize needs the host package ({e})") from None
    fields = [f.strip() for f in args.fields.split(",")] if args.fields else None
    if fields is not None and not all(fields):
        raise IfprocError(f"--fields {args.fields!r}: an empty name")
    try:
        optimize(
            fields,
            out_dir=args.out,
            thresholds=sw.require_items(args.require or []),
            scenario_name=args.scenario or args.default_scenario,
            config_path=args.config,
            antennas=args.antennas,
            pols=args.pols,
            ms=args.ms,
            seeds=1 if args.seeds is None else args.seeds,
            min_rate_hz=args.min_rate_hz,
            target=args.target,
            workers=args.workers,
            scheduler=args.scheduler,
            curve_steps=args.curve_steps,
        )
    except sw.Interrupted as e:
        return _interrupted("optimize", e, f"the designs evaluated are in {args.out}/points.jsonl")
    return EXIT_OK


def cmd_golden(args) -> int:
    from .datapath.config import TAP_STAGES
    from .formats.recorder import DEFAULT_COMPRESSION

    if args.suite is not None:
        return _golden_suite(args)
    if args.force:
        raise IfprocError("--force: only with --suite (--out replaces its file when the new one is complete)")
    sc = _scenario(args, "golden")
    from host.vectors.golden import run_golden

    base, sc = _scenario_config(args.config, sc)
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
            compression=args.compression or DEFAULT_COMPRESSION,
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
    return EXIT_OK


def _golden_suite(args) -> int:
    """`golden --suite DIR`: every suite file with every tap, then suite.json; the scenario flags do not apply."""
    given = [f for f in ("scenario", "config", "ms", "seed") if getattr(args, f, None) is not None]
    if given or args.taps != "none":
        flag = f"--{given[0]}" if given else "--taps"
        raise IfprocError(f"{flag}: not with --suite (the suite fixes its scenarios, configurations and taps)")
    _host("golden")
    from host.vectors.suite import write_suite

    def progress(name, run) -> None:
        print(
            f"  {name}.mcap: {run.output_samples} output samples, "
            f"{os.path.getsize(run.path) / 1e6:.2f} MB, {run.seconds:.2f} s"
        )

    data = write_suite(args.suite, progress=progress, force=args.force)
    total = sum(f["bytes"] for f in data["files"])
    gaps = data["not_reached"]
    print(
        f"wrote {args.suite}: {len(data['files'])} files, {total / 1e6:.2f} MB in {data['seconds']:.1f} s; "
        + ("every mode reached at every point" if not gaps else f"not reached: {', '.join(gaps)}")
    )
    return EXIT_OK


def cmd_suite_info(path: str) -> int:
    """`info SUITE_DIR`: the suite's files and its union coverage (suite.json)."""
    _host("info")
    from host.vectors.suite import read_suite

    presentation.print_suite(path, read_suite(path))
    return EXIT_OK


def warn_run_set(path: str) -> None:
    """`info`: warn when `path` is the run.mcap of an `ifproc run` directory whose other files are of another run."""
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


def corners_missed(coverage: dict) -> list[str] | None:
    """`info`: the corners a golden file's coverage record does not reach (None: host is missing)."""
    try:
        from host.vectors.coverage import missing
    except ImportError:  # host/ needs numpy: the table stands without the verdict
        return None
    return missing(coverage)
