"""The one layout declaration (flightsim.core.signals) against the kernel's indices and what the
kernel writes: each named output slot holds the quantity of that name, checked by closed forms
(flat Earth, still air, sea level) and the 1976 standard atmosphere's printed sea-level values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from flightsim.core import dynamics as dyn
from flightsim.core import lookup
from flightsim.core import signals as sg
from flightsim.core.model import load_aircraft
from flightsim.core.params import build, evaluate
from flightsim.core.state import dcm_from_quaternion, quaternion_from_euler


def _constants(prefix: str, module=dyn) -> dict[str, int]:
    return {k: v for k, v in vars(module).items() if k.startswith(prefix) and isinstance(v, int)}


def test_every_output_row_has_one_kernel_constant_and_the_params_names_follow_the_table():
    ys = _constants("Y_")
    # Y_C is the first of six coefficient rows C0..C5
    covered = sorted([*ys.values(), *range(dyn.Y_C + 1, dyn.Y_C + 6)])
    assert covered == list(range(len(sg.OUTPUT_BASE))) == list(range(dyn.NY_BASE))
    p = build(load_aircraft("f86"))
    names = p.output_names[:dyn.NY_BASE]
    for i, (name, unit, _) in enumerate(sg.OUTPUT_BASE):
        assert p.outputs[i].unit == unit
        if not (name.startswith("C") and name[1:].isdigit()):
            assert names[i] == name
    assert names[dyn.Y_C:dyn.Y_C + 6] == ["CD", "CY", "CL", "Cl", "Cm", "Cn"]


@pytest.mark.parametrize("prefix, table, module", [
    ("P_", sg.PARAMETERS, dyn), ("A_", sg.ACTUATOR_COLUMNS, dyn), ("E_", sg.ENGINE_COLUMNS, dyn),
    ("S_", sg.SENSOR_COLUMNS, dyn), ("T_", sg.TABLE_COLUMNS, lookup)])
def test_packed_layouts_are_end_to_end_without_overlap(prefix, table, module):
    slots = []
    for name, size, _ in table:
        start = sg.offsets(table)[name]
        slots.extend(range(start, start + size))
    assert slots == list(range(sum(size for _, size, _ in table)))
    starts = sorted(v for k, v in _constants(prefix, module).items() if k != "P_SIZE")
    assert starts == sorted(sg.offsets(table)[name] for name, _, _ in table)


def test_packed_arrays_have_the_declared_widths():
    p = build(load_aircraft("f86"))
    m = p.arrays
    assert m.pf.shape == (dyn.P_SIZE,) == (sg.offsets(sg.PARAMETERS)["size"],)
    assert m.act.shape[1] == sg.offsets(sg.ACTUATOR_COLUMNS)["size"]
    assert m.eng.shape[1] == sg.offsets(sg.ENGINE_COLUMNS)["size"]
    assert m.sen.shape[1] == sg.offsets(sg.SENSOR_COLUMNS)["size"]
    assert m.tabi.shape[1] == sg.offsets(sg.TABLE_COLUMNS)["size"]
    assert [s.name for s in p.states[:dyn.N_RIGID]] == [s.name for s in sg.RIGID_STATES]
    assert p.arrays.pf[dyn.P_MASS] == pytest.approx(p.aircraft.mass)


def test_each_named_output_holds_its_quantity():
    p = build(load_aircraft("f86"))
    u_b, v_b, w_b = 300.0, 12.0, 25.0
    phi, theta, psi = 0.2, 0.1, -0.7
    rates = (0.05, -0.02, 0.03)
    x = np.zeros(p.nx)
    x[dyn.X_VEL:dyn.X_VEL + 3] = u_b, v_b, w_b
    x[dyn.X_QUAT:dyn.X_QUAT + 4] = quaternion_from_euler(phi, theta, psi)
    x[dyn.X_RATE:dyn.X_RATE + 3] = rates
    x[dyn.X_POS:dyn.X_POS + 3] = 100.0, -50.0, 0.0
    _, y = evaluate(0.0, x, np.zeros(p.nu), p)
    out = dict(zip(p.output_names, y, strict=True))
    V = math.sqrt(u_b**2 + v_b**2 + w_b**2)
    v_ned = dcm_from_quaternion(quaternion_from_euler(phi, theta, psi)).T @ [u_b, v_b, w_b]
    # US 1976 standard atmosphere at sea level (NASA-TM-X-74335 tables, English units)
    rho, a, T, pres = 2.3769e-3, 1116.45, 518.67, 2116.22
    expect = {
        "V": V, "alpha": math.atan2(w_b, u_b), "beta": math.asin(v_b / V), "h": 0.0,
        "phi": phi, "theta": theta, "psi": psi, "p": rates[0], "q": rates[1], "r": rates[2],
        "p_e": rates[0], "q_e": rates[1], "r_e": rates[2],
        "v_north": v_ned[0], "v_east": v_ned[1], "v_down": v_ned[2], "V_ground": V,
        "gamma": math.asin(-v_ned[2] / V), "chi": math.atan2(v_ned[1], v_ned[0]),
        "lat": 0.0, "lon": 0.0, "g_local": 9.80665 / 0.3048,
        "rho": rho, "a_sound": a, "temperature": T, "pressure": pres,
        "qbar": 0.5 * rho * V * V, "mach": V / a,
        "q_hat": rates[1] * p.aircraft.cbar / (2 * V),
    }
    for name, value in expect.items():
        assert out[name] == pytest.approx(value, rel=2e-5, abs=1e-12), name
    # the load factor and the specific force are the same slot family
    assert out["nz"] == pytest.approx(-out["az"] / (9.80665 / 0.3048), rel=1e-12)
    assert out["ax"] == pytest.approx(out["Fx"] / p.aircraft.mass, rel=1e-12)
