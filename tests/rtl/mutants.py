"""Mutation testing of the reference RTL: the catalogue of injected bugs and the command that runs it.

Every bug is a compile-time define ``IFPROC_INJECT_<NAME>`` in rtl/*.sv.  :data:`CATALOGUE` names
its class and the golden-suite file (fixtures/golden/suite, ``ifproc golden --suite``) that
catches it; tests/rtl/test_mutants.py proves in ``make test`` that every mutant is caught there
with a first line naming stage, path, sample and corner (~2 s each under Icarus), and
``make mutants`` (this file as a command) runs every mutant on every suite file and writes the
table into docs/rtl.md:

    python tests/rtl/mutants.py [--table docs/rtl.md] [--only NAME,...] [--out out/mutants]
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SUITE_DIR = ROOT / "fixtures" / "golden" / "suite"
RTL_DIR = ROOT / "rtl"
SUITE_ORDER = ("modes_0", "modes_1", "modes_2", "modes_3", "modes_4", "modes_5", "modes_6", "corners")
TABLE_BEGIN = "<!-- mutants: begin (written by `make mutants`) -->"
TABLE_END = "<!-- mutants: end -->"


@dataclass(frozen=True)
class Mutant:
    """One injected bug: its define's NAME, its class, what it does, the suite file that catches it
    and words that the first line of `ifproc verify`'s report on that file holds (what names the bug)."""

    name: str
    bug_class: str
    what: str
    caught_by: str
    named: str

    @property
    def define(self) -> str:
        return f"IFPROC_INJECT_{self.name}"


