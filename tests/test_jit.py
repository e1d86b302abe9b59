"""The kernel loader: no side effects at ``import flightsim``, one cache keyed on every kernel
source, and a progress line while numba compiles (on a terminal only)."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import flightsim
import pytest


def test_import_flightsim_changes_nothing_in_the_process(tmp_path):
    code = ("import os, sys, json; before = dict(os.environ); import flightsim; "
            "print(json.dumps({'env_same': before == dict(os.environ), "
            "'numba': 'numba' in sys.modules, 'numpy': 'numpy' in sys.modules}))")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "OPENBLAS_NUM_THREADS")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == {"env_same": True, "numba": False, "numpy": False}
    assert not (tmp_path / "cache").exists(), "import flightsim wrote to the user's cache folder"


def test_the_kernel_loader_sets_the_one_cache_folder(tmp_path):
    code = "import os; from flightsim import jit; print(os.environ['NUMBA_CACHE_DIR'])"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    folder = out.stdout.strip()
    assert folder.startswith(str(tmp_path / "cache" / "flightsim" / "numba-"))
    assert os.path.isdir(folder)


def test_the_cache_key_covers_kernels_in_subpackages(tmp_path):
    from flightsim.jit import cache_folder

    pkg = tmp_path / "pkg"
    (pkg / "core").mkdir(parents=True)
    kernel = "from ..jit import numba\n\n@numba.njit\ndef f(x):\n    return {}\n"
    (pkg / "core" / "kernel.py").write_text(kernel.format("x"))
    (pkg / "notes.py").write_text("x = 1\n")
    k1 = cache_folder(pkg)
    (pkg / "notes.py").write_text("x = 2\n")  # no kernel in it: the same key
    assert cache_folder(pkg) == k1
    (pkg / "core" / "kernel.py").write_text(kernel.format("2 * x"))
    assert cache_folder(pkg) != k1
    k2 = cache_folder(pkg)
    (pkg / "core" / "kernel.py").rename(pkg / "core" / "moved.py")  # a move changes it too
    assert cache_folder(pkg) not in (k1, k2)


@pytest.mark.parametrize("ci,tty,wanted", [("true", True, False), ("", False, False), ("", True, True)])
def test_progress_only_on_a_terminal_outside_ci(monkeypatch, ci, tty, wanted):
    from flightsim import jit

    monkeypatch.setenv("CI", ci)
    fake = SimpleNamespace(isatty=lambda: tty)
    monkeypatch.setattr(jit.sys, "stdout", fake)
    monkeypatch.setattr(jit.sys, "stderr", fake)
    assert jit.progress_wanted() is wanted


def test_the_progress_line_names_what_compiles_and_ends_with_the_total():
    from flightsim.jit import CompileProgress

    def ev(name):
        func = SimpleNamespace(__qualname__=name)
        return SimpleNamespace(data={"dispatcher": SimpleNamespace(py_func=func)})

    out = io.StringIO()
    p = CompileProgress(out)
    p.on_start(ev("evaluate"))
    p.on_start(ev("us76"))  # nested: counted under the outermost
    p.on_end(ev("us76"))
    time.sleep(0.7)
    p.on_end(ev("evaluate"))
    p.on_start(ev("_closed_loop"))
    p.on_end(ev("_closed_loop"))
    deadline = time.monotonic() + 5.0
    while "compiled" not in out.getvalue() and time.monotonic() < deadline:
        time.sleep(0.1)
    text = out.getvalue()
    assert "compiling flight kernels" in text and "now evaluate" in text
    assert text.rstrip().endswith("(cached for later runs)\x1b[K")
    assert "compiled 2 flight kernels" in text


def test_a_users_numba_cache_dir_holds_the_keyed_folder(tmp_path):
    code = "import os; from flightsim import jit; print(os.environ['NUMBA_CACHE_DIR'])"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                           check=True).stdout.strip()
    assert first.startswith(str(tmp_path / "mine" / "numba-"))
    # a child process inherits the keyed folder and keeps it (no folder inside the folder)
    again = subprocess.run([sys.executable, "-c", code], env=dict(env, NUMBA_CACHE_DIR=first),
                           capture_output=True, text=True, check=True).stdout.strip()
    assert again == first


def test_a_users_folder_named_like_a_cache_is_still_a_base(tmp_path):
    code = "import os; from flightsim import jit; print(os.environ['NUMBA_CACHE_DIR'])"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-mine"))
    got = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert got.startswith(str(tmp_path / "numba-mine" / "numba-"))


def test_the_cache_key_covers_modules_whose_numbers_the_kernels_compile_in(tmp_path):
    """The kernels freeze module-level ints (flightsim.core.signals' layouts) and inline
    functions of modules without numba (flightsim.core.units.wrap_angle): those modules say so
    on a line of their own, and a change to them changes the key."""
    from flightsim.jit import cache_folder

    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "layout.py").write_text("# compiled into the kernels\nN = 1\n")
    k1 = cache_folder(pkg)
    (pkg / "layout.py").write_text("# compiled into the kernels\nN = 2\n")
    assert cache_folder(pkg) != k1
    for name in ("core/signals.py", "core/units.py"):
        text = (Path(flightsim.__file__).parent / name).read_text(encoding="utf-8")
        assert "\n# compiled into the kernels\n" in text, name


def test_typed_keys_arrays_exactly_as_numba_types_them():
    # the reference is numba.typeof: two arrays share a typed() key only when numba gives them one
    # type (dtype, dimensions, C/F/any layout, read-only); a view shares its owner's key
    import itertools

    import numpy as np
    from flightsim.jit import _type_key, numba

    base = np.zeros((4, 6))
    ro = base.copy()
    ro.flags.writeable = False
    unaligned = np.ndarray((6,), dtype=np.float64, buffer=np.zeros(49, np.uint8).data, offset=1)
    arrays = [base, base[1], base[:, 1:3], base.T, base[:2], base.view(), ro, unaligned,
              np.zeros(6, dtype=np.complex128), np.zeros(6, dtype=np.int64),
              np.zeros((2, 3, 4)), np.asfortranarray(np.zeros((3, 5)))]
    for a, b in itertools.combinations(arrays, 2):
        if _type_key(a) == _type_key(b):
            assert numba.typeof(a) == numba.typeof(b)
        if numba.typeof(a) != numba.typeof(b):
            assert _type_key(a) != _type_key(b)
    assert _type_key(base) == _type_key(base.view()) == _type_key(np.ones((4, 6)))
