"""DAVE-ML importer: NASA's embedded check cases, safe parsing, MathML, tables, clear errors."""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path

import numpy as np
import pytest
from flightsim.daveml.elements import DaveMLCheckError, DaveMLError
from flightsim.daveml.evaluate import DaveMLModel
from flightsim.daveml.parse import load_daveml
from flightsim.daveml.safe_xml import parse_xml_safely
from scipy.interpolate import RegularGridInterpolator

NESC = Path(__file__).resolve().parents[1] / "aircraft" / "nesc"
DML_FILES = sorted(p.name for p in NESC.glob("*.dml"))


@pytest.fixture(scope="module")
def models() -> dict[str, DaveMLModel]:
    return {name: load_daveml(NESC / name) for name in DML_FILES}


# ----------------------------------------------------------------------------- NESC files


def test_the_nesc_models_are_present_and_unmodified():
    # The README lists every model with NASA's bytes' SHA-256: a local edit must be deliberate.
    readme = (NESC / "README.md").read_text()
    listed = dict(re.findall(r"\| `(\S+\.dml)` \|.*\| `([0-9a-f]{64})` \|", readme))
    assert sorted(listed) == DML_FILES
    assert set(DML_FILES) == {
        "F16_aero.dml", "F16_control.dml", "F16_gnc.dml", "F16_inertia.dml", "F16_prop.dml",
        "brick_aero.dml", "brick_inertia.dml", "cannonball_aero.dml", "cannonball_inertia.dml",
    }
    for name, digest in listed.items():
        assert hashlib.sha256((NESC / name).read_bytes()).hexdigest() == digest, name
    assert "NASA/TM-2015-218675" in readme


def _all_shots():
    out = []
    for name in DML_FILES:
        model = load_daveml(NESC / name)
        out += [pytest.param(name, k, id=f"{name}:{s.name}")
                for k, s in enumerate(model.check_cases)]
    return out


ALL_SHOTS = _all_shots()


def test_every_embedded_check_case_is_collected():
    # F16_aero.dml holds 16 static shots and F16_prop.dml 9; the other models hold none.
    assert len(ALL_SHOTS) == 25


@pytest.mark.parametrize(("name", "k"), ALL_SHOTS)
def test_nasa_check_case(models, name, k):
    result = models[name].run_check_cases()[k]
    assert result.passed, [o for o in result.outputs if not o.passed]
    assert result.outputs and result.max_ratio < 1.0
    # NASA's internalValues (every intermediate variable) agree as well.
    assert result.internal_max_error < 1e-9


def test_self_test_on_load_runs_the_checks():
    model = load_daveml(NESC / "F16_prop.dml", self_test=True)
    assert len(model.run_check_cases()) == 9


def test_a_wrong_expected_value_fails_the_self_test(tmp_path):
    text = (NESC / "F16_prop.dml").read_text()
    # the first check output (idle thrust at sea level, Mach 0) is 1060.0 lbf; make it 1061.0
    bad = text.replace("<signalValue>1060.0</signalValue>", "<signalValue>1061.0</signalValue>", 1)
    assert bad != text
    path = tmp_path / "bad_prop.dml"
    path.write_text(bad)
    model = load_daveml(path)
    results = model.run_check_cases()
    assert [r.passed for r in results].count(False) == 1
    assert not results[0].passed and results[0].worst == "FEX"
    assert results[0].max_error == pytest.approx(1.0)
    with pytest.raises(DaveMLCheckError, match="lower left corner of envelope, idle") as exc:
        load_daveml(path, self_test=True)
    assert len(exc.value.results) == 9


