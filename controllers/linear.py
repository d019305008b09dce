"""The Chapter 3 analysis for LTI systems (thesis Section 3.2): ``x' = A x + b u``, ``y = C x``, path ``ker D``.

Shapes: ``A`` (n, n), ``b`` (n,), ``C`` (p, n), ``D`` (p - 1, p). A *subspace* is an (n, k) array whose
columns are an orthonormal basis (k = its dimension; (n, 0) is the zero subspace). Ranks count the singular
values above ``tolerance`` times the largest one (and above ``tolerance`` itself), so ``tolerance`` is relative.

- :func:`lift` is the lift of the path, Gamma = ker(DC); :func:`largest_invariant` is Gamma*, the largest
  (A, b)-invariant subspace in a kernel (the V* algorithm); :func:`krylov` is ``[b, Ab, ..., A^(k-1) b]``.
- :func:`wonham_condition` is Theorem 3.2.1's output-stabilizability test, :func:`sum_condition` (3.9) and
  :func:`direct_sum_condition` (3.10), each with the number of Krylov columns as an argument.
- Constructive answers: :func:`output_feedback` (a friend of Gamma* plus pole placement on the quotient, for
  OSP and OSCP) and :func:`transverse_feedback` (Problem 2: an output ``alpha = c x`` vanishing on Gamma*
  with relative degree ``n - n*``, its poles placed). :func:`observable_spectrum` and :func:`induced_map`
  verify what a feedback achieves without trusting how it was built.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def _rank_cut(singular: np.ndarray, tolerance: float) -> int:
    if singular.size == 0:
        return 0
    return int(np.sum(singular > tolerance * max(1.0, float(singular[0]))))


def column_space(M: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """An orthonormal basis (n, k) of the span of the columns of ``M`` (n, m)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.shape[1] == 0:
        return np.zeros((M.shape[0], 0))
    u, s, _ = np.linalg.svd(M, full_matrices=False)
    return u[:, : _rank_cut(s, tolerance)]


