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
    # Section 3.2, the linear case (tflsim/reproduce/linear_case.py).
    # Names: n, p, nstar (= n*) for counts, a Krylov count transcribed as its top power of A; A, b, C, D the
    # system's matrices.
    "L1": Printed("Section 3.2, the lift of (3.7)", 656, "when C is full rank, dim ker(DC) = n - p + 1", "n - p + 1"),
    "L2": Printed(
        "(3.8), Section 3.2",
        662,
        "y' = C'x := DCx, the output that vanishes exactly on the lift Gamma = ker(DC) (line 654)",
        "D*C",
    ),
    "L4": Printed(
        "Theorem 3.2.1, Section 3.2",
        680,
        "OSP is solvable if and only if V_b(A) is contained in Gamma* + Im([b Ab ... A^(n-1) b])",
        "n - 1",  # the top power of A
    ),
    "L5": Printed(
        "Corollary 3.2.2, (3.9)",
        686,
        "OSCP is solvable if and only if R^n = Gamma* + Im([b Ab ... A^(n-1) b]) (3.9)",
        "n - 1",  # the top power of A
    ),
    "L6": Printed(
        "Lemma 3.2.3, (3.10)",
        694,
        "condition (3.9) is equivalent to R^n = Gamma* (+) Im([b Ab ... A^(n-n*-1) b]) (3.10)",
        "n - nstar - 1",  # the top power of A
    ),
    "L7": Printed("Section 3.2, LTI brackets", 698, "ad_f g = [Ax, b] = (db/dx) Ax - (dAx/dx) b = -Ab", "-A*b"),
    "L8": Printed("Section 3.2, LTI brackets", 698, "ad_f^2 g = [f, ad_f g] = [Ax, -Ab] = A^2 b", "A**2*b"),
    "L9": Printed(
        "Section 3.2, LTI brackets",
        700,
        "continuing in this way and noting that Im(-Ab) = Im(Ab), transverse linear controllability (3.2) reduces "
        "to (3.10)",
        "(-A*b, A*b)",  # the two sides of Im(-Ab) = Im(Ab)
    ),
    "L11": Printed(
        "(3.11), proof of Lemma 3.2.3",
        724,
        "(3.9) holds only if Im([b ... A^(n-n*-1) b]) cap Gamma* = 0 (3.11)",
        "n - nstar - 1",  # the top power of A
    ),
    "L12": Printed(
        "proof of Lemma 3.2.3",
        728,
        "(3.9) implies dim(Im([b ... A^(n-n*-1) b])) = n - n*",
        "n - nstar",  # the dimension (the top power is L11's)
    ),
    "L13": Printed(
        "proof of Lemma 3.2.5",
        746,
        "[A^i b, A^j b] = (dA^j b/dx) A^i b - (dA^i b/dx) A^j b = 0 for all 0 <= i, j <= n - n* - 2",
        "0",
    ),
    # Sections 3.1, 3.3 and 3.4, constructions and conditions (tflsim/reproduce/constructions.py).
    # Names: n, n_star (= n*), m (the number of inputs, 1 by line 63) for counts and indices; i the index of
    # tau_i; inv_D, T_Gamma (in a list) the subspaces a printed condition says a field is not in.
    "T1": Printed(
        "(3.1), Section 3.1",
        484,
        "tau_i(x) = (-1)^(i-1) ad_f~^(i-1) g~(x), 1 <= i <= n - n*",
        "(-1)**(i - 1)",  # the sign of tau_i
    ),
    "T2": Printed(
        "(3.1), Section 3.1",
        492,
        "phi(x) = Phi^{tau_(n-n*)}_{-lambda_1(x)} o Phi^{tau_(n-n*-1)}_{-lambda_2(x)} o ... o "
        "Phi^{tau_1}_{lambda_(n-n*)} maps x to Gamma*",
        "Matrix([-1, 1])",  # the sign of the flow time lambda_j(x): for j < n - n*, and for j = n - n* (innermost)
    ),
    "T3": Printed(
        "Example 3.1.1, T of (3.1)",
        621,
        "T(x) = col(phi(x), x2 - (x1 + 1)^2, x3 - 2)",
        "Matrix([x2 - (x1 + 1)**2, x3 - 2])",  # the rows (lambda_1, lambda_2) = (alpha, L_f alpha)
    ),
    "T4": Printed(
        "proof of Theorem 3.1.4",
        576,
        "by construction L_(ad_f^(n-n*-1) g) alpha = 1 on N (a neighbourhood of Gamma*)",
        "1",
    ),
    "T5": Printed(
        "proof of Theorem 3.1.4, (3.4)-(3.5)",
        584,
        "on N, L_(ad_f^i g) alpha(x) = 0, i = 0, ..., n - n* - 2; thus alpha has uniform relative degree n - n*",
        "n - n_star - 2",  # the top index i
    ),
    "T6": Printed("Theorem 3.1.4", 549, "'Theorem 3.1.4. Problem 1 is solvable if' (its proof is for Problem 2)", None),
    "T7": Printed(
        "proof of Lemma 3.1.3",
        528,
        "S(x) = col(d phi_1, ..., d phi_(n*), d L_f^(n-n*-1) alpha, ..., alpha) [V g ... ad_f^(n-n*-1) g] "
        "(the last row printed alpha, not d alpha)",
        None,
    ),
    "T8": Printed(
        "proof of Theorem 3.3.1",
        767,
        "a partial coordinate transformation on U^0 is xi_k^0 = L_f^(k-1) alpha, k in {1 ... n - n*}",
        "n - n_star",  # the number of xi's
    ),
    "T9": Printed(
        "Lemma 3.3.2",
        781,
        "T_x Gamma* + span{g, ..., ad_f^(n-n*-1) g}(x0) = R^n",
        "n - n_star - 1",  # the top index
    ),
    "T10": Printed("(3.12), Section 3.3", 787, "D = span{g ... ad_f^(m-n*-2) g}", "m - n_star - 2"),
    "T11": Printed(
        "Theorem 3.3.3",
        793,
        "(1) T Gamma* + span{g, ..., ad_f^(m-n*-1) g}(x0) = R^n; (2) ad_f^(m-n*-1) g(x0) not in inv(D)(x0) "
        "(also lines 796, 798)",
        "m - n_star - 1",  # the index
    ),
    "T12": Printed(
        "Theorem 3.3.3",
        791,
        "if inv(D) is regular at x0, Problem 3 is solvable iff (1) transverse linear controllability at x0 and "
        "(2) ad_f^(m-n*-1) g(x0) not in inv(D)(x0)",
        "[inv_D]",  # the subspaces of condition (2)
    ),
    "T13": Printed(
        "proof of Theorem 3.3.3",
        798,
        "n - n* - 2 <= dim(inv D) <= n - 1; if dim(inv D) = n - n* - 2 the proof of Theorem 3.1.4 applies; "
        "otherwise n - n* - 1 <= dim(inv D) <= n - 1 (and 1 <= n_hat <= n*, line 808)",
        "Matrix([n - n_star - 2, n - n_star - 1])",  # the involutive case's dimension, the other case's lower bound
    ),
    "T14": Printed(
        "proof of Theorem 3.3.3, the map G",
        822,
        "G: p -> Phi^g_(p_n) o ... o Phi^(ad_f^(n-n*-2))_(p_(n*-2)) o Phi^(v_hat_(n_hat))_(p_(n*-1)) o ... "
        "o Phi^(v_hat_1)_(p_(n*-n_hat+2)) o Phi^(ad_f^(n-n*-1) g)_(p_(n*-n_hat+1)) o ...",
        "Matrix([n_star - 2, n_star - 1])",  # the indices of p for ad_f^(n-n*-2) g and for v_hat_(n_hat)
    ),
    "T15": Printed(
        "Corollary 3.3.4",
        841,
        "if inv D has constant dimension on Gamma*, (1) holds on Gamma* and (2) ad_f^(n-n*-1) g(x) not in "
        "inv(D)(x) on Gamma*, local normal forms (2.5) cover Gamma*",
        "[inv_D]",
    ),
    "T16": Printed(
        "Corollary 3.3.5",
        847,
        "if dim(inv D)(x0) = n for any x0 in Gamma*, Problems 2 and 3 are unsolvable",
        "n",  # the dimension
    ),
    "T17": Printed(
        "Section 3.4 (a), (b); Lemma 3.4.1",
        855,
        "(a) dim span{f*, g, ..., ad_f*^(m-2) g} = n on Gamma* (also line 871); (b) (i) d alpha != 0, (ii) alpha = 0 "
        "on Gamma*, (iii) L_(ad_f*^i g) alpha = 0 near Gamma*, i = 0 ... n - 3; Lemma 3.4.1: (a), (b) hold iff "
        "the conditions of Theorem 3.1.1 hold",
        "Matrix([m - 2, n - 3])",  # the top indices of (a) and (b.iii)
    ),
    "T18": Printed(
        "proof of Lemma 3.4.1",
        865,
        "by condition (a), necessarily L_(ad_f*^(n-3) g) alpha != 0 on Gamma*",
        "n - 3",
    ),
    "T19": Printed(
        "Lemma 3.4.2",
        876,
        "the local conditions (a), (b) ((b.i) D involutive or (b.ii) dim inv D = n - 1 near Gamma* and f* in "
        "inv D) hold iff the conditions of Corollary 3.3.4 hold ((2): ad_f^(n-n*-1) g not in inv D)",
        "[inv_D]",  # the subspaces of Corollary 3.3.4 (2)
    ),
    "T20": Printed(
        "(3.13), Section 3.4",
        888,
        "z' = 1 + f1(z, xi) + g0(z, xi) v, xi1' = xi2, ..., xi_(n-1)' = v, f1(z, 0) = 0 (n = 3 here)",
        "Matrix([1, xi2, v])",  # z' on Gamma* at v = 0, xi1', xi2'
    ),
    "T21": Printed(
        "(3.14), Section 3.5.1",
        917,
        "if (3.14) has a well-defined relative degree r, then necessarily r = n - n*",
        "n - n_star",
    ),
    "T22": Printed(
        "Section 3.5.1, after (3.14)",
        917,
        "'the largest controlled invariant submanifold contained in Gamma = gamma o h(x)'",
        None,
    ),
    "T23": Printed(
        "proof of Lemma 3.1.3, (3.3)",
        518,
        "by construction L_f* phi_1 = 1 on Gamma*, so R^n = T_x Gamma* + span{d phi_1 ... d phi_(n*)}^perp (3.3)",
        "1",  # L_f* phi_1 on Gamma*
    ),
    # Chapter 4, the vehicles' formulas and Gamma* (tflsim/reproduce/formulas.py, tflsim/reproduce/gamma_star.py).
    "V23": Printed(
        "Remark 4.4.1",
        1492,
        "the map generated by the gridding algorithm is isometric, i.e., unit time intervals are mapped to unit length "
        "intervals in the grid; the v_hat_i are continuous and M is attractive for each of them",
        "1",  # the speed of v_hat_i on M
    ),
    "V24": Printed(
        "Remark 4.4.1",
        1492,
        "the flows associated to the vector fields v_hat_i commute: phi^(v_hat_j)_(t_j) o phi^(v_hat_i)_(t_i)(x) = "
        "phi^(v_hat_i)_(t_i) o phi^(v_hat_j)_(t_j)(x) for x in M",
        "0",  # the Lie bracket [v_hat_i, v_hat_j] on M, zero for commuting flows
    ),
    # Names: the model's states and parameters; s1, s2, s3 the s-coordinates of (4.2); g_1, g_11, ... the
    # partials of gamma; phi, kappa the path's tangent angle and signed curvature (unit speed); sigma1, sigma2,
    # dsigma1, dsigma2 the components of sigma and sigma' and t the time of a printed flow.
    "V1": Printed(
        "Section 4.1.1, unicycle T Gamma* and x0",
        1121,
        "T_x Gamma* = span(-x2 d/dx1 + x1 d/dx2 + d/dx3), and x0 = col(1, 0, pi/2) in Gamma* (line 1123)",
        "Matrix([[-x2, x1, 1], [1, 0, pi/2]])",
    ),
    "V2": Printed(
        "(4.2), unicycle s-coordinates",
        1129,
        "x = F(s) = Phi^g_s3 o Phi^(ad_f g)_s2 o Phi^X_s1 (x0) = (v cos(s1) s2 + cos(s1), v sin(s1) s2 + sin(s1), "
        "s3 + s1 + pi/2), span{X} = T Gamma*",
        "Matrix([v*cos(s1)*s2 + cos(s1), v*sin(s1)*s2 + sin(s1), s3 + s1 + pi/2])",
    ),
    "V3": Printed(
        "(4.3), unicycle alpha = s2",
        1133,
        "inverting (4.2), alpha(x) = s2(x) = (1/v)(sqrt(x1^2 + x2^2) - 1) has the properties of Theorem 3.1.1",
        "(sqrt(x1**2 + x2**2) - 1)/v",
    ),
    "V4": Printed(
        "Lemma 4.1.1, proof",
        1178,
        "alpha' = v cos x3 dgamma/dx1 + v sin x3 dgamma/dx2, alpha'' = v^2 cos^2 x3 d2gamma/dx1^2 + v^2 sin^2 x3 "
        "d2gamma/dx2^2 + 2 sin x3 cos x3 d2gamma/d(x1, x2) + (v cos x3 dgamma/dx2 - v sin x3 dgamma/dx1) u",
        "Matrix([v*cos(x3)*g_1 + v*sin(x3)*g_2, v**2*cos(x3)**2*g_11 + v**2*sin(x3)**2*g_22"
        " + 2*sin(x3)*cos(x3)*g_12, v*cos(x3)*g_2 - v*sin(x3)*g_1])",
    ),
    "V5": Printed(
        "(4.5), unicycle",
        1182,
        "the relative degree 2 is lost where x3 = arctan((dgamma/dx2) / (dgamma/dx1)): the heading along the "
        "curve's normal (line 1186)",
        "atan(g_2/g_1)",  # the heading x3 where it is lost
    ),
    "V6": Printed(
        "Lemma 4.1.1",
        1170,
        "if sigma satisfies Assumption 1 with r >= 2, Corollary 3.1.2 applies to the unicycle",
        "2",  # r
    ),
    "V7": Printed(
        "Lemma 4.2.1",
        1238,
        "if sigma satisfies Assumption 1 with r >= 3, Corollary 3.1.2 applies to the car",
        "3",
    ),
    "V8": Printed(
        "Lemma 4.3.1",
        1351,
        "if sigma satisfies Assumption 1 with r >= 3, Corollary 3.1.2 applies to the hovercraft",
        "3",
    ),
    "V9": Printed(
        "Section 4.1.1, unicycle zero dynamics",
        1108,
        "the zero dynamics f* on Gamma* (Gamma* = {x in Gamma : x1 cos x3 + x2 sin x3 = 0}, line 1092) in local "
        "coordinates: x3' = v",
        "Matrix([v])",  # x3' on each component of Gamma*
    ),
    "V10": Printed(
        "Section 4.1.2, unicycle Gamma*",
        1139,
        "Gamma* = {x in R^3 : x = (sigma(t), arctan2(sigma'(t))), t in D}",
        "Matrix([phi])",  # the headings over a point of the path
    ),
    "V11": Printed(
        "Section 4.1.2, unicycle flow of f*",
        1139,
        "with ||sigma'|| = 1 the flow of f* is t -> (sigma(vt), arctan(v sigma'(vt))) (arctan of a vector: arctan2)",
        "Matrix([sigma1(v*t), sigma2(v*t), atan2(v*dsigma2(v*t), v*dsigma1(v*t))])",
    ),
    "V12": Printed(
        "Section 4.2.1, car Gamma*",
        1214,
        "Gamma* = {x = (sigma(s), phi(s), arctan((l/v) phi'(s)))}, phi = arctan2(sigma'(s)); with ||sigma'|| = 1, "
        "phi'(s) is precisely the signed curvature of sigma",
        "Matrix([phi, atan(l/v*kappa)])",  # (x3, x4) over a point of the path
    ),
    "V13": Printed(
        "Section 4.2.1, car flow of f*",
        1218,
        "with ||sigma'|| = 1, t -> (sigma(vt), phi_v(t), arctan((l/v) phi_v'(t))), phi_v(t) = arctan2(v sigma'(vt))",
        "Matrix([sigma1(v*t), sigma2(v*t), atan2(v*dsigma2(v*t), v*dsigma1(v*t)),"
        " atan(l/v*Derivative(atan2(v*dsigma2(v*t), v*dsigma1(v*t)), t))])",
    ),
    "V14": Printed(
        "Section 4.3.1, hovercraft Gamma*",
        1335,
        "Gamma* = {x = (sigma(t), arctan2(sigma'(t)) - pi/4, d/dt arctan2(sigma'(t)))}: 'x4 is constrained to be "
        "exactly the signed curvature of sigma' (line 1337)",
        "Matrix([phi - pi/4, kappa])",  # (x3, x4) over a point of the path
    ),
    "V15": Printed(
        "Section 4.3.1, hovercraft flow of f*",
        1337,
        "with ||sigma'|| = 1, f* generates t -> (sigma(vt), arctan2(v sigma'(vt)) - pi/4, d/dt arctan2(v sigma'(t)))",
        "Matrix([sigma1(v*t), sigma2(v*t), atan2(v*dsigma2(v*t), v*dsigma1(v*t)) - pi/4,"
        " Derivative(atan2(v*dsigma2(t), v*dsigma1(t)), t)])",
    ),
    "V16": Printed(
        "(4.14), trailer output",
        1399,
        "Im (dh)_x = Im [[1, 0, 0, L sin x4], [0, 1, 0, -L cos x4]] = R^2 for all x in R^4",
        "Matrix([[1, 0, 0, L*sin(x4)], [0, 1, 0, -L*cos(x4)]])",
    ),
    "V17": Printed(
        "(4.16), trailer ad_f g",
        1407,
        "ad_f g = (v sin x3) d/dx1 + (-v cos x3) d/dx2 + (-(v/L) cos(x3 - x4)) d/dx4",
        "Matrix([v*sin(x3), -v*cos(x3), 0, -v/L*cos(x3 - x4)])",
    ),
    "V18": Printed(
        "(4.17), trailer ad_f^2 g",
        1409,
        "ad_f^2 g = -(v^2/L^2)(sin^2(x3 - x4) + cos^2(x3 - x4)) d/dx4",
        "Matrix([0, 0, 0, -v**2/L**2*(sin(x3 - x4)**2 + cos(x3 - x4)**2)])",
    ),
    "V19": Printed(
        "Section 4.4.2, M1",
        1449,
        "M1 = M1^c since dH1 is full rank for all x in R^4",
        "2",  # the rank of dH1 everywhere
    ),
    "V20": Printed(
        "Section 4.4.4, Corollary 3.3.5",
        1577,
        "we employ Corollary 3.3.5 and check the involutive closure of D = span{g, ad_f g, ad_f^2 g}",
        "2",  # the highest power k of the ad_f^k g in D
    ),
    "V21": Printed(
        "Fig. 4.14",
        1537,
        "'Figure 4.14: The value of L_g L_f^2 h along a uniform gridding of Gamma*'",
        None,
    ),
    "V22": Printed(
        "(4.21), trailer v3 and v4",
        1583,
        "v3 = (-v cos x3) d/dx1 + (-v sin x3) d/dx2 + (-(v/L) sin(x3 - x4)) d/dx4, "
        "v4 = (v^2/L^2)(sin^2(x3 - x4) + cos^2(x3 - x4)) d/dx4, and ad_f^2 g = -v4 (line 1591)",
        "Matrix([[-v*cos(x3), 0], [-v*sin(x3), 0], [0, 0], [-v/L*sin(x3 - x4), v**2/L**2*(sin(x3 - x4)**2"
        " + cos(x3 - x4)**2)]])",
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
