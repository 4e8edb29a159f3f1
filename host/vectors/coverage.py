"""Measured coverage of golden vectors: what a run's traffic reaches, counted on the reference model.

What the traffic reaches is measured, not assumed: :class:`Coverage` observes the pure-Python
reference model (``ReferenceEmulator(observer=...)``) and counts, per requantization point, the
exact ties by parity of q and sign of v, the other roundings by direction and sign (only where
the rounding decides an in-range code), the saturations at each end and the most negative code;
position ties; delay crossings of integer samples up and down, by a rate or by a load, and rate
reversals, and the samples where a wrong delay accumulator (rounded, misaligned rate, rate sign
lost) moves the position; coefficient loads, epochs with pairwise distinct loads, skipped
path-epochs; tunings, beam subsets, the reset sample and the loads on it.  `ifproc golden` stores it in the file
(``ifproc-golden-coverage``) and `ifproc info` prints it.
"""

from __future__ import annotations

import itertools
from collections import defaultdict

import numpy as np

from ifproc.datapath.config import STAGES, TAP_STAGES, Config
from ifproc.datapath.fixed import Overflow, overflow, quantize
from ifproc.datapath.resampler import position as resampler_position
from ifproc.errors import IfprocError
from ifproc.formats.diagnose import ROUND as _ROUND
from ifproc.formats.diagnose import ROUND_KINDS, SAT_KINDS, TIE_KINDS
from ifproc.formats.diagnose import TIE as _TIE

from ..blocks import Tee

POINT_KINDS = (*TIE_KINDS, *ROUND_KINDS, *SAT_KINDS)
DELAY_KINDS = ("ramp_up", "ramp_down", "step_up", "step_down", "rate_reversals")
# Output samples at which a wrong delay accumulator moves the resampler position: the delay
# rounded instead of floored, tau1 aligned with rate_shift - 1, tau1's sign lost (counted, and
# required of the suite, not of one file: host.vectors.suite).
DELAY_VISIBLE = ("round_visible", "shift_visible", "sign_visible")


class CoverageError(IfprocError):
    """The observed reference model contradicts itself or the emulator (a bug, named precisely)."""


def rounding_shift(cfg: Config, point: str) -> int:
    """Fractional bits a requantization point drops (``F_in - F_out``; <= 0: it rounds nothing)."""
    pt = getattr(cfg.requant_points, point)
    return pt.frac_in - pt.requant.format.frac


