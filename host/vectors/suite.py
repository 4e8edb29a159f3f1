"""The golden suite (`ifproc golden --suite DIR`): a covering set of corner-traffic files.

One file is not a suite: corners runs one configuration (RND_CONV/SAT at every point), so an RTL
whose other modes are wrong passes it.  The suite is ``corners`` as it is plus seven ``modes_K``
files (K = 0 ... 6) on a small topology (2 antennas, pol X, 2 tunings, beam subsets: 6 paths, 4
beams, ~1,000 output samples) with the same corner traffic (host.vectors.corners) under other
modes: point j (fir, coeff, product, beam = 0 ... 3) of file K quantizes by mode (K + 2j) mod 7
and overflows by mode (K + OVERFLOW_OFFSET[j]) mod 4 (the codes of ifproc.Quantization and
ifproc.Overflow), so
that over the seven files every point meets every quantization and every overflow mode, each with
ties of both parities and signs and saturation at both ends; no two points of a file share a
mode pair, so a DUT that numbers the modes otherwise (SAT_ZERO and SAT_SYM swapped) fails.

The even files reset at n0 = 0, an epoch boundary, with a delay and a coefficient load on the
reset sample (a testbench that can only reset at 0 reaches it); the odd ones at 677, off an epoch
boundary, and with the delay's fraction cut to 5 bits (one LSB = one FIR phase) and its rate
shift to 16, so that flooring the delay, the rate's alignment and its sign each change the
resampler position (host.vectors.coverage counts where: ``delay.round_visible``,
``shift_visible``, ``sign_visible``).

The suite is deterministic: regenerated, every file is bit-identical.  ``suite.json`` lists the
files and their union coverage (:func:`suite_coverage`), which `ifproc info DIR` prints.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass

from ifproc.datapath.config import STAGES, TAP_STAGES
from ifproc.datapath.fixed import Overflow, Quantization
from ifproc.errors import IfprocError
from ifproc.files import WriteError, replace_dir, temporary_name, write_atomic
from ifproc.formats.reader import GoldenFile

from ..scenario import from_dict, load_scenario
from .coverage import DELAY_KINDS, POINT_KINDS, missing
from .golden import run_golden

SUITE_FORMAT = "ifproc-golden-suite"
SUITE_VERSION = 1
SUITE_FILE = "suite.json"
N_MODE_FILES = len(Quantization)  # 7: every quantization mode once per point, every overflow mode at least once
MODES_TOPOLOGY = {
    "antennas": ["1a", "2b"],
    "pols": ["X"],
    "tunings": 2,
    "beams_per_tuning": 2,
    "subsets": [[0, 1], [1], [0], [0, 1]],
    "duration_ms": 0.01,
    "block_ms": 0.002,
    "coeff_period_samples": 64,
}
# Output formats of the modes files: corners' but for a beam s14.13 of +-1 (two products of +-2 saturate it).
FORMATS = {
    "fir": {"signed": True, "bits": 18, "frac": 17},
    "coeff": {"signed": True, "bits": 18, "frac": 16},
    "product": {"signed": True, "bits": 18, "frac": 16},
    "beam": {"signed": True, "bits": 14, "frac": 13},
}
# Point j overflows by mode (K + OVERFLOW_OFFSET[j]) mod 4: the coefficient one mode ahead of the
# product, so that where the product runs SAT_ZERO, SAT_SYM or WRAP the coefficient still reaches
# its extremes (clamped or wrapped, not zeroed) and the products saturate.
OVERFLOW_OFFSET = (0, 2, 1, 3)
FINE_DELAY = {"frac_bits": 5, "rate_shift": 16}  # odd files: one delay LSB is one FIR phase (32 phases)


@dataclass(frozen=True)
class SuiteFile:
    """One file of the suite: its name, its scenario data and its width sections."""

    name: str
    scenario: dict
    config: dict

    def modes(self) -> dict[str, tuple[str, str]]:
        """Per point, (quantization, overflow) names ('RND_CONV', 'SAT' where the file does not set them)."""
        return {
            s: (
                self.config.get(s, {}).get("out", self.config.get(s, {})).get("quantization", "RND_CONV"),
                self.config.get(s, {}).get("out", self.config.get(s, {})).get("overflow", "SAT"),
            )
            for s in STAGES
        }


def mode_file(k: int) -> SuiteFile:
    """File ``modes_K``: point j quantizes by mode (K + 2j) mod 7, overflows by mode (K + OVERFLOW_OFFSET[j]) mod 4."""
    config: dict = {}
    for j, s in enumerate(STAGES):
        out = {
            **FORMATS[s],
            "quantization": Quantization((k + 2 * j) % len(Quantization)).name,
            "overflow": Overflow((k + OVERFLOW_OFFSET[j]) % len(Overflow)).name,
        }
        config[s] = {"out": out} if s in ("fir", "coeff") else out
    if k % 2:
        config["delay"] = dict(FINE_DELAY)
    scenario = {
        "kind": "tone",
        "name": f"modes_{k}",
        "traffic": "corners",
        **MODES_TOPOLOGY,
        "start_sample": 677 if k % 2 else 0,
        "seed": 100 + k,
    }
    return SuiteFile(f"modes_{k}", scenario, config)


def suite_files() -> list[SuiteFile]:
    """Every file of the suite, in order: corners, then modes_0 ... modes_6."""
    corners = load_scenario("corners")
    return [SuiteFile("corners", corners.to_dict(), dict(corners.config))] + [mode_file(k) for k in range(N_MODE_FILES)]


def _check_suite_dir(directory: str, force: bool) -> None:
    """Refuse a `directory` the suite may not create or replace: a file, a missing parent, a
    non-empty one without `force`, and with it anything but a suite that holds only its own files."""
    if os.path.lexists(directory) and (not os.path.isdir(directory) or os.path.islink(directory)):
        raise IfprocError(f"--suite {directory}: exists and is not a directory")
    if not os.path.isdir(os.path.dirname(os.path.abspath(directory))):
        raise IfprocError(f"--suite {directory}: its parent directory does not exist")
    held = sorted(os.listdir(directory)) if os.path.isdir(directory) else []
    if not held:
        return
    if not force:
        raise IfprocError(f"--suite {directory}: exists and is not empty (give --force to replace a suite)")
    try:
        own = {SUITE_FILE, *(r["file"] for r in read_suite(directory)["files"])}
    except (IfprocError, KeyError, TypeError) as e:
        raise IfprocError(f"--suite {directory}: not a golden suite ({e}); --force replaces only a suite") from None
    foreign = [n for n in held if n not in own]
    if foreign:
        raise IfprocError(
            f"--suite {directory}: holds what its {SUITE_FILE} does not list ({', '.join(foreign[:3])}"
            f"{', ...' if len(foreign) > 3 else ''}); --force replaces only a suite's own files"
        )


def write_suite(directory: str, progress=None, force: bool = False) -> dict:
    """Record every suite file (``NAME.mcap``, every tap) and ``suite.json`` into `directory`.

    The suite is written into a temporary directory beside `directory` and renamed to it when
    complete (:func:`ifproc.files.replace_dir`): an interrupt, a failure or a full disk leaves
    `directory` as it was, and a directory under the final name holds a whole suite.

    Parameters
    ----------
    directory : str
        The suite directory (its parent must exist). An existing non-empty one is replaced only
        with `force`, and only if it is a suite holding nothing its ``suite.json`` does not list.
    progress : callable, optional
        Called with each file's name and GoldenRun once written.
    force : bool, optional
        Replace an existing suite.

    Returns
    -------
    dict
        The ``suite.json`` data: files (name, size, seconds, modes, start sample, coverage gaps),
        the union coverage (:func:`suite_coverage`) and what no file reaches.
    """
    _check_suite_dir(directory, force)  # before any work
    tmp = temporary_name(directory)
    try:
        os.mkdir(tmp)
    except OSError as e:
        raise WriteError(tmp, e.strerror) from None
    try:
        data = _write_files(tmp, progress)
        replace_dir(tmp, directory, lambda: _check_suite_dir(directory, force))
    except BaseException:  # an interrupt, a failure, a full disk: the previous directory stays
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return data


def _write_files(directory: str, progress) -> dict:
    """The suite's files and suite.json into the (new, empty) `directory`."""
    t0 = time.perf_counter()
    rows, coverages = [], []
    for f in suite_files():
        sc = from_dict(f.scenario, f"suite file {f.name}", f.config)
        path = os.path.join(directory, f"{f.name}.mcap")
        run = run_golden(path, sc, taps=TAP_STAGES, coverage=True)
        if run.stop_reason != "complete":
            raise IfprocError(f"{path}: stopped ({run.stop_reason}); the suite is incomplete")
        cov = GoldenFile(path).coverage
        coverages.append((f, cov))
        rows.append(
            {
                "file": f"{f.name}.mcap",
                "bytes": os.path.getsize(path),
                "output_samples": run.output_samples,
                "paths": cov["outputs"]["paths"],
                "start_sample": f.scenario["start_sample"],
                "modes": {s: list(m) for s, m in f.modes().items()},
                "not_reached": missing(cov),
            }
        )
        if progress is not None:
            progress(f.name, run)
    union = suite_coverage(coverages)
    data = {
        "format": SUITE_FORMAT,
        "version": SUITE_VERSION,
        "files": rows,
        "coverage": union,
        "not_reached": suite_missing(union),
    }
    write_atomic(os.path.join(directory, SUITE_FILE), lambda fh: fh.write(json.dumps(data, indent=1) + "\n"))
    data["seconds"] = time.perf_counter() - t0
    return data


