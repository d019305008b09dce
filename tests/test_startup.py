"""What each command imports, and the cache that lets a run skip deriving: the fixed costs of a
command cannot silently come back.

The command-line checks run the installed ``tflsim`` console script itself under ``python -X
importtime``, which lists every module the process imported."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from controllers.numeric_law import numeric_law
from controllers.synthesis import abstract_law
from models import VEHICLES
from models.linear import linear_form
from paths.fitting import spline_through
from tflsim.cache import kept_function

HEAVY = ("sympy", "scipy", "numba", "gymnasium")


def imported_by(*argv: str, cache: Path | None = None, cwd: Path | None = None) -> set[str]:
    """The top-level packages the ``tflsim`` console script imports for ``argv`` (it must succeed)."""
    return {name.split(".")[0] for name in modules_imported_by(*argv, cache=cache, cwd=cwd)}


def _without_mujoco_gl() -> dict[str, str]:
    """This process's environment without MUJOCO_GL and PYOPENGL_PLATFORM: as a user's shell."""
    return {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}


def modules_imported_by(*argv: str, cache: Path | None = None, cwd: Path | None = None) -> set[str]:
    """Every module the ``tflsim`` console script imports for ``argv`` (it must succeed)."""
    script = Path(sysconfig.get_path("scripts")) / "tflsim"
    if not script.exists():
        message = f"the tflsim console script is not installed beside this Python ({script})"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    env = _without_mujoco_gl()  # the tests' own choice (conftest) would hide the console script's
    if cache is not None:
        env["TFLSIM_CACHE_DIR"] = str(cache)
    done = subprocess.run(
        [sys.executable, "-X", "importtime", str(script), *argv],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        cwd=cwd,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    names = [line.rsplit("|", 1)[1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")]
    return set(names[1:])  # the first line is the header


@pytest.mark.parametrize("argv", [["--help"], ["list"], ["list", "--json"], ["--version"]])
def test_help_and_list_import_no_heavy_library(argv):
    assert sorted(imported_by(*argv) & {*HEAVY, "mujoco", "rerun", "numpy"}) == []


_IMPORT_ORDERS = {
    "tflsim first": """
