"""The planar chain's kinematics by hand (models/README.md §2), independent of the CasADi model."""

from __future__ import annotations

import numpy as np

from models.machine import Machine


def _rotated(phi: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``R(phi_k) r`` for every sample k: shape (N, 2)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.column_stack([c * r[0] - s * r[1], s * r[0] + c * r[1]])


def bucket_point_motion(machine: Machine, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
                        point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World position and acceleration of a point given in the last link's frame, per sample.

    ``p = Σ_i R(φ_i) r_i`` with ``r_i = a_i`` for i < n and ``r_n = point``; each term moves as a
    rotating vector, ``d²/dt² R(φ) r = φ̈ R(φ + π/2) r − φ̇² R(φ) r``.
    """
    phi, dphi, ddphi = (np.cumsum(np.atleast_2d(v), axis=1) for v in (q, dq, ddq))
    vectors = [np.array(link.a) for link in machine.links[:-1]] + [np.asarray(point)]
    position = np.zeros((phi.shape[0], 2))
    acceleration = np.zeros_like(position)
    for i, r in enumerate(vectors):
        along = _rotated(phi[:, i], r)
        across = _rotated(phi[:, i] + np.pi / 2, r)
        position += along
        acceleration += ddphi[:, i, None] * across - dphi[:, i, None] ** 2 * along
    return position, acceleration


def geometric_model(machine: Machine, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M, J_tip)`` from the geometric Jacobians: a joint k turns every point beyond it about
    itself, ``∂p/∂q_k = ẑ × (p − p_k)``; ``M = Σ_i m_i J_ciᵀ J_ci + I_i j_iᵀ j_i``."""
    n = machine.n
    phi = np.cumsum(q)
    rot = [np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) for a in phi]
    joints = [np.zeros(2)]
    for i in range(n):
        joints.append(joints[-1] + rot[i] @ machine.a[i])

    def jacobian(point: np.ndarray, link: int) -> np.ndarray:
        J = np.zeros((2, n))
        for k in range(link + 1):
            r = point - joints[k]
            J[:, k] = (-r[1], r[0])
        return J

    M = np.zeros((n, n))
    for i in range(n):
        Jc = jacobian(joints[i] + rot[i] @ machine.c[i], i)
        spin = np.r_[np.ones(i + 1), np.zeros(n - i - 1)]
        M += machine.m[i] * Jc.T @ Jc + machine.I[i] * np.outer(spin, spin)
    return M, jacobian(joints[n], n - 1)