def test_model_interface_names_units(models):
    aero = models["F16_aero.dml"]
    assert [(s.name, s.units) for s in aero.inputs] == [
        ("trueAirspeed", "ft_s"), ("angleOfAttack", "deg"), ("angleOfSideslip", "deg"),
        ("bodyAngularRate_Roll", "rad_s"), ("bodyAngularRate_Pitch", "rad_s"),
        ("bodyAngularRate_Yaw", "rad_s"), ("elevatorDeflection", "deg"),
        ("aileronDeflection", "deg"), ("rudderDeflection", "deg")]
    assert {s.name for s in aero.outputs} >= {
        "aeroBodyForceCoefficient_X", "aeroBodyMomentCoefficient_Yaw", "referenceWingArea"}
    assert len(aero.functions) == 18
    # dependency order: every computed variable comes after what it reads
    order = aero.evaluation_order
    assert order.index("cxt") < order.index("cx")


def test_f16_control_law_reproduces_nasa_trim(models):
    # NASA's F-16 package README, trimmed level flight table: horizontal tail -3.2410 deg,
    # throttle 13.9019 % (4 decimals printed). The control law's trim defaults and zero pilot
    # inputs must give them, with the SAS and autopilot off, on, or both (the augmentation
    # acts only on departures from the design trim state).
    for name in ("F16_control.dml", "F16_gnc.dml"):
        law = models[name]
        c = law.constants
        base = {s.name: 0.0 for s in law.inputs if law.variables[s.var_id].initial_value is None}
        base.update(angleOfAttack=c["trimmedAlpha"], eulerAngle_Pitch=c["trimmedTheta"],
                    equivalentAirspeed=c["trimmedKEAS"], altitudeMsl=10013.0)
        for sas in (0.0, 1.0):
            out = law.evaluate({**base, "stabilityAugmentationOn_disc": sas}, keys="name")
            assert out["elevatorDeflection"] == pytest.approx(-3.2410, abs=5e-5)
            assert out["powerLeverAngle"] == pytest.approx(13.9019, abs=5e-5)
            assert out["aileronDeflection"] == 0.0 and out["rudderDeflection"] == 0.0


def test_f16_control_limits_apply(models):
    # autopilotDeltaPitchCmd = -0.05 deg/ft * altitude error, limited to +/-5 deg (maxValue):
    # 1000 ft above the commanded altitude asks -50 deg and must get -5.
    law = models["F16_control.dml"]
    base = {s.name: 0.0 for s in law.inputs if law.variables[s.var_id].initial_value is None}
    out = law.evaluate({**base, "altitudeMsl": 11000.0, "altitudeMslCommand": 10000.0})
    assert out["deltaThetaCmd"] == -5.0
    out = law.evaluate({**base, "altitudeMsl": 10040.0, "altitudeMslCommand": 10000.0})
    assert out["deltaThetaCmd"] == pytest.approx(-2.0)
    # inputs are limited too: the throttle is 0..1
    out = law.evaluate({**base, "pilotControl_throttle": 3.0})
    assert out["throttle"] == 1.0


def test_f16_inertia(models):
    # README: 20,500 lbm (printed to the pound: +/-0.5 lbm = +/-0.016 slug at 32.174 ft/s^2);
    # CG at 25 % MAC is 10 % of the 11.32 ft MAC ahead of the 35 % MAC reference centre.
    out = models["F16_inertia.dml"].evaluate({"vrsPositionOfCM": 25.0}, keys="name")
    assert out["totalMass"] == pytest.approx(20500 / 32.174, abs=0.5 / 32.174)
    assert out["bodyPositionOfCmWrtMrc_X"] == pytest.approx(0.10 * 11.32, abs=1e-12)


def test_gnc_circle_course_uses_atan2_y_first(models):
    # The equator/date-line navigator flies a counter-clockwise circle (NASA's README): south of
    # the centre the base course is east, north of it west, east of it north. This fixes the
    # csymbol atan2 argument order to (y, x) = (north, east), despite the file's comment.
    gnc = models["F16_gnc.dml"]
    base = {s.name: 0.0 for s in gnc.inputs if gnc.variables[s.var_id].initial_value is None}
    def course(lat, lon):
        return gnc.evaluate({**base, "geLatitude": lat, "geLongitude": lon})[
            "baseChiCmdEquatorIDL"]
    # the file writes pi as 3.14159265: 1e-6 deg is that rounding
    assert course(-0.01, 180.0) == pytest.approx(90.0, abs=1e-6)
    assert course(0.01, 180.0) == pytest.approx(-90.0, abs=1e-6)
    assert course(0.0, -179.99) == pytest.approx(0.0, abs=1e-6)


