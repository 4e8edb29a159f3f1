"""Antenna positions: the ATA-42 from its ITRF coordinates, an ATA-350-like layout, fibre delays.

Positions are local East-North-Up (ENU) metres at the array reference point (the origin); ITRF is
converted on the WGS84 ellipsoid.  The converted ATA-42 table is package data,
host/model/data/ata42_enu.csv (read through importlib.resources, so it works from an installed wheel
and without ../shared); :func:`write_ata42_fixture` regenerates it in the source tree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

C_M_S = 299_792_458.0
WGS84_A_M = 6_378_137.0
WGS84_F = 1.0 / 298.257223563
DISH_DIAMETER_M = 6.1
FIBRE_GROUP_INDEX = 1.468  # SMF-28 at 1310 nm: light in the fibre travels at c / 1.468

# The table as installed (a wheel's site-packages or the editable checkout): what ata42() reads.
ATA42_CSV = files(__package__).joinpath("data", "ata42_enu.csv")
# Source-tree paths, never run-time data: the shared ITRF table beside the checkout and the file
# under version control, which write_ata42_fixture() reads and rewrites in a checkout only.
REPO_ROOT = Path(__file__).resolve().parents[2]  # layout-allow: write_ata42_fixture writes the source tree
SHARED_ITRF_CSV = REPO_ROOT.parent / "shared" / "data" / "ata_antennas_itrf.csv"
ATA42_SOURCE_CSV = REPO_ROOT / "host" / "model" / "data" / "ata42_enu.csv"


def _finite(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].ravel()[0]
        raise ValueError(f"{name}: contains a non-finite value ({bad}); positions must be finite")
    return arr


def geodetic_to_ecef_m(lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
    """WGS84 geodetic latitude, longitude, ellipsoidal height -> ECEF (ITRF) XYZ metres."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    e2 = WGS84_F * (2 - WGS84_F)
    n = WGS84_A_M / math.sqrt(1 - e2 * math.sin(lat) ** 2)  # prime-vertical radius of curvature
    return np.array(
        [
            (n + alt_m) * math.cos(lat) * math.cos(lon),
            (n + alt_m) * math.cos(lat) * math.sin(lon),
            (n * (1 - e2) + alt_m) * math.sin(lat),
        ]
    )


def ecef_to_enu_m(xyz_m, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
    """ECEF XYZ (..., 3) -> ENU (..., 3) at the geodetic reference point (rotation of the offset)."""
    xyz = _finite("xyz_m", xyz_m)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    rot = np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])
    return (xyz - geodetic_to_ecef_m(lat_deg, lon_deg, alt_m)) @ rot.T


def _sexagesimal_deg(text: str) -> float:
    d, m, s = (float(x) for x in text.strip().split(":"))
    sign = -1.0 if text.strip().startswith("-") else 1.0
    return sign * (abs(d) + m / 60 + s / 3600)


def read_itrf_csv(path: Path = SHARED_ITRF_CSV):
    """(names, xyz_m (N, 3), (lat_deg, lon_deg, alt_m), comment lines) from the shared ITRF table."""
    comments, rows = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("#"):
            comments.append(line[1:].strip())
        elif line.strip() and not line.startswith("name,"):
            rows.append(line.split(","))
    ref = next(c for c in comments if c.startswith("Array reference point"))
    lat = _sexagesimal_deg(ref.split("latitude")[1].split(",")[0])
    lon = _sexagesimal_deg(ref.split("longitude")[1].split(",")[0])
    alt = float(ref.split("altitude")[1].split("m")[0])
    names = tuple(r[0] for r in rows)
    xyz = np.array([[float(v) for v in r[2:5]] for r in rows])
    return names, xyz, (lat, lon, alt), comments


def write_ata42_fixture(src: Path = SHARED_ITRF_CSV, dst: Path | None = None) -> None:
    """Convert the shared ITRF table to ENU and write it, with its provenance, to `dst`: by default
    the source tree's host/model/data/ata42_enu.csv, which needs a checkout (pyproject.toml beside host/):
    from an installed (non-editable) package pass `dst`, rather than rewrite site-packages."""
    if dst is None:
        if not (REPO_ROOT / "pyproject.toml").is_file():
            raise ValueError(
                f"dst: {ATA42_SOURCE_CSV} is not in a source checkout (host/ is installed under {REPO_ROOT}); pass dst"
            )
        dst = ATA42_SOURCE_CSV
    names, xyz, (lat, lon, alt), comments = read_itrf_csv(src)
    enu = ecef_to_enu_m(xyz, lat, lon, alt)
    lines = [
        "# ATA-42 antenna positions, local East-North-Up metres at the array reference point.",
        f"# Converted by host.model.geometry.write_ata42_fixture from {src.name} (WGS84 ellipsoid, "
        "rotation of the ITRF offset from the reference point), whose header reads:",
    ]
    lines += [f"#   {c}" for c in comments]
    lines.append(f"# reference_deg_m: lat {lat:.9f}, lon {lon:.9f}, alt {alt:.3f}")
    lines.append("name,east_m,north_m,up_m")
    lines += [f"{n},{e:.4f},{no:.4f},{u:.4f}" for n, (e, no, u) in zip(names, enu)]
    Path(dst).write_text("\n".join(lines) + "\n")


