"""Linear models of a stock JSBSim aircraft, in flightsim's named form.

:func:`linearize_stock` differentiates the JSBSim model itself by central differences
through its property tree: each state perturbation is written as an initial
condition (Euler angles, body velocities, body rates at the trim's position),
``run_ic()`` evaluates the model with integration suspended, the FCS and the engines
settle (engines in equilibrium with the throttle: a quasi-steady thrust), and the
derivatives are JSBSim's own body accelerations and Euler rates, turned into
d(V, alpha, beta)/dt and, in stability axes, d(p_s, r_s)/dt. No integration step
enters: the error of a column is that of the difference itself, truncation (falls
with the step) against rounding and table kinks (grow as the step falls). The step
of each column is chosen from that error: on a ladder of steps a factor 4 apart the
column is differenced at each, and the step kept is the one whose column agrees best
with the next smaller step's (Richardson's estimate of the difference error); the
model records each column's step and error estimate.

:func:`lateral_model` is JSBSim's own FGLinearization of the same aircraft (its lateral
block, in the same axes): an independent linearization to compare with.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
from flightsim.analysis.linearize import LinearModel
from flightsim.jsbsim.plant import JSBSimPlant, JSBSimPlantError
from flightsim.jsbsim.stock import steady, write_state

#: states a stock linearization can have (p, r in the axes asked)
STATES = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta")
#: named state sets: (states, default axes), as :data:`flightsim.analysis.coordinate_map.STATE_SETS`
STATE_SETS = {
    "full": (STATES, "body"),
    "longitudinal": (("V", "alpha", "q", "theta"), "body"),
    "lateral": (("beta", "p", "r", "phi"), "body"),
    "parashar": (("beta", "phi", "p", "r"), "stability"),
    "hess": (("phi", "beta", "p", "r"), "body"),
}
_UNITS = {"V": "ft/s", "alpha": "rad", "beta": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
          "phi": "rad", "theta": "rad"}
#: the largest step of each coordinate's ladder (ft/s for V, rad or rad/s, flightsim control units)
_BASE_STEP = {"V": 1.0, "alpha": 1e-2, "beta": 1e-2, "p": 1e-2, "q": 1e-2, "r": 1e-2, "phi": 1e-2,
              "theta": 1e-2}
_BASE_STEP_INPUT = 1e-2
#: steps on each ladder (the smallest is the base step / 4^(LADDER - 1))
LADDER = 9


class _Model:
    """The stock aircraft's state derivative at a state near its trim."""

    def __init__(self, plant: JSBSimPlant, trim_point):
        plant.start(trim_point)
        f = plant.fdm
        self.plant, self.f = plant, f
        self.pos = (f["position/lat-geod-rad"], f["position/long-gc-rad"], f["position/h-sl-ft"])
        self.psi = f["attitude/psi-rad"]
        self.x0 = {"V": f["velocities/vt-fps"], "alpha": f["aero/alpha-rad"], "beta": f["aero/beta-rad"],
                   "p": f["velocities/p-rad_sec"], "q": f["velocities/q-rad_sec"],
                   "r": f["velocities/r-rad_sec"], "phi": f["attitude/phi-rad"],
                   "theta": f["attitude/theta-rad"]}
        self.cmd0 = {ch.command: f[ch.command] for ch in plant.channels.values()}

    def derivative(self, x: dict, axes: str, du: dict | None = None) -> dict:
        """d/dt of every coordinate of :data:`STATES` at ``x`` (p, r in ``axes``) with the
        control perturbations ``du`` (flightsim units)."""
        f = self.f
        V, a, b = x["V"], x["alpha"], x["beta"]
        ca, sa = math.cos(a), math.sin(a)
        if axes == "stability":
            p, r = x["p"] * ca - x["r"] * sa, x["p"] * sa + x["r"] * ca
        else:
            p, r = x["p"], x["r"]
        u, v, w = V * ca * math.cos(b), V * math.sin(b), V * sa * math.cos(b)
        write_state(f, {**x, "p": p, "r": r, "psi": self.psi, "pos": self.pos})
        for c, val in self.cmd0.items():
            f[c] = val
        for name, d in (du or {}).items():
            ch = self.plant.channels[name]
            f[ch.command] = self.cmd0[ch.command] + ch.gain * d
        f.run_ic()
        steady(f)
        ud, vd, wd = (f[f"accelerations/{c}dot-ft_sec2"] for c in "uvw")
        pd, qd, rd = (f[f"accelerations/{c}dot-rad_sec2"] for c in "pqr")
        Vd = (u * ud + v * vd + w * wd) / V
        uw = u * u + w * w
        ad = (u * wd - w * ud) / uw
        bd = (V * vd - v * Vd) / (V * math.sqrt(uw))
        if axes == "stability":
            ps, rs = x["p"], x["r"]
            pd, rd = pd * ca + rd * sa + ad * rs, rd * ca - pd * sa - ad * ps
        return {"V": Vd, "alpha": ad, "beta": bd, "p": pd, "q": qd, "r": rd,
                "phi": f["velocities/phidot-rad_sec"], "theta": f["velocities/thetadot-rad_sec"]}


