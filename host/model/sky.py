"""Where things are on the sky: a celestial source and a LEO satellite on a circular polar orbit.

Directions are ENU unit vectors at the array reference point; times are seconds of scenario time.
The orbit uses a spherical Earth of radius `earth_radius_m` centred straight below the reference
point, in the site's meridian plane (so the ground track passes over the array), with the Earth's
rotation neglected during a pass.  In the Earth-fixed frame it would add 0.37 km/s westward at the
satellite, perpendicular to the 7.70 km/s track: the relative speed grows by 0.12 % (not by the
ratio 5 %), and the track turns 2.8 deg from north-south.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GM_EARTH_M3_S2 = 3.986004418e14
EARTH_RADIUS_M = 6_371_000.0
SIDEREAL_RATE_RAD_S = 7.2921150e-5
ATA_LATITUDE_DEG = 40.817430556


def azel_to_enu(az_deg, el_deg) -> np.ndarray:
    """Azimuth (from north through east) and elevation -> ENU unit vector(s), shape (..., 3)."""
    az, el = np.broadcast_arrays(np.radians(az_deg), np.radians(el_deg))
    return np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)


def enu_to_azel_deg(v) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(v, dtype=float)
    r = np.linalg.norm(v, axis=-1)
    return np.degrees(np.arctan2(v[..., 0], v[..., 1])) % 360.0, np.degrees(np.arcsin(v[..., 2] / r))


def _check_azel(az_deg: float, el_deg: float) -> None:
    if not math.isfinite(az_deg):
        raise ValueError(f"az_deg: {az_deg!r} must be finite")
    if not (math.isfinite(el_deg) and 0.0 < el_deg <= 90.0):
        raise ValueError(f"el_deg: {el_deg!r} must be in (0, 90] degrees (above the horizon)")


def eq1_angular_rate_deg_s(altitude_m: float, el_deg, speed_m_s: float | None = None):
    """The paper's Eq. 1 (flat Earth): theta_dot = (v / h) sin^2(theta)."""
    v = circular_speed_m_s(altitude_m) if speed_m_s is None else speed_m_s
    return np.degrees(v / altitude_m * np.sin(np.radians(el_deg)) ** 2)


def circular_speed_m_s(altitude_m: float, earth_radius_m: float = EARTH_RADIUS_M) -> float:
    return math.sqrt(GM_EARTH_M3_S2 / (earth_radius_m + altitude_m))


@dataclass(frozen=True)
class CelestialSource:
    """A source at (az_deg, el_deg) at time 0; with `sidereal` it then moves with the sky."""

    az_deg: float = 0.0
    el_deg: float = 90.0
    sidereal: bool = True
    latitude_deg: float = ATA_LATITUDE_DEG

    def __post_init__(self) -> None:
        _check_azel(self.az_deg, self.el_deg)
        if not (math.isfinite(self.latitude_deg) and -90 <= self.latitude_deg <= 90):
            raise ValueError(f"latitude_deg: {self.latitude_deg!r} must be in [-90, 90]")

    def direction_enu(self, t_s) -> np.ndarray:
        """(T, 3) unit vectors: the t = 0 direction rotated westward about the celestial pole."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        s0 = azel_to_enu(self.az_deg, self.el_deg)
        if not self.sidereal:
            return np.broadcast_to(s0, (len(t), 3)).copy()
        lat = math.radians(self.latitude_deg)
        k = np.array([0.0, math.cos(lat), math.sin(lat)])  # north celestial pole in ENU
        ang = -SIDEREAL_RATE_RAD_S * t[:, None]
        # Rodrigues: the Earth turns east about k, so the sky turns the other way (sources set in the west).
        return s0 * np.cos(ang) + np.cross(k, s0) * np.sin(ang) + k * (k @ s0) * (1 - np.cos(ang))


@dataclass(frozen=True)
class PolarLeo:
    """A satellite on a circular polar orbit overhead at t = 0, moving north (ENU metres)."""

    altitude_m: float = 350e3
    earth_radius_m: float = EARTH_RADIUS_M

    def __post_init__(self) -> None:
        if not (math.isfinite(self.altitude_m) and self.altitude_m > 0):
            raise ValueError(f"altitude_m: {self.altitude_m!r} must be a positive finite altitude")
        if not (math.isfinite(self.earth_radius_m) and self.earth_radius_m > 0):
            raise ValueError(f"earth_radius_m: {self.earth_radius_m!r} must be positive and finite")

    @property
    def orbit_radius_m(self) -> float:
        return self.earth_radius_m + self.altitude_m

    @property
    def speed_m_s(self) -> float:
        return circular_speed_m_s(self.altitude_m, self.earth_radius_m)

    @property
    def mean_motion_rad_s(self) -> float:
        return self.speed_m_s / self.orbit_radius_m

    def position_enu_m(self, t_s) -> np.ndarray:
        """(T, 3) position relative to the reference point."""
        psi = self.mean_motion_rad_s * np.atleast_1d(np.asarray(t_s, dtype=float))
        r = self.orbit_radius_m
        return np.stack([np.zeros_like(psi), r * np.sin(psi), r * np.cos(psi) - self.earth_radius_m], axis=-1)

    def velocity_enu_m_s(self, t_s) -> np.ndarray:
        psi = self.mean_motion_rad_s * np.atleast_1d(np.asarray(t_s, dtype=float))
        v = self.speed_m_s
        return np.stack([np.zeros_like(psi), v * np.cos(psi), -v * np.sin(psi)], axis=-1)

    def elevation_deg(self, t_s) -> np.ndarray:
        return enu_to_azel_deg(self.position_enu_m(t_s))[1]

    def angular_rate_deg_s(self, t_s) -> np.ndarray:
        """Rate of the line of sight: |v_perp| / range (exact, spherical Earth)."""
        p, v = self.position_enu_m(t_s), self.velocity_enu_m_s(t_s)
        rng = np.linalg.norm(p, axis=-1, keepdims=True)
        u = p / rng
        v_perp = v - np.sum(u * v, axis=-1, keepdims=True) * u
        return np.degrees(np.linalg.norm(v_perp, axis=-1) / rng[..., 0])

    def time_at_elevation_s(self, el_deg: float) -> float:
        """Time after the overhead pass at which the satellite, north of the site, is at `el_deg`."""
        if not (math.isfinite(el_deg) and 0.0 <= el_deg <= 90.0):
            raise ValueError(f"el_deg: {el_deg!r} must be in [0, 90] degrees")
        e = math.radians(el_deg)
        # Triangle Earth centre - site - satellite: geocentric angle psi from the elevation.
        psi = math.acos(self.earth_radius_m * math.cos(e) / self.orbit_radius_m) - e
        return psi / self.mean_motion_rad_s