import importlib.util, sys
import tflsim
assert not {"gymnasium", "numpy"} & set(sys.modules), "import tflsim imported gymnasium or numpy"
assert importlib.util.find_spec("gymnasium") is not None  # a check for gymnasium: not its import
import gymnasium
""",
    "gymnasium first": "import gymnasium, tflsim",
    "a gymnasium submodule first": "import tflsim, gymnasium.spaces, gymnasium",
}


@pytest.mark.parametrize("order", list(_IMPORT_ORDERS))
def test_import_tflsim_imports_no_gymnasium_yet_the_ids_are_registered_in_any_order(order):
    check = "\nassert gymnasium.spec('tflsim/Car-v0').max_episode_steps == 3000, 'not registered'\n"
    done = subprocess.run([sys.executable, "-c", _IMPORT_ORDERS[order] + check], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


_TWO_HOOKS = """
import importlib.util, sys
from tflsim.imports import around_import
calls = []
around_import("wave", lambda load: (calls.append("a"), load()))
around_import("wave", lambda load: (calls.append("b"), load()))
assert importlib.util.find_spec("wave") is not None and calls == []  # a search is not an import
import wave
import wave
assert calls == ["b", "a"], calls
"""


def test_two_hooks_around_one_import_both_run_once():
    done = subprocess.run([sys.executable, "-c", _TWO_HOOKS], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_vehicle_model_command_imports_no_heavy_library(tmp_path):
    assert sorted(imported_by("model", "car", "--out", str(tmp_path / "car.xml")) & {*HEAVY, "rerun"}) == []


def test_a_summary_of_a_recording_imports_only_rerun_of_the_heavy_libraries(tmp_path):
    out = tmp_path / "car.rrd"
    imported_by("run", "car", "circle:radius=20", "--duration", "0.2", "--loop", "python", "--out", str(out))
    assert sorted(imported_by("play", str(out), "--summary") & {*HEAVY, "mujoco"}) == []


def test_a_second_run_derives_nothing_and_a_run_without_recording_imports_no_rerun(tmp_path):
    """The first run on a new cache fits the path (scipy) and derives the law and the twin's
    functions (sympy); the second reads them all from the cache."""
    argv = ("run", "car", "indy", "--duration", "0.05", "--loop", "python", "--out", "")
    first = imported_by(*argv, cache=tmp_path)
    assert {"sympy", "scipy"} <= first
    second = imported_by(*argv, cache=tmp_path)
    assert sorted(second & {*HEAVY, "rerun"}) == []


def test_the_console_script_ends_with_the_objects_frozen_and_a_program_calling_main_keeps_its_collector():
    """The collector's passes at the console script's exit skip what the command made; a program
    that calls tflsim.cli.main itself keeps its own."""
    at_exit = "import atexit, gc, sys\natexit.register(lambda: print('frozen', gc.get_freeze_count() > 0))\n"
    said = {}
    for entry in ("tflsim.cli.console", "tflsim.cli"):
        code = at_exit + f"from {entry} import main\nsys.exit(main(['list']))\n"
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        said[entry] = done.stdout.strip().splitlines()[-1]
    assert said == {"tflsim.cli.console": "frozen True", "tflsim.cli": "frozen False"}


def test_a_compiled_run_loads_neither_an_opengl_backend_nor_scipy_linalg():
    """The console script disables MuJoCo's OpenGL backend for its own process, and numba's BLAS
    probe (scipy.linalg) waits for a compile that reads it; the numbers are those of the same run
    in a process with an OpenGL backend."""
    argv = ("run", "car", "indy", "--duration", "5", "--out", "")  # long enough for the compiled loop
    modules_imported_by(*argv)  # compiles the loop, or loads it from the cache
    modules = modules_imported_by(*argv)
    assert "numba" in modules and "mujoco" in modules  # the compiled loop on MuJoCo ran
    assert sorted(m for m in modules if m.split(".")[0] in ("OpenGL", "sympy") or m == "scipy.linalg") == []
    script = Path(sysconfig.get_path("scripts")) / "tflsim"
    console = subprocess.run([script, *argv], capture_output=True, text=True, timeout=600, env=_without_mujoco_gl())
    plain = subprocess.run(
        [sys.executable, "-c", f"import sys; from tflsim.cli import main; sys.exit(main({list(argv)!r}))"],
        capture_output=True, text=True, timeout=600, env={**os.environ, "MUJOCO_GL": "osmesa"},
    )  # fmt: skip
    assert console.returncode == plain.returncode == 0, console.stderr + plain.stderr
    drop = ("steps_per_s",)  # wall clock
    assert [ln for ln in console.stdout.splitlines() if not ln.strip().startswith(drop)] == [
        ln for ln in plain.stdout.splitlines() if not ln.strip().startswith(drop)
    ]


def test_a_recorded_run_leaves_rerun_to_the_process_writing_the_recording(tmp_path):
    """The console script's process never imports rerun: its recording's own process does, beside the run."""
    out = tmp_path / "run.rrd"
    argv = ("run", "car", "circle:radius=20", "--duration", "0.2", "--loop", "python", "--out", str(out))
    assert sorted(imported_by(*argv) & {"rerun", "pyarrow"}) == [] and out.is_file()


@pytest.mark.parametrize("name", list(VEHICLES))
def test_a_kept_law_computes_the_derived_numbers_bit_for_bit(name, tmp_path, monkeypatch):
    monkeypatch.setenv("TFLSIM_CACHE_DIR", str(tmp_path))
    spec = VEHICLES[name]
    r = spec.approximate_relative_degree
    numeric_law.cache_clear()
    derived = numeric_law(spec, r)  # derived and kept
    numeric_law.cache_clear()
    kept = numeric_law(spec, r)  # read back
    numeric_law.cache_clear()
    assert list(tmp_path.joinpath("laws").glob(f"{name}_*.json"))
    assert kept.evaluate is not derived.evaluate
    law, _ = abstract_law(spec, r)
    assert (kept.relative_degree, kept.approximate, kept.jet_length) == (
        law.relative_degree,
        law.approximate,
        len(law.args[2]),
    )
    rng = np.random.default_rng(7)
    params = [p.default for p in spec.parameters]
    for _ in range(20):
        x = rng.normal(size=len(spec.states)).tolist()
        jet = rng.normal(size=kept.jet_length).tolist()
        assert repr(kept.evaluate(x, params, jet)) == repr(derived.evaluate(x, params, jet))


def test_a_kept_function_that_cannot_be_read_is_derived_again(tmp_path, monkeypatch):
    monkeypatch.setenv("TFLSIM_CACHE_DIR", str(tmp_path))
    x = sp.Symbol("x", real=True)
    calls = []

    def derive():
        calls.append(1)
        return sp.lambdify([x], sp.cos(x) + x**2, modules="math"), {"kind": "test"}

    function, facts = kept_function("test", "entry", derive, modules="math")
    again, facts_again = kept_function("test", "entry", derive, modules="math")
    assert len(calls) == 1 and facts_again == facts == {"kind": "test"}
    assert again(0.3) == function(0.3) == math.cos(0.3) + 0.09
    (tmp_path / "test" / "entry.json").write_text('{"function": "f", "source": "def f(:')
    rebuilt, _ = kept_function("test", "entry", derive, modules="math")
    assert len(calls) == 2 and rebuilt(0.3) == function(0.3)


def test_a_function_reading_more_than_its_arguments_and_math_is_not_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("TFLSIM_CACHE_DIR", str(tmp_path))
    offset = [1.0]

    def closure(value):
        return value + offset[0]

    def default(value, offset=2.0):
        return value + offset

    def inner(value):
        return (lambda v: v * 2.0)(value)

    for name, function in [("closure", closure), ("default", default), ("inner", inner), ("global", np.cos)]:
        if name == "global":
            function = eval("lambda value: np.cos(value)", {"np": np})  # reads a global that is not math's
        kept, _ = kept_function("test", name, lambda f=function: (f, {}), modules="math")
        assert kept is function
        assert not (tmp_path / "test" / f"{name}.json").exists()


def test_a_kept_fit_is_the_fitted_path(tmp_path, monkeypatch):
    monkeypatch.setenv("TFLSIM_CACHE_DIR", str(tmp_path))
    angle = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    points = np.stack([30.0 * np.cos(angle) + 3.0 * np.sin(3 * angle), 20.0 * np.sin(angle)], axis=1)
    fitted = spline_through(points, closed=True, degree=4, knots=12, name="fitted")
    (entry,) = (tmp_path / "fits").glob("*.npz")
    kept = spline_through(points, closed=True, degree=4, knots=12, name="kept")
    assert np.array_equal(kept.breaks, fitted.breaks) and np.array_equal(kept.coefficients, fitted.coefficients)
    assert kept.tube_radius == fitted.tube_radius
    assert kept.name == "kept"
    entry.write_bytes(b"not a numpy file")
    again = spline_through(points, closed=True, degree=4, knots=12, name="again")
    assert np.array_equal(again.coefficients, fitted.coefficients)
    other = spline_through(points * 1.5, closed=True, degree=4, knots=12)
    assert not np.array_equal(other.coefficients, fitted.coefficients)


def _sympy_form(expr: str, names: tuple[str, ...]) -> tuple[dict[str, float], float]:
    symbols = [sp.Symbol(n) for n in names]
    matrix, offset = sp.linear_eq_to_matrix([sp.sympify(expr)], symbols)
    return {n: float(c) for n, c in zip(names, matrix)}, -float(offset[0])


NAMES = ("x1", "x2", "x3", "x4")


@st.composite
def linear_expressions(draw, depth: int = 3) -> str:
    if depth == 0 or draw(st.booleans()):
        return draw(st.sampled_from([*NAMES, "2", "0.5", "3"]))
    left, right = draw(linear_expressions(depth - 1)), draw(linear_expressions(depth - 1))
    op = draw(st.sampled_from(["+", "-", "*", "/", "neg"]))
    if op == "neg":
        return f"-({left})"
    if op == "*":
        return f"{draw(st.sampled_from(['2', '0.25', '3']))}*({left})"
    if op == "/":
        return f"({left})/{draw(st.sampled_from(['2', '4', '5']))}"
    return f"({left}) {op} ({right})"


@given(linear_expressions())
def test_the_joint_expressions_are_read_as_sympy_reads_them(expr):
    terms, constant = linear_form(expr, NAMES)
    expected_terms, expected_constant = _sympy_form(expr, NAMES)
    assert terms == pytest.approx(expected_terms, rel=1e-15, abs=1e-15)
    assert constant == pytest.approx(expected_constant, rel=1e-15, abs=1e-15)


@pytest.mark.parametrize(
    ("expr", "message"),
    [
        ("x1*x2", "product of states"),
        ("x1/x2", "division by a state"),
        ("sin(x1)", "only numbers"),
        ("x9 - x1", "'x9' is not a state"),
        ("x1 +", "not an expression"),
        ("x1/0", "division by zero"),
        ("x1**2", "only numbers"),
    ],
)
def test_a_joint_expression_that_is_not_linear_is_refused(expr, message):
    with pytest.raises(ValueError, match=message):
        linear_form(expr, NAMES)


def test_the_registered_joint_tables_are_sympys():
    for spec in VEHICLES.values():
        names = tuple(spec.state_names)
        for expr in spec.joint_positions.values():
            assert linear_form(expr, names) == _sympy_form(expr, names)


@pytest.mark.parametrize("first", ["models", "paths", "controllers", "tflsim.cache", "tflsim.atomic", "tflsim"])
def test_each_package_imports_first_in_a_fresh_process(first):
    """The tflsim package registers its envs by the vehicles' names, and the lower layers use its
    cache: importing any of them first must not run into a partly imported module."""
    done = subprocess.run(
        [sys.executable, "-c", f"import {first}; import models, paths, controllers, tflsim"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]


def _library_process(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)


def test_a_library_process_probes_for_a_blas_only_where_numba_reads_the_answer():
    """An env's make and reset load its compiled step without importing scipy.linalg; compiling
    np.correlate then probes as numba would have at its import (same answer, same numbers)."""
    done = _library_process(
        "import sys, gymnasium, tflsim, numba, numpy as np\n"
        "env = gymnasium.make('tflsim/Car-v0'); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "import numba.np.arraymath as arraymath\n"
        "before = ('scipy.linalg' in sys.modules, arraymath._HAVE_BLAS)\n"
        "a, b = np.arange(7.0), np.array([0.5, -1.0, 2.0])\n"
        "same = numba.njit(lambda a, b: np.correlate(a, b))(a, b).tolist() == np.correlate(a, b).tolist()\n"
        "from numba.np.linalg import ensure_blas\n"
        "ensure_blas()\n"  # scipy's BLAS is installed here: the probe's answer is True
        "print(before, 'scipy.linalg' in sys.modules, arraymath._HAVE_BLAS, same)\n"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["(False,", "False)", "True", "True", "True"]


def test_a_process_that_imported_scipy_linalg_first_keeps_numbas_probe():
    done = _library_process(
        "import scipy.linalg, tflsim, numba\n"
        "numba.njit(lambda: 1)()\n"  # loads numba's array functions
        "import numba.np.arraymath as arraymath\n"
        "print(arraymath._HAVE_BLAS, arraymath._get_inner_prod.__name__)\n"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "_get_inner_prod"]


@pytest.mark.parametrize(
    ("environ", "libraries", "vendor_files", "chosen"),
    [
        ({"DISPLAY": ":0"}, {"EGL", "OSMesa"}, True, None),  # a display: MuJoCo's own default
        ({"MUJOCO_GL": "glfw"}, {"EGL", "OSMesa"}, True, "glfw"),  # the user's choice wins
        ({}, {"EGL", "OSMesa"}, True, "egl"),
        ({}, {"EGL", "OSMesa"}, False, "osmesa"),  # EGL without a vendor cannot render
        ({"__EGL_VENDOR_LIBRARY_FILENAMES": "/opt/v.json"}, {"EGL", "OSMesa"}, False, "egl"),
        ({}, {"OSMesa"}, True, "osmesa"),
        ({}, set(), False, "egl"),  # neither found: EGL (its error names the fix)
    ],
)
def test_the_headless_opengl_choice(monkeypatch, environ, libraries, vendor_files, chosen):
    import ctypes.util
    import glob

    import tflsim

    for name in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY", "__EGL_VENDOR_LIBRARY_FILENAMES"):
        monkeypatch.delenv(name, raising=False)
    for name, value in environ.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: f"lib{name}.so" if name in libraries else None)
    monkeypatch.setattr(glob, "glob", lambda pattern: [pattern.replace("*", "50_mesa")] if vendor_files else [])
    tflsim._headless_gl_default()
    assert os.environ.get("MUJOCO_GL") == chosen
    if chosen in ("egl", "osmesa") and "MUJOCO_GL" not in environ:
        assert os.environ["PYOPENGL_PLATFORM"] == chosen


def test_a_compile_is_announced_with_its_progress_and_a_cached_one_is_not(tmp_path, caplog):
    """A vehicle's first use says that it compiles, how long it has taken so far, and when it is done."""
    import logging
    import time
    import types

    from tflsim.kernels.source import compiling

    module = types.SimpleNamespace(__file__=str(tmp_path / "tflsim_loop_car_0.py"), __name__="tflsim_loop_car_0")
    progress = compiling(module, "run_packed", what="the car's closed loop", every=0.05)
    with caplog.at_level(logging.INFO, logger="tflsim.kernels"), progress:
        time.sleep(0.3)
    said = [record.getMessage() for record in caplog.records]
    assert said[0].startswith("compiling the car's closed loop for its first use")
    assert said[-1].startswith("compiled the car's closed loop in ")
    assert len(said) >= 4 and all(line.startswith("still compiling the car's closed loop: ") for line in said[1:-1])
    caplog.clear()
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "tflsim_loop_car_0.run_packed-12.py311.nbi").write_bytes(b"")
    progress = compiling(module, "run_packed", what="the car's closed loop", every=0.05)
    with caplog.at_level(logging.INFO, logger="tflsim.kernels"), progress:
        time.sleep(0.2)
    assert caplog.records == []