def test_brick_aero_damping_and_constant_override(models):
    brick = models["brick_aero.dml"]
    v, p, q, r = 100.0, 0.3, -0.2, 0.1
    out = brick.evaluate({"trueAirspeed": v, "bodyAngularRate_Roll": p,
                          "bodyAngularRate_Pitch": q, "bodyAngularRate_Yaw": r})
    # Cl = Clp p b / 2V, Cm = Cmq q c / 2V, Cn = Cnr r b / 2V with the file's -1 derivatives
    assert out["Cl"] == pytest.approx(-p * 0.33333 / (2 * v), rel=1e-14)
    assert out["Cm"] == pytest.approx(-q * 0.66667 / (2 * v), rel=1e-14)
    assert out["Cn"] == pytest.approx(-r * 0.33333 / (2 * v), rel=1e-14)
    assert out["CD"] == 0.01
    case2 = brick.with_constants({"CD": 0.0, "CLP_DAMPING": 0.0, "CMQ_DAMPING": 0.0,
                                  "CNR_DAMPING": 0.0})
    out2 = case2.evaluate({"trueAirspeed": v, "bodyAngularRate_Roll": p,
                           "bodyAngularRate_Pitch": q, "bodyAngularRate_Yaw": r})
    assert out2["Cl"] == out2["Cm"] == out2["Cn"] == out2["CD"] == 0.0
    assert brick.evaluate({"trueAirspeed": v, "bodyAngularRate_Roll": p,
                           "bodyAngularRate_Pitch": q, "bodyAngularRate_Yaw": r})["CD"] == 0.01
    # airspeed is limited below at 0.5 ft/s (minValue): no division by zero
    out0 = brick.evaluate({"trueAirspeed": 0.0, "bodyAngularRate_Roll": p,
                           "bodyAngularRate_Pitch": q, "bodyAngularRate_Yaw": r})
    assert out0["VRW"] == 0.5
    with pytest.raises(DaveMLError, match="not a constant"):
        brick.with_constants({"trueAirspeed": 3.0})


def _aero_points(n, seed=1):
    rng = np.random.default_rng(seed)
    # beyond the tables on purpose (alpha -10..45 deg, beta +/-30 deg): the ends are held
    return {"trueAirspeed": rng.uniform(150, 900, n), "angleOfAttack": rng.uniform(-15, 50, n),
            "angleOfSideslip": rng.uniform(-35, 35, n),
            "bodyAngularRate_Roll": rng.uniform(-1, 1, n),
            "bodyAngularRate_Pitch": rng.uniform(-1, 1, n),
            "bodyAngularRate_Yaw": rng.uniform(-1, 1, n),
            "elevatorDeflection": rng.uniform(-25, 25, n),
            "aileronDeflection": rng.uniform(-21.5, 21.5, n),
            "rudderDeflection": rng.uniform(-30, 30, n)}


def test_vectorised_evaluation_matches_scalar(models):
    aero = models["F16_aero.dml"]
    pts = _aero_points(200)
    batch = aero.evaluate(pts)
    f = aero.evaluator(list(pts), [s.var_id for s in aero.outputs])
    for k in range(0, 200, 7):
        one = aero.evaluate({key: float(x[k]) for key, x in pts.items()})
        fast = f([float(x[k]) for x in pts.values()])
        for j, s in enumerate(aero.outputs):
            assert batch[s.var_id][k] == pytest.approx(one[s.var_id], rel=1e-12, abs=1e-15)
            assert fast[j] == one[s.var_id]
    assert batch["cx"].shape == (200,) and batch["sref"].shape == (200,)