def suite_coverage(coverages) -> dict:
    """The suite's union coverage, from (SuiteFile, coverage record) pairs.

    Returns
    -------
    dict
        ``modes``: per point, per quantization mode and per overflow mode, the corner kinds summed
        over the files that run the point in that mode; ``delay``: each delay item summed;
        ``reset``: files resetting off 0 and files with loads on their reset sample.
    """
    modes: dict = {s: {"quantization": {}, "overflow": {}} for s in STAGES}
    delay = dict.fromkeys((*DELAY_KINDS, "round_visible", "shift_visible", "sign_visible"), 0)
    reset = {"off_zero": 0, "loads_at_reset": 0}
    for f, cov in coverages:
        for s, (q, o) in f.modes().items():
            counts = cov["points"][s]
            for kind, name in (("quantization", q), ("overflow", o)):
                slot = modes[s][kind].setdefault(name, dict.fromkeys(POINT_KINDS, 0))
                for k in POINT_KINDS:
                    slot[k] += counts.get(k, 0)
        for k in delay:
            delay[k] += cov["delay"].get(k, 0)
        t = cov["topology"]
        reset["off_zero"] += bool(t["start_sample"])
        reset["loads_at_reset"] += bool(t.get("reset_delay_loads") and t.get("reset_coeff_loads"))
    return {"modes": modes, "delay": delay, "reset": reset}


