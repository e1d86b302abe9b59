"""Units: one system inside (ft, slug, s, rad, lbf), conversions at the edges.

Each unit known to aircraft files maps to a *kind* and a factor that converts a
value in that unit to the internal unit of its kind.
"""

from __future__ import annotations

# compiled into the kernels
import math

from flightsim.validation import DEG  # rad per deg: defined once, on the base floor

FT_PER_M = 1.0 / 0.3048
M_PER_FT = 0.3048
KG_PER_SLUG = 14.593902937206364
N_PER_LBF = 4.4482216152605
G0_FT_S2 = 9.80665 / 0.3048
KT_TO_FT_S = 1852.0 / 3600.0 / 0.3048

#: unit -> (kind, factor to the internal unit of that kind)
UNITS: dict[str, tuple[str, float]] = {
    "1": ("dimensionless", 1.0),
    "ft": ("length", 1.0),
    "m": ("length", FT_PER_M),
    "in": ("length", 1.0 / 12.0),
    "ft^2": ("area", 1.0),
    "m^2": ("area", FT_PER_M**2),
    "slug": ("mass", 1.0),
    "kg": ("mass", 1.0 / KG_PER_SLUG),
    "lbm": ("mass", 0.45359237 / KG_PER_SLUG),
    "slug*ft^2": ("inertia", 1.0),
    "kg*m^2": ("inertia", FT_PER_M**2 / KG_PER_SLUG),
    "rad": ("angle", 1.0),
    "deg": ("angle", DEG),
    "rad/s": ("angular rate", 1.0),
    "deg/s": ("angular rate", DEG),
    "1/rad": ("per angle", 1.0),
    "1/deg": ("per angle", 1.0 / DEG),
    "s": ("time", 1.0),
    "ft/s": ("speed", 1.0),
    "m/s": ("speed", FT_PER_M),
    "kt": ("speed", KT_TO_FT_S),
    "lbf": ("force", 1.0),
    "N": ("force", 1.0 / N_PER_LBF),
    "psf": ("pressure", 1.0),
}


def wrap_angle(a):
    """An angle (a float or an array of them), rad, wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def kind_of(unit: str) -> str | None:
    """The kind of a unit (``"length"``, ``"angle"``, ...) or None when unknown."""
    entry = UNITS.get(unit)
    return entry[0] if entry else None
