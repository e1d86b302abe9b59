"""What a trim is asked for: one speed (true, equivalent or Mach), altitude, path and turn, place.

Checked when made (one speed, finite values, angles inside their ranges); the trim itself is
:func:`flightsim.analysis.trim.trim`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from flightsim.core.atmosphere import RHO_SL_SLUG_FT3, atmosphere
from flightsim.core.units import KT_TO_FT_S

__all__ = ["FlightCondition"]


@dataclass(frozen=True)
class FlightCondition:
    """What a trim is asked for. Give exactly one speed: true, equivalent or Mach.

    Attributes
    ----------
    speed_ft_s : float or None
        True airspeed, ft/s.
    mach : float or None
        Mach number.
    eas_kt : float or None
        Equivalent airspeed, kt.
    altitude_ft : float
        ft above sea level.
    gamma_deg : float
        Flight-path angle (Earth-relative), deg; negative descends.
    bank_deg : float or None
        Bank angle of a steady turn, deg (the turn rate follows).
    turn_rate_deg_s : float or None
        Turn rate (heading rate) of a steady turn, deg/s (the bank follows).
    beta_deg : float
        Sideslip, deg (0: coordinated).
    load_factor : float or None
        Normal load factor ``nz`` of a symmetric pull-up (1 is unaccelerated).
    latitude_deg, longitude_deg : float or None
        Geodetic position of a trim on a planet, deg (default 0, 0); refused on the flat Earth.
        The latitude must be inside (-90, 90): local north has no direction at the poles.
    heading_deg : float
        True heading (psi, from north), deg. On the flat Earth it only turns the state.
    """

    speed_ft_s: float | None = None
    mach: float | None = None
    eas_kt: float | None = None
    altitude_ft: float = 0.0
    gamma_deg: float = 0.0
    bank_deg: float | None = None
    turn_rate_deg_s: float | None = None
    beta_deg: float = 0.0
    load_factor: float | None = None
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    heading_deg: float = 0.0

    def __post_init__(self):
        speeds = [k for k in ("speed_ft_s", "mach", "eas_kt") if getattr(self, k) is not None]
        if len(speeds) != 1:
            raise ValueError(f"flight condition: give exactly one of speed_ft_s, mach, eas_kt; got "
                             f"{speeds or 'none'}")
        for k in ("speed_ft_s", "mach", "eas_kt", "altitude_ft", "gamma_deg", "bank_deg",
                  "turn_rate_deg_s", "beta_deg", "load_factor", "latitude_deg", "longitude_deg",
                  "heading_deg"):
            v = getattr(self, k)
            if v is not None and not math.isfinite(v):
                raise ValueError(f"flight condition: {k} must be finite, got {v}")
        if getattr(self, speeds[0]) <= 0:
            raise ValueError(f"flight condition: {speeds[0]} must be positive, got "
                             f"{getattr(self, speeds[0])}")
        if self.bank_deg is not None and self.turn_rate_deg_s is not None:
            raise ValueError("flight condition: give bank_deg or turn_rate_deg_s, not both "
                             "(one follows from the other)")
        if self.bank_deg is not None and not abs(self.bank_deg) < 90.0:
            raise ValueError(f"flight condition: bank_deg must be within (-90, 90), got {self.bank_deg}")
        if not abs(self.gamma_deg) < 90.0:
            raise ValueError(f"flight condition: gamma_deg must be within (-90, 90), got {self.gamma_deg}")
        if not abs(self.beta_deg) < 90.0:
            raise ValueError(f"flight condition: beta_deg must be within (-90, 90), got {self.beta_deg}")
        if self.latitude_deg is not None and not abs(self.latitude_deg) < 90.0:
            raise ValueError(f"flight condition: latitude_deg must be within (-90, 90) (local north "
                             f"has no direction at the poles), got {self.latitude_deg}")
        if self.longitude_deg is not None and not abs(self.longitude_deg) <= 360.0:
            raise ValueError(f"flight condition: longitude_deg must be within [-360, 360], got "
                             f"{self.longitude_deg}")
        if self.load_factor is not None and self.turning:
            raise ValueError("flight condition: load_factor is for a symmetric pull-up; in a turn "
                             "the load factor follows from the bank")

    @property
    def turning(self) -> bool:
        """True for a turn (a bank or a non-zero turn rate is given)."""
        return self.bank_deg is not None or bool(self.turn_rate_deg_s)

    def true_airspeed(self) -> float:
        """True airspeed, ft/s, at the condition's altitude (US76)."""
        if self.speed_ft_s is not None:
            return float(self.speed_ft_s)
        atm = atmosphere(self.altitude_ft)
        if self.mach is not None:
            return float(self.mach * atm.a_ft_s)
        return float(self.eas_kt * KT_TO_FT_S * math.sqrt(RHO_SL_SLUG_FT3 / atm.rho_slug_ft3))

    def to_dict(self) -> dict:
        """The condition as given (None where not given)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}
