"""``--plant nonlinear|jsbsim``: which plant a flight from the command line flies.

For ``flightsim fly``: :func:`add_plant_option` adds the option to a parser and
:func:`select_plant` turns the parsed choice into the runner to call, a function
with the call of :func:`flightsim.closedloop.flight.fly` (aircraft or plant, trim point,
autopilot, command profiles, duration, step, keywords) that returns a
:class:`~flightsim.closedloop.records.Flight`:

* ``nonlinear`` (the default): :func:`flightsim.closedloop.flight.fly`, our equations of motion;
* ``jsbsim``: :func:`flightsim.jsbsim.runner.fly_jsbsim`, the aircraft exported to
  JSBSim (flat planet, its highest-order integrators, each command one JSBSim
  frame late).

>>> import argparse
>>> p = argparse.ArgumentParser()
>>> add_plant_option(p)
>>> select_plant(p.parse_args(["--plant", "jsbsim"])).__name__
'fly_jsbsim'
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

#: plant name -> what it is (the option's help)
PLANTS = {
    "nonlinear": "flightsim's nonlinear equations of motion (RK4, compiled)",
    "jsbsim": "the aircraft exported to JSBSim (flat planet, Adams-Bashforth 4, commands one frame late)",
}
DEFAULT_PLANT = "nonlinear"


class PlantChoiceError(ValueError):
    """An unknown plant name."""


def add_plant_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--plant {nonlinear,jsbsim}`` (default nonlinear) to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument("--plant", choices=tuple(PLANTS), default=DEFAULT_PLANT,
                        help="what the autopilot flies: " + "; ".join(f"{k}: {v}" for k, v in
                                                                     PLANTS.items())
                             + f" (default {DEFAULT_PLANT})")


def select_plant(args: argparse.Namespace) -> Callable:
    """The runner for the parsed ``--plant``: :func:`~flightsim.closedloop.flight.fly` or ``fly_jsbsim``.

    Parameters
    ----------
    args : argparse.Namespace
        With a ``plant`` attribute (absent: the default).

    Returns
    -------
    callable
        ``runner(aircraft, trim_point, autopilot, commands, duration, dt, **keywords) -> Flight``.

    Raises
    ------
    PlantChoiceError
        For a name that is not one of :data:`PLANTS`.
    """
    name = getattr(args, "plant", DEFAULT_PLANT) or DEFAULT_PLANT
    if name == "nonlinear":
        # lazy: numba and python-control, for the plant chosen only
        from flightsim.closedloop.flight import fly

        return fly
    if name == "jsbsim":
        # lazy: JSBSim, for the plant chosen only
        from flightsim.jsbsim.runner import fly_jsbsim

        return fly_jsbsim
    raise PlantChoiceError(f"--plant {name!r}: expected one of {', '.join(PLANTS)}")
