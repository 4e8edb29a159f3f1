"""What the golden side knows about a sample where a result differs, and a guess of the bug's class.

`ifproc verify` hands every failing channel's first mismatch (and every saturation counter that
differs) to :class:`Diagnosis`, which replays the golden run on the pure-Python reference model
(:class:`ifproc.ReferenceEmulator`, given by the caller: the file formats load no emulator) with an
observer, as host.vectors.coverage counts the corners, up to the last sample asked about, and says:

* the corner the sample is: per component a rounding tie (by q's parity and v's sign) or a
  saturation (which end, the most negative code), under which modes; a resampler position tie;
  the reset sample n0; a delay or coefficient load taking effect; the start of a coefficient
  epoch; and the delay and coefficient registers in force;
* a guess of the class where the data allow it: the result is what another quantization or
  overflow mode gives (a DUT that swaps SAT_ZERO and SAT_SYM, numbered as docs/fixed-point.md's
  table once listed them, is named as such), exactly negated, conjugated, I and Q swapped, off by
  one LSB, halved or doubled, the golden value of a neighbouring sample (a time shift) or another
  channel's (another path or tuning);
* for a saturation counter: the golden's count, its first event (sample, component, kind) and
  what the DUT's count equals (events counted per sample instead of per component, WRAP's events
  or the most negative code of SAT_SYM left out, none counted).

The replay costs ~50 us per path and output sample: above :data:`MAX_REPLAY` path-samples (every
file of the golden suite is below) it is not run, and the note says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..datapath.config import STAGES, Config
from ..datapath.fixed import Overflow, Quantization, Requant, quantize, requantize

TIE_KINDS = ("tie_even_pos", "tie_odd_pos", "tie_even_neg", "tie_odd_neg")  # r = h, by q's parity and v's sign
ROUND_KINDS = ("up_pos", "up_neg", "down_pos", "down_neg")  # r > h / 0 < r < h, by v's sign
SAT_KINDS = ("sat_low", "sat_high", "min_code")  # quantized value below / above the format, = its minimum
TIE = {
    (False, False): TIE_KINDS[0],
    (True, False): TIE_KINDS[1],
    (False, True): TIE_KINDS[2],
    (True, True): TIE_KINDS[3],
}
ROUND = {(True, False): "up_pos", (True, True): "up_neg", (False, False): "down_pos", (False, True): "down_neg"}
MAX_REPLAY = 40_000  # path-samples replayed at most (~2 s; corners is 32,912)
MODE_CODES = ", ".join(f"{m.name}={int(m)}" for m in Overflow)


def classify(v: int, frac_in: int, rq: Requant) -> tuple[str | None, str | None]:
    """The corner kinds one requantization of `v` reaches.

    Parameters
    ----------
    v : int
        The exact value in front of the point, with `frac_in` fractional bits.
    frac_in : int
        Its fractional bits.
    rq : Requant
        The point's format and modes.

    Returns
    -------
    tuple of (str or None, str or None)
        The rounding kind (one of :data:`TIE_KINDS` or :data:`ROUND_KINDS`; None where no bits
        are dropped, r = 0, or q or q + 1 lies outside the range the overflow mode keeps, i.e.
        where the rounding does not decide the code) and the saturation kind (``'sat_low'``,
        ``'sat_high'``, ``'min_code'`` for a quantized value equal to a signed format's minimum,
        or None).
    """
    fmt = rq.format
    s = frac_in - fmt.frac
    x = quantize(v, s, rq.quantization)
    hi = fmt.max_int
    lo = -hi if rq.overflow == Overflow.SAT_SYM and fmt.signed else fmt.min_int
    rounding = None
    if s > 0:
        q = v >> s
        r = v - (q << s)
        if r and lo <= q and q < hi:
            h = 1 << (s - 1)
            rounding = TIE[(bool(q & 1), v < 0)] if r == h else ROUND[(r > h, v < 0)]
    if x < fmt.min_int:
        return rounding, "sat_low"
    if x > hi:
        return rounding, "sat_high"
    return rounding, ("min_code" if fmt.signed and x == fmt.min_int else None)


_KIND_WORDS = {
    "tie_even_pos": "a tie (r = h, q even, v > 0)",
    "tie_odd_pos": "a tie (r = h, q odd, v > 0)",
    "tie_even_neg": "a tie (r = h, q even, v < 0)",
    "tie_odd_neg": "a tie (r = h, q odd, v < 0)",
    "sat_low": "saturating low",
    "sat_high": "saturating high",
    "min_code": "the most negative code",
}


@dataclass
class _Seen:
    """What the replay observed of one (point, row, n): the exact values and codes of both components."""

    values: list[int] = field(default_factory=list)
    codes: list[int] = field(default_factory=list)


@dataclass
class _Counter:
    """One saturation counter's events in the golden run (the replay's count)."""

    events: int = 0
    samples: int = 0  # output samples with at least one event
    min_code: int = 0  # events that are SAT_SYM's most negative code
    first: tuple[int, str, str] | None = None  # (sample, component, kind)
    _last_n: int = -1


class _Observer:
    """The replay's observer: keeps what the wanted samples are, and every counter's events."""

    def __init__(self, cfg: Config, wanted: set[tuple[str, int, int]]):
        self.cfg = cfg
        self.wanted = wanted
        self.seen: dict[tuple[str, int, int], _Seen] = {}
        self.positions: dict[tuple[int, int], tuple[int, int, int, bool]] = {}  # (path, n) -> tau, m, phase, tie
        self.counters: dict[tuple[str, int], _Counter] = {}
        self._points = dict(zip(STAGES, cfg.requant_points))
        self._last = None  # the previous call's (point, row, n): the two components come in order

    def requant(self, point: str, row: int, n: int, v: int, code: int) -> None:
        key = (point, row, n)
        comp = int(key == self._last)
        self._last = key
        if key in self.wanted:
            seen = self.seen.setdefault(key, _Seen())
            seen.values.append(v)
            seen.codes.append(code)
        pt = self._points[point]
        _, sat = classify(v, pt.frac_in, pt.requant)
        fmt = pt.requant.format
        if sat and (sat != "min_code" or (pt.requant.overflow == Overflow.SAT_SYM and fmt.signed)):
            c = self.counters.setdefault((point, row), _Counter())
            c.events += 1
            c.min_code += sat == "min_code"
            if c._last_n != n:
                c.samples += 1
                c._last_n = n
            if c.first is None:
                names = ("a", "b") if point == "coeff" else ("I", "Q")
                c.first = (n, names[comp], sat)

    def position(self, path: int, n: int, tau: int, m: int, phase: int) -> None:
        if ("fir", path, n) in self.wanted:
            cfg = self.cfg
            r_num, r_den = cfg.rates.ratio
            s = r_den << cfg.delay.frac_bits
            e = ((n * r_num % r_den) << cfg.delay.frac_bits) - r_den * tau
            self.positions[(path, n)] = (tau, m, phase, (2 * e * cfg.fir.n_phases + s) % (2 * s) == 0)


class Diagnosis:
    """The golden run replayed up to the samples asked about (see the module's docstring).

    Parameters
    ----------
    cfg : Config
        The golden run's configuration.
    start_sample : int
        Its reset sample n0.
    loads : list of (str, int, int, tuple)
        Every register load: (``'delay'`` or ``'coeff'``, path, n_eff, registers).
    blocks : callable
        Returns an iterator of the ADC input blocks, ``(first input sample, samples)``, as
        :meth:`ifproc.formats.reader.GoldenFile.input_blocks` yields them.
    reference : callable
        The reference model's class, :class:`ifproc.ReferenceEmulator` (called as
        ``reference(cfg, start_sample, observer=...)``).
    """

    def __init__(self, cfg: Config, start_sample: int, loads: list, blocks: Callable, reference: Callable):
        self.cfg, self.n0, self.loads, self._blocks = cfg, start_sample, loads, blocks
        self._reference = reference
        self.obs: _Observer | None = None
        self.skipped: str | None = None
        self._x: list[list[tuple[int, int]]] = []  # the replayed input, per stream, from m0 = q(n0)

    def replay(self, wanted: list[tuple[str, int, int]], until: int) -> None:
        """Run the reference model through output sample `until` (the last wanted one, or the run's
        last for the counters), observing the `wanted` (point, row, n); not at all, and said so in
        every note, when that is more than :data:`MAX_REPLAY` path-samples."""
        cfg = self.cfg
        paths = len(cfg.topology.paths)
        if (until + 1 - self.n0) * paths > MAX_REPLAY:
            self.skipped = (
                f"not diagnosed (replaying the golden run to sample {until} on the reference model is more than "
                f"{MAX_REPLAY} path-samples: a short golden run, e.g. the suite's, is diagnosed)"
            )
            return
        keys = set(wanted)
        for point, row, n in wanted:  # a path's three stages; a beam's: every path's
            keys |= {
                (s, p, n) for s in STAGES[:3] for p in (self.paths_of(point, row) if point != "beam" else range(paths))
            }
        self.obs = _Observer(cfg, keys)
        ref = self._reference(cfg, self.n0, observer=self.obs)
        for kind, path, n, regs in self.loads:
            (ref.load_delay if kind == "delay" else ref.load_coeff)(path, n, *regs)
        done = self.n0
        self._x = [[] for _ in range(cfg.topology.n_streams)]
        for _, x in self._blocks():
            if done > until:
                break
            for stream, row in zip(self._x, x.tolist() if hasattr(x, "tolist") else x):
                stream.extend((int(i), int(q)) for i, q in row)
            r = ref.process(x)
            done = r.first_sample + r.n_samples

    # -- one differing sample ---------------------------------------------------------------------
    def explain(self, stage: str, row: int, n: int, expected, got, neighbours: Callable | None = None) -> str:
        """A few words on sample `n` of `stage`'s row `row`: its corner, then a guess of the class.

        Parameters
        ----------
        stage : str
            fir, coeff, product or beam.
        row : int
            The path (beam for ``'beam'``).
        n : int
            The output sample.
        expected, got : tuple of (int, int)
            The golden and the result's codes.
        neighbours : callable, optional
            ``neighbours(stage, row, n)`` -> the golden codes of that channel and sample, or None:
            lets the guess name a time shift or another channel's value.

        Returns
        -------
        str
            ``"corner: ...; guess: ..."`` (either part may be absent), or ``""``.
        """
        if stage == "resampler":  # from the loads alone: no replay needed
            return self._resampler_note(row, n, tuple(expected), tuple(got))
        if self.skipped:
            return self.skipped
        facts = self._facts(stage, row, n)
        guess = self._guess(stage, row, n, tuple(expected), tuple(got), neighbours)
        parts = [f"corner: {', '.join(facts)}" if facts else "corner: none (an ordinary sample)"]
        if guess:
            parts.append(f"guess: {guess}")
        return "; ".join(parts)

    def _resampler_note(self, p: int, n: int, exp, got) -> str:
        """The resampler tap's first mismatch decoded (m, phase, tau), its corner and a guess: the
        delay register's formula with one thing wrong (docs/fixed-point.md section 4), or the
        position's, where tau agrees."""
        cfg = self.cfg
        nph = cfg.fir.n_phases
        r_num, r_den = cfg.rates.ratio
        q = n * r_num // r_den

        def state(u_tau) -> tuple[int, int, int]:
            u, tau = u_tau
            return q + u // nph, u % nph, tau

        (m, phase, tau), (gm, gph, gtau) = state(exp), state(got)
        out = [f"expected m {m}, phase {phase}, tau {tau}; got m {gm}, phase {gph}, tau {gtau}"]
        facts = []
        if n == self.n0:
            facts.append(f"the reset sample n0 = {n}")
        d = self._load("delay", p, n)
        if d is not None and d[2] == n:
            facts.append(f"a delay load takes effect here (tau0 {d[3][0]}, tau1 {d[3][1]})")
        elif d is not None:
            facts.append(f"{n - d[2]} samples into the delay load of n_eff {d[2]} (tau0 {d[3][0]}, tau1 {d[3][1]})")
        s2 = 2 * (r_den << cfg.delay.frac_bits)
        e = ((n * r_num % r_den) << cfg.delay.frac_bits) - r_den * tau
        if (2 * e * nph + s2 // 2) % s2 == 0:
            facts.append("a position tie (U rounds up from exactly 1/2)")
        out.append(f"corner: {', '.join(facts)}" if facts else "corner: none (an ordinary sample)")
        guesses = []
        if gtau != tau:
            guesses = [w for w, v in self._tau_guesses(p, n) if v == gtau and v != tau]
            if not guesses:
                fmt = cfg.delay.tau0_format.describe()
                guesses.append(f"a delay register bug (tau off by {gtau - tau} LSB of {fmt})")
        else:
            u = (m - q) * nph + phase
            pos = [
                ("the position tie rounded down", divmod(u - 1, nph)),
                ("m one input sample late", (m + 1 - q, phase)),
                ("m one input sample early", (m - 1 - q, phase)),
                ("the phase mirrored (n_phases - 1 - phase)", (m - q, nph - 1 - phase)),
                ("the phase one step high", divmod(u + 1, nph)),
                ("the phase one step low", divmod(u - 1, nph)),
            ]
            guesses = [w for w, (dm, ph) in pos if (q + dm, ph) == (gm, gph)][:2]
            if not guesses:
                guesses.append("a position bug: tau agrees, m or phase does not")
        out.append("guess: " + " or ".join(guesses))
        return "; ".join(out)

    def paths_of(self, stage: str, row: int) -> list[int]:
        """The paths of a stage's row: the path itself, or a beam's paths."""
        if stage != "beam":
            return [row]
        topo = self.cfg.topology
        return [p for p, (a, pol, t, b) in enumerate(topo.paths) if topo.beam_index(pol, t, b) == row]

    def _facts(self, stage: str, row: int, n: int) -> list[str]:
        cfg = self.cfg
        out = []
        seen = self.obs.seen.get((stage, row, n)) if self.obs else None
        pt = getattr(cfg.requant_points, stage)
        if seen is not None:
            names = ("a", "b") if stage == "coeff" else ("I", "Q")
            for nm, v in zip(names, seen.values):
                rounding, sat = classify(v, pt.frac_in, pt.requant)
                kinds = [k for k in (rounding, sat) if k in _KIND_WORDS]
                if kinds:
                    out.append(f"{nm} {' and '.join(_KIND_WORDS[k] for k in kinds)} at {pt.requant.describe()}")
        paths = self.paths_of(stage, row)
        if n == self.n0:
            out.append(f"the reset sample n0 = {n}")
        for kind, word in (("delay", "delay"), ("coeff", "coefficient")):
            at = [p for k, p, ne, _ in self.loads if k == kind and ne == n and p in paths]
            if at:
                out.append(f"a {word} load takes effect here (path {', '.join(map(str, at))})")
        period = cfg.rates.coeff_period_samples
        if stage != "fir" and n % period == 0:
            out.append(f"a coefficient epoch starts (t = 0 of {period})")
        elif stage != "fir" and n - self.n0 < period - self.n0 % period and self.n0 % period:
            out.append(f"the partial first epoch after the reset (t = {n % period}, zero registers)")
        for p in paths if stage != "coeff" else ():
            pos = self.obs.positions.get((p, n)) if self.obs else None
            if pos is None:
                continue
            tau, m, phase, tie = pos
            d = [ld for ld in self.loads if ld[0] == "delay" and ld[1] == p and ld[2] <= n]
            load = f" under the delay load of n_eff {d[-1][2]} (tau0 {d[-1][3][0]}, tau1 {d[-1][3][1]})" if d else ""
            tie_s = "a position tie, " if tie else ""
            out.append(f"path {p}: {tie_s}tau {tau}, m {m}, phase {phase}{load}")
            break  # one path's position says enough
        return out

    def _guess(self, stage, row, n, exp, got, neighbours) -> str:
        seen = self.obs.seen.get((stage, row, n)) if self.obs else None
        pt = getattr(self.cfg.requant_points, stage)
        if seen is not None and len(seen.values) == 2 and tuple(seen.codes) == exp:
            mode = _mode_guess(seen.values, pt.frac_in, pt.requant, got)
            if mode:
                return mode
        what_if = {"fir": self._fir_what_if, "coeff": self._coeff_what_if, "product": self._product_what_if}
        if seen is not None or stage == "beam":
            found = (what_if.get(stage) or self._beam_what_if)(row, n, got)
            if found:
                return f"what the {stage} gives with {found}"
        (ei, eq), (gi, gq) = exp, got
        names = ("a", "b") if stage == "coeff" else ("I", "Q")
        relations = [
            ((-ei, -eq), "exactly negated"),
            ((ei, -eq), "conjugated"),
            ((-ei, eq), f"{names[0]} negated"),
            ((eq, ei), f"{names[0]} and {names[1]} swapped"),
            ((-eq, ei), "rotated by +90 degrees (times j)"),
            ((eq, -ei), "rotated by -90 degrees (times -j)"),
            ((ei >> 1, eq >> 1), "halved"),
            ((ei * 2, eq * 2), "doubled"),
        ]
        for value, words in relations:
            if got == value and got != exp:
                return f"the golden value {words}"
        if max(abs(gi - ei), abs(gq - eq)) == 1:
            return "off by one LSB" + (" at a rounding tie: the rounding mode" if _has_tie(seen, pt) else "")
        if neighbours is not None:
            for k in (1, -1, 2, -2):
                if neighbours(stage, row, n + k) == got:
                    return f"the golden value of sample {n + k} ({'late' if k < 0 else 'early'} by {abs(k)})"
            rows = len(self.cfg.topology.paths) if stage != "beam" else self.cfg.topology.n_beams
            for r in range(rows):
                if r != row and neighbours(stage, r, n) == got:
                    return f"the golden value of {'beam' if stage == 'beam' else 'path'} {r} at this sample"
        return ""

    # -- what-if: the stage's formula (docs/fixed-point.md sections 4-8) with one thing wrong ----------
    # Evaluated here for a few samples, from the replayed input, registers and codes (the datapath's
    # stage modules load warp, which the file formats do not).
    def _codes(self, stage: str, row: int, n: int) -> tuple[int, ...] | None:
        seen = self.obs.seen.get((stage, row, n)) if self.obs else None
        return tuple(seen.codes) if seen is not None and len(seen.codes) == 2 else None

    def _load(self, kind: str, path: int, n: int, back: int = 0):
        """The load of `kind` in force for `path` at `n` (`back` = 1: the one before it), or None."""
        loads = [ld for ld in self.loads if ld[0] == kind and ld[1] == path and ld[2] <= n]
        return loads[-1 - back] if len(loads) > back else None

    def _tau_guesses(self, p: int, n: int) -> list[tuple[str, int]]:
        """The delay tau(n) of path `p` that each delay-register bug would give (docs/fixed-point.md
        section 4: tau = tau0 + floor(tau1 (n - n_eff) / 2**rate_shift)), with its words."""
        d, rs = self._load("delay", p, n), self.cfg.delay.rate_shift
        if d is None:
            return []
        n_eff, (tau0, tau1), k = d[2], d[3], n - d[2]
        out = [
            ("the delay rounded instead of floored", tau0 + ((tau1 * k + (1 << rs >> 1)) >> rs)),
            ("tau1 aligned with rate_shift - 1 (the rate doubled)", tau0 + ((tau1 * k) >> max(0, rs - 1))),
            ("tau1 aligned with rate_shift + 1 (the rate halved)", tau0 + ((tau1 * k) >> (rs + 1))),
            ("tau1's sign lost", tau0 + ((abs(tau1) * k) >> rs)),
            ("the accumulator one step ahead", tau0 + ((tau1 * (k + 1)) >> rs)),
            ("the accumulator one step behind", tau0 + ((tau1 * (k - 1)) >> rs)),
            (f"the delay load of n_eff {n_eff} not in force (tau = 0, the reset's register)", 0),
        ]
        prev = self._load("delay", p, n, back=1)
        if prev is not None:
            k_prev = n_eff - prev[2]  # the previous segment's length: its accumulator's low part at n_eff
            carried = (prev[3][1] * k_prev) & ((1 << rs) - 1)
            still = prev[3][0] + ((prev[3][1] * (n - prev[2])) >> rs)
            out.append((f"the previous delay load (n_eff {prev[2]}) still in force", still))
            out.append(("the accumulator's low part carried across the load", tau0 + ((carried + tau1 * k) >> rs)))
        return out

    def _position(self, n: int, tau: int) -> tuple[int, int]:
        cfg = self.cfg
        r_num, r_den = cfg.rates.ratio
        fb, nph = cfg.delay.frac_bits, cfg.fir.n_phases
        q, r = divmod(n * r_num, r_den)
        s = r_den << fb
        u = (2 * ((r << fb) - r_den * tau) * nph + s) // (2 * s)
        return q + u // nph, u % nph

    def _fir(self, stream: int, m: int, row: list[int]) -> tuple[int, int]:
        pt = self.cfg.requant_points.fir
        m0 = self.n0 * self.cfg.rates.ratio[0] // self.cfg.rates.ratio[1]
        xs = self._x[stream]
        window = [xs[j - m0] if 0 <= j - m0 < len(xs) else (0, 0) for j in range(m - 3, m + 5)]
        return tuple(requantize(sum(h * w[c] for h, w in zip(row, window)), pt.frac_in, pt.requant)[0] for c in (0, 1))

    def _fir_what_if(self, p: int, n: int, got) -> str:
        cfg, topo = self.cfg, self.cfg.topology
        pos = self.obs.positions.get((p, n)) if self.obs else None
        if pos is None:
            return ""
        tau, m, phase, tie = pos
        a, pol, t, _ = topo.paths[p]
        stream, table, nph = topo.stream_index(a, pol, t), cfg.fir_table, cfg.fir.n_phases
        cands = []
        cands += [(w, self._position(n, v), table) for w, v in self._tau_guesses(p, n) if v != tau]
        if tie:
            u = m * nph + phase - 1
            cands.append(("the position tie rounded down", (u // nph, u % nph), table))
        cands += [
            ("the FIR window one input sample late", (m + 1, phase), table),
            ("the FIR window one input sample early", (m - 1, phase), table),
            ("the table row mirrored (n_phases - 1 - phase)", (m, nph - 1 - phase), table),
            ("the taps reversed", (m, phase), [row[::-1] for row in table]),
        ]
        hits = [
            f"{words} (m {m_}, phase {ph} instead of m {m}, phase {phase})"
            for words, (m_, ph), tab in cands
            if self._fir(stream, m_, tab[ph]) == tuple(got)
        ]
        if hits:  # several wrong delays can give the same position at the first sample that differs
            return " or ".join(hits[:3])
        if topo.n_tunings == 2 and self._fir(topo.stream_index(a, pol, 1 - t), m, table[phase]) == tuple(got):
            return f"the input of the other tuning (stream {topo.stream_index(a, pol, 1 - t)}, not {stream})"
        return ""

    def _coeff_what_if(self, p: int, n: int, got) -> str:
        cfg = self.cfg
        period, ss = cfg.rates.coeff_period_samples, cfg.coeff.slope_shift
        pt = cfg.requant_points.coeff
        ld = self._load("coeff", p, n)
        regs, t = (ld[3] if ld is not None else (0, 0, 0, 0)), n % period
        a0, a1, b0, b1 = regs
        prev = self._load("coeff", p, n, back=1)
        cands = [
            ("the slope one sample late", regs, max(0, t - 1)),
            ("the slope one sample early", regs, t + 1),
            ("a1 and b1 swapped", (a0, b1, b0, a1), t),
            ("the reset's zero registers", (0, 0, 0, 0), t),
            ("t counted from the reset at n0", regs, (n - self.n0) % period),
        ]
        if ld is not None:
            cands.append((f"the accumulator not restarted since the load at n_eff {ld[2]}", regs, n - ld[2]))
        if prev is not None:
            cands.append((f"the previous coefficient load (n_eff {prev[2]}) still in force", prev[3], t))
        hits = [
            words
            for words, (r0a, r1a, r0b, r1b), tt in cands
            if tuple(requantize((r0 << ss) + r1 * tt, pt.frac_in, pt.requant)[0] for r0, r1 in ((r0a, r1a), (r0b, r1b)))
            == tuple(got)
        ]
        return " or ".join(hits[:3])

    def _product_what_if(self, p: int, n: int, got) -> str:
        x, c = self._codes("fir", p, n), self._codes("coeff", p, n)
        if x is None or c is None:
            return ""
        pt = self.cfg.requant_points.product
        (xi, xq), (a, b) = x, c
        cands = [
            ("y times the conjugate coefficient", (xi * a + xq * b, xq * a - xi * b)),
            ("the coefficient's a and b swapped", (xi * b - xq * a, xi * a + xq * b)),
            ("the FIR output's I and Q swapped", (xq * a - xi * b, xq * b + xi * a)),
            ("the imaginary part's sign flipped", (xi * a - xq * b, -(xi * b + xq * a))),
        ]
        for words, (re, im) in cands:
            if tuple(requantize(v, pt.frac_in, pt.requant)[0] for v in (re, im)) == tuple(got):
                return words
        return ""

    def _beam_what_if(self, j: int, n: int, got) -> str:
        pt = self.cfg.requant_points.beam
        members = self.paths_of("beam", j)
        products = {p: self._codes("product", p, n) for p in range(len(self.cfg.topology.paths))}
        if any(v is None for v in products.values()):
            return ""

        def beam(paths) -> tuple[int, int]:
            return tuple(requantize(sum(products[p][c] for p in paths), pt.frac_in, pt.requant)[0] for c in (0, 1))

        for q in products:
            if q not in members and beam([*members, q]) == tuple(got):
                return f"path {q} summed too (the beam's subset is paths {members})"
            if q in members and len(members) > 1 and beam([p for p in members if p != q]) == tuple(got):
                return f"path {q} left out (the beam's subset is paths {members})"
        return ""

    # -- saturation counters ---------------------------------------------------------------------
    def explain_counter(self, stage: str, row: int, expected: int, got: int) -> str:
        """The golden's events of one counter and what the DUT's count equals (see the module docstring)."""
        c = self.obs.counters.get((stage, row), _Counter()) if self.obs else _Counter()
        if self.skipped:
            return self.skipped
        if c.first is None:
            head = "the golden counts no event here"
        else:
            n, comp, kind = c.first
            head = f"the golden's first event at sample {n} ({comp} {_KIND_WORDS[kind]})"
        ovf = getattr(self.cfg.requant_points, stage).requant.overflow
        guesses = [
            (got == c.samples and c.samples != c.events, "counts samples with an event, not components"),
            (got == 0 and c.events > 0 and ovf == Overflow.WRAP, "WRAP's events not counted"),
            (got == 0 and c.events > 0 and ovf != Overflow.WRAP, "counts nothing"),
            (got == c.events - c.min_code and c.min_code, "leaves out SAT_SYM's most negative code"),
        ]
        guess = next((words for ok, words in guesses if ok), "")
        return head + (f"; guess: {guess}" if guess else "")


def _has_tie(seen: _Seen | None, pt) -> bool:
    return seen is not None and any(
        (classify(v, pt.frac_in, pt.requant)[0] or "").startswith("tie") for v in seen.values
    )


def _mode_guess(values: list[int], frac_in: int, rq: Requant, got: tuple[int, int]) -> str:
    """Which other modes reproduce `got` from the exact values: one mode changed first."""
    fmt = rq.format

    def gives(q: Quantization, o: Overflow) -> bool:
        return tuple(requantize(v, frac_in, Requant(fmt, q, o))[0] for v in values) == tuple(got)

    same_q = [o for o in Overflow if o != rq.overflow and gives(rq.quantization, o)]
    same_o = [q for q in Quantization if q != rq.quantization and gives(q, rq.overflow)]
    if same_q and not same_o:
        names = " or ".join(o.name for o in same_q)
        pair = {Overflow.SAT_ZERO, Overflow.SAT_SYM}
        swap = rq.overflow in pair and any(o in pair for o in same_q)
        note = (
            f" (codes {MODE_CODES}: a DUT that numbers SAT_ZERO and SAT_SYM the other way round swaps them)"
            if swap
            else ""
        )
        return f"what overflow mode {names} gives where the configuration says {rq.overflow.name}{note}"
    if same_o and not same_q:
        return (
            f"what quantization mode {' or '.join(q.name for q in same_o)} gives where the configuration says "
            f"{rq.quantization.name}"
        )
    both = [f"{q.name}/{o.name}" for q in Quantization for o in Overflow if gives(q, o)]
    if both and not same_q and not same_o:
        return f"what {' or '.join(both[:3])} gives where the configuration says {rq.describe().split(' ')[1]}"
    return ""


def golden_loads(golden) -> list[tuple[str, int, int, tuple]]:
    """Every register load of a GoldenFile as :class:`Diagnosis` takes them."""
    out = [("delay", d["path"], d["n"], (d["tau0"], d["tau1"])) for d in golden.register_loads("delay")]
    out += [("coeff", c["path"], c["n"], (c["a0"], c["a1"], c["b0"], c["b1"])) for c in golden.register_loads("coeff")]
    return out


def tbdir_loads(tb) -> list[tuple[str, int, int, tuple]]:
    """Every register load of a TestbenchDir as :class:`Diagnosis` takes them."""
    order = {"delay": ("tau0", "tau1"), "coeff": ("a0", "a1", "b0", "b1")}
    return [(ld.kind, ld.path, ld.n_eff, tuple(ld.fields[f] for f in order[ld.kind])) for ld in tb.register_loads()]