# (the evaluation speed is measured by tools/bench_daveml.py: no wall-clock assertion here)


# ----------------------------------------------------------------------------- safe parsing

BOMB = """<?xml version="1.0"?>
<!DOCTYPE DAVEfunc [
  <!ENTITY lol "lol">
  <!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
  <!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
  <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
  <!ENTITY lol9 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
]>
<DAVEfunc><fileHeader name="&lol9;"/></DAVEfunc>
"""

XXE = """<?xml version="1.0"?>
<!DOCTYPE DAVEfunc [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>
<DAVEfunc><fileHeader name="x"><description>&secret;</description></fileHeader></DAVEfunc>
"""


def test_entity_bomb_is_refused(tmp_path):
    path = tmp_path / "bomb.dml"
    path.write_text(BOMB)
    with pytest.raises(DaveMLError, match=r"bomb\.dml:3: internal entity 'lol' declared"):
        load_daveml(path)


def test_external_entity_is_refused(tmp_path):
    path = tmp_path / "xxe.dml"
    path.write_text(XXE)
    with pytest.raises(DaveMLError, match=r"external entity 'secret' \(SYSTEM 'file:///etc/pas"):
        load_daveml(path)


def test_external_dtd_is_never_loaded(tmp_path):
    # An external DTD that would define an entity is not read; the reference is then refused.
    (tmp_path / "evil.dtd").write_text('<!ENTITY x "expanded">')
    doc = ('<?xml version="1.0" standalone="no"?>\n<!DOCTYPE DAVEfunc SYSTEM "evil.dtd">\n'
           "<DAVEfunc><fileHeader name='a'><description>&x;</description></fileHeader>"
           "</DAVEfunc>")
    with pytest.raises(DaveMLError, match="undeclared entity 'x'"):
        parse_xml_safely(doc, str(tmp_path / "doc.dml"))
    # the NESC files' public DOCTYPE is fine (and not fetched)
    root, lines = parse_xml_safely((NESC / "F16_inertia.dml").read_bytes())
    assert root.tag == "DAVEfunc" and lines[root] == 4  # <DAVEfunc> is on line 4


def test_malformed_xml_is_a_daveml_error(tmp_path):
    with pytest.raises(DaveMLError, match="not well-formed"):
        parse_xml_safely("<DAVEfunc><variableDef></DAVEfunc>", "broken.dml")


# ----------------------------------------------------------------------------- small models


def dml(body: str) -> str:
    return ('<?xml version="1.0"?>\n<DAVEfunc xmlns="http://daveml.org/2010/DAVEML">\n'
            '<fileHeader name="test"/>\n' + body + "\n</DAVEfunc>\n")


def var(vid: str, calc: str | None = None, extra: str = "", flags: str = "") -> str:
    inner = flags
    if calc is not None:
        inner += ('<calculation><math xmlns="http://www.w3.org/1998/Math/MathML">'
                  + calc + "</math></calculation>")
    return f'<variableDef name="{vid}" varID="{vid}" units="nd" {extra}>{inner}</variableDef>\n'


def inp(vid: str, extra: str = "") -> str:
    return var(vid, extra=extra, flags="<isInput/>")


def load_text(tmp_path: Path, text: str, name: str = "m.dml") -> DaveMLModel:
    path = tmp_path / name
    path.write_text(text)
    return load_daveml(path)


def ap(op: str, *args: str) -> str:
    return f"<apply><{op}/>{''.join(args)}</apply>"


X, Y, Z = "<ci>x</ci>", "<ci>y</ci>", "<ci>z</ci>"


def cn(v: float) -> str:
    return f"<cn>{v!r}</cn>"