def _column(fun, h0: float) -> tuple[np.ndarray, float, float]:
    """Central differences of ``fun(h) - fun(-h)`` on the step ladder: (column, step, error)."""
    cols, steps = [], []
    for k in range(LADDER):
        h = h0 / 4.0 ** k
        cols.append((fun(h) - fun(-h)) / (2.0 * h))
        steps.append(h)
    errs = []
    for k in range(LADDER - 1):
        scale = max(float(np.max(np.abs(cols[k + 1]))), 1e-300)
        errs.append(float(np.max(np.abs(cols[k] - cols[k + 1]))) / scale)
    k = int(np.argmin(errs))
    return cols[k + 1], steps[k + 1], errs[k]


def linearize_stock(plant: JSBSimPlant, trim_point, states: str | list[str] = "lateral",
                    inputs: list[str] | None = None, outputs: list[str] | None = None,
                    axes: str | None = None) -> LinearModel:
    """Linearize a stock JSBSim aircraft at its trim by central differences (module docstring).

    Parameters
    ----------
    plant : JSBSimPlant
        A stock plant (:func:`flightsim.jsbsim.stock.stock_plant`).
    trim_point : StockTrim
    states : str or list of str
        A named set of :data:`STATE_SETS` or names from :data:`STATES`.
    inputs : list of str, optional
        The plant's controls (default: all).
    outputs : list of str, optional
        States to output (default: the states).
    axes : {"body", "stability"}, optional
        Axes of p and r (default: the set's).

    Returns
    -------
    LinearModel
        Named states, inputs and outputs; its ``sys`` a python-control StateSpace; the
        steps and error estimates in ``approximations``-free form under ``steps``.

    Raises
    ------
    JSBSimPlantError
        For an unknown state, input, output or axes name.
    """
    if plant.kind != "stock":
        raise JSBSimPlantError(f"linearize_stock: expected a stock plant, got a {plant.kind} one")
    if isinstance(states, str):
        if states not in STATE_SETS:
            raise JSBSimPlantError(f"unknown state set {states!r}; known: {', '.join(STATE_SETS)} "
                                   f"(or a list from {', '.join(STATES)})")
        names, default_axes = STATE_SETS[states]
        names = list(names)
    else:
        names, default_axes = list(states), "body"
    bad = [s for s in names if s not in STATES]
    if bad or not names:
        raise JSBSimPlantError(f"states {bad or names}: a stock JSBSim linearization has {', '.join(STATES)}")
    axes = axes or default_axes
    if axes not in ("body", "stability"):
        raise JSBSimPlantError(f"axes {axes!r}: expected 'body' or 'stability'")
    inputs = list(plant.params.input_names) if inputs is None else list(inputs)
    bad = [u for u in inputs if u not in plant.channels]
    if bad:
        raise JSBSimPlantError(f"inputs {bad}: the plant's controls are {', '.join(plant.channels)}")
    outputs = list(names) if outputs is None else list(outputs)
    bad = [y for y in outputs if y not in names]
    if bad:
        raise JSBSimPlantError(f"outputs {bad}: a stock linearization outputs its states "
                               f"({', '.join(names)})")
    m = _Model(plant, trim_point)
    x0 = dict(m.x0)
    if axes == "stability":
        ca, sa = math.cos(x0["alpha"]), math.sin(x0["alpha"])
        x0["p"], x0["r"] = m.x0["p"] * ca + m.x0["r"] * sa, m.x0["r"] * ca - m.x0["p"] * sa
    n = len(names)
    A = np.zeros((n, n))
    B = np.zeros((n, len(inputs)))
    steps = {}

    def vec(d: dict) -> np.ndarray:
        return np.array([d[s] for s in names])

    for j, s in enumerate(names):
        def fs(h, s=s):
            x = dict(x0)
            x[s] += h
            return vec(m.derivative(x, axes))
        A[:, j], h, e = _column(fs, _BASE_STEP[s])
        steps[s] = {"step": h, "error": e}
    for j, u in enumerate(inputs):
        def fu(h, u=u):
            return vec(m.derivative(x0, axes, {u: h}))
        B[:, j], h, e = _column(fu, _BASE_STEP_INPUT)
        steps[u] = {"step": h, "error": e}
    plant.start(trim_point)
    C = np.zeros((len(outputs), n))
    for i, y in enumerate(outputs):
        C[i, names.index(y)] = 1.0
    sys = ct.ss(A, B, C, np.zeros((len(outputs), len(inputs))), states=names, inputs=inputs,
                outputs=outputs, name=f"{plant.params.aircraft.name}-linear")
    units = {**{s: _UNITS[s] for s in names},
             **{u: plant.params.inputs[plant.params.input_names.index(u)].unit for u in inputs}}
    lm = LinearModel(sys, trim_point, axes, units)
    lm.steps = steps
    return lm


