"""What the commands print: the FIR report and CSV, `info`'s tables, `verify`'s table and summary,
`export`'s testbench summary.

Every function takes what the library returned and formats it; none reads a file or decides an
exit code.  Stage names and their order are the datapath's (:data:`ifproc.datapath.config.STAGES`,
:data:`ifproc.formats.schema.SAMPLE_STAGES`).  Imported by the command modules, it loads nothing
at import beyond the standard library.
"""

from __future__ import annotations

from ._version import __version__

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
TIE_KEYS = tuple(COVERAGE_COLUMNS)[:4]  # the suite's table: ties by parity of q and sign of v


def print_fir_report(rep: dict) -> None:
    """`fir`'s figures of merit (ifproc.datapath.fir_design.table_report), one per line."""
    for k, v in rep.items():
        print(f"{k:<28} {v:.6g}" if isinstance(v, float) else f"{k:<28} {v}")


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


def testbench_summary(tb) -> str:
    """One line on an exported testbench directory (ifproc.formats.testbench.write_testbench's result)."""
    from .formats.tbdir import MANIFEST

    c = tb.manifest["counts"]
    return (
        f"wrote {tb.out_dir}/ ({len(tb.manifest['files'])} files, {MANIFEST}): stages "
        f"{', '.join(tb.manifest['stages'])}; {c['streams']} streams x {c['input_samples_per_stream']} input "
        f"samples, {c['paths']} paths, {c['beams']} beams x {c['output_samples']} output samples from n = "
        f"{c['first_output_sample']}; {c['delay_loads']} delay and {c['coeff_loads']} coefficient loads"
        + ("" if tb.manifest["complete"] else "; golden file INCOMPLETE")
    )


def print_verify(rep, several: bool, first_sample_given: bool) -> None:
    """`verify`'s mismatches, its table of channels (`several`), notes, latencies and summary line
    (`first_sample_given`: --first-sample was, which puts the sample range in the summary)."""
    for m in rep.first:
        print(f"MISMATCH {m.describe()}")
    if several:
        print(f"  {'stage':<10} {'channel':<14} {'samples':>9}  result")
        for r in rep.results:
            print(f"  {r.ident.stage:<10} {r.ident.selector:<14} {r.compared:>9}  {r.summary()}")
        for c in rep.saturation:
            print(f"  {'saturation':<10} {c.stage:<14} {c.counters:>9}  {c.summary()}")
        for p in rep.extra:
            print(f"  {'extra':<10} {'':<14} {'':>9}  {rep.extra_summary(p)}")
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
    print(verify_summary(rep, several, first_sample_given))


def verify_summary(rep, several: bool, first_sample_given: bool) -> str:
    """`verify`'s last line: what was compared and the verdict."""
    from .formats.schema import SAMPLE_STAGES

    n = len(rep.results)
    stages = sorted({r.ident.stage for r in rep.results}, key=SAMPLE_STAGES.index)
    what = f"stage{'s' if len(stages) > 1 else ''} {', '.join(stages)}, {n} channel{'s' if n != 1 else ''}"
    r0 = rep.results[0] if rep.results else None
    if not several and r0 is not None and r0.compared and (r0.latency is not None or r0.partial or first_sample_given):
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
        return f"verify: {what}: {rep.compared} samples bit-exact{sat}"
    by = {s: sum(r.status == s for r in rep.results) for s in ("pass", "fail", "error")}
    shown = f" (first {len(rep.first)} shown)" if rep.mismatches > len(rep.first) else ""
    tally = f" [{by['pass']} bit-exact, {by['fail']} differ, {by['error']} error]" if several else ""
    lost = [r for r in rep.results if r.latency_searched is not None and r.latency is None]
    said = [f"{rep.mismatches} of {rep.compared} samples differ{shown}"] if rep.compared or not lost else []
    if by["error"] and not rep.compared:  # not '0 of 0 samples differ': nothing could be compared
        said = [f"no channel could be compared ({by['error']} ERROR rows above)"]
    if rep.extra:
        n = len(rep.extra)
        said.append(
            f"{n} file{'s are' if n > 1 else ' is'} no golden channel's (ERROR above; --allow-extra ignores them)"
        )
    if lost:  # --find-latency found no offset: those channels were not compared at all
        said.append(
            f"{len(lost)} channel{'s match' if len(lost) > 1 else ' matches'} at no offset in "
            f"[0, {lost[0].latency_searched}] words (--find-latency), not compared"
        )
    return f"verify: {what}: {'; '.join(said)}{tally}{sat}"


def print_info_header(path: str, g) -> None:
    """`info`'s first two lines: the format, the software, the completeness, the stages of golden file `g`."""
    meta = g.metadata["ifproc-golden"]
    print(
        f"{path}: ifproc-golden format version {meta['format_version']}, written by "
        f"{meta.get('software', '(software not recorded)')} "
        f"(warp {meta.get('warp')}), compression {meta.get('compression')}"
    )
    print(
        f"  {'complete' if g.complete else f'INCOMPLETE ({g.stop_reason})'}; scenario seed {meta.get('seed')}; "
        f"stages {', '.join(g.stages)}; reset at output sample {g.start_sample} (start_sample)"
        + (f"; run id {meta['run_id']}" if meta.get("run_id") else "")
    )


