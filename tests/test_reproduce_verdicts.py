"""The reproduce verdicts can fail: each printed expression, mutated (a wrong sign or index where the
thesis is right, the correct expression where it is wrong), flips its claim's verdict; and no
verdict is typed in."""

import ast
import dataclasses
import pathlib

import pytest

import tflsim.reproduce.chapter3 as chapter3
import tflsim.reproduce.chapter4 as chapter4
import tflsim.reproduce.formulas as formulas
import tflsim.reproduce.printed as printed_module
from tflsim.reproduce.claims import printed_claim

#: One mutation per printed entry: a slip for a row that is reproduced, the corrected expression
#: for a row that differs.
MUTATIONS = {
    "C3.0": "Matrix([0, -1])",
    "C3.0b": "Matrix([3, 6*x1 + 6])",
    "C3.1": "3",
    "C3.2": "x3 - 6",
    "C3.3": "-k1*(x2 - (x1 + 1)**2) - k2*(x3 - 6)",
    "C3.4": "Matrix([-6, 7])",
    "C3.5.10": "Matrix([[x1, x3 + 1], [0, 0], [1, 0]])",
    "C3.5.1a": "Corollary 3.1.2",
    "C3.5.1b": "Matrix([-x1*exp(-x3), 3])",
    "C3.5.20": "Matrix([[x1, x3 - 1, 0, 2 + x3], [0, 0, 0, 0], [1, 0, 0, 0], [x4, 0, 1 - x3, 0]])",
    "C3.5.2a": "Corollary 3.1.2",
    "C3.5.2b": "Matrix([x4*exp(-x3), 2])",
    "F16": "Matrix([x3, 1, 0])",
    "F17": "Matrix([y3, 4])",
    "F8": "(1 - x3)*exp(-x3)",
    "F3": "(-2*v**2 - k1*(x1**2 + x2**2 - 1) - 2*v*k2*(x1*cos(x3) + x2*sin(x3))) / (2*v*(x2*cos(x3) - x1*sin(x3)))",
    "F12": "Matrix([-(v**2/l)*sin(x3)*(1 + tan(x4)**2), v**2/l*cos(x3)*(1 + tan(x4)**2), 0, 0])",
    "F5": "Matrix([0, 0, -(2*v/l)*(1 + tan(x4)**2)*tan(x4), 0])",
    "F11": "(v**2/l)*(g_2*cos(x3) - g_1*sin(x3))*sec(x4)**2",
    "F4": "2",
    "F13": "0",
    "F19": "Matrix([(m22/m11)*x5*x6 - (d11/m11)*x4, -(m11/m22)*x4*x6 - (d22/m22)*x5])",
    "F14": "((m11 - m22)/m33)*x4*x5 - (d33/m33)*x6",
    "F7": "m11*((d11/m11)*x4 - (m22/m11)*x4*x5 - k1*(x4 - v))",
    "F6": "Matrix([0, 0, -1, 0])",
    "F15": "4",
    "F9": "x2 - L*sin(x4) - 100*cos((x1 - L*cos(x4))/100)",
    "F10": "v*(sin((x1 - L*cos(x4))/100)*cos(x3) + sin(x3) - sin(x3 - x4)*cos(x4)"
    " + sin(x3 - x4)*sin((x1 - L*cos(x4))/100)*sin(x4))",
    "F1": "Matrix([v*cos(x3), v*sin(x3), 0, v/L*sin(x3 - x4)])",
    "F2": "Matrix([v*cos(x3), -v*sin(x3), 0, v*sin(x3 - x4)/L])",
    "C4.4": "(-(v**2/l)*g_1*sin(x3) - (v**2/l)*g_2*cos(x3))*sec(x4)**2",
    "C4.6": "g_2*(cos(x3) - sin(x3)) + g_1*(sin(x3) + cos(x3))",
}

#: Entries checked only inside a closed-loop reproduction (MuJoCo runs); their mutation is not run here.
IN_RUNS = {"C4.8"}

#: The claim builders that need no simulation, each with the claims it returns.
BUILDERS = {
    "example_3_1_1": lambda: chapter3.example_3_1_1_phase_curves(reduced=True).claims,
    "examples_3_5": lambda: chapter3.examples_3_5(reduced=True).claims,
    "trailer": formulas._trailer_claims,
    "unicycle_and_car": lambda: formulas._unicycle_and_car_claims()[0],
    "hovercraft": formulas._hovercraft_claims,
    "graph_spline": formulas._graph_spline_claims,
    "examples": formulas._example_claims,
    "car": lambda: [chapter4.relative_degree_claim("car", "C4.4")],
    "hovercraft_degree": lambda: [chapter4.relative_degree_claim("hovercraft", "C4.6")],
}


@pytest.fixture(scope="module")
def unmutated():
    """Claim id -> (builder, verdict) with the printed table as it is."""
    out = {}
    for name, build in BUILDERS.items():
        for claim in build():
            out[claim.id] = (name, claim.verdict)
    return out


def test_every_printed_expression_has_a_mutation():
    expressions = {k for k, e in printed_module.PRINTED.items() if e.expr is not None}
    assert expressions - IN_RUNS == set(MUTATIONS)


@pytest.mark.parametrize("key", sorted(MUTATIONS))
def test_a_mutated_printed_expression_flips_its_verdict(key, unmutated, monkeypatch):
    builder, before = unmutated[key]
    entry = printed_module.PRINTED[key]
    monkeypatch.setitem(printed_module.PRINTED, key, dataclasses.replace(entry, expr=MUTATIONS[key]))
    after = {c.id: c.verdict for c in BUILDERS[builder]()}[key]
    assert {before, after} == {"reproduced", "differs"}, (key, before, after)


def test_a_text_entry_has_no_comparison_and_an_expression_entry_needs_one():
    assert printed_claim("F18", "derived", None, "evidence").verdict == "text"
    with pytest.raises(ValueError, match="text-only"):
        printed_claim("F18", "derived", True, "evidence")
    with pytest.raises(ValueError, match="needs one"):
        printed_claim("F1", "derived", None, "evidence")


def _verdict_arguments(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("Claim", "printed_claim"):
            position = 4 if node.func.id == "Claim" else 2
            if len(node.args) > position:
                yield node.args[position]
            yield from (k.value for k in node.keywords if k.arg in ("verdict", "ok"))


def test_no_verdict_is_typed_in():
    folder = pathlib.Path(printed_module.__file__).parent
    literal = []
    for path in sorted(folder.glob("*.py")):
        for argument in _verdict_arguments(ast.parse(path.read_text())):
            if isinstance(argument, ast.Constant):
                literal.append(f"{path.name}:{argument.lineno}: {argument.value!r}")
    # F18 is the one text entry: its comparison is None by design.
    assert literal == [f"formulas.py:{_f18_line(folder)}: None"]


def _f18_line(folder: pathlib.Path) -> int:
    tree = ast.parse((folder / "formulas.py").read_text())
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "id", None) == "printed_claim"
            and isinstance(node.args[0], ast.Constant)
            and node.args[0].value == "F18"
        ):
            return node.args[2].lineno
    raise AssertionError("F18 is not built by formulas.py")
