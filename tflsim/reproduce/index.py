"""The thesis index: every displayed equation (3.1)-(3.18), (4.1)-(4.21) and every numbered statement
of Chapters 3 and 4, where it is printed, what it says, the code that implements or checks it and
the claims of ``tflsim reproduce`` that check it; :func:`index_report` adds each entry's verdict,
taken from those claims when the command runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tflsim.reproduce.claims import Claim


@dataclass(frozen=True)
class IndexEntry:
    """One equation or numbered statement.

    Attributes:
      label: ``(3.1)``, ``Theorem 3.1.1`` ... line: where it is printed (1-based line of the thesis text).
      section: the section it is printed in. nature: ``model`` (a system's equations), ``expression`` (a
        formula that can be recomputed), ``statement`` (a result with hypotheses), ``definition``,
        ``proof-step`` or ``text``. says: what it says.
      claims: ids of the claims that check it. code: the code that implements or checks it.
    """

    label: str
    line: int
    section: str
    nature: str
    says: str
    claims: tuple[str, ...] = ()
    code: str = ""


THESIS_INDEX: tuple[IndexEntry, ...] = (
    IndexEntry(
        "Theorem 3.1.1",
        465,
        "3.1",
        "statement",
        "Problem 2 solvable iff exists alpha: R^n->R with Gamma* in {alpha=0} and alpha has uniform"
        " relative degree n-n* over Gamma*",
        ("C3.5.1b", "C3.5.2b"),
        "controllers.analysis.analyze (relative degree over Gamma*)",
    ),
    IndexEntry(
        "(3.1)",
        496,
        "3.1",
        "expression",
        "Coordinate transformation T: x -> (phi(x), lambda_1(x),...,lambda_{n-n*}(x)) giving normal"
        " form (2.5), lambda_i = L_ftilde^{i-1} alpha",
        ("T1", "T2", "T3"),
        "tflsim.reproduce.constructions.normal_form_fields, tflsim.reproduce.flows.compose_flows",
    ),
    IndexEntry(
        "Corollary 3.1.2",
        502,
        "3.1",
        "statement",
        "If a path constraint gamma_k o h has relative degree n-n*, Problem 2 is solved with alpha = gamma_k o h",
        ("C3.1", "C4.2", "C4.4", "C4.6"),
        "controllers.analysis.analyze, controllers.synthesis.derive",
    ),
    IndexEntry(
        "Remark 3.1.1",
        504,
        "3.1",
        "expression",
        "Feedback u* = -L_f^{n-n*} alpha / (L_g L_f^{n-n*-1} alpha) makes Gamma* invariant for (2.1)",
        ("C3.0",),
        "controllers.synthesis.derive, controllers.tfl.TFLController",
    ),
    IndexEntry(
        "Lemma 3.1.3",
        510,
        "3.1",
        "statement",
        "If alpha satisfies Theorem 3.1.1 then on Gamma*: T_x Gamma* + span{g,...,ad_f^{n-n*-1} "
        "g}(x) = R^n (transverse linear controllability)",
        ("C3.5.10", "C3.5.20", "T23", "T7"),
        "controllers.analysis.analyze (transverse controllability rank)",
    ),
    IndexEntry(
        "(3.2)",
        512,
        "3.1",
        "statement",
        "Transverse linear controllability: T_x Gamma* + span{g, ..., ad_f^{n-n*-1} g}(x) = R^n for x in Gamma*",
        ("C3.5.10", "C3.5.20", "C4.13"),
        "controllers.analysis.analyze (transverse controllability rank)",
    ),
    IndexEntry(
        "(3.3)",
        524,
        "3.1",
        "proof-step",
        "Proof step: R^n = T_x Gamma* + (span{dphi_1,...,dphi_{n*}})^perp on Gamma*",
        ("T23",),
        "tflsim.reproduce.constructions.section_3_1_claims (phi_1 by the flow of f*)",
    ),
    IndexEntry(
        "Remark 3.1.2",
        540,
        "3.1",
        "text",
        "Condition (3.2) generalizes transverse linear controllability (from [33],[8], n*=1) to "
        "controlled invariant submanifolds of any dimension",
        (),
        "",
    ),
    IndexEntry(
        "Theorem 3.1.4",
        549,
        "3.1",
        "statement",
        "Problem 1 solvable if (1) transverse linear controllability on Gamma* and (2) "
        "span{g..ad_f^{n-n*-2}g} involutive",
        ("C3.5.1a", "C3.5.2a", "T5", "T6"),
        "controllers.analysis.analyze (rank and involutivity)",
    ),
    IndexEntry(
        "(3.4)",
        562,
        "3.1",
        "expression",
        "s-coordinates map F: s -> flows of g,...,ad_f^{n-n*-1}g composed with flows of "
        "v_{n*},...,v_1 starting at x0 in Gamma*",
        ("C3.5.1b", "C3.5.2b", "T5"),
        "tflsim.reproduce.flows.s_coordinates; tflsim.reproduce.chapter3._flow_invariant (flow of g)",
    ),
    IndexEntry(
        "(3.5)",
        566,
        "3.1",
        "expression",
        "Constructed output alpha(x) = s_{n*+1}(x), the time flowed along ad_f^{n-n*-1} g",
        ("C3.5.1b", "C3.5.2b", "T4", "T5"),
        "tflsim.reproduce.cases.constructed_alpha; tflsim.reproduce.chapter3._flow_invariant",
    ),
    IndexEntry(
        "Remark 3.1.3",
        586,
        "3.1",
        "text",
        "Geometry of Theorem 3.1.4: flow on Gamma*, leave it via ad_f^{n-n*-1}g; remaining fields "
        "span an involutive distribution",
        (),
        "",
    ),
    IndexEntry(
        "Example 3.1.1",
        597,
        "3.1",
        "model",
        "Example: x' = (3, 6x1 + x3, 0) + (0,0,1)u, y = (x1,x2), path y2 = (y1+1)^2; alpha = "
        "x2-(x1+1)^2, u = -k1 alpha - k2 x3",
        ("C3.0", "C3.0b", "C3.1", "C3.2", "C3.3", "C3.4"),
        "controllers.systems.example_3_1_1",
    ),
    IndexEntry(
        "(3.6)",
        599,
        "3.1",
        "model",
        "Example 3.1.1 system: x1' = 3, x2' = 6x1 + x3, x3' = u",
        ("C3.0", "C3.1"),
        "controllers.systems.example_3_1_1",
    ),
    IndexEntry(
        "(3.7)",
        650,
        "3.2",
        "model",
        "LTI single-input system x' = Ax + bu, y = Cx; path ker D, lift Gamma = ker(DC) (line 654) of dimension"
        " n - p + 1 for full-rank C (line 656); Gamma* = the largest (A, b)-invariant subspace in it",
        ("L1", "L3"),
        "controllers.linear.lift, controllers.linear.largest_invariant",
    ),
    IndexEntry(
        "(3.8)",
        662,
        "3.2",
        "model",
        "LTI system with auxiliary output y' = C'x := DCx (path = ker D) for the output stabilization problem;"
        " y' vanishes exactly on the lift Gamma = ker(DC)",
        ("L2",),
        "controllers.linear.lift",
    ),
    IndexEntry(
        "Theorem 3.2.1",
        678,
        "3.2",
        "statement",
        "(Wonham [47, Thm 4.4]) OSP solvable iff V_b(A) is contained in Gamma* + Im[b Ab ... A^{n-1}b]",
        ("L4",),
        "controllers.linear.wonham_condition, controllers.linear.output_feedback",
    ),
    IndexEntry(
        "Corollary 3.2.2",
        684,
        "3.2",
        "statement",
        "OSCP solvable iff R^n = Gamma* + Im[b Ab ... A^{n-1} b]",
        ("L5",),
        "controllers.linear.sum_condition, controllers.linear.output_feedback",
    ),
    IndexEntry(
        "(3.9)",
        686,
        "3.2",
        "statement",
        "R^n = Gamma* + Im[b, Ab, ..., A^{n-1} b] (condition for OSCP)",
        ("L5",),
        "controllers.linear.sum_condition",
    ),
    IndexEntry(
        "Lemma 3.2.3",
        692,
        "3.2",
        "statement",
        "Condition (3.9) is equivalent to the direct sum R^n = Gamma* (+) Im[b, Ab, ..., A^{n-n*-1} b] (3.10)",
        ("L6", "L11", "L12"),
        "controllers.linear.sum_condition, controllers.linear.direct_sum_condition",
    ),
    IndexEntry(
        "(3.10)",
        694,
        "3.2",
        "statement",
        "R^n = Gamma* direct-sum Im[b, Ab, ..., A^{n-n*-1} b] (LTI transverse linear controllability; (3.2)"
        " reduces to it by ad_f^k g = (-1)^k A^k b, lines 698-700)",
        ("L6", "L7", "L8", "L9"),
        "controllers.linear.direct_sum_condition, controllers.lie.ad",
    ),
    IndexEntry(
        "Corollary 3.2.4",
        702,
        "3.2",
        "statement",
        "OSCP is solvable iff the LTI system is transverse linearly controllable",
        ("L10",),
        "controllers.linear.output_feedback vs (3.2) from controllers.lie.ad",
    ),
    IndexEntry(
        "(3.11)",
        724,
        "3.2",
        "proof-step",
        "Proof step of Lemma 3.2.3: Im[b ... A^{n-n*-1} b] intersect Gamma* = 0",
        ("L11",),
        "tflsim.reproduce.linear_case.outcomes",
    ),
    IndexEntry(
        "Lemma 3.2.5",
        738,
        "3.2",
        "statement",
        "Problem 2 is solvable iff LTI system (3.7) is transversally linearly controllable",
        ("L13", "L14"),
        "controllers.linear.transverse_feedback vs (3.2) from controllers.lie.ad",
    ),
    IndexEntry(
        "Corollary 3.2.6",
        752,
        "3.2",
        "statement",
        "In the LTI case, Problem 2 is equivalent to OSCP",
        ("L15",),
        "controllers.linear.transverse_feedback vs controllers.linear.output_feedback",
    ),
    IndexEntry(
        "Theorem 3.3.1",
        758,
        "3.3",
        "statement",
        "Problem 3 (local) solvable iff exists alpha near x0 in Gamma* with Gamma* cap U0 in "
        "{alpha=0} and relative degree n-n* at x0",
        ("T8",),
        "tflsim.reproduce.conditions.condition_claims (T^0 = (lambda^0, xi^0) at x0)",
    ),
    IndexEntry(
        "Lemma 3.3.2",
        779,
        "3.3",
        "statement",
        "If alpha satisfies Theorem 3.3.1 then T_x Gamma* + span{g,...,ad_f^{n-n*-1}g}(x0) = R^n",
        ("T9",),
        "tflsim.reproduce.conditions.condition_claims (rank at x0)",
    ),
    IndexEntry(
        "(3.12)",
        787,
        "3.3",
        "definition",
        "Distribution D = span{g, ..., ad_f^{m-n*-2} g}",
        ("C4.14", "T10"),
        "controllers.analysis.analyze (D and its involutive closure)",
    ),
    IndexEntry(
        "Theorem 3.3.3",
        791,
        "3.3",
        "statement",
        "If inv(D) regular at x0: Problem 3 solvable iff transverse lin. controllability at x0 and "
        "ad_f^{m-n*-1}g(x0) not in inv(D)(x0)",
        ("T11", "T12", "T13", "T14"),
        "tflsim.reproduce.conditions.condition_claims; controllers.analysis.involutive_closure",
    ),
    IndexEntry(
        "Corollary 3.3.4",
        838,
        "3.3",
        "statement",
        "If inv D has constant dim on Gamma*, TLC and ad_f^{n-n*-1}g not in inv D on Gamma*, then "
        "local normal forms (2.5) cover Gamma*",
        ("T15",),
        "tflsim.reproduce.conditions.condition_claims; controllers.analysis.involutive_closure",
    ),
    IndexEntry(
        "Corollary 3.3.5",
        845,
        "3.3",
        "statement",
        "If dim(inv D)(x0) = n for any x0 in Gamma*, then Problems 2 and 3 are unsolvable",
        ("C4.14", "T16"),
        "controllers.analysis.analyze (involutive closure rank)",
    ),
    IndexEntry(
        "Lemma 3.4.1",
        863,
        "3.4",
        "statement",
        "For y = x, D = S^1: Banaszuk-Hauser global conditions (a),(b) hold iff the conditions of Theorem 3.1.1 hold",
        ("T17", "T18"),
        "tflsim.reproduce.conditions.condition_claims (unicycle on the unit circle, y = x; other n* = 1 systems)",
    ),
    IndexEntry(
        "Lemma 3.4.2",
        876,
        "3.4",
        "statement",
        "Banaszuk-Hauser local conditions (a),(b) (n*=1) hold iff the conditions of Corollary 3.3.4 hold",
        ("T19",),
        "tflsim.reproduce.conditions.condition_claims",
    ),
    IndexEntry(
        "(3.13)",
        888,
        "3.4",
        "model",
        "Banaszuk-Hauser normal form: z' = 1 + f1(z,xi) + g0(z,xi) v, xi chain xi_i' = xi_{i+1}, xi_{n-1}' = v",
        ("T20",),
        "tflsim.reproduce.conditions.condition_claims (unicycle on the unit circle, Example 3.5.1)",
    ),
    IndexEntry(
        "(3.14)",
        913,
        "3.5.1",
        "model",
        "SISO system x' = f(x) + g(x)u with output y' = gamma o h(x) (case p = 2)",
        ("T21", "T22"),
        "controllers.analysis.analyze (relative degree of gamma o h vs n - n*)",
    ),
    IndexEntry(
        "Example 3.5.1",
        921,
        "3.5.1",
        "model",
        "Counterexample: x1' = x3 + x1 u, x2' = 1, x3' = u, path x1 = 0; no rel. degree, but alpha "
        "= -x1 e^{-x3} has rel. degree 2",
        ("C3.5.10", "C3.5.1a", "C3.5.1b", "F16"),
        "controllers.systems.example_3_5_1",
    ),
    IndexEntry(
        "(3.15)",
        923,
        "3.5.1",
        "model",
        "Example 3.5.1 system: x1' = x3 + x1 u, x2' = 1, x3' = u, y = (x1, x2)",
        ("C3.5.10", "F16"),
        "controllers.systems.example_3_5_1",
    ),
    IndexEntry(
        "(3.16)",
        931,
        "3.5.1",
        "model",
        "SISO version y' = x1 of Example 3.5.1",
        ("F16",),
        "controllers.systems.example_3_5_1",
    ),
    IndexEntry(
        "Example 3.5.2",
        991,
        "3.5.2",
        "model",
        "Counterexample p=3: (3.17) with x4' = x1 + x4 u, path x1 = x4 = 0; alpha = x4 e^{-x3} has relative degree 3",
        ("C3.5.20", "C3.5.2a", "C3.5.2b", "F8", "F17"),
        "controllers.systems.example_3_5_2",
    ),
    IndexEntry(
        "(3.17)",
        993,
        "3.5.2",
        "model",
        "Example 3.5.2 system: x1' = x3 + x1 u, x2' = 1, x3' = u, x4' = x1 + x4 u, y = (x1, x2, x4)",
        ("C3.5.20", "F8"),
        "controllers.systems.example_3_5_2",
    ),
    IndexEntry(
        "(3.18)",
        1001,
        "3.5.2",
        "model",
        "SIMO version of (3.17) with outputs y' = (x1, x4)",
        ("F17",),
        "controllers.systems.example_3_5_2",
    ),
    IndexEntry(
        "(4.1)",
        1071,
        "4.1.1",
        "model",
        "Kinematic unicycle: x1' = v cos x3, x2' = v sin x3, x3' = u; circular path of radius 1",
        ("C4.1", "C4.2", "C4.3", "F3"),
        "models/unicycle.py (twin and MJCF)",
    ),
    IndexEntry(
        "Remark 4.1.1",
        1112,
        "4.1.1",
        "text",
        "Velocity control not used to stabilize Gamma*; it is a free degree of freedom for the "
        "dynamic task along the path",
        (),
        "",
    ),
    IndexEntry(
        "(4.2)",
        1129,
        "4.1.1",
        "expression",
        "Unicycle s-coordinate map F(s) = Phi^g_s3 o Phi^(ad_f g)_s2 o Phi^X_s1 (x0) = (v cos s1 s2 + cos s1, "
        "v sin s1 s2 + sin s1, s3 + s1 + pi/2), span{X} = T Gamma* (line 1121), x0 = (1, 0, pi/2)",
        ("V1", "V2"),
        "tflsim.reproduce.unicycle_formulas (ODE residuals of F, T Gamma* = ker dH)",
    ),
    IndexEntry(
        "(4.3)",
        1133,
        "4.1.1",
        "expression",
        "Unicycle alpha(x) = s2(x) = (sqrt(x1^2 + x2^2) - 1)/v, from inverting (4.2)",
        ("V3",),
        "tflsim.reproduce.flows.compose_flows (F by numeric flows), tflsim.reproduce.unicycle_formulas",
    ),
    IndexEntry(
        "(4.4)",
        1166,
        "4.1.2",
        "model",
        "Kinematic unicycle (same as (4.1)) with arbitrary parametrized path sigma",
        ("C4.1", "C4.2"),
        "models/unicycle.py",
    ),
    IndexEntry(
        "Lemma 4.1.1",
        1170,
        "4.1.2",
        "statement",
        "If sigma in (4.4) satisfies Assumption 1 with r >= 2, Corollary 3.1.2 applies to the unicycle (its "
        "proof prints alpha' and alpha'', line 1178)",
        ("C4.2", "V6", "V4"),
        "controllers.synthesis.derive, tflsim.reproduce.gamma_star.lemma_claim",
    ),
    IndexEntry(
        "(4.5)",
        1182,
        "4.1.2",
        "expression",
        "Unicycle loses relative degree 2 where x3 = arctan((dgamma/dx2)/(dgamma/dx1)) (heading along curve normal)",
        ("V5",),
        "controllers.synthesis.derive (L_g L_f alpha)",
    ),
    IndexEntry(
        "(4.6)",
        1199,
        "4.2",
        "model",
        "Kinematic car: x1' = v cos x3, x2' = v sin x3, x3' = (v/l) tan x4, x4' = u",
        ("C4.4", "C4.5", "F4", "F5", "F11", "F12"),
        "models/car.py (twin and MJCF)",
    ),
    IndexEntry(
        "Lemma 4.2.1",
        1238,
        "4.2.1",
        "statement",
        "If sigma in (4.6) satisfies Assumption 1 with r >= 3, Corollary 3.1.2 applies to the car system",
        ("C4.4", "V7"),
        "controllers.synthesis.derive, tflsim.reproduce.gamma_star.lemma_claim",
    ),
    IndexEntry(
        "(4.7)",
        1244,
        "4.2.1",
        "expression",
        "Car loses relative degree 3 where (-(v^2/l) gamma_x1 sin x3 + (v^2/l) gamma_x2 cos x3) sec^2 x4 = 0",
        ("C4.4", "F11"),
        "controllers.synthesis.derive (L_g L_f^2 alpha)",
    ),
    IndexEntry(
        "(4.8)",
        1263,
        "4.2.2",
        "definition",
        "4th-order spline path sigma(lambda) = (lambda, sum_i sum_{j=0..4} a_j^i (lambda-K_i)^j "
        "times window [K_i,K_{i+1}))",
        ("F13",),
        "paths.graph.GraphSpline",
    ),
    IndexEntry(
        "(4.9)",
        1279,
        "4.2.2",
        "expression",
        "Spline lift Gamma = union_i {x in (K_i,K_{i+1}) x R^3 : x2 - sum_{j=1..4} a_j^i (x1-K_i)^j"
        " = 0} (j starts at 1 here)",
        ("F13",),
        "paths.graph.GraphSpline (implicit graph form)",
    ),
    IndexEntry(
        "(4.10)",
        1299,
        "4.3",
        "model",
        "Full hovercraft / underactuated ship model (6 states, inputs u1,u2,u3) from [39]",
        ("F19", "F14", "F7"),
        "models.hovercraft.vessel_model",
    ),
    IndexEntry(
        "(4.11)",
        1325,
        "4.3",
        "model",
        "Simplified hovercraft: x1' = v cos x3 - v sin x3, x2' = v sin x3 + v cos x3, x3' = x4, x4' = u",
        ("C4.6", "C4.7", "F6", "F14"),
        "models/hovercraft.py (twin and MJCF)",
    ),
    IndexEntry(
        "Lemma 4.3.1",
        1351,
        "4.3.1",
        "statement",
        "If sigma in (4.11) satisfies Assumption 1 with r >= 3, Corollary 3.1.2 applies to the hovercraft",
        ("C4.6", "V8"),
        "controllers.synthesis.derive, tflsim.reproduce.gamma_star.lemma_claim",
    ),
    IndexEntry(
        "(4.12)",
        1359,
        "4.3.1",
        "expression",
        "Hovercraft loses relative degree 3 where gamma_x2 (cos x3 - sin x3) - gamma_x1 (sin x3 + cos x3) = 0",
        ("C4.6",),
        "controllers.synthesis.derive (L_g L_f^2 alpha)",
    ),
    IndexEntry(
        "(4.13)",
        1378,
        "4.4",
        "model",
        "Standard 1-trailer: x1' = v cos x3, x2' = v sin x3, x3' = u, x4' = (v/L) sin(x4 - x5)",
        ("F1", "C4.8"),
        "models/trailer.py (twin and MJCF)",
    ),
    IndexEntry(
        "(4.14)",
        1399,
        "4.4.1",
        "expression",
        "Trailer output y = (x1 - L cos x4, x2 - L sin x4): Im dh = Im [[1,0,0,L sin x4],[0,1,0,-L cos x4]] = R^2",
        ("V16",),
        "models/trailer.py output h (its Jacobian)",
    ),
    IndexEntry(
        "(4.15)",
        1403,
        "4.4.1",
        "expression",
        "Trailer lift for sinusoid: Gamma = {x2 - L sin x4 - 100 cos((x1 - L cos x4)/100) = 0}",
        ("F9", "C4.12"),
        "models/trailer.py output h",
    ),
    IndexEntry(
        "(4.16)",
        1407,
        "4.4.1",
        "expression",
        "Trailer ad_f g = (v sin x3, -v cos x3, 0, -(v/L) cos(x3 - x4))",
        ("V17",),
        "controllers.lie.bracket",
    ),
    IndexEntry(
        "(4.17)",
        1409,
        "4.4.1",
        "expression",
        "Trailer ad_f^2 g = -(v^2/L^2)(sin^2(x3-x4) + cos^2(x3-x4)) d/dx4 = -(v^2/L^2) d/dx4",
        ("V18",),
        "controllers.lie.ad",
    ),
    IndexEntry(
        "(4.18)",
        1451,
        "4.4.2",
        "expression",
        "Zero dynamics algorithm step: M2 = {x in M1^c : <dH1, f> + <dH1, g> u = 0}",
        ("C4.9", "C4.10", "V19"),
        "controllers.analysis.zero_dynamics",
    ),
    IndexEntry(
        "Remark 4.4.1",
        1492,
        "4.4.2",
        "statement",
        "Gridding map is isometric; fields v_hat_i are continuous, M is attractive for them, and their flows commute",
        ("V23", "V24"),
        "tflsim.reproduce.gridding.remark_4_4_1_claims (the fields of lines 1473-1482 on the trailer's M1)",
    ),
    IndexEntry(
        "(4.19)",
        1496,
        "4.4.2",
        "expression",
        "Sum of squares G(x) = sum_{i=0..2} (L_f^i H0(x))^2 minimized to find x0 on Gamma*",
        ("C4.8",),
        "controllers.analysis.project_onto_zero_set",
    ),
    IndexEntry(
        "Remark 4.4.2",
        1548,
        "4.4.3",
        "text",
        "Trailer path constraint lacks uniform relative degree, yet Corollary 3.1.2 controller "
        "works numerically since L_g L_f(gamma o h) is small",
        ("C4.15",),
        "tflsim.runs.simulation.simulate (relative_degree=3)",
    ),
    IndexEntry(
        "(4.20)",
        1573,
        "4.4.4",
        "expression",
        "Trailer [g, ad_f g] = (v cos x3, v sin x3, 0, (v/L) sin(x3 - x4)); not in span of "
        "(4.16),(4.17), so not involutive",
        ("F2",),
        "controllers.lie.bracket",
    ),
    IndexEntry(
        "(4.21)",
        1579,
        "4.4.4",
        "expression",
        "Trailer involutive closure inv D = span{g, ad_f g, v3, v4} (= R^4, so Problems 2 and 3 unsolvable)",
        ("C4.14", "V22", "V20"),
        "controllers.analysis.analyze (involutive closure)",
    ),
)

_UNCHECKED = {
    "definition": "definition: nothing to check",
    "text": "text: nothing to check",
    "proof-step": "proof step: not checked",
}


def entry_verdict(entry: IndexEntry, verdicts: dict[str, str]) -> str:
    """The entry's verdict from its claims' ``verdicts`` (id -> verdict of this run)."""
    if not entry.claims:
        return _UNCHECKED.get(entry.nature, "not checked")
    if any(c not in verdicts for c in entry.claims):
        return "not run (" + ", ".join(c for c in entry.claims if c not in verdicts) + ")"
    differ = [c for c in entry.claims if verdicts[c] == "differs"]
    if differ:
        return "differs (" + ", ".join(differ) + ")"
    if all(verdicts[c] == "text" for c in entry.claims):
        return "text"
    # A general result is checked on the systems its claims apply it to, not proved.
    return "holds on its examples" if entry.nature == "statement" else "reproduced"


def index_report(claims: Sequence[Claim], *, source: str) -> str:
    """docs/reproduction/thesis-index.md: one row per index entry, in the thesis's order."""
    verdicts = {c.id: c.verdict for c in claims}
    rows = [(e, entry_verdict(e, verdicts)) for e in THESIS_INDEX]
    unchecked = sum(v.startswith("not checked") for _, v in rows)
    lines = [
        "# Index of Chapters 3 and 4",
        "",
        f"Written by `tflsim reproduce` ({source}). Every displayed equation (3.1)-(3.18), (4.1)-(4.21) and "
        "every numbered statement of Chapters 3 and 4, with the line of the thesis text where it is printed, the "
        "code that implements or checks it, the claims of [REPRODUCTION.md](REPRODUCTION.md) that check it and "
        "the verdict they come to in this run.",
        "",
        f"{len(rows)} entries; {unchecked} not checked yet.",
        "",
        "| entry | line | section | says | code | claims | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for entry, verdict in rows:
        cells = (
            entry.label,
            str(entry.line),
            entry.section,
            entry.says,
            f"`{entry.code}`" if entry.code else "",
            ", ".join(entry.claims),
            verdict,
        )
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines.append("")
    return "\n".join(lines)
