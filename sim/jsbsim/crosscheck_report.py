"""The outcome of a cross-check against JSBSim: one :class:`Check` per question, and the
:class:`CrossCheckReport` of an aircraft (its table and its plain data).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: compared trajectory signals and their units
TRAJ_STATES = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "altitude", "north", "east")
TRAJ_UNITS = {"V": "ft/s", "alpha": "rad", "beta": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
              "phi": "rad", "theta": "rad", "psi": "rad", "altitude": "ft", "north": "ft", "east": "ft"}


@dataclass
class Check:
    """One cross-check's outcome.

    Attributes
    ----------
    name : str
    status : str
        ``"pass"``, ``"fail"`` or ``"pending"`` (could not run; ``summary`` says why).
    summary : str
        One line for the table.
    numbers : dict
        Plain data: the measured agreement and the tolerances.
    """

    name: str
    status: str
    summary: str
    numbers: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain data."""
        return {"name": self.name, "status": self.status, "summary": self.summary,
                "numbers": _plain(self.numbers)}


@dataclass
class CrossCheckReport:
    """All cross-checks of one aircraft.

    Attributes
    ----------
    aircraft : str
    checks : list of Check
    settings : dict
        Steps, integrators, planet radius, durations.
    png : str or None
        The trajectory overlay, if written.
    elapsed_s : float
    """

    aircraft: str
    checks: list[Check]
    settings: dict = field(default_factory=dict)
    png: str | None = None
    elapsed_s: float = 0.0

    @property
    def passed(self) -> bool:
        """True when no check failed (pending checks are listed, not failed)."""
        return all(c.status != "fail" for c in self.checks)

    @property
    def pending(self) -> list[str]:
        """Names of the checks that could not run."""
        return [c.name for c in self.checks if c.status == "pending"]

    def table(self) -> str:
        """A text table: one line per check, then the trajectory details."""
        w = max(len(c.name) for c in self.checks)
        lines = [f"flightsim vs JSBSim: {self.aircraft}  ({self.elapsed_s:.1f} s)", ""]
        for c in self.checks:
            lines.append(f"  {c.name:<{w}}  {c.status.upper():<7}  {c.summary}")
        for c in self.checks:
            rows = c.numbers.get("states") if c.name.startswith("trajectory") else None
            if not rows:
                continue
            lines += ["", f"  {c.name}: largest difference beside JSBSim's integration error "
                          "(step halved), ours, and the flat planet's residual",
                      f"    {'state':<9} {'unit':<6} {'|ours-JSBSim|':>13} {'JSBSim err':>11} "
                      f"{'ours err':>10} {'planet':>10} {'tolerance':>10}"]
            for s, r in rows.items():
                lines.append(f"    {s:<9} {TRAJ_UNITS[s]:<6} {r['difference']:13.3e} "
                             f"{r['jsbsim_error']:11.3e} {r['ours_error']:10.3e} {r['planet']:10.3e} "
                             f"{r['tolerance']:10.3e}"
                             + ("" if r["difference"] <= r["tolerance"] else "  <-- over"))
        if self.png:
            lines += ["", f"  overlay: {self.png}"]
        lines += ["", "  result: " + ("PASS" if self.passed else "FAIL")
                  + (f" (pending: {', '.join(self.pending)})" if self.pending else "")]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """Plain data."""
        return {"aircraft": self.aircraft, "passed": self.passed, "pending": self.pending,
                "checks": [c.to_dict() for c in self.checks], "settings": _plain(self.settings),
                "png": self.png, "elapsed_s": self.elapsed_s}


def _plain(v):
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.floating | np.integer):
        return v.item()
    return v
