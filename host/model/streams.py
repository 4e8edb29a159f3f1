"""Register streams for the IF processor: the delay and coefficient loads of every path.

For a `Tracking` (array, source, LEO, tunings) and an ifproc `Config`, :func:`register_streams`
returns per path the delay loads (n, tau0, tau1) and coefficient loads (n, a0, a1, b0, b1) as
integer codes of the configured formats, each with the output-sample index at which it takes
effect.  Out-of-range values saturate and are counted, never wrapped.

Time: output sample n is at scenario time t0_s + n / fs_out.  Delay loads and coefficient loads
both fall on coefficient epoch boundaries (multiples of rates.coeff_period_samples).

Coefficient of path (antenna j, pol, tuning t, beam b):
    c_j(t) = w_j(t) exp(-2 pi i f_LO,t tau_j(t))
w_j the steering-plus-null weight (host.model.weights) and tau_j the model set delay T0 - g_j - fibre_j
(continuous, in seconds; not the quantized register line): multiplying the baseband by
exp(-2 pi i f_LO tau) turns the baseband delay into a sky-frequency delay (fringe rotation), the
coefficient's triple duty.  The LO phase is set by the physical path, so the model delay cancels it
exactly and the delay registers' rounding costs phase at baseband frequencies only.
Both pols of an antenna get the same coefficient (the geometry is polarization-independent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ifproc.errors import need_int

from .delays import bulk_delay_s, plane_wave_delay_s, set_delay_s, spherical_wave_delay_s
from .geometry import Array, ata350
from .sky import CelestialSource, PolarLeo
from .weights import NullBand, null_weights, phasor, steering_weights

FITS = ("endpoint", "lsq", "minimax")  # the host's line per epoch: coarse to fine (host.sweep's host.fit)
LSQ_NODES = 4  # samples per epoch for the least-squares line fit
MINIMAX_NODES = 17  # samples per epoch, both ends included, whose largest error the minimax line minimizes
MINIMAX_STEPS = 32  # exchange steps at most: the levelled error grows at each, so a few suffice
QUANTIZE_BLOCK = 1 << 16  # values per quantization block


@dataclass(frozen=True)
class Tracking:
    """What the host tracks and nulls.  One sky frequency (= LO, the band centre) per tuning; each
    beam of a tuning steers by phase toward `beams[b]` (default: every beam at the pointing centre)."""

    array: Array = field(default_factory=ata350)
    source: CelestialSource = field(default_factory=CelestialSource)
    leo: PolarLeo | None = field(default_factory=PolarLeo)
    t0_s: float = 0.0  # scenario time of output sample 0
    tuning_freqs_hz: tuple[float, ...] = (1420e6, 4.0e9, 8.0e9, 11.2e9)
    null_bandwidth_hz: float = 10e6
    depth_db: float = 60.0
    method: str = "tikhonov"
    beams: tuple[CelestialSource, ...] | None = None
    weight_scale: float = 1.0  # |c| of an un-nulled path: 1.0 uses the [-2, 2) range of a0/b0 with headroom
    null_spread_s: float | None = None  # delay spread that sets the null points; None: from the time range
    null_points: int | None = None  # point nulls per band (the paper's 9 over 3 MHz); None: from the delay spread

    def __post_init__(self) -> None:
        if not math.isfinite(self.t0_s):
            raise ValueError(f"t0_s: {self.t0_s!r} must be finite")
        for f in self.tuning_freqs_hz:
            if not (math.isfinite(f) and f > 0):
                raise ValueError(f"tuning_freqs_hz: {f!r} must be a positive frequency")
        if not (math.isfinite(self.weight_scale) and self.weight_scale > 0):
            raise ValueError(f"weight_scale: {self.weight_scale!r} must be positive")
        NullBand(self.tuning_freqs_hz[0], self.null_bandwidth_hz, self.depth_db, method=self.method)

    def band(self, tuning: int) -> NullBand:
        return NullBand(
            self.tuning_freqs_hz[tuning],
            self.null_bandwidth_hz,
            self.depth_db,
            n_points=self.null_points,
            method=self.method,
        )


@dataclass
class RegisterStreams:
    """The loads, load-major: row i of a0 holds the a0 of every column for the load at coeff_n[i].
    Delay columns are antennas (every path of an antenna has the same delay); coefficient columns
    are (tuning, beam, antenna) (both pols share one).  Path p = paths[p] (config.topology.paths
    order) reads delay column path_antenna[p] and coefficient column path_row[p]."""

    paths: tuple[tuple[int, int, int, int], ...]
    delay_n: np.ndarray  # (L,) output-sample index of each delay load
    tau0: np.ndarray  # (L, antennas)
    tau1: np.ndarray
    coeff_n: np.ndarray  # (E,) output-sample index of each coefficient load (epoch starts)
    a0: np.ndarray  # (E, columns)
    a1: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    saturations: dict[str, int]  # out-of-range values per register, saturated (counted per path)
    ideal_c: np.ndarray  # (samples, columns) ideal c_j where the fit sampled it: E + 1 boundaries or E x fit_nodes
    path_row: np.ndarray  # (P,) coefficient column of each path
    path_antenna: np.ndarray  # (P,) delay column of each path

    def path_loads(self, p: int):
        """Path p's loads as Python ints: ([(n, tau0, tau1)], [(n, a0, a1, b0, b1)])."""
        a, r = self.path_antenna[p], self.path_row[p]
        delay = list(zip(self.delay_n.tolist(), self.tau0[:, a].tolist(), self.tau1[:, a].tolist()))
        coeff = list(
            zip(
                self.coeff_n.tolist(),
                self.a0[:, r].tolist(),
                self.a1[:, r].tolist(),
                self.b0[:, r].tolist(),
                self.b1[:, r].tolist(),
            )
        )
        return delay, coeff

    def load_into(self, emulator) -> None:
        """Send every load to an ifproc emulator (Emulator or ReferenceEmulator)."""
        for p, path in enumerate(self.paths):
            delay, coeff = self.path_loads(p)
            for n, tau0, tau1 in delay:
                emulator.load_delay(path, n, tau0, tau1)
            for n, a0, a1, b0, b1 in coeff:
                emulator.load_coeff(path, n, a0, a1, b0, b1)