MATH_CASES = {
    "plus": (ap("plus", X, Y, Z), lambda x, y, z: x + y + z),
    "minus": (ap("minus", X, Y), lambda x, y, z: x - y),
    "neg": (ap("minus", X), lambda x, y, z: -x),
    "times": (ap("times", X, Y, cn(2.5)), lambda x, y, z: x * y * 2.5),
    "divide": (ap("divide", X, Y), lambda x, y, z: x / y),
    "power": (ap("power", Z, cn(1.5)), lambda x, y, z: z**1.5),
    "abs": (ap("abs", X), lambda x, y, z: abs(x)),
    "sin": (ap("sin", X), lambda x, y, z: math.sin(x)),
    "cos": (ap("cos", X), lambda x, y, z: math.cos(x)),
    "tan": (ap("tan", X), lambda x, y, z: math.tan(x)),
    "arcsin": (ap("arcsin", ap("divide", X, cn(10.0))), lambda x, y, z: math.asin(x / 10)),
    "arccos": (ap("arccos", ap("divide", X, cn(10.0))), lambda x, y, z: math.acos(x / 10)),
    "arctan": (ap("arctan", X), lambda x, y, z: math.atan(x)),
    "atan2": ('<apply><csymbol definitionURL="http://daveml.org/function_spaces.html#atan2"'
              ' encoding="text">atan2</csymbol>' + Y + X + "</apply>",
              lambda x, y, z: math.atan2(y, x)),
    "exp": (ap("exp", X), lambda x, y, z: math.exp(x)),
    "ln": (ap("ln", Z), lambda x, y, z: math.log(z)),
    "log10": (ap("log", Z), lambda x, y, z: math.log10(z)),
    "log2": ("<apply><log/><logbase><cn>2</cn></logbase>" + Z + "</apply>",
             lambda x, y, z: math.log2(z)),
    "sqrt": ("<apply><root/>" + Z + "</apply>", lambda x, y, z: math.sqrt(z)),
    "cuberoot": ("<apply><root/><degree><cn>3</cn></degree>" + Z + "</apply>",
                 lambda x, y, z: z ** (1 / 3)),
    "floor": (ap("floor", X), lambda x, y, z: math.floor(x)),
    "ceiling": (ap("ceiling", X), lambda x, y, z: math.ceil(x)),
    "min": (ap("min", X, Y, Z), lambda x, y, z: min(x, y, z)),
    "max": (ap("max", X, Y, Z), lambda x, y, z: max(x, y, z)),
    "quotient": (ap("quotient", X, Y), lambda x, y, z: math.trunc(x / y)),
    "rem": (ap("rem", X, Y), lambda x, y, z: math.fmod(x, y)),
    "gt": (ap("gt", X, Y), lambda x, y, z: float(x > y)),
    "lt": (ap("lt", X, Y), lambda x, y, z: float(x < y)),
    "geq": (ap("geq", X, cn(0.0)), lambda x, y, z: float(x >= 0)),
    "leq": (ap("leq", X, Y), lambda x, y, z: float(x <= y)),
    "eq": (ap("eq", X, X), lambda x, y, z: 1.0),
    "neq": (ap("neq", X, Y), lambda x, y, z: float(x != y)),
    "and": (ap("and", ap("gt", X, cn(0.0)), ap("gt", Y, cn(0.0))),
            lambda x, y, z: float(x > 0 and y > 0)),
    "or": (ap("or", ap("gt", X, cn(0.0)), ap("gt", Y, cn(0.0))),
           lambda x, y, z: float(x > 0 or y > 0)),
    "not": (ap("not", ap("gt", X, Y)), lambda x, y, z: float(not x > y)),
    "pi": (ap("times", "<pi/>", X), lambda x, y, z: math.pi * x),
    "e-notation": (ap("times", '<cn type="e-notation">1.5<sep/>-3</cn>', X),
                   lambda x, y, z: 1.5e-3 * x),
    "piecewise": ("<piecewise><piece>" + X + ap("lt", X, cn(-1.0)) + "</piece><piece>" + Y
                  + ap("lt", X, cn(1.0)) + "</piece><otherwise>" + Z
                  + "</otherwise></piecewise>",
                  lambda x, y, z: x if x < -1 else (y if x < 1 else z)),
    "apply-piecewise": ("<apply><piecewise><piece>" + X + ap("gt", X, Y)
                        + "</piece><otherwise>" + Y + "</otherwise></piecewise></apply>",
                        lambda x, y, z: max(x, y)),
}


