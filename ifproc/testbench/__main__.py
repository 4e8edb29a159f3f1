"""``python -m ifproc.testbench TB_DIR``: run the kit on an RTL under Icarus, Verilator or GHDL (docs/rtl.md).

Exit 0: bit-exact on every channel and saturation counter; 1: the DUT differs (the first
mismatch of each stage is printed); 2: bad input (a missing directory, a build failure, an
unwritable --out, ...); 130 and 143: stopped by SIGINT or SIGTERM, the simulator with it; 3: a bug.
Errors are one line, as the ifproc command's (docs/errors.md).
"""

from __future__ import annotations

import argparse
import signal
import sys

from ..errors import EXIT_NEGATIVE, EXIT_OK, complain, debug_from_env, raise_terminated, reported
from ..files import signal_handlers

PROG = "ifproc testbench"  # its messages' prefix


def main(argv: list[str] | None = None) -> int:
    with signal_handlers({signal.SIGTERM: raise_terminated, signal.SIGINT: signal.default_int_handler}):
        ap = argparse.ArgumentParser(prog="python -m ifproc.testbench", description=__doc__.splitlines()[0])
        ap.add_argument("tb_dir", metavar="TB_DIR", help="the directory `ifproc export --format testbench` wrote")
        ap.add_argument(
            "--sim",
            metavar="SIM",
            help="icarus, verilator or ghdl (default: $SIM, else icarus); ghdl builds VHDL-2008",
        )
        ap.add_argument(
            "--regs",
            default="stream",
            metavar="FRONT_END",
            help="stream (ifproc_top's load port, default) or axil (ifproc_axil_top's register map)",
        )
        ap.add_argument("--rtl", metavar="DIR", help="RTL directory with files.f (default rtl, for ghdl rtl/vhdl)")
        ap.add_argument("--out", default="out/rtl", metavar="DIR", help="build, log, DUT outputs, report.json")
        ap.add_argument(
            "--define",
            action="append",
            default=[],
            metavar="NAME[=VALUE]",
            help="a Verilog define (ghdl: a top-level generic)",
        )
        ap.add_argument("--waves", action="store_true", help="dump a waveform into the out directory's build/")
        ap.add_argument("--debug", action="store_true", help="a traceback instead of the one-line error")
        try:
            args = ap.parse_args(argv)
        except KeyboardInterrupt as e:
            return complain(PROG, e)
        return reported(PROG, lambda: _run(args), args.debug or debug_from_env())


def _run(args) -> int:
    from .runner import run

    defines = dict((d.split("=", 1) + ["1"])[:2] for d in args.define)
    report = run(args.tb_dir, args.out, args.rtl, defines, waves=args.waves, sim=args.sim, regs=args.regs)
    print(report.summary())
    return EXIT_OK if report.ok else EXIT_NEGATIVE


if __name__ == "__main__":
    sys.exit(main())
