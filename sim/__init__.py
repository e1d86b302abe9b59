"""flightsim: nonlinear 6-DOF flight simulation for decoupling autopilots.

Importing the package changes nothing in the process: numba's cache folder is chosen where the
kernels are loaded (:mod:`flightsim.jit`), and the command line sets its own thread defaults.
"""

__version__ = "0.1.0"


# ------------------------------------------------------------------------------ the public API
# Each name is imported on first use (PEP 562), so ``import flightsim`` imports neither NumPy
# nor numba: a command-line start and the recording process do without them.
_API = {
    "load_aircraft": ("flightsim.core.model", "load_aircraft"),
    "trim": ("flightsim.analysis.trim", "trim"),
    "linearize": ("flightsim.analysis.linearize", "linearize"),
    "simulate": ("flightsim.core.simulate", "simulate"),
    "fly": ("flightsim.closedloop.flight", "fly"),
    "record": ("flightsim.recording.recorder", "record_closed_loop"),
    "record_flight_log": ("flightsim.recording.recorder", "record_flight_log"),
    "LinearAutopilot": ("flightsim.autopilots.linear_autopilot", "LinearAutopilot"),
    **{name: ("flightsim.closedloop.profiles", name)
       for name in ("Profile", "Constant", "Step", "Doublet", "Ramp", "Table")},
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    try:
        module, attr = _API[name]
    except KeyError:
        raise AttributeError(f"module 'flightsim' has no attribute {name!r}") from None
    import importlib

    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
