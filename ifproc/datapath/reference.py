"""The executable specification: the whole datapath as slow, obvious pure-Python integer code.

Same streaming API as :class:`ifproc.datapath.emulator.Emulator`; results are nested lists
[beam or path][sample] of (I, Q) tuples.  Each output sample is computed from first principles:
the active register load is found by scanning, the position by exact rational arithmetic
(:func:`ifproc.datapath.resampler.position`), and every stage by its reference function.
"""

from __future__ import annotations

from typing import Any

from ..errors import InputError
from .beam import beam_sum
from .cmul import cmul
from .coeff import coeff_value
from .config import N_TAPS, STAGES, TAP_OFFSET, TAP_STAGES, Config
from .fir import fir_output
from .resampler import delay_register, input_floor, position
from .stream import BlockResult, StreamCore


def _active_load(loads: list, n: int):
    active = loads[0]
    for ld in loads:
        if ld.n <= n:
            active = ld
    return active


class ReferenceEmulator(StreamCore):
    """The datapath in pure-Python integers: the executable specification (docs/fixed-point.md).

    The same streaming API and the same bits as :class:`~ifproc.datapath.emulator.Emulator`, thousands
    of times slower; :meth:`process` returns nested lists [beam or path][sample] of (I, Q) tuples.
    The register loads, :meth:`process`, :meth:`outputs_ready` and :attr:`saturation_totals` are
    those of :class:`~ifproc.datapath.stream.StreamCore`.

    Parameters
    ----------
    config : Config
        The datapath configuration.
    start_sample : int, optional
        Absolute output sample index of the reset (docs/fixed-point.md section 2): the first
        block starts at input sample q(start_sample); earlier inputs are zeros.
    observer : object, optional
        Sees every requantization and every resampler position (coverage measurement, e.g.
        ``host.vectors.coverage.Coverage``): ``observer.requant(point, row, n, v, code)`` for each
        component at each point (``point`` in config.STAGES, ``row`` the path or beam, ``v`` the
        exact value in front of the point, ``code`` what the stage produced) and
        ``observer.position(path, n, tau, m, phase)`` for each path and output sample.  None (the
        default): nothing is observed and nothing is computed for it; the bits never depend on it.

    Raises
    ------
    InputError
        `config` is not a Config, or `start_sample` is outside [0, 2**53).
    """

    def __init__(self, config: Config, start_sample: int = 0, observer: Any = None):
        super().__init__(config, start_sample)
        if observer is not None and not all(callable(getattr(observer, m, None)) for m in ("requant", "position")):
            raise InputError(f"observer: {type(observer).__name__} has no requant() and position() methods")
        self._x: list[list[tuple[int, int]]] = [[] for _ in range(config.topology.n_streams)]
        self._observer = observer

    def close(self) -> None:
        """Nothing to release (the reference holds no threads); here so that either emulator can be closed."""

    def _sample(self, stream: int, m: int) -> tuple[int, int]:
        j = m - self._m0
        return self._x[stream][j] if j >= 0 else (0, 0)  # before the stream started: reset zeros

    def _to_rows(self, samples: Any) -> list:
        if hasattr(samples, "tolist"):
            samples = samples.tolist()
        elif hasattr(samples, "list") and hasattr(samples, "shape"):  # a warp array
            flat, (s, n, _) = samples.list(), samples.shape
            samples = [[flat[(i * n + j) * 2 : (i * n + j) * 2 + 2] for j in range(n)] for i in range(s)]
        return samples

    def _compute(self, samples: Any, n_in: int, n_lo: int, n_hi: int, taps: bool) -> BlockResult:
        cfg = self.config
        topo = cfg.topology
        rows = self._to_rows(samples)
        self._check_rows(rows)
        for s, row in enumerate(rows):
            self._x[s].extend((int(iq[0]), int(iq[1])) for iq in row)  # NumPy integers become ints

        n_paths = len(topo.paths)
        fir_out = [[] for _ in range(n_paths)]
        coeffs = [[] for _ in range(n_paths)]
        products = [[] for _ in range(n_paths)]
        positions = [[] for _ in range(n_paths)]  # the resampler tap: (u, tau) per output
        sat = {s: [0] * (topo.n_beams if s == "beam" else n_paths) for s in STAGES}
        for p, (a, pol, t, _b) in enumerate(topo.paths):
            stream = topo.stream_index(a, pol, t)
            for n in range(n_lo, n_hi):
                d = _active_load(self._delay[p], n)
                tau = delay_register(n, d.n, d.tau0, d.tau1, cfg)
                m, phase = position(n, tau, cfg)
                positions[p].append(((m - input_floor(n, cfg)) * cfg.fir.n_phases + phase, tau))
                window = [self._sample(stream, m - TAP_OFFSET + k) for k in range(N_TAPS)]
                x, s_fir = fir_output(window, phase, cfg.fir_table, cfg)
                c, s_c = coeff_value(n, _active_load(self._coeff[p], n).regs, cfg)
                y, s_p = cmul(x, c, cfg)
                if self._observer is not None:
                    self._observe_path(p, n, tau, m, phase, window, _active_load(self._coeff[p], n).regs, x, c, y)
                fir_out[p].append(x)
                coeffs[p].append(c)
                products[p].append(y)
                sat["fir"][p] += s_fir
                sat["coeff"][p] += s_c
                sat["product"][p] += s_p

        beams = []
        for j in range(topo.n_beams):
            members = [p for p, path in enumerate(topo.paths) if topo.beam_index(path[1], path[2], path[3]) == j]
            out = []
            for i in range(n_hi - n_lo):
                y, s_b = beam_sum([products[p][i] for p in members], cfg)
                out.append(y)
                sat["beam"][j] += s_b
                if self._observer is not None:
                    for k in (0, 1):
                        self._observer.requant("beam", j, n_lo + i, sum(products[p][i][k] for p in members), y[k])
            beams.append(out)
        tap_data = dict(zip(TAP_STAGES, (positions, fir_out, coeffs, products))) if taps else {}
        return BlockResult(n_lo, n_hi - n_lo, beams, tap_data, sat)

    def _observe_path(self, p, n, tau, m, phase, window, regs, x, c, y) -> None:
        """Hand the observer the exact values in front of the path's three requantization points.

        They are formed again here, as docs/fixed-point.md sections 5-7 write them (the stage
        functions return only the requantized codes); the observer checks each against the code."""
        cfg, obs = self.config, self._observer
        obs.position(p, n, tau, m, phase)
        row = cfg.fir_table[phase]
        for k in (0, 1):
            obs.requant("fir", p, n, sum(h * w[k] for h, w in zip(row, window)), x[k])
        a0, a1, b0, b1 = regs
        t = n % cfg.rates.coeff_period_samples
        shift = cfg.coeff.slope_shift
        obs.requant("coeff", p, n, (a0 << shift) + a1 * t, c[0])
        obs.requant("coeff", p, n, (b0 << shift) + b1 * t, c[1])
        obs.requant("product", p, n, x[0] * c[0] - x[1] * c[1], y[0])
        obs.requant("product", p, n, x[0] * c[1] + x[1] * c[0], y[1])


__all__ = ["ReferenceEmulator", "InputError"]
