"""The project's layers: no import runs against their order, and no modules import each other in a circle.

Read from the source with ``ast`` (every import, inside functions too: a lazy import is still a
dependency), so it holds whatever is installed."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("paths", "models", "controllers", "tflsim")

#: Each layer may import its own and the layers below it. Layers of one rank are siblings: neither
#: imports the other. Below them all, ``tflsim.imports`` (code run around another package's
#: import), ``tflsim.atomic`` (atomic files, strict JSON) and above it ``tflsim.cache`` (the
#: cache of derived things) serve every layer; ``tflsim`` itself (its
#: ``__init__``: version, headless GL, env registration by name) is no layer.
LAYERS = {
    "tflsim.imports": 0,
    "tflsim.atomic": 0,
    "tflsim.cache": 1,
    "paths": 2,
    "models": 2,
    "controllers": 3,
    "tflsim.sim": 4,
    "tflsim.kernels": 5,
    "tflsim.recording": 5,
    "tflsim.runs": 6,
    "tflsim.envs": 7,
    "tflsim.bench": 7,
    "tflsim.reproduce": 7,
    "tflsim.cli": 8,
}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, module: str, known: set[str]) -> set[str]:
    """The project modules ``path`` imports (absolute names; ``from pkg import mod`` counts as pkg.mod)."""
    found = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            # ``from pkg import mod`` imports the module; ``from pkg import name``, the package's face.
            submodules = {f"{base}.{alias.name}" for alias in node.names} & known
            found.update(submodules or {base})
            if len(submodules) < len(node.names):
                found.add(base)
    return {name for name in found if name.split(".")[0] in PACKAGES}


def project_modules() -> dict[str, set[str]]:
    """Every module of the project's packages and the project modules it imports."""
    paths = [path for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))]
    known = {module_name(path) for path in paths}
    modules = {module_name(path): imports_of(path, module_name(path), known) for path in paths}
    return {name: {i for i in imported if i in modules and i != name} for name, imported in modules.items()}


def layer_of(module: str) -> str | None:
    """The most specific layer holding ``module`` (``None``: the tflsim package's face)."""
    best = None
    for layer in LAYERS:
        if (module == layer or module.startswith(layer + ".")) and (best is None or len(layer) > len(best)):
            best = layer
    return best


def against_the_layers(modules: dict[str, set[str]]) -> list[str]:
    """Each import (as "importer -> imported") that runs up the layers or across to a sibling."""
    wrong = []
    for importer, imported in sorted(modules.items()):
        own = layer_of(importer)
        for name in sorted(imported):
            theirs = layer_of(name)
            if own is None or theirs is None or own == theirs:
                continue
            if LAYERS[theirs] >= LAYERS[own]:
                wrong.append(f"{importer} -> {name} ({own} may not import {theirs})")
    return wrong


def circles(modules: dict[str, set[str]]) -> list[list[str]]:
    """The import circles among ``modules`` (strongly connected groups of more than one module)."""
    index, low, stack, on_stack, found, counter = {}, {}, [], set(), [], [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in modules.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for v in sorted(modules):
        if v not in index:
            visit(v)
    return found


def test_every_module_is_in_a_layer():
    assert [m for m in project_modules() if layer_of(m) is None and m != "tflsim"] == []


def test_no_import_runs_against_the_layer_order():
    assert against_the_layers(project_modules()) == []


def test_no_modules_import_each_other_in_a_circle():
    assert circles(project_modules()) == []


@pytest.mark.parametrize(
    ("modules", "wrong"),
    [
        ({"tflsim.sim.rollout": {"tflsim.kernels.closed_loop"}, "tflsim.kernels.closed_loop": set()}, 1),
        ({"tflsim.envs.env": {"tflsim.bench.matrix"}, "tflsim.bench.matrix": set()}, 1),  # siblings
        ({"paths.path": {"controllers.tfl"}, "controllers.tfl": {"paths.path"}}, 1),
        ({"tflsim.cli": {"tflsim.sim.rules", "paths.path"}, "tflsim.sim.rules": set(), "paths.path": set()}, 0),
    ],
)
def test_the_checks_see_a_wrong_import(modules, wrong):
    assert len(against_the_layers(modules)) == wrong


def test_the_checks_see_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_projection_is_written_against_the_curve_interface_alone():
    """paths.curve (the interface) imports nothing of the project; projection and the implicit
    functions do not import the Path class they are used by."""
    modules = project_modules()
    assert modules["paths.curve"] == set()
    assert "paths.path" not in modules["paths.projection"] | modules["paths.implicit"]