@pytest.fixture(scope="module")
def math_model(tmp_path_factory) -> DaveMLModel:
    body = inp("x") + inp("y") + inp("z")
    body += "".join(var(k.replace("-", "_"), calc, flags="<isOutput/>")
                    for k, (calc, _) in MATH_CASES.items())
    return load_text(tmp_path_factory.mktemp("math"), dml(body))


POINTS = [(-2.3, 1.7, 0.4), (0.6, -0.25, 3.0), (3.7, 3.7, 1.0), (-0.5, 2.0, 9.5)]


@pytest.mark.parametrize("op", list(MATH_CASES))
def test_mathml_operator_scalar_and_array(math_model, op):
    vid = op.replace("-", "_")
    ref = MATH_CASES[op][1]
    batch = math_model.evaluate({"x": np.array([p[0] for p in POINTS]),
                                 "y": np.array([p[1] for p in POINTS]),
                                 "z": np.array([p[2] for p in POINTS])})[vid]
    for k, (x, y, z) in enumerate(POINTS):
        got = math_model.evaluate({"x": x, "y": y, "z": z})[vid]
        assert got == pytest.approx(ref(x, y, z), rel=1e-14, abs=1e-15)
        assert batch[k] == pytest.approx(ref(x, y, z), rel=1e-14, abs=1e-15)


TABLE = """
<breakpointDef bpID="A"><bpVals>-10, 0, 5, 20</bpVals></breakpointDef>
<breakpointDef bpID="B"><bpVals>1 2 4</bpVals></breakpointDef>
<breakpointDef bpID="C"><bpVals>0, 1</bpVals></breakpointDef>
<griddedTableDef gtID="T3" name="3d">
  <breakpointRefs><bpRef bpID="A"/><bpRef bpID="B"/><bpRef bpID="C"/></breakpointRefs>
  <dataTable>{data}</dataTable>
</griddedTableDef>
<function name="f3">
  <independentVarRef varID="a" {ea}/><independentVarRef varID="b"/>
  <independentVarRef varID="c"/>
  <dependentVarRef varID="out"/>
  <functionDefn><griddedTableRef gtID="T3"/></functionDefn>
</function>
"""

TABLE_DATA = np.arange(24, dtype=float).reshape(4, 3, 2) ** 1.3 - 3.0 * np.arange(24).reshape(
    4, 3, 2) % 5


def table_model(tmp_path: Path, ea: str = "", data: str | None = None) -> DaveMLModel:
    text = ",\n".join(repr(float(x)) for x in TABLE_DATA.ravel()) if data is None else data
    body = inp("a") + inp("b") + inp("c") + var("out", flags="<isOutput/>")
    return load_text(tmp_path, dml(body + TABLE.format(data=text + ",", ea=ea)))


def test_gridded_table_matches_scipy(tmp_path):
    model = table_model(tmp_path)
    grid = ((-10.0, 0.0, 5.0, 20.0), (1.0, 2.0, 4.0), (0.0, 1.0))
    ref = RegularGridInterpolator(grid, TABLE_DATA)
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(-10, 20, 50), rng.uniform(1, 4, 50), rng.uniform(0, 1, 50)])
    pts = np.vstack([pts, [[0.0, 2.0, 1.0], [20.0, 4.0, 0.0], [-10.0, 1.0, 0.0]]])
    batch = model.evaluate({"a": pts[:, 0], "b": pts[:, 1], "c": pts[:, 2]})["out"]
    np.testing.assert_allclose(batch, ref(pts), rtol=1e-13, atol=1e-12)
    for p in pts[::5]:
        one = model.evaluate({"a": p[0], "b": p[1], "c": p[2]})["out"]
        assert one == pytest.approx(float(ref(p)[0]), rel=1e-13, abs=1e-12)