def quantize(x, fmt, name: str, saturations: dict[str, int], weight=1) -> np.ndarray:
    """Round to nearest code of `fmt` (an ifproc Format), saturating and counting out-of-range values
    (each counted `weight` times: the number of paths that share the value)."""
    x = np.asarray(x)
    # float32 values give the same codes in float32 (the scaling is exact, and so is rint) as long as
    # float32 holds every code exactly; otherwise float64.
    work = np.float32 if x.dtype == np.float32 and max(-fmt.min_int, fmt.max_int) <= 1 << 24 else float
    fits32 = fmt.min_int >= -(1 << 31) and fmt.max_int < (1 << 31)
    codes = np.empty(x.shape, np.int32 if fits32 else np.int64)
    over = np.zeros(x.shape[1:], np.int64)  # per column
    rows = max(1, QUANTIZE_BLOCK // max(1, x[0].size))
    for lo in range(0, len(x), rows):  # row blocks: the float work array stays in cache, no big temporaries
        q = np.multiply(x[lo : lo + rows], 2.0**fmt.frac, dtype=work)
        np.rint(q, out=q)
        over += np.count_nonzero((q < fmt.min_int) | (q > fmt.max_int), axis=0)
        codes[lo : lo + rows] = np.clip(q, fmt.min_int, fmt.max_int, out=q)
    saturations[name] = saturations.get(name, 0) + int(np.sum(over * np.broadcast_to(weight, over.shape)))
    return codes


def coeff_codes(c0, c1, coeff, saturations: dict[str, int], weight=1) -> dict[str, np.ndarray]:
    """Register codes a0, a1, b0, b1 of the lines c(t) = c0 + c1 t (t in output samples since the epoch).

    Each part rounds to the nearest code of ``coeff.c0_format`` (a0, b0) or ``coeff.c1_format`` (a1,
    b1) and saturates, counted in `saturations` per register (:func:`quantize`).  The one encoding
    of coefficient registers: the LEO streams, the tone and the corner traffic use it.
    """
    c0, c1 = np.asarray(c0), np.asarray(c1)
    return {
        name: quantize(x, fmt, name, saturations, weight)
        for name, x, fmt in (
            ("a0", c0.real, coeff.c0_format),
            ("a1", c1.real, coeff.c1_format),
            ("b0", c0.imag, coeff.c0_format),
            ("b1", c1.imag, coeff.c1_format),
        )
    }


def endpoint_registers(w0: complex, w1: complex, period: int, coeff) -> tuple[int, int, int, int]:
    """(a0, a1, b0, b1) of one epoch whose line runs from `w0` at its start to `w1` one period later."""
    codes = coeff_codes([w0], [(w1 - w0) / period], coeff, {})
    return tuple(int(codes[k][0]) for k in ("a0", "a1", "b0", "b1"))


def fit_nodes(fit: str, period: int) -> np.ndarray:
    """Offsets (output samples since the epoch start) at which `fit` samples the ideal coefficient.

    ``endpoint``: the start (the line runs to the next epoch's start, sampled as that epoch's);
    ``lsq``: LSQ_NODES interior nodes; ``minimax``: MINIMAX_NODES over the whole epoch, both ends included.
    """
    if fit == "endpoint":
        return np.zeros(1)
    if fit == "lsq":
        return (np.arange(LSQ_NODES) + 0.5) * period / LSQ_NODES
    return np.linspace(0.0, period, MINIMAX_NODES)


def minimax_line(t, y) -> tuple[np.ndarray, np.ndarray]:
    """The line c0 + c1 t with the smallest largest error max_k |y_k - c0 - c1 t_k|, per column of `y`.

    Remez exchange on the nodes: the best line's error alternates in sign with equal magnitude at
    three nodes (the reference); the line levelled on a reference is solved in closed form, and the
    node of largest error replaces the reference node that keeps the signs alternating, until no
    node exceeds the levelled error.  The levelled error grows at every step, so the exchange ends
    (MINIMAX_STEPS at most; a handful in practice).

    Parameters
    ----------
    t : array_like, shape (K,)
        Increasing nodes, K >= 3.
    y : array_like, shape (K, M)
        Real values at the nodes, one column per line.

    Returns
    -------
    c0, c1 : ndarray, shape (M,)
        Value at t = 0 and slope of each column's line.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    k, m = y.shape
    cols = np.arange(m)
    tol = 1e-12 * np.max(np.abs(y), axis=0)  # rounding of the levelled solve, relative to the data
    ref = np.empty((3, m), np.intp)
    ref[0], ref[1], ref[2] = 0, k // 2, k - 1
    for _ in range(MINIMAX_STEPS):
        tr, yr = t[ref], y[ref, cols]
        c1 = (yr[2] - yr[0]) / (tr[2] - tr[0])  # errors at references 0 and 2 are equal (+h)
        h = 0.5 * ((yr[0] - c1 * tr[0]) - (yr[1] - c1 * tr[1]))  # ... and -h at reference 1
        c0 = yr[0] - c1 * tr[0] - h
        err = y - c0 - c1 * t[:, None]
        j = np.argmax(np.abs(err), axis=0)
        ej = err[j, cols]
        active = np.abs(ej) > np.abs(h) * (1 + 1e-12) + tol
        if not active.any():
            break
        p = (j > ref[0]).astype(int) + (j > ref[1]) + (j > ref[2])  # where j falls among the references
        same = np.sign(ej) == np.where(h >= 0, 1.0, -1.0)  # the sign of references 0 and 2
        r0, r1, r2 = ref
        new = np.stack(
            [
                np.where((p == 0) | ((p == 1) & same), j, np.where((p == 3) & ~same, r1, r0)),
                np.where(
                    (p == 0) & ~same,
                    r0,
                    np.where(((p == 1) & ~same) | ((p == 2) & ~same), j, np.where((p == 3) & ~same, r2, r1)),
                ),
                np.where((p == 0) & ~same, r1, np.where(((p == 2) & same) | (p == 3), j, r2)),
            ]
        )
        ref = np.where(active, new, ref)
    return c0, c1


def _rel_delays(sc: Tracking, t_s: np.ndarray, antennas: np.ndarray):
    """Per time: pointing direction (T, 3), the pointing centre's g (T, N) and the LEO's residual dg (T, N)."""
    enu = sc.array.enu_m[antennas]
    s = sc.source.direction_enu(t_s)
    g_src = plane_wave_delay_s(enu, s)
    dg_leo = None if sc.leo is None else spherical_wave_delay_s(enu, sc.leo.position_enu_m(t_s)) - g_src
    return s, g_src, dg_leo


def coefficients(sc: Tracking, t_s, antennas, members, applied_delay_s) -> np.ndarray:
    """Ideal c_j(t) (T, M, N) for `antennas` and beams members = [(tuning, beam), ...] that use them;
    applied_delay_s (T, N) is the delay the registers apply."""
    t_s = np.asarray(t_s, dtype=float)
    tunings = sorted({t for t, _ in members})
    freqs = np.array([sc.tuning_freqs_hz[t] for t, _ in members])
    _, g_src, dg_leo = _rel_delays(sc, t_s, antennas)
    enu = sc.array.enu_m[antennas]
    if sc.beams is None:
        w0 = np.full((1, len(members), len(antennas)), sc.weight_scale, np.complex64)
    else:
        if len(sc.beams) < 1 + max(b for _, b in members):
            raise ValueError(
                f"beams: {len(sc.beams)} beam directions given, the topology needs "
                f"{1 + max(b for _, b in members)} per tuning"
            )
        dg_beam = {b: plane_wave_delay_s(enu, sc.beams[b].direction_enu(t_s)) - g_src for b in {b for _, b in members}}
        w0 = np.empty((len(t_s), len(members), len(antennas)), np.complex64)
        for m, ((_, b), f) in enumerate(zip(members, freqs)):
            w0[:, m] = steering_weights(dg_beam[b], f, sc.weight_scale, np.complex64)
    if dg_leo is not None:
        band = next(sc.band(t) for t in tunings)  # every tuning's band is validated; they share the width
        w = null_weights(
            w0,
            dg_leo,
            band,
            sc.null_spread_s,
            centres_hz=freqs,
            dtype=np.complex64,
            out=w0 if len(w0) == len(t_s) else None,
        ).weights  # in place: one array fewer to fault in
    else:
        w = np.repeat(w0, len(t_s), axis=0) if len(w0) == 1 else w0
    applied = np.asarray(applied_delay_s, dtype=float)
    fringe = {t: phasor(-sc.tuning_freqs_hz[t] * applied, np.complex64) for t in tunings}  # (T, N) each
    for m, (t, _) in enumerate(members):
        w[:, m] *= fringe[t]
    return w


def register_streams(cfg, sc: Tracking, first_epoch: int, n_epochs: int, fit: str = "endpoint") -> RegisterStreams:
    """Delay and coefficient loads of every path of `cfg` for epochs [first_epoch, first_epoch + n_epochs)."""
    if fit not in FITS:
        raise ValueError(f"fit: {fit!r} is not one of {FITS}")
    first_epoch = need_int(first_epoch, "first_epoch", 0)
    n_epochs = need_int(n_epochs, "n_epochs", 1)
    topo, rates = cfg.topology, cfg.rates
    if topo.n_antennas > len(sc.array):
        raise ValueError(
            f"topology.n_antennas: {topo.n_antennas} exceeds the scenario array's {len(sc.array)} antennas"
        )
    if topo.n_tunings > len(sc.tuning_freqs_hz):
        raise ValueError(f"tuning_freqs_hz: {len(sc.tuning_freqs_hz)} frequencies for {topo.n_tunings} tunings")
    period = rates.coeff_period_samples
    fs_in, fs_out = float(rates.fs_in_hz), float(rates.fs_out_hz)
    sats: dict[str, int] = {}

    # Delay: one line per epoch between the quantized set delays at its ends, so that a line ends
    # within period / 2**rate_shift LSB of the next tau0 and the applied delay is continuous.
    n_b = (first_epoch + np.arange(n_epochs + 1)) * period
    t_b = sc.t0_s + n_b / fs_out
    ants = np.arange(topo.n_antennas)
    sub = sc.array.subset([sc.array.names[i] for i in ants])
    tau_in = set_delay_s(sub, sc.source.direction_enu(t_b), bulk_delay_s(sc.array)) * fs_in  # input samples
    paths_per_ant = np.bincount([a for a, _, _, _ in topo.paths], minlength=topo.n_antennas)
    tau0_a = quantize(tau_in[:-1], cfg.delay.tau0_format, "tau0", sats, paths_per_ant)  # (E, N)
    tau_end = quantize(tau_in[-1:], cfg.delay.tau0_format, "tau0 (end, not loaded)", {})
    ends = np.concatenate([tau0_a[1:], tau_end]).astype(np.int64)
    tau1_a = quantize(
        (ends - tau0_a) / 2.0**cfg.delay.frac_bits / period, cfg.delay.tau1_format, "tau1", sats, paths_per_ant
    )

    # Coefficient samples: the epoch boundaries (endpoint) or the fit's nodes in every epoch.
    dn = fit_nodes(fit, period)
    rows_n = n_b if fit == "endpoint" else (n_b[:-1, None] + dn[None, :]).ravel()
    t_c = sc.t0_s + rows_n / fs_out
    # The fringe term uses the model delay, not the quantized register line: the LO phase of each
    # antenna is set by the physical path (g_j), so exp(-2 pi i f_LO tau_model) cancels it exactly and
    # the delay registers' rounding then costs phase only at baseband frequencies, not at f_LO.
    model = set_delay_s(sub, sc.source.direction_enu(t_c), bulk_delay_s(sc.array))

    # One coefficient column per (tuning, beam, antenna): both pols share it, so fit and quantize once.
    col_of: dict[tuple[int, int, int], int] = {}
    for t in range(topo.n_tunings):
        for b in range(topo.beams_per_tuning):
            col_of.update({(t, b, a): len(col_of) + i for i, a in enumerate(topo.subset(t, b))})
    c_all = np.empty((len(rows_n), len(col_of)), np.complex64)  # ~1e-7: far below the 2**-16 register LSB
    groups: dict[tuple[int, ...], list[tuple[int, int]]] = {}
    for t in range(topo.n_tunings):
        for b in range(topo.beams_per_tuning):
            groups.setdefault(topo.subset(t, b), []).append((t, b))
    for subset, members in groups.items():  # beams over the same antennas share one Gram matrix
        idx = np.asarray(subset)
        c = coefficients(sc, t_c, idx, members, model[:, idx])  # (T, M, n)
        for m, (t, b) in enumerate(members):
            col = col_of[(t, b, subset[0])]
            c_all[:, col : col + len(subset)] = c[:, m, :]
    if fit == "endpoint":
        c0 = c_all[:-1]
        c1 = c_all[1:] - c0
        c1 /= period
    elif fit == "lsq":
        # Least squares line over the nodes of each epoch: slope = cov(t, c) / var(t).
        cs = c_all.reshape(n_epochs, LSQ_NODES, -1)
        x = (dn - dn.mean())[None, :, None]
        c1 = np.sum(cs * x, axis=1) / np.sum(x * x)
        c0 = cs.mean(axis=1) - c1 * dn.mean()
    else:
        # Minimax line per register (a and b are separate lines) over the epoch's nodes.
        cs = c_all.reshape(n_epochs, MINIMAX_NODES, -1).transpose(1, 0, 2).reshape(MINIMAX_NODES, -1)
        re, im = (minimax_line(dn, part) for part in (cs.real, cs.imag))
        c0 = (re[0] + 1j * im[0]).reshape(n_epochs, -1)
        c1 = (re[1] + 1j * im[1]).reshape(n_epochs, -1)
    path_row = np.array([col_of[(t, b, a)] for a, _, t, b in topo.paths])
    reps = np.bincount(path_row, minlength=c_all.shape[1])  # paths per column: saturations count per path
    codes = coeff_codes(c0, c1, cfg.coeff, sats, reps)
    coeff_n = n_b[:-1].astype(np.int64)
    return RegisterStreams(
        paths=topo.paths,
        delay_n=coeff_n,
        tau0=tau0_a,
        tau1=tau1_a,
        coeff_n=coeff_n,
        saturations=sats,
        ideal_c=c_all,
        path_row=path_row,
        path_antenna=np.array([a for a, _, _, _ in topo.paths]),
        **codes,
    )


def stream_value(streams: RegisterStreams, cfg, n) -> np.ndarray:
    """The coefficient (len(n), paths) the registers give at output samples n (float, before coeff.out)."""
    n = np.asarray(n)
    e = np.searchsorted(streams.coeff_n, n, side="right") - 1
    if np.any(e < 0):
        raise ValueError("n: a sample precedes the first coefficient load")
    t = n - streams.coeff_n[e]
    s0, s1 = 2.0**-cfg.coeff.c0_format.frac, 2.0**-cfg.coeff.c1_format.frac
    t = t[:, None]
    a = streams.a0[e] * s0 + streams.a1[e] * s1 * t
    b = streams.b0[e] * s0 + streams.b1[e] * s1 * t
    return (a + 1j * b)[:, streams.path_row]
