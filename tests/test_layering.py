"""The house: ``sim/``'s subpackages import only down their floors, and nothing at module level
imports in a circle.

Floors (``sim/`` is the import package ``flightsim``)::

    cli > nesc | jsbsim | scenario | campaign > recording > closedloop > analysis > core > daveml
        > autopilots > base

``base`` is the package's own utilities that know nothing of flight: the kernel loader
(``flightsim.jit``), the input-validation layer (``flightsim.validation``), the output checks
(``flightsim.output_checks``) and the TOML writer (``flightsim.toml_writer``).

A module may import its own subpackage, any lower floor, and a peer on its own floor; the
subpackages together form no cycle. ``autopilots/`` (the ground floor) imports no simulator.
A function-level import of a flightsim module says why it is not at the top, on its line or in
the comment line just above its group of imports (``# lazy: <reason>``).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "sim"

#: modules directly in ``flightsim`` that every floor may use (they import only each other)
BASE = ("jit", "output_checks", "toml_writer", "validation")
FLOORS = {
    "base": -1,
    "autopilots": 0,
    "daveml": 1,
    "core": 2,
    "analysis": 3,
    "closedloop": 4,
    "recording": 5,
    "scenario": 6, "jsbsim": 6, "nesc": 6, "campaign": 6,
    "cli": 7,
    "": 8,  # flightsim itself (its lazy public re-exports) and python -m flightsim
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(SIM).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(("flightsim",) + parts)


def _package(module: str) -> str:
    """The subpackage (floor) of a flightsim module: ``core``, ``cli``, ..., or ``""``."""
    parts = module.split(".")
    if len(parts) == 2 and parts[1] in BASE:
        return "base"
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in FLOORS) else ""


def _imports(path: Path):
    """(imported flightsim module, line, at module level, has a ``# lazy:`` reason) of a file."""
    src = path.read_text()
    lines = src.splitlines()
    tree = ast.parse(src)
    me = _module_name(path)
    pkg = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out = []

    def reason(node) -> bool:
        if "# lazy:" in lines[node.lineno - 1]:
            return True
        k = node.lineno - 2
        while k >= 0 and lines[k].strip().startswith(("from ", "import ")):
            if "# lazy:" in lines[k]:
                return True
            k -= 1
        return k >= 0 and lines[k].strip().startswith("# lazy:")

    def visit(node, in_function: bool, type_only: bool):
        for ch in ast.iter_child_nodes(node):
            f = in_function or isinstance(ch, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            t = type_only or (isinstance(ch, ast.If) and "TYPE_CHECKING" in ast.unparse(ch.test))
            names = []
            if isinstance(ch, ast.ImportFrom):
                base = ch.module or ""
                if ch.level:
                    up = pkg.split(".")
                    base = ".".join(up[: len(up) - ch.level + 1] + ([base] if base else []))
                if base == "flightsim" or base.startswith("flightsim."):
                    for a in ch.names:  # ``from flightsim.x import y``: y may be a module
                        cand = f"{base}.{a.name}"
                        names.append(cand if _is_module(cand) else base)
            elif isinstance(ch, ast.Import):
                names = [a.name for a in ch.names if a.name.startswith("flightsim")]
            for n in names:
                out.append((n, ch.lineno, not f and not t, reason(ch), t))
            visit(ch, f, t)

    visit(tree, False, False)
    return out


def _is_module(name: str) -> bool:
    rel = name.split(".")[1:]
    if rel and rel[0] in ("autopilots", "aircraft", "scenarios"):
        return (ROOT.joinpath(*rel).with_suffix(".py")).is_file()
    return SIM.joinpath(*rel).with_suffix(".py").is_file() or (SIM.joinpath(*rel) / "__init__.py").is_file()


def _all_imports():
    for path in sorted(SIM.rglob("*.py")):
        for target, line, top, lazy, type_only in _imports(path):
            yield path, _module_name(path), target, line, top, lazy, type_only


def test_every_import_points_down_the_floors():
    bad = []
    for path, me, target, line, _top, _lazy, _t in _all_imports():
        if target == "flightsim":
            continue  # __version__
        src, dst = _package(me), _package(target)
        if dst not in FLOORS:
            bad.append(f"{path.relative_to(ROOT)}:{line}: {target} is in no floor")
        elif src != dst and FLOORS[dst] > FLOORS[src]:
            bad.append(f"{path.relative_to(ROOT)}:{line}: {me} (floor {src}) imports {target} (floor {dst})")
    assert not bad, "imports that point up:\n" + "\n".join(bad)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = dfs(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = dfs(n)
            if found:
                return found
    return None


def test_no_cycles_between_subpackages():
    graph: dict[str, set[str]] = {}
    for _path, me, target, _line, _top, _lazy, _t in _all_imports():
        src, dst = _package(me), _package(target)
        if target != "flightsim" and src != dst:
            graph.setdefault(src, set()).add(dst)
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_no_cycles_between_modules_at_module_level():
    graph: dict[str, set[str]] = {}
    for _path, me, target, _line, top, _lazy, _t in _all_imports():
        if top and target != me and target != "flightsim":
            graph.setdefault(me, set()).add(target)
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_function_level_imports_say_why():
    bad = [f"{path.relative_to(ROOT)}:{line}: {target}"
           for path, _me, target, line, top, lazy, type_only in _all_imports()
           if not top and not type_only and not lazy]
    assert not bad, "function-level imports without a '# lazy: <reason>':\n" + "\n".join(bad)


def test_autopilots_import_no_simulator():
    bad = []
    for path in sorted((ROOT / "autopilots").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            mods = []
            if isinstance(node, ast.ImportFrom):
                mods = [node.module or ""] if not node.level else []
            elif isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            for m in mods:
                if m.startswith("flightsim") and not m.startswith("flightsim.autopilots"):
                    bad.append(f"{path.name}:{node.lineno}: {m}")
    assert not bad, bad