class Coverage:
    """Counts the corners a run reaches: the observer of ``ReferenceEmulator(observer=...)``.

    It also takes the register loads (``load_delay``, ``load_coeff``, as an emulator does; see
    :class:`Tee`) to tell delay steps from ramps and to count coefficient epochs.

    Parameters
    ----------
    cfg : Config
        The configuration of the observed run.
    """

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.points = {name: dict.fromkeys(("values", *POINT_KINDS), 0) for name in STAGES}
        self._points = {}  # per point: shift, requant, the kept range [q_lo, q_hi], min, min code, counts
        for name, pt in zip(STAGES, cfg.requant_points):
            fmt = pt.requant.format
            sym = pt.requant.overflow == Overflow.SAT_SYM and fmt.signed
            self._points[name] = (
                pt.frac_in - fmt.frac,
                pt.requant,
                -fmt.max_int if sym else fmt.min_int,
                fmt.max_int,
                fmt.min_int,
                fmt.min_int if fmt.signed else None,
                self.points[name],
            )
        self.position_ties = 0
        self.delay = dict.fromkeys((*DELAY_KINDS[:4], *DELAY_VISIBLE), 0)
        self._last: dict[int, tuple[int, int]] = {}  # path -> (n, tau) of its previous output
        self._delay_loads: dict[int, list[tuple[int, int, int]]] = defaultdict(list)  # path -> [(n, tau0, tau1)]
        self._active: dict[int, int] = defaultdict(int)  # path -> index of its delay load in force
        self._coeff_loads: dict[int, dict[int, tuple]] = defaultdict(dict)  # n -> {path: regs}
        self.n_lo: int | None = None
        self.n_hi = 0

    # -- register loads, forwarded by Tee ---------------------------------------------------------
    def load_delay(self, path: int, n: int, tau0: int, tau1: int = 0) -> None:
        self._delay_loads[path].append((n, tau0, tau1))

    def load_coeff(self, path: int, n: int, a0: int, a1: int, b0: int, b1: int) -> None:
        self._coeff_loads[n][path] = (a0, a1, b0, b1)

    # -- the observer ---------------------------------------------------------------------------
    def requant(self, point: str, row: int, n: int, v: int, code: int) -> None:
        """One component requantized at `point` (path or beam `row`, output sample `n`).

        The counts are :func:`classify`'s, computed inline (this runs for every component of every
        sample); the code the stage produced is checked against requantize(v)."""
        s, rq, q_lo, q_hi, fmin, mcode, counts = self._points[point]
        counts["values"] += 1
        if s > 0:
            q = v >> s
            r = v - (q << s)
            x = quantize(v, s, rq.quantization) if r else q
            if r and q_lo <= q < q_hi:
                h = 1 << (s - 1)
                counts[_TIE[(bool(q & 1), v < 0)] if r == h else _ROUND[(r > h, v < 0)]] += 1
        else:
            x = v << -s
        if q_lo <= x <= q_hi:
            want = x
            if x == mcode:
                counts["min_code"] += 1
        else:
            want = overflow(x, rq.format, rq.overflow)[0]
            counts["sat_low" if x < fmin else "sat_high" if x > q_hi else "min_code"] += 1
        if want != code:
            raise CoverageError(
                f"coverage: at {point}, row {row}, output sample {n} the reference produced {code}, "
                f"but {v} requantized is {want} (observer and stage disagree)"
            )

    def position(self, path: int, n: int, tau: int, m: int, phase: int) -> None:
        """The resampler position of `path` at output sample `n` under delay register `tau`."""
        cfg = self.cfg
        r_num, r_den = cfg.rates.ratio
        fb = cfg.delay.frac_bits
        s = r_den << fb
        e = ((n * r_num % r_den) << fb) - r_den * tau
        if (2 * e * cfg.fir.n_phases + s) % (2 * s) == 0:  # P * n_phases exactly half-way: ties upward
            self.position_ties += 1
        if self.n_lo is None or n < self.n_lo:
            self.n_lo = n
        self.n_hi = max(self.n_hi, n + 1)
        self._count_visible(path, n, (m, phase))
        prev = self._last.get(path)
        self._last[path] = (n, tau)
        if prev is None or prev[0] != n - 1:
            return
        up, down = (tau >> fb) > (prev[1] >> fb), (tau >> fb) < (prev[1] >> fb)
        if up or down:
            by_load = any(ld[0] == n for ld in self._delay_loads[path])
            self.delay[("step_" if by_load else "ramp_") + ("up" if up else "down")] += 1

    def _count_visible(self, path: int, n: int, pos: tuple[int, int]) -> None:
        """Count the delay-accumulator bugs (DELAY_VISIBLE) that would move output n's position."""
        loads, i = self._delay_loads[path], self._active[path]
        while i + 1 < len(loads) and loads[i + 1][0] <= n:
            i += 1
        self._active[path] = i
        if not loads or loads[i][0] > n:
            return  # the reset registers: tau = 0 whatever the accumulator
        n_eff, tau0, tau1 = loads[i]
        k, rs = n - n_eff, self.cfg.delay.rate_shift
        wrong = {
            "round_visible": tau0 + ((tau1 * k + (1 << rs >> 1)) >> rs),
            "shift_visible": tau0 + ((tau1 * k) >> max(0, rs - 1)),
            "sign_visible": tau0 + ((abs(tau1) * k) >> rs),
        }
        for name, tau in wrong.items():
            if resampler_position(n, tau, self.cfg) != pos:
                self.delay[name] += 1

    # -- the result ----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain data (the file's ``ifproc-golden-coverage`` record; docs/mcap.md, "Coverage")."""
        cfg = self.cfg
        topo = cfg.topology
        n_lo = self.n_lo if self.n_lo is not None else 0
        period = cfg.rates.coeff_period_samples
        bounds = range(-(-n_lo // period) * period, self.n_hi, period)
        n_paths = len(topo.paths)
        loaded = [self._coeff_loads.get(b, {}) for b in bounds]
        regs = [r for by_path in self._coeff_loads.values() for r in by_path.values()]
        reversals = 0
        for loads in self._delay_loads.values():
            signs = [1 if t1 > 0 else -1 for _, _, t1 in sorted(loads) if t1]
            reversals += sum(a != b for a, b in itertools.pairwise(signs))
        return {
            "measured_by": "ifproc.ReferenceEmulator observer (host.vectors.coverage.Coverage)",
            "outputs": {"first": n_lo, "end": self.n_hi, "paths": n_paths, "beams": topo.n_beams},
            "points": {
                name: {"rounding_bits": rounding_shift(cfg, name), **counts} for name, counts in self.points.items()
            },
            "resampler": {"position_ties": self.position_ties},
            "delay": {
                "loads": sum(len(v) for v in self._delay_loads.values()),
                **self.delay,
                "rate_reversals": reversals,
            },
            "coeff": {
                "loads": len(regs),
                "loads_zero_slope": sum(1 for r in regs if r[1] == 0 or r[3] == 0),
                "epochs": len(bounds),
                "epochs_distinct": sum(1 for by in loaded if len(by) >= 2 and len(set(by.values())) == len(by)),
                "path_epochs_skipped": sum(n_paths - len(by) for by in loaded),
            },
            "topology": {
                "tunings": topo.n_tunings,
                "beam_subsets": sum(
                    len(topo.subset(t, b)) < topo.n_antennas
                    for t in range(topo.n_tunings)
                    for b in range(topo.beams_per_tuning)
                ),
                "start_sample": n_lo,
                "reset_delay_loads": sum(any(ld[0] == n_lo for ld in v) for v in self._delay_loads.values()),
                "reset_coeff_loads": len(self._coeff_loads.get(n_lo, {})),
            },
        }


def missing(coverage: dict) -> list[str]:
    """The corners a coverage record does not reach, as ``'fir tie_odd_neg'``, ``'start_sample 0'``...

    Every requantization point needs each tie kind, each rounding kind (where it drops bits) and
    both saturations; the traffic needs position ties, each kind of delay crossing, rate reversals,
    skipped epochs, epochs with distinct loads and no load with a zero slope, several tunings, a
    beam subset and a reset sample other than 0.  ``min_code`` is counted but not required (only
    SAT_SYM treats it specially, and sat_low separates SAT_SYM from the other modes already).

    Parameters
    ----------
    coverage : dict
        :meth:`Coverage.to_dict`'s result (``GoldenFile.coverage``).

    Returns
    -------
    list of str
        Empty when every corner is reached.
    """
    out = []
    for name in (s for s in STAGES if s in coverage["points"]):  # datapath order (the record's keys are sorted)
        counts = coverage["points"][name]
        kinds = (*TIE_KINDS, *ROUND_KINDS) if counts.get("rounding_bits", 1) > 0 else ()
        out += [f"{name} {k}" for k in (*kinds, "sat_low", "sat_high") if not counts.get(k)]
    if not coverage["resampler"]["position_ties"]:
        out.append("resampler position_ties")
    out += [f"delay {k}" for k in DELAY_KINDS if not coverage["delay"][k]]
    c = coverage["coeff"]
    out += [f"coeff {k}" for k in ("epochs_distinct", "path_epochs_skipped") if not c[k]]
    if c["loads_zero_slope"]:
        out.append(f"coeff loads_zero_slope {c['loads_zero_slope']} (every load should have non-zero slopes)")
    t = coverage["topology"]
    out += [f"topology {k} {t[k]}" for k, need in (("tunings", 2), ("beam_subsets", 1)) if t[k] < need]
    if not t["start_sample"]:
        out.append("topology start_sample 0")
    return out


def check_same(got, want) -> None:
    """Raise CoverageError naming the first difference between an Emulator block (warp arrays) and
    the reference model's block of the same input (nested lists)."""
    if (got.first_sample, got.n_samples) != (want.first_sample, want.n_samples):
        raise CoverageError(
            f"golden: the emulator gave samples [{got.first_sample}, +{got.n_samples}), the reference "
            f"[{want.first_sample}, +{want.n_samples})"
        )
    if got.n_samples:
        for stage in (*TAP_STAGES, "beam"):
            a = got.beams if stage == "beam" else got.taps.get(stage)
            if a is None:
                continue
            a = a.numpy()
            b = np.asarray(want.beams if stage == "beam" else want.taps[stage], dtype=np.int64).reshape(a.shape)
            if not np.array_equal(a, b):
                row, i, _ = np.argwhere(a != b)[0]
                raise CoverageError(
                    f"golden: the emulator and the reference model differ at stage {stage}, row {row}, "
                    f"output sample {got.first_sample + i}"
                )
    if got.saturation != want.saturation:
        raise CoverageError(f"golden: saturation counts differ: emulator {got.saturation}, reference {want.saturation}")


def measure(golden) -> dict:
    """Replay a golden file through the observed reference model: its coverage, whatever its traffic.

    Parameters
    ----------
    golden : GoldenFile
        An open file holding the ADC input (ifproc.formats.reader).

    Returns
    -------
    dict
        As :meth:`Coverage.to_dict` (about 50 us per path and output sample).
    """
    from ifproc import ReferenceEmulator

    cov = Coverage(golden.config)
    ref = ReferenceEmulator(golden.config, golden.start_sample, observer=cov)
    golden.load_registers(Tee(ref, cov))
    for _, x in golden.input_blocks():
        ref.process(x)
    return cov.to_dict()