def fibre_delays_s(enu_m, seed: int = 42) -> np.ndarray:
    """Deterministic per-antenna fibre delays: a trench from the central building (at the reference
    point) routed 25% longer than the straight line, plus 5-20 m of random slack per antenna.
    For a 500 m radius that is at most ~3.2 us (~490 samples at 155 MS/s), within the paper's
    allowance of twice the geometric delay (Eq. 3)."""
    enu = _finite("enu_m", enu_m)
    rng = np.random.default_rng(seed)
    length_m = 1.25 * np.hypot(enu[:, 0], enu[:, 1]) + rng.uniform(5.0, 20.0, len(enu))
    return length_m * FIBRE_GROUP_INDEX / C_M_S


@dataclass(frozen=True)
class Array:
    """Antennas: names, ENU positions (N, 3) in metres, fibre delays (N,) in seconds."""

    names: tuple[str, ...]
    enu_m: np.ndarray
    fibre_delay_s: np.ndarray
    dish_diameter_m: float = DISH_DIAMETER_M

    def __post_init__(self) -> None:
        enu = _finite("enu_m", self.enu_m)
        fib = _finite("fibre_delay_s", self.fibre_delay_s)
        if enu.ndim != 2 or enu.shape[1] != 3 or enu.shape[0] != len(self.names):
            raise ValueError(f"enu_m: shape {enu.shape} must be ({len(self.names)}, 3), one row per antenna")
        if fib.shape != (len(self.names),) or np.any(fib <= 0):
            raise ValueError(f"fibre_delay_s: need {len(self.names)} positive delays, got shape {fib.shape}")
        if len(set(self.names)) != len(self.names):
            raise ValueError("names: antenna names must be distinct")
        object.__setattr__(self, "enu_m", enu)
        object.__setattr__(self, "fibre_delay_s", fib)

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"antenna: {name!r} is not one of this array's {len(self)} antennas") from None

    def subset(self, names) -> Array:
        idx = [self.index(n) for n in names]
        return Array(tuple(self.names[i] for i in idx), self.enu_m[idx], self.fibre_delay_s[idx], self.dish_diameter_m)

    def scaled(self, factor: float) -> Array:
        """Separations scaled by `factor` (the paper's array-size experiment); fibres re-routed to match."""
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"factor: {factor!r} must be a positive finite scale")
        enu = self.enu_m * factor
        return Array(self.names, enu, fibre_delays_s(enu), self.dish_diameter_m)

    @property
    def radius_m(self) -> float:
        """Largest horizontal distance from the reference point: the paper's d."""
        return float(np.max(np.hypot(self.enu_m[:, 0], self.enu_m[:, 1])))

    @property
    def min_spacing_m(self) -> float:
        d = np.linalg.norm(self.enu_m[:, None, :2] - self.enu_m[None, :, :2], axis=-1)
        return float(np.min(d[np.triu_indices(len(self), 1)]))


def ata42(path: Path | None = None) -> Array:
    """The ATA-42 from host/model/data/ata42_enu.csv, or `path` (positions converted from the published
    ITRF table)."""
    names, rows = [], []
    text = ATA42_CSV.read_text() if path is None else Path(path).read_text()
    for line in text.splitlines():
        if line.startswith("#") or line.startswith("name,") or not line.strip():
            continue
        f = line.split(",")
        names.append(f[0])
        rows.append([float(v) for v in f[1:4]])
    enu = np.array(rows)
    return Array(tuple(names), enu, fibre_delays_s(enu))


def ata350(
    seed: int = 350, n_antennas: int = 350, radius_m: float = 500.0, min_spacing_m: float = 2 * DISH_DIAMETER_M
) -> Array:
    """An ATA-350-like layout: the ATA-42 plus antennas drawn uniformly over a disc of `radius_m`
    (1 km across: the paper's d = 500 m), none closer than `min_spacing_m` to another (twice the
    dish diameter leaves room to walk around a 6.1 m dish and limits shadowing).  Deterministic."""
    core = ata42()
    if n_antennas < len(core):
        raise ValueError(f"n_antennas: {n_antennas} is fewer than the {len(core)} ATA-42 antennas it must include")
    if not (radius_m > core.radius_m and min_spacing_m > 0):
        raise ValueError(
            f"radius_m: {radius_m} must exceed the ATA-42 radius {core.radius_m:.0f} m "
            f"and min_spacing_m ({min_spacing_m}) must be positive"
        )
    rng = np.random.default_rng(seed)
    xy = list(core.enu_m[:, :2])
    while len(xy) < n_antennas:
        # Batches of candidates; each accepted one must clear all earlier ones (sequential, ~300 steps).
        r = radius_m * np.sqrt(rng.random(4 * n_antennas))
        phi = 2 * np.pi * rng.random(4 * n_antennas)
        for cand in np.column_stack([r * np.cos(phi), r * np.sin(phi)]):
            if np.min(np.hypot(*(np.asarray(xy) - cand).T)) >= min_spacing_m:
                xy.append(cand)
                if len(xy) == n_antennas:
                    break
    enu = np.column_stack([np.asarray(xy), np.zeros(len(xy))])
    enu[: len(core), 2] = core.enu_m[:, 2]  # the ATA-42 keep their surveyed heights; new pads on the plane
    names = core.names + tuple(f"n{i:03d}" for i in range(n_antennas - len(core)))
    return Array(names, enu, fibre_delays_s(enu, seed))