def test_table_holds_ends_unless_extrapolation_declared(tmp_path):
    held = table_model(tmp_path)
    ext = table_model(tmp_path, ea='extrapolate="both"')
    d = TABLE_DATA[:, 0, 0]
    # a = 30: beyond the last breakpoint (20) by 10, the last segment (5..20) has slope
    # (d[3] - d[2]) / 15
    assert held.evaluate({"a": 30.0, "b": 1.0, "c": 0.0})["out"] == pytest.approx(d[3])
    assert ext.evaluate({"a": 30.0, "b": 1.0, "c": 0.0})["out"] == pytest.approx(
        d[3] + 10 * (d[3] - d[2]) / 15)
    assert held.evaluate({"a": -20.0, "b": 1.0, "c": 0.0})["out"] == pytest.approx(d[0])
    assert ext.evaluate({"a": -20.0, "b": 1.0, "c": 0.0})["out"] == pytest.approx(
        d[0] - 10 * (d[1] - d[0]) / 10)
    arr = ext.evaluate({"a": np.array([30.0, -20.0]), "b": 1.0, "c": 0.0})["out"]
    np.testing.assert_allclose(arr, [d[3] + 10 * (d[3] - d[2]) / 15, d[0] - (d[1] - d[0])])


def test_floor_and_limits_on_independent_variable(tmp_path):
    body = inp("a") + var("out", flags="<isOutput/>") + var("lim", flags="<isOutput/>") + """
<breakpointDef bpID="A"><bpVals>0, 10, 20</bpVals></breakpointDef>
<function name="floorfn"><independentVarRef varID="a" interpolate="floor"/>
  <dependentVarRef varID="out"/>
  <functionDefn><griddedTableDef><breakpointRefs><bpRef bpID="A"/></breakpointRefs>
  <dataTable>1, 2, 3</dataTable></griddedTableDef></functionDefn></function>
<function name="limfn"><independentVarRef varID="a" min="5" max="12" extrapolate="both"/>
  <dependentVarRef varID="lim"/>
  <functionDefn><griddedTableDef><breakpointRefs><bpRef bpID="A"/></breakpointRefs>
  <dataTable>0, 10, 40</dataTable></griddedTableDef></functionDefn></function>
"""
    m = load_text(tmp_path, dml(body))
    assert [m.evaluate({"a": a})["out"] for a in (-5, 0, 9.99, 10, 19, 20, 25)] == [
        1, 1, 1, 2, 2, 3, 3]
    assert [m.evaluate({"a": a})["lim"] for a in (0, 8, 11, 50)] == [5, 8, 13, 16]


# ----------------------------------------------------------------------------- clear errors


def error_of(tmp_path: Path, body: str) -> str:
    with pytest.raises(DaveMLError) as exc:
        load_text(tmp_path, dml(body), "bad.dml")
    return str(exc.value)


def test_unknown_varid_reference(tmp_path):
    msg = error_of(tmp_path, inp("x") + var("y", ap("plus", X, "<ci>nosuch</ci>")))
    assert "bad.dml:5: <variableDef> 'y'" in msg and "unknown varID(s) ['nosuch']" in msg


def test_table_size_must_match_breakpoints(tmp_path):
    # table_model appends a trailing comma, as NASA's aero file has: it adds no value
    with pytest.raises(DaveMLError, match=r"<griddedTableDef> 'T3'.*dataTable has 23 values, "
                       r"expected 24 = 4 \(A\) x 3 \(B\) x 2 \(C\)"):
        table_model(tmp_path, data=",".join(["1.0"] * 23))


def test_breakpoints_must_increase(tmp_path):
    msg = error_of(tmp_path, '<breakpointDef bpID="Q"><bpVals>0, 1, 1, 2</bpVals></breakpointDef>')
    assert "<breakpointDef> 'Q'" in msg and "strictly increasing; value 3 (1.0) follows 1.0" in msg