CATALOGUE = (
    Mutant(
        "TRN_ROUNDS", "quantization mode", "TRN rounds half up", "modes_0", "gives where the configuration says TRN"
    ),
    Mutant(
        "TRN_ZERO_FLOORS",
        "quantization mode",
        "TRN_ZERO floors negative values",
        "modes_1",
        "gives where the configuration says TRN_ZERO",
    ),
    Mutant("RND_TIES_DOWN", "quantization mode", "RND's ties go down", "modes_0", "a tie"),
    Mutant("RND_ZERO_TIES_SIGN", "quantization mode", "RND_ZERO's ties away from zero", "modes_1", "a tie"),
    Mutant("RND_INF_TIES_SIGN", "quantization mode", "RND_INF's ties toward zero", "modes_0", "a tie"),
    Mutant("RND_MIN_INF_TIES_UP", "quantization mode", "RND_MIN_INF's ties go up", "modes_1", "a tie"),
    Mutant("RND_CONV_TIES_ODD", "quantization mode", "RND_CONV's ties to odd", "modes_0", "a tie"),
    Mutant(
        "COEFF_RND",
        "quantization mode",
        "the coefficient rounds RND where RND_CONV",
        "modes_4",
        "what quantization mode RND",
    ),
    Mutant(
        "SAT_SYM_LOW", "overflow mode", "SAT_SYM's low bound -2^(B-1), not -hi", "modes_0", "the most negative code"
    ),
    Mutant(
        "SAT_ZERO_CLAMPS",
        "overflow mode",
        "SAT_ZERO clamps as SAT",
        "modes_0",
        "what overflow mode SAT or SAT_SYM gives where the configuration says SAT_ZERO",
    ),
    Mutant(
        "WRAP_SATURATES",
        "overflow mode",
        "WRAP clamps as SAT",
        "modes_0",
        "what overflow mode SAT gives where the configuration says WRAP",
    ),
    Mutant(
        "OVF_CODES_DOCS",
        "overflow mode",
        "overflow codes numbered SAT, SAT_SYM, SAT_ZERO, WRAP",
        "modes_0",
        "a DUT that numbers SAT_ZERO and SAT_SYM the other way round swaps them",
    ),
    Mutant(
        "PRODUCT_WRAP",
        "overflow mode",
        "the product wraps where SAT",
        "modes_3",
        "what overflow mode WRAP gives where the configuration says SAT",
    ),
    Mutant(
        "WRAP_UNCOUNTED",
        "saturation counter",
        "WRAP's events not counted",
        "modes_0",
        "guess: WRAP's events not counted",
    ),
    Mutant(
        "SAT_SYM_MIN_UNCOUNTED",
        "saturation counter",
        "SAT_SYM's most negative code not counted",
        "modes_0",
        "guess: leaves out SAT_SYM's most negative code",
    ),
    Mutant(
        "SAT_COUNT_PER_SAMPLE",
        "saturation counter",
        "one event per sample, not per component",
        "modes_0",
        "guess: counts samples with an event, not components",
    ),
    Mutant(
        "COEFF_SAT_UNCOUNTED",
        "saturation counter",
        "the coefficient's events never counted",
        "modes_0",
        "guess: counts nothing",
    ),
    Mutant(
        "DELAY_ROUNDED",
        "delay accumulator",
        "tau rounded, not floored",
        "modes_1",
        "the delay rounded instead of floored",
    ),
    Mutant(
        "RATE_SHIFT_OFF_BY_ONE",
        "delay accumulator",
        "tau1 aligned with rate_shift - 1",
        "modes_1",
        "tau1 aligned with rate_shift - 1",
    ),
    Mutant("RATE_SIGN_LOST", "delay accumulator", "abs(tau1) for tau1", "modes_1", "tau1's sign lost"),
    Mutant(
        "DELAY_TACC_CARRIED",
        "delay accumulator",
        "the accumulator's low part kept across loads",
        "modes_1",
        "the accumulator's low part carried across the load",  # stage resampler: tau differs after a load
    ),
    Mutant(
        "POSITION_TIES_DOWN",
        "resampler position",
        "position ties rounded down",
        "modes_0",
        "the position tie rounded down",
    ),
    Mutant("PHASE_MIRRORED", "FIR table", "row n_phases - 1 - phase", "modes_0", "the table row mirrored"),
    Mutant("TAPS_REVERSED", "FIR table", "taps in reverse order", "modes_0", "the taps reversed"),
    Mutant(
        "TAP_OFFSET_LATE",
        "FIR window",
        "the window one input sample late",
        "modes_0",
        "the FIR window one input sample late",
    ),
    Mutant("ADC_IQ_SWAPPED", "FIR window", "I and Q of the input swapped", "modes_0", "I and Q swapped"),
    Mutant(
        "EPOCH_NO_RESTART",
        "coefficient epoch",
        "an epoch without a load keeps accumulating",
        "modes_0",
        "the accumulator not restarted",
    ),
    Mutant(
        "COEFF_SLOPE_LATE",
        "coefficient slope",
        "the slope starts one sample late",
        "modes_0",
        "the slope one sample late",
    ),
    Mutant("COEFF_SLOPES_SWAPPED", "coefficient slope", "a accumulates b1, b a1", "modes_0", "a1 and b1 swapped"),
    Mutant(
        "CMUL_CONJUGATE",
        "complex multiply",
        "y times the conjugate coefficient",
        "modes_0",
        "y times the conjugate coefficient",
    ),
    Mutant("CMUL_IQ_SWAPPED", "complex multiply", "the product's I and Q swapped", "modes_0", "I and Q swapped"),
    Mutant(
        "LOAD_AT_RESET_DROPPED",
        "reset",
        "a load on the reset sample n0 ignored",
        "modes_0",
        "not in force (tau = 0, the reset's register)",
    ),
    Mutant(
        "PARTIAL_EPOCH_T0",
        "reset",
        "t(n0) = 0 after a reset off an epoch boundary",
        "modes_1",
        "a coefficient epoch starts",
    ),
    Mutant("BEAM_SUBSET_OVERRUN", "beam subset", "a beam sums one path past its subset", "modes_0", "summed too"),
    Mutant(
        "TUNING_SWAPPED",
        "tuning selection",
        "a path reads the other tuning's stream",
        "modes_0",
        "the input of the other tuning",
    ),
)


# The mutants the VHDL twin carries too (generics of rtl/vhdl/ifproc_top.vhd): one of each kind the
# RTL-kit issue names (rounding mode, overflow mode and its codes, slope timing, position tie).
VHDL_MUTANTS = (
    "COEFF_RND",
    "RND_CONV_TIES_ODD",
    "OVF_CODES_DOCS",
    "SAT_SYM_LOW",
    "COEFF_SLOPE_LATE",
    "POSITION_TIES_DOWN",
)


def testbench_dir(name: str, root: str) -> str:
    """Suite file `name` exported as a testbench directory under `root` (once)."""
    from ifproc.formats.reader import GoldenFile
    from ifproc.formats.testbench import write_testbench

    out = os.path.join(root, name)
    if not os.path.isdir(out):
        os.makedirs(root, exist_ok=True)
        write_testbench(GoldenFile(str(SUITE_DIR / f"{name}.mcap")), out)
    return out