def print_info_tables(g, corners_missed: list[str] | None) -> None:
    """`info`'s time span, channel table, coverage table and configuration of golden file `g`;
    `corners_missed`: the coverage's unreached corners (None: no verdict, host is missing)."""
    times = [c for c in g.channels.values() if c.first_time_ns is not None]
    if times:
        origin = g.time_origin_ns
        t0, t1 = min(c.first_time_ns for c in times) - origin, max(c.last_time_ns for c in times) - origin
        utc = f"; log_time = UTC {g.time_origin_utc} + emulated time" if origin else ""
        print(f"  emulated time {t0} ns .. {t1} ns (first and last message{utc})")
    print(f"  {'channel':<28} {'kind':<8} {'format':<8} {'messages':>8} {'samples':>9} {'first':>7}")
    for c in g.channels.values():
        fmt = f"s{c.bits}.{c.frac}" if c.ident is not None else "json"
        samples = str(c.samples) if c.ident is not None else "-"
        first = str(c.first_sample) if c.first_sample is not None else "-"
        print(f"  {c.topic:<28} {c.kind:<8} {fmt:<8} {c.messages:>8} {samples:>9} {first:>7}")
    print_coverage(g.coverage, corners_missed)
    print("  configuration (attachment config.toml):")
    for line in g.config.to_toml().splitlines():
        print(f"    {line}")


def print_coverage(cov: dict | None, corners_missed: list[str] | None) -> None:
    """The ifproc-golden-coverage record as a table (events per requantization point and kind),
    then the verdict on `corners_missed` (None: the table stands without it)."""
    if cov is None:
        print(
            '  coverage: not measured (recorded without traffic = "corners"; host.vectors.coverage.measure counts it)'
        )
        return
    from .datapath.config import STAGES

    print("  coverage (measured by the reference model while recording; docs/mcap.md, Coverage):")
    print(f"    {'point':<8} {'bits':>4} {'values':>8} " + " ".join(f"{h:>7}" for h in COVERAGE_COLUMNS.values()))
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
    if "round_visible" in d:  # files recorded before ifproc 0.2 do not count them
        print(
            f"    delay accumulator bugs visible at: {d['round_visible']} samples (rounded), {d['shift_visible']} "
            f"(rate_shift - 1), {d['sign_visible']} (rate sign lost)"
        )
    print(
        f"    coefficients: {co['loads']} loads ({co['loads_zero_slope']} with a zero slope), {co['epochs']} epochs "
        f"({co['epochs_distinct']} with pairwise distinct loads), {co['path_epochs_skipped']} path-epochs skipped"
    )
    loads = (
        f" ({t['reset_delay_loads']} delay, {t['reset_coeff_loads']} coefficient loads on it)"
        if "reset_delay_loads" in t
        else ""
    )
    print(
        f"    topology: {t['tunings']} tunings, {t['beam_subsets']} beam subsets, start_sample {t['start_sample']}"
        f"{loads}; outputs [{o['first']}, {o['end']}) of {o['paths']} paths, {o['beams']} beams"
    )
    if corners_missed is not None:
        print("    every corner is reached" if not corners_missed else f"    not reached: {', '.join(corners_missed)}")


def print_suite(path: str, suite: dict) -> None:
    """`info SUITE_DIR`: the files of a golden suite (suite.json) and its union coverage: per point,
    the tie kinds and saturations reached under each quantization and overflow mode."""
    from .datapath.config import STAGES

    files = suite["files"]
    total = sum(f["bytes"] for f in files)
    print(f"{path}: ifproc golden suite, {len(files)} files, {total / 1e6:.2f} MB (docs/mcap.md, The golden suite)")
    print(f"  {'file':<14} {'outputs':>7} {'paths':>5} {'n0':>5}  modes fir / coeff / product / beam")
    for f in files:
        modes = " / ".join(f"{q}/{o}" for q, o in (f["modes"][s] for s in STAGES))
        print(f"  {f['file']:<14} {f['output_samples']:>7} {f['paths']:>5} {f['start_sample']:>5}  {modes}")
    cov = suite["coverage"]
    print("  coverage over the suite (measured by the reference model; ties t+even t+odd t-even t-odd, sat_lo sat_hi):")
    for s in STAGES:
        for kind, keys in (("quantization", TIE_KEYS), ("overflow", ("sat_low", "sat_high"))):
            cells = ", ".join(
                f"{mode} {' '.join(str(c[k]) for k in keys)}" for mode, c in sorted(cov["modes"][s][kind].items())
            )
            print(f"    {s:<8} {kind:<12} {cells}")
    d, r = cov["delay"], cov["reset"]
    print(
        f"    delay accumulator bugs visible at: {d['round_visible']} samples (rounded), {d['shift_visible']} "
        f"(rate_shift - 1), {d['sign_visible']} (rate sign lost)"
    )
    print(f"    reset: {r['off_zero']} files off n0 = 0, {r['loads_at_reset']} with delay and coefficient loads on n0")
    gaps = suite["not_reached"]
    print("    every mode reached at every point" if not gaps else f"    not reached: {', '.join(gaps)}")