def kernel(M: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """An orthonormal basis (m, k) of ``{v : M v = 0}`` for ``M`` (rows, m)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.shape[0] == 0:
        return np.eye(M.shape[1])
    _, s, vt = np.linalg.svd(M, full_matrices=True)
    return vt[_rank_cut(s, tolerance) :].T


def complement(V: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """An orthonormal basis of the orthogonal complement of the subspace ``V`` (n, k): (n, n - k)."""
    return kernel(V.T, tolerance=tolerance) if V.shape[1] else np.eye(V.shape[0])


def span_sum(*subspaces: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """The subspace ``V_1 + V_2 + ...`` (each (n, k_i))."""
    return column_space(np.hstack(subspaces), tolerance=tolerance)


def contains(outer: np.ndarray, inner: np.ndarray, *, tolerance: float = 1e-9) -> bool:
    """Whether every column of ``inner`` (n, m) lies in the subspace ``outer`` (residual below ``tolerance``
    times the column's norm)."""
    if inner.shape[1] == 0:
        return True
    residual = inner - outer @ (outer.T @ inner)
    return bool(np.all(np.linalg.norm(residual, axis=0) <= tolerance * np.maximum(1.0, np.linalg.norm(inner, axis=0))))


def krylov(A: np.ndarray, b: np.ndarray, *, columns: int) -> np.ndarray:
    """``[b, Ab, ..., A^(columns-1) b]``: shape (n, columns); (n, 0) for ``columns <= 0``."""
    out = [np.asarray(b, dtype=float).reshape(-1)]
    for _ in range(columns - 1):
        out.append(A @ out[-1])
    return np.column_stack(out[:columns]) if columns > 0 else np.zeros((len(out[0]), 0))


def lift(C: np.ndarray, D: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """Gamma = ker(DC): the states whose output lies on the path ker D (n, n - rank DC)."""
    return kernel(np.asarray(D, dtype=float) @ np.asarray(C, dtype=float), tolerance=tolerance)


def largest_invariant(A: np.ndarray, b: np.ndarray, K: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """Gamma* = V*, the largest (A, b)-invariant subspace in the subspace ``K`` (n, k): the V* algorithm
    ``V_0 = K``, ``V_(j+1) = K cap A^-1 (V_j + Im b)``, which stops growing smaller within n steps."""
    n = A.shape[0]
    b = np.asarray(b, dtype=float).reshape(n, 1)
    annihilate_K = complement(K, tolerance=tolerance).T  # rows: K = their kernel
    V = K
    for _ in range(n + 1):
        target = complement(span_sum(V, b, tolerance=tolerance), tolerance=tolerance).T  # rows vanishing on V + b
        W = kernel(np.vstack([annihilate_K, target @ A]), tolerance=tolerance)
        if W.shape[1] == V.shape[1]:
            return W
        V = W
    return V


def friend(A: np.ndarray, b: np.ndarray, V: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """A friend ``F`` (n,) of the (A, b)-invariant subspace ``V``: ``(A + b F) V`` in ``V``, ``F = 0`` on V's
    orthogonal complement. Raises ``ValueError`` when V is not (A, b)-invariant."""
    n = A.shape[0]
    if V.shape[1] == 0:
        return np.zeros(n)
    b = np.asarray(b, dtype=float).reshape(-1)
    # A v_i = V w_i + b beta_i; F v_i = -beta_i.
    coefficients = np.linalg.lstsq(np.column_stack([V, b]), A @ V, rcond=None)[0]
    F = -coefficients[-1] @ V.T
    if not contains(V, (A + np.outer(b, F)) @ V, tolerance=np.sqrt(tolerance)):
        raise ValueError("the subspace is not (A, b)-invariant: it has no friend")
    return F


def induced_map(M: np.ndarray, V: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """The map M induces on R^n / V, in the coordinates of V's orthogonal complement Q: ``Q^T M Q``
    ((n - k), (n - k)); meaningful when ``M V`` is in ``V``."""
    Q = complement(V, tolerance=tolerance)
    return Q.T @ M @ Q


def unobservable_subspace(C: np.ndarray, A: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """The largest A-invariant subspace in ker C: ker [C; CA; ...; CA^(n-1)]."""
    rows, block = [], np.atleast_2d(np.asarray(C, dtype=float))
    for _ in range(A.shape[0]):
        rows.append(block)
        block = block @ A
    return kernel(np.vstack(rows), tolerance=tolerance)


def observable_spectrum(C: np.ndarray, A: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """The eigenvalues of A seen at the output ``C x``: those of A on R^n / (unobservable subspace)."""
    return np.linalg.eigvals(induced_map(A, unobservable_subspace(C, A, tolerance=tolerance), tolerance=tolerance))


def bad_subspace(A: np.ndarray, *, margin: float = 1e-9) -> np.ndarray:
    """V_b(A): the spectral subspace of the "bad" eigenvalues, Re(lambda) >= -margin (the "good" region is the
    open half plane Re < -margin), from an ordered real Schur form (n, k)."""
    from scipy.linalg import schur

    _, Z, count = schur(np.asarray(A, dtype=float), output="real", sort=lambda re, im: re >= -margin)
    return Z[:, :count]


def is_good(eigenvalues: np.ndarray, *, margin: float = 1e-9) -> bool:
    """Whether every eigenvalue lies in the good region Re < -margin (see :func:`bad_subspace`)."""
    return bool(np.all(np.real(eigenvalues) < -margin))


def wonham_condition(
    A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, columns: int, margin: float = 1e-9, tolerance: float = 1e-9
) -> bool:
    """Theorem 3.2.1: V_b(A) in Gamma* + Im[b, ..., A^(columns-1) b] (the thesis prints ``columns = n``)."""
    reachable = span_sum(gamma_star, krylov(A, b, columns=columns), tolerance=tolerance)
    return contains(reachable, bad_subspace(A, margin=margin), tolerance=np.sqrt(tolerance))


def sum_condition(
    A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, columns: int, tolerance: float = 1e-9
) -> bool:
    """(3.9): R^n = Gamma* + Im[b, ..., A^(columns-1) b] (the thesis prints ``columns = n``)."""
    return span_sum(gamma_star, krylov(A, b, columns=columns), tolerance=tolerance).shape[1] == A.shape[0]


def direct_sum_condition(
    A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, columns: int, tolerance: float = 1e-9
) -> bool:
    """(3.10): R^n = Gamma* (+) Im[b, ..., A^(columns-1) b], a direct sum: the two spans add up to R^n and
    their dimensions add up to n (the thesis prints ``columns = n - n*``)."""
    image = column_space(krylov(A, b, columns=columns), tolerance=tolerance)
    total = span_sum(gamma_star, image, tolerance=tolerance).shape[1]
    return total == A.shape[0] and gamma_star.shape[1] + image.shape[1] == A.shape[0]


def characteristic_matrix(A: np.ndarray, poles: Sequence[complex]) -> np.ndarray:
    """p(A) (n, n) for the monic polynomial p whose roots are ``poles`` (conjugate pairs for complex ones)."""
    coefficients = np.real(np.poly(np.asarray(poles, dtype=complex)))
    degree = len(coefficients) - 1
    return sum(c * np.linalg.matrix_power(A, degree - i) for i, c in enumerate(coefficients))


def place(A: np.ndarray, b: np.ndarray, poles: Sequence[complex]) -> np.ndarray:
    """Ackermann's ``F`` (n,) with ``eig(A + b F) = poles`` for a controllable single-input pair (least squares
    otherwise, so the caller must verify the spectrum). ``poles``: n values, complex ones in conjugate pairs."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0)
    polynomial = characteristic_matrix(A, poles)
    last_row = np.linalg.lstsq(krylov(A, b, columns=n).T, np.eye(n)[:, -1], rcond=None)[0]
    return -last_row @ polynomial


def output_feedback(
    A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, poles: Sequence[complex], tolerance: float = 1e-9
) -> np.ndarray:
    """A feedback ``F`` (n,) for OSP / OSCP: a friend of Gamma* (so the output C'x, zero on Gamma*, sees only the
    quotient R^n / Gamma*) plus pole placement on the controllable part of the quotient pair, at the first of
    ``poles`` (n - n* values); the uncontrollable quotient modes stay where A puts them."""
    F0 = friend(A, b, gamma_star, tolerance=tolerance)
    Q = complement(gamma_star, tolerance=tolerance)
    A_bar, b_bar = Q.T @ (A + np.outer(b, F0)) @ Q, Q.T @ np.asarray(b, dtype=float).reshape(-1)
    reachable = column_space(krylov(A_bar, b_bar, columns=A_bar.shape[0]), tolerance=tolerance)
    d = reachable.shape[1]
    if d == 0:
        return F0
    F1 = place(reachable.T @ A_bar @ reachable, reachable.T @ b_bar, list(poles)[:d])
    return F0 + F1 @ reachable.T @ Q.T


def fixed_modes(A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """The eigenvalues of A on R^n / (Gamma* + Im[b ... A^(n-1) b]): seen at the output for every feedback."""
    reachable = span_sum(gamma_star, krylov(A, b, columns=A.shape[0]), tolerance=tolerance)
    return np.linalg.eigvals(induced_map(A, reachable, tolerance=tolerance))


@dataclass(frozen=True)
class TransverseFeedback:
    """A linear solution of Problem 2.

    Attributes:
      c: (n,) the transverse output ``alpha = c x``, zero on Gamma*, relative degree ``relative_degree``.
      F: (n,) the feedback ``u = F x``: ``alpha^(r) + k_r alpha^(r-1) + ... + k_1 alpha = 0`` with the
        characteristic roots placed.
      relative_degree: ``r = n - n*``.
    """

    c: np.ndarray
    F: np.ndarray
    relative_degree: int


def transverse_output(A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, tolerance: float = 1e-9):
    """``c`` (n,) with ``c Gamma* = 0``, ``c A^k b = 0`` for ``k < r - 1`` and ``c A^(r-1) b != 0``,
    ``r = n - n*`` (relative degree r), or ``None`` when no such row exists (or r = 0: Gamma* = R^n). Among
    the rows meeting the linear conditions it takes the one with the largest ``|c A^(r-1) b|``."""
    r = A.shape[0] - gamma_star.shape[1]
    if r <= 0:
        return None
    conditions = np.column_stack([gamma_star, krylov(A, b, columns=r - 1)])
    rows = kernel(conditions.T, tolerance=tolerance)  # (n, m): all c with c conditions = 0
    top = np.linalg.matrix_power(A, r - 1) @ np.asarray(b, dtype=float).reshape(-1)
    c = rows @ (rows.T @ top)
    if np.linalg.norm(c) <= tolerance * max(1.0, np.linalg.norm(top)):
        return None
    return c / np.linalg.norm(c)


def transverse_feedback(
    A: np.ndarray, b: np.ndarray, gamma_star: np.ndarray, *, poles: Sequence[complex], tolerance: float = 1e-9
) -> TransverseFeedback | None:
    """The Problem 2 feedback ``u = F x = -c p(A) x / (c A^(r-1) b)`` (p the monic polynomial with roots
    ``poles``, r values), i.e. ``u = (-L_f^r alpha - k_1 alpha - ... - k_r L_f^(r-1) alpha) / L_g L_f^(r-1)
    alpha`` for ``alpha = c x``; ``None`` when :func:`transverse_output` finds no ``c``."""
    c = transverse_output(A, b, gamma_star, tolerance=tolerance)
    if c is None:
        return None
    r = A.shape[0] - gamma_star.shape[1]
    polynomial = characteristic_matrix(A, poles)
    gain = c @ np.linalg.matrix_power(A, r - 1) @ np.asarray(b, dtype=float).reshape(-1)
    return TransverseFeedback(c=c, F=-(c @ polynomial) / gain, relative_degree=r)


def stabilizes(
    A_closed: np.ndarray, V: np.ndarray, *, poles: Sequence[complex], tolerance: float = 1e-9
) -> tuple[bool, np.ndarray]:
    """Whether the closed loop ``A_closed`` (n, n) keeps the subspace ``V`` invariant and has the spectrum
    ``poles`` on R^n / V (all good: V attractive); returns (verdict, that spectrum)."""
    spectrum = np.linalg.eigvals(induced_map(A_closed, V, tolerance=tolerance))
    return invariant(A_closed, V, tolerance=tolerance) and same_spectrum(spectrum, poles), spectrum


def invariant(M: np.ndarray, V: np.ndarray, *, tolerance: float = 1e-9) -> bool:
    """Whether ``M V`` lies in ``V`` (up to the square root of ``tolerance``, the accuracy of a computed ``V``)."""
    return contains(V, M @ V, tolerance=np.sqrt(tolerance))


def same_spectrum(spectrum: Sequence[complex], target: Sequence[complex], *, relative: float = 1e-5) -> bool:
    """Whether two multisets of eigenvalues agree (greedy nearest matching, ``relative`` to their size)."""
    left, right = list(np.asarray(spectrum, dtype=complex)), list(np.asarray(target, dtype=complex))
    if len(left) != len(right):
        return False
    for value in left:
        distances = [abs(value - other) for other in right]
        k = int(np.argmin(distances))
        if distances[k] > relative * max(1.0, abs(value)):
            return False
        right.pop(k)
    return True
