"""The initial condition of a flight: a trim at a condition, or a state as given; and where.

:func:`planet_location` checks the planet options the commands share (``--planet``,
``--latitude-deg``, ``--longitude-deg``, ``--heading-deg``: trim, linearize, fly).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from flightsim.analysis.columns import ned_frame_rates
from flightsim.analysis.trim import trim
from flightsim.core.earth import resolve_planet_name
from flightsim.core.params import Params
from flightsim.core.state import make_state


class ConditionError(ValueError):
    """A condition that cannot be flown from: no speed, or an unknown control."""


def planet_location(planet: str | None = None, latitude_deg: float | None = None,
                    longitude_deg: float | None = None,
                    heading_deg: float | None = None) -> tuple[str, dict[str, float]]:
    """``(planet name, trim keywords)`` from the planet options, each checked.

    Parameters
    ----------
    planet : str, optional
        ``flat`` (the default), ``round`` (the sphere at rest), ``wgs84``, ``round_rotating``
        or ``round_nonrotating`` (:func:`flightsim.core.earth.resolve_planet_name`).
    latitude_deg, longitude_deg, heading_deg : float, optional
        Where and whither (:class:`flightsim.analysis.flight_condition.FlightCondition`).

    Returns
    -------
    (str, dict)
        The planet's name and the keywords of :func:`flightsim.analysis.trim.trim` given.

    Raises
    ------
    ValueError
        One line naming the option (as the command line spells it): an unknown planet, a
        non-finite number, a latitude outside (-90, 90) or a longitude outside [-360, 360]
        deg, or a latitude or longitude on the flat Earth, where they have no effect.
    """
    name = resolve_planet_name(planet if planet is not None else "flat")
    kw: dict[str, float] = {}
    for opt, v in (("latitude_deg", latitude_deg), ("longitude_deg", longitude_deg),
                   ("heading_deg", heading_deg)):
        if v is None:
            continue
        flag = "--" + opt.replace("_", "-")
        if not math.isfinite(v):
            raise ValueError(f"{flag}: expected a finite number, found {v!r}")
        if opt == "latitude_deg" and not abs(v) < 90.0:
            raise ValueError(f"{flag}: expected a latitude within (-90, 90) deg (north has no "
                             f"direction at the poles), found {v:g}")
        if opt == "longitude_deg" and not abs(v) <= 360.0:
            raise ValueError(f"{flag}: expected a longitude within [-360, 360] deg, found {v:g}")
        if name == "flat" and opt != "heading_deg":
            raise ValueError(f"{flag}: has no effect on the flat Earth (--planet flat, the default); "
                             f"give --planet round or wgs84")
        kw[opt] = float(v)
    return name, kw


def initial_condition(params: Params, *, speed_fps: float | None = None, altitude_ft: float | None = None,
                      gamma_deg: float | None = None, alpha_deg: float | None = None,
                      controls: Mapping[str, float] | None = None,
                      trimmed: bool = True, latitude_deg: float | None = None,
                      longitude_deg: float | None = None,
                      heading_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray, str]:
    """Trim at the condition asked for (else the aircraft's ``[reference]``), or take the state given.

    Parameters
    ----------
    params : Params
    speed_fps, altitude_ft, gamma_deg : float, optional
        True airspeed, altitude and flight-path angle; each defaults to the reference's
        (altitude and gamma to 0 without one).
    alpha_deg : float, optional
        Angle of attack of the state given (``trimmed=False``); default the reference's, else 0.
    controls : mapping, optional
        Controls held over the trim's (internal units: rad for surfaces, 0..1 for throttles).
    trimmed : bool
        Trim (the default), or start from the state given by the condition and ``alpha_deg``.
    latitude_deg, longitude_deg, heading_deg : float, optional
        Where and whither on a planet (see :class:`flightsim.analysis.flight_condition.FlightCondition`;
        latitude and longitude are refused on the flat Earth). A state given on a planet turns
        with local NED (its body rates are the Earth rate and the transport rate), as a trim's.

    Returns
    -------
    (x0, u, how)
        The state, the input vector and ``"trim"`` or ``"given"``.

    Raises
    ------
    ConditionError
        No speed given and none in the reference, or a control the aircraft does not have.
    """
    ac = params.aircraft
    ref = ac.reference
    speed = speed_fps if speed_fps is not None else (ref["speed"].value if "speed" in ref else None)
    if speed is None:
        raise ConditionError(f"{ac.path}: no [reference] speed; give a speed")
    alt = altitude_ft if altitude_ft is not None else (ref["altitude"].value if "altitude" in ref else 0.0)
    gamma = math.radians(gamma_deg) if gamma_deg is not None else (
        ref["gamma"].value if "gamma" in ref else 0.0)
    held = dict(controls or {})
    for k in held:
        if k not in ac.controls:
            raise ConditionError(f"control {k}: unknown control; known: {', '.join(ac.controls)}")
    if trimmed:
        tp = trim(params, speed_fps=speed, altitude_ft=alt, gamma_deg=math.degrees(gamma),
                  latitude_deg=latitude_deg, longitude_deg=longitude_deg, heading_deg=heading_deg)
        u = params.input_vector(tp.controls)
        for k, v in held.items():
            u[params.input_index(k)] = v
        return tp.state.copy(), u, "trim"
    alpha = math.radians(alpha_deg) if alpha_deg is not None else (
        ref["alpha"].value if "alpha" in ref else 0.0)
    for k in ac.controls:
        if k not in held and k in ref:
            held[k] = ref[k].value
    on_planet = params.env.planet_model is not None
    if not on_planet and (latitude_deg is not None or longitude_deg is not None):
        raise ConditionError("latitude and longitude are for a planet; this model flies on the flat "
                             "Earth (planet 'flat')")
    lat = math.radians(latitude_deg or 0.0)
    lon = math.radians(longitude_deg or 0.0)
    psi = math.radians(heading_deg)
    rates = (0.0, 0.0, 0.0)
    if on_planet:  # the body turns with local NED, as in a trim
        one = np.ones(1)
        c = {"V": speed * one, "alpha": alpha * one, "beta": 0 * one, "phi": 0 * one,
             "theta": (alpha + gamma) * one, "psi": psi * one, "latitude": lat * one,
             "altitude": alt * one}
        rates = tuple(float(w[0]) for w in ned_frame_rates(params, c))
    x0 = make_state(params, V=speed, altitude=alt, alpha=alpha, theta=alpha + gamma, psi=psi,
                    p=rates[0], q=rates[1], r=rates[2], controls=held,
                    **({"latitude": lat, "longitude": lon} if on_planet else {}))
    return x0, params.input_vector(held), "given"