def run_mutant(m: Mutant, tb_dir: str, out_dir: str, sim: str = "icarus") -> tuple[bool, str]:
    """Build the reference RTL with the mutant's define, run the kit on `tb_dir` and verify its output.

    `sim` ``"ghdl"`` builds the VHDL twin (rtl/vhdl), where the define is a top-level generic; it
    carries the mutants of :data:`VHDL_MUTANTS` only.

    Returns
    -------
    tuple of (bool, str)
        Whether the suite file caught it, and the first line of `ifproc verify`'s report (the first
        mismatch, or the first differing saturation counter, or the kit's first error).
    """
    from ifproc import ReferenceEmulator
    from ifproc.formats.verify import verify
    from ifproc.testbench.runner import run

    rtl = RTL_DIR / "vhdl" if sim == "ghdl" else RTL_DIR
    rep = run(tb_dir, out_dir, str(rtl), defines={m.define: 1}, sim=sim)
    if rep.ok:
        return False, ""
    if rep.errors and not any(v["mismatches"] for v in rep.stages.values()):
        return True, f"ERROR {rep.errors[0]}"
    v = verify(tb_dir, out_dir, max_report=1, reference=ReferenceEmulator)
    if v.first:
        return True, f"MISMATCH {v.first[0].describe()}"
    sat = next((c for c in v.saturation if c.status != "pass"), None)
    return True, f"SATURATION {sat.stage}: {sat.summary()}" if sat else f"ERROR {rep.errors[0]}"


def _short(line: str, out_dir: str) -> str:
    """The line without the build machine's paths (docs/rtl.md)."""
    return re.sub(r" \([^()]*" + re.escape(out_dir) + r"[^()]*\)", "", line)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", help="write the table between the markers of this Markdown file (docs/rtl.md)")
    ap.add_argument("--only", help="NAME,... of the mutants to run (default all)")
    ap.add_argument("--files", default=",".join(SUITE_ORDER), help="suite files to run each mutant on, in order")
    ap.add_argument("--out", default=None, help="work directory (default a temporary one)")
    args = ap.parse_args(argv)
    only = set(args.only.split(",")) if args.only else None
    mutants = [m for m in CATALOGUE if only is None or m.name in only]
    files = args.files.split(",")
    work = args.out or tempfile.mkdtemp(prefix="ifproc-mutants-")
    rows, t0, wrong = [], time.perf_counter(), []
    for m in mutants:
        caught, first, first_file = [], "", ""
        for f in files:
            tb = testbench_dir(f, os.path.join(work, "tb"))
            out = os.path.join(work, "out", m.name, f)
            hit, line = run_mutant(m, tb, out)
            if hit:
                caught.append(f)
                if f == m.caught_by or not first:
                    first, first_file = _short(line, out), f
        if m.caught_by not in caught:
            wrong.append(f"{m.name}: the catalogue names {m.caught_by}, caught by {', '.join(caught) or 'none'}")
        elif m.named not in first:
            wrong.append(f"{m.name}: the first line on {m.caught_by} does not say {m.named!r}: {first}")
        rows.append((m, caught, first_file, first))
        print(f"{m.name}: caught by {', '.join(caught) or 'NONE'}", flush=True)
    table = [
        "| mutant (`IFPROC_INJECT_…`) | class | bug | caught by | first line of `ifproc verify` on the bold file |",
        "|---|---|---|---|---|",
    ]
    for m, caught, first_file, first in rows:
        files_s = ", ".join(f"**{f}**" if f == first_file else f for f in caught) or "**none**"
        table.append(
            f"| `{m.name}` | {m.bug_class} | {m.what.replace('|', '/')} | {files_s} | `{first.replace('|', '/')}` |"
        )
    seconds = time.perf_counter() - t0
    table.append("")
    table.append(
        f"{len(rows)} mutants x {len(files)} suite files, {sum(bool(c) for _, c, _, _ in rows)} caught; "
        f"{seconds:.0f} s under Icarus on this project's 2-core machine."
    )
    text = "\n".join(table)
    if args.table:
        doc = Path(args.table).read_text()
        if TABLE_BEGIN not in doc or TABLE_END not in doc:
            print(f"{args.table}: no {TABLE_BEGIN} ... {TABLE_END} markers", file=sys.stderr)
            return 2
        head, rest = doc.split(TABLE_BEGIN, 1)
        Path(args.table).write_text(head + TABLE_BEGIN + "\n" + text + "\n" + TABLE_END + rest.split(TABLE_END, 1)[1])
    else:
        print(text)
    for w in wrong:
        print(f"mutants: {w}", file=sys.stderr)
    missed = [m.name for m, c, _, _ in rows if not c]
    if missed:
        print(f"mutants: NOT CAUGHT: {', '.join(missed)}", file=sys.stderr)
    return 1 if missed or wrong else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
