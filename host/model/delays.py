"""Geometric and set delays.

Sign convention: g_j is the arrival time at antenna j minus the arrival time at the reference point
(negative for an antenna displaced toward the emitter).  The IF processor's set delay aligns the
pointing centre: tau_j = T0 - g_j - fibre_j, with one bulk T0 for the whole array chosen so that
tau_j > 0 for every direction above the horizon (the paper's factor 2 for positivity, Eq. 3).
"""

from __future__ import annotations

import numpy as np

from .geometry import C_M_S, Array


def plane_wave_delay_s(enu_m, direction_enu) -> np.ndarray:
    """Far field: g_j = -(r_j . s) / c for unit direction(s) s; (T, 3) -> (T, N)."""
    s = np.atleast_2d(np.asarray(direction_enu, dtype=float))
    return -(s @ np.asarray(enu_m, dtype=float).T) / C_M_S


def spherical_wave_delay_s(enu_m, emitter_enu_m) -> np.ndarray:
    """Near field: g_j = (|e - r_j| - |e|) / c, exact path lengths from emitter(s) e; (T, 3) -> (T, N)."""
    e = np.atleast_2d(np.asarray(emitter_enu_m, dtype=float))
    r = np.asarray(enu_m, dtype=float)
    if np.any(np.linalg.norm(e, axis=-1) <= 0):
        raise ValueError("emitter_enu_m: an emitter at the reference point has no direction")
    # |e - r| - |e| = (|r|^2 - 2 e.r) / (|e - r| + |e|): no cancellation for distant emitters.
    e_norm = np.linalg.norm(e, axis=-1)[:, None]
    num = np.sum(r * r, axis=-1)[None, :] - 2 * (e @ r.T)
    return num / (np.linalg.norm(e[:, None, :] - r[None, :, :], axis=-1) + e_norm) / C_M_S


def fraunhofer_distance_m(aperture_m: float, wavelength_m: float) -> float:
    """2 D^2 / lambda: closer than this an emitter's wavefront is not plane across the aperture."""
    return 2.0 * aperture_m**2 / wavelength_m


def bulk_delay_s(array: Array, margin_s: float = 50e-9) -> float:
    """T0: the largest g_j + fibre_j any direction can need (g_j <= |r_j| / c), plus a margin."""
    return float(np.max(np.linalg.norm(array.enu_m, axis=1) / C_M_S + array.fibre_delay_s)) + margin_s


def set_delay_s(array: Array, direction_enu, bulk_s: float | None = None) -> np.ndarray:
    """(T, N) delays that align a plane wave from direction(s) (T, 3) at the beamformer."""
    t0 = bulk_delay_s(array) if bulk_s is None else bulk_s
    tau = t0 - plane_wave_delay_s(array.enu_m, direction_enu) - array.fibre_delay_s
    if np.any(tau <= 0):
        raise ValueError(f"bulk_s: {t0!r} s is too small: a set delay would be negative")
    return tau
