"""Where a scenario flies: the planet and the place of its trim (``flightsim fly NAME --planet``).

A scenario that sets ``flies_on_planets = True`` reads :meth:`Where.from_options` and builds its
aircraft and trims with it; its design is then redone from the linearization on that planet
(:mod:`flightsim.analysis.trim` states what a trim on a planet is). The options are those of
``flightsim trim`` (:func:`flightsim.analysis.condition.planet_location`).
"""

from __future__ import annotations

from dataclasses import dataclass

from flightsim.analysis.condition import planet_location
from flightsim.core.aircraft import Aircraft
from flightsim.core.params import Environment, Params, build

#: the options :meth:`Where.from_options` reads from a run's ``extra``
OPTIONS = ("planet", "latitude_deg", "longitude_deg", "heading_deg")


class WhereError(ValueError):
    """Planet options that are unknown, out of range or without effect (one line)."""


@dataclass(frozen=True)
class Where:
    """A planet and the position and true heading of a trim on it.

    Attributes
    ----------
    planet : str
        ``"flat"`` or a key of :data:`flightsim.core.earth.PLANETS`.
    latitude_deg, longitude_deg, heading_deg : float or None
        None: the trim's default (0).
    """

    planet: str = "flat"
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    heading_deg: float | None = None

    def __post_init__(self):
        try:
            name, _ = planet_location(self.planet, self.latitude_deg, self.longitude_deg,
                                      self.heading_deg)
        except ValueError as exc:
            raise WhereError(str(exc)) from None
        object.__setattr__(self, "planet", name)

    @classmethod
    def from_options(cls, options) -> Where:
        """From a :class:`flightsim.scenario.base.RunOptions`' ``extra`` (the flat Earth when absent)."""
        extra = getattr(options, "extra", {}) or {}
        return cls(**{k: extra.get(k) for k in OPTIONS if extra.get(k) is not None})

    @property
    def flat(self) -> bool:
        """True on the flat Earth."""
        return self.planet == "flat"

    def trim_keywords(self) -> dict[str, float]:
        """Keywords of :func:`flightsim.analysis.trim.trim` for this place (none on the flat Earth
        unless a heading was given)."""
        return planet_location(self.planet, self.latitude_deg, self.longitude_deg,
                               self.heading_deg)[1]

    def build(self, aircraft: Aircraft) -> Params:
        """The aircraft packed for this planet."""
        return build(aircraft, Environment(planet=self.planet))

    def label(self) -> str:
        """``"flat Earth"`` or ``"wgs84 34.9N 117.9W hdg 90"``."""
        if self.flat:
            return "flat Earth"
        lat, lon = self.latitude_deg or 0.0, self.longitude_deg or 0.0
        return (f"{self.planet} {abs(lat):g}{'N' if lat >= 0 else 'S'} {abs(lon):g}"
                f"{'E' if lon >= 0 else 'W'} hdg {self.heading_deg or 0.0:g}")

    def to_dict(self) -> dict:
        """Plain data."""
        return {"planet": self.planet, "latitude_deg": self.latitude_deg or 0.0,
                "longitude_deg": self.longitude_deg or 0.0, "heading_deg": self.heading_deg or 0.0}