def test_non_numeric_table_entry(tmp_path):
    with pytest.raises(DaveMLError, match=r"<dataTable> 'T3': entry 3 'x1' is not a number"):
        table_model(tmp_path, data="1, 2, x1")


def test_unsupported_mathml_element(tmp_path):
    msg = error_of(tmp_path, inp("x") + var("y", ap("factorial", X)))
    assert "<variableDef> 'y'" in msg and "unsupported MathML operator <factorial/>" in msg
    msg = error_of(tmp_path, inp("x") + var("y", ap("divide", X)))
    assert "<divide/> takes 2 argument(s), found 1" in msg
    msg = error_of(tmp_path, inp("x") + var("y", "<apply><csymbol>sinh</csymbol>" + X
                                             + "</apply>"))
    assert "unsupported <csymbol> 'sinh'" in msg


def test_cycle_and_missing_definition(tmp_path):
    msg = error_of(tmp_path, var("a", ap("plus", "<ci>b</ci>", cn(1.0)))
                   + var("b", ap("times", "<ci>a</ci>", cn(2.0))))
    assert "cycle: ['a', 'b']" in msg
    msg = error_of(tmp_path, var("lonely"))
    assert "'lonely': has no calculation, no function, no initialValue" in msg


def test_unsupported_table_kinds(tmp_path):
    msg = error_of(tmp_path, "<ungriddedTableDef utID='u'/>")
    assert "<ungriddedTableDef>: unsupported element" in msg
    table = ("<griddedTableDef><breakpointRefs><bpRef bpID='A'/></breakpointRefs>"
             "<dataTable>0, 1</dataTable></griddedTableDef>")
    body = inp("a") + var("o") + """
<breakpointDef bpID="A"><bpVals>0, 1</bpVals></breakpointDef>
<function name="fs"><independentVarRef varID="a" interpolate="cubicSpline"/>
<dependentVarRef varID="o"/><functionDefn>TABLE</functionDefn>
</function>"""
    msg = error_of(tmp_path, body.replace("TABLE", table))
    assert "<function> 'fs'" in msg and "interpolate='cubicSpline' is not supported" in msg
    body = body.replace(' interpolate="cubicSpline"', "")
    msg = error_of(tmp_path, body.replace("TABLE", "<griddedTableRef gtID='none'/>"))
    assert "griddedTableRef names unknown gtID 'none'" in msg
    msg = error_of(tmp_path, body.replace("TABLE", "<ungriddedTableRef utID='u'/>"))
    assert "<function> 'fs': <ungriddedTableRef> is not supported" in msg


def test_evaluation_input_errors(tmp_path, models):
    aero = models["F16_aero.dml"]
    with pytest.raises(DaveMLError, match=r"missing input\(s\) \['angleOfAttack'"):
        aero.evaluate({"trueAirspeed": 300.0})
    with pytest.raises(DaveMLError, match="'cx' is not an input"):
        aero.evaluate({"cx": 1.0})
    with pytest.raises(DaveMLError, match="'alfa' is not a variable"):
        aero.evaluate({"alfa": 1.0})
    m = load_text(tmp_path, dml(inp("x") + inp("y") + var("r", ap("divide", X, Y))))
    with pytest.raises(DaveMLError, match=r"<variableDef> 'r': evaluation failed: "
                       r"ZeroDivisionError"):
        m.evaluate({"x": 1.0, "y": 0.0})


def test_check_signal_units_must_match(tmp_path):
    shot = """<checkData><staticShot name="s1"><checkInputs><signal><signalName>x</signalName>
<signalUnits>deg</signalUnits><signalValue>1</signalValue></signal></checkInputs>
</staticShot></checkData>"""
    msg = error_of(tmp_path, inp("x") + shot)
    assert "<staticShot> 's1'" in msg and "in 'deg' but the variable is in 'nd'" in msg
