"""Finding scenarios: the modules of :mod:`flightsim.scenarios`, listed at run time.

The core never imports a scenario by name: :func:`discover` lists the package's modules
(``_``-prefixed modules are helpers), and :func:`get` finds one by name, or a script by path.
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
from pathlib import Path

from flightsim.scenario.base import Scenario
from flightsim.scenario.results import ScenarioError

#: the package whose modules are the scenarios
PACKAGE = "flightsim.scenarios"


def _package():
    return importlib.import_module(PACKAGE)


def scenario_modules() -> list[str]:
    """Module names of the scenarios package (helpers, ``_*``, excluded), sorted."""
    pkg = _package()
    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


def load_module_scenario(module) -> Scenario:
    """The ``SCENARIO`` of a module, checked."""
    sc = getattr(module, "SCENARIO", None)
    if not isinstance(sc, Scenario):
        raise ScenarioError(f"{module.__name__}: expected a module attribute SCENARIO holding a "
                            f"flightsim.scenario.base.Scenario, got {type(sc).__name__}")
    return sc


def discover() -> dict[str, Scenario]:
    """Every scenario of the package by name (dashes), sorted."""
    out = {}
    for mod in scenario_modules():
        sc = load_module_scenario(importlib.import_module(f"{PACKAGE}.{mod}"))
        if sc.name != mod.replace("_", "-"):
            raise ScenarioError(f"{PACKAGE}.{mod}: its scenario is named {sc.name!r}; expected "
                                f"{mod.replace('_', '-')!r} (the module name with dashes)")
        out[sc.name] = sc
    return out


def get(name: str, allow_script: bool = False) -> Scenario:
    """The scenario called ``name`` (dashes or underscores); with ``allow_script``, also the one in
    a ``.py`` file.

    A script is Python that runs as it is loaded: only a path the user gave on the command line
    (``flightsim fly FILE.py``, ``flightsim replay REC --allow-script FILE.py``) may be one,
    never a name that comes from data (a recording's properties).

    Raises
    ------
    ScenarioError
        No such scenario (the message lists the known ones), or a script path not allowed.
    """
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"scenario {name!r}: expected a scenario name")
    if name.endswith(".py") or "/" in name or "\\" in name:
        if not allow_script:
            raise ScenarioError(f"scenario {name!r}: a script path, not the name of a shipped scenario; "
                                "a script runs only when given on the command line")
        path = Path(name)
        if not path.is_file() or path.suffix != ".py":
            raise ScenarioError(f"scenario file {name!r} not found (expected an existing .py file)")
        spec = importlib.util.spec_from_file_location(f"_flightsim_scenario_{path.stem}", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return load_module_scenario(mod)
    mod = name.replace("-", "_")
    if mod.startswith("_") or not mod.isidentifier() or mod not in scenario_modules():
        known = ", ".join(m.replace("_", "-") for m in scenario_modules())
        raise ScenarioError(f"unknown scenario {name!r}; known: {known or 'none'}")
    sc = load_module_scenario(importlib.import_module(f"{PACKAGE}.{mod}"))
    return sc
