"""Corner traffic: golden vectors that reach what RTL gets wrong.

A tone scenario with ``traffic = "corners"`` (the built-in ``corners``, or any scenario file and
any ``--config``) replaces host.vectors.tone's tone traffic by :class:`CornerTraffic`, derived from the
configuration's formats and modes alone:

* **coefficients** per path and epoch, cycling through five designs so that every epoch mixes
  them and every path gets its own values: a rotating phase (non-zero slopes), *ties* (a slope of
  half an output LSB per sample, or the nearest the slope register holds: exact rounding ties of
  a and b with q odd and even, a and b of opposite signs), *saturation* (a0 at one end of its
  register, the steepest slope toward it: both ends, and the most negative code), *unit* (a and
  b exactly 0 or +-2**e with e = the product's rounding shift - 1, so that the products round at
  exact ties whenever the FIR output is odd) and a second rotation; some paths skip an epoch now
  and then (the registers apply again from t = 0);
* **delays** per path: a rate that carries tau up across an integer sample, a load that steps it
  up across the next one and reverses the rate (a ramp down across it), a constant delay whose
  resampler positions fall exactly half-way between two phases (position ties, solved from the
  integer form of docs/fixed-point.md section 4), and a step back up with the rate reversed again;
* **ADC input**: noise in segments of full-scale, medium and low amplitude, with chosen 8-sample
  windows solved so that a path's FIR output is an exact tie (each parity and sign) or saturates
  at either end.

What the traffic reaches is measured, not assumed (host.vectors.coverage): `ifproc golden` stores
it in the file (``ifproc-golden-coverage``) and `ifproc info` prints it.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from ifproc.datapath.config import Config
from ifproc.datapath.fixed import Overflow, Requant, requantize
from ifproc.datapath.resampler import delay_register, input_floor, position
from ifproc.formats.diagnose import classify

from ..model.streams import endpoint_registers
from ..scenario import ToneScenario
from .coverage import rounding_shift

COEFF_DESIGNS = ("rotate", "ties", "sat", "unit", "rotate")  # cycled over (epoch + path)
SKIP_EVERY = 6  # a path skips the epoch where (epoch + path) % SKIP_EVERY == SKIP_EVERY - 1 (not the first)
UNIT_PAIRS = ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))  # (a, b) / 2**e


# -- the traffic -----------------------------------------------------------------------------------
def _v2(x: int) -> int:
    return (x & -x).bit_length() - 1


def position_tie_delay(cfg: Config, near: int, residues: set[int] | None = None) -> int:
    """The constant delay register nearest `near` whose resampler positions hit exact ties.

    With a constant tau, output n's position P(n) * n_phases is exactly half-way between two
    phases iff ``2 * n_phases * R_den * tau = 2 * n_phases * r * 2**frac_bits + S (mod 2S)``,
    r = n * R_num mod R_den, S = R_den * 2**frac_bits (docs/fixed-point.md section 4): a linear
    congruence in tau for each r, solved here.

    Parameters
    ----------
    cfg : Config
        The configuration (rates, delay format, phases).
    near : int
        The wanted delay register code.
    residues : set of int, optional
        The values of r the segment of constant delay reaches (default: all).

    Returns
    -------
    int
        The tie delay code within the tau0 register nearest `near`, or `near` if none exists.
    """
    r_den = cfg.rates.ratio[1]
    fb, nph = cfg.delay.frac_bits, cfg.fir.n_phases
    s = r_den << fb
    k, mod_all = 2 * nph * r_den, 2 * s
    g = math.gcd(k, mod_all)
    mod = mod_all // g
    inv = pow(k // g, -1, mod) if mod > 1 else 0
    tmax = cfg.delay.tau0_format.max_int
    best = None
    for r in sorted(residues) if residues is not None else range(r_den):
        c = (2 * nph * (r << fb) + s) % mod_all
        if c % g:
            continue
        t0 = (c // g) * inv % mod
        above = near + (t0 - near) % mod
        for cand in (above, above - mod):
            if 0 <= cand <= tmax and (best is None or abs(cand - near) < abs(best - near)):
                best = cand
    return near if best is None else best


def solve_window(row, kind: str, frac_in: int, rq: Requant, adc, rng) -> list[int] | None:
    """Eight ADC codes whose FIR sum with tap row `row` reaches corner `kind` at the FIR output.

    Saturations take the full-scale pattern of the taps' signs.  A tie takes moderate values of
    the wanted sign, then scans two taps of the smallest 2-adic valuation over every code (all
    pairs at once) for r = h with the wanted parity, the result in range.

    Returns
    -------
    list of int or None
        The window x[m-3 .. m+4], or None if this row cannot reach `kind` in 32 tries.
    """
    lo, hi = adc.min_int, adc.max_int
    if kind in ("sat_high", "sat_low"):
        up = kind == "sat_high"
        xs = [(hi if (h > 0) == up else lo) if h else 0 for h in row]
        return xs if classify(sum(h * x for h, x in zip(row, xs)), frac_in, rq)[1] == kind else None
    fmt = rq.format
    s = frac_in - fmt.frac
    taps = [k for k in range(len(row)) if row[k]]
    if s <= 0 or not taps:
        return None
    want_odd, want_neg = "odd" in kind, kind.endswith("neg")
    free = sorted(taps, key=lambda k: (_v2(row[k]), -abs(row[k])))[:2]
    grid = np.arange(lo, hi + 1, dtype=np.int64)
    if grid.size > 2048:  # wide ADC words: a sample of codes per free tap
        grid = rng.choice(grid, 2048, replace=False)
    half, mask = 1 << (s - 1), (1 << s) - 1
    q_hi = fmt.max_int
    q_lo = -q_hi if rq.overflow == Overflow.SAT_SYM and fmt.signed else fmt.min_int
    sign = -1 if want_neg else 1
    for _ in range(32):
        mags = rng.integers(0, max(1, hi // 4) + 1, len(row))
        xs = [_clamp_int(sign * int(mg) * (1 if h >= 0 else -1), lo, hi) for mg, h in zip(mags, row)]
        rest = sum(row[k] * xs[k] for k in range(len(row)) if k not in free)
        v = rest + row[free[0]] * grid[:, None]
        if len(free) > 1:
            v = v + row[free[1]] * grid[None, :]
        q = v >> s
        ok = ((v & mask) == half) & (((q & 1) == 1) == want_odd) & ((v < 0) == want_neg) & (q >= q_lo) & (q < q_hi)
        hits = np.argwhere(ok)
        if len(hits):
            i = hits[rng.integers(len(hits))]
            for k, j in zip(free, i):
                xs[k] = int(grid[j])
            return xs
    return None


def _clamp_int(v: int, lo: int, hi: int) -> int:
    return min(hi, max(lo, v))


class CornerTraffic:
    """The corner traffic of a tone scenario (``traffic = "corners"``), for any configuration.

    The whole run is planned at construction (register loads and ADC input): corner traffic is
    meant for short runs (a few thousand output samples; the input is held in memory).  The
    interface is host.blocks.Traffic: :meth:`queue` and :meth:`stimulus`.

    Parameters
    ----------
    cfg : Config
        The configuration (the scenario's topology and rates, any widths and modes).
    sc : ToneScenario
        The scenario: antennas (their names only label the streams here), pols, tunings, subsets,
        duration, seed, start_sample, coeff_period_samples.
    n_total : int
        One past the run's last output sample.
    sink : emulator-like
        Receives the register loads (``load_delay``, ``load_coeff``): an emulator or a host.blocks.Tee.
    """

    def __init__(self, cfg: Config, sc: ToneScenario, n_total: int, sink):
        sc.delays_samples(cfg.rates.fs_in_hz)  # the antennas must be ATA-42 names here too
        self.cfg, self.sc, self.sink = cfg, sc, sink
        self.n0, self.n_total = sc.start_sample, n_total
        self.m0 = input_floor(sc.start_sample, cfg)
        self.n_in, _ = sc.input_extent(cfg.rates.fs_in_hz)
        self._rng = np.random.default_rng(sc.seed)
        self.x = self._base_input()
        self.delays = [self._delay_plan(p) for p in range(len(cfg.topology.paths))]
        self._place_fir_windows()
        loads = [(n, 0, p, regs) for p, plan in enumerate(self.delays) for n, *regs in plan]
        loads += [(n, 1, p, regs) for n, p, regs in self._coeff_plan()]
        self._loads = sorted(loads)
        self._next = 0

    # -- interface ------------------------------------------------------------------------------
    def queue(self, n_until: int) -> None:
        """Send every load with an effective sample below `n_until` to the sink."""
        while self._next < len(self._loads) and self._loads[self._next][0] < n_until:
            n, kind, p, regs = self._loads[self._next]
            self._next += 1
            (self.sink.load_delay if kind == 0 else self.sink.load_coeff)(p, n, *regs)

    def stimulus(self, m_first: int, n: int, device: str = "cpu") -> np.ndarray:
        """Input samples [m_first, m_first + n) of every stream: (n_streams, n, 2) integer codes."""
        i = m_first - self.m0
        return np.ascontiguousarray(self.x[:, i : i + n, :])

    # -- ADC input --------------------------------------------------------------------------------
    def _base_input(self) -> np.ndarray:
        """Noise in 96-sample segments of full-scale (uniform), medium and low amplitude."""
        adc = self.cfg.adc
        lo, hi = adc.min_int, adc.max_int
        shape = (self.cfg.topology.n_streams, self.n_in, 2)
        rng = self._rng
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        level = np.array([1.0, 0.3, 0.04, 0.3])[(np.arange(self.n_in) // 96) % 4][None, :, None]
        noise = np.where(level == 1.0, rng.uniform(-1, 1, shape), rng.normal(0, 1, shape) * level)
        x = np.clip(np.round(mid + half * noise), lo, hi)
        return x.astype(np.int16 if adc.bits <= 16 else np.int32)

    def _tau(self, p: int, n: int) -> int:
        active = [ld for ld in self.delays[p] if ld[0] <= n][-1]
        return delay_register(n, active[0], active[1], active[2], self.cfg)

    def _place_fir_windows(self) -> None:
        """Solve chosen FIR windows for exact ties and saturations at the FIR output, per path."""
        cfg, topo = self.cfg, self.cfg.topology
        pt = cfg.requant_points.fir
        span = self.n_total - self.n0
        claimed = np.zeros(self.x.shape[:2], dtype=bool)
        targets = (("tie_even_pos", "tie_odd_neg"), ("tie_odd_pos", "tie_even_neg"), ("sat_high", "sat_low"))
        for p, (a, pol, t, _b) in enumerate(topo.paths):
            stream = topo.stream_index(a, pol, t)
            for k, frac in enumerate((0.04, 0.12, 0.2, 0.45, 0.6, 0.7)):
                for n in range(
                    self.n0 + int(frac * span) + 3 * p, min(self.n_total, self.n0 + int(frac * span) + 3 * p + 60)
                ):
                    m, phase = position(n, self._tau(p, n), cfg)
                    i = m - 3 - self.m0
                    if i < 0 or i + 8 > self.n_in or claimed[stream, i : i + 8].any():
                        continue
                    claimed[stream, i : i + 8] = True
                    for comp, kind in enumerate(targets[k % 3]):
                        xs = solve_window(cfg.fir_table[phase], kind, pt.frac_in, pt.requant, cfg.adc, self._rng)
                        if xs is not None:
                            self.x[stream, i : i + 8, comp] = xs
                    break

    # -- delays -----------------------------------------------------------------------------------
    def _delay_plan(self, p: int) -> list[tuple[int, int, int]]:
        """(n, tau0, tau1) loads of path p: ramp up across an integer, step up + ramp down, a
        constant position-tie delay (step down), step up + ramp up."""
        cfg = self.cfg
        d = cfg.delay
        one, shift = 1 << d.frac_bits, d.rate_shift
        tmax = d.tau0_format.max_int
        n0, span = self.n0, max(1, self.n_total - self.n0)
        wholes = max(1, tmax // one - 3)
        whole = 2 + (p % wholes) if wholes > 2 else 1  # the integer part, distinct per path
        rate = max(1, min(d.tau1_format.max_int - 7 * p, ((one // 2) << shift) // span))  # at most 1/2 sample per run
        c = max(1, (rate * max(1, span * 3 // 20)) >> shift)  # a ramp crosses its integer 15 % into the run
        n1, n2, n3 = n0 + span * 3 // 10, n0 + span * 11 // 20, n0 + span * 4 // 5
        seg = range(n2, n3)
        residues = (
            None if len(seg) >= cfg.rates.ratio[1] else {n * cfg.rates.ratio[0] % cfg.rates.ratio[1] for n in seg}
        )
        tie = position_tie_delay(cfg, whole * one - one // 2, residues)
        plan = [
            (n0, whole * one - c, rate),
            (n1, (whole + 1) * one + c, -rate),
            (n2, tie, 0),
            (n3, (whole + 1) * one - c, rate),
        ]
        out, last = [], -1
        for n, tau0, tau1 in plan:
            if n > last:  # a very short run keeps the loads that fit
                out.append((n, min(tmax, max(0, tau0)), tau1))
                last = n
        return out

    # -- coefficients -------------------------------------------------------------------------------
    def _coeff_plan(self) -> list[tuple[int, int, tuple[int, int, int, int]]]:
        period = self.cfg.rates.coeff_period_samples
        first = -(-self.n0 // period) * period
        n_paths = len(self.cfg.topology.paths)
        plan = []
        for e, nb in enumerate(range(first, self.n_total, period)):
            for p in range(n_paths):
                if e and (e + p) % SKIP_EVERY == SKIP_EVERY - 1:
                    continue
                design = COEFF_DESIGNS[(e + p) % len(COEFF_DESIGNS)]
                plan.append((nb, p, getattr(self, f"_coeff_{design}")(p, e)))
        return plan

    def _coeff_code(self, r0: int, r1: int, t: int) -> int:
        pt = self.cfg.requant_points.coeff
        return requantize((r0 << self.cfg.coeff.slope_shift) + r1 * t, pt.frac_in, pt.requant)[0]

    def _coeff_rotate(self, p: int, e: int) -> tuple[int, int, int, int]:
        """A unit-ish phasor rotating over the epoch: distinct per path, slopes non-zero."""
        c = self.cfg.coeff
        period = self.cfg.rates.coeff_period_samples
        n_paths = len(self.cfg.topology.paths)
        amp = 0.3 + 0.06 * ((p * 7 + e * 3) % 10)
        phi = 2 * math.pi * (p / n_paths + 0.17 * e)
        w0, w1 = cmath.rect(amp, phi), cmath.rect(amp, phi + 0.4 + 0.05 * p)
        a0, a1, b0, b1 = endpoint_registers(w0, w1, period, c)
        return a0, a1 or 1, b0, b1 or -1

    def _coeff_ties(self, p: int, e: int) -> tuple[int, int, int, int]:
        """a0, b0 of opposite signs on the output grid, slopes 2**(s - 1 - j): A(t) is an exact
        tie at t = 2**j * odd, q alternating in parity."""
        c = self.cfg.coeff
        s = rounding_shift(self.cfg, "coeff")
        period = self.cfg.rates.coeff_period_samples
        slope = next(
            (1 << (s - 1 - j) for j in range(max(0, s)) if c.c1_format.contains(1 << (s - 1 - j)) and 3 << j < period),
            None,
        )
        if slope is None:
            return self._coeff_rotate(p, e)
        unit = 1 << max(0, s - c.slope_shift)  # (a0 << slope_shift) stays a multiple of 2**s
        sign = 1 if (p + e) % 2 == 0 else -1

        def reg(mag: float, sgn: int) -> int:
            code = sgn * max(1, round(mag * (1 << c.c0_format.frac) / unit)) * unit
            return code if c.c0_format.contains(code) else sgn * (c.c0_format.max_int // unit) * unit

        return (
            reg(0.25 + 0.06 * ((p * 5 + e) % 8), sign),
            slope,
            reg(0.3 + 0.05 * ((p * 3 + e) % 8), -sign),
            -slope,
        )

    def _coeff_sat(self, p: int, e: int) -> tuple[int, int, int, int]:
        """One register at its top with the steepest rise, the other at its bottom with the steepest fall."""
        c0, c1 = self.cfg.coeff.c0_format, self.cfg.coeff.c1_format
        hi = (c0.max_int, max(1, c1.max_int - 3 * p))
        lo = (c0.min_int, min(-1, c1.min_int + 3 * p))
        (a0, a1), (b0, b1) = (hi, lo) if (p + e) % 2 == 0 else (lo, hi)
        return a0, a1, b0, b1

    def _coeff_unit(self, p: int, e: int) -> tuple[int, int, int, int]:
        """a, b exactly 0 or +-2**k (k = the product's rounding shift - 1, or the largest that
        fits): the products are exact ties wherever the FIR output makes them odd multiples."""
        cfg = self.cfg
        c = cfg.coeff
        s_p = rounding_shift(cfg, "product")
        diff = c.reg_frac - c.out.format.frac
        unit_reg = None
        for k in range(min(s_p - 1, c.out.format.bits - 2), -1, -1):
            r0 = (1 << k) << diff if diff >= 0 else ((1 << k) >> -diff if k >= -diff else None)
            ok = r0 is not None and c.c0_format.contains(r0) and c.c0_format.contains(-r0)
            if ok and self._coeff_code(r0, 0, 0) == 1 << k:
                unit_reg = r0
                break
        if unit_reg is None:
            return self._coeff_rotate(p, e)
        ua, ub = UNIT_PAIRS[(p + e) % len(UNIT_PAIRS)]
        a0, b0 = ua * unit_reg, ub * unit_reg
        return a0, self._still_slope(a0, p + 1), b0, self._still_slope(b0, p + 2)

    def _still_slope(self, r0: int, k: int) -> int:
        """A small non-zero slope (distinct per path) that leaves the coefficient's code unchanged
        over the whole epoch, if one exists (else 1: unchanged for the epoch's first samples)."""
        last = self.cfg.rates.coeff_period_samples - 1
        code = self._coeff_code(r0, 0, 0)
        for cand in (k, -k, 1, -1):
            if self.cfg.coeff.c1_format.contains(cand) and self._coeff_code(r0, cand, last) == code:
                return cand
        return 1
