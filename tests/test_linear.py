"""controllers.linear (thesis Section 3.2) against hand-worked values and independent computations.

Hand-worked "chain": x1' = x2, x2' = x1 + u, x3' = x1 - x3, y = (x1, x3), path y1 = 0 (D = [1, 0]).
- Gamma = ker(DC) = {x1 = 0} = span{e2, e3}.
- V* algorithm: V1 = {x in Gamma : Ax in Gamma + Im b = span{e2, e3}}, Ax = (x2, x1, x1 - x3), so x2 = 0:
  V1 = span{e3}; A e3 = -e3 stays in V1, so Gamma* = span{e3}, n* = 1, and F = 0 is a friend.
- Krylov: b = e2, Ab = e1, A^2 b = (0, 1, 1): rank 3, so (3.9) holds; [e3 | e2, e1] is a basis: (3.10) holds
  with n - n* = 2 columns, not with 3 (A^2 b = e2 + e3 meets Gamma*).
- c must vanish on e3 and b = e2: c = e1 (alpha = x1), c A b = 1: relative degree 2. cA = (0, 1, 0),
  cA^2 = (1, 0, 0); poles -1, -2: p(s) = s^2 + 3 s + 2, c p(A) = (3, 3, 0), F = -(3, 3, 0); then
  x1'' = x1 + u = -2 x1 - 3 x1'.
"""

import numpy as np
import pytest
from scipy.linalg import expm

from controllers import linear

E = np.eye(3)
CHAIN = (np.array([[0.0, 1, 0], [1, 0, 0], [1, 0, -1]]), E[1], E[[0, 2]], np.array([[1.0, 0]]))


def same_subspace(U: np.ndarray, V: np.ndarray) -> bool:
    return U.shape[1] == V.shape[1] == linear.span_sum(U, V).shape[1]


def random_system(rng: np.random.Generator):
    """An integer system, half of the time with an uncontrollable block; C and D full rank (as in the thesis)."""
    while True:
        n = int(rng.integers(2, 6))
        p = int(rng.integers(2, min(n, 3) + 1))
        A = rng.integers(-2, 3, (n, n)).astype(float)
        if rng.random() < 0.5:
            d = int(rng.integers(1, n))
            A[d:, :d] = 0
            b = np.concatenate([rng.integers(-2, 3, d), np.zeros(n - d)])
        else:
            b = rng.integers(-2, 3, n).astype(float)
        C, D = rng.integers(-2, 3, (p, n)).astype(float), rng.integers(-2, 3, (p - 1, p)).astype(float)
        if np.linalg.matrix_rank(C) == p and np.linalg.matrix_rank(D) == p - 1:
            return A, b, C, D


def output_nulling_states(A, b, C_path, *, order: int) -> np.ndarray:
    """Brute force Gamma*: the x0 for which some inputs u_0 .. u_(order-1) make y' and its first ``order``
    derivatives zero at t = 0 (y'^(j) = C'A^j x0 + sum_i C'A^(j-1-i) b u_i), the projection onto x0 of the
    kernel of one block-Toeplitz matrix."""
    n, q = A.shape[0], C_path.shape[0]
    M = np.zeros(((order + 1) * q, n + order))
    for j in range(order + 1):
        M[j * q : (j + 1) * q, :n] = C_path @ np.linalg.matrix_power(A, j)
        for i in range(j):
            M[j * q : (j + 1) * q, n + i] = C_path @ np.linalg.matrix_power(A, j - 1 - i) @ b
    return linear.column_space(linear.kernel(M)[:n])


def test_the_hand_worked_chain():
    A, b, C, D = CHAIN
    gamma = linear.lift(C, D)
    assert same_subspace(gamma, E[:, 1:])
    star = linear.largest_invariant(A, b, gamma)
    assert same_subspace(star, E[:, [2]])
    assert np.allclose(linear.friend(A, b, star), 0)
    assert np.allclose(linear.krylov(A, b, columns=3), np.column_stack([E[1], E[0], [0, 1, 1]]))
    assert linear.sum_condition(A, b, star, columns=3)
    assert linear.direct_sum_condition(A, b, star, columns=2)
    assert not linear.direct_sum_condition(A, b, star, columns=3)
    assert not linear.sum_condition(A, b, star, columns=1)
    solution = linear.transverse_feedback(A, b, star, poles=[-1, -2])
    assert solution.relative_degree == 2
    assert np.allclose(solution.c, E[0]) and np.allclose(solution.F, [-3, -3, 0])
    ok, spectrum = linear.stabilizes(A + np.outer(b, solution.F), star, poles=[-1, -2])
    assert ok and np.allclose(sorted(spectrum.real), [-2, -1])


