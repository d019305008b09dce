"""What the thesis prints, transcribed once: the one place a printed formula, value or sentence
enters tflsim.

Each entry is keyed by the claim that checks it. ``expr`` is the printed expression in sympy's
syntax, exactly as printed (misprints kept: a wrong sign, index or symbol stays wrong here), over
the names of the model it is compared with (``x1 ...``, the model's parameters, ``g_1, g_2`` for
the partials of gamma by y1, y2). A name the model does not have (the trailer's ``x5``, the car's
``L``) parses to a new symbol, so the comparison finds it. For a printed conclusion ("solvable by
Theorem 3.1.4") ``expr`` names the result, compared with the analysis's verdict. ``expr`` is ``None``
for a printed sentence no computation can check (a figure reference); such a claim's verdict is
``"text"``.

The claims parse these with :func:`parse` and compare the result with a derivation when
``tflsim reproduce`` runs; nothing here is a verdict.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Printed:
    """One printed statement.

    Attributes:
      where: equation, section or example. line: its line in the thesis text (1-based).
      text: the printed statement as a reader sees it. expr: its sympy transcription or ``None``.
    """

    where: str
    line: int
    text: str
    expr: str | None


PRINTED: dict[str, Printed] = {
    # Chapter 3, Example 3.1.1.
    "C3.0": Printed(
        "Example 3.1.1",
        629,
        "L_f^2 alpha = 0 and L_g L_f alpha = 1",
        "Matrix([0, 1])",
    ),
    "C3.0b": Printed(
        "Example 3.1.1, Assumption 3",
        637,
        "L_f h(x) = col(3, 6 x1) for all x in Gamma*",
        "Matrix([3, 6*x1])",
    ),
    "C3.1": Printed(
        "Example 3.1.1, (3.6)",
        615,
        "alpha = x2 - (x1 + 1)^2 yields a uniform relative degree 2",
        "2",
    ),
    "C3.2": Printed("Example 3.1.1", 613, "Gamma* = {x in Gamma : x3 - 2 = 0}", "x3 - 2"),
    "C3.3": Printed(
        "Example 3.1.1",
        631,
        "the controller reduces to u = -k1 (x2 - (x1 + 1)^2) - k2 x3",
        "-k1*(x2 - (x1 + 1)**2) - k2*x3",
    ),
    "C3.4": Printed(
        "Fig. 3.3",
        637,
        "output curves of the closed loop with k1 = 6 and k2 = 7 converge (Fig. 3.3)",
        "Matrix([6, 7])",
    ),
    # Examples 3.5.1 and 3.5.2.
    "C3.5.10": Printed(
        "Example 3.5.1",
        943,
        "g = x1 d/dx1 + d/dx3, ad_f g = (x3 - 1) d/dx1",
        "Matrix([[x1, x3 - 1], [0, 0], [1, 0]])",
    ),
    "C3.5.20": Printed(
        "Example 3.5.2",
        1013,
        "g = x1 d/dx1 + d/dx3 + x4 d/dx4, ad_f g = (x3 - 1) d/dx1, ad_f^2 g = (1 - x3) d/dx4; "
        "[g, ad_f g] = (2 - x3) d/dx1 (line 1021)",
        "Matrix([[x1, x3 - 1, 0, 2 - x3], [0, 0, 0, 0], [1, 0, 0, 0], [x4, 0, 1 - x3, 0]])",
    ),
    "C3.5.1a": Printed(
        "Example 3.5.1",
        949,
        "despite no well-defined relative degree of (3.16), Problem 2 is solvable by Theorem 3.1.4",
        "Theorem 3.1.4",  # the result the example concludes by (compared with the analysis's verdict)
    ),
    "C3.5.1b": Printed(
        "Example 3.5.1",
        969,
        "alpha(x) = s2(x) = -x1 e^(-x3) meets the conditions of Problem 2: relative degree 2",
        "Matrix([-x1*exp(-x3), 2])",
    ),
    "C3.5.2a": Printed(
        "Example 3.5.2",
        1023,
        "none of the outputs of (3.18) has a well-defined relative degree, yet by Theorem 3.1.4 Problem 2 is solvable",
        "Theorem 3.1.4",
    ),
    "C3.5.2b": Printed(
        "Example 3.5.2",
        1039,
        "alpha(x) = s2(x) = x4 e^(-x3) meets the conditions of Problem 2: relative degree 3",
        "Matrix([x4*exp(-x3), 3])",
    ),
    "F16": Printed(
        "Example 3.5.1, (3.16)",
        931,
        "x1' = x2 + x1 u, x2' = 1, x3' = u (the system of (3.15) with y' = x1)",
        "Matrix([x2, 1, 0])",
    ),
    "F17": Printed(
        "Example 3.5.2, (3.18)",
        997,
        "gamma_2(y) := y2 and Gamma = {x in R^3 : x1 = x4 = 0}",
        "Matrix([y2, 3])",
    ),
    "F8": Printed(
        "Example 3.5.2",
        1045,
        "L_g L_f^2 alpha = -e^(-x3) + x3 e^(-x3) != 0 on Gamma*",
        "-exp(-x3) + x3*exp(-x3)",
    ),
    # Chapter 4.
    "F3": Printed(
        "Section 4.1.1, unicycle law",
        1104,
        "u = (-2 v^2 - k1 (x1^2 + x2^2 - 1) - k2 (x1 cos x3 + x2 sin x3)) / (2 v (x2 cos x3 - x1 sin x3))",
        "(-2*v**2 - k1*(x1**2 + x2**2 - 1) - k2*(x1*cos(x3) + x2*sin(x3))) / (2*v*(x2*cos(x3) - x1*sin(x3)))",
    ),
    "F12": Printed(
        "Section 4.2.1, car ad_f^2 g",
        1228,
        "ad_f^2 g = -(v^2/l) sin x3 (1 + tan^2 x4) + d/dx1 + (v^2/l) cos x3 (1 + tan^2 x4) d/dx2 "
        "(read as printed: d/dx1 with coefficient 1, the first term standing alone)",
        "Matrix([1, v**2/l*cos(x3)*(1 + tan(x4)**2), 0, 0])",
    ),
    "F5": Printed(
        "Section 4.2.1, car [g, ad_f g]",
        1234,
        "[g, ad_f g] = (-(2v/L)(1 + tan^2 x4) tan x4) d/dx3",
        "Matrix([0, 0, -(2*v/L)*(1 + tan(x4)**2)*tan(x4), 0])",
    ),
    "C4.4": Printed(
        "Section 4.2.1, (4.7)",
        1244,
        "the car's relative degree 3 is lost where "
        "(-(v^2/l) dgamma/dx1 sin x3 + (v^2/l) dgamma/dx2 cos x3) sec^2 x4 = 0",
        "(-(v**2/l)*g_1*sin(x3) + (v**2/l)*g_2*cos(x3))*sec(x4)**2",
    ),
    "F11": Printed(
        "Section 4.2.1, car u* (4.7)",
        1252,
        "u* = -L_f^3 gamma / ((v^2/L)(dgamma/dx2 cos x3 - dgamma/dx2 sin x3) sec^2 x4)",
        "(v**2/L)*(g_2*cos(x3) - g_2*sin(x3))*sec(x4)**2",
    ),
    "F4": Printed(
        "Section 4.2.2, car u_i",
        1291,
        "u_i = (-L_f^3 alpha_i - k1 alpha_i - k2 L_f alpha_i - k3 L_f^2 alpha_i) / (L_g L_f alpha_i)",
        "1",  # the power of L_f in the denominator L_g L_f^k alpha_i
    ),
    "F13": Printed(
        "(4.9), graph splines",
        1283,
        "alpha_i(x) = x2 - sum from j = 1 to 4 of a_j^i (x1 - K_i)^j",
        "1",  # the sum's lower index
    ),
    "F18": Printed(
        "Section 4.2.2",
        1293,
        "'Figure 4.5 presents various simulation results on the car system following a 4th order spline'",
        None,
    ),
    "F19": Printed(
        "(4.10), hovercraft surge and sway rows",
        1299,
        "x4' = (m22/m11) x4 x5 - (d11/m11) x4 + u1/m11, x5' = -(m11/m22) x4 x5 - (d22/m22) x5 + u2/m22",
        "Matrix([(m22/m11)*x4*x5 - (d11/m11)*x4, -(m11/m22)*x4*x5 - (d22/m22)*x5])",
    ),
    "F14": Printed(
        "(4.10), hovercraft yaw row",
        1299,
        "x6' = (m11/m22) x4 x5 - (m22/m33) x4 x5 - (d33/m33) x6, reducing to (4.11) at m11 = m22, d33 = 0, m33 = 1",
        "(m11/m22)*x4*x5 - (m22/m33)*x4*x5 - (d33/m33)*x6",
    ),
    "F7": Printed(
        "Section 4.3, preliminary feedback u1",
        1312,
        "u1(x) = m11 ((d11/m11) x4 - (m22/m11) x4 x5 + k1 (x4 - v)), holding the surge speed x4 = v",
        "m11*((d11/m11)*x4 - (m22/m11)*x4*x5 + k1*(x4 - v))",
    ),
    "C4.6": Printed(
        "Section 4.3.1, (4.12)",
        1359,
        "the hovercraft's relative degree 3 is lost where "
        "dgamma/dx2 (cos x3 - sin x3) - dgamma/dx1 (sin x3 + cos x3) = 0",
        "g_2*(cos(x3) - sin(x3)) - g_1*(sin(x3) + cos(x3))",
    ),
    "F6": Printed(
        "Section 4.3.1, hovercraft ad_f g",
        1345,
        "ad_f g = d/dx3",
        "Matrix([0, 0, 1, 0])",
    ),
    "F15": Printed(
        "Section 4.3.2",
        1365,
        "'the hovercraft following a cubic spline with 3 knots' (the hovercraft requires C^3 splines)",
        "3",  # the printed spline degree
    ),
    "F9": Printed(
        "Section 4.4.2, H1 first row",
        1447,
        "H1 = col(gamma o h, L_f H0), first row x2 - 100 cos(x1 / 100)",
        "x2 - 100*cos(x1/100)",
    ),
    "F10": Printed(
        "Section 4.4.2, H1 second row",
        1447,
        "L_f H0 = sin((x1 - L cos x4)/100) cos x3 + sin x3 - sin(x3 - x4) cos x4 "
        "+ sin(x3 - x4) sin((x1 - L cos x4)/100) sin x4",
        "sin((x1 - L*cos(x4))/100)*cos(x3) + sin(x3) - sin(x3 - x4)*cos(x4)"
        " + sin(x3 - x4)*sin((x1 - L*cos(x4))/100)*sin(x4)",
    ),
    "C4.8": Printed(
        "Section 4.4.2, (4.19)",
        1500,
        "x0 = (471.19040123, -0.060442363014, 0.78665447694, 0.78412668186) is on Gamma*, with G(x0) = sum "
        "(L_f^i H0)^2 = 5.7281e-21 (L and v not stated)",
        "Matrix([471.19040123, -0.060442363014, 0.78665447694, 0.78412668186])",
    ),
    "F1": Printed(
        "(4.13), trailer",
        1378,
        "x' = (v cos x3, v sin x3, 0, (v/L) sin(x4 - x5)) + (0, 0, 1, 0) u",
        "Matrix([v*cos(x3), v*sin(x3), 0, v/L*sin(x4 - x5)])",
    ),
    "F2": Printed(
        "(4.20), trailer",
        1573,
        "[g, ad_f g] = (v cos x3) d/dx1 + (v sin x3) d/dx2 + (v sin(x3 - x4)/L) d/dx4, not in span{g, ad_f g}",
        "Matrix([v*cos(x3), v*sin(x3), 0, v*sin(x3 - x4)/L])",
    ),
}


def parse(key: str, names: Mapping[str, object]):
    """The printed expression of claim ``key`` as a sympy object (``Matrix`` where printed as one).

    Args:
      names: the model's symbols by name; any other name in the expression becomes a new symbol.

    Raises:
      ValueError: the entry is text only (``expr`` is ``None``).
    """
    import sympy as sp

    entry = PRINTED[key]
    if entry.expr is None:
        raise ValueError(f"{key} ({entry.where}) is printed text with no expression to parse")
    return sp.parse_expr(entry.expr, local_dict=dict(names))
