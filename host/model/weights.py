"""Beamformer weights: steering plus wideband nulls, and the beam response they give.

Narrowband model of the single-tap beamformer after the set delays have aligned the pointing
centre: a plane or spherical wave whose residual delay at antenna j is dg_j (its g_j minus the
pointing centre's) reaches the beam sum with response  B(f) = sum_j w_j exp(-2 pi i f dg_j)  at
sky frequency f.  The coefficient loaded into the IF processor is w_j times the fringe-rotation
term of the model set delay (host.model.streams).

Nulls: K point constraints C w = 0, C_kj = exp(-2 pi i f_k dg_j), at frequencies spaced at a
fraction of 1/(delay spread) across the null band, and the minimum-norm change to the steering
weights w0 that meets them in the numerically significant subspace.  With the Gram matrix
G = C C^H = U diag(lam) U^H (Hermitian Toeplitz: equispaced f_k) and u = C w0,

    w = w0 - C^H U diag(h(lam)) U^H u,
    "tikhonov": h = 1 / (lam + delta^2)     (argmin |w - w0|^2 + |C w|^2 / delta^2: smooth in time)
    "svd":      h = 1 / lam if lam > delta^2 else 0   (projection onto the significant null space)

delta^2 = 4 N 10^(-depth_db / 10) (:func:`regularization`): the rows of C are unit phasors, and a
singular direction of C with singular value s keeps the residual delta^2 s / (s^2 + delta^2) |v^H w0|
<= (delta / 2) ||w0|| (at s = delta; ||.|| the Euclidean norm of the N-vector), while the beam
maximum of phase-only steering weights is sqrt(N) ||w0||: so delta = 2 sqrt(N) 10^(-depth_db / 20)
keeps every constraint's residual at least depth_db below the beam maximum, whatever the weights'
scale.  "iterated" is the paper's method [Harp 2002]: point nulls
imposed one at a time, sweep after sweep, until every point is depth_db below the beam maximum
(Gauss-Seidel on G y = u, w = w0 - C^H y); it stops at a different sweep from one time to the
next, so its weights step where the regularized ones are smooth.  docs/host.md compares them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ifproc.errors import ConfigError, need_int

METHODS = ("tikhonov", "svd", "iterated")
CHUNK_ELEMENTS = 1 << 18  # complex elements per (T, K, N) work block: stays in cache
# "iterated" loops in Python over points and sweeps of (T, K, B) arrays: 4x larger time blocks
# amortize the loops (measured fastest of 1x, 4x, 16x; larger blocks slow the products down).
ITERATED_CHUNK_FACTOR = 4
MAX_SWEEPS = 10_000  # a safety net: at 50-60 dB the ATA-350's nulls here take 7-100 sweeps


@dataclass(frozen=True)
class NullBand:
    """A wideband null: `bandwidth_hz` around `centre_hz` (sky frequency), at `depth_db` below the beam."""

    centre_hz: float
    bandwidth_hz: float
    depth_db: float = 60.0
    points_per_delay_spread: float = 2.0  # null-point spacing = 1 / (this x delay spread)
    n_points: int | None = None  # force a count (the paper: 9), else from the delay spread
    method: str = "tikhonov"
    tuning_bandwidth_hz: float = 0.9 * 103e6  # usable 90% of the 103 MS/s complex band
    min_source_gain: float = 0.5  # refuse nulls that would cost more than 6 dB toward the source

    def __post_init__(self) -> None:
        # Each error carries its field (ConfigError.field): host.scenario names it by its own field.
        if not (math.isfinite(self.centre_hz) and self.centre_hz > 0):
            raise ConfigError("must be a positive frequency", field="centre_hz", value=self.centre_hz)
        if not (math.isfinite(self.bandwidth_hz) and self.bandwidth_hz >= 0):
            raise ConfigError("must be >= 0", field="bandwidth_hz", value=self.bandwidth_hz)
        if self.bandwidth_hz > self.tuning_bandwidth_hz:
            raise ConfigError(
                f"the null band {self.bandwidth_hz / 1e6:g} MHz is wider than the "
                f"tuning's usable bandwidth {self.tuning_bandwidth_hz / 1e6:g} MHz",
                field="bandwidth_hz",
            )
        if not (math.isfinite(self.depth_db) and self.depth_db > 0):
            raise ConfigError("must be a positive number of dB", field="depth_db", value=self.depth_db)
        if self.method not in METHODS:
            raise ConfigError(f"is not one of {METHODS}", field="method", value=self.method)
        if self.n_points is not None:
            object.__setattr__(self, "n_points", need_int(self.n_points, "n_points", 1))
        if not self.points_per_delay_spread > 0:
            raise ConfigError("must be positive", field="points_per_delay_spread", value=self.points_per_delay_spread)

    def frequencies_hz(self, delay_spread_s: float) -> np.ndarray:
        """Equispaced null points: the response across the band is a sum of exponentials with delays
        within `delay_spread_s`, so it varies on a 1/spread frequency scale; sample it finer than that."""
        if self.n_points is not None:
            k = self.n_points
        else:
            k = max(2, math.ceil(self.points_per_delay_spread * self.bandwidth_hz * delay_spread_s) + 1)
        if self.bandwidth_hz == 0 or k == 1:
            return np.array([self.centre_hz])
        return np.linspace(self.centre_hz - self.bandwidth_hz / 2, self.centre_hz + self.bandwidth_hz / 2, k)


def delay_spread_s(rel_delay_s) -> float:
    d = np.atleast_2d(rel_delay_s)
    return float(np.max(d.max(axis=-1) - d.min(axis=-1)))


def phasor(cycles, dtype=np.complex128) -> np.ndarray:
    """exp(2 pi i cycles).  The whole cycles go first, in float64 (phases reach ~1e5 cycles at 11 GHz),
    so that complex64 can take float32 sin/cos of the fraction: SIMD, ~10x faster than a complex exp,
    and within ~1e-7 of it."""
    frac = np.asarray(cycles, dtype=float)
    frac = frac - np.rint(frac)
    frac *= 2 * np.pi
    out = np.empty(frac.shape, dtype)
    ph = frac.astype(out.real.dtype, copy=False)
    np.cos(ph, out=out.real)
    np.sin(ph, out=out.imag)
    return out


def steering_weights(rel_delay_s, freq_hz: float, scale: float = 1.0, dtype=np.complex128) -> np.ndarray:
    """Phase-only weights that point the beam (at freq_hz) where the residual delays are rel_delay_s."""
    w = phasor(freq_hz * np.asarray(rel_delay_s, dtype=float), dtype)
    if scale != 1.0:
        w *= scale
    return w


def beam_response(w, rel_delay_s, freqs_hz) -> np.ndarray:
    """B(f) = sum_j w_j exp(-2 pi i f dg_j); w (T, B, N), dg (T, N), f (F,) -> (T, B, F)."""
    w = np.asarray(w, dtype=complex)
    w = w.reshape((1,) * (3 - w.ndim) + w.shape) if w.ndim < 3 else w
    dg = np.atleast_2d(rel_delay_s)
    f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    t_n = max(len(dg), len(w))
    out = np.empty((t_n, w.shape[1], len(f)), complex)
    step = max(1, CHUNK_ELEMENTS // (len(f) * dg.shape[1]))
    for lo in range(0, t_n, step):
        sl = slice(lo, lo + step)
        dgs = np.broadcast_to(dg, (t_n, dg.shape[1]))[sl]
        ws = np.broadcast_to(w, (t_n,) + w.shape[1:])[sl]
        a = np.exp(-2j * np.pi * f[None, :, None] * dgs[:, None, :])  # (t, F, N)
        out[sl] = np.einsum("tbn,tfn->tbf", ws, a)
    return out


@dataclass(frozen=True)
class Nulled:
    """Nulled weights (T, B, N), the source gain (T, B) from the closed form, the constraints used
    and, for the "iterated" method, the sweeps it took."""

    weights: np.ndarray
    source_gain: np.ndarray  # voltage gain toward each beam's own direction at the band centre, re w0
    freqs_hz: np.ndarray
    sweeps: np.ndarray | None = None  # (T, B) sweeps the "iterated" method took; None for the others

    @property
    def source_gain_db(self) -> np.ndarray:
        return 20 * np.log10(self.source_gain)


def null_weights(
    w0, rfi_rel_delay_s, band: NullBand, spread_s: float | None = None, centres_hz=None, dtype=np.complex128, out=None
) -> Nulled:
    """Minimum-norm change of steering weights w0 ((B, N) or (T, B, N)) that nulls an emitter with
    residual delays rfi_rel_delay_s (T, N) over `band`.  Vectorized over time and beams.

    centres_hz (B,): a null-band centre per beam (tunings at different sky frequencies, the same
    bandwidth); default band.centre_hz.  The null points of beam b are centre_b + o_k with common
    offsets o_k, so C_b = Z diag(e_b), Z_kj = exp(-2 pi i o_k dg_j), e_bj = exp(-2 pi i centre_b dg_j),
    and every beam shares the Gram matrix G = Z Z^H: one Toeplitz build and one solve per time.

    dtype: of the (T, K, N) and (T, B, N) work arrays.  complex64 halves the memory traffic and keeps
    the weights to ~1e-6 rms (worst ~3e-5 where the correction is largest), against the 2**-16 LSB
    of the registers; the K x K solve stays in complex128, and the regularization delta^2 bounds its
    sensitivity to the rounding of G.

    out: a (T, B, N) array of `dtype` for the weights; it may be w0 itself (each time block of w0 is
    read before its weights are written)."""
    dg = np.atleast_2d(np.asarray(rfi_rel_delay_s, dtype=float))
    w0 = np.asarray(w0)
    w0 = w0 if np.iscomplexobj(w0) else w0.astype(dtype)  # complex64 stays so: no (T, B, N) upcast
    w0 = w0[None] if w0.ndim == 2 else w0
    if w0.ndim != 3 or w0.shape[-1] != dg.shape[-1]:
        raise ValueError(f"w0: shape {w0.shape} must be (B, N) or (T, B, N) with N = {dg.shape[-1]} antennas")
    if not (np.all(np.isfinite(dg)) and np.all(np.isfinite(w0))):
        raise ValueError("rfi_rel_delay_s/w0: contain non-finite values")
    n_beam = w0.shape[1]
    centres = np.full(n_beam, band.centre_hz) if centres_hz is None else np.asarray(centres_hz, dtype=float)
    if centres.shape != (n_beam,):
        raise ValueError(f"centres_hz: need one centre per beam ({n_beam}), got shape {centres.shape}")
    uniq, which = np.unique(centres, return_inverse=True)
    offsets = band.frequencies_hz(delay_spread_s(dg) if spread_s is None else spread_s) - band.centre_hz
    t_n, n_ant, k_n = max(len(dg), len(w0)), dg.shape[1], len(offsets)
    df = offsets[1] - offsets[0] if k_n > 1 else 0.0

    w = np.empty((t_n, n_beam, n_ant), dtype) if out is None else out
    if w.shape != (t_n, n_beam, n_ant) or w.dtype != dtype:
        raise ValueError(
            f"out: shape {w.shape} and dtype {w.dtype} must be {(t_n, n_beam, n_ant)} and {np.dtype(dtype)}"
        )
    gain = np.empty((t_n, n_beam))
    sweeps = np.zeros((t_n, n_beam), int) if band.method == "iterated" else None
    kk = np.arange(k_n)
    lag = kk[:, None] - kk[None, :]
    chunk = CHUNK_ELEMENTS * (ITERATED_CHUNK_FACTOR if band.method == "iterated" else 1)
    step = max(1, chunk // (k_n * n_ant))
    for lo in range(0, t_n, step):
        sl = slice(lo, min(lo + step, t_n))
        d = np.broadcast_to(dg, (t_n, n_ant))[sl]
        ws = np.asarray(np.broadcast_to(w0, (t_n, n_beam, n_ant))[sl], dtype)
        norm2 = np.sum(ws.real**2 + ws.imag**2, axis=-1, dtype=float)  # (t, B)
        d2 = np.full_like(norm2, regularization(band, n_ant))
        z = phasor(-df * d, dtype)
        zk = np.empty((len(d), k_n, n_ant), dtype)
        zk[:, 0] = phasor(-offsets[0] * d, dtype)
        for k in range(1, k_n):  # exp(-2 pi i o_k dg) by recurrence: one multiply per element, no exp
            np.multiply(zk[:, k - 1], z, out=zk[:, k])
        r = (zk @ zk[:, 0, :, None].conj())[..., 0].astype(complex)  # G[k, l] = r[k - l]: Toeplitz, O(K N)
        g = np.where(lag >= 0, r[:, np.abs(lag)], r[:, np.abs(lag)].conj())
        e = phasor(-uniq[None, :, None] * d[:, None, :], dtype)[:, which]  # one phasor per centre
        u = (zk @ np.swapaxes(e * ws, 1, 2)).astype(complex)  # (t, K, B) = C_b w0_b
        if band.method == "tikhonov":
            # Solve (G + delta^2 I) y = u: one factorization for all beams when they share delta.  Equal
            # |w0| agree only to the rounding of the weights (~1e-8 relative in complex64); a relative
            # change eps of delta^2 moves y by at most eps relative (|(G + delta^2 I)^-1| <= 1 / delta^2),
            # so 1e-6 stays below the work precision.  Otherwise one eigendecomposition of the shared G
            # serves every beam's delta.
            if np.allclose(d2, d2[:, :1], rtol=1e-6, atol=0.0):
                y = np.linalg.solve(g + d2[:, 0, None, None] * np.eye(k_n), u)
            else:
                lam, u_mat = np.linalg.eigh(g)
                y = u_mat @ ((np.swapaxes(u_mat.conj(), 1, 2) @ u) / (lam[:, :, None] + d2[:, None, :]))
        elif band.method == "iterated":
            y, sweeps[sl] = _iterated_point_nulls(g, u, norm2, n_ant, band.depth_db)
        else:
            lam, u_mat = np.linalg.eigh(g)
            proj = np.swapaxes(u_mat.conj(), 1, 2) @ u  # U^H u
            keep = lam[:, :, None] > d2[:, None, :]
            y = u_mat @ (np.where(keep, 1.0 / np.maximum(lam[:, :, None], 1e-300), 0.0) * proj)
        # C_b^H y_b = conj(e_b * (y_b^H Z)): a product with Z as stored, conjugating only small factors.
        corr = np.swapaxes(y.conj().astype(dtype), 1, 2) @ zk
        corr *= e
        np.subtract(ws, np.conjugate(corr, out=corr), out=w[sl])
        # Closed form of the source gain: 1 - u^H y / |w0|^2 = 1 - sum_i f_i |v_i^H w0|^2 / |w0|^2, with
        # v_i the right singular vectors of C and f_i the filter factors (1 or lam_i / (lam_i + delta^2)).
        if band.method == "iterated":
            # The iteration stops short of convergence, so u^H y keeps an imaginary part (~1e-5): the
            # source response is complex.  Turn each beam's phase reference to make it real, as the
            # other methods' is by construction; the nulls, a ratio of responses, do not change.
            src = 1.0 - np.sum(u.conj() * y, axis=1) / norm2
            gain[sl] = np.abs(src)
            w[sl] *= (np.conj(src) / gain[sl]).astype(dtype)[:, :, None]
        else:
            gain[sl] = 1.0 - np.real(np.sum(u.conj() * y, axis=1)) / norm2
    if np.min(gain) < band.min_source_gain:
        t_bad, b_bad = np.unravel_index(np.argmin(gain), gain.shape)
        raise ValueError(
            f"rfi_rel_delay_s: nulling this emitter would cut the source gain to "
            f"{20 * np.log10(max(gain[t_bad, b_bad], 1e-12)):.1f} dB (time index {t_bad}, beam {b_bad}), below the "
            f"{20 * np.log10(band.min_source_gain):.1f} dB allowed (min_source_gain): the constraints are singular "
            "with the source (emitter inside the main beam, or a null band the array cannot resolve)"
        )
    return Nulled(w, gain, band.centre_hz + offsets, sweeps)


def constraint_spectrum(rfi_rel_delay_s, band: NullBand, spread_s: float | None = None) -> np.ndarray:
    """Eigenvalues of G = C C^H (descending, relative to the largest) at one time: how many of the
    null constraints are numerically independent; the rest are what a plain projection inverts."""
    dg = np.atleast_2d(np.asarray(rfi_rel_delay_s, dtype=float))[0]
    freqs = band.frequencies_hz(delay_spread_s(dg) if spread_s is None else spread_s)
    c = np.exp(-2j * np.pi * freqs[:, None] * dg[None, :])
    lam = np.linalg.eigvalsh(c @ c.conj().T)[::-1]
    return lam / lam[0]


def regularization(band: NullBand, n_antennas: int) -> float:
    """delta^2 = 4 N 10^(-depth_db / 10) of `null_weights` (module docstring): the eigenvalue level of
    G = C C^H that separates the constraints imposed (lam >> delta^2) from those left (lam << delta^2)."""
    return 4.0 * n_antennas * 10 ** (-band.depth_db / 10)


def _iterated_point_nulls(g, u, norm2, n_antennas: int, depth_db: float) -> tuple[np.ndarray, np.ndarray]:
    """The paper's iteration: y (T, K, B) with w = w0 - C^H y, every point null at least `depth_db`
    below the beam maximum, and the sweeps each time and beam took.

    Imposing point k exactly projects w onto the hyperplane C_k w = 0: y_k grows by r_k / G_kk, with
    r = C w = u - G y the responses at the points, which then change by one column of G.  Sweeping k
    in frequency order is Gauss-Seidel on G y = u (O(K^2) per sweep, not O(K N)); it converges for
    the consistent, Hermitian semi-definite system even where G is singular.

    Parameters
    ----------
    g : (T, K, K) complex ndarray
        Gram matrices C C^H.
    u : (T, K, B) complex ndarray
        C w0 per beam: the un-nulled responses at the points.
    norm2 : (T, B) ndarray
        |w0|^2 per beam.
    n_antennas : int
        N.
    depth_db : float
        The stop: every |r_k| at most 10^(-depth_db / 20) times the beam maximum, sqrt(N |w0|^2) times
        the current source gain (phase-only steering weights).

    Returns
    -------
    y : (T, K, B) complex ndarray
    sweeps : (T, B) int ndarray

    Raises
    ------
    ValueError
        If some time and beam has not reached the depth after MAX_SWEEPS sweeps.
    """
    y = np.zeros_like(u)
    r = u.copy()
    diag = np.real(np.diagonal(g, axis1=1, axis2=2))  # (T, K): N for unit phasors
    level = 10 ** (-depth_db / 20) * np.sqrt(n_antennas * norm2)  # (T, B)
    sweeps = np.zeros(norm2.shape, int)
    for _ in range(MAX_SWEEPS):
        gain = 1.0 - np.real(np.sum(u.conj() * y, axis=1)) / norm2
        active = np.max(np.abs(r), axis=1) > level * gain  # (T, B); a finished one never changes again
        rows = np.flatnonzero(active.any(axis=1))
        if len(rows) == 0:
            return y, sweeps
        sweeps += active
        ga, ra, ya = g[rows], r[rows], y[rows]
        step = active[rows][:, None, :] / diag[rows][:, :, None]  # (t, K, B): 1 / G_kk while active, else 0
        for k in range(g.shape[1]):
            dy = ra[:, k] * step[:, k]  # (t, B)
            ya[:, k] += dy
            ra -= ga[:, :, k, None] * dy[:, None, :]
        r[rows], y[rows] = ra, ya
    raise ValueError(
        f"depth_db: {depth_db:g} dB not reached by the iterated point nulls in {MAX_SWEEPS} sweeps "
        "(use method 'tikhonov' for this band)"
    )
