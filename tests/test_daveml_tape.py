"""The DAVE-ML tape: compiled models agree with the Python evaluator, and are complex-step exact.

The F-16 aerodynamics and propulsion files are run on their embedded check cases and at
thousands of random points (inside the tables and beyond their ends, where they hold), and a
small synthetic model covers what the F-16 does not use (three-dimensional tables,
extrapolation, piecewise with several pieces, trigonometry, limits on computed variables).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flightsim.core.model import aircraft_dir
from flightsim.daveml.parse import load_daveml
from flightsim.daveml.tape import Tape, TapeError, TapePart, compile_tape, required_inputs
from flightsim.daveml.tape_run import H_DBASE, H_SIZE, run_tape

NESC = aircraft_dir() / "nesc"
AERO_OUT = ["aeroBodyForceCoefficient_X", "aeroBodyForceCoefficient_Y", "aeroBodyForceCoefficient_Z",
            "aeroBodyMomentCoefficient_Roll", "aeroBodyMomentCoefficient_Pitch",
            "aeroBodyMomentCoefficient_Yaw"]
PROP_OUT = ["thrustBodyForce_X", "thrustBodyForce_Y", "thrustBodyForce_Z", "thrustBodyMoment_Roll",
            "thrustBodyMoment_Pitch", "thrustBodyMoment_Yaw"]


@pytest.fixture(scope="module")
def aero():
    m = load_daveml(NESC / "F16_aero.dml")
    ins = [s.name for s in m.inputs]
    return m, ins, compile_tape(TapePart(m, ins, AERO_OUT))


@pytest.fixture(scope="module")
def prop():
    m = load_daveml(NESC / "F16_prop.dml")
    ins = [s.name for s in m.inputs]
    return m, ins, compile_tape(TapePart(m, ins, PROP_OUT))


def _check_cases(model, ins, outs, tape):
    worst = 0.0
    for shot in model.check_cases:
        given = {s.var_id: s.value for s in shot.inputs}
        ref = model.evaluate(given)
        vals = [given.get(model.var_id(k), model.variables[model.var_id(k)].initial_value)
                for k in ins]
        got = tape.run(np.array(vals, dtype=float))
        for o, g in zip(outs, got, strict=True):
            r = ref[model.var_id(o)]
            worst = max(worst, abs(g - r) / max(abs(r), 1e-300))
        # and the file's own expected outputs, at its tolerances
        for s in shot.outputs:
            if s.name in outs:
                assert abs(got[outs.index(s.name)] - s.value) <= s.tol, (shot.name, s.name)
    return worst


def test_f16_aero_and_prop_tapes_reproduce_the_check_cases(aero, prop):
    m, ins, tape = aero
    assert len(m.check_cases) == 16
    assert _check_cases(m, ins, AERO_OUT, tape) <= 1e-12
    m, ins, tape = prop
    assert len(m.check_cases) == 9
    assert _check_cases(m, ins, PROP_OUT, tape) <= 1e-12


def _random_aero(rng, n):
    # beyond the tables' ends too (alpha -10..45, beta -30..30, elevator -24..24 deg), where
    # they hold their end values; vt down through its minValue of 0.1 ft/s
    return np.column_stack([rng.uniform(-5, 1500, n), rng.uniform(-20, 55, n), rng.uniform(-40, 40, n),
                            rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n),
                            rng.uniform(-30, 30, n), rng.uniform(-25, 25, n), rng.uniform(-35, 35, n)])


def _random_prop(rng, n):
    return np.column_stack([rng.uniform(-10, 110, n), rng.uniform(-5000, 60000, n),
                            rng.uniform(-0.1, 1.2, n)])


@pytest.mark.parametrize("which", ["aero", "prop"])
def test_tape_equals_the_python_evaluator_at_random_points(which, aero, prop):
    m, ins, tape = aero if which == "aero" else prop
    outs = AERO_OUT if which == "aero" else PROP_OUT
    f = m.evaluator(ins, outs)
    rng = np.random.default_rng(20240611)
    pts = (_random_aero if which == "aero" else _random_prop)(rng, 3000)
    ref = np.array([f(list(p)) for p in pts])
    got = np.array([tape.run(p) for p in pts])
    scale = np.maximum(np.maximum(np.abs(ref), 1e-3 * np.max(np.abs(ref), axis=0)), 1e-300)
    assert np.max(np.abs(got - ref) / scale) <= 1e-12


def _complex_step(tape, x, k, h=1e-30):
    z = x.astype(complex)
    z[k] += 1j * h
    return tape.run(z).imag / h


@pytest.mark.parametrize("which", ["aero", "prop"])
def test_complex_step_derivatives_equal_central_differences(which, aero, prop):
    m, ins, tape = aero if which == "aero" else prop
    rng = np.random.default_rng(7)
    # inside the tables: the model is smooth within a cell and random points sit well inside one
    if which == "aero":
        pts = np.column_stack([rng.uniform(200, 1200, 40), rng.uniform(-9, 44, 40),
                               rng.uniform(-29, 29, 40), rng.uniform(-2, 2, (40, 3)),
                               rng.uniform(-23, 23, 40), rng.uniform(-20, 20, 40),
                               rng.uniform(-29, 29, 40)])
    else:
        pts = np.column_stack([rng.uniform(1, 99, 40), rng.uniform(100, 49000, 40),
                               rng.uniform(0.01, 0.99, 40)])
    worst = 0.0
    for x in pts:
        base = tape.run(x)
        for k in range(len(ins)):
            cs = _complex_step(tape, x, k)
            h = 1e-6 * max(abs(x[k]), 1.0)
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            cd = (tape.run(xp) - tape.run(xm)) / (2 * h)
            # and the real part is untouched by the complex step
            z = x.astype(complex)
            z[k] += 1e-30j
            np.testing.assert_array_equal(tape.run(z).real, base)
            scale = np.maximum(np.abs(cs), 1e-6 * max(np.max(np.abs(base)), 1e-12) / max(abs(x[k]), 1.0))
            worst = max(worst, float(np.max(np.abs(cs - cd) / scale)))
    assert worst < 1e-5


def test_complex_step_through_zero_sideslip_keeps_the_slope(aero):
    """Cl and Cn are built as sign(beta) * table(|beta|): odd in beta, smooth through 0. The
    derivative at beta = 0 is the slope of the |beta| tables' first segment, as the central
    difference says; an abs() that took sign(0) = 0 would lose it (and the dihedral effect of
    every linearization at zero sideslip with it)."""
    _, ins, tape = aero
    x = np.array([565.7, 2.65, 0.0, 0.0, 0.0, 0.0, -3.24, 0.0, 0.0])
    k = ins.index("angleOfSideslip")
    cs = _complex_step(tape, x, k)
    h = 1e-4
    xp, xm = x.copy(), x.copy()
    xp[k], xm[k] = h, -h
    cd = (tape.run(xp) - tape.run(xm)) / (2 * h)
    np.testing.assert_allclose(cs, cd, rtol=1e-9, atol=1e-15)
    roll = AERO_OUT.index("aeroBodyMomentCoefficient_Roll")
    yaw = AERO_OUT.index("aeroBodyMomentCoefficient_Yaw")
    assert cs[roll] < 0 < cs[yaw]  # dihedral effect and weathercock stability


def test_tape_is_small_and_reuses_registers(aero):
    _, _, tape = aero
    assert tape.n_registers < tape.n_instructions / 2
    assert tape.n_registers <= 64


def test_bound_code_runs_on_a_shifted_data_array(prop):
    m, ins, tape = prop
    code = tape.bound([7, 8, 9], list(range(6)), 5)
    regs = np.zeros(tape.n_registers)
    regs[tape.input_registers] = [60.0, 20000.0, 0.7]
    run_tape(code, np.concatenate([np.full(5, np.nan), tape.data]), regs)
    np.testing.assert_array_equal(regs[tape.output_registers], tape.run([60.0, 20000.0, 0.7]))
    assert list(code[H_SIZE + 1:H_SIZE + 7:2]) == [7, 8, 9] and code[H_DBASE] == 5


# ------------------------------------------------------------------------------ synthetic model
_SYNTH = """<?xml version="1.0"?>
<DAVEfunc xmlns="http://daveml.org/2010/DAVEML">
  <fileHeader name="tape test model"/>
  <variableDef name="x" varID="x" units="nd"><isInput/></variableDef>
  <variableDef name="y" varID="y" units="nd" minValue="-2" maxValue="3"><isInput/></variableDef>
  <variableDef name="z" varID="z" units="nd" initialValue="0.5"><isInput/></variableDef>
  <variableDef name="k" varID="k" units="nd" initialValue="2.5"/>
  <variableDef name="t3" varID="t3" units="nd"/>
  <variableDef name="t1" varID="t1" units="nd"/>
  <variableDef name="pw" varID="pw" units="nd">
    <calculation><math><piecewise>
      <piece><apply><sin/><ci>x</ci></apply><apply><lt/><ci>x</ci><cn>-1</cn></apply></piece>
      <piece><apply><cos/><ci>y</ci></apply><apply><leq/><cn>-1</cn><ci>x</ci><cn>1</cn></apply></piece>
      <otherwise><apply><power/><apply><abs/><ci>x</ci></apply><ci>k</ci></apply></otherwise>
    </piecewise></math></calculation>
  </variableDef>
  <variableDef name="rel" varID="rel" units="nd">
    <calculation><math><apply><plus/>
      <apply><gt/><ci>x</ci><ci>y</ci></apply><apply><geq/><ci>y</ci><cn>0</cn></apply>
      <apply><eq/><ci>z</ci><cn>0.5</cn></apply><apply><neq/><ci>x</ci><cn>0</cn></apply>
    </apply></math></calculation>
  </variableDef>
  <variableDef name="lim" varID="lim" units="nd" minValue="-1" maxValue="4">
    <calculation><math><apply><minus/><apply><times/><ci>x</ci><ci>y</ci><cn>2</cn></apply>
      <apply><divide/><ci>t3</ci><apply><plus/><cn>3</cn><apply><power/><ci>z</ci><cn>2</cn></apply></apply></apply>
    </apply></math></calculation>
  </variableDef>
  <variableDef name="out" varID="out" units="nd"><isOutput/>
    <calculation><math><apply><plus/><ci>pw</ci><ci>rel</ci><ci>lim</ci><apply><minus/><ci>t1</ci></apply>
    </apply></math></calculation>
  </variableDef>
  <breakpointDef bpID="BX" units="nd"><bpVals>-2, -1, 0.5, 2</bpVals></breakpointDef>
  <breakpointDef bpID="BY" units="nd"><bpVals>-1, 1, 2.5</bpVals></breakpointDef>
  <breakpointDef bpID="BZ" units="nd"><bpVals>0, 1</bpVals></breakpointDef>
  <function name="f3">
    <independentVarRef varID="x" extrapolate="both"/>
    <independentVarRef varID="y" min="-0.5" max="2" extrapolate="min"/>
    <independentVarRef varID="z" extrapolate="max"/>
    <dependentVarRef varID="t3"/>
    <functionDefn><griddedTableDef>
      <breakpointRefs><bpRef bpID="BX"/><bpRef bpID="BY"/><bpRef bpID="BZ"/></breakpointRefs>
      <dataTable>1 2  3 -4  5 6   7 8  9 10  -11 12   13 14  15 16  17 -18   19 20  21 22  23 24</dataTable>
    </griddedTableDef></functionDefn>
  </function>
  <function name="f1">
    <independentVarPts varID="y" extrapolate="max">-3, 0, 1</independentVarPts>
    <dependentVarPts varID="t1">0.25, -1, 2</dependentVarPts>
  </function>
