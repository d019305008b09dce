"""Differential geometry of a plane curve from the derivatives of any regular parametrisation.

For a curve ``r(u)`` with derivatives ``r', r'', r''', r''''`` in its own parameter
``u`` (not necessarily arc length), these give the unit tangent ``T``, the left
normal ``N`` (``T`` turned +90 deg), the signed curvature ``kappa`` (positive
turning left) and its arc-length derivatives, and the arc-length derivatives of
the position through the Frenet equations ``T' = kappa N``, ``N' = -kappa T``.
All functions are vectorised over leading axes.
"""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of ``a x b`` for (..., 2) arrays."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def left_normal(t: np.ndarray) -> np.ndarray:
    """``t`` turned +90 degrees, (..., 2)."""
    return np.stack([-t[..., 1], t[..., 0]], axis=-1)


def frenet(derivs: np.ndarray) -> dict[str, np.ndarray]:
    """Frenet data from parameter derivatives.

    Args:
      derivs: (..., 5, 2) array ``[r, r', r'', r''', r'''']`` in the curve parameter.

    Returns:
      dict with ``T``, ``N`` (..., 2); ``speed`` = |r'| (m per unit parameter);
      ``kappa`` (1/m), ``dkappa`` = d kappa / ds (1/m^2), ``d2kappa`` (1/m^3).
    """
    r1, r2, r3, r4 = derivs[..., 1, :], derivs[..., 2, :], derivs[..., 3, :], derivs[..., 4, :]
    speed2 = dot(r1, r1)
    speed = np.sqrt(speed2)
    phi_phiu = dot(r1, r2)  # speed * d(speed)/du
    c2 = cross(r1, r2)
    c3 = cross(r1, r3)
    kappa = c2 / (speed2 * speed)
    # kappa_u = N1 / speed^5 with N1 = c3 speed^2 - 3 c2 (r1.r2)
    n1 = c3 * speed2 - 3.0 * c2 * phi_phiu
    kappa_u = n1 / speed2**2 / speed
    # d/du of N1 (c2_u = c3, d/du cross(r1, r3) = cross(r2, r3) + cross(r1, r4)).
    n1_u = (
        (cross(r2, r3) + cross(r1, r4)) * speed2
        + c3 * 2.0 * phi_phiu
        - 3.0 * (c3 * phi_phiu + c2 * (dot(r2, r2) + dot(r1, r3)))
    )
    phi_u = phi_phiu / speed
    kappa_uu = n1_u / speed2**2 / speed - 5.0 * n1 * phi_u / speed2**3
    dkappa = kappa_u / speed
    # d2kappa/ds2 = d/du(kappa_u / speed) / speed
    d2kappa = (kappa_uu * speed - kappa_u * phi_u) / speed2 / speed
    tangent = r1 / speed[..., None]
    return {
        "T": tangent,
        "N": left_normal(tangent),
        "speed": speed,
        "kappa": kappa,
        "dkappa": dkappa,
        "d2kappa": d2kappa,
    }


def arc_length_derivatives(position: np.ndarray, f: dict[str, np.ndarray]) -> np.ndarray:
    """``[sigma, sigma_s, sigma_ss, sigma_sss, sigma_ssss]`` (..., 5, 2) from Frenet data.

    sigma_s = T, sigma_ss = kappa N, sigma_sss = kappa' N - kappa^2 T,
    sigma_ssss = (kappa'' - kappa^3) N - 3 kappa kappa' T.
    """
    T, N, k, k1, k2 = f["T"], f["N"], f["kappa"][..., None], f["dkappa"][..., None], f["d2kappa"][..., None]
    return np.stack(
        [position, T, k * N, k1 * N - k**2 * T, (k2 - k**3) * N - 3.0 * k * k1 * T],
        axis=-2,
    )


def signed_distance_derivatives(
    distance: np.ndarray, f: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gradient, Hessian and third derivatives of the signed distance ``d`` to the curve.

    With ``c = 1 - kappa d`` and ``q = kappa / c`` at the closest point:
    grad d = N; Hess d = -q T T^T;
    d^3 d / dy_i dy_j dy_k = -(grad q)_k T_i T_j - (q kappa / c)(N_i T_j + T_i N_j) T_k,
    grad q = (kappa' / c^3) T + (kappa^2 / c^2) N.

    Args:
      distance: (...) signed distances (left positive), m.
      f: Frenet data at the closest points (see :func:`frenet`).

    Returns:
      grad (..., 2), hess (..., 2, 2) in 1/m, third (..., 2, 2, 2) in 1/m^2.
    """
    T, N, k, k1 = f["T"], f["N"], f["kappa"], f["dkappa"]
    c = 1.0 - k * distance
    q = k / c
    grad_q = (k1 / c**3)[..., None] * T + (k**2 / c**2)[..., None] * N
    TT = T[..., :, None] * T[..., None, :]
    hess = -q[..., None, None] * TT
    NT = N[..., :, None] * T[..., None, :]
    sym = NT + np.swapaxes(NT, -1, -2)
    third = -TT[..., None] * grad_q[..., None, None, :] - (q * k / c)[..., None, None, None] * (
        sym[..., None] * T[..., None, None, :]
    )
    return N, hess, third
