"""Issue 16 item 2: one validation layer; each class of bad input found is a one-line error.

Every case below is a class the issue lists (aircraft TOML, plant TOML/JSON, DAVE-ML). Each
must raise the loader's own error type with one line naming the file, the key (where there
is one), what was expected and what was found; through the command line it exits 2. The
shipped files must still load.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from flightsim.autopilots.plant import PlantFileError, load_plant, plant_from_dict
from flightsim.cli.main import main
from flightsim.core.model import AircraftFileError, aircraft_dir, aircraft_from_dict, load_aircraft
from flightsim.daveml.elements import DaveMLError
from flightsim.daveml.parse import load_daveml

DATA = Path(__file__).parent / "data"
PLANTS_DIR = Path(__file__).parents[1] / "autopilots" / "data" / "plants"
F86 = (aircraft_dir() / "f86.toml").read_text()
PLANTS = tuple(sorted(p.name for p in PLANTS_DIR.glob("*.toml")))


def _edit(text: str, pattern: str, repl: str) -> str:
    out, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert n == 1, pattern
    return out


def _f86(tmp_path, pattern=None, repl=None, *, text=None, raw=None) -> Path:
    p = tmp_path / "bad.toml"
    if raw is not None:
        p.write_bytes(raw)
    else:
        p.write_text(text if text is not None else _edit(F86, pattern, repl))
    return p


def _refused(path, key=None, *words, loader=load_aircraft, error=AircraftFileError) -> str:
    with pytest.raises(error) as ei:
        loader(path)
    msg = str(ei.value)
    assert "\n" not in msg, msg
    assert str(path) in msg, msg
    if key is not None:
        assert f"key '{key}'" in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


# ------------------------------------------------------------------------------ valid files
@pytest.mark.parametrize("name", sorted(p.stem for p in aircraft_dir().glob("*.toml")))
def test_every_shipped_aircraft_loads(name):
    ac = load_aircraft(name)
    assert ac.quantities and all(q.source.strip() for q in ac.quantities.values())


@pytest.mark.parametrize("name", PLANTS)
def test_every_plant_file_loads_as_toml_and_as_json(name, tmp_path):
    p = load_plant(PLANTS_DIR / name)
    j = tmp_path / f"{Path(name).stem}.json"
    j.write_text(json.dumps(tomllib.loads((PLANTS_DIR / name).read_text())))
    assert load_plant(j).inputs == p.inputs and p.outputs


# ------------------------------------------------------------------------------ aircraft: types
def test_a_list_where_a_name_belongs(tmp_path):
    p = _f86(tmp_path, r'^throttle = "throttle"', 'throttle = ["throttle"]')
    _refused(p, "engines[0].throttle", "expected the name of a throttle control", "found a list")


def test_a_list_where_the_axes_belong(tmp_path):
    p = _f86(tmp_path, r'^axes = "stability"', 'axes = ["stability"]')
    _refused(p, "aero.axes", "expected one of stability, wind, body", "found a list")


def test_a_list_unit_in_reference(tmp_path):
    p = _f86(tmp_path, r'(^speed = \{ value = 275.0, unit = )"ft/s"', r'\1["ft/s"]')
    _refused(p, "reference.speed.unit", "unknown unit a list", "expected a speed unit")


def test_true_is_not_a_number(tmp_path):
    p = _f86(tmp_path, r'order = 1', 'order = true')
    _refused(p, "controls.elevator.actuator.order", "expected 1 or 2, found true")
    p = _f86(tmp_path, r'(^S = \{ value = )288.0', r'\1true')
    _refused(p, "geometry.S.value", "expected a number, found true")


def test_a_huge_integer(tmp_path):
    p = _f86(tmp_path, r'(^mass = \{ value = )15500.0', r'\g<1>' + "1" + "0" * 400)
    _refused(p, "mass.mass.value", "an integer of 401 digits")


def test_deep_nesting_is_bounded(tmp_path):
    p = _f86(tmp_path, text=F86 + "\ndeep = " + "[" * 100_000 + "]" * 100_000 + "\n")
    _refused(p, None, "nested deeper than")
    d = tomllib.loads(F86)
    x: list = []
    for _ in range(100_000):
        x = [x]
    d["mass"]["cg"]["value"] = x
    with pytest.raises(AircraftFileError, match="nested deeper than 32"):
        aircraft_from_dict(d, path="deep.toml")


def test_binary_and_non_utf8_input(tmp_path):
    _refused(_f86(tmp_path, raw=b"\x89PNG\r\n\x1a\n\x00\x00"), None, "not a text TOML file")
    _refused(_f86(tmp_path, raw=F86.encode("latin-1", "replace") + b"\xe9\xff"), None,
             "not a text TOML file", "is not UTF-8")


# ------------------------------------------------------------------------------ aircraft: values
@pytest.mark.parametrize("pattern,repl,key,words", [
    (r'(^mass = \{ value = )15500.0', r'\g<1>1e-300', "mass.mass", ("a positive mass in", "slug")),
    (r'(^mass = \{ value = )15500.0', r'\g<1>1e30', "mass.mass", ("a positive mass in",)),
    (r'(^mass = \{ value = )15500.0', r'\g<1>1e300', "mass.mass.value", ("magnitude at most 1e+100",)),
    (r'(^S = \{ value = )288.0', r'\g<1>1e-300', "geometry.S", ("a positive area in", "ft^2")),
    (r'(^max = \{ value = )1.0(, unit = "1")', r'\g<1>1e9\2', "controls.throttle.max",
     ("a throttle in [-1, 2]",)),
    (r'(^thrust_per_throttle = \{ value = )4997.538', r'\g<1>-4997.538',
     "engines[0].thrust_per_throttle", ("a thrust in [0, 1e+07] lbf",)),
    (r'(^alpha_max = \{ value = )18.0', r'\g<1>-90.0', "envelope.alpha_max",
     ("a positive angle of attack",)),
    (r'(^alpha_min = \{ value = )-8.0', r'\g<1>20.0', "envelope.alpha_min",
     ("alpha_min below alpha_max (18 deg)",)),
], ids=["mass tiny", "mass huge", "mass beyond any float use", "S tiny", "throttle max 1e9",
        "negative thrust", "alpha_max -90", "alpha_max below alpha_min"])
def test_numbers_outside_their_physical_range(tmp_path, pattern, repl, key, words):
    _refused(_f86(tmp_path, pattern, repl), key, *words)


def test_lags_and_envelope_limits_that_cannot_be_flown(tmp_path):
    p = _f86(tmp_path, r'(order = 1, time_constant = \{ value = )0.04', r'\g<1>1e-300')
    _refused(p, "controls.elevator.actuator.time_constant", "a positive actuator time constant")
    d = tomllib.loads(F86)
    d["engines"][0]["time_constant"]["value"] = 1e-9
    with pytest.raises(AircraftFileError, match=r"key 'engines\[0\].time_constant': expected 0 s "
                                                r"\(no lag\) or a lag of at least 0.0001 s"):
        aircraft_from_dict(d, path="lag.toml")
    p = _f86(tmp_path, r'(^beta_max = \{ value = )15.0', r'\g<1>0.0')
    _refused(p, "envelope.beta_max", "a positive sideslip")


def test_nan_in_a_vector(tmp_path):
    d = tomllib.loads(F86)
    d["mass"]["cg"]["value"] = [float("nan"), 0.0, 0.0]
    with pytest.raises(AircraftFileError, match=r"key 'mass.cg.value\[0\]': expected a finite number"):
        aircraft_from_dict(d, path="nan.toml")


# ------------------------------------------------------------------------------ aircraft: kinds
def test_a_speed_in_deg(tmp_path):
    p = _f86(tmp_path, r'(^speed = \{ value = 275.0, unit = )"ft/s"', r'\1"deg"')
    _refused(p, "reference.speed.unit", "unit 'deg' is an angle", "expected a speed unit (ft/s")


# ------------------------------------------------------------------------------ aircraft: agreement
def test_envelope_minimum_above_maximum(tmp_path):
    p = _f86(tmp_path, r'(^V_min = \{ value = )170.0', r'\g<1>9000.0')
    _refused(p, "envelope.V_min", "V_min below V_max (560 ft/s)", "found 9000 ft/s")


def test_reference_condition_outside_the_envelope(tmp_path):
    p = _f86(tmp_path, r'(^speed = \{ value = )275.0', r'\g<1>700.0')
    _refused(p, "reference.speed", "inside the envelope [170, 560] ft/s", "found 700 ft/s")


def test_reference_deflection_outside_the_control_limits(tmp_path):
    p = _f86(tmp_path, r'(^elevator = \{ value = )0.0(, unit = )"rad"', r'\g<1>30.0\2"deg"')
    _refused(p, "reference.elevator", "within the control's limits [-25, 15] deg", "found 30 deg")


def test_surface_limits_must_contain_zero(tmp_path):
    p = _f86(tmp_path, r'(\[controls.elevator\]\nkind = "surface"\nmin = \{ value = )-25.0',
             r'\g<1>5.0')
    _refused(p, "controls.elevator", "containing the neutral deflection")


def test_reference_mach_must_agree_with_speed_and_altitude(tmp_path):
    p = _f86(tmp_path, r'(^mach = \{ value = )0.246', r'\g<1>0.5')
    _refused(p, "reference.mach", "0.246", "as US76 gives at the reference speed 275 ft/s",
             "found 0.5")


def test_reference_speed_must_be_positive(tmp_path):
    p = _f86(tmp_path, r'(^speed = \{ value = )275.0', r'\g<1>0.0')
    _refused(p, "reference.speed", "a positive airspeed")


# ------------------------------------------------------------------------------ aircraft: keys
def test_a_typo_in_reference_suggests_the_key(tmp_path):
    p = _f86(tmp_path, r'^speed = \{', 'spead = {')
    _refused(p, "reference.spead", "unknown key (did you mean 'speed'?)")


def test_an_empty_file_names_the_same_key_in_every_run(tmp_path):
    p = _f86(tmp_path, text="")
    code = ("import sys\nfrom flightsim.core.model import load_aircraft, AircraftFileError\n"
            f"try: load_aircraft({str(p)!r})\nexcept AircraftFileError as e: print(e)\n")
    seen = set()
    for seed in ("1", "2", "3", "4"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                           timeout=120)
        seen.add(r.stdout.strip())
    assert seen == {f"{p}: key 'format': missing"}, seen


# ------------------------------------------------------------------------------ the command line
def test_the_command_line_prints_one_line_and_exits_2(tmp_path, capsys):
    bad = _f86(tmp_path, r'(^speed = \{ value = 275.0, unit = )"ft/s"', r'\1"deg"')
    for argv in (["aircraft", "show", str(bad)], ["trim", str(bad)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "key 'reference.speed.unit'" in err, err
    binary = _f86(tmp_path, raw=b"\xff\xfe\x00binary")
    assert main(["aircraft", "show", str(binary)]) == 2
    assert "not a text TOML file" in capsys.readouterr().err


# ------------------------------------------------------------------------------ plant files
def _plant(tmp_path, edit, suffix=".toml", raw=None) -> Path:
    p = tmp_path / f"plant{suffix}"
    if raw is not None:
        p.write_bytes(raw)
        return p
    d = tomllib.loads((PLANTS_DIR / "x15_parashar.toml").read_text())
    edit(d)
    p.write_text(json.dumps(d))
    if suffix == ".toml":
        from flightsim.analysis.aircraft_writer import dumps_aircraft  # a TOML writer for plain data

        p.write_text(dumps_aircraft(d, header="mutated plant"))
    return p


def test_plant_values_are_typed_and_bounded(tmp_path):
    def set_a00(x):
        return lambda d: d["A"][0].__setitem__(0, x)

    _refused(_plant(tmp_path, set_a00(True), ".json"), "A[0][0]", "expected a number, found true",
             loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, set_a00(1e50), ".json"), "A[0][0]", "magnitude at most 1e+12",
             loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, set_a00(1e308), ".json"), "A[0][0]", "magnitude at most",
             loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, set_a00("1"), ".json"), "A[0][0]", "found the string '1'",
             loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, None, raw=b'{"A": [[' + b"1" * 5000 + b']]}', suffix=".json"),
             None, "not valid JSON", loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, None, raw=b"A = [[" + b"1" * 400 + b"]]\n"), "A[0][0]",
             "an integer of 400 digits", loader=load_plant, error=PlantFileError)


def test_plant_matrices_must_not_be_empty():
    for d, key in ((dict(A=[], B=[], C=[]), "A"), (dict(A=[[1.0]], B=[[]], C=[[1.0]]), "B")):
        with pytest.raises(PlantFileError, match=f"key '{key}': expected at least one row and one "
                                                 "column"):
            plant_from_dict(d, source="empty.toml")


def test_plant_files_deep_or_binary(tmp_path):
    deep = b"A = " + b"[" * 100_000 + b"]" * 100_000 + b"\n"
    _refused(_plant(tmp_path, None, raw=deep), None, "nested deeper than", loader=load_plant,
             error=PlantFileError)
    deep_json = b'{"A": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    _refused(_plant(tmp_path, None, raw=deep_json, suffix=".json"), None, "nested deeper than",
             loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, None, raw=b"\x00\x01\x02"), None, "not a text TOML file",
             loader=load_plant, error=PlantFileError)
    _refused(_plant(tmp_path, None, raw=b'{"A": "\xff"}', suffix=".json"), None,
             "not a text JSON file", loader=load_plant, error=PlantFileError)
    with pytest.raises(PlantFileError, match="key 'tf\\[0\\]\\[0\\].num'"):
        plant_from_dict({"tf": [[{"num": "12", "den": [1.0, 1.0]}]]}, source="tf.toml")


def test_design_errors_name_the_plant_file(tmp_path, capsys):
    p = tmp_path / "unobservable.toml"
    p.write_text('A = [[0.0]]\nB = [[0.0]]\nC = [[0.0]]\nstates = ["x"]\ninputs = ["u"]\n'
                 'outputs = ["y"]\n')
    assert main(["design", "falb-wolovich", "--plant", str(p), "--poles", "y=-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(p) in err, err


# ------------------------------------------------------------------------------ DAVE-ML
_HEAD = ('<?xml version="1.0"?>\n<DAVEfunc xmlns="http://daveml.org/2010/DAVEML">'
         '<fileHeader name="t"/><variableDef name="angleOfAttack" varID="a" units="deg">'
         '<isInput/></variableDef>')


def _dml(tmp_path, body: str, head: str = _HEAD, name="m.dml") -> Path:
    p = tmp_path / name
    p.write_text(head + body + "</DAVEfunc>")
    return p


def _calc(math: str, var="cx") -> str:
    return (f'<variableDef name="{var}" varID="{var}" units="nd"><isOutput/><calculation>'
            f'<math xmlns="http://www.w3.org/1998/Math/MathML">{math}</math></calculation>'
            '</variableDef>')


def test_daveml_deep_mathml_is_an_error_not_a_recursion(tmp_path):
    n = 5000
    deep = "<apply><plus/>" * n + "<ci>a</ci>" + "<cn>1</cn></apply>" * n
    p = _dml(tmp_path, _calc(deep))
    _refused(p, None, "nested deeper than 100", loader=load_daveml, error=DaveMLError)


def test_daveml_through_the_aircraft_loader(tmp_path, capsys):
    _dml(tmp_path, _calc("<apply><plus/>" * 3000 + "<ci>a</ci>" + "<cn>1</cn></apply>" * 3000))
    d = tomllib.loads((aircraft_dir() / "f16.toml").read_text())
    d["daveml"]["aero"] = {"file": "m.dml", "source": "test", "outputs": {"CX": "cx"},
                           "inputs": {"angleOfAttack": {"signal": "alpha", "unit": "deg"}}}
    (tmp_path / "nesc").mkdir()
    for f in ("F16_prop.dml",):
        (tmp_path / "nesc" / f).write_bytes((aircraft_dir() / "nesc" / f).read_bytes())
    from flightsim.analysis.aircraft_writer import dumps_aircraft

    ac = tmp_path / "deep.toml"
    ac.write_text(dumps_aircraft(d, header="deep MathML"))
    assert main(["aircraft", "show", str(ac)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "key 'daveml.aero.file'" in err and "nested deeper" in err


def test_daveml_unknown_encoding(tmp_path):
    p = _dml(tmp_path, _calc("<ci>a</ci>"), head=_HEAD.replace('version="1.0"',
                                                               'version="1.0" encoding="klingon"'))
    _refused(p, None, "not a readable XML file", loader=load_daveml, error=DaveMLError)


@pytest.mark.parametrize("bad", ["NaN", "inf", "-Infinity"])
def test_daveml_nan_and_inf_in_tables(tmp_path, bad):
    table = ('<breakpointDef bpID="bp"><bpVals>0 1</bpVals></breakpointDef>'
             '<variableDef name="cx" varID="cx" units="nd"><isOutput/></variableDef>'
             '<function name="f"><independentVarRef varID="a"/><dependentVarRef varID="cx"/>'
             f'<functionDefn><griddedTableDef><breakpointRefs><bpRef bpID="bp"/></breakpointRefs>'
             f'<dataTable>0.0, {bad}</dataTable></griddedTableDef></functionDefn></function>')
    _refused(_dml(tmp_path, table), None, "expected a finite number", loader=load_daveml,
             error=DaveMLError)
    _refused(_dml(tmp_path, _calc(f"<apply><plus/><ci>a</ci><cn>{bad}</cn></apply>")), None,
             "expected a finite number", loader=load_daveml, error=DaveMLError)


@pytest.mark.parametrize("math", [
    "<apply><divide/><ci>a</ci><cn>0</cn></apply>",
    "<apply><divide/><ci>a</ci><apply><minus/><cn>2</cn><cn>2</cn></apply></apply>",
    "<apply><divide/><ci>a</ci><ci>zero</ci></apply>",
    "<apply><power/><cn>0</cn><cn>-1</cn></apply>",
])
def test_daveml_divide_by_zero_is_refused_at_load(tmp_path, math):
    zero = '<variableDef name="zero" varID="zero" units="nd" initialValue="0"/>'
    _refused(_dml(tmp_path, zero + _calc(math)), None, "'cx'", "zero", loader=load_daveml,
             error=DaveMLError)


def test_daveml_runtime_division_by_zero_is_no_zerodivisionerror(tmp_path, capsys):
    # a divisor that is an input (sideslip, 0 in a symmetric trim): the compiled tape's complex
    # division raised ZeroDivisionError during trim; it now gives inf/nan as the float path does
    shutil.copytree(aircraft_dir() / "nesc", tmp_path / "nesc")
    (tmp_path / "f16.toml").write_bytes((aircraft_dir() / "f16.toml").read_bytes())
    aero = tmp_path / "nesc" / "F16_aero.dml"
    aero.write_text(_edit(aero.read_text(), r"<ci>el</ci>\n(\s*)<cn>25.0</cn>",
                          r"<ci>el</ci>\n\1<ci>beta</ci>"))
    code = main(["trim", str(tmp_path / "f16.toml")])
    assert code == 2, capsys.readouterr()


def _chain(tmp_path, n: int) -> Path:
    body = "".join(_calc(f"<apply><plus/><ci>{'a' if i == 0 else f'v{i - 1}'}</ci><cn>1</cn></apply>",
                         var=f"v{i}") for i in range(n))
    return _dml(tmp_path, body, name=f"chain{n}.dml")


def test_daveml_long_chains_load_and_evaluate(tmp_path):
    # a chain of 20,000 calculations (the loader's quadratic step once made this 25 s; its time is
    # measured by tools/bench_daveml.py, not asserted here)
    model = load_daveml(_chain(tmp_path, 20_000))
    assert model.evaluate({"a": 2.5})["v19999"] == 2.5 + 20_000


def test_daveml_files_stay_in_the_aircraft_folder(tmp_path):
    d = tomllib.loads((aircraft_dir() / "f16.toml").read_text())
    path = str(aircraft_dir() / "f16.toml")
    for f, words in (("/etc/passwd", "found the absolute path"),
                     ("../../../../../../etc/passwd", "expected a file inside the aircraft file's folder"),
                     ("nesc/../../aircraft/../../x.dml", "expected a file inside")):
        d["daveml"]["aero"]["file"] = f
        with pytest.raises(AircraftFileError) as ei:
            aircraft_from_dict(d, path=path)
        msg = str(ei.value)
        assert "key 'daveml.aero.file'" in msg and words in msg, msg
    (tmp_path / "link.dml").symlink_to(aircraft_dir() / "nesc" / "F16_aero.dml")
    (tmp_path / "x.toml").write_text("")
    d["daveml"]["aero"]["file"] = "link.dml"
    with pytest.raises(AircraftFileError, match="expected a file inside"):
        aircraft_from_dict(d, path=str(tmp_path / "x.toml"))