def suite_missing(union: dict) -> list[str]:
    """What the suite as a whole does not reach: ``'fir RND_ZERO tie_odd_neg'``, ``'delay sign_visible'``..."""
    out = []
    ties = ("tie_even_pos", "tie_odd_pos", "tie_even_neg", "tie_odd_neg")
    for s in STAGES:
        for q in Quantization:
            got = union["modes"][s]["quantization"].get(q.name)
            out += [f"{s} {q.name} {k}" for k in ties if not (got and got[k])] if got else [f"{s} {q.name}"]
        for o in Overflow:
            got = union["modes"][s]["overflow"].get(o.name)
            out += (
                [f"{s} {o.name} {k}" for k in ("sat_low", "sat_high") if not (got and got[k])]
                if got
                else [f"{s} {o.name}"]
            )
    out += [f"delay {k}" for k in ("round_visible", "shift_visible", "sign_visible") if not union["delay"][k]]
    out += [f"reset {k}" for k, v in union["reset"].items() if not v]
    return out


def read_suite(directory: str) -> dict:
    """``DIR/suite.json``, checked: the suite's files and coverage (IfprocError naming the file)."""
    path = os.path.join(directory, SUITE_FILE)
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as e:
        raise IfprocError(f"{path}: cannot read ({e.strerror}); `ifproc golden --suite DIR` writes it") from None
    except ValueError as e:
        raise IfprocError(f"{path}: not JSON ({e})") from None
    if not isinstance(data, dict) or data.get("format") != SUITE_FORMAT or data.get("version") != SUITE_VERSION:
        raise IfprocError(f"{path}: not an {SUITE_FORMAT} version {SUITE_VERSION} file")
    return data