def test_the_integrator_chain_has_gamma_star_zero():
    """x1' = x2, x2' = x3, x3' = u, path x1 = 0: V1 = {x1 = x2 = 0}, then A e3 = e2 leaves it: V* = 0, n* = 0,
    and (3.10) is plain controllability; alpha = x1 has relative degree 3."""
    A, b = np.diag([1.0, 1.0], 1), E[2]
    star = linear.largest_invariant(A, b, linear.lift(np.eye(3)[:2], np.array([[1.0, 0]])))
    assert star.shape == (3, 0)
    assert linear.direct_sum_condition(A, b, star, columns=3)
    assert np.allclose(np.abs(linear.transverse_output(A, b, star)), E[0])


@pytest.mark.parametrize(("fixed", "osp"), [(-1.0, True), (1.0, False)])
def test_a_fixed_mode_decides_output_stabilizability(fixed, osp):
    """A = [[1, 1], [0, fixed]], b = e1, path y2 = 0: Gamma* = span{e1} = Im b, the quotient mode is fixed."""
    A, b = np.array([[1.0, 1], [0, fixed]]), np.array([1.0, 0])
    star = linear.largest_invariant(A, b, linear.lift(np.eye(2), np.array([[0.0, 1]])))
    assert same_subspace(star, np.eye(2)[:, [0]])
    assert np.allclose(linear.fixed_modes(A, b, star), [fixed])
    assert linear.wonham_condition(A, b, star, columns=2) is osp
    assert not linear.sum_condition(A, b, star, columns=2)
    assert linear.transverse_output(A, b, star) is None
    F = linear.output_feedback(A, b, star, poles=[-3.0])
    assert linear.is_good(linear.observable_spectrum(np.array([[0.0, 1]]), A + np.outer(b, F))) is osp


def test_bad_subspace_and_place():
    A = np.diag([-1.0, 2.0, 3.0]) + np.diag([1.0, 1.0], 1)
    assert same_subspace(linear.bad_subspace(A), linear.kernel((A - 2 * np.eye(3)) @ (A - 3 * np.eye(3))))
    b = np.array([0.0, 0, 1])
    F = linear.place(A, b, [-1, -2, -3 + 0j])
    assert linear.same_spectrum(np.linalg.eigvals(A + np.outer(b, F)), [-1, -2, -3])


@pytest.mark.parametrize("seed", range(60))
def test_gamma_star_against_brute_force_and_maximality(seed):
    rng = np.random.default_rng(seed)
    A, b, C, D = random_system(rng)
    C_path = D @ C
    star = linear.largest_invariant(A, b, linear.lift(C, D))
    assert same_subspace(star, output_nulling_states(A, b, C_path, order=A.shape[0]))
    assert np.allclose(C_path @ star, 0)
    F0 = linear.friend(A, b, star)  # (A, b)-invariant: it has a friend
    assert linear.invariant(A + np.outer(b, F0), star)
    for _ in range(5):  # any (A + bF)-invariant subspace in ker C' is (A, b)-invariant: inside the largest one
        unobservable = linear.unobservable_subspace(C_path, A + np.outer(b, rng.normal(0, 3, A.shape[0])))
        assert linear.contains(star, unobservable, tolerance=1e-6)


@pytest.mark.parametrize("seed", range(60))
def test_lemma_3_2_3_and_the_constructions_agree(seed):
    rng = np.random.default_rng(seed)
    A, b, C, D = random_system(rng)
    n = A.shape[0]
    star = linear.largest_invariant(A, b, linear.lift(C, D))
    r = n - star.shape[1]
    holds = linear.sum_condition(A, b, star, columns=n)
    assert holds == linear.direct_sum_condition(A, b, star, columns=r)
    poles = -np.arange(1.0, r + 1) - 0.3
    solution = linear.transverse_feedback(A, b, star, poles=poles)
    assert (solution is not None) == holds
    F = linear.output_feedback(A, b, star, poles=poles)
    assert linear.same_spectrum(linear.observable_spectrum(D @ C, A + np.outer(b, F)), poles) == holds
    if solution is not None:
        closed = A + np.outer(b, solution.F)
        assert linear.stabilizes(closed, star, poles=poles)[0]
        # Simulated: the distance to Gamma* (coordinates off^T x) follows the quotient map, whatever the motion
        # along Gamma* does, and that map contracts (poles -1.3, -2.3, ...).
        off = linear.complement(star)
        quotient = linear.induced_map(closed, star)
        start = rng.normal(size=n)
        state = expm(closed * 2.0) @ start
        predicted = expm(quotient * 2.0) @ off.T @ start
        assert np.linalg.norm(off.T @ state - predicted) <= 1e-8 * max(1.0, np.linalg.norm(state))
        assert np.linalg.norm(expm(quotient * 30.0), 2) < 1e-6


def test_the_reproduction_item():
    import tflsim.reproduce.linear_case as linear_case

    item = linear_case.linear_case(reduced=True)
    assert item.name == "linear-case"
    assert [c.id for c in item.claims] == [f"L{k}" for k in range(1, 16)]
    assert {c.verdict for c in item.claims} == {"reproduced"}
    assert 0 < item.numbers["sum_holds"] < item.numbers["systems"]
    assert item.numbers["chain_final_distance"] < 1e-2