def test_a_function_this_process_has_compiled_is_not_announced(tmp_path, caplog):
    import logging
    import types

    from tflsim.kernels.source import compiling

    loaded = types.SimpleNamespace(overloads={("table",): "entry"})  # as a numba dispatcher with one compile
    module = types.SimpleNamespace(__file__=str(tmp_path / "m.py"), __name__="m", run_packed=loaded)
    with caplog.at_level(logging.INFO, logger="tflsim.kernels"), compiling(module, "run_packed", what="it"):
        pass
    assert caplog.records == []


def test_a_compile_is_announced_where_numbas_cache_has_none_wherever_that_cache_is(tmp_path, monkeypatch, caplog):
    """NUMBA_CACHE_DIR moves numba's cache away from the module's __pycache__: what is found there
    (here a stale index) says nothing of what this process will load."""
    import importlib.util
    import logging

    import numba

    from tflsim.kernels.source import compiling

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "numba"))
    (tmp_path / "tflsim_loop_probe.py").write_text(
        "import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
    )
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "tflsim_loop_probe.twice-4.py311.nbi").write_bytes(b"")

    def fresh_module():
        spec = importlib.util.spec_from_file_location("tflsim_loop_probe", tmp_path / "tflsim_loop_probe.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    said = []
    for _ in range(2):  # the second process-like import finds the machine code the first wrote
        module = fresh_module()
        caplog.clear()
        with caplog.at_level(logging.INFO, logger="tflsim.kernels"), compiling(module, "twice", what="it"):
            assert module.twice(3) == 6
        said.append([record.getMessage() for record in caplog.records])
    assert said[0][0].startswith("compiling it for its first use") and str(tmp_path / "numba") in said[0][0]
    assert said[1] == []
