"""The reproduce verdicts can fail: each printed expression, mutated (a wrong sign or index where the
thesis is right, the correct expression where it is wrong), flips its claim's verdict; and no
verdict is typed in."""

import ast
import dataclasses
import pathlib

import pytest

import tflsim.reproduce.chapter3 as chapter3
import tflsim.reproduce.chapter4 as chapter4
import tflsim.reproduce.conditions as conditions
import tflsim.reproduce.constructions as constructions
import tflsim.reproduce.formulas as formulas
import tflsim.reproduce.gamma_star as gamma_star
import tflsim.reproduce.gridding as gridding
import tflsim.reproduce.linear_case as linear_case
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
    # Section 3.2, the linear case.
    "L1": "n - p",
    "L2": "C",
    "L4": "n - nstar - 2",
    "L5": "n - nstar - 2",
    "L6": "n - nstar - 2",
    "L7": "A*b",
    "L8": "-A**2*b",
    "L9": "(-A*b, A**2*b)",
    "L11": "n - nstar",
    "L12": "n - nstar - 1",
    "L13": "1",
    # Sections 3.1, 3.3 and 3.4.
    "T1": "(-1)**i",
    "T2": "Matrix([-1, -1])",
    "T3": "Matrix([x2 - (x1 + 1)**2, x3 - 6])",
    "T4": "(1 - x3)*exp(-x3)",
    "T5": "n - n_star - 1",
    "T8": "n - n_star + 1",
    "T9": "n - n_star - 2",
    "T10": "n - n_star - 2",
    "T11": "n - n_star - 1",
    "T12": "[inv_D, T_Gamma]",
    "T13": "Matrix([n - n_star - 1, n - n_star])",
    "T14": "Matrix([n_star + 2, n_star + 1])",
    "T15": "[inv_D, T_Gamma]",
    "T16": "n - 1",
    "T17": "Matrix([n - 2, n - 3])",
    "T18": "n - 2",
    "T19": "[inv_D, T_Gamma]",
    "T20": "Matrix([1, xi2, -v])",
    "T21": "n - n_star + 1",
    "T23": "-1",
    # Chapter 4, the vehicles' formulas and Gamma*.
    "C4.8": "Matrix([471.19040123, -0.060442363014, 0.78665447694, 0.79412668186])",
    "V1": "Matrix([[-x2, x1, 1], [1, 0, 0]])",
    "V2": "Matrix([v*cos(s1)*s2 + cos(s1), v*sin(s1)*s2 + sin(s1), s3 + s1 - pi/2])",
    "V3": "(sqrt(x1**2 + x2**2) - 1)*v",
    "V4": "Matrix([v*cos(x3)*g_1 + v*sin(x3)*g_2, v**2*cos(x3)**2*g_11 + v**2*sin(x3)**2*g_22"
    " + 2*v**2*sin(x3)*cos(x3)*g_12, v*cos(x3)*g_2 - v*sin(x3)*g_1])",
    "V5": "atan(g_1/g_2)",
    "V6": "3",
    "V7": "2",
    "V8": "4",
    "V9": "Matrix([v, -v])",
    "V10": "Matrix([phi, phi + pi])",
    "V11": "Matrix([sigma1(v*t), sigma2(v*t), atan2(dsigma2(v*t), dsigma1(v*t))])",
    "V12": "Matrix([phi, atan(l*kappa)])",
    "V13": "Matrix([sigma1(v*t), sigma2(v*t), atan2(dsigma2(v*t), dsigma1(v*t)),"
    " atan(l/v*Derivative(atan2(dsigma2(v*t), dsigma1(v*t)), t))])",
    "V14": "Matrix([phi - pi/4, sqrt(2)*v*kappa])",
    "V15": "Matrix([sigma1(sqrt(2)*v*t), sigma2(sqrt(2)*v*t), atan2(dsigma2(sqrt(2)*v*t), dsigma1(sqrt(2)*v*t)) - pi/4,"
    " Derivative(atan2(dsigma2(sqrt(2)*v*t), dsigma1(sqrt(2)*v*t)), t)])",
    "V16": "Matrix([[1, 0, 0, L*sin(x4)], [0, 1, 0, L*cos(x4)]])",
    "V17": "Matrix([v*sin(x3), -v*cos(x3), 0, v/L*cos(x3 - x4)])",
    "V18": "Matrix([0, 0, 0, -v**2/L*(sin(x3 - x4)**2 + cos(x3 - x4)**2)])",
    "V19": "1",
    "V20": "1",
    "V22": "Matrix([[-v*cos(x3), 0], [-v*sin(x3), 0], [0, 0], [-v/L*sin(x3 - x4), -v**2/L**2]])",
    "V23": "2",
    "V24": "1",
}

#: Entries checked only inside a closed-loop reproduction (MuJoCo runs); their mutation is not run here.
IN_RUNS: set[str] = set()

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
    # Section 3.2, the linear case.
    "linear_case": lambda: linear_case.linear_case(reduced=True).claims,
    # Sections 3.1, 3.3 and 3.4.
    "constructions": lambda: constructions.section_3_1_claims(reduced=True)[0],
    "conditions": lambda: conditions.condition_claims(reduced=True)[0],
    # Chapter 4, the vehicles' formulas and Gamma*.
    "trailer_x0": lambda: [chapter4.printed_x0_claim()[0]],
    "unicycle_formulas": formulas.unicycle_formula_claims,
    "trailer_formulas": formulas.trailer_formula_claims,
    "lemmas": gamma_star.lemma_claims,
    "gamma_star_unicycle": lambda: gamma_star._unicycle_claims()[0],
    "gamma_star_vehicles": lambda: gamma_star._car_and_hovercraft_claims()[0],
    "gridding": lambda: gridding.remark_4_4_1_claims(reduced=True),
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
    """(printed key or ``None``, verdict argument) of every ``Claim`` / ``printed_claim`` call."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("Claim", "printed_claim"):
            position = 4 if node.func.id == "Claim" else 2
            first = node.args[0] if node.args else None
            key = first.value if node.func.id == "printed_claim" and isinstance(first, ast.Constant) else None
            if len(node.args) > position:
                yield key, node.args[position]
            yield from ((key, k.value) for k in node.keywords if k.arg in ("verdict", "ok"))


def test_no_verdict_is_typed_in():
    """A verdict argument is never a literal, except ``None`` for a printed entry with no expression
    (a text-only row: its id is a literal first argument and its table entry has ``expr=None``)."""
    folder = pathlib.Path(printed_module.__file__).parent
    literal = []
    for path in sorted(folder.glob("*.py")):
        for key, argument in _verdict_arguments(ast.parse(path.read_text())):
            if not isinstance(argument, ast.Constant):
                continue
            entry = printed_module.PRINTED.get(key)
            if argument.value is None and entry is not None and entry.expr is None:
                continue
            literal.append(f"{path.name}:{argument.lineno}: {argument.value!r}")
    assert literal == []


def test_the_typed_in_check_finds_a_literal_verdict():
    tree = ast.parse('printed_claim("F1", "derived", True, "e")\nClaim("x", "w", "t", "d", "reproduced", "e")')
    assert [(key, a.value) for key, a in _verdict_arguments(tree)] == [("F1", True), (None, "reproduced")]
