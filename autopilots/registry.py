"""Autopilots by name: the built-ins and those installed through entry points.

A package publishes a factory (a class, or a function of keyword parameters returning an
:class:`~flightsim.autopilots.base.Autopilot`) in the ``flightsim.autopilots`` entry-point
group (step 8 of the plugin contract); :func:`available` lists them and :func:`create`
builds one. Built-ins cannot be shadowed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata

from flightsim.autopilots.base import Autopilot, AutopilotError
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.autopilots.roll_sideslip_hold import RollSideslipHold

#: entry-point group through which installed packages register autopilots
ENTRY_POINT_GROUP = "flightsim.autopilots"

#: built-in autopilot factories by name
BUILTINS: dict[str, Callable[..., Autopilot]] = {
    "linear": LinearAutopilot,
    "roll-sideslip-hold": RollSideslipHold,
}


@dataclass(frozen=True)
class PluginInfo:
    """One available autopilot.

    Attributes
    ----------
    name : str
    origin : str
        ``"built-in"`` or the installing distribution ``"<name> <version>"``.
    target : str
        ``module:attribute`` of its factory.
    summary : str
        First line of the factory's docstring, or why it failed to load.
    loadable : bool
    """

    name: str
    origin: str
    target: str
    summary: str
    loadable: bool = True

    def to_dict(self) -> dict:
        """Plain data."""
        return {"name": self.name, "origin": self.origin, "target": self.target,
                "summary": self.summary, "loadable": self.loadable}


def _summary(obj) -> str:
    doc = (getattr(obj, "__doc__", None) or "").strip()
    return doc.splitlines()[0] if doc else ""


def _entry_points() -> list[metadata.EntryPoint]:
    return list(metadata.entry_points(group=ENTRY_POINT_GROUP))


def available() -> list[PluginInfo]:
    """Built-in and installed autopilots, built-ins first, each group sorted by name.

    An installed entry point whose name a built-in already has is listed as not
    loadable (built-ins cannot be shadowed); one that fails to import is listed
    with the error.
    """
    out = [PluginInfo(n, "built-in", f"{f.__module__}:{f.__qualname__}", _summary(f))
           for n, f in sorted(BUILTINS.items())]
    for ep in sorted(_entry_points(), key=lambda e: e.name):
        dist = getattr(ep, "dist", None)
        origin = f"{dist.name} {dist.version}" if dist is not None else "installed"
        if ep.name in BUILTINS:
            out.append(PluginInfo(ep.name, origin, ep.value, "ignored: a built-in has this name",
                                  False))
            continue
        try:
            obj = ep.load()
        except Exception as exc:  # a broken third-party package must not break the listing
            out.append(PluginInfo(ep.name, origin, ep.value, f"failed to load: {exc}", False))
            continue
        out.append(PluginInfo(ep.name, origin, ep.value, _summary(obj)))
    return out


def load(name: str) -> Callable[..., Autopilot]:
    """The factory of the autopilot called ``name`` (built-in first, then entry points).

    Raises
    ------
    AutopilotError
        If no autopilot has that name (the message lists the known ones).
    """
    if name in BUILTINS:
        return BUILTINS[name]
    for ep in _entry_points():
        if ep.name == name:
            obj = ep.load()
            if not callable(obj):
                raise AutopilotError(f"autopilot {name!r}: entry point {ep.value} is not callable")
            return obj
    known = sorted(set(BUILTINS) | {e.name for e in _entry_points()})
    raise AutopilotError(f"unknown autopilot {name!r}; known: {', '.join(known)}")


def create(name: str, **parameters) -> Autopilot:
    """Build the autopilot ``name`` with keyword ``parameters``.

    Raises
    ------
    AutopilotError
        If the name is unknown or the factory does not return an :class:`Autopilot`.
    """
    obj = load(name)(**parameters)
    if not isinstance(obj, Autopilot):
        raise AutopilotError(f"autopilot {name!r}: its factory returned {type(obj).__name__}, "
                             "not an Autopilot")
    return obj
