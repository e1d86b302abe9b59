"""Planet models: the WGS-84 ellipsoid and round spheres, their gravity, frames and rotation.

Frames (names as in the rest of flightsim): ``e`` Earth-centred Earth-fixed (ECEF: x through
latitude 0 / longitude 0, z through the North Pole), ``n`` local North-East-Down at the
vehicle's geodetic latitude and longitude, ``i`` Earth-centred inertial (aligned with ECEF at
t = 0, the Earth turning about z at the planet's rate). Internal units: ft, s, rad.

Planets (:data:`PLANETS`; the NESC check-cases' constants, NASA/TM-2015-218675):

* ``"wgs84"``: the WGS-84 ellipsoid (a = 6378137 m, f = 1/298.257223563), rotating at
  7.292115e-5 rad/s, gravitation with the J2 zonal term (GM = 1.407644311e16 ft^3/s^2,
  J2 = 1.08262982e-3);
* ``"round_rotating"``: a sphere of radius 20,902,255.199 ft rotating at the same rate,
  inverse-square gravitation;
* ``"round_nonrotating"``: the same sphere at rest.

Formulas
--------
* Geodetic from ECEF: Heikkinen's closed form (Heikkinen 1982; as given by Zhu, "Conversion of
  Earth-centered Earth-fixed coordinates to geodetic coordinates", IEEE Trans. AES 30(3), 1994),
  exact to round-off, no iteration, regular at the poles (latitude from ``atan2``, so the pole
  gives +/-90 deg; longitude there is set to 0). On a sphere it reduces to ``r - R``.
* Gravitation with J2 (e.g. Stevens & Lewis, Aircraft Control and Simulation, 3rd ed., eq.
  1.4-16): ``g = -GM/r^3 [x (1 + k (1 - 5 z^2/r^2)), y (...), z (1 + k (3 - 5 z^2/r^2))]``
  with ``k = 3/2 J2 (a/r)^2``. Gravity (what a plumb line feels) adds the centrifugal term
  ``Omega^2 (x, y, 0)``.

The scalar kernels (``*_kernel``) are compiled with numba, inlined into the dynamics
kernel, and complex-step safe (branches on ``.real`` only, no ``math`` functions): the same
source runs on ``float64`` and ``complex128``. The public functions below them take numpy
arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from flightsim.core.units import FT_PER_M
from flightsim.jit import numba

__all__ = [
    "PLANETS",
    "Planet",
    "PlanetError",
    "dcm_ecef_to_ned",
    "ecef_from_geodetic",
    "eci_from_ecef",
    "geodetic_from_ecef",
    "earth_rate_ned",
    "ecef_position",
    "get_planet",
    "gravitation_ecef",
    "gravity_ecef",
    "navigation_rate_ned",
    "ned_velocity_from_ecef",
    "radii_of_curvature",
    "resolve_planet_name",
    "transport_rate_ned",
]


class PlanetError(ValueError):
    """An unknown planet name or an impossible planet definition."""


@dataclass(frozen=True)
class Planet:
    """A planet's shape, rotation and gravitation.

    Attributes
    ----------
    name : str
        Key in :data:`PLANETS`.
    description : str
    equatorial_radius_ft : float
        Semi-major axis a (the sphere's radius when ``flattening`` is 0), ft.
    flattening : float
        f = (a - b) / a; 0 for a sphere.
    rotation_rate_rad_s : float
        Rotation rate about the ECEF z axis, rad/s.
    gm_ft3_s2 : float
        Gravitational parameter GM, ft^3/s^2.
    j2 : float
        Second zonal harmonic (0 for inverse-square gravitation).
    """

    name: str
    description: str
    equatorial_radius_ft: float
    flattening: float
    rotation_rate_rad_s: float
    gm_ft3_s2: float
    j2: float = 0.0

    def __post_init__(self) -> None:
        for key in ("equatorial_radius_ft", "gm_ft3_s2"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise PlanetError(f"planet {self.name!r}: {key} must be a positive number, got {v}")
        if not (0.0 <= self.flattening < 1.0):
            raise PlanetError(f"planet {self.name!r}: flattening must be in [0, 1), got "
                              f"{self.flattening}")
        if not math.isfinite(self.rotation_rate_rad_s) or not math.isfinite(self.j2):
            raise PlanetError(f"planet {self.name!r}: rotation rate and J2 must be finite")

    @property
    def e2(self) -> float:
        """First eccentricity squared, f (2 - f)."""
        return self.flattening * (2.0 - self.flattening)

    @property
    def polar_radius_ft(self) -> float:
        """Semi-minor axis b = a (1 - f), ft."""
        return self.equatorial_radius_ft * (1.0 - self.flattening)


_GM = 3.986004418e14 * FT_PER_M**3  # ft^3/s^2: WGS-84 GM = 3.986004418e14 m^3/s^2
_OMEGA = 7.292115e-5  # rad/s, WGS-84
_R_ROUND = 20902255.199  # ft, the NESC round Earth's radius

#: the planets of the NESC check-cases, by name
PLANETS: dict[str, Planet] = {
    "wgs84": Planet("wgs84", "WGS-84 ellipsoid, rotating, J2 gravitation",
                    6378137.0 * FT_PER_M, 1.0 / 298.257223563, _OMEGA, _GM, 0.00108262982),
    "round_rotating": Planet("round_rotating", "sphere, rotating, inverse-square gravitation",
                             _R_ROUND, 0.0, _OMEGA, _GM),
    "round_nonrotating": Planet("round_nonrotating",
                                "sphere, not rotating, inverse-square gravitation",
                                _R_ROUND, 0.0, 0.0, _GM),
}


def get_planet(name: str) -> Planet:
    """The planet of that name (see :data:`PLANETS`).

    Raises
    ------
    PlanetError
        For an unknown name (the message lists the known ones).
    """
    try:
        return PLANETS[name]
    except KeyError:
        raise PlanetError(f"unknown planet {name!r}; expected one of "
                          f"{', '.join(PLANETS)} (or 'flat')") from None


#: the command line's short names of the planets (``--planet round`` is the sphere at rest: the
#: curvature and the inverse-square law without the Earth's rotation)
PLANET_ALIASES = {"round": "round_nonrotating"}


def resolve_planet_name(name: str) -> str:
    """``"flat"`` or a key of :data:`PLANETS` from a name or an alias (:data:`PLANET_ALIASES`).

    Raises
    ------
    PlanetError
        For an unknown name (the message lists the known ones).
    """
    name = PLANET_ALIASES.get(name, name)
    if name != "flat" and name not in PLANETS:
        raise PlanetError(f"unknown planet {name!r}; expected one of flat, "
                          f"{', '.join(PLANET_ALIASES)}, {', '.join(PLANETS)}")
    return name


# --- compiled scalar kernels (complex-step safe) ----------------------------------------------

@numba.njit(cache=True, inline="always", error_model="numpy")
def geodetic_kernel(x, y, z, a, e2):
    """Geodetic position from ECEF: ``(sin lat, cos lat, sin lon, cos lon, altitude)``.

    Heikkinen's closed form on an ellipsoid (``e2 > 0``), ``r - a`` on a sphere.
    At the poles (``x = y = 0``) the longitude is taken as 0.
    """
    p2 = x * x + y * y
    p = np.sqrt(p2)
    if p.real > 0.0:
        clon = x / p
        slon = y / p
    else:
        clon = 1.0 + 0.0 * x
        slon = 0.0 * y
    if e2 == 0.0:
        r = np.sqrt(p2 + z * z)
        return z / r, p / r, slon, clon, r - a
    b2 = a * a * (1.0 - e2)
    z2 = z * z
    f = 54.0 * b2 * z2
    g = p2 + (1.0 - e2) * z2 - e2 * e2 * a * a
    c = e2 * e2 * f * p2 / (g * g * g)
    s = (1.0 + c + np.sqrt(c * c + 2.0 * c)) ** (1.0 / 3.0)
    k = s + 1.0 + 1.0 / s
    pp = f / (3.0 * k * k * g * g)
    q = np.sqrt(1.0 + 2.0 * e2 * e2 * pp)
    arg = 0.5 * a * a * (1.0 + 1.0 / q) - pp * (1.0 - e2) * z2 / (q * (1.0 + q)) - 0.5 * pp * p2
    if arg.real < 0.0:  # round-off near the poles, where the exact value tends to 0
        arg = 0.0 * arg
    r0 = -pp * e2 * p / (1.0 + q) + np.sqrt(arg)
    t = p - e2 * r0
    uu = np.sqrt(t * t + z2)
    vv = np.sqrt(t * t + (1.0 - e2) * z2)
    z0 = b2 * z / (a * vv)
    h = uu * (1.0 - b2 / (a * vv))
    num = z + e2 / (1.0 - e2) * z0
    n = np.sqrt(num * num + p2)
    return num / n, p / n, slon, clon, h


@numba.njit(cache=True, inline="always", error_model="numpy")
def ecef_kernel(slat, clat, slon, clon, h, a, e2):
    """ECEF position (ft) from the sines and cosines of geodetic latitude and longitude."""
    rn = a / np.sqrt(1.0 - e2 * slat * slat)
    return ((rn + h) * clat * clon, (rn + h) * clat * slon, (rn * (1.0 - e2) + h) * slat)


@numba.njit(cache=True, inline="always", error_model="numpy")
def gravitation_kernel(x, y, z, gm, j2, a):
    """Gravitational acceleration in ECEF (ft/s^2): inverse square plus the J2 term."""
    r2 = x * x + y * y + z * z
    r = np.sqrt(r2)
    mu_r3 = gm / (r2 * r)
    k = 1.5 * j2 * a * a / r2
    zr2 = z * z / r2
    fxy = 1.0 + k * (1.0 - 5.0 * zr2)
    fz = 1.0 + k * (3.0 - 5.0 * zr2)
    return -mu_r3 * x * fxy, -mu_r3 * y * fxy, -mu_r3 * z * fz


@numba.njit(cache=True, error_model="numpy")
def _geodetic_many(x, y, z, a, e2, lat, lon, alt):
    for i in range(x.shape[0]):
        sl, cl, so, co, h = geodetic_kernel(x[i], y[i], z[i], a, e2)
        lat[i] = np.arctan2(sl, cl)
        lon[i] = np.arctan2(so, co)
        alt[i] = h


@numba.njit(cache=True, error_model="numpy")
def _gravitation_many(x, y, z, gm, j2, a, out):
    for i in range(x.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = gravitation_kernel(x[i], y[i], z[i], gm, j2, a)


# --- public numpy API ---------------------------------------------------------------------------

def _xyz(r_ecef: npt.ArrayLike) -> tuple[np.ndarray, tuple[int, ...]]:
    r = np.asarray(r_ecef, dtype=np.float64)
    if r.shape[-1:] != (3,):
        raise ValueError(f"r_ecef: expected an array of shape (..., 3), got {r.shape}")
    return np.ascontiguousarray(r.reshape(-1, 3)), r.shape[:-1]


def geodetic_from_ecef(r_ecef: npt.ArrayLike, planet: Planet
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic latitude, longitude (rad) and altitude (ft) from ECEF positions.

    Parameters
    ----------
    r_ecef : array_like, shape (..., 3)
        ECEF positions, ft.
    planet : Planet

    Returns
    -------
    latitude, longitude, altitude : numpy.ndarray
        Each of shape ``(...)``; longitude in (-pi, pi].
    """
    r, shape = _xyz(r_ecef)
    n = r.shape[0]
    lat, lon, alt = np.empty(n), np.empty(n), np.empty(n)
    _geodetic_many(r[:, 0].copy(), r[:, 1].copy(), r[:, 2].copy(), planet.equatorial_radius_ft,
                   planet.e2, lat, lon, alt)
    return lat.reshape(shape), lon.reshape(shape), alt.reshape(shape)


def ecef_from_geodetic(latitude: npt.ArrayLike, longitude: npt.ArrayLike, altitude: npt.ArrayLike,
                       planet: Planet) -> np.ndarray:
    """ECEF position (ft), shape ``(..., 3)``, from geodetic latitude, longitude (rad), altitude (ft)."""
    lat = np.asarray(latitude, dtype=np.float64)
    lon = np.asarray(longitude, dtype=np.float64)
    h = np.asarray(altitude, dtype=np.float64)
    a, e2 = planet.equatorial_radius_ft, planet.e2
    slat, clat = np.sin(lat), np.cos(lat)
    rn = a / np.sqrt(1.0 - e2 * slat * slat)
    return np.stack(np.broadcast_arrays((rn + h) * clat * np.cos(lon), (rn + h) * clat * np.sin(lon),
                                        (rn * (1.0 - e2) + h) * slat), axis=-1)


def dcm_ecef_to_ned(latitude: npt.ArrayLike, longitude: npt.ArrayLike) -> np.ndarray:
    """C_ne: the direction-cosine matrix from ECEF to local NED, shape ``(..., 3, 3)``.

    Its rows are the north, east and down unit vectors in ECEF.
    """
    lat = np.asarray(latitude, dtype=np.float64)
    lon = np.asarray(longitude, dtype=np.float64)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    z = np.zeros_like(sl * so)
    rows = [[-sl * co, -sl * so, cl + z], [-so + z, co + z, z], [-cl * co, -cl * so, -sl + z]]
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def gravitation_ecef(r_ecef: npt.ArrayLike, planet: Planet) -> np.ndarray:
    """Gravitational acceleration (ft/s^2, ECEF), shape ``(..., 3)``: GM/r^2 and J2."""
    r, shape = _xyz(r_ecef)
    out = np.empty_like(r)
    _gravitation_many(r[:, 0].copy(), r[:, 1].copy(), r[:, 2].copy(), planet.gm_ft3_s2, planet.j2,
                      planet.equatorial_radius_ft, out)
    return out.reshape(shape + (3,))


def gravity_ecef(r_ecef: npt.ArrayLike, planet: Planet) -> np.ndarray:
    """Gravity (gravitation plus the centrifugal acceleration of the Earth-fixed frame), ECEF."""
    r = np.asarray(r_ecef, dtype=np.float64)
    w2 = planet.rotation_rate_rad_s ** 2
    cen = np.stack([w2 * r[..., 0], w2 * r[..., 1], np.zeros_like(r[..., 2])], axis=-1)
    return gravitation_ecef(r, planet) + cen


def eci_from_ecef(t: npt.ArrayLike, r_ecef: npt.ArrayLike, v_ecef: npt.ArrayLike, planet: Planet
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Inertial position and velocity from ECEF position and Earth-relative velocity.

    The inertial frame coincides with ECEF at t = 0.

    Parameters
    ----------
    t : array_like
        Time, s, shape ``(...)``.
    r_ecef, v_ecef : array_like, shape (..., 3)
        ECEF position (ft) and Earth-relative velocity in ECEF axes (ft/s).
    planet : Planet

    Returns
    -------
    r_eci, v_eci : numpy.ndarray, shape (..., 3)
        ft and ft/s (inertial velocity, inertial axes).
    """
    w = planet.rotation_rate_rad_s
    r = np.asarray(r_ecef, dtype=np.float64)
    v = np.asarray(v_ecef, dtype=np.float64)
    ang = w * np.asarray(t, dtype=np.float64)
    c, s = np.cos(ang), np.sin(ang)
    vi = np.stack([v[..., 0] - w * r[..., 1], v[..., 1] + w * r[..., 0], v[..., 2]], axis=-1)

    def rot(a: np.ndarray) -> np.ndarray:
        return np.stack([c * a[..., 0] - s * a[..., 1], s * a[..., 0] + c * a[..., 1], a[..., 2]],
                        axis=-1)

    return rot(r), rot(vi)


def ned_velocity_from_ecef(v_ecef: npt.ArrayLike, latitude: npt.ArrayLike,
                           longitude: npt.ArrayLike) -> np.ndarray:
    """Earth-relative velocity resolved in local NED from ECEF axes, shape ``(..., 3)``."""
    c = dcm_ecef_to_ned(latitude, longitude)
    return np.einsum("...ij,...j->...i", c, np.asarray(v_ecef, dtype=np.float64))


def transport_rate_ned(v_ned: npt.ArrayLike, latitude: npt.ArrayLike, altitude: npt.ArrayLike,
                       planet: Planet) -> np.ndarray:
    """Rotation rate of local NED relative to ECEF (rad/s, NED axes) for a given velocity.

    ``(v_e / (R_N + h), -v_n / (R_M + h), -v_e tan(lat) / (R_N + h))`` with the prime-vertical
    and meridian radii of curvature R_N and R_M. Singular at the poles (its down component),
    which is why the integrated state never uses it.
    """
    v = np.asarray(v_ned, dtype=np.float64)
    lat = np.asarray(latitude, dtype=np.float64)
    h = np.asarray(altitude, dtype=np.float64)
    a, e2 = planet.equatorial_radius_ft, planet.e2
    w = 1.0 - e2 * np.sin(lat) ** 2
    rn = a / np.sqrt(w)
    rm = a * (1.0 - e2) / w ** 1.5
    return np.stack([v[..., 1] / (rn + h), -v[..., 0] / (rm + h),
                     -v[..., 1] * np.tan(lat) / (rn + h)], axis=-1)


# --- complex-safe helpers of the trim and the linearization (numpy, no float casts) ----------

def radii_of_curvature(latitude, planet: Planet):
    """``(R_N, R_M)``: prime-vertical and meridian radii of curvature at a geodetic latitude, ft.

    Complex-safe (the complex step of the trim and the linearization passes through).
    """
    a, e2 = planet.equatorial_radius_ft, planet.e2
    w = 1.0 - e2 * np.sin(latitude) ** 2
    return a / np.sqrt(w), a * (1.0 - e2) / w ** 1.5


def ecef_position(latitude, longitude, altitude, planet: Planet) -> np.ndarray:
    """ECEF position (ft), shape ``(3, ...)``, from geodetic coordinates; complex-safe."""
    rn, _ = radii_of_curvature(latitude, planet)
    clat = np.cos(latitude)
    return np.array([(rn + altitude) * clat * np.cos(longitude),
                     (rn + altitude) * clat * np.sin(longitude),
                     (rn * (1.0 - planet.e2) + altitude) * np.sin(latitude)])


def earth_rate_ned(latitude, planet: Planet) -> np.ndarray:
    """The planet's rotation rate resolved in local NED, ``Omega (cos lat, 0, -sin lat)``, rad/s.

    Complex-safe; shape ``(3, ...)`` for an array of latitudes.
    """
    om = planet.rotation_rate_rad_s
    return np.array([om * np.cos(latitude), 0.0 * latitude, -om * np.sin(latitude)])


def navigation_rate_ned(v_ned, latitude, altitude, planet: Planet) -> np.ndarray:
    """Rotation rate of local NED relative to inertial space, NED axes (rad/s), shape ``(3, ...)``.

    The Earth rate plus the transport rate of :func:`transport_rate_ned` (Stevens & Lewis,
    3rd ed., ch. 1, the navigation equations; Etkin, Dynamics of Atmospheric Flight, ch. 5),
    written complex-safe for the trim and the linearization. ``v_ned`` has shape ``(3, ...)``.
    """
    rn, rm = radii_of_curvature(latitude, planet)
    vn, ve = v_ned[0], v_ned[1]
    transport = np.array([ve / (rn + altitude), -vn / (rm + altitude),
                          -ve * np.tan(latitude) / (rn + altitude)])
    return earth_rate_ned(latitude, planet) + transport