#: FGLinearization's lateral states and inputs (JSBSim 1.3 FGStateSpace names)
_FGL_LATERAL = ("Beta", "Phi", "P", "R")
_FGL_INPUTS = {"fcs/aileron-cmd-norm": "DaCmd", "fcs/rudder-cmd-norm": "DrCmd",
               "fcs/elevator-cmd-norm": "DeCmd", "fcs/throttle-cmd-norm[0]": "ThtlCmd"}


def lateral_model(plant: JSBSimPlant, trim_point, axes: str = "stability",
                  inputs: tuple[str, ...] = ("aileron", "rudder")) -> ct.StateSpace:
    """JSBSim's own lateral linear model at a trim point, from FGLinearization.

    FGLinearization differentiates the whole JSBSim aircraft (its FCS, dampers
    included) in its states (Vt, alpha, theta, q, beta, phi, p, psi, r, position) and
    its standard commands; this keeps beta, phi, p, r, turns p and r into stability
    axes (``axes="stability"``, at the trim's alpha) and the commands into flightsim
    controls through the plant's channels. The result is in the form a flightsim
    linearization has (``linearize(tp, "parashar", ...)``), so a design method can be
    given JSBSim's aircraft instead of ours.

    Parameters
    ----------
    plant : JSBSimPlant
    trim_point : object
        The plant's trim point (see :meth:`JSBSimPlant.start`).
    axes : {"stability", "body"}
    inputs : tuple of str
        flightsim controls whose command FGLinearization perturbs (aileron, rudder,
        elevator or throttle channels on JSBSim's standard commands).

    Returns
    -------
    control.StateSpace
        States and outputs beta, phi, p, r (rad, rad/s); inputs the controls.

    Raises
    ------
    JSBSimPlantError
        For an unknown axes name, or a control whose channel is not a standard command.
    """
    import jsbsim

    if axes not in ("stability", "body"):
        raise JSBSimPlantError(f"axes {axes!r}: expected 'stability' or 'body'")
    cols, gains = [], []
    for name in inputs:
        ch = plant.channels.get(name)
        if ch is None or ch.command not in _FGL_INPUTS:
            raise JSBSimPlantError(f"lateral_model: {name!r} is not a control on one of JSBSim's standard "
                                   f"commands ({', '.join(_FGL_INPUTS)})")
        cols.append(_FGL_INPUTS[ch.command])
        gains.append(ch.gain)
    plant.start(trim_point)
    alpha = plant.fdm["aero/alpha-rad"]
    lin = jsbsim.FGLinearization(plant.fdm)
    plant.start(trim_point)  # FGLinearization leaves integration suspended
    xi = [list(lin.x_names).index(n) for n in _FGL_LATERAL]
    ui = [list(lin.u_names).index(n) for n in cols]
    A = np.asarray(lin.system_matrix)[np.ix_(xi, xi)]
    B = np.asarray(lin.input_matrix)[np.ix_(xi, ui)] * np.array(gains)
    if axes == "stability":
        ca, sa = math.cos(alpha), math.sin(alpha)
        T = np.eye(4)
        T[2:, 2:] = [[ca, sa], [-sa, ca]]
        A = T @ A @ np.linalg.inv(T)
        B = T @ B
    names = ["beta", "phi", "p", "r"]
    return ct.ss(A, B, np.eye(4), np.zeros((4, len(inputs))), states=names, outputs=names,
                 inputs=list(inputs), name=f"jsbsim-{plant.kind}-lateral")

