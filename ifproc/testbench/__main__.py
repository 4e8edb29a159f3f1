"""``python -m ifproc.testbench TB_DIR``: run the kit on an RTL under Icarus Verilog (docs/rtl.md).

Exit 0: bit-exact on every channel and saturation counter; 1: the DUT differs (the first
mismatch of each stage is printed); 2: bad input (a missing directory, a build failure, ...).
"""

from __future__ import annotations

import argparse
import sys

from ..errors import IfprocError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ifproc.testbench", description=__doc__.splitlines()[0])
    ap.add_argument("tb_dir", metavar="TB_DIR", help="the directory `ifproc export --format testbench` wrote")
    ap.add_argument("--rtl", default="rtl", metavar="DIR", help="RTL directory with files.f (default rtl)")
    ap.add_argument("--out", default="out/rtl", metavar="DIR", help="build, log, DUT outputs, report.json")
    ap.add_argument("--define", action="append", default=[], metavar="NAME[=VALUE]", help="a Verilog define")
    ap.add_argument("--waves", action="store_true", help="dump build/ifproc_top.fst")
    args = ap.parse_args(argv)
    from .runner import run

    defines = dict((d.split("=", 1) + ["1"])[:2] for d in args.define)
    try:
        report = run(args.tb_dir, args.out, args.rtl, defines, waves=args.waves)
    except IfprocError as e:
        print(f"ifproc testbench: error: {e}", file=sys.stderr)
        return 2
    print(report.summary())
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