</DAVEfunc>
"""


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    path = tmp_path_factory.mktemp("tape") / "synth.dml"
    path.write_text(_SYNTH)
    return load_daveml(path)


def test_synthetic_model_covers_the_rest_of_the_semantics(synth):
    m = synth
    tape = compile_tape(TapePart(m, ["x", "y", "z"], ["out", "t3", "t1", "pw", "lim", "rel"]))
    rng = np.random.default_rng(3)
    # include exact breakpoints, relation ties and the piecewise boundaries
    special = [(-1.0, 0.0, 0.5), (1.0, 1.0, 0.5), (0.5, 2.5, 1.0), (-2.0, -1.0, 0.0), (0.0, 0.0, 0.0),
               (2.0, 3.0, 1.0), (-3.0, -3.0, -0.5), (3.0, 4.0, 1.5)]
    pts = np.vstack([rng.uniform(-3.5, 3.5, (2000, 3)), np.array(special)])
    for p in pts:
        ref = m.evaluate({"x": p[0], "y": p[1], "z": p[2]})
        want = np.array([ref[k] for k in ("out", "t3", "t1", "pw", "lim", "rel")])
        got = tape.run(p)
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13, err_msg=str(p))
    # an input left out keeps its initialValue (z = 0.5); y is limited to [-2, 3] first
    t2 = compile_tape(TapePart(m, ["x", "y"], ["out"], scales=[1.0, 10.0]))
    ref = m.evaluate({"x": 0.7, "y": 0.4 * 10.0})["out"]
    assert t2.run([0.7, 0.4])[0] == pytest.approx(ref, rel=1e-14)
    assert required_inputs(m, ["t1"]) == ["y"]
    assert required_inputs(m, ["out"]) == ["x", "y", "z"]


def test_synthetic_model_complex_step(synth):
    tape = compile_tape(TapePart(synth, ["x", "y", "z"], ["out"]))
    for x in ([1.7, 0.3, 0.2], [-0.3, 1.2, 0.7], [-1.6, -0.7, 0.4], [2.4, 1.5, 1.3]):
        x = np.array(x)
        for k in range(3):
            cs = _complex_step(tape, x, k)
            h = 1e-6
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            cd = (tape.run(xp) - tape.run(xm)) / (2 * h)
            np.testing.assert_allclose(cs, cd, rtol=1e-6, atol=1e-8)


def _model_with(tmp_path, body: str, name="bad.dml"):
    path = tmp_path / name
    path.write_text('<?xml version="1.0"?>\n<DAVEfunc xmlns="http://daveml.org/2010/DAVEML">'
                    '<fileHeader name="t"/><variableDef name="x" varID="x" units="nd"><isInput/>'
                    f'</variableDef>{body}</DAVEfunc>')
    return load_daveml(path)


def test_unsupported_elements_are_refused_by_name(tmp_path):
    m = _model_with(tmp_path, '<variableDef name="e" varID="e" units="nd"><calculation><math><apply><exp/>'
                              '<ci>x</ci></apply></math></calculation></variableDef>')
    with pytest.raises(TapeError, match=r"bad\.dml:\d+: <variableDef> 'e': MathML <exp/> is not supported"):
        compile_tape(TapePart(m, ["x"], ["e"]))
    m = _model_with(tmp_path, '<variableDef name="f" varID="f" units="nd"/><function name="ff">'
                              '<independentVarPts varID="x" interpolate="floor">0, 1</independentVarPts>'
                              '<dependentVarPts varID="f">0, 1</dependentVarPts></function>')
    with pytest.raises(TapeError, match=r"'f': function 'ff': interpolate='floor' is not supported"):
        compile_tape(TapePart(m, ["x"], ["f"]))


def test_bad_requests_are_refused(synth):
    with pytest.raises(TapeError, match="'k' is a constant variable, not an input"):
        compile_tape(TapePart(synth, ["x", "k"], ["out"]))
    with pytest.raises(TapeError, match="output 'nope' is not a variable"):
        compile_tape(TapePart(synth, ["x", "y"], ["nope"]))
    with pytest.raises(TapeError, match="neither listed nor has an initialValue"):
        compile_tape(TapePart(synth, ["x"], ["out"]))
    with pytest.raises(TapeError, match="listed twice"):
        compile_tape(TapePart(synth, ["x", "x", "y"], ["out"]))
    tape = compile_tape(TapePart(synth, ["x", "y"], ["out"]))
    with pytest.raises(TapeError, match="expected 2 input values"):
        tape.run([1.0])
    assert isinstance(tape, Tape) and math.isfinite(tape.run([0.1, 0.2])[0])


@pytest.mark.parametrize("law", ["control", "gnc"])
def test_f16_control_law_tapes_equal_the_evaluator(law):
    """The SAS/autopilot law and the circle navigator (piecewise switches, gains, atan2) as tapes:
    the NESC F-16 cases fly them."""
    from flightsim.nesc.f16 import F16Model

    fast, slow = F16Model(law, tapes=True), F16Model(law, tapes=False)
    tape_fn = "Tape.evaluator.<locals>.f"
    assert fast._ctrl.__qualname__ == tape_fn and slow._ctrl.__qualname__ != tape_fn
    rng = np.random.default_rng(7)
    span = {"altitudeMsl": (0, 40000), "equivalentAirspeed": (100, 500), "eulerAngle_Yaw": (-180, 180),
            "eulerAngle_Roll": (-60, 60), "altitudeMslCommand": (5000, 20000),
            "equivalentAirspeedCommand": (200, 400), "trueBaseCourseCommand": (0, 360),
            "geLatitude": (-90, 90), "geLongitude": (-180, 180)}
    worst = 0.0
    for _ in range(2000):
        v = []
        for name in fast._ctrl_inputs:
            if name.endswith("_disc"):
                v.append(float(rng.integers(0, 2)))  # the switches, off and on
            else:
                lo, hi = span.get(name, (-5.0, 5.0))
                v.append(float(rng.uniform(lo, hi)))
        x, y = np.array(fast._ctrl(v)), np.array(slow._ctrl(v))
        worst = max(worst, float(np.max(np.abs(x - y) / (1e-9 + np.abs(y)))))
    assert worst < 1e-12, worst


def test_atan2_quadrants_and_complex_step():
    from flightsim.daveml.complex_math import atan2 as _atan2

    for y, x in [(1.0, 2.0), (1.0, -2.0), (-1.0, -2.0), (-1.0, 2.0), (1.0, 0.0), (-1.0, 0.0), (0.0, -1.0),
                 (0.0, 0.0)]:
        assert _atan2(y, x) == pytest.approx(math.atan2(y, x), abs=1e-15)
    h = 1e-30
    for y, x in [(0.3, -0.7), (-0.2, 0.5)]:  # d atan2 / dy = x / (x^2 + y^2)
        d = _atan2(complex(y, h), complex(x, 0.0)).imag / h
        assert d == pytest.approx(x / (x * x + y * y), rel=1e-12)
